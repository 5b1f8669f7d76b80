//! The one error type of the learn crate.

use std::path::{Path, PathBuf};

/// What can go wrong while training, checkpointing or evaluating.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A bad option or input (the message says which and why).
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Sim(#[from] ictrl_sim::SimError),
    #[error(transparent)]
    Robot(#[from] ictrl_robots::RobotError),
    /// A checkpoint or policy directory that does not exist or lacks a file.
    #[error("checkpoint {path}: {detail}")]
    MissingCheckpoint { path: PathBuf, detail: String },
    /// A checkpoint file that exists but cannot be read back (truncated, edited, other format).
    #[error("checkpoint file {path} is corrupt: {detail}")]
    CorruptCheckpoint { path: PathBuf, detail: String },
    /// A checkpoint for another robot or observation layout than the one asked for.
    #[error("checkpoint {path} does not fit: {detail}")]
    Mismatch { path: PathBuf, detail: String },
    /// The caller's cancel flag stopped the work.
    #[error("cancelled")]
    Cancelled,
    #[error("{context}: {source}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
}

impl LearnError {
    /// A checkpoint file at `path` that cannot be read back, for the reason `e`.
    pub(crate) fn corrupt(path: &Path, e: impl std::fmt::Display) -> Self {
        LearnError::CorruptCheckpoint { path: path.to_path_buf(), detail: e.to_string() }
    }

    pub(crate) fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> Self {
        let context = context.into();
        move |source| LearnError::Io { context, source }
    }
}

pub type Result<T, E = LearnError> = std::result::Result<T, E>;

/// `Ok` when the checkpoint file at `path` exists, else [`LearnError::MissingCheckpoint`].
pub(crate) fn require_file(path: &Path) -> Result<()> {
    if path.is_file() {
        Ok(())
    } else {
        Err(LearnError::MissingCheckpoint { path: path.to_path_buf(), detail: "file is missing".into() })
    }
}
