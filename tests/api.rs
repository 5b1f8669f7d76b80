//! The HTTP/WebSocket API of the real server (docs/API.md), driven as the browser does.

mod common;

use std::time::{Duration, Instant};

use common::{Server, next_json, rrd_entity_paths, temp_dir};
use serde_json::json;
use tungstenite::Message;

#[test]
fn robots_motions_and_files() {
    let s = Server::start(&[]);
    let (code, robots) = s.get("/api/robots");
    assert_eq!(code, 200);
    let names: Vec<&str> = robots.as_array().expect("list").iter().filter_map(|r| r["name"].as_str()).collect();
    assert_eq!(names, ["bruce", "h1", "g1", "atlas", "jvrc1"]);
    let (code, g1) = s.get("/api/robots/g1");
    assert_eq!(code, 200);
    assert_eq!(g1["dof"], 21);
    assert_eq!(g1["joints"].as_array().map(Vec::len), Some(21));
    let urdf_url = g1["urdf_url"].as_str().expect("urdf url").to_string();
    let (code, urdf) = s.get_bytes(&urdf_url);
    assert_eq!(code, 200);
    assert!(String::from_utf8_lossy(&urdf).contains("<robot"));
    let (code, mesh) = s.get_bytes("/api/robots/g1/files/meshes/pelvis.STL");
    assert_eq!(code, 200);
    assert!(mesh.len() > 1000);

    let (code, walks) = s.get("/api/motions?search=slow%20walk");
    assert_eq!(code, 200);
    assert_eq!(walks[0]["category"], "walk");
    let (code, dance) = s.get("/api/motions?category=dance");
    assert_eq!(code, 200);
    assert!(dance.as_array().expect("list").iter().all(|m| m["category"] == "dance"));
    let (code, clip) = s.get("/api/motions/cmu_07_01");
    assert_eq!(code, 200);
    assert_eq!(clip["id"], "cmu_07_01");
    let (code, human) = s.get("/api/motions/cmu_07_01/human?fps=10");
    assert_eq!(code, 200);
    assert_eq!(human["joints"].as_array().map(Vec::len), Some(31));
    assert!(human["frames"].as_array().map_or(0, Vec::len) > 10);
    let (code, r) = s.get("/api/references/bruce/cmu_07_01");
    assert_eq!(code, 200);
    assert_eq!(r["reference"]["joint_names"].as_array().map(Vec::len), Some(16));
    assert_eq!(r["report"]["joint_limit_violations"], 0);
    assert_eq!(s.get("/api/references/bruce/nope").0, 404);
    let (code, spec) = s.get("/api/openapi.json");
    assert_eq!(code, 200);
    assert!(spec["paths"]["/api/rollouts"].is_object(), "OpenAPI lists the rollout endpoint");
}

#[test]
fn bad_inputs_get_documented_errors_and_the_server_keeps_serving() {
    let s = Server::start(&[]);
    for (path, want) in [
        ("/api/robots/r2d2", 404),
        ("/api/motions/no_such_clip", 404),
        ("/api/motions?category=flying", 400),
        ("/api/robots/g1/files/..%2F..%2F..%2Fetc%2Fpasswd", 400),
        ("/api/robots/g1/files/meshes/none.STL", 404),
        ("/api/motions/cmu_07_01/human?fps=0", 400),
        ("/api/rollouts/r999", 404),
        ("/api/nothing", 404),
    ] {
        let (code, body) = s.get(path);
        assert_eq!(code, want, "{path}: {body}");
        assert!(body["error"].is_string() && body["detail"].is_string(), "{path}: {body}");
    }
    let base = json!({"robot": "bruce", "motion": "cmu_07_01"});
    for (patch, want) in [
        (json!({"delta": {"legs_deg": -5.0, "torso_deg": 30.0, "arms_deg": 10.0}}), 400),
        (json!({"delta": {"legs_deg": 500.0, "torso_deg": 30.0, "arms_deg": 10.0}}), 400),
        (json!({"noise_deg": -1.0}), 400),
        (json!({"speed": 1e9}), 400),
        (json!({"robot": "r2d2"}), 404),
        (json!({"motion": "nope"}), 404),
        (json!({"policy": "no_such_checkpoint"}), 404),
        (json!({"policy": "../../etc"}), 400),
        (json!({"unknown_field": 1}), 400),
    ] {
        let mut body = base.clone();
        for (k, v) in patch.as_object().expect("object") {
            body[k] = v.clone();
        }
        let (code, reply) = s.post("/api/rollouts", &body);
        assert_eq!(code, want, "{body}: {reply}");
        assert!(reply["detail"].is_string(), "{reply}");
    }
    let (code, reply) = s.post_raw("/api/rollouts", "{\"robot\": \"bruce\",");
    assert_eq!(code, 400, "{reply}");
    assert_eq!(s.post_oversize("/api/rollouts", 100_000), 413, "a body over 64 KiB is refused");
    let (code, _) = s.get("/api/robots");
    assert_eq!(code, 200, "still serving");
}

