//! One function per subcommand.

use anyhow::{Context, Result, bail};
use ictrl_robots::DataDir;

use crate::cli::{BenchCommand, Cli, Command, SolverArgs};

pub mod bench;
mod bench_viewers;
pub mod motions;
pub mod retarget;
pub mod robots;
pub mod rollout;
pub mod serve;
mod stand;
mod train;

pub fn run(cli: Cli) -> Result<()> {
    let user_motions = cli.user_motions.clone().or_else(ictrl_motions::user::default_user_motions_dir);
    let data = || {
        DataDir::resolve(cli.data.as_deref())
            .context("finding the data directory")
            .map(|d| d.with_user_motions(user_motions.clone()))
    };
    match cli.command {
        Some(Command::Robots { json }) => robots::run(&data()?, json),
        Some(Command::Motions(args)) => motions::run(&data()?, &args),
        Some(Command::Stand(args)) => stand::run(&data()?, &args),
        Some(Command::Retarget { robot, motion, out, rrd, json }) => {
            retarget::run(&data()?, &robot, &motion, out.as_deref(), rrd.as_deref(), json)
        }
        Some(Command::Rollout(args)) => rollout::run(&data()?, &args),
        Some(Command::Record { rollout, out }) => rollout::record(&data()?, &rollout, &out),
        Some(Command::Train(args)) => train::train(&data()?, &args),
        Some(Command::Eval(args)) => train::eval(&data()?, &args),
        Some(Command::Export { run, out }) => {
            let ckpt = ictrl_learn::checkpoint::export(&run, &out)?;
            println!("exported {} to {}", ckpt.display(), out.display());
            Ok(())
        }
        Some(Command::Bench(BenchCommand::Retarget { robot, json })) => retarget::bench(&data()?, &robot, json),
        Some(Command::Bench(BenchCommand::Env { robot, motion, envs, seconds, solver, multibody, json })) => {
            bench::env(&data()?, &robot, &motion, envs, seconds, &solver, multibody, json)
        }
        Some(Command::Bench(BenchCommand::Policy { checkpoint, batch, json })) => bench::policy(&checkpoint, batch, json),
        Some(Command::Bench(BenchCommand::Viewers(args))) => bench_viewers::run(data()?, &args),
        Some(Command::Bench(BenchCommand::Train {
            robot,
            motions,
            envs,
            iterations,
            update_epochs,
            num_minibatches,
            env_group,
            json,
        })) => bench::train(&data()?, &robot, &motions, [envs, update_epochs, num_minibatches], env_group, iterations, json),
        Some(Command::Bench(BenchCommand::Sim { robot, envs, seconds, steps, solver, multibody, json })) => {
            bench::sim(&data()?, &robot, envs, seconds, steps, &solver, multibody, json)
        }
        Some(Command::Serve(args)) => serve::run(data()?, &args),
        None => serve::run(data()?, &crate::cli::ServeArgs::default()),
    }
}

/// Loads a robot, with its physics solver settings replaced where `solver` names them (for measuring what a
/// setting costs and whether the robot still stands; see `ictrl stand` and `ictrl bench`).
pub fn load_robot(data: &DataDir, name: &str, solver: &SolverArgs) -> Result<std::sync::Arc<ictrl_robots::Robot>> {
    let mut robot = ictrl_robots::Robot::load(data, name)?;
    if let Some(s) = solver.over(robot.config.solver())? {
        robot.config.set_solver(s);
    }
    Ok(std::sync::Arc::new(robot))
}

/// Prints `value` as pretty JSON on stdout. A reader that stops early (`| head`) is not an error.
pub fn print_json(value: &impl serde::Serialize) -> Result<()> {
    use std::io::Write;
    let text = serde_json::to_string_pretty(value)?;
    match writeln!(std::io::stdout().lock(), "{text}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// Checks a positive finite number given on the command line.
pub fn positive(name: &str, v: f64) -> Result<f64> {
    if !(v.is_finite() && v > 0.0) {
        bail!("--{name} must be a positive number, got {v}");
    }
    Ok(v)
}
