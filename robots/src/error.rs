//! The one error type of the robots crate.

use std::path::PathBuf;

/// Everything that can go wrong while finding, reading or checking a robot.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("unknown robot '{name}'; known robots: {known}")]
    UnknownRobot { name: String, known: String },
    #[error("robot config '{name}' is invalid: {detail}")]
    BadConfig { name: String, detail: String },
    #[error("data directory problem: {0}")]
    DataDir(String),
    #[error("cannot read URDF {path}: {detail}")]
    Urdf { path: PathBuf, detail: String },
    #[error("URDF {path} is inconsistent: {detail}")]
    UrdfStructure { path: PathBuf, detail: String },
    #[error("mesh {path} (collision of link '{link}'): {detail}")]
    Mesh { path: PathBuf, link: String, detail: String },
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = RobotError> = std::result::Result<T, E>;
