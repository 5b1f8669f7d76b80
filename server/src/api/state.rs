//! Shared server state: the data directory, loaded robots, the motion library and the live sessions.

use std::collections::{BTreeMap, HashMap};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use ictrl_motions::MotionLibrary;
use ictrl_robots::{DataDir, Robot, robot_names};
use ictrl_sim::env::Track;
use ictrl_sim::physics::RobotTemplate;

use super::error::{AppError, ApiResult};
use crate::references::ReferenceStore;
use crate::jobs::{JobError, JobHost, JobResult, Jobs};
use crate::rollouts::Session;

/// Settings the server starts with.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub data: DataDir,
    /// Where checkpoints live (default `checkpoints/` of the checkout).
    pub checkpoints_dir: PathBuf,
    /// The browser client (default `web/` of the checkout).
    pub web_dir: PathBuf,
    /// Where rollout recordings are written.
    pub recordings_dir: PathBuf,
}

/// One robot, loaded.
pub struct RobotEntry {
    pub robot: Arc<Robot>,
    pub template: Arc<RobotTemplate>,
}

pub struct Inner {
    pub config: ServerConfig,
    pub robots: BTreeMap<String, RobotEntry>,
    pub references: ReferenceStore,
    pub sessions: Mutex<HashMap<String, Arc<Session>>>,
    pub jobs: Jobs,
    /// Held while a user clip is added or removed (one change to the user motions folder at a time).
    pub user_motions: Mutex<()>,
    next_id: AtomicU64,
}

/// What jobs need of the server: its robots, motions, references and folders.
impl JobHost for AppState {
    fn new_job_id(&self) -> String {
        self.new_id("j")
    }

    fn robot(&self, name: &str) -> JobResult<(Arc<Robot>, Arc<RobotTemplate>)> {
        crate::jobs::check_id("robot", name)?;
        let entry = self.inner.robots.get(name).ok_or_else(|| {
            JobError::NotFound(format!(
                "unknown robot '{name}'; known: {}",
                self.inner.robots.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })?;
        Ok((entry.robot.clone(), entry.template.clone()))
    }

    fn library(&self) -> Arc<MotionLibrary> {
        AppState::library(self)
    }

    fn track(&self, robot: &Robot, motion: &str) -> Result<Arc<Track>> {
        Ok(self.inner.references.get(robot, motion)?.track.clone())
    }

    fn checkpoints_dir(&self) -> &Path {
        &self.inner.config.checkpoints_dir
    }

    fn data_root(&self) -> &Path {
        self.inner.config.data.root()
    }
}

/// The state every handler gets (cheap to clone).
#[derive(Clone)]
pub struct AppState {
    pub inner: Arc<Inner>,
}

impl AppState {
    /// Loads every robot and the motion library.
    pub fn new(config: ServerConfig) -> Result<Self> {
        let mut robots = BTreeMap::new();
        for name in robot_names() {
            let robot = Arc::new(Robot::load(&config.data, name).with_context(|| format!("loading robot {name}"))?);
            let template = Arc::new(RobotTemplate::new(robot.clone())?);
            robots.insert(name.to_string(), RobotEntry { robot, template });
        }
        let library = Arc::new(MotionLibrary::from_data(&config.data)?);
        let references = ReferenceStore::new(library)?;
        std::fs::create_dir_all(&config.recordings_dir)
            .with_context(|| format!("creating {}", config.recordings_dir.display()))?;
        Ok(Self {
            inner: Arc::new(Inner {
                config,
                robots,
                references,
                sessions: Mutex::new(HashMap::new()),
                jobs: Jobs::default(),
                user_motions: Mutex::new(()),
                next_id: AtomicU64::new(1),
            }),
        })
    }

    pub fn robot(&self, name: &str) -> ApiResult<&RobotEntry> {
        super::error::check_id("robot", name)?;
        self.inner.robots.get(name).ok_or_else(|| {
            AppError::not_found(format!(
                "unknown robot '{name}'; known: {}",
                self.inner.robots.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })
    }

    /// The motion library as it is now (shipped and user clips).
    pub fn library(&self) -> Arc<MotionLibrary> {
        self.inner.references.library()
    }

    /// A fresh id with a prefix (`r1`, `j2`, ...).
    pub fn new_id(&self, prefix: &str) -> String {
        format!("{prefix}{}", self.inner.next_id.fetch_add(1, Ordering::Relaxed))
    }

    /// Stops every rollout session (their streams end).
    pub fn stop_sessions(&self) {
        let sessions: Vec<Arc<Session>> = match self.inner.sessions.lock() {
            Ok(mut s) => s.drain().map(|(_, v)| v).collect(),
            Err(_) => return,
        };
        for s in sessions {
            s.send(crate::rollouts::Command::Stop);
        }
    }

    pub fn session(&self, id: &str) -> ApiResult<Arc<Session>> {
        super::error::check_id("rollout", id)?;
        let sessions = self.inner.sessions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?;
        sessions.get(id).cloned().ok_or_else(|| AppError::not_found(format!("unknown rollout '{id}'")))
    }
}
