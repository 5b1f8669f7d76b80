//! [`RetargetError`]: everything that can go wrong while retargeting or caching a reference.

use std::io;
use std::path::PathBuf;

use crate::library::LibraryError;

/// Why a reference motion could not be made, read or cached.
#[derive(Debug, thiserror::Error)]
pub enum RetargetError {
    #[error("robot '{robot}': [retarget] config: {detail}")]
    Config { robot: String, detail: String },
    #[error("the human skeleton has no joint '{0}' (the retargeter expects the CMU skeleton)")]
    MissingHumanJoint(String),
    #[error("the human motion has no frames")]
    NoFrames,
    #[error("retargeting gave a non-finite value at frame {frame}")]
    NotFinite { frame: usize },
    #[error("reference '{motion}' for robot '{robot}' is invalid: {detail}")]
    InvalidReference {
        robot: String,
        motion: String,
        detail: String,
    },
    #[error(transparent)]
    Library(#[from] LibraryError),
    #[error("no cache directory: set ICTRL_CACHE (or XDG_CACHE_HOME or HOME)")]
    NoCacheDir,
    #[error("cache file {}: {source}", path.display())]
    CacheIo { path: PathBuf, source: io::Error },
    #[error("cannot serialise reference: {0}")]
    Serialize(#[from] serde_json::Error),
}

pub type Result<T, E = RetargetError> = std::result::Result<T, E>;
