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
