//! Command-line interface definition.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// I-CTRL: humanoid robots imitating human motion with bounded residual reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "ictrl", version, about)]
pub struct Cli {
    /// Data directory with robots/ and motions/ (default: $ICTRL_DATA, else ../shared).
    #[arg(long, global = true, value_name = "DIR")]
    pub data: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the robots.
    Robots {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the motion library, optionally searched by text and filtered by category.
    Motions {
        /// Words to look for in the descriptions (ranked by matched words).
        #[arg(long)]
        search: Option<String>,
        #[arg(long)]
        category: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Hold a robot's default pose under PD on flat ground and report whether it stays up.
    Stand(StandArgs),
    /// Benchmarks (figures printed, never asserted).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Args)]
pub struct StandArgs {
    #[arg(long)]
    pub robot: String,
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Physics steps per second of standing robots, stepped in parallel on all cores.
    Sim {
        #[arg(long)]
        robot: String,
        /// Number of worlds.
        #[arg(long, default_value_t = 1)]
        envs: usize,
        /// Wall-clock seconds to run.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
}
