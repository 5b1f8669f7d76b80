//! End-to-end tests of background jobs and checkpoints against the real `ictrl serve`: a short training job
//! watched over its events socket, its checkpoint played as a rollout with a live δ change and recorded,
//! evaluation jobs, cancel, delete, shutdown, and bad inputs.

mod common;

use std::path::Path;

use common::{Server, next_json, rrd_entity_paths, schema, temp_dir, wait_for};
use serde_json::{Value, json};
use tungstenite::Message;

/// A training job small enough for a test: 4 envs × 32 steps per iteration.
fn small_train(name: &str, budget: Value) -> Value {
    let mut spec = json!({"kind": "train", "robot": "bruce", "motions": ["cmu_07_01"], "envs": 4, "num_steps": 32,
                          "checkpoint_every": 1, "name": name, "seed": 3});
    for (k, v) in budget.as_object().expect("budget object") {
        spec[k] = v.clone();
    }
    spec
}

fn job_state(s: &Server, id: &str) -> Value {
    let (code, job) = s.get(&format!("/api/jobs/{id}"));
    assert_eq!(code, 200, "{job}");
    job
}

fn wait_until_ended(s: &Server, id: &str) -> Value {
    wait_for(300, &format!("job {id} to end"), || {
        let job = job_state(s, id);
        (!matches!(job["state"].as_str(), Some("queued" | "running"))).then_some(job)
    })
}