#[test]
fn rollout_streams_frames_takes_live_delta_and_records() {
    let s = Server::start(&[]);
    let (code, created) = s.post(
        "/api/rollouts",
        &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero", "speed": 4.0, "record": true,
                "delta": {"legs_deg": 30.0, "torso_deg": 30.0, "arms_deg": 10.0}}),
    );
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_str().expect("id").to_string();
    let (code, _) = s.get_bytes(&format!("/api/rollouts/{id}/recording.rrd"));
    assert_eq!(code, 409, "a recorded rollout that has not played yet is not finished (not 'not recorded')");
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{id}/ws"))).expect("connect");
    let first = next_json(&mut ws);
    assert_eq!(first["type"], "frame", "{first}");
    assert_eq!(first["exe"]["q"].as_array().map(Vec::len), Some(16));
    assert_eq!(first["ref"]["root_quat_wxyz"].as_array().map(Vec::len), Some(4));
    for key in ["reward_terms", "errors", "q_des_minus_q_ref"] {
        assert!(!first[key].is_null(), "frame has {key}");
    }
    for key in ["style_dist_m", "root_pos_dist_m", "root_rot_dist_deg", "root_ahead_m", "root_left_m"] {
        assert!(first["errors"][key].is_f64(), "frame errors have {key}: {first}");
    }
    // A bad control message gets an error reply; the stream goes on.
    ws.send(Message::Text("{\"type\": \"fly\"}".into())).expect("send");
    // Tighten δ live: later residuals respect the new bound.
    ws.send(Message::Text(json!({"type": "set_delta", "legs_deg": 2.0, "torso_deg": 2.0, "arms_deg": 1.0}).to_string().into()))
        .expect("send");
    let mut saw_error = false;
    let mut checked = 0;
    let deadline = Instant::now() + Duration::from_secs(120);
    let end = loop {
        assert!(Instant::now() < deadline, "rollout did not end");
        let m = next_json(&mut ws);
        match m["type"].as_str() {
            Some("error") => saw_error = true,
            Some("frame") if m["delta"]["legs_deg"] == 2.0 => {
                let bound = 2.0f64.to_radians() + 1e-9;
                for a in m["q_des_minus_q_ref"].as_array().expect("residual") {
                    assert!(a.as_f64().expect("number").abs() <= bound, "residual {a} beyond δ = 2°");
                }
                checked += 1;
            }
            Some("end") => break m,
            _ => {}
        }
    };
    assert!(saw_error, "bad control message was answered with an error");
    assert!(checked > 0, "saw frames after the δ change");
    for key in ["fell", "success", "style_dist_m", "root_pos_dist_m", "root_rot_dist_deg", "root_ahead_m", "root_left_m"] {
        assert!(!end["metrics"][key].is_null(), "end metrics have {key}: {end}");
    }
    // The recording is a rerun file with both robots' entities.
    let deadline = Instant::now() + Duration::from_secs(30);
    let rrd = loop {
        let (code, bytes) = s.get_bytes(&format!("/api/rollouts/{id}/recording.rrd"));
        if code == 200 {
            break bytes;
        }
        assert_eq!(code, 409, "recording not ready yet");
        assert!(Instant::now() < deadline, "recording never became ready");
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(rrd.starts_with(b"RRF2"), "rerun file magic");
    let entities = rrd_entity_paths(&rrd).expect("a decodable rerun recording");
    for e in ["/reference/links/base_link", "/executed/links/base_link", "/reference/skeleton", "/executed/skeleton",
              "/human/skeleton", "/scalars/reward/joint", "/scalars/errors/root_pos_dist_m"] {
        assert!(entities.contains(e), "recording has {e}; it has {entities:?}");
    }
    let (code, status) = s.get(&format!("/api/rollouts/{id}"));
    assert_eq!(code, 200);
    assert_eq!(status["status"]["state"], "done");
    assert_eq!(s.delete(&format!("/api/rollouts/{id}")), 204);
    assert_eq!(s.get(&format!("/api/rollouts/{id}")).0, 404);
}

