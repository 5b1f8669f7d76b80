//! The one error type of the sim crate.

/// What can go wrong while building or stepping a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Robot(#[from] ictrl_robots::RobotError),
    #[error("physics: {0}")]
    Physics(String),
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = SimError> = std::result::Result<T, E>;
