//! The API router in-process (no binary, no socket): the same `api::app` the server serves, driven with
//! requests as values. The end-to-end tests beside this one start the real `ictrl` binary.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::http::{Request, StatusCode};
use common::schema;
use ictrl_robots::DataDir;
use ictrl_server::api::{AppState, ServerConfig, app};
use serde_json::{Value, json};
use tower::ServiceExt;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ictrl-router-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn state(name: &str) -> AppState {
    let scratch = scratch(name);
    AppState::new(ServerConfig {
        data: DataDir::resolve(None).expect("data directory"),
        checkpoints_dir: repo().join("checkpoints"),
        web_dir: repo().join("web"),
        recordings_dir: scratch.join("recordings"),
    })
    .expect("state")
}

/// One request through the router: (status, JSON body).
fn call(state: &AppState, request: Request<Body>) -> (StatusCode, Value) {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("runtime");
    runtime.block_on(async {
        let response = app(state.clone()).oneshot(request).await.expect("a response");
        let status = response.status();
        let bytes = axum::body::to_bytes(response.into_body(), 1 << 24).await.expect("body");
        (status, serde_json::from_slice(&bytes).unwrap_or(Value::Null))
    })
}

fn get(path: &str) -> Request<Body> {
    Request::get(path).body(Body::empty()).expect("request")
}

fn post(path: &str, body: &Value) -> Request<Body> {
    Request::post(path).header("content-type", "application/json").body(Body::from(body.to_string())).expect("request")
}

#[test]
fn the_router_answers_in_process_as_the_server_does() {
    let st = state("answers");
    let (code, robots) = call(&st, get("/api/robots"));
    assert_eq!(code, StatusCode::OK);
    let names: Vec<&str> = robots.as_array().expect("list").iter().filter_map(|r| r["name"].as_str()).collect();
    assert_eq!(names.len(), 5, "{robots}");
    assert!(names.contains(&"bruce") && names.contains(&"g1"), "{names:?}");

    let (code, body) = call(&st, get("/api/robots/atlas2"));
    assert_eq!(code, StatusCode::NOT_FOUND);
    assert_eq!(body["error"], "not_found", "{body}");

    let (code, body) = call(&st, post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "speed": -1})));
    assert_eq!(code, StatusCode::BAD_REQUEST, "{body}");
    assert!(body["detail"].as_str().is_some_and(|d| d.contains("speed")), "{body}");

    let (code, created) = call(&st, post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero"})));
    assert_eq!(code, StatusCode::CREATED, "{created}");
    let id = created["id"].as_str().expect("id").to_string();
    let (code, status) = call(&st, get(&format!("/api/rollouts/{id}")));
    assert_eq!(code, StatusCode::OK);
    assert_eq!(status["status"]["state"], "waiting", "no viewer yet: {status}");
    let (code, _) = call(&st, Request::delete(format!("/api/rollouts/{id}")).body(Body::empty()).expect("request"));
    assert_eq!(code, StatusCode::NO_CONTENT);

    let (code, doc) = call(&st, get("/api/openapi.json"));
    assert_eq!(code, StatusCode::OK);
    assert!(doc["paths"].as_object().is_some_and(|p| p.contains_key("/api/rollouts")), "{doc}");
}