/// However slow the speed (anything from 0 to 100 is accepted), a session still answers its viewer at once:
/// it waits for its next frame on its control channel. It used to sleep until the frame was due, deaf to a
/// faster speed or a stop for as long as that took, and a speed of 1e-300 made the due time overflow and killed
/// the session (found by the million-input API fuzz).
#[test]
fn a_rollout_at_a_vanishing_speed_still_answers_its_viewer() {
    let s = Server::start(&[]);
    let (code, created) =
        s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero", "speed": 1e-9}));
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_str().expect("id").to_string();
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{id}/ws"))).expect("connect");
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = ws.get_ref() {
        // A stream that stops answering fails the test instead of hanging it.
        tcp.set_read_timeout(Some(Duration::from_secs(20))).expect("read timeout");
    }
    assert_eq!(next_json(&mut ws)["type"], "frame", "the first frame is due at once");
    for speed in [1e-300, 5e-324, 4.0] {
        ws.send(Message::Text(json!({"type": "speed", "speed": speed}).to_string().into())).expect("send");
    }
    // At speed 4 the frames come 240 a second (PD alone keeps BRUCE up for more than 20 steps of this clip).
    for _ in 0..20 {
        let m = next_json(&mut ws);
        assert_eq!(m["type"], "frame", "{m}");
    }
    let (_, status) = s.get(&format!("/api/rollouts/{id}"));
    assert_eq!(status["status"]["state"], "running", "{status}");
    assert_eq!(s.delete(&format!("/api/rollouts/{id}")), 204);
}

/// Copies the shipped `bruce-walk` policy (config, README, eval, policy files) to `to`; returns the shipped folder.
fn copy_bruce_walk(to: &std::path::Path) -> std::path::PathBuf {
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../checkpoints/bruce-walk");
    std::fs::create_dir_all(to.join("policy")).expect("dir");
    for f in ["config.json", "README.md", "eval.json"] {
        std::fs::copy(shipped.join(f), to.join(f)).expect("copy");
    }
    for f in ["config.json", "actor.bpk", "normalizer.json"] {
        std::fs::copy(shipped.join("policy").join(f), to.join("policy").join(f)).expect("copy");
    }
    shipped
}

