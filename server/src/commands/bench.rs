//! `ictrl bench ...`: throughput figures.

use std::sync::Arc;

use anyhow::{Result, bail};
use ictrl_robots::DataDir;
use ictrl_sim::physics::RobotTemplate;

use crate::cli::SolverArgs;

/// Checks the common benchmark options and loads the robot.
fn prepare(
    data: &DataDir,
    robot: &str,
    envs: usize,
    seconds: f64,
    solver: &SolverArgs,
) -> Result<(f64, Arc<RobotTemplate>)> {
    if envs == 0 {
        bail!("--envs must be at least 1");
    }
    let seconds = super::positive("seconds", seconds)?;
    warn_if_debug();
    let robot = super::load_robot(data, robot, solver)?;
    Ok((seconds, Arc::new(RobotTemplate::new(robot)?)))
}

/// Benchmarks of a debug build say little; say so.
pub fn warn_if_debug() {
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; measure with `cargo run --release -- bench ...`");
    }
}

pub fn sim(data: &DataDir, robot: &str, envs: usize, seconds: f64, solver: &SolverArgs, json: bool) -> Result<()> {
    let (seconds, template) = prepare(data, robot, envs, seconds, solver)?;
    let report = ictrl_sim::bench_sim(&template, envs, seconds)?;
    if json {
        return super::print_json(&report);
    }
    println!(
        "{}: {} envs on {} threads: {:.0} physics steps/s ({:.0} per core)",
        report.robot, report.envs, report.threads, report.sim_steps_per_s, report.sim_steps_per_s_per_core
    );
    Ok(())
}

pub fn env(
    data: &DataDir,
    robot: &str,
    motion: &str,
    envs: usize,
    seconds: f64,
    solver: &SolverArgs,
    json: bool,
) -> Result<()> {
    let (seconds, template) = prepare(data, robot, envs, seconds, solver)?;
    let robot = template.robot.clone();
    let store = crate::references::ReferenceStore::new(Arc::new(ictrl_motions::MotionLibrary::load(&data.motions_dir())?))?;
    let track = store.get(&robot, motion)?.track.clone();
    let report = ictrl_sim::env::bench_env(&template, track, envs, seconds)?;
    if json {
        return super::print_json(&report);
    }
    println!(
        "{} on {}: {} envs on {} threads: {:.0} env steps/s ({:.0} per core), {} resets",
        report.robot, report.motion, report.envs, report.threads, report.env_steps_per_s, report.env_steps_per_s_per_core, report.resets
    );
    Ok(())
}

/// `ictrl bench train`: PPO iterations end to end against the environments alone. `recipe` is
/// `[envs, update_epochs, num_minibatches]`, each defaulting to the training default.
pub fn train(
    data: &DataDir,
    robot: &str,
    motions: &str,
    recipe: [Option<usize>; 3],
    iterations: usize,
    json: bool,
) -> Result<()> {
    warn_if_debug();
    let robot = ictrl_robots::Robot::load(data, robot)?;
    let ids: Vec<String> = motions.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
    if ids.is_empty() {
        bail!("--motions names no motion");
    }
    let tracks = super::train::tracks(data, &robot, &ids)?;
    let mut config = ictrl_learn::TrainConfig::new(robot.name());
    let [envs, epochs, minibatches] = recipe;
    for (flag, v) in [("envs", envs), ("update-epochs", epochs), ("num-minibatches", minibatches)] {
        if v == Some(0) {
            bail!("--{flag} must be at least 1");
        }
    }
    config.ppo.num_envs = envs.unwrap_or(config.ppo.num_envs);
    config.ppo.update_epochs = epochs.unwrap_or(config.ppo.update_epochs);
    config.ppo.num_minibatches = minibatches.unwrap_or(config.ppo.num_minibatches);
    config.data_dir = Some(data.root().to_path_buf());
    config.env.solver = Some(robot.config.solver());
    let template = Arc::new(RobotTemplate::new(Arc::new(robot))?);
    let r = ictrl_learn::bench_train(template, tracks, &config, iterations)?;
    if json {
        return super::print_json(&r);
    }
    println!(
        "{} on {}: {} envs × {} steps, {} epochs × {} minibatches of {}, {} threads, {} iterations",
        r.robot,
        r.motions.join(","),
        r.envs,
        r.steps_per_env,
        r.epochs,
        r.minibatches,
        r.minibatch_size,
        r.threads,
        r.iterations
    );
    println!(
        "end to end {:.0} env-steps/s, environments alone {:.0} env-steps/s: ratio {:.2}",
        r.env_steps_per_s, r.env_only_steps_per_s, r.ratio
    );
    println!(
        "learner {:.1} ms per minibatch; an iteration: env {:.3} s, inference {:.3} s, learner {:.3} s",
        r.learner_ms_per_minibatch, r.env_s, r.inference_s, r.learner_s
    );
    Ok(())
}

/// `ictrl bench policy`: batch-1 latency and batched throughput of a checkpoint's policy.
pub fn policy(checkpoint: &std::path::Path, json: bool) -> Result<()> {
    warn_if_debug();
    let report = ictrl_learn::bench_policy(checkpoint)?;
    if json {
        return super::print_json(&report);
    }
    println!(
        "{} ({}): batch 1: median {:.1} µs, p99 {:.1} µs over {} calls; batch {}: {:.0} µs per call, {:.0} observations/s",
        report.policy, report.robot, report.batch1_median_us, report.batch1_p99_us, report.batch1_calls, report.batch,
        report.batch_median_us, report.batch_obs_per_s
    );
    Ok(())
}
