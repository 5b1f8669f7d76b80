//! The on-disk cache of references: retarget once, load afterwards.
//!
//! # Where
//!
//! The cache directory is `$ICTRL_CACHE`, else `$XDG_CACHE_HOME/ictrl`, else `$HOME/.cache/ictrl`
//! ([`default_cache_dir`]). A reference lives in `<dir>/references/<robot>/<clip id>.<retargeter id>.json`.
//!
//! # Key
//!
//! An entry is valid for one key: SHA-256 over the robot name, clip id, retargeter id and version, the robot
//! config (as JSON), the URDF file, the BVH file and the clip conversion settings. A different key (a changed
//! BVH, config, URDF or retargeter) makes the entry stale; it is rebuilt and overwritten.
//!
//! # File format
//!
//! Line 1 is a JSON header `{"format": "ictrl-reference-cache", "format_version": 1, "key": "<hex>",
//! "payload_sha256": "<hex>"}`; the rest of the file is the payload, JSON `{"reference": ReferenceMotion,
//! "report": RetargetReport}`, whose SHA-256 must equal `payload_sha256`. A file that fails any check (header,
//! key, checksum, JSON, or the reference not fitting the robot) is never trusted: it is rebuilt. Files are
//! written to a temporary name and renamed, so readers never see half a file.

use std::path::{Path, PathBuf};

use ictrl_robots::Robot;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::bvh::Bvh;
use crate::human::{CMU_UNIT_M, DEFAULT_TARGET_FPS, HumanMotion};
use crate::library::{LibraryError, MotionLibrary};
use crate::retarget::error::{Result, RetargetError};
use crate::retarget::quality::RetargetReport;
use crate::retarget::reference::ReferenceMotion;
use crate::retarget::retarget_with_report;
use crate::retarget::retargeter::Retargeter;

/// Environment variable naming the cache directory.
pub const CACHE_ENV: &str = "ICTRL_CACHE";

const FORMAT: &str = "ictrl-reference-cache";
const FORMAT_VERSION: u32 = 1;

/// The cache directory: `$ICTRL_CACHE`, else `$XDG_CACHE_HOME/ictrl`, else `$HOME/.cache/ictrl`.
pub fn default_cache_dir() -> Result<PathBuf> {
    let var = |name: &str| std::env::var_os(name).map(PathBuf::from);
    cache_dir_from(var(CACHE_ENV), var("XDG_CACHE_HOME"), var("HOME"))
}

/// [`default_cache_dir`] for given values of `ICTRL_CACHE`, `XDG_CACHE_HOME` and `HOME` (empty = unset).
pub fn cache_dir_from(
    ictrl_cache: Option<PathBuf>,
    xdg_cache_home: Option<PathBuf>,
    home: Option<PathBuf>,
) -> Result<PathBuf> {
    let set = |v: Option<PathBuf>| v.filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = set(ictrl_cache) {
        return Ok(dir);
    }
    if let Some(dir) = set(xdg_cache_home) {
        return Ok(dir.join("ictrl"));
    }
    set(home)
        .map(|home| home.join(".cache").join("ictrl"))
        .ok_or(RetargetError::NoCacheDir)
}

/// What the cache held for a request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheOutcome {
    /// A valid entry was loaded.
    Hit,
    /// There was no entry; one was made.
    Missing,
    /// The entry was made from other inputs (key mismatch); it was rebuilt.
    Stale,
    /// The entry could not be trusted (the reason); it was rebuilt.
    Corrupt(String),
}

