//! Evaluation on real BRUCE physics: the zero-residual baseline stands, reports are deterministic for a
//! seed whatever the thread count, noise levels are reported separately, bad options are refused.

mod common;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use common::{quick_config, robot, standing, template, tmpdir};
use ictrl_learn::{CheckpointPolicy, EvalOptions, evaluate, evaluate_checkpoint, evaluate_zero, train};
use ictrl_sim::env::ZeroPolicy;

#[test]
fn zero_policy_stands_and_reports_per_motion_and_mean_metrics() {
    let bruce = robot("bruce");
    let tracks = vec![standing(&bruce, 90, "stand-a"), standing(&bruce, 60, "stand-b")];
    let options = EvalOptions { noise_deg: vec![0.0, 10.0], episodes: 2, seed: 3, ..EvalOptions::default() };
    let report = evaluate_zero("bruce", &tracks, &options, None).expect("eval");
    assert_eq!(report.policy, "zero");
    assert_eq!(report.levels.len(), 2);
    let clean = &report.levels[0];
    assert_eq!(clean.noise_deg, 0.0);
    assert_eq!(clean.motions.len(), 2);
    assert_eq!(clean.motions[0].motion, "stand-a");
    assert_eq!(clean.motions[0].rollouts.len(), 2);
    assert_eq!(clean.motions[0].rollouts[0].frames, 89);
    assert_eq!(clean.mean.rollouts, 4);
    assert_eq!(clean.mean.living_rate, 1.0, "PD alone holds BRUCE's standing pose: {:?}", clean.mean);
    assert_eq!(clean.mean.success_rate, 1.0);
    assert!(clean.mean.style_dist_m < 0.05, "{:?}", clean.mean);
    assert!(clean.mean.root_pos_dist_m < 0.1);
    // Without noise and randomization, repeated episodes are identical.
    assert_eq!(clean.motions[0].rollouts[0], clean.motions[0].rollouts[1]);
    // 10° of reference noise changes the rollouts.
    let noisy = &report.levels[1];
    assert_ne!(noisy.motions[0].rollouts[0], clean.motions[0].rollouts[0]);
    assert_ne!(noisy.motions[0].rollouts[0].style_dist_m, noisy.motions[0].rollouts[1].style_dist_m);
    // The mean is the mean of the per-motion summaries (equal episodes per motion).
    let avg = (noisy.motions[0].summary.style_dist_m + noisy.motions[1].summary.style_dist_m) / 2.0;
    assert!((noisy.mean.style_dist_m - avg).abs() < 1e-12);
}

#[test]
fn reports_are_deterministic_for_a_seed_whatever_the_thread_count() {
    let bruce = robot("bruce");
    let tpl = template("bruce");
    let tracks = vec![standing(&bruce, 40, "s")];
    let options = EvalOptions { noise_deg: vec![5.0], episodes: 4, seed: 9, ..EvalOptions::default() };
    let zero = ZeroPolicy { dof: bruce.dof() };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    let a = one.install(|| evaluate(&zero, &tpl, &tracks, &options)).expect("eval");
    let b = two.install(|| evaluate(&zero, &tpl, &tracks, &options)).expect("eval");
    assert_eq!(a, b);
    let c = evaluate(&zero, &tpl, &tracks, &EvalOptions { seed: 10, ..options.clone() }).expect("eval");
    assert_ne!(a, c, "another seed draws other noise");
}

#[test]
fn a_checkpoint_evaluates_like_its_loaded_policy() {
    let bruce = robot("bruce");
    let out = tmpdir("eval-ckpt");
    let tracks = vec![standing(&bruce, 40, "stand")];
    train(quick_config("bruce", 1), tracks.clone(), &out, false, Arc::new(AtomicBool::new(false)), |_| {})
        .expect("train");
    let options = EvalOptions::default();
    let report = evaluate_checkpoint(&out, &tracks, &options, None).expect("eval");
    let policy = CheckpointPolicy::load(&out).expect("policy");
    let direct = evaluate(&policy, &template("bruce"), &tracks, &options).expect("eval");
    assert_eq!(report, direct);
    assert_eq!(report.policy, policy.id());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_options_are_refused() {
    let bruce = robot("bruce");
    let tracks = vec![standing(&bruce, 30, "s")];
    let check = |options: EvalOptions, word: &str| {
        let err = evaluate_zero("bruce", &tracks, &options, None).expect_err("bad");
        assert!(err.to_string().contains(word), "'{err}' should mention '{word}'");
    };
    check(EvalOptions { episodes: 0, ..EvalOptions::default() }, "episodes");
    check(EvalOptions { noise_deg: vec![], ..EvalOptions::default() }, "noise");
    check(EvalOptions { noise_deg: vec![-1.0], ..EvalOptions::default() }, "noise");
    check(EvalOptions { noise_deg: vec![f64::NAN], ..EvalOptions::default() }, "noise");
    let mut o = EvalOptions::default();
    o.env.delta.torso_deg = -3.0;
    check(o, "torso");
    let err = evaluate_zero("bruce", &[], &EvalOptions::default(), None).expect_err("empty");
    assert!(err.to_string().contains("empty"), "{err}");
    let err = evaluate_zero("atlas2", &tracks, &EvalOptions::default(), None).expect_err("unknown robot");
    assert!(err.to_string().contains("atlas2"), "{err}");
}