#[test]
fn train_watch_play_record_evaluate() {
    let dir = temp_dir("flow");
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);

    // Start a short training job (torso residual unbounded) and follow its events.
    let trained_delta = json!({"legs_deg": 20.0, "torso_deg": null, "arms_deg": 5.0});
    let (code, created) = s.post("/api/jobs", &small_train("flow", json!({"steps": 384, "delta": trained_delta})));
    assert_eq!(code, 201, "{created}");
    let job = created["id"].as_str().expect("id").to_string();
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/jobs/{job}/events"))).expect("connect");
    let first = next_json(&mut ws);
    assert_eq!(first["type"], "state", "the first event is a snapshot: {first}");
    // Every message of both streams matches its schema in the OpenAPI document.
    let (_, doc) = s.get("/api/openapi.json");
    let (job_event, stream_message) = (schema::component(&doc, "JobEvent"), schema::component(&doc, "StreamMessage"));
    schema::assert_matches(&doc, job_event, &first, "a job event");
    let mut steps = Vec::new();
    let end = loop {
        let m = next_json(&mut ws);
        schema::assert_matches(&doc, job_event, &m, "a job event");
        match m["type"].as_str() {
            Some("metrics") => {
                assert!(m["metrics"]["charts/SPS"].as_f64().is_some_and(|v| v > 0.0), "{m}");
                assert!(m["metrics"]["reward/joint"].is_number(), "every reward term is logged: {m}");
                assert_eq!(m["aps"][0]["motion"], "cmu_07_01", "APS state rides along: {m}");
                steps.push(m["global_step"].as_u64().expect("global_step"));
            }
            Some("end") => break m,
            _ => {}
        }
    };
    assert_eq!(end["state"], "done", "{end}");
    assert_eq!(end["checkpoint"], "flow");
    assert!(steps.len() >= 2 && steps.windows(2).all(|w| w[0] < w[1]), "progress over iterations: {steps:?}");
    assert!(*steps.last().expect("a step") >= 384);

    let status = job_state(&s, &job);
    assert_eq!(status["progress"], 1.0);
    assert_eq!(status["kind"], "train");
    let (_, lines) = s.get(&format!("/api/jobs/{job}/metrics"));
    assert_eq!(lines.as_array().map(Vec::len), Some(steps.len()), "one metrics line per iteration");

    // The checkpoint is listed and described.
    let (_, list) = s.get("/api/checkpoints");
    let entry = list.as_array().expect("list").iter().find(|c| c["id"] == "flow").cloned().expect("flow listed");
    assert_eq!(entry["robot"], "bruce");
    assert!(entry["env_steps"].as_u64().is_some_and(|n| n >= 384), "{entry}");
    let (code, detail) = s.get("/api/checkpoints/flow");
    assert_eq!(code, 200, "{detail}");
    assert_eq!(detail["config"]["ppo"]["num_envs"], 4, "training config in the detail");
    assert_eq!(detail["policy"]["joints"].as_array().map(Vec::len), Some(16));

    // Play it: tighten δ live and see every streamed residual respect it; record and decode the .rrd.
    let (code, created) = s.post(
        "/api/rollouts",
        &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "flow", "speed": 0.0, "record": true}),
    );
    assert_eq!(code, 201, "{created}");
    let rollout = created["id"].as_str().expect("id").to_string();
    let (_, session) = s.get(&format!("/api/rollouts/{rollout}"));
    assert_eq!(session["spec"]["delta"], trained_delta, "played with the δ it was trained with: {session}");
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{rollout}/ws"))).expect("connect");
    ws.send(Message::Text(json!({"type": "pause"}).to_string().into())).expect("pause");
    ws.send(Message::Text(json!({"type": "set_delta", "legs_deg": 1.5, "torso_deg": 1.0, "arms_deg": 0.5}).to_string().into()))
        .expect("send");
    ws.send(Message::Text(json!({"type": "resume"}).to_string().into())).expect("resume");
    let mut checked = 0;
    let mut moved = false;
    let end = loop {
        let m = next_json(&mut ws);
        schema::assert_matches(&doc, stream_message, &m, "a rollout stream message");
        match m["type"].as_str() {
            Some("frame") if m["delta"]["legs_deg"] == 1.5 => {
                let residual: Vec<f64> =
                    m["q_des_minus_q_ref"].as_array().expect("residual").iter().map(|v| v.as_f64().expect("f64")).collect();
                let bound = 1.5f64.to_radians() + 1e-9;
                assert!(residual.iter().all(|a| a.abs() <= bound), "residual {residual:?} beyond δ = 1.5°");
                moved |= residual.iter().any(|a| a.abs() > 1e-6);
                checked += 1;
            }
            Some("end") => break m,
            _ => {}
        }
    };
    assert!(checked > 0, "frames after the δ change");
    assert!(moved, "the trained policy outputs a non-zero residual");
    assert!(end["metrics"]["style_dist_m"].is_number(), "{end}");
    let rrd = wait_for(60, "the recording", || {
        let (code, bytes) = s.get_bytes(&format!("/api/rollouts/{rollout}/recording.rrd"));
        (code == 200).then_some(bytes)
    });
    let entities = rrd_entity_paths(&rrd).expect("a decodable rerun recording");
    for e in ["/reference/links/base_link", "/executed/links/base_link", "/human/skeleton", "/scalars/reward/joint"] {
        assert!(entities.contains(e), "recording has {e}: {entities:?}");
    }

    // Evaluate the checkpoint and the baseline as jobs; the checkpoint's report is kept with it.
    let (code, created) = s.post(
        "/api/jobs",
        &json!({"kind": "eval", "checkpoint": "flow", "motions": ["cmu_07_01"], "noise_deg": [0, 5], "episodes": 2}),
    );
    assert_eq!(code, 201, "{created}");
    let eval = wait_until_ended(&s, created["id"].as_str().expect("id"));
    assert_eq!(eval["state"], "done", "{eval}");
    let levels = eval["report"]["levels"].as_array().expect("levels");
    assert_eq!(levels.len(), 2);
    assert_eq!(levels[1]["mean"]["rollouts"], 2);
    assert_eq!(eval["report"]["options"]["env"]["delta"], trained_delta, "evaluated with its own δ");
    let (_, list) = s.get("/api/checkpoints");
    let entry = list.as_array().expect("list").iter().find(|c| c["id"] == "flow").cloned().expect("flow");
    assert!(entry["eval"]["living_rate"].is_number(), "the listing shows the evaluation: {entry}");
    let (code, created) =
        s.post("/api/jobs", &json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": ["cmu_07_01"]}));
    assert_eq!(code, 201, "{created}");
    let zero = wait_until_ended(&s, created["id"].as_str().expect("id"));
    assert_eq!(zero["report"]["levels"][0]["mean"]["living_rate"], 0.0, "PD alone falls on this walk");

    // Every job is listed.
    let (_, jobs) = s.get("/api/jobs");
    assert_eq!(jobs.as_array().map(Vec::len), Some(3));
    std::fs::remove_dir_all(&dir).ok();
}