/// A robot's library policy (the checkpoint `<robot>-library`) is marked in the listing and plays when a
/// rollout names no policy; a robot without one plays the reference only.
#[test]
fn a_rollout_without_a_policy_plays_the_robot_s_library_policy() {
    let dir = temp_dir("library-default");
    copy_bruce_walk(&dir.join("bruce-library"));
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let (code, list) = s.get("/api/checkpoints");
    assert_eq!(code, 200);
    let entry = list.as_array().expect("list").iter().find(|c| c["id"] == "bruce-library").expect("listed").clone();
    assert_eq!(entry["library"], true, "{entry}");
    assert_eq!(entry["observation"], "v1", "a policy from before observation versions: {entry}");
    for (robot, expected) in [("bruce", "bruce-library"), ("g1", "zero")] {
        let (code, created) = s.post("/api/rollouts", &json!({"robot": robot, "motion": "cmu_07_01"}));
        assert_eq!(code, 201, "{created}");
        let id = created["id"].as_str().expect("id").to_string();
        let (code, status) = s.get(&format!("/api/rollouts/{id}"));
        assert_eq!(code, 200);
        assert_eq!(status["spec"]["policy"], expected, "{robot}: {status}");
        assert_eq!(s.delete(&format!("/api/rollouts/{id}")), 204);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A damaged checkpoint is the server's problem, not the request's: 500 `corrupt`, naming the file, for a
/// rollout and an evaluation; a checkpoint that is not there is 404; and resuming a run whose saved state is
/// damaged is refused instead of starting it afresh.
#[test]
fn a_damaged_checkpoint_is_a_500_naming_the_file_and_a_missing_one_a_404() {
    let dir = temp_dir("damaged-checkpoint");
    let shipped = copy_bruce_walk(&dir.join("broken"));
    let broken = dir.join("broken");
    let actor = std::fs::read(shipped.join("policy/actor.bpk")).expect("actor");
    std::fs::write(broken.join("policy/actor.bpk"), &actor[..actor.len() / 2]).expect("half an actor");
    // A run with a checkpoint whose state file is cut short.
    let run = dir.join("cut-run");
    std::fs::create_dir_all(run.join("ckpt-00000001")).expect("dir");
    std::fs::copy(shipped.join("config.json"), run.join("config.json")).expect("copy");
    std::fs::copy(shipped.join("config.json"), run.join("ckpt-00000001/config.json")).expect("copy");
    std::fs::write(run.join("ckpt-00000001/state.json"), "{\"format\": ").expect("state");
    std::fs::write(run.join("latest.json"), r#"{"checkpoint": "ckpt-00000001", "iteration": 1, "global_step": 2048}"#)
        .expect("latest");
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);

    let (code, body) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "broken"}));
    assert_eq!((code, body["error"].as_str()), (500, Some("corrupt")), "{body}");
    assert!(body["detail"].as_str().is_some_and(|d| d.contains("actor.bpk")), "{body}");
    let (code, body) = s.post("/api/jobs", &json!({"kind": "eval", "checkpoint": "broken", "motions": ["cmu_07_01"]}));
    assert_eq!((code, body["error"].as_str()), (500, Some("corrupt")), "{body}");
    let (code, body) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "absent"}));
    assert_eq!(code, 404, "{body}");
    let (code, body) = s.post(
        "/api/jobs",
        &json!({"kind": "train", "name": "cut-run", "resume": true, "robot": "bruce", "motions": ["cmu_07_01"], "steps": 1024}),
    );
    assert_eq!(code, 500, "{body}");
    assert!(body["detail"].as_str().is_some_and(|d| d.contains("state.json")), "{body}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The server's limits (docs/API.md, "Limits") hold, each with a 429 naming it, and free places are usable
/// again: rollouts held at once, viewers of one rollout, oversize WebSocket messages.
#[test]
fn rollout_and_viewer_limits_are_enforced_with_a_clear_error() {
    let s = Server::start(&[]);
    let mut ids = Vec::new();
    for _ in 0..64 {
        let (code, created) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero"}));
        assert_eq!(code, 201, "{created}");
        ids.push(created["id"].as_str().expect("id").to_string());
    }
    let (code, refused) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero"}));
    assert_eq!(code, 429, "{refused}");
    assert_eq!(refused["error"], "too_many");
    assert!(refused["detail"].as_str().is_some_and(|d| d.contains("64 rollouts")), "{refused}");
    assert_eq!(s.delete(&format!("/api/rollouts/{}", ids.pop().expect("one"))), 204);
    let (code, created) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero", "speed": 0.5}));
    assert_eq!(code, 201, "a freed place can be used: {created}");
    let id = created["id"].as_str().expect("id").to_string();

    // 64 viewers of one rollout; the 65th upgrade is refused.
    let mut viewers = Vec::new();
    for _ in 0..64 {
        let (ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{id}/ws"))).expect("a viewer");
        viewers.push(ws);
    }
    // The server counts a viewer once its stream is running: wait until every one has had a frame.
    for ws in &mut viewers {
        assert_eq!(next_json(ws)["type"], "frame");
    }
    match tungstenite::connect(s.ws_url(&format!("/api/rollouts/{id}/ws"))) {
        Err(tungstenite::Error::Http(r)) => assert_eq!(r.status().as_u16(), 429),
        other => panic!("the 65th viewer was not refused with 429: {:?}", other.map(|_| ())),
    }
    // A viewer sending an oversize message is disconnected; the others keep streaming.
    let mut rude = viewers.pop().expect("a viewer");
    let _ = rude.send(Message::Text("x".repeat(100 * 1024).into()));
    let closed = (0..10_000).any(|_| match rude.read() {
        Ok(Message::Close(_)) | Err(_) => true,
        Ok(_) => false,
    });
    assert!(closed, "a 100 KiB message closes the connection");
    assert_eq!(next_json(&mut viewers[0])["type"], "frame", "the other viewers go on");
    drop(viewers);
    for id in ids.iter().chain([&id]) {
        assert_eq!(s.delete(&format!("/api/rollouts/{id}")), 204);
    }
}

/// A CMU clip with the joints named as Mixamo does (`mixamorig:` prefix, three spine joints).
fn as_mixamo(cmu_bvh: &str) -> String {
    let rename = |name: &str| -> String {
        let new = match name {
            "LowerBack" => "Spine",
            "Spine" => "Spine1",
            "Spine1" => "Spine2",
            other => other,
        };
        format!("mixamorig:{new}")
    };
    cmu_bvh
        .lines()
        .map(|line| {
            let trimmed = line.trim_start();
            let indent = &line[..line.len() - trimmed.len()];
            match trimmed.split_once(' ') {
                Some((kind @ ("ROOT" | "JOINT"), name)) => format!("{indent}{kind} {}", rename(name.trim())),
                _ => line.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Adding a user's BVH through the API: detected, listed, retargeted with a report, played, refused when bad,
/// kept across a restart, deleted (shipped clips cannot be).
#[test]
fn a_user_motion_is_added_played_kept_across_a_restart_and_deleted() {
    let dir = temp_dir("user-motions");
    let folder = dir.to_str().expect("utf-8").to_string();
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/motions/cmu/07_01.bvh");
    let data = std::env::var_os("ICTRL_DATA").map(std::path::PathBuf::from);
    let shipped = data.map(|d| d.join("motions/cmu/07_01.bvh")).unwrap_or(shipped);
    let text = as_mixamo(&std::fs::read_to_string(&shipped).expect("shipped clip"));
    let mut s = Server::start(&["--user-motions", &folder]);

    let (code, added) = s.post_bytes("/api/motions?file_name=My%20Walk.bvh&category=walk&text=from%20Mixamo", text.as_bytes());
    assert_eq!(code, 201, "{added}");
    assert_eq!(added["motion"]["id"], "user_my_walk");
    assert_eq!(added["motion"]["user"], true);
    assert_eq!(added["import"]["settings"]["naming"], "mixamo", "{added}");
    assert_eq!(added["import"]["settings"]["skip_first_frame"], true, "{added}");
    let (_, mine) = s.get("/api/motions?user=true");
    assert_eq!(mine.as_array().map(Vec::len), Some(1), "{mine}");
    let (_, all) = s.get("/api/motions");
    assert_eq!(all.as_array().map(Vec::len), Some(40));
    let (_, found) = s.get("/api/motions?search=mixamo");
    assert_eq!(found[0]["id"], "user_my_walk", "{found}");

    let (code, report) = s.get("/api/references/h1/user_my_walk/report");
    assert_eq!(code, 200, "{report}");
    let limb = report["report"]["limb_error_mean_deg"].as_f64().expect("limb error");
    let (_, original) = s.get("/api/references/h1/cmu_07_01/report");
    let original_limb = original["report"]["limb_error_mean_deg"].as_f64().expect("limb error");
    assert!((limb - original_limb).abs() < 1.0, "renamed clip {limb}° against the original's {original_limb}°");
    assert_eq!(report["report"]["joint_limit_violations"], 0);

    // It plays like any clip.
    let (code, created) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "user_my_walk", "policy": "zero", "speed": 8.0}));
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_str().expect("id").to_string();
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{id}/ws"))).expect("connect");
    let first = next_json(&mut ws);
    assert_eq!(first["type"], "frame", "{first}");
    drop(ws);
    assert_eq!(s.delete(&format!("/api/rollouts/{id}")), 204);
    // It is evaluated like any clip (and the same evaluation of the original gives the same figures).
    let mut lengths = Vec::new();
    for motion in ["user_my_walk", "cmu_07_01"] {
        let (code, created) =
            s.post("/api/jobs", &json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": [motion]}));
        assert_eq!(code, 201, "{created}");
        let job = created["id"].as_str().expect("id").to_string();
        let deadline = Instant::now() + Duration::from_secs(120);
        let done = loop {
            let (_, j) = s.get(&format!("/api/jobs/{job}"));
            if !matches!(j["state"].as_str(), Some("queued" | "running")) {
                break j;
            }
            assert!(Instant::now() < deadline, "eval job did not end");
            std::thread::sleep(Duration::from_millis(200));
        };
        assert_eq!(done["state"], "done", "{done}");
        lengths.push(done["report"]["levels"][0]["mean"]["frames_mean"].clone());
    }
    assert_eq!(lengths[0], lengths[1], "the renamed clip is the same motion: {lengths:?}");

    // Refusals name the problem and change nothing.
    let cut: String = text.lines().take(30).collect::<Vec<_>>().join("\n");
    let (code, refused) = s.post_bytes("/api/motions?file_name=cut.bvh", cut.as_bytes());
    assert_eq!(code, 422, "{refused}");
    assert!(refused["detail"].as_str().is_some_and(|d| d.starts_with("cut.bvh: BVH line 31:")), "{refused}");
    let (code, refused) = s.post_bytes("/api/motions?file_name=x.bvh&up=w", text.as_bytes());
    assert_eq!(code, 400, "{refused}");
    let (code, refused) = s.post_bytes("/api/motions?file_name=k.bvh", text.replace("mixamorig:Head", "Kopf").as_bytes());
    assert_eq!(code, 422, "{refused}");
    assert!(refused["detail"].as_str().is_some_and(|d| d.contains("Head") && d.contains("Kopf")), "{refused}");
    assert_eq!(s.post_oversize("/api/motions?file_name=big.bvh", 32 * 1024 * 1024 + 1), 413);
    let (code, refused) = s.delete_json("/api/motions/cmu_07_01");
    assert_eq!(code, 403, "{refused}");
    assert_eq!(s.get("/api/motions").1.as_array().map(Vec::len), Some(40));

    // A restart keeps it; then it is deleted.
    assert!(s.terminate().success());
    let s = Server::start(&["--user-motions", &folder]);
    let (code, entry) = s.get("/api/motions/user_my_walk");
    assert_eq!(code, 200, "{entry}");
    assert_eq!(entry["import"]["naming"], "mixamo", "{entry}");
    let (code, human) = s.get("/api/motions/user_my_walk/human?fps=30");
    assert_eq!(code, 200);
    assert!(human["joints"].as_array().is_some_and(|j| j.iter().any(|n| n == "Spine1")), "CMU names after import");
    let (code, _) = s.delete_json("/api/motions/user_my_walk");
    assert_eq!(code, 200);
    assert_eq!(s.get("/api/motions/user_my_walk").0, 404);
    assert_eq!(s.delete_json("/api/motions/user_my_walk").0, 404);
    assert_eq!(s.get("/api/motions").1.as_array().map(Vec::len), Some(39));
    let _ = std::fs::remove_dir_all(&dir);
}
