//! The user's own clips: a folder with the shipped library's layout (`manifest.json` plus BVH files) outside
//! the shipped data, which is never written.
//!
//! [`add`] checks a BVH (parse, [`crate::import::detect`], conversion), gives it a fresh id (`user_<file
//! stem>`), copies it in and adds its manifest entry; [`remove`] takes a user's clip out again. Every file is
//! written under a temporary name and renamed, so a crash leaves the folder as it was before or after. One
//! process at a time should change a folder (the server serialises its own changes).

use std::io;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use crate::bvh::{Bvh, BvhError};
use crate::human::{DEFAULT_TARGET_FPS, HumanMotion};
use crate::import::{ImportError, ImportOptions, ImportReport, detect};
use crate::library::{MANIFEST_FILE_NAME, MotionLibrary};
use crate::manifest::{MotionEntry, MotionStats};

/// Environment variable naming the user motions folder.
pub const USER_MOTIONS_ENV: &str = "ICTRL_USER_MOTIONS";

/// Largest BVH file accepted, bytes (the largest shipped clip, `cmu/13_29.bvh`, is 3,445,367 bytes).
pub const MAX_BVH_BYTES: usize = 32 * 1024 * 1024;

/// Longest description text, characters.
pub const MAX_TEXT_CHARS: usize = 2000;

/// The user motions folder: `$ICTRL_USER_MOTIONS`, else `$XDG_DATA_HOME/ictrl/motions`, else
/// `$HOME/.local/share/ictrl/motions`; `None` when none of these is set.
pub fn default_user_motions_dir() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).map(PathBuf::from);
    user_motions_dir_from(var(USER_MOTIONS_ENV), var("XDG_DATA_HOME"), var("HOME"))
}

/// [`default_user_motions_dir`] for given values of the three variables (empty = unset).
pub fn user_motions_dir_from(
    explicit: Option<PathBuf>,
    xdg_data_home: Option<PathBuf>,
    home: Option<PathBuf>,
) -> Option<PathBuf> {
    let set = |v: Option<PathBuf>| v.filter(|p| !p.as_os_str().is_empty());
    set(explicit)
        .or_else(|| set(xdg_data_home).map(|d| d.join("ictrl").join("motions")))
        .or_else(|| set(home).map(|h| h.join(".local/share/ictrl/motions")))
}

/// Why a clip could not be added or removed.
#[derive(Debug, thiserror::Error)]
pub enum UserMotionError {
    #[error("no user motions folder (give --user-motions DIR or set {USER_MOTIONS_ENV})")]
    NoFolder,
    #[error("the BVH file is {bytes} bytes, more than the limit of {MAX_BVH_BYTES}")]
    TooLarge { bytes: usize },
    #[error("the BVH file is empty")]
    Empty,
    #[error("the BVH file is not UTF-8 text (invalid byte at offset {0})")]
    NotText(usize),
    // The causes are part of the message (not `source`s), so that a printed chain does not repeat them.
    #[error("{file}: {error}")]
    Bvh { file: String, error: BvhError },
    #[error("{file}: {error}")]
    Import { file: String, error: ImportError },
    #[error("{0}")]
    Invalid(String),
    #[error("unknown motion '{0}'")]
    Unknown(String),
    #[error("'{0}' is a shipped clip; only the user's own clips can be deleted")]
    Shipped(String),
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: io::Error },
    #[error("{}: {error}", path.display())]
    Manifest { path: PathBuf, error: serde_json::Error },
}

/// What the user gives with a new clip.
#[derive(Debug, Clone, Default)]
pub struct NewMotion {
    /// The file name it came as (for the id and messages), e.g. `my_walk.bvh`.
    pub file_name: String,
    /// A description (searched like the shipped clips' texts).
    pub text: Option<String>,
    /// The category, e.g. `walk` (default `user`).
    pub category: Option<String>,
    /// Choices instead of detection.
    pub options: ImportOptions,
}

/// A clip that was added, with what detection found.
#[derive(Debug, Clone)]
pub struct Added {
    pub entry: MotionEntry,
    pub import: ImportReport,
}

