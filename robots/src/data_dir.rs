//! Where the shared assets live: robots (URDF + meshes) and motions (manifest + BVH clips).
//!
//! The data directory is given by `--data DIR`, else by the `ICTRL_DATA` environment variable, else it is
//! `../shared` next to the checkout (looked for relative to the current directory, then relative to the
//! workspace this binary was built from). It is never copied into the repository.

use std::path::{Path, PathBuf};

use crate::error::{Result, RobotError};

/// Environment variable naming the data directory.
pub const DATA_ENV: &str = "ICTRL_DATA";

/// A checked data directory: it holds `robots/` and `motions/manifest.json`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataDir {
    root: PathBuf,
    /// The user's own motions (see the motions crate's `user` module); not part of the shipped data.
    user_motions: Option<PathBuf>,
}

impl DataDir {
    /// Resolves the data directory: `explicit` (from `--data`), else `$ICTRL_DATA`, else `../shared`.
    ///
    /// Fails with one message that names every place looked at and what was missing there.
    pub fn resolve(explicit: Option<&Path>) -> Result<Self> {
        if let Some(dir) = explicit {
            return Self::open(dir).map_err(|e| RobotError::DataDir(format!("--data {}: {e}", dir.display())));
        }
        if let Some(dir) = std::env::var_os(DATA_ENV).filter(|v| !v.is_empty()) {
            let dir = PathBuf::from(dir);
            return Self::open(&dir)
                .map_err(|e| RobotError::DataDir(format!("{DATA_ENV}={}: {e}", dir.display())));
        }
        let candidates = [
            PathBuf::from("../shared"),
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
        ];
        let mut problems = Vec::new();
        for dir in &candidates {
            match Self::open(dir) {
                Ok(d) => return Ok(d),
                Err(e) => problems.push(format!("{}: {e}", dir.display())),
            }
        }
        Err(RobotError::DataDir(format!(
            "no data directory given (--data DIR or {DATA_ENV}) and none found by default; looked at {}",
            problems.join("; ")
        )))
    }

    /// Opens `dir` as a data directory, checking that its two parts are there.
    pub fn open(dir: &Path) -> Result<Self, String> {
        if !dir.is_dir() {
            return Err("not a directory".into());
        }
        let mut missing = Vec::new();
        if !dir.join("robots").is_dir() {
            missing.push("robots/ (robots/<name>/<name>.urdf with meshes)");
        }
        if !dir.join("motions/manifest.json").is_file() {
            missing.push("motions/manifest.json (with the BVH clips beside it)");
        }
        if !missing.is_empty() {
            return Err(format!("missing {}", missing.join(" and ")));
        }
        let root = dir.canonicalize().map_err(|e| e.to_string())?;
        Ok(Self { root, user_motions: None })
    }

    /// The data directory itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `robots/` inside the data directory.
    pub fn robots_dir(&self) -> PathBuf {
        self.root.join("robots")
    }

    /// `motions/` inside the data directory.
    pub fn motions_dir(&self) -> PathBuf {
        self.root.join("motions")
    }

    /// The same data with the user's motions folder `dir` (which need not exist yet).
    pub fn with_user_motions(mut self, dir: Option<PathBuf>) -> Self {
        self.user_motions = dir;
        self
    }

    /// The user's motions folder, if one was given.
    pub fn user_motions_dir(&self) -> Option<&Path> {
        self.user_motions.as_deref()
    }
}