/// docs/API.md and the OpenAPI document the server serves name the same routes (method and path): a route
/// added to one and not the other fails here.
#[test]
fn docs_api_md_and_the_openapi_document_list_the_same_routes() {
    let st = state("routes");
    let (code, doc) = call(&st, get("/api/openapi.json"));
    assert_eq!(code, StatusCode::OK);
    // `{id}`, `{name}`, `{*path}` … all read as one parameter.
    let normal = |path: &str| -> String {
        let mut out = String::new();
        let mut inside = false;
        for c in path.chars() {
            match c {
                '{' => {
                    inside = true;
                    out.push_str("{}");
                }
                '}' => inside = false,
                _ if !inside => out.push(c),
                _ => {}
            }
        }
        out
    };
    let mut served = std::collections::BTreeSet::new();
    for (path, ops) in doc["paths"].as_object().expect("paths") {
        for method in ops.as_object().expect("operations").keys() {
            served.insert(format!("{} {}", method.to_uppercase(), normal(path)));
        }
    }
    let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/API.md"))
        .expect("docs/API.md");
    let mut documented = std::collections::BTreeSet::new();
    for piece in text.split('`').skip(1).step_by(2) {
        if let Some((method, rest)) = piece.split_once(' ')
            && matches!(method, "GET" | "POST" | "DELETE" | "PUT" | "PATCH")
            && rest.starts_with("/api/")
        {
            let path = rest.split(['?', ' ']).next().unwrap_or(rest);
            documented.insert(format!("{method} {}", normal(path)));
        }
    }
    assert!(documented.len() > 20, "{documented:?}");
    let only_doc: Vec<_> = documented.difference(&served).collect();
    let only_served: Vec<_> = served.difference(&documented).collect();
    assert!(only_doc.is_empty() && only_served.is_empty(), "in docs/API.md only: {only_doc:?}; served only: {only_served:?}");
}

