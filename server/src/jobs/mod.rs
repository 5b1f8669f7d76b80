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
//! Events ([`events::JobEvent`], broadcast as JSON text to `GET /api/jobs/{id}/events`): `metrics` after each
//! training iteration, `progress` while evaluating, `state` on state changes and `end` last.
//!
//! The module is the server's job domain: [`spec`] (what a job is asked to do, checked), [`train`] and
//! [`eval`] (what its thread runs) and the registry here. It knows the server only through [`JobHost`] and
//! answers with [`JobError`], which the API turns into HTTP statuses.

pub mod eval;
pub mod events;
pub mod spec;
pub mod train;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use ictrl_learn::{EvalControl, EvalReport, LearnError, MetricsLine, MotionPriority};
use ictrl_motions::MotionLibrary;
use ictrl_robots::Robot;
use ictrl_sim::env::Track;
use ictrl_sim::physics::RobotTemplate;
use serde::Serialize;
use tokio::sync::broadcast;

use events::JobEvent;

pub use eval::EVALS_DIR;
pub use spec::{EvalSpec, JobSpec, MotionsSpec, TrainSpec, checkpoint_dir};

/// Jobs queued or running at once (docs/API.md, "Limits").
pub const MAX_ACTIVE_JOBS: usize = 16;

/// Why a job could not be started or found.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The request is wrong (the message says how).
    #[error("{0}")]
    Invalid(String),
    /// It names something that does not exist (a robot, motion, checkpoint or job).
    #[error("{0}")]
    NotFound(String),
    /// It collides with what exists (a run name taken, a run already being trained).
    #[error("{0}")]
    Conflict(String),
    /// The most jobs the server takes at once are queued or running.
    #[error("{0}")]
    TooMany(String),
    /// A learn error (its kind says whose fault: bad options, a missing or damaged checkpoint).
    #[error(transparent)]
    Learn(#[from] LearnError),
    #[error(transparent)]
    Internal(anyhow::Error),
}

pub type JobResult<T> = std::result::Result<T, JobError>;

/// What jobs need from the server they run in.
pub trait JobHost: Clone + Send + Sync + 'static {
    /// A fresh job id.
    fn new_job_id(&self) -> String;
    /// A loaded robot and its physics template.
    fn robot(&self, name: &str) -> JobResult<(Arc<Robot>, Arc<RobotTemplate>)>;
    /// The motion library (shipped clips and the user's).
    fn library(&self) -> Arc<MotionLibrary>;
    /// The reference track of `motion` on `robot` (retargeted once, then cached).
    fn track(&self, robot: &Robot, motion: &str) -> Result<Arc<Track>>;
    /// Where checkpoints (training runs) live.
    fn checkpoints_dir(&self) -> &Path;
    /// The data directory (robots and motions).
    fn data_root(&self) -> &Path;
}

/// A valid id: 1–64 of `[A-Za-z0-9_.-]`, not `.` or `..` (ids are never paths).
pub fn check_id(kind: &str, id: &str) -> JobResult<()> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id != "."
        && id != ".."
        && id.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok { Ok(()) } else { Err(JobError::Invalid(format!("invalid {kind} id '{id}'"))) }
}

/// Where a job stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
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


/// What `GET /api/jobs/{id}` reports.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct JobStatus {
    pub id: String,
    /// `train` or `eval`.
    pub kind: &'static str,
    pub state: JobState,
    /// Fraction of the budget (training) or of the episodes (evaluation) done, 0..1.
    pub progress: f64,
    pub created: String,
    pub started: Option<String>,
    pub finished: Option<String>,
    /// The request that started the job, with its defaults filled in.
    #[schema(value_type = Object)]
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
    #[schema(value_type = Vec<Object>)]
    pub aps: Vec<MotionPriority>,
    /// Evaluation: the report once done (`ictrl_learn::EvalReport`).
    #[schema(value_type = Option<Object>)]
    pub report: Option<EvalReport>,
    pub error: Option<String>,
    /// A resumed training: the run's own settings where the request's would differ (the resume rule keeps
    /// the run's recipe), one `path: the run's A (this call: B)` each; empty otherwise.
    pub kept: Vec<String>,
}

