//! [`MotionEntry`]: one clip's record in `motions/manifest.json` (the fields this crate uses).
//!
//! The manifest is a JSON list of these records. Fields not declared here (`source`, `subject`, `trial`,
//! `humanml3d`, `upstream`, `sha256`, ...) are accepted and ignored. The field meanings are documented in
//! `motions/README.md` next to the data.

use serde::{Deserialize, Serialize};

use crate::import::ImportSettings;

/// One clip of the motion library, as listed in `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionEntry {
    /// Unique clip id, e.g. `cmu_07_01`.
    pub id: String,
    /// BVH file path relative to the motions directory, e.g. `cmu/07_01.bvh`.
    pub file: String,
    /// Motion category: `walk`, `run`, `dance`, `jump`, `navigate`, `punch`, `bend` or `exercise`.
    pub category: String,
    /// Finer labels, e.g. `straight`, `slow_pace`.
    #[serde(default)]
    pub tags: Vec<String>,
    /// Hand-written English descriptions (2–3 sentences).
    #[serde(default)]
    pub texts: Vec<String>,
    /// Frame rate of the file, frames per second (120 for every CMU clip).
    pub fps: f64,
    /// Number of frames in the file, including the T-pose frame 0.
    pub frames: usize,
    /// The captured motion as a half-open range of file frames `[start, end)`, i.e. `[1, frames)`.
    pub motion_frames: [usize; 2],
    /// `frames / fps`, seconds (includes the T-pose frame).
    pub duration_s: f64,
    /// CMU's own description of the trial, verbatim.
    #[serde(default)]
    pub cmu_description: String,
    /// Whether frame 0 is the synthetic T-pose of the cgspeed conversion (default: `true`).
    #[serde(default = "default_true")]
    pub tpose_frame0: bool,
    /// Summary kinematics of the root, computed by the data's curator (for a user's clip, when it was added).
    #[serde(default)]
    pub stats: Option<MotionStats>,
    /// Added by the user: the clip lives in the user motions folder and may be deleted.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub user: bool,
    /// How to read a file that is not a cgspeed CMU conversion (set for a user's clip, see [`crate::import`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub import: Option<ImportSettings>,
}

fn default_true() -> bool {
    true
}

impl MotionEntry {
    /// Number of captured motion frames, `motion_frames[1] - motion_frames[0]` (= `frames - 1` for CMU).
    pub fn motion_frame_count(&self) -> usize {
        self.motion_frames[1].saturating_sub(self.motion_frames[0])
    }
}

/// Root kinematics of a clip over its motion frames, as given in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionStats {
    /// Length of the horizontal (x, y) root path, metres.
    pub path_length_m: f64,
    /// Horizontal distance from the first to the last root position, metres.
    pub net_displacement_m: f64,
    /// Mean horizontal root speed, metres per second.
    pub mean_root_speed_mps: f64,
    /// Net heading change, degrees; positive turns to the subject's left (counter-clockwise seen from above).
    pub net_yaw_deg: f64,
    /// Root (`Hips`) height above the floor, metres: `[min, median, max]`.
    pub root_height_m: [f64; 3],
}
