//! One function per subcommand.

use anyhow::{Context, Result, bail};
use ictrl_robots::DataDir;

use crate::cli::{BenchCommand, Cli, Command};

mod bench;
mod motions;
mod robots;
mod stand;

pub fn run(cli: Cli) -> Result<()> {
    let data = || DataDir::resolve(cli.data.as_deref()).context("finding the data directory");
    match cli.command {
        Some(Command::Robots { json }) => robots::run(&data()?, json),
        Some(Command::Motions { search, category, json }) => {
            motions::run(&data()?, search.as_deref(), category.as_deref(), json)
        }
        Some(Command::Stand(args)) => stand::run(&data()?, &args),
        Some(Command::Bench(BenchCommand::Sim { robot, envs, seconds, json })) => {
            bench::sim(&data()?, &robot, envs, seconds, json)
        }
        None => bail!("the server is not built yet; see `ictrl --help`"),
    }
}

/// Prints `value` as pretty JSON on stdout.
pub fn print_json(value: &impl serde::Serialize) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// Checks a positive finite number given on the command line.
pub fn positive(name: &str, v: f64) -> Result<f64> {
    if !(v.is_finite() && v > 0.0) {
        bail!("--{name} must be a positive number, got {v}");
    }
    Ok(v)
}