/// `user_` and the file stem in lower case, other characters as `_`, at most 40 characters.
fn id_stem(file_name: &str) -> String {
    let stem = Path::new(file_name).file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let mut slug: String = stem
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '_' })
        .collect();
    slug = slug.trim_matches('_').chars().take(40).collect();
    if slug.is_empty() {
        slug = "motion".into();
    }
    format!("user_{slug}")
}

fn check_category(category: &str) -> Result<(), UserMotionError> {
    let ok = !category.is_empty()
        && category.len() <= 32
        && category.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(UserMotionError::Invalid(format!(
            "category must be 1-32 characters of a-z, 0-9, '_' or '-', got {category:?}"
        )))
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), UserMotionError> {
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|source| UserMotionError::Io { path: tmp.clone(), error: source })?;
    std::fs::rename(&tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        UserMotionError::Io { path: path.to_path_buf(), error: source }
    })
}

fn read_user_manifest(dir: &Path) -> Result<Vec<MotionEntry>, UserMotionError> {
    let path = dir.join(MANIFEST_FILE_NAME);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map_err(|source| UserMotionError::Manifest { path, error: source }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(source) => Err(UserMotionError::Io { path, error: source }),
    }
}

fn write_user_manifest(dir: &Path, entries: &[MotionEntry]) -> Result<(), UserMotionError> {
    let path = dir.join(MANIFEST_FILE_NAME);
    let text = serde_json::to_string_pretty(entries)
        .map_err(|source| UserMotionError::Manifest { path: path.clone(), error: source })?;
    write_atomic(&path, text.as_bytes())
}

