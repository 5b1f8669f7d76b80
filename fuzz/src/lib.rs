//! Structure-aware fuzzing of every file ictrl reads (robot configs and URDFs, cached references, checkpoints):
//! real inputs are mutated ([`mutate`]) and fed to the real loaders ([`targets`]). An input must be refused
//! with an error that names the problem, or accepted and then work: an accepted robot or reference is
//! simulated, an accepted checkpoint acts and resumes. A panic, an empty error, or an accepted input that
//! fails later is a failure; the driver ([`run`]) stops at the first one and writes the input out.
//!
//! The long runs: `cargo run --release -p ictrl-fuzz -- TARGET [INPUTS] [SEED]` (`robot`, `reference`,
//! `checkpoint` or `all`); the test command runs 10,000 inputs per target (`fuzz/tests/targets.rs`).

pub mod mutate;
pub mod targets;

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::Instant;

use rand::SeedableRng;

pub type FuzzRng = rand::rngs::StdRng;

/// What became of one input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Read and used without error.
    Accepted,
    /// Refused at `stage` (which loader said no) with a non-empty message.
    Refused { stage: &'static str, message: String },
}

impl Verdict {
    pub fn refused(stage: &'static str, error: impl std::fmt::Display) -> Self {
        Self::Refused { stage, message: error.to_string() }
    }
}

/// One fuzz target: makes mutated inputs from its seed corpus and checks them.
pub trait Target {
    fn name(&self) -> &'static str;
    /// Makes one mutated input and checks it. `Err` is a failure: an accepted input that did not work.
    fn one(&mut self, rng: &mut FuzzRng) -> Result<Verdict, String>;
    /// The files of the last input, to write out when it failed: (file name, contents).
    fn last_input(&self) -> Vec<(String, Vec<u8>)>;
}

/// The figures of a run.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub target: &'static str,
    pub inputs: usize,
    pub seconds: f64,
    pub accepted: usize,
    /// Refusals by the stage that refused.
    pub refused: BTreeMap<&'static str, usize>,
    /// Refusals by message, digits and quoted names dropped and cut to 70 characters, so that alike ones count
    /// together.
    pub messages: BTreeMap<String, usize>,
}

/// A refusal message with what varies between alike inputs (numbers, quoted names) removed.
fn message_kind(message: &str) -> String {
    let mut out = String::new();
    let mut quoted = false;
    for c in message.chars() {
        match c {
            '\'' | '"' | '`' => quoted = !quoted,
            _ if quoted || c.is_ascii_digit() => {}
            _ => out.push(c),
        }
    }
    out.chars().take(70).collect()
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let refused: usize = self.refused.values().sum();
        let stages: Vec<String> = self.refused.iter().map(|(s, n)| format!("{n} by {s}")).collect();
        let mut common: Vec<(&String, &usize)> = self.messages.iter().collect();
        common.sort_by(|a, b| b.1.cmp(a.1));
        let common: Vec<String> = common.iter().take(8).map(|(m, n)| format!("\n  {n:>8} × {m}")).collect();
        write!(
            f,
            "{}: {} mutated inputs in {:.1} s: {} accepted and used, {refused} refused with a named error ({}); \
             0 panics. The most common refusals ({} kinds):{}",
            self.target,
            self.inputs,
            self.seconds,
            self.accepted,
            stages.join(", "),
            self.messages.len(),
            common.concat()
        )
    }
}

/// How often a run reports its counts so far (on standard error), so that a long run stopped early still says
/// how far it got.
const PROGRESS_EVERY_S: f64 = 300.0;

/// Runs `inputs` mutated inputs through `target`. On the first failure (a panic, an empty error message, an
/// accepted input that fails later) the input's files are written to a temporary folder, which the error
/// names.
pub fn run(target: &mut dyn Target, inputs: usize, seed: u64) -> Result<Summary, String> {
    let mut rng = FuzzRng::seed_from_u64(seed);
    let started = Instant::now();
    let mut summary = Summary { target: target.name(), inputs, ..Summary::default() };
    let mut next_report = PROGRESS_EVERY_S;
    for k in 0..inputs {
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed >= next_report {
            next_report += PROGRESS_EVERY_S;
            let refused: usize = summary.refused.values().sum();
            eprintln!(
                "{}: {k} of {inputs} inputs in {elapsed:.0} s: {} accepted, {refused} refused, 0 failures so far",
                target.name(),
                summary.accepted
            );
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| target.one(&mut rng)));
        let failure = match outcome {
            Ok(Ok(Verdict::Accepted)) => {
                summary.accepted += 1;
                None
            }
            Ok(Ok(Verdict::Refused { stage, message })) if !message.trim().is_empty() => {
                *summary.refused.entry(stage).or_default() += 1;
                *summary.messages.entry(format!("{stage}: {}", message_kind(&message))).or_default() += 1;
                None
            }
            Ok(Ok(Verdict::Refused { stage, .. })) => Some(format!("refused by {stage} with an empty message")),
            Ok(Err(e)) => Some(e),
            Err(panic) => Some(format!("panicked: {}", panic_message(&panic))),
        };
        if let Some(failure) = failure {
            let dir = save_input(target, k, seed);
            return Err(format!("{} input {k} (seed {seed}): {failure}; the input is in {}", target.name(), dir.display()));
        }
    }
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(no message)".into())
}

fn save_input(target: &dyn Target, k: usize, seed: u64) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ictrl-fuzz-failure-{}-seed{seed}-input{k}", target.name()));
    let _ = std::fs::create_dir_all(&dir);
    for (name, bytes) in target.last_input() {
        let _ = std::fs::write(dir.join(name.replace('/', "_")), bytes);
    }
    dir
}

/// A fresh, empty scratch folder for a target's files.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ictrl-fuzz-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    dir
}
