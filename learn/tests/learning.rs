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

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use common::{robot, standing, template, tmpdir};
use ictrl_learn::{
    Amp, AmpConfig, Aps, Budget, Method, NetworkConfig, Ppo, RolloutEnv, StepBatch, TrainConfig, TrainEnvs, read_metrics,
    train,
};
use ictrl_sim::env::{ActionMode, Randomization, RewardConfig};

/// What the DeepMimic bandit must gain: measured 0.170 → 0.226 over the 12 iterations (margin 0.049,
/// rising every iteration, entropy 22.3 → 15.0); half the margin is asserted.
const MARGIN_DEEPMIMIC: f64 = 0.025;

/// The recipe of the one-step bandits: seed 3, no randomization, a small network (2 × 64), 32 environments ×
/// 32 steps, learning rate 1e-2, `γ = λ = 0`, no reward scaling.
fn bandit_config() -> TrainConfig {
    let mut config = TrainConfig::new("bruce");
    config.seed = 3;
    config.env.randomization = Randomization::OFF;
    config.network = NetworkConfig::new().with_hidden_size(64).with_hidden_layers(2);
    config.ppo.num_envs = 32;
    config.ppo.num_steps = 32;
    config.ppo.learning_rate = 1e-2;
    config.ppo.gamma = 0.0;
    config.ppo.gae_lambda = 0.0;
    config.ppo.norm_reward = false;
    config
}

