//! Crash safety of training: `ictrl train` killed with SIGKILL at random moments, checkpoints written every
//! iteration (so many kills land during a checkpoint write). After every kill the run's latest checkpoint
//! must load, at most one checkpoint interval of logged work may be lost, and `--resume` must continue it.
//!
//! `ICTRL_CRASH_TRIALS=N cargo test --release -p ictrl-server --test crash -- --nocapture` runs N kills and
//! prints the figures (the test command runs 6).

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};

mod common;

fn train(run: &Path, resume: bool, steps: u64) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ictrl"));
    cmd.args(["train", "--robot", "bruce", "--motions", "cmu_07_01", "--envs", "4", "--no-dr", "--seed", "5"])
        .args(["--checkpoint-every", "1", "--keep-checkpoints", "2", "--steps", &steps.to_string()])
        .arg("--out")
        .arg(run)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if resume {
        cmd.arg("--resume");
    }
    cmd.spawn().expect("start ictrl train")
}

/// Iterations logged in `metrics.jsonl` (whole lines only).
fn last_logged(run: &Path) -> u64 {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap_or_default();
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["iteration"].as_u64())
        .max()
        .unwrap_or(0)
}

/// Checkpoints (or files) that process `pid` left staged, i.e. was killed while writing.
fn staged_by(run: &Path, pid: u32) -> usize {
    let tag = format!(".tmp-{pid}-");
    std::fs::read_dir(run).map_or(0, |d| d.flatten().filter(|e| e.file_name().to_string_lossy().contains(&tag)).count())
}

#[test]
fn training_killed_at_random_moments_always_resumes_from_a_readable_checkpoint() {
    let trials: usize = std::env::var("ICTRL_CRASH_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(6);
    let run = common::temp_dir("crash").join("run");
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let (mut mid_write, mut before_first, mut max_lost) = (0usize, 0usize, 0u64);
    let started = Instant::now();
    for trial in 0..trials {
        let resume = run.join("latest.json").is_file();
        let mut child = train(&run, resume, u64::MAX / 2);
        // The first kill of a fresh run may come before its first checkpoint.
        let delay = if trial == 0 { rng.random_range(0.2..1.5) } else { rng.random_range(0.5..4.0) };
        std::thread::sleep(Duration::from_secs_f64(delay));
        if let Some(status) = child.try_wait().expect("poll") {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().expect("stderr"), &mut err).expect("read");
            panic!("trial {trial}: the run stopped by itself ({status}) before the kill: {err}");
        }
        let pid = child.id();
        child.kill().expect("SIGKILL");
        child.wait().expect("reap");
        if staged_by(&run, pid) > 0 {
            mid_write += 1;
        }
        let logged = last_logged(&run);
        if !run.join("latest.json").is_file() {
            before_first += 1;
            assert!(logged <= 1, "trial {trial}: {logged} iterations logged but no checkpoint (one per iteration)");
            continue;
        }
        let ckpt = ictrl_learn::checkpoint::load(&run)
            .unwrap_or_else(|e| panic!("trial {trial}: the latest checkpoint does not load: {e}"));
        ictrl_learn::CheckpointPolicy::load(&run).unwrap_or_else(|e| panic!("trial {trial}: its policy does not load: {e}"));
        let lost = logged.saturating_sub(ckpt.state.iteration);
        max_lost = max_lost.max(lost);
        assert!(lost <= 1, "trial {trial}: {lost} logged iterations after the checkpoint (one interval is 1)");
    }
    // A last resume runs to its budget and exits cleanly, its log one line per iteration.
    let at = ictrl_learn::checkpoint::load(&run).map_or(0, |c| c.state.global_step);
    let out = train(&run, run.join("latest.json").is_file(), at + 512).wait_with_output().expect("final resume");
    assert!(out.status.success(), "the final resume failed: {}", String::from_utf8_lossy(&out.stderr));
    let lines = ictrl_learn::read_metrics(&run).expect("metrics readable after every crash");
    let iterations: Vec<u64> = lines.iter().map(|l| l.iteration).collect();
    assert_eq!(iterations, (1..=iterations.len() as u64).collect::<Vec<_>>(), "each iteration logged once");
    println!(
        "crash test: {trials} kills in {:.0} s; {before_first} before the first checkpoint, {mid_write} left a \
         checkpoint staged mid-write; every latest checkpoint loaded; at most {max_lost} logged iteration(s) lost; \
         the run resumed each time and ends at iteration {}",
        started.elapsed().as_secs_f64(),
        iterations.len()
    );
    let _ = std::fs::remove_dir_all(run.parent().expect("temp dir"));
}

/// The server killed with SIGKILL while a training job runs: after a restart the run is listed with a readable
/// checkpoint and continues through the API (`resume: true`) to its budget.
#[test]
fn a_server_killed_during_a_training_job_resumes_it_through_the_api() {
    let dir = common::temp_dir("crash-server");
    let folder = dir.to_str().expect("utf-8").to_string();
    let mut s = common::Server::start(&["--checkpoints", &folder]);
    let spec = serde_json::json!({"kind": "train", "robot": "bruce", "motions": ["cmu_07_01"], "steps": 100_000_000u64,
        "name": "crashy", "envs": 4, "num_steps": 16, "checkpoint_every": 1, "dr": false, "seed": 5});
    let (code, created) = s.post("/api/jobs", &spec);
    assert_eq!(code, 201, "{created}");
    let run = dir.join("crashy");
    let saved = |run: &Path| ictrl_learn::checkpoint::load(run).map(|c| c.state).ok();
    common::wait_for(300, "three checkpointed iterations", || saved(&run).filter(|st| st.iteration >= 3));
    s.kill();
    let state = saved(&run).expect("the latest checkpoint loads after the kill");
    ictrl_learn::CheckpointPolicy::load(&run).expect("its policy loads");
    let lost = last_logged(&run).saturating_sub(state.iteration);
    assert!(lost <= 1, "{lost} logged iterations after the checkpoint (one interval is 1)");

    let s = common::Server::start(&["--checkpoints", &folder]);
    let (_, list) = s.get("/api/checkpoints");
    let entry = list.as_array().expect("list").iter().find(|c| c["id"] == "crashy").cloned().expect("the run is listed");
    assert_eq!(entry["iteration"], state.iteration, "{entry}");
    let mut resume = spec.clone();
    resume["resume"] = serde_json::json!(true);
    resume["steps"] = serde_json::json!(state.global_step + 2 * 64);
    let (code, created) = s.post("/api/jobs", &resume);
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_str().expect("id").to_string();
    let job = common::wait_for(300, "the resumed job to end", || {
        let (_, j) = s.get(&format!("/api/jobs/{id}"));
        (!matches!(j["state"].as_str(), Some("queued" | "running"))).then_some(j)
    });
    assert_eq!(job["state"], "done", "{job}");
    let end = saved(&run).expect("checkpoint after the resume");
    assert_eq!(end.iteration, state.iteration + 2, "continued from the saved iteration");
    let lines = ictrl_learn::read_metrics(&run).expect("metrics readable");
    let iterations: Vec<u64> = lines.iter().map(|l| l.iteration).collect();
    assert_eq!(iterations, (1..=end.iteration).collect::<Vec<_>>(), "each iteration logged once across the crash");
    let _ = std::fs::remove_dir_all(&dir);
}
