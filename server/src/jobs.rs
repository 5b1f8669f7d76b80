//! Background jobs: training and evaluation, each in its own OS thread (never on the async runtime), so a
//! job survives its client and the server keeps answering while it runs.
//!
//! - A **train** job runs [`ictrl_learn::train`] into `CHECKPOINTS/<name>/`, so the run is a checkpoint
//!   (listed by `/api/checkpoints`) as soon as its first checkpoint is written. One training job runs at a
//!   time (a second one waits as `queued`: two trainers on a 2-core machine only slow each other down).
//! - An **eval** job runs [`ictrl_learn::evaluate_with`] for a checkpoint or the `zero` baseline; a
//!   checkpoint's report is also written to `CHECKPOINTS/<id>/evals/<time>-<job>.json`.
//! - Cancel raises the job's flag: training stops within a policy step and writes its checkpoint; an
//!   evaluation stops before its next episode. On shutdown every job is cancelled and waited for.
//!
//! Events (a broadcast of JSON text, `GET /api/jobs/{id}/events`): `{"type":"metrics", ...}` after each
//! training iteration, `{"type":"progress", ...}` while evaluating, `{"type":"state", ...}` on state
//! changes and `{"type":"end", state, error, checkpoint}` last.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use ictrl_learn::{
    Budget, CheckpointPolicy, EvalControl, EvalOptions, EvalReport, IterationLog, LearnError, MotionPriority, StopReason,
    TrainChoices, TrainConfig,
};
use ictrl_motions::{MotionChoice, SelectError};
use ictrl_sim::env::{Delta, EnvConfig, TerrainKind, Track, ZeroPolicy};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use tokio::sync::broadcast;

use crate::api::AppState;
use crate::api::error::{AppError, ApiResult, check_id};

/// Where a job stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

impl JobState {
    pub fn is_active(self) -> bool {
        matches!(self, JobState::Queued | JobState::Running)
    }
}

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

/// What `GET /api/jobs/{id}` reports.
#[derive(Debug, Clone, Serialize)]
pub struct JobStatus {
    pub id: String,
    pub kind: &'static str,
    pub state: JobState,
    /// Fraction of the budget (training) or of the episodes (evaluation) done, 0..1.
    pub progress: f64,
    pub created: String,
    pub started: Option<String>,
    pub finished: Option<String>,
    pub spec: JobSpec,
    /// The motions the job works on.
    pub motions: Vec<String>,
    /// Training: the checkpoint id it writes (once one exists). Evaluation: the checkpoint evaluated.
    pub checkpoint: Option<String>,
    pub iteration: u64,
    pub global_step: u64,
    /// The latest iteration's metrics (CleanRL names).
    pub metrics: Option<BTreeMap<String, f64>>,
    /// The scheduler's state `[{motion, frames, N, P, S}]` after the latest iteration.
    pub aps: Vec<MotionPriority>,
    /// Evaluation: the report once done.
    pub report: Option<EvalReport>,
    pub error: Option<String>,
}

/// One job.
pub struct Job {
    pub id: String,
    status: Mutex<JobStatus>,
    /// Every metrics line so far (training).
    lines: Mutex<Vec<Value>>,
    cancel: Arc<AtomicBool>,
    eval_control: Arc<EvalControl>,
    pub events: broadcast::Sender<Arc<str>>,
    thread: Mutex<Option<JoinHandle<()>>>,
    /// Training: the run directory it writes.
    pub run_dir: Option<PathBuf>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn now() -> String {
    jiff::Timestamp::now().round(jiff::Unit::Second).map(|t| t.to_string()).unwrap_or_default()
}

impl Job {
    pub fn status(&self) -> JobStatus {
        let mut s = lock(&self.status).clone();
        if s.kind == "eval" && s.state == JobState::Running {
            s.progress = self.eval_control.progress();
        }
        s
    }

    /// The list entry: id, kind, state, progress, created, checkpoint.
    pub fn summary(&self) -> Value {
        let s = self.status();
        json!({"id": s.id, "kind": s.kind, "state": s.state, "progress": s.progress, "created": s.created,
               "checkpoint": s.checkpoint, "robot": robot_of(&s.spec), "motions": s.motions})
    }