/// Root kinematics like the shipped manifest's, from the converted clip.
fn stats(motion: &HumanMotion) -> Option<MotionStats> {
    let hips = motion.joint_index("Hips")?;
    let feet: Vec<usize> = ["LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase"]
        .iter()
        .filter_map(|n| motion.joint_index(n))
        .collect();
    let (lhip, rhip) = (motion.joint_index("LeftUpLeg")?, motion.joint_index("RightUpLeg")?);
    let frames = motion.frames();
    let root: Vec<Vector3<f64>> = frames.iter().map(|f| f.positions[hips]).collect();
    let path_length_m: f64 = root.windows(2).map(|w| (w[1] - w[0]).xy().norm()).sum();
    let net_displacement_m = (root.last()? - root.first()?).xy().norm();
    let heading = |f: &crate::human::HumanFrame| {
        let left = f.positions[lhip] - f.positions[rhip];
        // Forward = left × up.
        (-left.x).atan2(left.y)
    };
    let mut net_yaw = 0.0;
    for w in frames.windows(2) {
        let d = heading(&w[1]) - heading(&w[0]);
        net_yaw += (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    }
    let floor = frames
        .iter()
        .flat_map(|f| feet.iter().map(move |&j| f.positions[j].z))
        .fold(f64::INFINITY, f64::min);
    let mut heights: Vec<f64> = root.iter().map(|p| p.z - floor).collect();
    heights.sort_by(f64::total_cmp);
    let round = |x: f64| (x * 1e3).round() / 1e3;
    Some(MotionStats {
        path_length_m: round(path_length_m),
        net_displacement_m: round(net_displacement_m),
        mean_root_speed_mps: round(path_length_m / motion.duration_s().max(1e-9)),
        net_yaw_deg: round(net_yaw.to_degrees()),
        root_height_m: [heights[0], heights[heights.len() / 2], heights[heights.len() - 1]].map(round),
    })
}

/// Checks `bytes` as a BVH clip and adds it to the user motions folder of `library`. The library is not
/// changed: load it again to see the clip.
pub fn add(library: &MotionLibrary, bytes: &[u8], new: &NewMotion) -> Result<Added, UserMotionError> {
    let dir = library.user_dir().ok_or(UserMotionError::NoFolder)?;
    if bytes.len() > MAX_BVH_BYTES {
        return Err(UserMotionError::TooLarge { bytes: bytes.len() });
    }
    if bytes.is_empty() {
        return Err(UserMotionError::Empty);
    }
    let text = std::str::from_utf8(bytes).map_err(|e| UserMotionError::NotText(e.valid_up_to()))?;
    let file = new.file_name.clone();
    let bvh = Bvh::parse(text).map_err(|source| UserMotionError::Bvh { file: file.clone(), error: source })?;
    let import = detect(&bvh, &new.options).map_err(|source| UserMotionError::Import { file: file.clone(), error: source })?;
    let motion = HumanMotion::from_bvh(&bvh, &import.settings.config(Some(DEFAULT_TARGET_FPS)))
        .map_err(|e| UserMotionError::Import { file: file.clone(), error: e.into() })?;
    if motion.num_frames() < 2 {
        return Err(UserMotionError::Invalid(format!("{file}: the clip has fewer than two frames at 60 fps")));
    }
    let category = new.category.clone().unwrap_or_else(|| "user".into());
    check_category(&category)?;
    let description = new.text.as_deref().map(str::trim).filter(|t| !t.is_empty());
    if description.is_some_and(|t| t.chars().count() > MAX_TEXT_CHARS) {
        return Err(UserMotionError::Invalid(format!("the text is longer than {MAX_TEXT_CHARS} characters")));
    }

    std::fs::create_dir_all(dir).map_err(|source| UserMotionError::Io { path: dir.to_path_buf(), error: source })?;
    let mut entries = read_user_manifest(dir)?;
    let stem = id_stem(&new.file_name);
    let taken = |id: &str| library.get(id).is_some() || entries.iter().any(|e| e.id == id);
    let id = std::iter::once(stem.clone())
        .chain((2..).map(|n| format!("{stem}_{n}")))
        .find(|id| !taken(id))
        .expect("an unused id");
    let frames = bvh.num_frames();
    let skip = import.settings.skip_first_frame;
    let entry = MotionEntry {
        id: id.clone(),
        file: format!("{id}.bvh"),
        category,
        tags: vec!["user".into()],
        texts: description.map(|t| vec![t.to_string()]).unwrap_or_default(),
        fps: bvh.fps(),
        frames,
        motion_frames: [usize::from(skip), frames],
        duration_s: frames as f64 / bvh.fps(),
        cmu_description: format!("added by the user from {file}"),
        tpose_frame0: skip,
        stats: stats(&motion),
        user: true,
        import: Some(import.settings.clone()),
    };
    let bvh_path = dir.join(&entry.file);
    write_atomic(&bvh_path, bytes)?;
    entries.push(entry.clone());
    if let Err(e) = write_user_manifest(dir, &entries) {
        let _ = std::fs::remove_file(&bvh_path);
        return Err(e);
    }
    Ok(Added { entry, import })
}

/// Removes a user's clip (its manifest entry, then its BVH file). Shipped clips are refused.
pub fn remove(library: &MotionLibrary, id: &str) -> Result<MotionEntry, UserMotionError> {
    let entry = library.get(id).ok_or_else(|| UserMotionError::Unknown(id.to_string()))?;
    if !entry.user {
        return Err(UserMotionError::Shipped(id.to_string()));
    }
    let dir = library.user_dir().ok_or(UserMotionError::NoFolder)?;
    let mut entries = read_user_manifest(dir)?;
    let Some(index) = entries.iter().position(|e| e.id == id) else {
        return Err(UserMotionError::Unknown(id.to_string()));
    };
    let removed = entries.remove(index);
    write_user_manifest(dir, &entries)?;
    let path = dir.join(&removed.file);
    match std::fs::remove_file(&path) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(source) => return Err(UserMotionError::Io { path, error: source }),
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_come_from_the_file_stem() {
        assert_eq!(id_stem("My Walk (take 2).bvh"), "user_my_walk__take_2");
        assert_eq!(id_stem("../../x.bvh"), "user_x");
        assert_eq!(id_stem(".bvh"), "user_bvh");
        assert_eq!(id_stem(""), "user_motion");
    }

    #[test]
    fn folder_precedence() {
        let p = |s: &str| Some(PathBuf::from(s));
        assert_eq!(user_motions_dir_from(p("/u"), p("/x"), p("/h")), p("/u"));
        assert_eq!(user_motions_dir_from(p(""), p("/x"), p("/h")), p("/x/ictrl/motions"));
        assert_eq!(user_motions_dir_from(None, None, p("/h")), p("/h/.local/share/ictrl/motions"));
        assert_eq!(user_motions_dir_from(None, None, None), None);
    }
}
