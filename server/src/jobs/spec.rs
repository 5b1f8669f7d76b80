//! What a job is asked to do (`POST /api/jobs`), and the checks that turn a request into a job's work: motion
//! ids, the training configuration, the evaluation options.

use std::path::PathBuf;

use ictrl_learn::{Budget, CheckpointPolicy, EvalOptions, TrainChoices, TrainConfig};
use ictrl_motions::{MotionChoice, SelectError};
use ictrl_sim::env::{Delta, EnvConfig, TerrainKind};
use serde::{Deserialize, Serialize};

use super::{JobError, JobHost, JobResult, LearnError, check_id};

/// What `POST /api/jobs` takes.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JobSpec {
    Train(TrainSpec),
    Eval(EvalSpec),
}

/// Motions of a job: a list of ids, `"all"`, or a category name.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MotionsSpec {
    Ids(Vec<String>),
    Named(String),
}

/// A training job: the options of `ictrl train`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainSpec {
    pub robot: String,
    pub motions: MotionsSpec,
    /// Wall-clock budget of this job (minutes).
    pub minutes: Option<f64>,
    /// Budget in environment steps (total over the run, including a resumed run's earlier steps).
    pub steps: Option<u64>,
    /// Checkpoint id (the run directory's name); default `<robot>-<date>-<time>`.
    pub name: Option<String>,
    /// Continue the run `name`.
    #[serde(default)]
    pub resume: bool,
    #[serde(default)]
    pub delta: Delta,
    /// Domain randomization (default on).
    #[serde(default = "yes")]
    pub dr: bool,
    #[serde(default)]
    pub terrain: TerrainKind,
    #[serde(default = "one")]
    pub seed: u64,
    /// Parallel environments (default from the PPO config, 32).
    pub envs: Option<usize>,
    /// Steps per environment per iteration (default from the PPO config, 64).
    pub num_steps: Option<usize>,
    /// PPO epochs over each batch (default 4; a resumed run keeps its own).
    pub update_epochs: Option<usize>,
    /// Minibatches per epoch (default 4; a resumed run keeps its own).
    pub num_minibatches: Option<usize>,
    /// Checkpoint every this many iterations (default 10).
    pub checkpoint_every: Option<u64>,
    /// Fraction of episodes started at a random frame instead of the APS clip start (default 0; a resumed
    /// run keeps its own unless given).
    pub rsi: Option<f64>,
    /// Adapt the learning rate to keep each update's KL near this (default: constant learning rate; a
    /// resumed run keeps its own unless given).
    pub desired_kl: Option<f64>,
    /// Reference noise during training: each episode draws σ uniformly from [0, ref_noise_deg] degrees for
    /// the Gaussian noise on q_ref (default 0; a resumed run keeps its own unless given).
    pub ref_noise_deg: Option<f64>,
    /// End training episodes when the root strays beyond the success radius (default false; a new run's).
    #[serde(default)]
    pub end_on_root_deviation: bool,
}

/// An evaluation job: the options of `ictrl eval`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSpec {
    /// The robot (must match the checkpoint's; required for the baseline).
    pub robot: Option<String>,
    pub motions: MotionsSpec,
    /// A checkpoint id, or none with `baseline`.
    pub checkpoint: Option<String>,
    /// `zero`: the reference tracked by PD alone.
    pub baseline: Option<String>,
    #[serde(default = "zero_noise")]
    pub noise_deg: Vec<f64>,
    #[serde(default = "one_usize")]
    pub episodes: usize,
    #[serde(default)]
    pub seed: u64,
    /// Absent: the checkpoint's own δ (the paper's for the baseline).
    #[serde(default)]
    pub delta: Option<Delta>,
    #[serde(default)]
    pub terrain: TerrainKind,
}

fn yes() -> bool {
    true
}
fn one() -> u64 {
    1
}
fn one_usize() -> usize {
    1
}
fn zero_noise() -> Vec<f64> {
    vec![0.0]
}


/// Motion ids of a job's `motions` field.
pub(super) fn motion_ids(host: &impl JobHost, spec: &MotionsSpec) -> JobResult<Vec<String>> {
    let choice = match spec {
        MotionsSpec::Ids(ids) => {
            for id in ids {
                check_id("motion", id)?;
            }
            MotionChoice::Ids(ids.clone())
        }
        MotionsSpec::Named(all) if all == "all" => MotionChoice::All,
        MotionsSpec::Named(category) => MotionChoice::Category(category.clone()),
    };
    host.library().select(&choice).map_err(|e| match e {
        SelectError::UnknownMotion(_) => JobError::NotFound(e.to_string()),
        SelectError::UnknownCategory { .. } => {
            JobError::Invalid(format!("motions must be a list of ids, \"all\" or a category; {e}"))
        }
        SelectError::Empty => JobError::Invalid("no motions given".into()),
    })
}