    pub fn metrics_lines(&self) -> Vec<Value> {
        lock(&self.lines).clone()
    }

    /// Asks the job to stop (it keeps its last checkpoint).
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
        self.eval_control.cancel.store(true, Ordering::SeqCst);
    }

    fn emit(&self, msg: Value) {
        let _ = self.events.send(msg.to_string().into());
    }

    fn set_state(&self, state: JobState) {
        let msg = {
            let mut s = lock(&self.status);
            s.state = state;
            match state {
                JobState::Running => s.started = Some(now()),
                JobState::Queued => {}
                _ => s.finished = Some(now()),
            }
            json!({"type": "state", "state": state, "progress": s.progress})
        };
        self.emit(msg);
    }

    fn finish(&self, result: Result<JobState>) {
        let (state, error) = match result {
            Ok(state) => (state, None),
            Err(e) if self.cancel.load(Ordering::SeqCst) && is_cancel(&e) => (JobState::Cancelled, None),
            Err(e) => {
                tracing::warn!("job {} failed: {e:#}", self.id);
                (JobState::Failed, Some(format!("{e:#}")))
            }
        };
        let msg = {
            let mut s = lock(&self.status);
            s.state = state;
            s.error = error.clone();
            s.finished = Some(now());
            if state == JobState::Done {
                s.progress = 1.0;
            }
            json!({"type": "end", "state": state, "error": error, "checkpoint": s.checkpoint, "progress": s.progress})
        };
        tracing::info!("job {} ended: {:?}", self.id, state);
        self.emit(msg);
    }

    /// True once the thread has ended.
    pub fn is_finished(&self) -> bool {
        lock(&self.thread).as_ref().is_none_or(JoinHandle::is_finished)
    }

    fn join(&self) {
        if let Some(h) = lock(&self.thread).take() {
            let _ = h.join();
        }
    }
}

fn is_cancel(e: &anyhow::Error) -> bool {
    e.chain().any(|c| matches!(c.downcast_ref::<LearnError>(), Some(LearnError::Cancelled)))
}

fn robot_of(spec: &JobSpec) -> Option<String> {
    match spec {
        JobSpec::Train(t) => Some(t.robot.clone()),
        JobSpec::Eval(e) => e.robot.clone(),
    }
}

/// All jobs of this server run.
#[derive(Default)]
pub struct Jobs {
    jobs: Mutex<BTreeMap<String, Arc<Job>>>,
    /// Held by the running training job.
    train_slot: Arc<Mutex<()>>,
}

impl Jobs {
    pub fn get(&self, id: &str) -> ApiResult<Arc<Job>> {
        check_id("job", id)?;
        lock(&self.jobs).get(id).cloned().ok_or_else(|| AppError::not_found(format!("unknown job '{id}'")))
    }

    pub fn list(&self) -> Vec<Arc<Job>> {
        lock(&self.jobs).values().cloned().collect()
    }

    /// The active training job writing into checkpoint `id`, if any.
    pub fn writer_of(&self, checkpoint_dir: &Path) -> Option<Arc<Job>> {
        self.list()
            .into_iter()
            .find(|j| j.run_dir.as_deref() == Some(checkpoint_dir) && j.status().state.is_active())
    }

    /// Cancels every job and waits for them (each writes its checkpoint first), at most `timeout`.
    pub fn shutdown(&self, timeout: Duration) {
        let jobs = self.list();
        for j in &jobs {
            j.cancel();
        }
        let deadline = Instant::now() + timeout;
        for j in &jobs {
            while !j.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
            if j.is_finished() {
                j.join();
            } else {
                tracing::warn!("job {} did not stop within {timeout:?}", j.id);
            }
        }
    }

