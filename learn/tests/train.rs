//! The training loop on the real BRUCE robot with real physics: a smoke run, resume, cancel and the
//! errors bad options give.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use common::{quick_config, robot, standing, tmpdir};
use ictrl_learn::checkpoint::{self, LATEST_FILE};
use ictrl_learn::{Budget, CheckpointPolicy, StopReason, read_metrics, train};
use ictrl_sim::env::{ObsLayout, Policy};

fn no_cancel() -> Arc<AtomicBool> {
    Arc::new(AtomicBool::new(false))
}

#[test]
fn smoke_two_iterations_log_every_metric_and_write_a_loadable_checkpoint() {
    let bruce = robot("bruce");
    let out = tmpdir("smoke");
    let mut logs = Vec::new();
    let summary = train(quick_config("bruce", 2), vec![standing(&bruce, 12, "stand")], &out, false, no_cancel(), |l| {
        logs.push(l.clone())
    })
    .expect("train");
    assert_eq!(summary.stop, StopReason::Budget);
    assert_eq!(summary.iterations, 2);
    assert_eq!(summary.global_step, 2 * 8 * 16);
    assert!(summary.sps > 0.0);
    assert_eq!(logs.len(), 2);
    assert_eq!(logs[1].global_step, 256);
    assert_eq!(logs[0].aps.len(), 1);
    assert!(logs.iter().all(|l| l.checkpoint.is_some()), "checkpoint_every = 1");

    let lines = read_metrics(&out).expect("metrics");
    assert_eq!(lines.iter().map(|l| l.iteration).collect::<Vec<_>>(), vec![1, 2]);
    let m = &lines[1].metrics;
    for key in [
        "charts/SPS",
        "charts/learning_rate",
        "losses/policy_loss",
        "losses/value_loss",
        "losses/entropy",
        "losses/approx_kl",
        "losses/clipfrac",
        "losses/explained_variance",
        "reward/total",
        "train/episodes",
        "aps/completions",
        "aps/envs_on_uncompleted",
        "perf/rollout_s",
        "perf/learner_s",
    ] {
        let v = m.get(key).unwrap_or_else(|| panic!("metric {key} missing: {m:?}"));
        assert!(v.is_finite(), "{key} = {v}");
    }
    // Every I-CTRL term is logged; DeepMimic's (unused here) are not.
    for term in &ictrl_sim::env::rewards::TERMS {
        let logged = m.contains_key(&format!("reward/{}", term.name));
        assert_eq!(logged, !term.optional, "reward/{} logged: {logged}", term.name);
    }
    // 12-frame clips end every 11 steps: episodes finished and were logged.
    let finished: f64 = lines.iter().map(|l| l.metrics["train/episodes"]).sum();
    assert!(finished > 0.0);
    assert!(lines.iter().any(|l| l.metrics.contains_key("charts/episodic_return")));

    let info = checkpoint::describe(&out).expect("describe");
    assert_eq!((info.robot.as_str(), info.iteration, info.global_step), ("bruce", 2, 256));
    assert_eq!(info.motions, vec!["stand".to_string()]);

    // The inference export loads and acts like a Policy, and knows the physics it was trained in.
    let mut policy = CheckpointPolicy::load(&out).expect("policy");
    assert_eq!(policy.robot(), "bruce");
    assert_eq!(policy.solver(), Some(bruce.config.solver()));
    assert_eq!(policy.config().iteration, 2);
    policy.check_robot("bruce", bruce.dof()).expect("fits bruce");
    let u = policy.act(&vec![0.0; ObsLayout::actor(policy.observation().expect("a checkpoint knows its observation"), bruce.dof()).size()]);
    assert_eq!(u.len(), bruce.dof());
    assert!(u.iter().all(|x| x.is_finite()));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_minutes_budget_stops_after_the_iteration_that_crosses_it() {
    let bruce = robot("bruce");
    let out = tmpdir("minutes");
    let mut config = quick_config("bruce", 1);
    config.budget = Budget::minutes(1e-4); // 6 ms: less than one iteration
    let summary = train(config, vec![standing(&bruce, 30, "stand")], &out, false, no_cancel(), |_| {}).expect("train");
    assert_eq!((summary.stop, summary.iterations), (StopReason::Budget, 1));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn resume_continues_steps_metrics_and_the_scheduler() {
    let bruce = robot("bruce");
    let tracks = || vec![standing(&bruce, 40, "short"), standing(&bruce, 90, "long")];
    let out = tmpdir("resume");
    let first = train(quick_config("bruce", 3), tracks(), &out, false, no_cancel(), |_| {}).expect("first call");
    assert_eq!(first.global_step, 3 * 128);
    let saved = checkpoint::load(&out).expect("checkpoint");
    assert_eq!(saved.state.iteration, 3);
    assert_eq!(saved.state.global_step, 384);

    // Resuming with the same budget does nothing.
    let again =
        train(quick_config("bruce", 3), tracks(), &out, true, no_cancel(), |_| panic!("no iteration")).expect("noop");
    assert_eq!((again.iterations, again.global_step), (3, 384));

    // Resuming with a larger budget continues the counters and the APS state; the redraw rule may be added.
    assert!(!saved.state.aps.config.redraw_on_failure);
    let mut more = quick_config("bruce", 5);
    (more.aps.redraw_on_failure, more.aps.recompute_all) = (true, true);
    let mut logs = Vec::new();
    let second = train(more, tracks(), &out, true, no_cancel(), |l| logs.push(l.clone())).expect("resume");
    assert_eq!(second.iterations, 5);
    assert_eq!(second.global_step, 5 * 128);
    assert_eq!(logs.first().map(|l| (l.iteration, l.global_step)), Some((4, 512)));
    for (before, after) in saved.state.aps.motions.iter().zip(&logs[0].aps) {
        assert_eq!(before.motion, after.motion);
        assert!(after.completions >= before.completions, "N never goes back: {before:?} → {after:?}");
        assert!(after.start_frame <= before.start_frame || after.completions > before.completions);
    }
    let lines = read_metrics(&out).expect("metrics");
    assert_eq!(lines.iter().map(|l| l.iteration).collect::<Vec<_>>(), vec![1, 2, 3, 4, 5]);
    let resumed = checkpoint::load(&out).expect("checkpoint");
    assert!(resumed.state.episodes_started > saved.state.episodes_started);
    assert!(resumed.state.aps.config.redraw_on_failure && resumed.state.aps.config.recompute_all);
    assert!(resumed.config.aps.redraw_on_failure, "the run's config records it");
    assert!(resumed.state.elapsed_s > saved.state.elapsed_s);
    // Only the newest `keep_checkpoints` (2) complete checkpoints remain, and no staging leftovers.
    let mut dirs: Vec<String> = std::fs::read_dir(&out)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("ckpt-"))
        .collect();
    dirs.sort();
    assert_eq!(dirs, vec!["ckpt-00000004", "ckpt-00000005"]);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn cancel_stops_within_an_iteration_and_keeps_a_checkpoint() {
    let bruce = robot("bruce");
    let out = tmpdir("cancel");
    let cancel = no_cancel();
    let flag = cancel.clone();
    let mut config = quick_config("bruce", 1000);
    config.checkpoint_every = 100;
    let summary = train(config, vec![standing(&bruce, 120, "stand")], &out, false, cancel, |l| {
        if l.iteration == 2 {
            flag.store(true, Ordering::Relaxed);
        }
    })
    .expect("train");
    assert_eq!(summary.stop, StopReason::Cancelled);
    assert_eq!(summary.iterations, 2);
    let latest = checkpoint::read_latest(&out).expect("latest").expect("a checkpoint");
    assert_eq!(latest.iteration, 2);
    assert_eq!(summary.checkpoint, Some(out.join(&latest.checkpoint)));

    // Raised before the first iteration: no training, but still a (untrained) checkpoint to resume from.
    let out0 = tmpdir("cancel0");
    let summary = train(
        quick_config("bruce", 10),
        vec![standing(&bruce, 60, "stand")],
        &out0,
        false,
        Arc::new(AtomicBool::new(true)),
        |_| {},
    )
    .expect("train");
    assert_eq!((summary.stop, summary.iterations), (StopReason::Cancelled, 0));
    assert!(out0.join(LATEST_FILE).is_file());
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&out0);
}

/// Runs `train` expecting an error whose message contains every word of `words`.
fn expect_error(
    config: ictrl_learn::TrainConfig,
    tracks: Vec<Arc<ictrl_sim::env::Track>>,
    resume: bool,
    words: &[&str],
) {
    let out = tmpdir(&format!("bad-{}", words.join("-").replace(' ', "_")));
    let err = train(config, tracks, &out, resume, no_cancel(), |_| {}).expect_err("should fail");
    let msg = err.to_string();
    for w in words {
        assert!(msg.contains(w), "error '{msg}' should mention '{w}'");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_options_give_clear_errors() {
    let bruce = robot("bruce");
    let g1 = robot("g1");
    let track = || vec![standing(&bruce, 30, "stand")];

    let mut c = quick_config("bruce", 1);
    c.env.delta.legs_deg = -5.0;
    expect_error(c, track(), false, &["delta", "legs"]);

    let mut c = quick_config("bruce", 1);
    c.env.delta.arms_deg = f64::NAN;
    expect_error(c, track(), false, &["delta", "arms"]);

    let mut c = quick_config("bruce", 1);
    c.ppo.learning_rate = f64::NAN;
    expect_error(c, track(), false, &["learning_rate"]);

    let mut c = quick_config("bruce", 1);
    c.ppo.num_envs = 0;
    expect_error(c, track(), false, &["num_envs"]);

    let mut c = quick_config("bruce", 1);
    c.ppo.num_minibatches = 10_000;
    expect_error(c, track(), false, &["num_minibatches"]);

    let mut c = quick_config("bruce", 1);
    c.budget = Budget::default();
    expect_error(c, track(), false, &["budget"]);

    let mut c = quick_config("bruce", 1);
    c.budget = Budget::minutes(-1.0);
    expect_error(c, track(), false, &["minutes"]);

    expect_error(quick_config("bruce", 1), Vec::new(), false, &["track list is empty"]);
    expect_error(quick_config("bruce", 1), vec![standing(&g1, 30, "g1-stand")], false, &["g1-stand", "g1", "bruce"]);
    expect_error(quick_config("nao", 1), vec![standing(&bruce, 30, "stand")], false, &["bruce", "nao"]);

    let mut nao = (*standing(&bruce, 30, "stand")).clone();
    nao.robot = "nao".into();
    expect_error(quick_config("nao", 1), vec![Arc::new(nao)], false, &["unknown robot", "nao"]);

    let mut c = quick_config("bruce", 1);
    c.motions = vec!["walk".into()];
    expect_error(c, track(), false, &["walk", "stand"]);

    expect_error(quick_config("bruce", 1), track(), true, &["no checkpoint"]);

    // A second fresh run into a run directory is refused; resuming it with other motions too.
    let out = tmpdir("occupied");
    train(quick_config("bruce", 1), track(), &out, false, no_cancel(), |_| {}).expect("first run");
    let err = train(quick_config("bruce", 1), track(), &out, false, no_cancel(), |_| {}).expect_err("occupied");
    assert!(err.to_string().contains("already holds a run"), "{err}");
    let err = train(quick_config("bruce", 2), vec![standing(&bruce, 30, "other")], &out, true, no_cancel(), |_| {})
        .expect_err("other motions");
    assert!(err.to_string().contains("other"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A run killed before its first checkpoint leaves a run directory with log lines and nothing to resume:
/// both a resume and a fresh start run it again, and the log holds only the new run's iterations.
#[test]
fn a_run_killed_before_its_first_checkpoint_can_be_started_again() {
    let bruce = robot("bruce");
    let track = || vec![standing(&bruce, 30, "stand")];
    let done = tmpdir("killed-source");
    train(quick_config("bruce", 2), track(), &done, false, no_cancel(), |_| {}).expect("a run");
    for resume in [true, false] {
        let out = tmpdir(if resume { "killed-resume" } else { "killed-fresh" });
        std::fs::create_dir_all(&out).expect("dir");
        // What `kill -9` before the first checkpoint leaves: the metrics of the iterations logged so far.
        std::fs::copy(done.join(ictrl_learn::METRICS_FILE), out.join(ictrl_learn::METRICS_FILE)).expect("copy");
        let summary = train(quick_config("bruce", 3), track(), &out, resume, no_cancel(), |_| {}).expect("runs again");
        assert_eq!(summary.iterations, 3, "resume = {resume}");
        let lines = ictrl_learn::read_metrics(&out).expect("metrics");
        assert_eq!(lines.iter().map(|l| l.iteration).collect::<Vec<_>>(), vec![1, 2, 3], "resume = {resume}");
        let _ = std::fs::remove_dir_all(&out);
    }
    let _ = std::fs::remove_dir_all(&done);
}

/// Two runs with the same seed on one machine are identical: every logged number but the timings, and the
/// policy's weights to the bit (the actor and critic train on two threads, each deterministic).
#[test]
fn the_same_seed_gives_an_identical_run() {
    let bruce = robot("bruce");
    let run = |name: &str| {
        let out = tmpdir(name);
        let mut config = quick_config("bruce", 3);
        config.env.randomization = ictrl_sim::env::Randomization::default();
        train(config, vec![standing(&bruce, 30, "stand")], &out, false, no_cancel(), |_| {}).expect("train");
        let metrics: Vec<Vec<(String, u64)>> = read_metrics(&out)
            .expect("metrics")
            .into_iter()
            .map(|l| {
                l.metrics
                    .into_iter()
                    .filter(|(k, _)| !k.starts_with("perf/") && k != "charts/SPS")
                    .map(|(k, v)| (k, v.to_bits()))
                    .collect()
            })
            .collect();
        // The weights, through the policy's actions on fixed observations (the record files also hold
        // parameter ids, which are random).
        let mut policy = CheckpointPolicy::load(&out).expect("policy");
        let obs: Vec<f32> = (0..policy.obs_dim() * 4).map(|i| (i as f32 * 0.37).sin()).collect();
        let actions: Vec<u32> = policy.act_batch(&obs).expect("batch").iter().map(|a| a.to_bits()).collect();
        let one: Vec<u32> = policy.act(&obs[..policy.obs_dim()]).iter().map(|a| a.to_bits()).collect();
        let _ = std::fs::remove_dir_all(&out);
        (metrics, [actions, one].concat())
    };
    let (a, b) = (run("same-seed-a"), run("same-seed-b"));
    assert_eq!(a.0.len(), 3);
    assert!(a.0[2].iter().any(|(k, _)| k == "losses/policy_loss"), "the update ran");
    assert!(a.0 == b.0, "every metric identical to the bit");
    assert!(a.1 == b.1, "identical weights");
}

/// An AMP run keeps its discriminator across calls: each checkpoint holds it, its optimizer and its stream;
/// a resumed run continues with them; one whose discriminator file is gone is refused with the file named.
#[test]
fn an_amp_run_resumes_with_its_discriminator() {
    let bruce = robot("bruce");
    let tracks = || vec![standing(&bruce, 40, "short")];
    let out = tmpdir("amp-resume");
    let mut config = quick_config("bruce", 2);
    config.env.action = ictrl_sim::env::ActionMode::Targets;
    config.env.rewards = ictrl_sim::env::RewardConfig::amp();
    config.amp = Some(ictrl_learn::AmpConfig { minibatch_size: 64, replay_size: 256, ..Default::default() });
    let first = train(config.clone(), tracks(), &out, false, no_cancel(), |_| {}).expect("first call");
    assert_eq!(first.iterations, 2);
    let saved = checkpoint::load(&out).expect("checkpoint");
    assert_eq!(saved.config.method(), ictrl_learn::Method::Amp);
    let amp_state = saved.state.amp.clone().expect("the discriminator's state");
    assert_eq!(amp_state.updates, 2 * 4, "four minibatches per iteration");
    for file in ["discriminator.bpk", "discriminator-optimizer.bpk"] {
        assert!(saved.dir.join(file).is_file(), "{file}");
    }
    let policy = CheckpointPolicy::load(&saved.dir.join("policy")).expect("policy");
    assert_eq!(policy.config().method(), ictrl_learn::Method::Amp);

    let mut logs = Vec::new();
    config.budget = Budget::steps(3 * 128);
    train(config.clone(), tracks(), &out, true, no_cancel(), |l| logs.push(l.clone())).expect("resume");
    assert_eq!(logs.len(), 1);
    let m = &logs[0].metrics;
    for key in ["amp/loss", "amp/grad_penalty", "amp/d_reference", "amp/d_policy", "reward/amp_style", "reward/root_follow"] {
        assert!(m.get(key).is_some_and(|v| v.is_finite()), "{key} in {m:?}");
    }
    assert_eq!(checkpoint::load(&out).expect("checkpoint").state.amp.map(|a| a.updates), Some(3 * 4));

    let latest = checkpoint::load(&out).expect("checkpoint").dir;
    std::fs::remove_file(latest.join("discriminator.bpk")).expect("remove");
    config.budget = Budget::steps(4 * 128);
    let err = train(config, tracks(), &out, true, no_cancel(), |_| {}).expect_err("no discriminator");
    assert!(err.to_string().contains("discriminator.bpk"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
