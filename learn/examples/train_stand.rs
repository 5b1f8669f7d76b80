//! Trains on a standing reference and prints the metrics per iteration, then benchmarks the policy
//! (throughput and sanity check):
//! `cargo run --release -p ictrl-learn --example train_stand -- [robot] [iterations] [num_envs] [num_steps] [epochs] [minibatches] [dr 0|1]`
//! (defaults: bruce 10 32 64 4 4 0). Environment knobs for experiments: `HIDDEN`, `LAYERS`, `LR`,
//! `LOGSTD` (initial log σ), `OGAIN` (initial policy output gain), `SEED`, `TKL` (`none` or a target KL),
//! `DELTA` (δ in degrees for every group), `DELTA_ARMS_ONLY` (δ for the arms, 0 elsewhere), `CLIPV` and
//! `NORMR` (0/1), `GAMMA`, `LAMBDA`, `FRAMES` (reference length), `TERMS` (print reward terms), `KEEP`
//! (keep the run directory).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ictrl_learn::{Budget, TrainConfig, train};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{Randomization, Track};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, d: &str| args.get(i).cloned().unwrap_or_else(|| d.to_string());
    let robot_name = arg(0, "bruce");
    let iterations: u64 = arg(1, "10").parse()?;
    let mut config = TrainConfig::new(&robot_name);
    let mut frames = 240usize;
    config.ppo.num_envs = arg(2, "32").parse()?;
    config.ppo.num_steps = arg(3, "64").parse()?;
    config.ppo.update_epochs = arg(4, "4").parse()?;
    config.ppo.num_minibatches = arg(5, "4").parse()?;
    if arg(6, "0") == "0" {
        config.env.randomization = Randomization::OFF;
    }
    let env = |k: &str| std::env::var(k).ok();
    if let Some(v) = env("HIDDEN") {
        config.network.hidden_size = v.parse()?;
    }
    if let Some(v) = env("LAYERS") {
        config.network.hidden_layers = v.parse()?;
    }
    if let Some(v) = env("LR") {
        config.ppo.learning_rate = v.parse()?;
    }
    if let Some(v) = env("LOGSTD") {
        config.network.init_log_std = v.parse()?;
    }
    if let Some(v) = env("OGAIN") {
        config.network.actor_output_gain = v.parse()?;
    }
    if let Some(v) = env("SEED") {
        config.seed = v.parse()?;
    }
    if let Some(v) = env("TKL") {
        config.ppo.target_kl = v.parse().ok();
    }
    if let Some(v) = env("DELTA") {
        let d: f64 = v.parse()?;
        config.env.delta = ictrl_sim::env::Delta { legs_deg: d, torso_deg: d, arms_deg: d };
    }
    if let Some(v) = env("DELTA_ARMS_ONLY") {
        config.env.delta = ictrl_sim::env::Delta { legs_deg: 0.0, torso_deg: 0.0, arms_deg: v.parse()? };
    }
    if let Some(v) = env("CLIPV") {
        config.ppo.clip_vloss = v == "1";
    }
    if let Some(v) = env("NORMR") {
        config.ppo.norm_reward = v == "1";
    }
    if let Some(v) = env("GAMMA") {
        config.ppo.gamma = v.parse()?;
    }
    if let Some(v) = env("LAMBDA") {
        config.ppo.gae_lambda = v.parse()?;
    }
    if let Some(v) = env("FRAMES") {
        frames = v.parse()?;
    }
    config.budget = Budget::steps(iterations * config.ppo.batch_size() as u64);
    config.checkpoint_every = 1000;
    let robot = Robot::load(&DataDir::resolve(None)?, &robot_name)?;
    let track = Arc::new(Track::standing(&robot, frames, 1.0 / 60.0)?);
    let out = std::env::temp_dir().join(format!("ictrl-train-stand-{}", std::process::id()));
    let summary = train(config, vec![track], &out, false, Arc::new(AtomicBool::new(false)), |log| {
        let m = |k: &str| log.metrics.get(k).copied().unwrap_or(f64::NAN);
        println!(
            "it {:3} step {:7} SPS {:6.0} rollout {:5.2}s (env {:5.2} inf {:5.2}) learner {:5.2}s | ret {:8.2} len {:6.1} live {:.2} | r/step {:.3} pg {:+.4} v {:.4} kl {:.4} clip {:.3} ev {:+.3} ent {:.2} gn {:.2} ep {} ms/mb {:.0}",
            log.iteration,
            log.global_step,
            m("charts/SPS"),
            m("perf/rollout_s"),
            m("perf/env_s"),
            m("perf/inference_s"),
            m("perf/learner_s"),
            m("charts/episodic_return"),
            m("charts/episodic_length"),
            m("train/living_rate"),
            m("reward/total"),
            m("losses/policy_loss"),
            m("losses/value_loss"),
            m("losses/approx_kl"),
            m("losses/clipfrac"),
            m("losses/explained_variance"),
            m("losses/entropy"),
            m("losses/grad_norm"),
            m("losses/epochs"),
            m("perf/learner_ms_per_minibatch"),
        );
        if std::env::var("TERMS").is_ok() {
            let t: Vec<String> = ictrl_sim::env::RewardTerms::names()
                .map(|n| format!("{n} {:.3}", m(&format!("reward/{n}"))))
                .collect();
            println!("   {}", t.join(" "));
        }
    })?;
    println!(
        "done: {} steps, {:.0} env-steps/s end to end, checkpoint {:?}",
        summary.global_step, summary.sps, summary.checkpoint
    );
    let bench = ictrl_learn::bench_policy(&out)?;
    println!("{bench:#?}");
    if std::env::var("KEEP").is_ok() {
        println!("kept {}", out.display());
    } else {
        std::fs::remove_dir_all(&out)?;
    }
    Ok(())
}