/// A job as listed.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct JobSummary {
    pub id: String,
    /// `train` or `eval`.
    pub kind: String,
    pub state: JobState,
    /// 0..1.
    pub progress: f64,
    pub created: String,
    pub checkpoint: Option<String>,
    pub robot: Option<String>,
    pub motions: Vec<String>,
}

/// One job.
pub struct Job {
    pub id: String,
    status: Mutex<JobStatus>,
    /// Every metrics line so far (training).
    lines: Mutex<Vec<MetricsLine>>,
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

    /// The list entry: id, kind, state, progress, created, checkpoint, robot, motions.
    pub fn summary(&self) -> JobSummary {
        let s = self.status();
        JobSummary {
            robot: robot_of(&s.spec),
            id: s.id,
            kind: s.kind.to_string(),
            state: s.state,
            progress: s.progress,
            created: s.created,
            checkpoint: s.checkpoint,
            motions: s.motions,
        }
    }

    pub fn metrics_lines(&self) -> Vec<MetricsLine> {
        lock(&self.lines).clone()
    }

    /// Asks the job to stop (it keeps its last checkpoint).
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
        self.eval_control.cancel.store(true, Ordering::SeqCst);
    }

    fn emit(&self, event: &JobEvent) {
        let _ = self.events.send(event.to_text().into());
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
            JobEvent::state(&s)
        };
        self.emit(&msg);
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
            JobEvent::end(&s)
        };
        tracing::info!("job {} ended: {:?}", self.id, state);
        self.emit(&msg);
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
        JobSpec::Train(t) => Some(t.options.robot.clone()),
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
    pub fn get(&self, id: &str) -> JobResult<Arc<Job>> {
        check_id("job", id)?;
        lock(&self.jobs).get(id).cloned().ok_or_else(|| JobError::NotFound(format!("unknown job '{id}'")))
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
    pub fn start<H: JobHost>(&self, host: &H, spec: JobSpec) -> JobResult<Arc<Job>> {
        let active = lock(&self.jobs).values().filter(|j| j.status().state.is_active()).count();
        if active >= MAX_ACTIVE_JOBS {
            return Err(JobError::TooMany(format!(
                "{active} jobs are queued or running, the most the server takes at once: wait for one, or cancel one"
            )));
        }
        let id = host.new_job_id();
        let (kind, motions, run_dir, kept) = match &spec {
            JobSpec::Train(t) => {
                let checked = self.check_train(host, t)?;
                ("train", checked.motions, Some(checked.run_dir), checked.kept)
            }
            JobSpec::Eval(e) => ("eval", spec::check_eval(host, e)?, None, Vec::new()),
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
                kept,
            }),
            lines: Mutex::new(Vec::new()),
            cancel: Arc::new(AtomicBool::new(false)),
            eval_control: Arc::new(EvalControl::default()),
            events,
            thread: Mutex::new(None),
            run_dir,
        });
        let (j, st, slot) = (job.clone(), host.clone(), self.train_slot.clone());
        let handle = std::thread::Builder::new()
            .name(format!("job-{id}"))
            .spawn(move || {
                // A panic would leave the job running forever (holding a slot of the active-jobs limit): it ends
                // the job as failed instead, with the panic's message.
                let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &spec {
                    JobSpec::Train(t) => train::run_train(&j, &st, t, &motions, &slot),
                    JobSpec::Eval(e) => eval::run_eval(&j, &st, e, &motions),
                }));
                let result = run.unwrap_or_else(|panic| {
                    Err(anyhow::anyhow!("internal error: the job panicked ({})", crate::panic_text(&panic)))
                });
                j.finish(result);
            })
            .map_err(|e| JobError::Internal(e.into()))?;
        *lock(&job.thread) = Some(handle);
        lock(&self.jobs).insert(id, job.clone());
        Ok(job)
    }

    fn check_train(&self, host: &impl JobHost, t: &TrainSpec) -> JobResult<CheckedTrain> {
        host.robot(&t.options.robot)?;
        let motions = spec::motion_ids(host, &t.motions)?;
        let config = spec::train_config(host, t, &motions)?; // checks every option
        let kept = t.options.kept_on_resume(&motions, &config);
        let root = host.checkpoints_dir();
        let run_dir = match (&t.name, t.resume) {
            (Some(name), resume) => {
                check_id("checkpoint", name)?;
                let dir = root.join(name);
                if resume && !dir.join(ictrl_learn::checkpoint::LATEST_FILE).is_file() {
                    return Err(JobError::NotFound(format!("cannot resume '{name}': no such training run")));
                }
                if !resume && dir.exists() {
                    return Err(JobError::Conflict(format!(
                        "checkpoint '{name}' already exists: pass \"resume\": true to continue it, or another name"
                    )));
                }
                dir
            }
            (None, true) => return Err(JobError::Invalid("resume needs the name of the run to continue".into())),
            (None, false) => {
                let stamp = jiff::Zoned::now().strftime("%Y%m%d-%H%M%S").to_string();
                let base = format!("{}-{stamp}", t.options.robot);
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
            return Err(JobError::Conflict(format!("job {} is already training into this checkpoint", other.id)));
        }
        Ok(CheckedTrain { motions, run_dir, kept })
    }
}

