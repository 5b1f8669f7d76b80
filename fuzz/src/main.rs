//! `cargo run --release -p ictrl-fuzz -- TARGET [INPUTS] [SEED]`: the long fuzz runs (TARGET `robot`,
//! `reference`, `checkpoint` or `all`; 1,000,000 inputs by default). Prints each target's figures; exits with
//! status 1 and names the saved input on the first failure.

use ictrl_fuzz::targets::checkpoint::CheckpointTarget;
use ictrl_fuzz::targets::reference::ReferenceTarget;
use ictrl_fuzz::targets::robot::RobotTarget;
use ictrl_fuzz::{Target, run};
use ictrl_robots::DataDir;

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "all".into());
    let inputs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1_000_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let names: Vec<&str> = match which.as_str() {
        "all" => vec!["robot", "reference", "checkpoint"],
        "robot" | "reference" | "checkpoint" => vec![which.as_str()],
        other => {
            eprintln!("unknown target '{other}': robot, reference, checkpoint or all");
            std::process::exit(2);
        }
    };
    let data = match DataDir::resolve(None) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    for name in names {
        let target: Result<Box<dyn Target>, String> = match name {
            "robot" => RobotTarget::new(&data).map(|t| Box::new(t) as Box<dyn Target>),
            "reference" => ReferenceTarget::new(&data).map(|t| Box::new(t) as Box<dyn Target>),
            _ => CheckpointTarget::new(&data).map(|t| Box::new(t) as Box<dyn Target>),
        };
        let mut target = target.unwrap_or_else(|e| {
            eprintln!("{name}: cannot build the seed corpus: {e}");
            std::process::exit(2);
        });
        match run(target.as_mut(), inputs, seed) {
            Ok(summary) => println!("{summary}"),
            Err(failure) => {
                eprintln!("{failure}");
                std::process::exit(1);
            }
        }
    }
}
