//! What a job is asked to do (`POST /api/jobs`), and the checks that turn a request into a job's work: motion
//! ids, the training configuration, the evaluation options.

use std::path::PathBuf;

use ictrl_learn::{CheckpointPolicy, EvalOptions, TrainConfig, TrainOptions};
use ictrl_motions::{MotionChoice, SelectError};
use ictrl_sim::env::{Delta, EnvConfig, TerrainKind};
use serde::{Deserialize, Serialize};
use serde_json::Value;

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

/// A training job: which run, on which motions, with which [`TrainOptions`] (the options of `ictrl train`).
/// Written as one JSON object: `{name, resume, motions, ...options}`; a key that is none of these is refused.
#[derive(Debug, Clone, Serialize)]
pub struct TrainSpec {
    /// Checkpoint id (the run directory's name); default `<robot>-<date>-<time>`.
    pub name: Option<String>,
    /// Continue the run `name`.
    pub resume: bool,
    pub motions: MotionsSpec,
    #[serde(flatten)]
    pub options: TrainOptions,
}

impl<'de> Deserialize<'de> for TrainSpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut fields = serde_json::Map::<String, Value>::deserialize(deserializer)?;
        let mut take = |key: &str| fields.remove(key);
        let name = take("name").map(serde_json::from_value).transpose().map_err(D::Error::custom)?;
        let resume = take("resume").map(serde_json::from_value).transpose().map_err(D::Error::custom)?.unwrap_or(false);
        let motions = take("motions").ok_or_else(|| D::Error::missing_field("motions"))?;
        let motions = serde_json::from_value(motions).map_err(|e| D::Error::custom(format!("motions: {e}")))?;
        // TrainOptions refuses the keys it does not know.
        let options = serde_json::from_value(Value::Object(fields)).map_err(D::Error::custom)?;
        Ok(Self { name, resume, motions, options })
    }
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


/// The training configuration of a job (every option checked; see [`TrainOptions::resolve`]).
pub(super) fn train_config(host: &impl JobHost, t: &TrainSpec, motions: &[String]) -> JobResult<TrainConfig> {
    // A run killed before its first checkpoint resumes as a new run; any other failure to read it is the answer.
    let saved = match (t.resume, &t.name) {
        (true, Some(name)) => match ictrl_learn::checkpoint::load(&host.checkpoints_dir().join(name)) {
            Ok(saved) => Some(saved),
            Err(LearnError::MissingCheckpoint { .. }) => None,
            Err(e) => return Err(e.into()),
        },
        _ => None,
    };
    Ok(t.options.resolve(motions, Some(host.data_root().to_path_buf()), saved.as_ref().map(|c| &c.config))?)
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