/// A training request that may start: its motions, its run directory and what a resume keeps of the run's own.
struct CheckedTrain {
    motions: Vec<String>,
    run_dir: PathBuf,
    kept: Vec<String>,
}


fn tracks(host: &impl JobHost, robot: &str, motions: &[String]) -> Result<Vec<Arc<Track>>> {
    let (robot, _) = host.robot(robot)?;
    motions.iter().map(|m| host.track(&robot, m).with_context(|| format!("retargeting {m}"))).collect()
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicU64;

    use ictrl_robots::DataDir;
    use serde_json::{Value, json};

    use super::*;
    use crate::references::ReferenceStore;

    /// A host with BRUCE, the shipped library and a scratch checkpoints folder.
    #[derive(Clone)]
    struct TestHost(Arc<TestInner>);

    struct TestInner {
        data: DataDir,
        robot: Arc<Robot>,
        template: Arc<RobotTemplate>,
        references: ReferenceStore,
        checkpoints: PathBuf,
        next: AtomicU64,
    }

    impl TestHost {
        fn new(name: &str) -> Self {
            let data = DataDir::resolve(None).expect("data directory");
            let robot = Arc::new(Robot::load(&data, "bruce").expect("bruce"));
            let template = Arc::new(RobotTemplate::new(robot.clone()).expect("template"));
            let library = Arc::new(MotionLibrary::from_data(&data).expect("library"));
            let checkpoints = std::env::temp_dir().join(format!("ictrl-jobs-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&checkpoints);
            std::fs::create_dir_all(&checkpoints).expect("checkpoints dir");
            let references = ReferenceStore::new(library).expect("references");
            Self(Arc::new(TestInner { data, robot, template, references, checkpoints, next: AtomicU64::new(1) }))
        }
    }

    impl JobHost for TestHost {
        fn new_job_id(&self) -> String {
            format!("j{}", self.0.next.fetch_add(1, Ordering::Relaxed))
        }
        fn robot(&self, name: &str) -> JobResult<(Arc<Robot>, Arc<RobotTemplate>)> {
            if name == "bruce" {
                Ok((self.0.robot.clone(), self.0.template.clone()))
            } else {
                Err(JobError::NotFound(format!("unknown robot '{name}'")))
            }
        }
        fn library(&self) -> Arc<MotionLibrary> {
            self.0.references.library()
        }
        fn track(&self, robot: &Robot, motion: &str) -> Result<Arc<Track>> {
            Ok(self.0.references.get(robot, motion)?.track.clone())
        }
        fn checkpoints_dir(&self) -> &Path {
            &self.0.checkpoints
        }
        fn data_root(&self) -> &Path {
            self.0.data.root()
        }
    }

    fn train(json: Value) -> TrainSpec {
        serde_json::from_value(json).expect("a train spec")
    }

    #[test]
    fn motions_resolve_to_ids_or_a_named_error() {
        let host = TestHost::new("motions");
        let all = spec::motion_ids(&host, &MotionsSpec::Named("all".into())).expect("all");
        assert_eq!(all.len(), host.library().len());
        let walks = spec::motion_ids(&host, &MotionsSpec::Named("walk".into())).expect("walk");
        assert!(!walks.is_empty() && walks.len() < all.len(), "{walks:?}");
        let one = spec::motion_ids(&host, &MotionsSpec::Ids(vec!["cmu_07_01".into()])).expect("one");
        assert_eq!(one, ["cmu_07_01"]);
        assert!(matches!(spec::motion_ids(&host, &MotionsSpec::Ids(vec!["cmu_99_99".into()])), Err(JobError::NotFound(_))));
        assert!(matches!(spec::motion_ids(&host, &MotionsSpec::Named("juggling".into())), Err(JobError::Invalid(_))));
        assert!(matches!(spec::motion_ids(&host, &MotionsSpec::Ids(vec![])), Err(JobError::Invalid(_))));
        assert!(matches!(spec::motion_ids(&host, &MotionsSpec::Ids(vec!["../x".into()])), Err(JobError::Invalid(_))));
    }

    #[test]
    fn a_training_request_is_checked_before_a_job_exists() {
        let host = TestHost::new("train-checks");
        let jobs = Jobs::default();
        let base = json!({"robot": "bruce", "motions": ["cmu_07_01"], "steps": 1024});
        let with = |extra: Value| {
            let mut v = base.clone();
            v.as_object_mut().expect("object").extend(extra.as_object().expect("object").clone());
            train(v)
        };
        assert!(serde_json::from_value::<TrainSpec>(json!({"robot": "bruce", "motions": "all", "epochs": 3})).is_err());
        assert!(matches!(jobs.check_train(&host, &with(json!({"resume": true}))), Err(JobError::Invalid(_))));
        assert!(matches!(
            jobs.check_train(&host, &with(json!({"resume": true, "name": "nothing"}))),
            Err(JobError::NotFound(_))
        ));
        std::fs::create_dir_all(host.checkpoints_dir().join("taken")).expect("dir");
        assert!(matches!(jobs.check_train(&host, &with(json!({"name": "taken"}))), Err(JobError::Conflict(_))));
        assert!(matches!(
            jobs.check_train(&host, &with(json!({"envs": 0}))),
            Err(JobError::Learn(LearnError::Invalid(e))) if e.contains("envs")
        ));
        assert!(matches!(jobs.check_train(&host, &with(json!({"robot": "h2"}))), Err(JobError::NotFound(_))));
        let checked = jobs.check_train(&host, &with(json!({"name": "fresh"}))).expect("a valid request");
        assert_eq!((checked.motions.as_slice(), checked.run_dir), (["cmu_07_01".to_string()].as_slice(), host.checkpoints_dir().join("fresh")));
        assert!(jobs.list().is_empty(), "checking starts nothing");
    }

    #[test]
    fn an_evaluation_job_runs_to_done_with_its_report() {
        let host = TestHost::new("eval-job");
        let jobs = Jobs::default();
        let spec: JobSpec = serde_json::from_value(
            json!({"kind": "eval", "baseline": "zero", "robot": "bruce", "motions": ["cmu_07_01"], "noise_deg": [0, 5]}),
        )
        .expect("spec");
        let job = jobs.start(&host, spec).expect("started");
        let mut events = job.events.subscribe();
        let deadline = Instant::now() + Duration::from_secs(120);
        while !job.is_finished() {
            assert!(Instant::now() < deadline, "the evaluation did not end");
            std::thread::sleep(Duration::from_millis(20));
        }
        let status = job.status();
        assert_eq!(status.state, JobState::Done, "{:?}", status.error);
        assert_eq!(status.progress, 1.0);
        let report = status.report.expect("a report");
        assert_eq!(report.levels.len(), 2);
        assert_eq!(report.levels[0].motions[0].motion, "cmu_07_01");
        let mut last = None;
        while let Ok(m) = events.try_recv() {
            last = Some(m);
        }
        let last: Value = serde_json::from_str(&last.expect("events")).expect("json");
        assert_eq!((last["type"].as_str(), last["state"].as_str()), (Some("end"), Some("done")), "{last}");
        assert!(matches!(jobs.get("j999"), Err(JobError::NotFound(_))));
        assert!(Arc::ptr_eq(&jobs.get(&job.id).expect("listed"), &job));
    }
}