/// A reference with its report, from the cache or freshly made.
#[derive(Debug, Clone)]
pub struct Cached {
    pub reference: ReferenceMotion,
    pub report: RetargetReport,
    pub outcome: CacheOutcome,
    /// The cache file.
    pub path: PathBuf,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: String,
    format_version: u32,
    key: String,
    payload_sha256: String,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Payload {
    reference: ReferenceMotion,
    report: RetargetReport,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of `bytes` in lowercase hex (the cache's checksums and keys).
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// File name characters other than ASCII letters, digits, `-`, `_` and `.` become `_`.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Path of the cache file for `robot`, `clip_id` and `retargeter` in `cache_dir`.
pub fn cache_path(
    cache_dir: &Path,
    robot: &Robot,
    clip_id: &str,
    retargeter: &dyn Retargeter,
) -> PathBuf {
    cache_dir
        .join("references")
        .join(file_safe(robot.name()))
        .join(format!(
            "{}.{}.json",
            file_safe(clip_id),
            file_safe(retargeter.id())
        ))
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RetargetError + '_ {
    move |source| RetargetError::CacheIo {
        path: path.to_path_buf(),
        source,
    }
}

/// Loads the reference of `clip_id` on `robot` from the cache in `cache_dir`, or retargets it (and caches it)
/// when there is no valid entry. A cache hit returns exactly the data a miss returned.
pub fn load_or_retarget(
    cache_dir: &Path,
    robot: &Robot,
    library: &MotionLibrary,
    clip_id: &str,
    retargeter: &dyn Retargeter,
) -> Result<(ReferenceMotion, RetargetReport)> {
    let cached = load_or_retarget_traced(cache_dir, robot, library, clip_id, retargeter)?;
    Ok((cached.reference, cached.report))
}

/// Like [`load_or_retarget`], also saying what the cache held and where the file is.
pub fn load_or_retarget_traced(
    cache_dir: &Path,
    robot: &Robot,
    library: &MotionLibrary,
    clip_id: &str,
    retargeter: &dyn Retargeter,
) -> Result<Cached> {
    let entry = library
        .get(clip_id)
        .ok_or_else(|| LibraryError::UnknownMotion {
            id: clip_id.to_string(),
            available: library.len(),
        })?;
    let bvh_path = library.bvh_path(clip_id)?;
    let bvh_bytes = std::fs::read(&bvh_path).map_err(|source| LibraryError::BvhRead {
        path: bvh_path.clone(),
        source,
    })?;
    let urdf_bytes =
        std::fs::read(&robot.model.urdf_path).map_err(io_err(&robot.model.urdf_path))?;
    let conversion = library.clip_config(clip_id, Some(DEFAULT_TARGET_FPS))?;

    let mut hasher = Sha256::new();
    let config_json = serde_json::to_string(&robot.config)?;
    let mut conversion_text = format!(
        "unit {CMU_UNIT_M} skip {} fps {DEFAULT_TARGET_FPS} {:?}",
        conversion.skip_first_frame, conversion.target_fps
    );
    // Shipped clips keep the key they always had; a user's clip adds how its file is read.
    if let Some(settings) = &entry.import {
        conversion_text.push_str(" import ");
        conversion_text.push_str(&serde_json::to_string(settings)?);
    }
    for part in [
        FORMAT.as_bytes(),
        robot.name().as_bytes(),
        clip_id.as_bytes(),
        retargeter.id().as_bytes(),
        retargeter.version().as_bytes(),
        config_json.as_bytes(),
        &urdf_bytes,
        &bvh_bytes,
        conversion_text.as_bytes(),
    ] {
        hasher.update((part.len() as u64).to_le_bytes());
        hasher.update(part);
    }
    let key = hex(&hasher.finalize());

    let path = cache_path(cache_dir, robot, clip_id, retargeter);
    let outcome = match read_entry(&path, &key, robot, clip_id, &retargeter.tag()) {
        Ok(payload) => {
            return Ok(Cached {
                reference: payload.reference,
                report: payload.report,
                outcome: CacheOutcome::Hit,
                path,
            });
        }
        Err(outcome) => outcome,
    };

    let text = String::from_utf8(bvh_bytes).map_err(|e| LibraryError::BvhRead {
        path: bvh_path.clone(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })?;
    let bvh = Bvh::parse(&text).map_err(|source| LibraryError::Bvh {
        path: bvh_path.clone(),
        source,
    })?;
    let human = HumanMotion::from_bvh(&bvh, &conversion).map_err(|source| LibraryError::Human {
        id: clip_id.to_string(),
        source,
    })?;
    let (reference, report) = retarget_with_report(retargeter, robot, &human, clip_id)?;
    let payload_text = serde_json::to_string(&Payload { reference, report })?;
    let header = Header {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        key,
        payload_sha256: sha256_hex(payload_text.as_bytes()),
    };
    let file_text = format!("{}\n{payload_text}", serde_json::to_string(&header)?);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    let tmp = path.with_extension(format!("json.tmp{}", std::process::id()));
    std::fs::write(&tmp, &file_text).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io_err(&path))?;
    // Return what a later hit will read, so hits and misses give identical data.
    let payload: Payload = serde_json::from_str(&payload_text)?;
    Ok(Cached {
        reference: payload.reference,
        report: payload.report,
        outcome,
        path,
    })
}

/// Reads and checks the cache file at `path` as the entry for `key` (the key [`load_or_retarget`] computes
/// from its inputs), `robot`, `clip_id` and `retargeter`; `Err` says why it cannot be used.
pub fn read_cached(
    path: &Path,
    key: &str,
    robot: &Robot,
    clip_id: &str,
    retargeter: &dyn Retargeter,
) -> std::result::Result<(ReferenceMotion, RetargetReport), CacheOutcome> {
    read_entry(path, key, robot, clip_id, &retargeter.tag()).map(|p| (p.reference, p.report))
}

/// Reads and checks one cache file; `Err` says why it cannot be used.
fn read_entry(
    path: &Path,
    key: &str,
    robot: &Robot,
    clip_id: &str,
    tag: &str,
) -> Result<Payload, CacheOutcome> {
    let corrupt = |why: &str| CacheOutcome::Corrupt(why.to_string());
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(CacheOutcome::Missing),
        Err(e) => return Err(CacheOutcome::Corrupt(format!("unreadable: {e}"))),
    };
    let text = std::str::from_utf8(&bytes).map_err(|_| corrupt("not UTF-8"))?;
    let (header_line, payload_text) = text
        .split_once('\n')
        .ok_or_else(|| corrupt("no header line"))?;
    let header: Header =
        serde_json::from_str(header_line).map_err(|e| CacheOutcome::Corrupt(format!("bad header: {e}")))?;
    if header.format != FORMAT || header.format_version != FORMAT_VERSION {
        return Err(corrupt("unknown format"));
    }
    if header.key != key {
        return Err(CacheOutcome::Stale);
    }
    if sha256_hex(payload_text.as_bytes()) != header.payload_sha256 {
        return Err(corrupt("checksum mismatch"));
    }
    let payload: Payload =
        serde_json::from_str(payload_text).map_err(|e| CacheOutcome::Corrupt(format!("bad payload JSON: {e}")))?;
    payload
        .reference
        .check(robot)
        .map_err(|e| CacheOutcome::Corrupt(e.to_string()))?;
    if payload.reference.motion_id != clip_id || payload.reference.retargeter != tag {
        return Err(CacheOutcome::Stale);
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cache_dir_precedence() {
        let p = |s: &str| Some(PathBuf::from(s));
        assert_eq!(cache_dir_from(p("/c"), p("/x"), p("/h")).ok(), p("/c"));
        assert_eq!(cache_dir_from(p(""), p("/x"), p("/h")).ok(), p("/x/ictrl"));
        assert_eq!(
            cache_dir_from(None, None, p("/h")).ok(),
            p("/h/.cache/ictrl")
        );
        assert!(matches!(
            cache_dir_from(None, p(""), None),
            Err(RetargetError::NoCacheDir)
        ));
    }

    #[test]
    fn file_names_are_safe() {
        assert_eq!(file_safe("cmu_07_01"), "cmu_07_01");
        assert_eq!(file_safe("../a b/c"), ".._a_b_c");
    }
}
