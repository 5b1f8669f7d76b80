//! The API router in-process (no binary, no socket): the same `api::app` the server serves, driven with
//! requests as values. The end-to-end tests beside this one start the real `ictrl` binary.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use ictrl_robots::DataDir;
use ictrl_server::api::{AppState, ServerConfig, app};
use serde_json::{Value, json};
use tower::ServiceExt;

fn state(name: &str) -> AppState {
    let scratch = std::env::temp_dir().join(format!("ictrl-router-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    AppState::new(ServerConfig {
        data: DataDir::resolve(None).expect("data directory"),
        checkpoints_dir: root.join("checkpoints"),
        web_dir: root.join("web"),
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
