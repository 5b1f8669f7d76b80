//! Fuzzing the API: structure-aware mutations of real requests (rollouts, jobs, user motions' query strings)
//! and of WebSocket control messages, against the real server. Every request is answered with a documented
//! status and an `{error, detail}` body when refused (never a 500, never a dropped connection); every WebSocket
//! message is either taken or answered with an error while the stream goes on; the server serves afterwards.
//!
//! `ICTRL_FUZZ_INPUTS=1000000 cargo test --release -p ictrl-server --test fuzz_api -- --nocapture` runs the long
//! version (default 10,000 inputs) and prints the figures.

mod common;

use std::collections::BTreeMap;
use std::time::Instant;

use common::{Server, next_json, temp_dir};
use rand::seq::IndexedRandom;
use rand::SeedableRng;
use ictrl_fuzz::mutate;
use serde_json::{Map, Value, json};
use tungstenite::Message;

type Rng64 = rand::rngs::StdRng;

/// Valid requests, as the browser and the docs send them: the seeds of the mutation.
fn rollout_seeds() -> Vec<Value> {
    vec![
        json!({"robot": "bruce", "motion": "cmu_07_01", "policy": "zero", "speed": 0.25}),
        json!({"robot": "g1", "motion": "cmu_09_01", "policy": "zero", "delta": {"legs_deg": 30.0, "torso_deg": 30.0, "arms_deg": 10.0},
               "noise_deg": 5.0, "seed": 3, "terrain": "rough", "speed": 0.25}),
        json!({"robot": "h1", "motion": "cmu_05_02", "policy": "default", "record": false, "speed": 0.25}),
    ]
}

fn job_seeds() -> Vec<Value> {
    vec![
        json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": ["cmu_07_01"], "noise_deg": [0, 5], "episodes": 1}),
        json!({"kind": "eval", "baseline": "zero", "robot": "jvrc1", "motions": "walk", "episodes": 1, "terrain": "flat"}),
        json!({"kind": "train", "robot": "bruce", "motions": ["cmu_07_01"], "steps": 2048, "envs": 4, "num_steps": 16,
               "delta": {"legs_deg": 30, "torso_deg": 30, "arms_deg": 10}, "dr": true, "rsi": 0.5}),
    ]
}

fn control_seeds() -> Vec<Value> {
    vec![
        json!({"type": "set_delta", "legs_deg": 5.0, "torso_deg": 30.0, "arms_deg": 10.0}),
        json!({"type": "set_noise", "noise_deg": 5.0}),
        json!({"type": "pause"}),
        json!({"type": "resume"}),
        json!({"type": "seek", "frame": 10}),
        json!({"type": "restart"}),
        json!({"type": "speed", "speed": 0.5}),
    ]
}

fn motion_query_seeds() -> Vec<Value> {
    vec![json!({"file_name": "walk.bvh", "text": "a walk", "category": "walk", "unit_m": 0.01, "up": "z", "skip_first_frame": true})]
}

/// A mutated request text (the project's JSON mutator, shared with the file fuzzing in `fuzz/`).
fn mutate(seeds: &[Value], rng: &mut Rng64) -> String {
    let base = seeds.choose(rng).expect("seed");
    mutate::json_text(base, seeds, rng)
}

/// The largest request body the server reads (docs/API.md, "Limits").
const MAX_BODY_BYTES: usize = 64 * 1024;

/// The largest WebSocket message a viewer may send (docs/API.md, "Limits").
const MAX_WS_MESSAGE_BYTES: usize = 64 * 1024;

/// Statuses a refused or accepted request may get (docs/API.md); anything else fails the test.
const DOCUMENTED: &[u16] = &[200, 201, 202, 204, 400, 403, 404, 409, 413, 422, 429];

