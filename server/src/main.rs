//! `ictrl`: the command-line entry point. With no subcommand it serves the web app (issue 6).

use std::process::ExitCode;

use clap::Parser;

mod api;
mod jobs;
mod recording;
mod policies;
mod references;
mod rollouts;
mod cli;
mod commands;

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