    /// Validates `spec` and starts the job's thread.
    pub fn start(&self, state: &AppState, spec: JobSpec) -> ApiResult<Arc<Job>> {
        let active = lock(&self.jobs).values().filter(|j| j.status().state.is_active()).count();
        if active >= crate::api::MAX_ACTIVE_JOBS {
            return Err(AppError::TooMany(format!(
                "{active} jobs are queued or running, the most the server takes at once: wait for one, or cancel one"
            )));
        }
        let id = state.new_id("j");
        let (kind, motions, run_dir) = match &spec {
            JobSpec::Train(t) => {
                let (motions, run_dir) = self.check_train(state, t)?;
                ("train", motions, Some(run_dir))
            }
            JobSpec::Eval(e) => ("eval", check_eval(state, e)?, None),
        };
        let checkpoint = match &spec {
            JobSpec::Eval(e) => e.checkpoint.clone(),
            JobSpec::Train(t) if t.resume => t.name.clone(),
            JobSpec::Train(_) => None,
        };
        let (events, _) = broadcast::channel(256);
        let job = Arc::new(Job {
            id: id.clone(),
            status: Mutex::new(JobStatus {
                id: id.clone(),
                kind,
                state: JobState::Queued,
                progress: 0.0,
                created: now(),
                started: None,
                finished: None,
                spec: spec.clone(),
                motions: motions.clone(),
                checkpoint,
                iteration: 0,
                global_step: 0,
                metrics: None,
                aps: Vec::new(),
                report: None,
                error: None,
            }),
            lines: Mutex::new(Vec::new()),
            cancel: Arc::new(AtomicBool::new(false)),
            eval_control: Arc::new(EvalControl::default()),
            events,
            thread: Mutex::new(None),
            run_dir,
        });
        let (j, st, slot) = (job.clone(), state.clone(), self.train_slot.clone());
        let handle = std::thread::Builder::new()
            .name(format!("job-{id}"))
            .spawn(move || {
                // A panic would leave the job running forever (holding a slot of the active-jobs limit): it ends
                // the job as failed instead, with the panic's message.
                let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &spec {
                    JobSpec::Train(t) => run_train(&j, &st, t, &motions, &slot),
                    JobSpec::Eval(e) => run_eval(&j, &st, e, &motions),
                }));
                let result = run.unwrap_or_else(|panic| {
                    Err(anyhow::anyhow!("internal error: the job panicked ({})", crate::panic_text(&panic)))
                });
                j.finish(result);
            })
            .map_err(|e| AppError::Internal(e.into()))?;
        *lock(&job.thread) = Some(handle);
        lock(&self.jobs).insert(id, job.clone());
        Ok(job)
    }

    fn check_train(&self, state: &AppState, t: &TrainSpec) -> ApiResult<(Vec<String>, PathBuf)> {
        state.robot(&t.robot)?;
        let motions = motion_ids(state, &t.motions)?;
        train_config(state, t, &motions)?; // checks every option
        let root = &state.inner.config.checkpoints_dir;
        let run_dir = match (&t.name, t.resume) {
            (Some(name), resume) => {
                check_id("checkpoint", name)?;
                let dir = root.join(name);
                if resume && !dir.join(ictrl_learn::checkpoint::LATEST_FILE).is_file() {
                    return Err(AppError::not_found(format!("cannot resume '{name}': no such training run")));
                }
                if !resume && dir.exists() {
                    return Err(AppError::Conflict(format!(
                        "checkpoint '{name}' already exists: pass \"resume\": true to continue it, or another name"
                    )));
                }
                dir
            }
            (None, true) => return Err(AppError::bad("resume needs the name of the run to continue")),
            (None, false) => {
                let stamp = jiff::Zoned::now().strftime("%Y%m%d-%H%M%S").to_string();
                let base = format!("{}-{stamp}", t.robot);
                let mut dir = root.join(&base);
                let mut k = 2;
                while dir.exists() {
                    dir = root.join(format!("{base}-{k}"));
                    k += 1;
                }
                dir
            }
        };
        if let Some(other) = self.writer_of(&run_dir) {
            return Err(AppError::Conflict(format!("job {} is already training into this checkpoint", other.id)));
        }
        Ok((motions, run_dir))
    }
}

/// Motion ids of a job's `motions` field.
fn motion_ids(state: &AppState, spec: &MotionsSpec) -> ApiResult<Vec<String>> {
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
    state.library().select(&choice).map_err(|e| match e {
        SelectError::UnknownMotion(_) => AppError::not_found(e.to_string()),
        SelectError::UnknownCategory { .. } => {
            AppError::bad(format!("motions must be a list of ids, \"all\" or a category; {e}"))
        }
        SelectError::Empty => AppError::bad("no motions given"),
    })
}