/// Every JSON answer the router gives, success and error, matches the schema the OpenAPI document declares
/// for its operation and status (the document is generated from the response types): each route that
/// answers JSON, a user clip added and removed, a short training job and an evaluation job.
#[test]
fn every_answer_matches_the_schema_the_openapi_document_declares_for_it() {
    let scratch = scratch("schemas");
    // Its own checkpoints folder (a job writes one), with a shipped checkpoint in it.
    let checkpoints = scratch.join("checkpoints");
    std::fs::create_dir_all(&checkpoints).expect("checkpoints folder");
    std::os::unix::fs::symlink(repo().join("checkpoints/bruce-walk"), checkpoints.join("bruce-walk")).expect("link");
    let data = DataDir::resolve(None).expect("data directory");
    let bvh = std::fs::read(data.root().join("motions/cmu/07_01.bvh")).expect("a shipped clip");
    let st = AppState::new(ServerConfig {
        data: data.with_user_motions(Some(scratch.join("user-motions"))),
        checkpoints_dir: checkpoints,
        web_dir: repo().join("web"),
        recordings_dir: scratch.join("recordings"),
    })
    .expect("state");
    let (_, doc) = call(&st, get("/api/openapi.json"));
    let mut checked = std::collections::BTreeSet::new();
    let mut expect = |method: &str, template: &str, request: Request<Body>, status: u16| -> Value {
        let (code, body) = call(&st, request);
        assert_eq!(code.as_u16(), status, "{method} {template}: {body}");
        checked.insert(format!("{method} {template} {status}"));
        if status == 204 {
            assert_eq!(body, Value::Null, "{method} {template}: 204 has no body");
            return body;
        }
        let schema = schema::response_schema(&doc, method, template, status).unwrap_or_else(|e| panic!("{e}"));
        schema::assert_matches(&doc, schema, &body, &format!("the {status} answer of {method} {template}"));
        body
    };

    expect("GET", "/api/robots", get("/api/robots"), 200);
    expect("GET", "/api/robots/{name}", get("/api/robots/g1"), 200);
    expect("GET", "/api/robots/{name}", get("/api/robots/nobody"), 404);
    expect("GET", "/api/robots/{name}/files/{path}", get("/api/robots/bruce/files/..%2Fsecret"), 400);
    expect("GET", "/api/motions", get("/api/motions?search=walk"), 200);
    expect("GET", "/api/motions", get("/api/motions?category=nothing"), 400);
    expect("GET", "/api/motions/{id}", get("/api/motions/cmu_07_01"), 200);
    expect("GET", "/api/motions/{id}", get("/api/motions/cmu_99_99"), 404);
    expect("GET", "/api/motions/{id}/human", get("/api/motions/cmu_07_01/human?fps=5"), 200);
    expect("GET", "/api/motions/{id}/human", get("/api/motions/cmu_07_01/human?fps=0"), 400);
    expect("GET", "/api/references/{robot}/{motion}", get("/api/references/bruce/cmu_07_01"), 200);
    expect("GET", "/api/references/{robot}/{motion}/report", get("/api/references/bruce/cmu_07_01/report"), 200);
    expect("GET", "/api/references/{robot}/{motion}/report", get("/api/references/bruce/cmu_99_99/report"), 404);

    let add = |query: &str, body: Vec<u8>| {
        Request::post(format!("/api/motions?{query}"))
            .header("content-type", "application/octet-stream")
            .body(Body::from(body))
            .expect("request")
    };
    let added = expect("POST", "/api/motions", add("file_name=mine.bvh", bvh), 201);
    expect("POST", "/api/motions", add("file_name=bad.bvh", b"HIERARCHY\nnonsense".to_vec()), 422);
    expect("POST", "/api/motions", add("up=sideways", b"x".to_vec()), 400);
    let mine = added["motion"]["id"].as_str().expect("id").to_string();
    expect("GET", "/api/motions/{id}", get(&format!("/api/motions/{mine}")), 200);
    let delete = |path: &str| Request::delete(path).body(Body::empty()).expect("request");
    expect("DELETE", "/api/motions/{id}", delete(&format!("/api/motions/{mine}")), 200);
    expect("DELETE", "/api/motions/{id}", delete("/api/motions/cmu_07_01"), 403);

    expect("GET", "/api/checkpoints", get("/api/checkpoints"), 200);
    expect("GET", "/api/checkpoints/{id}", get("/api/checkpoints/bruce-walk"), 200);
    expect("GET", "/api/checkpoints/{id}", get("/api/checkpoints/nothing"), 404);
    expect("DELETE", "/api/checkpoints/{id}", delete("/api/checkpoints/bruce-walk"), 409);

    let rollout = json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "bruce-walk", "noise_deg": 2.0});
    let created = expect("POST", "/api/rollouts", post("/api/rollouts", &rollout), 201);
    expect("POST", "/api/rollouts", post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "speed": -1})), 400);
    expect("POST", "/api/rollouts", post("/api/rollouts", &json!({"robot": "bruce", "motion": "nothing"})), 404);
    let id = created["id"].as_str().expect("id").to_string();
    expect("GET", "/api/rollouts", get("/api/rollouts"), 200);
    expect("GET", "/api/rollouts/{id}", get(&format!("/api/rollouts/{id}")), 200);
    expect("GET", "/api/rollouts/{id}/recording.rrd", get(&format!("/api/rollouts/{id}/recording.rrd")), 404);
    expect("GET", "/api/rollouts/{id}", get("/api/rollouts/r999"), 404);

    // A job of each kind, followed to its end.
    let train = json!({"kind": "train", "name": "schemas", "robot": "bruce", "motions": ["cmu_07_01"], "envs": 2,
        "num_steps": 16, "steps": 64, "checkpoint_every": 1});
    let eval = json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": ["cmu_07_01"], "episodes": 1});
    let mut jobs = Vec::new();
    for spec in [&train, &eval] {
        let created = expect("POST", "/api/jobs", post("/api/jobs", spec), 201);
        jobs.push(created["id"].as_str().expect("id").to_string());
    }
    expect("POST", "/api/jobs", post("/api/jobs", &json!({"kind": "train", "robot": "bruce", "epochs": 3})), 400);
    let unknown_method = json!({"kind": "train", "robot": "bruce", "motions": ["cmu_07_01"], "steps": 64, "method": "gail"});
    let refused = expect("POST", "/api/jobs", post("/api/jobs", &unknown_method), 400);
    assert!(refused["detail"].as_str().is_some_and(|d| d.contains("gail")), "the error names the method: {refused}");
    expect("POST", "/api/jobs", post("/api/jobs", &json!({"kind": "eval", "checkpoint": "nothing", "motions": "all"})), 404);
    expect("POST", "/api/jobs", post("/api/jobs", &train), 409);
    for id in &jobs {
        let started = Instant::now();
        loop {
            let status = expect("GET", "/api/jobs/{id}", get(&format!("/api/jobs/{id}")), 200);
            if !matches!(status["state"].as_str(), Some("queued" | "running")) {
                assert_eq!(status["state"], "done", "{status}");
                break;
            }
            assert!(started.elapsed() < Duration::from_secs(600), "job {id} did not end: {status}");
            std::thread::sleep(Duration::from_millis(250));
        }
        let lines = expect("GET", "/api/jobs/{id}/metrics", get(&format!("/api/jobs/{id}/metrics")), 200);
        if *id == jobs[0] {
            assert!(lines.as_array().is_some_and(|l| !l.is_empty()), "a training job has metrics lines: {lines}");
        }
        expect("POST", "/api/jobs/{id}/cancel", post(&format!("/api/jobs/{id}/cancel"), &json!({})), 202);
    }
    expect("GET", "/api/jobs", get("/api/jobs"), 200);
    expect("GET", "/api/jobs/{id}", get("/api/jobs/j999"), 404);
    // The run the training job wrote is a checkpoint with metrics, and its detail matches too.
    let run = expect("GET", "/api/checkpoints/{id}", get("/api/checkpoints/schemas"), 200);
    assert!(run["training"]["last"].is_object() && run["run"] == true, "{run}");
    expect("GET", "/api/checkpoints", get("/api/checkpoints"), 200);
    expect("DELETE", "/api/rollouts/{id}", delete(&format!("/api/rollouts/{id}")), 204);
    assert!(checked.len() >= 35, "{checked:?}");

    // Every operation that answers JSON on success declares its schema.
    for (path, ops) in doc["paths"].as_object().expect("paths") {
        for (method, op) in ops.as_object().expect("operations") {
            for (status, response) in op["responses"].as_object().expect("responses") {
                let binary = response["content"].as_object().is_some_and(|c| c.contains_key("application/octet-stream"));
                if status.starts_with('2') && status != "204" && !binary {
                    assert!(
                        response["content"]["application/json"]["schema"].is_object(),
                        "{method} {path} {status} declares no schema"
                    );
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
}

/// The schema check is not vacuous: an answer with a field renamed, dropped, added or of another type fails.
#[test]
fn the_schema_check_catches_an_answer_that_drifted_from_its_schema() {
    let st = state("drift");
    let (_, doc) = call(&st, get("/api/openapi.json"));
    let (_, robot) = call(&st, get("/api/robots/bruce"));
    let schema = schema::response_schema(&doc, "GET", "/api/robots/{name}", 200).expect("schema");
    assert_eq!(schema::violations(&doc, schema, &robot), Vec::<String>::new());
    let drifted = |change: &dyn Fn(&mut Value)| {
        let mut v = robot.clone();
        change(&mut v);
        schema::violations(&doc, schema, &v)
    };
    let added = drifted(&|v| v["colour"] = json!("red"));
    assert!(added.iter().any(|e| e.contains("colour: not documented")), "{added:?}");
    let dropped = drifted(&|v| drop(v.as_object_mut().map(|o| o.remove("dof"))));
    assert!(dropped.iter().any(|e| e.contains("required property dof")), "{dropped:?}");
    let retyped = drifted(&|v| v["joints"][0]["kp"] = json!("stiff"));
    assert!(retyped.iter().any(|e| e.contains("$.joints[0].kp")), "{retyped:?}");
    let nested = drifted(&|v| v["joints"][1]["stiffness"] = json!(1.0));
    assert!(nested.iter().any(|e| e.contains("$.joints[1].stiffness: not documented")), "{nested:?}");
    // A tagged WebSocket message: exactly one variant fits.
    let control = schema::component(&doc, "Control");
    assert!(schema::violations(&doc, control, &json!({"type": "seek", "frame": 3})).is_empty());
    assert!(!schema::violations(&doc, control, &json!({"type": "seek", "frame": "three"})).is_empty());
    assert!(!schema::violations(&doc, control, &json!({"type": "fly"})).is_empty());
}