fn check(k: usize, what: &str, input: &str, code: u16, body: &Value, counts: &mut BTreeMap<u16, usize>) {
    *counts.entry(code).or_default() += 1;
    assert!(DOCUMENTED.contains(&code), "input {k} ({what}): status {code} {body}\n--- input ---\n{input}");
    if code >= 400 {
        let ok = body["error"].as_str().is_some_and(|e| !e.is_empty()) && body["detail"].as_str().is_some_and(|d| !d.is_empty());
        assert!(ok, "input {k} ({what}): a refusal without {{error, detail}}: {body}\n--- input ---\n{input}");
    }
}

fn form_query(v: &Value) -> String {
    match v {
        Value::Object(map) => map
            .iter()
            .map(|(k, v)| {
                let text = match v {
                    Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                format!("{}={}", urlencode(k), urlencode(&text))
            })
            .collect::<Vec<_>>()
            .join("&"),
        other => format!("file_name={}", urlencode(&other.to_string())),
    }
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| if b.is_ascii_alphanumeric() || b"-_.".contains(&b) { (b as char).to_string() } else { format!("%{b:02X}") })
        .collect()
}

type Ws = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

fn set_read_timeout(ws: &Ws, timeout: std::time::Duration) {
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = ws.get_ref() {
        tcp.set_read_timeout(Some(timeout)).expect("read timeout");
    }
}

/// Reads every message that has arrived (each a frame, an error reply or the end of an episode), without waiting.
fn drain(ws: &mut Ws) {
    set_read_timeout(ws, std::time::Duration::from_millis(1));
    loop {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let m: Value = serde_json::from_str(&t).expect("json message");
                assert!(matches!(m["type"].as_str(), Some("frame" | "error" | "end")), "{m}");
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => break,
            Err(e) => panic!("the viewer's stream broke: {e}"),
        }
    }
    set_read_timeout(ws, std::time::Duration::from_secs(60));
}