/// The one-step bandit on BRUCE's standing reference with `method`'s action mode and reward: the episodic
/// return and the policy entropy per iteration.
fn bandit(method: Method) -> (Vec<f64>, Vec<f64>, Vec<std::collections::BTreeMap<String, f64>>) {
    let bruce = robot("bruce");
    let mut config = bandit_config();
    if method == Method::Deepmimic {
        config.env.action = ActionMode::Targets;
        config.env.rewards = RewardConfig::deepmimic();
    }
    // σ = 1 (CleanRL's initial policy, not the project default).
    config.network = config.network.with_init_log_std(0.0);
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

/// The environments of a run, recording every step's AMP transitions.
struct Recording {
    envs: TrainEnvs,
    steps: Vec<Vec<f32>>,
    actions: Vec<f32>,
}

impl RolloutEnv for Recording {
    fn num_envs(&self) -> usize {
        self.envs.num_envs()
    }
    fn actor_dim(&self) -> usize {
        self.envs.actor_dim()
    }
    fn critic_dim(&self) -> usize {
        self.envs.critic_dim()
    }
    fn dof(&self) -> usize {
        self.envs.dof()
    }
    fn actor_obs(&self) -> &[f32] {
        self.envs.actor_obs()
    }
    fn critic_obs(&self) -> &[f32] {
        self.envs.critic_obs()
    }
    fn step(&mut self, group: std::ops::Range<usize>, actions: &[f32]) -> ictrl_learn::Result<StepBatch> {
        self.actions.extend_from_slice(actions);
        let batch = self.envs.step(group, actions)?;
        self.steps.push(batch.amp_transitions.clone().expect("AMP transitions"));
        Ok(batch)
    }
}

/// The one-step bandit with AMP's reward (half the root-following task, half the discriminator's style
/// reward) where the reference is a behaviour the policy can learn: the reference transitions are what the
/// environment does under raw actions `u = 0.5 + 0.135·ε` on every joint (a bias the initial policy, whose
/// mean is ≈ 0 with the same σ, does not have). Returns the mean style reward that the run's final
/// discriminator gives the first iteration's transitions and the last iteration's, and the mean raw action of
/// the first and the last iteration.
fn amp_bandit(style_weight: f64, env_group: usize) -> ([f64; 2], [f64; 2]) {
    let bruce = robot("bruce");
    let mut config = bandit_config(); // with the project's initial σ (e^−2)
    config.ppo.env_group = env_group;
    config.env.rewards = RewardConfig::amp();
    let amp_config = AmpConfig {
        learning_rate: 1e-3,
        minibatch_size: 256,
        updates_per_iteration: 8,
        replay_size: 4096,
        style_weight,
        ..AmpConfig::default()
    };
    let tracks = vec![standing(&bruce, 2, "one-step")];
    let envs = |seed| {
        let aps = Aps::new(&[("one-step".to_string(), 2)], config.aps.clone(), 1).expect("aps");
        let mut envs = TrainEnvs::new(template("bruce"), &config.env, tracks.clone(), aps, 32, seed, 0, None).expect("envs");
        let dim = envs.enable_amp_features();
        (envs, dim)
    };
    let (mut demo, dim) = envs(config.seed + 1);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut reference = Vec::new();
    for _ in 0..16 {
        let actions: Vec<f32> = (0..32 * bruce.dof()).map(|_| 0.5 + 0.135 * Distribution::<f32>::sample(&StandardNormal, &mut rng)).collect();
        reference.extend(demo.step(0..32, &actions).expect("step").amp_transitions.expect("transitions"));
    }
    let mut envs = Recording { envs: envs(config.seed).0, steps: Vec::new(), actions: Vec::new() };
    let (da, dc) = (envs.actor_dim(), envs.critic_dim());
    let mut ppo =
        Ppo::new(config.ppo.clone(), &config.actor_config(da, bruce.dof()), &config.critic_config(dc), 3).expect("ppo");
    ppo.amp = Some(Amp::with_reference(&amp_config, &reference, dim, 3).expect("amp"));
    let cancel = AtomicBool::new(false);
    let (mut per_iteration, mut actions) = (Vec::new(), Vec::new());
    for _ in 0..12 {
        envs.steps.clear();
        envs.actions.clear();
        let stats = ppo.iterate(&mut envs, config.ppo.learning_rate, &cancel).expect("iterate").expect("not cancelled");
        let a = stats.update.amp.expect("the discriminator trained");
        assert!(a.d_reference > a.d_policy && a.loss.is_finite(), "{a:?}");
        per_iteration.push(envs.steps.concat());
        actions.push(envs.actions.iter().map(|&u| f64::from(u)).sum::<f64>() / envs.actions.len() as f64);
    }
    let amp = ppo.amp.as_ref().expect("amp");
    let style = |t: &[f32]| {
        let d = amp.discriminate(t).expect("d");
        d.iter().map(|&x| f64::from(ictrl_learn::amp::style_reward(x))).sum::<f64>() / d.len() as f64
    };
    ([style(&per_iteration[0]), style(&per_iteration[11])], [actions[0], actions[11]])
}

/// PPO on AMP's reward makes the policy's transitions look like the reference's to the discriminator trained
/// beside it, and does so because of the style reward: the same run with the style reward at weight 0 (the
/// discriminator trained all the same) does not. Measured (seed 3, `cargo test -p ictrl-learn --test learning
/// amp -- --nocapture` prints it), first → last of 12 iterations: style reward under the final discriminator
/// 0.014 → 0.619 and mean raw action 0.000 → 0.312 (the reference's 0.5); without the style reward 0.042 →
/// 0.014 and 0.000 → 0.006. About half the margins are asserted.
#[test]
fn ppo_with_amp_s_style_reward_makes_the_policy_look_like_the_reference() {
    let (style, action) = amp_bandit(0.5, 0);
    let (control, control_action) = amp_bandit(0.0, 0);
    eprintln!(
        "first → last iteration: style reward under the final discriminator, mean raw action: AMP {:.3} → {:.3}, \
         {:.3} → {:.3}; without the style reward {:.3} → {:.3}, {:.3} → {:.3}",
        style[0], style[1], action[0], action[1], control[0], control[1], control_action[0], control_action[1]
    );
    assert!(style[1] > style[0] + 0.3, "the policy should come to look like the reference: {style:?}");
    assert!(action[1] > 0.15, "the policy should move towards the reference's actions: {action:?}");
    assert!(control[1] < 0.2 && control_action[1].abs() < 0.1, "without the style reward it should not: {control:?} {control_action:?}");
}

/// The same with the rollout in groups of 8 of the 32 environments (each group's transitions, and the AMP
/// features its resets start from, are its own). Measured as above: style reward 0.000 → 0.617, mean raw
/// action 0.000 → 0.305. The same margins are asserted.
#[test]
fn ppo_with_amp_s_style_reward_does_the_same_with_the_rollout_in_groups() {
    let (style, action) = amp_bandit(0.5, 8);
    eprintln!("in groups of 8: style reward {:.3} → {:.3}, mean raw action {:.3} → {:.3}", style[0], style[1], action[0], action[1]);
    assert!(style[1] > style[0] + 0.3, "the policy should come to look like the reference: {style:?}");
    assert!(action[1] > 0.15, "the policy should move towards the reference's actions: {action:?}");
}