/// The DeepMimic baseline through the API: trained as a job, listed as `deepmimic`, played as a rollout whose
/// frames carry DeepMimic's reward terms and whose targets are the policy's own (not within δ of the
/// reference), evaluated as a job in the same action mode.
#[test]
fn a_deepmimic_baseline_trains_plays_and_evaluates() {
    a_baseline_trains_plays_and_evaluates("deepmimic", "dm_pose");
}

/// The AMP baseline the same way: its task term is in the frames, the discriminator's figures and the style
/// reward are in the job's metrics, and the checkpoint holds the discriminator.
#[test]
fn an_amp_baseline_trains_plays_and_evaluates() {
    a_baseline_trains_plays_and_evaluates("amp", "root_follow");
}

fn a_baseline_trains_plays_and_evaluates(method: &str, term: &str) {
    let dir = temp_dir(method);
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let (code, created) = s.post("/api/jobs", &small_train("dm", json!({"steps": 256, "method": method})));
    assert_eq!(code, 201, "{created}");
    let job = wait_until_ended(&s, created["id"].as_str().expect("id"));
    assert_eq!(job["state"], "done", "{job}");
    let metric = |name: &str| job["metrics"][name].as_f64();
    assert!(metric(&format!("reward/{term}")).is_some_and(|v| v > 0.0), "the method's terms are logged: {job}");
    assert_eq!(job["metrics"]["reward/joint"], 0.0, "I-CTRL's terms are unused: {job}");
    if method == "amp" {
        assert!(metric("reward/amp_style").is_some_and(|v| (0.0..=1.0).contains(&v)), "{job}");
        assert!(metric("amp/loss").is_some_and(f64::is_finite) && metric("amp/d_reference").is_some(), "{job}");
        let latest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("dm/latest.json")).expect("latest")).expect("json");
        let ckpt = dir.join("dm").join(latest["checkpoint"].as_str().expect("name"));
        assert!(ckpt.join("discriminator.bpk").is_file() && ckpt.join("discriminator-optimizer.bpk").is_file());
    }
    let (_, list) = s.get("/api/checkpoints");
    let entry = list.as_array().expect("list").iter().find(|c| c["id"] == "dm").cloned().expect("dm listed");
    assert_eq!(entry["method"], method, "{entry}");
    let (_, detail) = s.get("/api/checkpoints/dm");
    assert_eq!(detail["policy"]["action"], "targets", "{detail}");
    assert_eq!(detail["config"]["aps"]["rsi_fraction"], 1.0, "reference state initialisation");

    let (code, created) =
        s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "dm", "speed": 0.0}));
    assert_eq!(code, 201, "{created}");
    let rollout = created["id"].as_str().expect("id").to_string();
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{rollout}/ws"))).expect("connect");
    let (_, doc) = s.get("/api/openapi.json");
    let mut largest = 0.0f64;
    loop {
        let m = next_json(&mut ws);
        schema::assert_matches(&doc, schema::component(&doc, "StreamMessage"), &m, "a rollout stream message");
        match m["type"].as_str() {
            Some("frame") => {
                assert!(m["reward_terms"][term].as_f64().is_some_and(|v| v > 0.0), "{m}");
                for r in m["q_des_minus_q_ref"].as_array().expect("residual") {
                    largest = largest.max(r.as_f64().expect("f64").abs());
                }
            }
            Some("end") => break,
            _ => {}
        }
    }
    assert!(largest > 30f64.to_radians(), "the targets are the policy's, beyond any δ: {largest} rad");

    let (code, created) =
        s.post("/api/jobs", &json!({"kind": "eval", "checkpoint": "dm", "motions": ["cmu_07_01"], "episodes": 1}));
    assert_eq!(code, 201, "{created}");
    let eval = wait_until_ended(&s, created["id"].as_str().expect("id"));
    assert_eq!(eval["state"], "done", "{eval}");
    assert_eq!(eval["report"]["options"]["env"]["action"], "targets", "evaluated in its action mode: {eval}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cancel_delete_and_conflicts() {
    let dir = temp_dir("cancel");
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let (code, created) = s.post("/api/jobs", &small_train("long", json!({"minutes": 30})));
    assert_eq!(code, 201, "{created}");
    let job = created["id"].as_str().expect("id").to_string();
    wait_for(300, "a first checkpoint", || (job_state(&s, &job)["checkpoint"] == "long").then_some(()));

    // A second job into the same checkpoint, and deleting it while it trains, are conflicts.
    let (code, err) = s.post("/api/jobs", &small_train("long", json!({"steps": 64, "resume": true})));
    assert_eq!(code, 409, "{err}");
    assert_eq!(s.delete("/api/checkpoints/long"), 409);

    let (code, _) = s.post(&format!("/api/jobs/{job}/cancel"), &json!({}));
    assert_eq!(code, 202);
    let ended = wait_until_ended(&s, &job);
    assert_eq!(ended["state"], "cancelled", "{ended}");
    assert!(dir.join("long/latest.json").is_file(), "the cancelled run keeps its checkpoint");

    // Resuming continues the step counter.
    let before = ended["global_step"].as_u64().expect("steps");
    let (code, created) = s.post("/api/jobs", &small_train("long", json!({"steps": before + 128, "resume": true})));
    assert_eq!(code, 201, "{created}");
    let resumed = wait_until_ended(&s, created["id"].as_str().expect("id"));
    assert_eq!(resumed["kept"], json!([]), "the same recipe: nothing overridden: {resumed}");
    assert_eq!(resumed["state"], "done", "{resumed}");
    assert!(resumed["global_step"].as_u64().is_some_and(|n| n >= before + 128), "{resumed}");
    // A resume asking for another recipe keeps the run's and says so.
    let before = resumed["global_step"].as_u64().expect("steps");
    let mut other = small_train("long", json!({"steps": before + 128, "resume": true}));
    other["envs"] = json!(8);
    let (code, created) = s.post("/api/jobs", &other);
    assert_eq!(code, 201, "{created}");
    let resumed = wait_until_ended(&s, created["id"].as_str().expect("id"));
    assert_eq!(resumed["state"], "done", "{resumed}");
    assert_eq!(resumed["kept"], json!(["ppo.num_envs: the run's 4 (this call: 8)"]), "{resumed}");

    // A new run under an existing name is refused; deleting works once nothing trains into it.
    let (code, err) = s.post("/api/jobs", &small_train("long", json!({"steps": 64})));
    assert_eq!(code, 409, "{err}");
    assert_eq!(s.delete("/api/checkpoints/long"), 204);
    assert_eq!(s.get("/api/checkpoints/long").0, 404);
    assert!(!dir.join("long").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn shutdown_checkpoints_running_jobs() {
    let dir = temp_dir("shutdown");
    let mut s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let mut spec = small_train("stopped", json!({"minutes": 30}));
    spec["checkpoint_every"] = json!(100_000);
    let (code, created) = s.post("/api/jobs", &spec);
    assert_eq!(code, 201, "{created}");
    let job = created["id"].as_str().expect("id").to_string();
    wait_for(300, "a first iteration", || (job_state(&s, &job)["iteration"].as_u64() >= Some(1)).then_some(()));
    assert!(!dir.join("stopped/latest.json").exists(), "no checkpoint before the shutdown");
    let status = s.terminate();
    assert!(status.success(), "clean exit on SIGTERM: {status}");
    let latest: Value =
        serde_json::from_slice(&std::fs::read(dir.join("stopped/latest.json")).expect("latest.json")).expect("json");
    assert!(latest["iteration"].as_u64() >= Some(1), "{latest}");
    assert!(Path::new(&dir.join("stopped").join(latest["checkpoint"].as_str().expect("name"))).is_dir());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_job_requests_get_documented_errors() {
    let dir = temp_dir("bad");
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let train = |extra: Value| {
        let mut spec = json!({"kind": "train", "robot": "bruce", "motions": ["cmu_07_01"], "steps": 64});
        for (k, v) in extra.as_object().expect("object") {
            spec[k] = v.clone();
        }
        s.post("/api/jobs", &spec)
    };
    let cases: Vec<(Value, u16)> = vec![
        (json!({"robot": "atlas2"}), 404),
        (json!({"motions": ["no_such_clip"]}), 404),
        (json!({"motions": "no_such_category"}), 400),
        (json!({"motions": []}), 400),
        (json!({"delta": {"legs_deg": -3.0, "torso_deg": 30.0, "arms_deg": 10.0}}), 400),
        (json!({"delta": {"legs_deg": 200.0, "torso_deg": 30.0, "arms_deg": 10.0}}), 400),
        (json!({"ref_noise_deg": 100.0}), 400),
        (json!({"aps_redraw": "yes"}), 400),
        (json!({"steps": null}), 400),
        (json!({"minutes": -1.0}), 400),
        (json!({"name": "../escape"}), 400),
        (json!({"resume": true, "name": "nothing-here"}), 404),
        (json!({"envs": 0}), 400),
        (json!({"colour": "red"}), 400),
    ];
    for (extra, want) in cases {
        let (code, err) = train(extra.clone());
        assert_eq!(code, want, "{extra} → {err}");
        assert!(err["error"].is_string() && err["detail"].is_string(), "{{error, detail}} for {extra}: {err}");
    }
    for (body, want) in [
        (json!({"kind": "eval", "checkpoint": "missing", "motions": ["cmu_07_01"]}), 404),
        (json!({"kind": "eval", "baseline": "zero", "motions": ["cmu_07_01"]}), 400),
        (json!({"kind": "eval", "baseline": "amp", "robot": "bruce", "motions": ["cmu_07_01"]}), 400),
        (json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": ["cmu_07_01"], "noise_deg": [-5]}), 400),
        (json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": ["cmu_07_01"], "episodes": 0}), 400),
        (json!({"kind": "dance"}), 400),
    ] {
        let (code, err) = s.post("/api/jobs", &body);
        assert_eq!(code, want, "{body} → {err}");
    }
    let (code, _) = s.post_raw("/api/jobs", "{\"kind\": \"train\", \"steps\": NaN}");
    assert_eq!(code, 400, "NaN is not JSON");
    assert_eq!(s.get("/api/jobs/j999").0, 404);
    assert_eq!(s.post("/api/jobs/j999/cancel", &json!({})).0, 404);
    assert_eq!(s.get("/api/jobs/..%2f..").0, 400);
    assert_eq!(s.get("/api/checkpoints/nothing").0, 404);
    assert_eq!(s.delete("/api/checkpoints/nothing"), 404);
    assert!(tungstenite::connect(s.ws_url("/api/jobs/j999/events")).is_err(), "no socket for an unknown job");
    // Nothing was started by any of these.
    let (_, jobs) = s.get("/api/jobs");
    assert_eq!(jobs, json!([]));
    let (code, _) = s.get("/api/robots");
    assert_eq!(code, 200, "still serving");
    std::fs::remove_dir_all(&dir).ok();
}

/// At most 16 jobs are queued or running at once; the 17th is refused with 429 until one finishes or is
/// cancelled.
#[test]
fn the_number_of_active_jobs_is_limited() {
    let dir = temp_dir("job-limit");
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let mut ids = Vec::new();
    for k in 0..16 {
        let (code, created) = s.post("/api/jobs", &small_train(&format!("limit-{k}"), json!({"steps": 1_000_000})));
        assert_eq!(code, 201, "{created}");
        ids.push(created["id"].as_str().expect("id").to_string());
    }
    let (code, refused) = s.post("/api/jobs", &small_train("limit-16", json!({"steps": 1_000_000})));
    assert_eq!(code, 429, "{refused}");
    assert_eq!(refused["error"], "too_many");
    assert!(refused["detail"].as_str().is_some_and(|d| d.contains("16 jobs")), "{refused}");
    // Cancelling a queued job frees its place.
    let last = ids.pop().expect("a job");
    assert_eq!(s.post(&format!("/api/jobs/{last}/cancel"), &json!({})).0, 202);
    wait_for(30, "the cancelled job to finish", || (job_state(&s, &last)["state"] == "cancelled").then_some(()));
    let (code, created) = s.post("/api/jobs", &small_train("limit-17", json!({"steps": 1_000_000})));
    assert_eq!(code, 201, "{created}");
    ids.push(created["id"].as_str().expect("id").to_string());
    for id in ids.iter().rev() {
        assert_eq!(s.post(&format!("/api/jobs/{id}/cancel"), &json!({})).0, 202);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