/// The training configuration of a job.
pub(super) fn train_config(host: &impl JobHost, t: &TrainSpec, motions: &[String]) -> JobResult<TrainConfig> {
    if let Some(n) = t.envs
        && (n == 0 || n > 256)
    {
        return Err(JobError::Invalid(format!("envs must be between 1 and 256, got {n}")));
    }
    if let Some(n) = t.num_steps
        && (n == 0 || n > 4096)
    {
        return Err(JobError::Invalid(format!("num_steps must be between 1 and 4096, got {n}")));
    }
    if let Some(n) = t.update_epochs
        && (n == 0 || n > 64)
    {
        return Err(JobError::Invalid(format!("update_epochs must be between 1 and 64, got {n}")));
    }
    // A run killed before its first checkpoint resumes as a new run; any other failure to read it is the answer.
    let saved = match (t.resume, &t.name) {
        (true, Some(name)) => match ictrl_learn::checkpoint::load(&host.checkpoints_dir().join(name)) {
            Ok(saved) => Some(saved),
            Err(LearnError::MissingCheckpoint { .. }) => None,
            Err(e) => return Err(e.into()),
        },
        _ => None,
    };
    TrainChoices {
        robot: t.robot.clone(),
        motions: motions.to_vec(),
        seed: t.seed,
        budget: Budget { minutes: t.minutes, steps: t.steps },
        delta: t.delta,
        terrain: t.terrain,
        domain_randomization: t.dr,
        num_envs: t.envs,
        num_steps: t.num_steps,
        update_epochs: t.update_epochs,
        num_minibatches: t.num_minibatches,
        rsi_fraction: t.rsi,
        desired_kl: t.desired_kl,
        ref_noise_deg: t.ref_noise_deg,
        end_on_root_deviation: t.end_on_root_deviation.then_some(true),
        checkpoint_every: t.checkpoint_every,
        keep_checkpoints: None,
        data_dir: Some(host.data_root().to_path_buf()),
    }
    .config(saved.as_ref().map(|c| &c.config))
    .map_err(JobError::from)
}


pub(super) fn check_eval(host: &impl JobHost, e: &EvalSpec) -> JobResult<Vec<String>> {
    let robot = match (&e.checkpoint, e.baseline.as_deref()) {
        (Some(id), None) => {
            let dir = checkpoint_dir(host, id)?;
            let policy = CheckpointPolicy::load(&dir)?;
            if let Some(r) = &e.robot
                && r != policy.robot()
            {
                return Err(JobError::Invalid(format!("checkpoint '{id}' is for {}, not {r}", policy.robot())));
            }
            policy.robot().to_string()
        }
        (None, Some("zero")) => {
            e.robot.clone().ok_or_else(|| JobError::Invalid("the zero baseline needs a robot".into()))?
        }
        (None, Some(other)) => return Err(JobError::Invalid(format!("unknown baseline '{other}' (only \"zero\")"))),
        _ => return Err(JobError::Invalid("give exactly one of checkpoint or baseline".into())),
    };
    host.robot(&robot)?;
    let motions = motion_ids(host, &e.motions)?;
    eval_options(e, None).validate()?;
    Ok(motions)
}

/// The evaluation options of a job; `policy_delta` is the checkpoint's δ, used when the job names none.
pub(super) fn eval_options(e: &EvalSpec, policy_delta: Option<Delta>) -> EvalOptions {
    EvalOptions {
        env: EnvConfig { delta: e.delta.or(policy_delta).unwrap_or_default(), terrain: e.terrain, ..EnvConfig::evaluation() },
        episodes: e.episodes,
        noise_deg: e.noise_deg.clone(),
        seed: e.seed,
    }
}


/// The directory of checkpoint `id` (which must exist).
pub fn checkpoint_dir(host: &impl JobHost, id: &str) -> JobResult<PathBuf> {
    check_id("checkpoint", id)?;
    let dir = host.checkpoints_dir().join(id);
    if !dir.is_dir() {
        return Err(JobError::NotFound(format!("unknown checkpoint '{id}'")));
    }
    Ok(dir)
}

