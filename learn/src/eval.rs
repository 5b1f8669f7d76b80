//! Evaluation (DESIGN.md §9): a policy plays every motion from its first frame, without domain randomization,
//! for `episodes` episodes at each reference-noise level σ (DESIGN.md §9 noise robustness). Per motion the
//! rollouts are summarised with [`MetricsSummary::of`]; the mean over motions is the summary of all
//! rollouts (every motion has the same number of episodes, so that is the mean of the per-motion means).
//!
//! Episodes run in parallel (rayon), each in its own environment with its own copy of the policy and a
//! seed derived from [`EvalOptions::seed`], so reports are identical whatever the thread count.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{EnvConfig, ImitationEnv, MetricsSummary, Policy, RolloutReport, Track, ZeroPolicy};
use ictrl_sim::physics::RobotTemplate;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};
use crate::policy::CheckpointPolicy;
use crate::rng::{derive_seed, stream};

/// What to evaluate on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EvalOptions {
    /// Environment settings (default [`EnvConfig::evaluation`]: no randomization, paper δ). Its
    /// `eval_noise_deg` is replaced by each entry of `noise_deg`.
    /// A checkpoint's report shows the physics and observation it ran with ([`EnvConfig::for_policy`]).
    pub env: EnvConfig,
    /// Episodes per motion and noise level (default 1; more only matter with noise > 0).
    pub episodes: usize,
    /// Reference noise levels σ in degrees (default `[0]`; the paper uses 0, 5, 10).
    pub noise_deg: Vec<f64>,
    /// Seed of the noise draws (default 0).
    pub seed: u64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self { env: EnvConfig::evaluation(), episodes: 1, noise_deg: vec![0.0], seed: 0 }
    }
}

/// Most episodes per motion and noise level of one evaluation.
pub const MAX_EPISODES: usize = 10_000;
/// Most noise levels of one evaluation.
pub const MAX_NOISE_LEVELS: usize = 32;

impl EvalOptions {
    pub fn validate(&self) -> Result<()> {
        self.env.validate()?;
        if self.episodes == 0 || self.episodes > MAX_EPISODES {
            return Err(LearnError::Invalid(format!("episodes must be 1 to {MAX_EPISODES}, got {}", self.episodes)));
        }
        if self.noise_deg.is_empty() {
            return Err(LearnError::Invalid("give at least one noise level (0 for none)".into()));
        }
        if self.noise_deg.len() > MAX_NOISE_LEVELS {
            return Err(LearnError::Invalid(format!(
                "at most {MAX_NOISE_LEVELS} noise levels, got {}",
                self.noise_deg.len()
            )));
        }
        for &s in &self.noise_deg {
            EnvConfig { eval_noise_deg: s, ..self.env.clone() }.validate()?;
        }
        Ok(())
    }
}

/// The metrics of one motion at one noise level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionEval {
    pub motion: String,
    pub summary: MetricsSummary,
    pub rollouts: Vec<RolloutReport>,
}

/// All motions at one noise level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseLevelEval {
    pub noise_deg: f64,
    /// Mean over motions.
    pub mean: MetricsSummary,
    pub motions: Vec<MotionEval>,
}

/// An evaluation report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub policy: String,
    pub robot: String,
    pub options: EvalOptions,
    pub levels: Vec<NoiseLevelEval>,
}

/// A running evaluation's cancel flag and progress, shared with the thread that watches it (the server's
/// jobs). `done` counts finished episodes out of `total` (set when the evaluation starts).
#[derive(Debug, Default)]
pub struct EvalControl {
    pub cancel: AtomicBool,
    pub done: AtomicUsize,
    pub total: AtomicUsize,
}

impl EvalControl {
    /// Finished fraction in `[0, 1]` (0 before the evaluation starts).
    pub fn progress(&self) -> f64 {
        let total = self.total.load(Ordering::Relaxed);
        if total == 0 { 0.0 } else { self.done.load(Ordering::Relaxed) as f64 / total as f64 }
    }
}

/// Evaluates `policy` on `tracks` (all for `template`'s robot).
pub fn evaluate<P: Policy + Clone + Sync>(
    policy: &P,
    template: &Arc<RobotTemplate>,
    tracks: &[Arc<Track>],
    options: &EvalOptions,
) -> Result<EvalReport> {
    evaluate_with(policy, template, tracks, options, &EvalControl::default())
}

