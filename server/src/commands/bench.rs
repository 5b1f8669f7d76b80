//! `ictrl bench ...`: throughput figures.

use std::sync::Arc;

use anyhow::{Result, bail};
use ictrl_robots::DataDir;
use ictrl_sim::physics::RobotTemplate;

use crate::cli::{Multibody, SolverArgs};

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

/// Runs `bench` under the chosen multibody code; for `Compare`, released and patched alternately, twice
/// each for half the time, and returns `(variant, rate, report)` per variant (the last run's report).
fn by_variant<R>(
    multibody: Multibody,
    seconds: f64,
    mut bench: impl FnMut(f64) -> Result<R>,
    rate: impl Fn(&R) -> f64,
) -> Result<Vec<(&'static str, f64, R)>> {
    let plan: &[(bool, &'static str)] = match multibody {
        Multibody::Patched => &[(false, "patched")],
        Multibody::Released => &[(true, "released")],
        Multibody::Compare => &[(true, "released"), (false, "patched"), (true, "released"), (false, "patched")],
    };
    let share = if plan.len() > 1 { seconds / 2.0 } else { seconds };
    let mut out: Vec<(&'static str, f64, R)> = Vec::new();
    for &(released, name) in plan {
        ictrl_sim::physics::set_released_multibody(released);
        let report = bench(share);
        ictrl_sim::physics::set_released_multibody(false);
        let report = report?;
        let r = rate(&report);
        match out.iter_mut().find(|(n, _, _)| *n == name) {
            Some(entry) => *entry = (name, (entry.1 + r) / 2.0, report),
            None => out.push((name, r, report)),
        }
    }
    Ok(out)
}

/// The JSON of [`by_variant`]'s runs: one variant's report as it is; both, one entry each with its rate.
fn print_runs_json<R: serde::Serialize>(runs: &[(&str, f64, R)], rate_key: &str) -> Result<()> {
    if let [(_, _, report)] = runs {
        return super::print_json(report);
    }
    let v: Vec<_> =
        runs.iter().map(|(n, r, rep)| serde_json::json!({"multibody": n, rate_key: r, "report": rep})).collect();
    super::print_json(&v)
}

/// Prints the patched / released ratio when both were measured.
fn print_ratio<R>(runs: &[(&str, f64, R)], unit: &str) {
    let get = |name: &str| runs.iter().find(|(n, _, _)| *n == name).map(|(_, r, _)| *r);
    if let (Some(r), Some(p)) = (get("released"), get("patched")) {
        println!("patched / released rapier: {:.2}× {unit} (measured alternately in this run)", p / r);
    }
}

#[allow(clippy::too_many_arguments)]
pub fn sim(
    data: &DataDir,
    robot: &str,
    envs: usize,
    seconds: f64,
    steps: Option<u64>,
    solver: &SolverArgs,
    multibody: Multibody,
    json: bool,
) -> Result<()> {
    if steps == Some(0) {
        bail!("--steps must be at least 1");
    }
    let (seconds, template) = prepare(data, robot, envs, seconds, solver)?;
    let runs =
        by_variant(multibody, seconds, |s| Ok(ictrl_sim::bench_sim(&template, envs, s, steps)?), |r| r.sim_steps_per_s)?;
    if json {
        return print_runs_json(&runs, "sim_steps_per_s");
    }
    for (name, rate, report) in &runs {
        println!(
            "{} ({name} rapier): {} envs on {} threads: {:.0} physics steps/s ({:.0} per core)",
            report.robot, report.envs, report.threads, rate, rate / report.threads.max(1) as f64
        );
    }
    print_ratio(&runs, "physics steps/s");
    Ok(())
}

#[allow(clippy::too_many_arguments)]
pub fn env(
    data: &DataDir,
    robot: &str,
    motion: &str,
    envs: usize,
    seconds: f64,
    solver: &SolverArgs,
    multibody: Multibody,
    json: bool,
) -> Result<()> {
    let (seconds, template) = prepare(data, robot, envs, seconds, solver)?;
    let robot = template.robot.clone();
    let store = crate::references::ReferenceStore::new(Arc::new(ictrl_motions::MotionLibrary::from_data(data)?))?;
    let track = store.get(&robot, motion)?.track.clone();
    let runs = by_variant(
        multibody,
        seconds,
        |s| Ok(ictrl_sim::env::bench_env(&template, track.clone(), envs, s)?),
        |r| r.env_steps_per_s,
    )?;
    if json {
        return print_runs_json(&runs, "env_steps_per_s");
    }
    for (name, rate, report) in &runs {
        println!(
            "{} on {} ({name} rapier): {} envs on {} threads: {:.0} env steps/s ({:.0} per core), {} resets",
            report.robot, report.motion, report.envs, report.threads, rate, rate / report.threads.max(1) as f64, report.resets
        );
    }
    print_ratio(&runs, "env steps/s");
    Ok(())
}

/// `ictrl bench train`: PPO iterations end to end against the environments alone. `recipe` is
/// `[envs, update_epochs, num_minibatches]`, each defaulting to what a new run trains with.
pub fn train(
    data: &DataDir,
    robot: &str,
    motions: &str,
    recipe: [Option<usize>; 3],
    env_group: Option<usize>,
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
    config.ppo.update_epochs = epochs.unwrap_or(ictrl_learn::config::recipe::UPDATE_EPOCHS);
    config.ppo.num_minibatches = minibatches.unwrap_or(config.ppo.num_minibatches);
    config.ppo.env_group = env_group.unwrap_or(ictrl_learn::config::recipe::ENV_GROUP);
    config.data_dir = Some(data.root().to_path_buf());
    config.env.solver = Some(robot.config.solver());
    let template = Arc::new(RobotTemplate::new(Arc::new(robot))?);
    let r = ictrl_learn::bench_train(template, tracks, &config, iterations)?;
    if json {
        return super::print_json(&r);
    }
    println!(
        "{} on {}: {} envs × {} steps in groups of {}, {} epochs × {} minibatches of {}, {} threads, {} iterations",
        r.robot,
        r.motions.join(","),
        r.envs,
        r.steps_per_env,
        r.env_group,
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
pub fn policy(checkpoint: &std::path::Path, batch: usize, json: bool) -> Result<()> {
    if batch == 0 {
        bail!("--batch must be at least 1");
    }
    warn_if_debug();
    let report = ictrl_learn::bench_policy_with(checkpoint, batch, 2000)?;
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