/// The training configuration of a job.
fn train_config(state: &AppState, t: &TrainSpec, motions: &[String]) -> ApiResult<TrainConfig> {
    if let Some(n) = t.envs
        && (n == 0 || n > 256)
    {
        return Err(AppError::bad(format!("envs must be between 1 and 256, got {n}")));
    }
    if let Some(n) = t.num_steps
        && (n == 0 || n > 4096)
    {
        return Err(AppError::bad(format!("num_steps must be between 1 and 4096, got {n}")));
    }
    if let Some(n) = t.update_epochs
        && (n == 0 || n > 64)
    {
        return Err(AppError::bad(format!("update_epochs must be between 1 and 64, got {n}")));
    }
    // A run killed before its first checkpoint resumes as a new run; any other failure to read it is the answer.
    let saved = match (t.resume, &t.name) {
        (true, Some(name)) => match ictrl_learn::checkpoint::load(&state.inner.config.checkpoints_dir.join(name)) {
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
        data_dir: Some(state.inner.config.data.root().to_path_buf()),
    }
    .config(saved.as_ref().map(|c| &c.config))
    .map_err(AppError::from)
}

fn check_eval(state: &AppState, e: &EvalSpec) -> ApiResult<Vec<String>> {
    let robot = match (&e.checkpoint, e.baseline.as_deref()) {
        (Some(id), None) => {
            let dir = checkpoint_dir(state, id)?;
            let policy = CheckpointPolicy::load(&dir)?;
            if let Some(r) = &e.robot
                && r != policy.robot()
            {
                return Err(AppError::bad(format!("checkpoint '{id}' is for {}, not {r}", policy.robot())));
            }
            policy.robot().to_string()
        }
        (None, Some("zero")) => {
            e.robot.clone().ok_or_else(|| AppError::bad("the zero baseline needs a robot"))?
        }
        (None, Some(other)) => return Err(AppError::bad(format!("unknown baseline '{other}' (only \"zero\")"))),
        _ => return Err(AppError::bad("give exactly one of checkpoint or baseline")),
    };
    state.robot(&robot)?;
    let motions = motion_ids(state, &e.motions)?;
    eval_options(e, None).validate()?;
    Ok(motions)
}

/// The evaluation options of a job; `policy_delta` is the checkpoint's δ, used when the job names none.
fn eval_options(e: &EvalSpec, policy_delta: Option<Delta>) -> EvalOptions {
    EvalOptions {
        env: EnvConfig { delta: e.delta.or(policy_delta).unwrap_or_default(), terrain: e.terrain, ..EnvConfig::evaluation() },
        episodes: e.episodes,
        noise_deg: e.noise_deg.clone(),
        seed: e.seed,
    }
}

/// The directory of checkpoint `id` (which must exist).
pub fn checkpoint_dir(state: &AppState, id: &str) -> ApiResult<PathBuf> {
    check_id("checkpoint", id)?;
    let dir = state.inner.config.checkpoints_dir.join(id);
    if !dir.is_dir() {
        return Err(AppError::not_found(format!("unknown checkpoint '{id}'")));
    }
    Ok(dir)
}

fn tracks(state: &AppState, robot: &str, motions: &[String]) -> Result<Vec<Arc<Track>>> {
    let entry = state.robot(robot).map_err(anyhow::Error::from)?;
    motions
        .iter()
        .map(|m| Ok(state.inner.references.get(&entry.robot, m).with_context(|| format!("retargeting {m}"))?.track.clone()))
        .collect()
}

fn run_train(job: &Job, state: &AppState, t: &TrainSpec, motions: &[String], slot: &Mutex<()>) -> Result<JobState> {
    // Wait for the training slot (one trainer at a time), staying cancellable.
    let _slot = loop {
        if job.cancel.load(Ordering::SeqCst) {
            return Ok(JobState::Cancelled);
        }
        match slot.try_lock() {
            Ok(guard) => break guard,
            Err(std::sync::TryLockError::Poisoned(p)) => break p.into_inner(),
            Err(std::sync::TryLockError::WouldBlock) => std::thread::sleep(Duration::from_millis(100)),
        }
    };
    job.set_state(JobState::Running);
    let run_dir = job.run_dir.clone().ok_or_else(|| anyhow!("training job without a run directory"))?;
    let run_id = run_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let config = train_config(state, t, motions).map_err(anyhow::Error::from)?;
    let tracks = tracks(state, &t.robot, motions)?;
    let started = Instant::now();
    let (minutes, steps) = (t.minutes, t.steps);
    let summary = ictrl_learn::train(config, tracks, &run_dir, t.resume, job.cancel.clone(), |log: &IterationLog| {
        let mut progress = 0.0f64;
        if let Some(n) = steps {
            progress = progress.max(log.global_step as f64 / n.max(1) as f64);
        }
        if let Some(m) = minutes {
            progress = progress.max(started.elapsed().as_secs_f64() / (m * 60.0));
        }
        let progress = progress.clamp(0.0, 1.0);
        let mut line = serde_json::Map::new();
        line.insert("iteration".into(), json!(log.iteration));
        line.insert("global_step".into(), json!(log.global_step));
        line.insert("time_s".into(), json!(log.time_s));
        for (k, v) in &log.metrics {
            line.insert(k.clone(), json!(v));
        }
        let line = Value::Object(line);
        let checkpoint = log.checkpoint.as_ref().map(|_| run_id.clone());
        {
            let mut s = lock(&job.status);
            s.progress = progress;
            s.iteration = log.iteration;
            s.global_step = log.global_step;
            s.metrics = Some(log.metrics.clone());
            s.aps = log.aps.clone();
            if checkpoint.is_some() {
                s.checkpoint = checkpoint.clone();
            }
        }
        lock(&job.lines).push(line.clone());
        job.emit(json!({
            "type": "metrics", "state": JobState::Running, "progress": progress, "iteration": log.iteration,
            "global_step": log.global_step, "metrics": line, "aps": log.aps, "checkpoint": checkpoint,
        }));
    })?;
    if summary.checkpoint.is_some() {
        lock(&job.status).checkpoint = Some(run_id);
    }
    Ok(match summary.stop {
        StopReason::Budget => JobState::Done,
        StopReason::Cancelled => JobState::Cancelled,
    })
}

fn run_eval(job: &Job, state: &AppState, e: &EvalSpec, motions: &[String]) -> Result<JobState> {
    job.set_state(JobState::Running);
    let control = job.eval_control.clone();
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // Progress events twice a second while the episodes run.
        scope.spawn(|| {
            while !done.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(500));
                job.emit(json!({"type": "progress", "state": JobState::Running, "progress": control.progress()}));
            }
        });
        let result = (|| -> Result<JobState> {
            let report = match &e.checkpoint {
                Some(id) => {
                    let dir = checkpoint_dir(state, id).map_err(anyhow::Error::from)?;
                    let policy = CheckpointPolicy::load(&dir)?;
                    let tracks = tracks(state, policy.robot(), motions)?;
                    let template = state.robot(policy.robot()).map_err(anyhow::Error::from)?.template.clone();
                    let options = eval_options(e, Some(policy.config().delta));
                    let report = ictrl_learn::evaluate_with(&policy, &template, &tracks, &options, &control)?;
                    save_report(&dir, &job.id, &report)?;
                    report
                }
                None => {
                    let robot = e.robot.clone().unwrap_or_default();
                    let entry = state.robot(&robot).map_err(anyhow::Error::from)?;
                    let tracks = tracks(state, &robot, motions)?;
                    let zero = ZeroPolicy { dof: entry.robot.dof() };
                    ictrl_learn::evaluate_with(&zero, &entry.template, &tracks, &eval_options(e, None), &control)?
                }
            };
            lock(&job.status).report = Some(report);
            Ok(JobState::Done)
        })();
        done.store(true, Ordering::SeqCst);
        result
    })
}

/// Directory of a checkpoint's evaluation reports.
pub const EVALS_DIR: &str = "evals";

/// Writes an evaluation report into `CHECKPOINT/evals/` (temp file + rename).
fn save_report(checkpoint: &Path, job: &str, report: &EvalReport) -> Result<()> {
    let dir = checkpoint.join(EVALS_DIR);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let stamp = jiff::Zoned::now().strftime("%Y%m%d-%H%M%S").to_string();
    let path = dir.join(format!("{stamp}-{job}.json"));
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_vec_pretty(report)?).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