/// [`evaluate`] with a cancel flag (checked before every episode; a cancelled evaluation returns
/// [`LearnError::Cancelled`]) and a progress counter.
pub fn evaluate_with<P: Policy + Clone + Sync>(
    policy: &P,
    template: &Arc<RobotTemplate>,
    tracks: &[Arc<Track>],
    options: &EvalOptions,
    control: &EvalControl,
) -> Result<EvalReport> {
    options.validate()?;
    check_tracks(template.robot.name(), tracks)?;
    // The settings each episode really runs with (the policy's physics and observation), as reported.
    let options = &EvalOptions { env: options.env.clone().for_policy(policy), ..options.clone() };
    let (levels, motions, episodes) = (options.noise_deg.len(), tracks.len(), options.episodes);
    let jobs: Vec<(usize, usize, usize)> =
        (0..levels).flat_map(|l| (0..motions).flat_map(move |m| (0..episodes).map(move |e| (l, m, e)))).collect();
    control.done.store(0, Ordering::Relaxed);
    control.total.store(jobs.len(), Ordering::Relaxed);
    let reports: Vec<RolloutReport> = jobs
        .par_iter()
        .map(|&(l, m, e)| {
            if control.cancel.load(Ordering::Relaxed) {
                return Err(LearnError::Cancelled);
            }
            let env = EnvConfig { eval_noise_deg: options.noise_deg[l], ..options.env.clone() };
            let index = ((l * motions + m) * episodes + e) as u64;
            let seed = derive_seed(options.seed, stream::EVAL, index);
            let report = run_episode(policy.clone(), template, &env, &tracks[m], seed);
            control.done.fetch_add(1, Ordering::Relaxed);
            report
        })
        .collect::<Result<_>>()?;
    let mut out = Vec::with_capacity(levels);
    let mut it = reports.into_iter();
    for &noise_deg in &options.noise_deg {
        let mut per_motion = Vec::with_capacity(motions);
        let mut all = Vec::with_capacity(motions * episodes);
        for track in tracks {
            let rollouts: Vec<RolloutReport> = it.by_ref().take(episodes).collect();
            all.extend(rollouts.iter().cloned());
            per_motion.push(MotionEval {
                motion: track.motion.clone(),
                summary: MetricsSummary::of(&rollouts),
                rollouts,
            });
        }
        out.push(NoiseLevelEval { noise_deg, mean: MetricsSummary::of(&all), motions: per_motion });
    }
    Ok(EvalReport {
        policy: policy.name().to_string(),
        robot: template.robot.name().to_string(),
        options: options.clone(),
        levels: out,
    })
}

/// Evaluates the checkpoint (run, checkpoint or policy directory) `dir`; checks it is for the tracks' robot.
pub fn evaluate_checkpoint(
    dir: &Path,
    tracks: &[Arc<Track>],
    options: &EvalOptions,
    data_dir: Option<&Path>,
) -> Result<EvalReport> {
    evaluate_policy(&CheckpointPolicy::load(dir)?, tracks, options, data_dir)
}

/// Evaluates a loaded checkpoint policy; checks it is for the tracks' robot.
pub fn evaluate_policy(
    policy: &CheckpointPolicy,
    tracks: &[Arc<Track>],
    options: &EvalOptions,
    data_dir: Option<&Path>,
) -> Result<EvalReport> {
    let template = template_for(policy.robot(), data_dir)?;
    policy.check_robot(template.robot.name(), template.robot.dof())?;
    evaluate(policy, &template, tracks, options)
}

/// Evaluates the zero-residual baseline (the reference tracked by PD alone) for `robot`.
pub fn evaluate_zero(
    robot: &str,
    tracks: &[Arc<Track>],
    options: &EvalOptions,
    data_dir: Option<&Path>,
) -> Result<EvalReport> {
    let template = template_for(robot, data_dir)?;
    let policy = ZeroPolicy { dof: template.robot.dof() };
    evaluate(&policy, &template, tracks, options)
}

/// Loads robot `robot` and builds its physics template.
pub fn template_for(robot: &str, data_dir: Option<&Path>) -> Result<Arc<RobotTemplate>> {
    let data = DataDir::resolve(data_dir)?;
    let robot = Arc::new(Robot::load(&data, robot)?);
    Ok(Arc::new(RobotTemplate::new(robot)?))
}

/// Every track must be for `robot`, and there must be at least one.
pub(crate) fn check_tracks(robot: &str, tracks: &[Arc<Track>]) -> Result<()> {
    if tracks.is_empty() {
        return Err(LearnError::Invalid("no motions given: the track list is empty".into()));
    }
    if let Some(t) = tracks.iter().find(|t| t.robot != robot) {
        return Err(LearnError::Invalid(format!("motion '{}' is retargeted for {}, not {robot}", t.motion, t.robot)));
    }
    Ok(())
}

/// One episode from frame 0 to the end of the motion or a fall.
fn run_episode<P: Policy>(
    mut policy: P,
    template: &Arc<RobotTemplate>,
    env: &EnvConfig,
    track: &Arc<Track>,
    seed: u64,
) -> Result<RolloutReport> {
    let mut env = ImitationEnv::new(template.clone(), env.clone().for_policy(&policy))?;
    let mut obs = env.reset(track.clone(), 0, seed)?.actor_obs;
    loop {
        let u = policy.act(&obs);
        let out = env.step(&u)?;
        if out.done.is_some() {
            break;
        }
        obs = out.actor_obs;
    }
    Ok(env.report())
}