#[test]
fn mutated_requests_and_control_messages_get_documented_answers() {
    let inputs: usize = std::env::var("ICTRL_FUZZ_INPUTS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let dir = temp_dir("fuzz-api");
    let s = Server::start(&["--checkpoints", dir.to_str().expect("utf-8")]);
    let mut rng = Rng64::seed_from_u64(2026);
    let (rollouts, jobs, controls, queries) = (rollout_seeds(), job_seeds(), control_seeds(), motion_query_seeds());
    let mut counts = BTreeMap::new();
    let started = Instant::now();

    // One long rollout whose viewer gets the mutated control messages.
    let (code, created) = s.post("/api/rollouts", &json!({"robot": "bruce", "motion": "cmu_13_29", "policy": "zero", "speed": 0.05}));
    assert_eq!(code, 201, "{created}");
    let watched = created["id"].as_str().expect("id").to_string();
    let (mut ws, _) = tungstenite::connect(s.ws_url(&format!("/api/rollouts/{watched}/ws"))).expect("connect");
    // A stream that stops answering fails the test instead of hanging it.
    set_read_timeout(&ws, std::time::Duration::from_secs(60));
    let (mut ws_sent, mut ws_oversize, mut body_oversize) = (0usize, 0usize, 0usize);

    for k in 0..inputs {
        if k > 0 && k % 100_000 == 0 {
            // A long run says how far it got.
            eprintln!("{k} of {inputs} inputs in {:.0} s, answers by status so far: {counts:?}", started.elapsed().as_secs_f64());
        }
        match k % 10 {
            0..=3 => {
                let input = mutate(&rollouts, &mut rng);
                if input.len() > MAX_BODY_BYTES {
                    // Refused with 413, possibly before the body is read (tested in tests/api.rs).
                    body_oversize += 1;
                    continue;
                }
                let (code, body) = s.post_raw("/api/rollouts", &input);
                check(k, "POST /api/rollouts", &input, code, &body, &mut counts);
                if code == 201 {
                    let id = body["id"].as_str().expect("id");
                    assert_eq!(s.delete(&format!("/api/rollouts/{id}")), 204);
                }
            }
            4..=6 => {
                let input = mutate(&jobs, &mut rng);
                if input.len() > MAX_BODY_BYTES {
                    // Refused with 413, possibly before the body is read (tested in tests/api.rs).
                    body_oversize += 1;
                    continue;
                }
                let (code, body) = s.post_raw("/api/jobs", &input);
                check(k, "POST /api/jobs", &input, code, &body, &mut counts);
                if code == 201 {
                    let id = body["id"].as_str().expect("id");
                    let (code, _) = s.post(&format!("/api/jobs/{id}/cancel"), &json!({}));
                    assert_eq!(code, 202);
                }
            }
            7 => {
                let mut q = queries[0].clone();
                mutate::json_value(&mut q, &mut rng, &queries);
                let query = form_query(&q);
                let (code, body) = s.post_bytes(&format!("/api/motions?{query}"), b"HIERARCHY\nROOT Hips\n{\n");
                check(k, "POST /api/motions", &query, code, &body, &mut counts);
                assert_ne!(code, 201, "a truncated BVH is never added: {query}");
            }
            _ => {
                let input = mutate(&controls, &mut rng);
                if input.len() > MAX_WS_MESSAGE_BYTES {
                    // Such a message closes the connection, as documented (tested in tests/api.rs); this
                    // viewer keeps its connection for the rest.
                    ws_oversize += 1;
                    continue;
                }
                ws.send(Message::Text(input.into())).expect("the viewer's socket stays open");
                ws_sent += 1;
                // A viewer reads what it is sent: one that floods messages without reading would fill both
                // directions' buffers (mutated `speed` messages make the stream fast).
                drain(&mut ws);
            }
        }
        if ws_sent > 0 && ws_sent % 200 == 0 {
            // Set the stream going again (the mutated messages may have paused, slowed or ended it) and read until
            // a frame comes; every message is a frame, an error reply or the end of an episode.
            for m in [json!({"type": "speed", "speed": 4.0}), json!({"type": "restart"}), json!({"type": "resume"})] {
                ws.send(Message::Text(m.to_string().into())).expect("send");
            }
            loop {
                let m = next_json(&mut ws);
                assert!(matches!(m["type"].as_str(), Some("frame" | "error" | "end")), "{m}");
                if m["type"] == "frame" {
                    break;
                }
            }
        }
    }
    // The viewer still gets frames after everything it sent.
    for m in [json!({"type": "speed", "speed": 4.0}), json!({"type": "restart"}), json!({"type": "resume"})] {
        ws.send(Message::Text(m.to_string().into())).expect("send");
    }
    let mut saw_frame = false;
    for _ in 0..2000 {
        if next_json(&mut ws)["type"] == "frame" {
            saw_frame = true;
            break;
        }
    }
    assert!(saw_frame, "the stream goes on after the mutated control messages");
    // No job ended in a panic (the server turns one into a failed job, which must not happen either).
    let (_, jobs) = s.get("/api/jobs");
    for job in jobs.as_array().expect("jobs") {
        if job["state"] == "failed" {
            let (_, detail) = s.get(&format!("/api/jobs/{}", job["id"].as_str().expect("id")));
            assert!(!detail["error"].as_str().unwrap_or("").contains("panicked"), "{detail}");
        }
    }
    // And the server serves as before.
    assert_eq!(s.get("/api/robots").0, 200);
    assert_eq!(s.get("/api/motions").1.as_array().map(Vec::len), Some(39));
    let summary: Map<String, Value> = counts.iter().map(|(c, n)| (c.to_string(), json!(n))).collect();
    eprintln!(
        "{inputs} mutated inputs ({ws_sent} WebSocket messages sent; over the 64 KiB limits, not sent: {body_oversize} \
         bodies, {ws_oversize} messages) in {:.1} s, answers by status: {}",
        started.elapsed().as_secs_f64(),
        Value::Object(summary)
    );
    // The mutations must reach both sides of validation, or the test measures nothing.
    assert!(counts.get(&400).copied().unwrap_or(0) > inputs / 10, "{counts:?}");
    assert!(counts.get(&201).copied().unwrap_or(0) > inputs / 200, "{counts:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
