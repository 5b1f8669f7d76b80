//! Shared helpers for the integration tests: where the real data lives.

#![allow(dead_code)]

use ictrl_motions::MotionLibrary;
use std::path::{Path, PathBuf};

/// The shared data directory: `$ICTRL_DATA`, or else `../shared` next to the workspace root.
pub fn data_dir() -> PathBuf {
    match std::env::var_os("ICTRL_DATA") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
    }
}

/// The motions directory (`manifest.json` and `cmu/*.bvh`).
pub fn motions_dir() -> PathBuf {
    data_dir().join("motions")
}

pub fn library() -> MotionLibrary {
    let dir = motions_dir();
    MotionLibrary::load(&dir)
        .unwrap_or_else(|e| panic!("loading the motion library from {}: {e}", dir.display()))
}

/// The text of a clip's BVH file.
pub fn clip_text(library: &MotionLibrary, id: &str) -> String {
    let path = library.bvh_path(id).expect("known id");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
}

/// Median of a non-empty list.
pub fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}
