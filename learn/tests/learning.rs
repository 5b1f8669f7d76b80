//! PPO measurably improves the return on real BRUCE physics within seconds.
//!
//! The problem is chosen so that seconds suffice: every episode is one control step from BRUCE's
//! standing reference state (a 2-frame reference, randomization off), so the return is that step's
//! tracking reward and `γ = 0` makes the advantage `r − V(s)` of a single, repeated start state — a
//! contextual bandit on the real environment, rollout, normaliser, GAE and update code. The initial
//! policy (`σ = 1`, residual `δ ⊙ tanh(u)`) jerks the joints; PPO learns to jerk less.
//!
//! Why not standing for seconds: BRUCE falls within 0.6 s under `σ = 1` residuals (any `σ > 0.1` at the
//! paper's δ), and 60k environment steps of PPO on that task (≈ 2 minutes here) do not change the return
//! measurably: shrinking `σ` by ~20× is thousands of Adam steps away. See the crate report.
//!
//! Measured (seed 3, dev profile, `cargo test -p ictrl-learn --test learning -- --nocapture` prints it): mean
//! episode return 1.121 → 1.404 over 12 iterations of 1,024 episodes, rising every iteration, while the policy
//! entropy fell 22.4 → 16.1 (first two vs last two iterations: +0.237). The test asserts +0.06.

mod common;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use common::{robot, standing, tmpdir};
use ictrl_learn::{Budget, Method, NetworkConfig, TrainConfig, read_metrics, train};
use ictrl_sim::env::{ActionMode, Randomization, RewardConfig};

/// What the DeepMimic bandit must gain: measured 0.170 → 0.226 over the 12 iterations (margin 0.049,
/// rising every iteration, entropy 22.3 → 15.0); half the margin is asserted.
const MARGIN_DEEPMIMIC: f64 = 0.025;

/// The one-step bandit on BRUCE's standing reference with `method`'s action mode and reward: the episodic
/// return and the policy entropy per iteration.
fn bandit(method: Method) -> (Vec<f64>, Vec<f64>, Vec<std::collections::BTreeMap<String, f64>>) {
    let bruce = robot("bruce");
    let mut config = TrainConfig::new("bruce");
    config.seed = 3;
    config.env.randomization = Randomization::OFF;
    if method == Method::Deepmimic {
        config.env.action = ActionMode::Targets;
        config.env.rewards = RewardConfig::deepmimic();
    }
    // σ = 1 (CleanRL's initial policy, not the project default), a small network.
    config.network = NetworkConfig::new().with_hidden_size(64).with_hidden_layers(2).with_init_log_std(0.0);
    config.ppo.num_envs = 32;
    config.ppo.num_steps = 32;
    config.ppo.learning_rate = 1e-2;
    config.ppo.gamma = 0.0;
    config.ppo.gae_lambda = 0.0;
    config.ppo.norm_reward = false;
    let iterations = 12;
    config.budget = Budget::steps(iterations * 32 * 32);
    config.checkpoint_every = 1000;

    let out = tmpdir(&format!("learning-{}", method.as_str()));
    let summary =
        train(config, vec![standing(&bruce, 2, "one-step")], &out, false, Arc::new(AtomicBool::new(false)), |_| {})
            .expect("train");
    assert_eq!(summary.iterations, iterations);
    let lines = read_metrics(&out).expect("metrics");
    let _ = std::fs::remove_dir_all(&out);
    let ret: Vec<f64> = lines.iter().map(|l| l.metrics["charts/episodic_return"]).collect();
    let entropy: Vec<f64> = lines.iter().map(|l| l.metrics["losses/entropy"]).collect();
    (ret, entropy, lines.into_iter().map(|l| l.metrics).collect())
}

fn margin(ret: &[f64]) -> f64 {
    let first = (ret[0] + ret[1]) / 2.0;
    let last = (ret[ret.len() - 2] + ret[ret.len() - 1]) / 2.0;
    last - first
}

#[test]
fn ppo_improves_the_return_on_real_physics() {
    let (ret, entropy, metrics) = bandit(Method::Ictrl);
    eprintln!("episodic return per iteration: {ret:.3?}\nentropy: {entropy:.2?}\nmargin {:.3}", margin(&ret));
    assert!(margin(&ret) > 0.06, "return should rise clearly: {ret:?}");
    assert!(entropy[entropy.len() - 1] < entropy[0] - 1.0, "exploration noise should shrink: {entropy:?}");
    assert!(metrics.iter().all(|m| m["train/living_rate"] == 1.0));
}

/// The same bandit with DeepMimic's objective: the policy's outputs are the PD targets and the return is
/// DeepMimic's reward, which PPO raises by moving the targets' noise and mean towards the reference.
#[test]
fn ppo_improves_deepmimic_s_objective_with_target_actions() {
    let (ret, entropy, metrics) = bandit(Method::Deepmimic);
    eprintln!("episodic return per iteration: {ret:.3?}\nentropy: {entropy:.2?}\nmargin {:.3}", margin(&ret));
    assert!(margin(&ret) > MARGIN_DEEPMIMIC, "return should rise clearly: {ret:?}");
    assert!(entropy[entropy.len() - 1] < entropy[0] - 1.0, "exploration noise should shrink: {entropy:?}");
    assert!(metrics.iter().all(|m| m.contains_key("reward/dm_pose") && m["reward/joint"] == 0.0), "{metrics:?}");
}
