//! [`HumanMotion`]: a BVH clip in metres and the robots' world frame, resampled, with forward kinematics.
//!
//! # Frames and units
//!
//! The robots' world is Z-up and X-forward (so Y points to the left). A CMU BVH file is Y-up, its T-pose faces
//! +Z and the subject's left is +X. The conversion is the proper rotation
//!
//! ```text
//! (x_r, y_r, z_r) = unit_m · (z_bvh, x_bvh, y_bvh)        unit_m = 0.056444 m for CMU (CMU_UNIT_M)
//! ```
//!
//! applied to every position and offset, and by conjugation `R_r = C·R_bvh·Cᵀ` to every rotation. Conjugating
//! a rotation about BVH axis `a` by `C` gives the same angle about the robot axis `C·a`, so each BVH channel is
//! turned directly into a rotation about a robot axis: `Zrotation` about X, `Xrotation` about Y, `Yrotation`
//! about Z.
//!
//! Other files name their axes in [`HumanMotionConfig::axes`]: the file's up and left axes (each signed) become
//! robot Z and Y, and forward (`left × up`) robot X. The map is then a signed permutation: a channel about file
//! axis `a` turns about robot axis `C·a` by the same angle, negated when `C·a` is a negative robot axis.
//!
//! A joint's local rotation is the product of its rotation channels in the listed order (`R = Rz·Ry·Rx` for
//! CMU). Its local translation is its `OFFSET` plus any position channels. With all angles zero every joint
//! frame is aligned with the world axes (the BVH convention), so a world orientation here is the rotation from
//! that rest alignment.
//!
//! # Resampling
//!
//! Output frame `k` is at time `k / fps`, measured from the first kept source frame. It interpolates between
//! the two nearest source frames: linearly for local translations (the root position), by slerp for local
//! rotations. Forward kinematics then runs on the interpolated local pose. Any rate ratio works, integer or
//! not. The output ends at the last output time not after the last source frame.

use crate::bvh::Bvh;
use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Metres per CMU ASF length unit, `(1 / 0.45) · 2.54 / 100` (the CMU FAQ).
pub const CMU_UNIT_M: f64 = 0.056444;

/// The default output rate of [`HumanMotion`], frames per second.
pub const DEFAULT_TARGET_FPS: f64 = 60.0;

/// The most frames a [`HumanMotion`] may have (about 46 hours at 60 fps); more is a configuration mistake.
pub const MAX_FRAMES: usize = 10_000_000;

/// How to turn a [`Bvh`] into a [`HumanMotion`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HumanMotionConfig {
    /// Metres per file length unit (default: [`CMU_UNIT_M`] = `0.056444`).
    pub unit_m: f64,
    /// Drop frame 0, the synthetic T-pose that the cgspeed conversion puts before every CMU clip
    /// (default: `true`).
    pub skip_first_frame: bool,
    /// Output rate in frames per second (default: `Some(60.0)`); `None` keeps the file's rate.
    pub target_fps: Option<f64>,
    /// Which file axes point up and to the subject's left (default: CMU's, Y up and X left).
    pub axes: FileAxes,
    /// Joints to rename, file name → name used here (default: none). The retargeter looks joints up by the
    /// CMU names; [`crate::import`] builds this map for skeletons named otherwise.
    pub joint_names: BTreeMap<String, String>,
}

impl Default for HumanMotionConfig {
    fn default() -> Self {
        Self {
            unit_m: CMU_UNIT_M,
            skip_first_frame: true,
            target_fps: Some(DEFAULT_TARGET_FPS),
            axes: FileAxes::CMU,
            joint_names: BTreeMap::new(),
        }
    }
}

/// A file axis with a sign: `+X`, `-Z`, ... (`"x"`, `"-z"` in JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SignedAxis {
    #[serde(rename = "x")]
    PosX,
    #[serde(rename = "y")]
    PosY,
    #[serde(rename = "z")]
    PosZ,
    #[serde(rename = "-x")]
    NegX,
    #[serde(rename = "-y")]
    NegY,
    #[serde(rename = "-z")]
    NegZ,
}

impl SignedAxis {
    /// The axis along which `v` is longest, with its sign.
    pub fn dominant(v: &Vector3<f64>) -> Self {
        let i = v.iamax();
        Self::new(i, v[i] >= 0.0)
    }

    fn new(index: usize, positive: bool) -> Self {
        match (index, positive) {
            (0, true) => Self::PosX,
            (1, true) => Self::PosY,
            (2, true) => Self::PosZ,
            (0, false) => Self::NegX,
            (1, false) => Self::NegY,
            _ => Self::NegZ,
        }
    }

    /// 0 = X, 1 = Y, 2 = Z.
    pub fn index(self) -> usize {
        match self {
            Self::PosX | Self::NegX => 0,
            Self::PosY | Self::NegY => 1,
            Self::PosZ | Self::NegZ => 2,
        }
    }

    /// `1.0` or `-1.0`.
    pub fn sign(self) -> f64 {
        match self {
            Self::PosX | Self::PosY | Self::PosZ => 1.0,
            _ => -1.0,
        }
    }

    /// The unit vector.
    pub fn vector(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.index()] = self.sign();
        v
    }

    /// Parses `x`, `+y`, `-z`, ... (case-insensitive).
    pub fn parse(text: &str) -> Option<Self> {
        let t = text.trim().to_ascii_lowercase();
        let (positive, axis) = match t.strip_prefix('-') {
            Some(rest) => (false, rest),
            None => (true, t.strip_prefix('+').unwrap_or(&t)),
        };
        let index = ["x", "y", "z"].iter().position(|a| *a == axis)?;
        Some(Self::new(index, positive))
    }
}

impl std::fmt::Display for SignedAxis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = ["X", "Y", "Z"][self.index()];
        write!(f, "{}{name}", if self.sign() > 0.0 { "+" } else { "-" })
    }
}

/// Which file axes are the subject's up and left; forward is `left × up`. These fix the proper rotation from
/// the file's axes to the robots' world (Z up, Y left, X forward).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileAxes {
    pub up: SignedAxis,
    pub left: SignedAxis,
}

impl FileAxes {
    /// CMU (and most BVH): Y up, X to the subject's left, so the T-pose faces +Z.
    pub const CMU: Self = Self { up: SignedAxis::PosY, left: SignedAxis::PosX };

    /// Whether `up` and `left` are different axes (so they define a rotation).
    pub fn is_valid(&self) -> bool {
        self.up.index() != self.left.index()
    }

    /// For each file axis, the robot axis it becomes and the sign: robot[k] = sign · file[i].
    fn robot_axes(&self) -> [(usize, f64); 3] {
        let forward = self.left.vector().cross(&self.up.vector());
        // Rows of the rotation: the file vector of robot X, Y and Z.
        let rows = [forward, self.left.vector(), self.up.vector()];
        let mut out = [(0, 1.0); 3];
        for (i, slot) in out.iter_mut().enumerate() {
            let k = (0..3).find(|&k| rows[k][i] != 0.0).unwrap_or(i);
            *slot = (k, rows[k][i]);
        }
        out
    }
}

/// Why a [`Bvh`] could not be turned into a [`HumanMotion`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HumanMotionError {
    #[error(
        "the BVH has {available} frame(s), which leaves no motion frame (skip_first_frame = {skipped})"
    )]
    NoFrames { available: usize, skipped: bool },
    #[error(
        "the target frame rate must be a positive, finite number of frames per second, got {0}"
    )]
    InvalidTargetFps(f64),
    #[error("the length unit must be a positive, finite number of metres, got {0}")]
    InvalidUnit(f64),
    #[error("the up axis ({up}) and the left axis ({left}) must be different axes")]
    InvalidAxes { up: SignedAxis, left: SignedAxis },
    #[error(
        "resampling to {fps} fps would give {num_frames} frames, more than the limit of {MAX_FRAMES}"
    )]
    TooManyFrames { fps: f64, num_frames: f64 },
}

/// One frame of a [`HumanMotion`]: every joint's world pose, indexed like [`HumanMotion::joint_names`].
#[derive(Debug, Clone, PartialEq)]
pub struct HumanFrame {
    /// World position of each joint, metres, robot world frame (Z-up, X-forward).
    pub positions: Vec<Vector3<f64>>,
    /// World orientation of each joint's frame, robot world frame (identity = the BVH rest alignment).
    pub rotations: Vec<UnitQuaternion<f64>>,
}

/// A human motion clip: the skeleton plus per-frame world joint poses, in metres and the robots' world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct HumanMotion {
    joint_names: Vec<String>,
    parents: Vec<Option<usize>>,
    rest_offsets_m: Vec<Vector3<f64>>,
    fps: f64,
    frames: Vec<HumanFrame>,
}

/// Robot world axis for each BVH axis (X, Y, Z) of a CMU file: x_r = z_bvh, y_r = x_bvh, z_r = y_bvh.
#[cfg(test)]
const ROBOT_AXIS_OF_BVH_AXIS: [usize; 3] = [1, 2, 0];

/// A BVH vector (file units, file axes) in metres and robot axes.
fn to_robot_m(v: &Vector3<f64>, map: &[(usize, f64); 3], unit_m: f64) -> Vector3<f64> {
    let mut r = Vector3::zeros();
    for (i, &(k, sign)) in map.iter().enumerate() {
        r[k] = sign * v[i];
    }
    r * unit_m
}

/// A CMU BVH vector in metres and robot axes.
#[cfg(test)]
fn bvh_to_robot_m(v: &Vector3<f64>, unit_m: f64) -> Vector3<f64> {
    to_robot_m(v, &FileAxes::CMU.robot_axes(), unit_m)
}

/// Every joint's local translation (metres) and rotation for every source frame, flat `[frame][joint]`.
struct LocalPoses {
    num_joints: usize,
    translations_m: Vec<Vector3<f64>>,
    rotations: Vec<UnitQuaternion<f64>>,
}

impl LocalPoses {
    fn from_bvh(bvh: &Bvh, first_frame: usize, unit_m: f64, map: &[(usize, f64); 3]) -> Self {
        let axes = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];
        let joints = bvh.joints();
        let offsets_m: Vec<Vector3<f64>> = joints
            .iter()
            .map(|j| to_robot_m(&j.offset, map, unit_m))
            .collect();
        let num_frames = bvh.num_frames().saturating_sub(first_frame);
        let mut translations_m = Vec::with_capacity(num_frames * joints.len());
        let mut rotations = Vec::with_capacity(num_frames * joints.len());
        for values in bvh.frames().skip(first_frame) {
            for (joint, offset_m) in joints.iter().zip(&offsets_m) {
                let mut translation_m = *offset_m;
                let mut rotation = UnitQuaternion::identity();
                let joint_values =
                    &values[joint.first_channel..joint.first_channel + joint.channels.len()];
                for (&channel, &value) in joint.channels.iter().zip(joint_values) {
                    let (robot_axis, sign) = map[channel.axis_index()];
                    if channel.is_rotation() {
                        rotation *= UnitQuaternion::from_axis_angle(
                            &axes[robot_axis],
                            (sign * value).to_radians(),
                        );
                    } else {
                        translation_m[robot_axis] += sign * value * unit_m;
                    }
                }
                translations_m.push(translation_m);
                rotations.push(rotation);
            }
        }
        Self {
            num_joints: joints.len(),
            translations_m,
            rotations,
        }
    }

    fn num_frames(&self) -> usize {
        self.translations_m
            .len()
            .checked_div(self.num_joints)
            .unwrap_or(0)
    }

    fn frame(&self, index: usize) -> (&[Vector3<f64>], &[UnitQuaternion<f64>]) {
        let range = index * self.num_joints..(index + 1) * self.num_joints;
        (&self.translations_m[range.clone()], &self.rotations[range])
    }
}

/// Spherical linear interpolation from `a` (`t = 0`) to `b` (`t = 1`) along the shorter arc.
fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, t: f64) -> UnitQuaternion<f64> {
    let qa = a.coords;
    let mut qb = b.coords;
    let mut cos_angle = qa.dot(&qb);
    if cos_angle < 0.0 {
        qb = -qb;
        cos_angle = -cos_angle;
    }
    let blended = if cos_angle > 0.9995 {
        // Nearly equal: normalised linear interpolation is exact to rounding and avoids 0/0.
        qa + (qb - qa) * t
    } else {
        let angle = cos_angle.acos();
        let sin_angle = angle.sin();
        qa * (((1.0 - t) * angle).sin() / sin_angle) + qb * ((t * angle).sin() / sin_angle)
    };
    Unit::new_normalize(Quaternion::from(blended))
}

/// World poses from local ones; parents come before children in `parents`.
fn forward_kinematics(
    parents: &[Option<usize>],
    translations_m: &[Vector3<f64>],
    local_rotations: &[UnitQuaternion<f64>],
) -> HumanFrame {
    let mut positions: Vec<Vector3<f64>> = Vec::with_capacity(parents.len());
    let mut rotations: Vec<UnitQuaternion<f64>> = Vec::with_capacity(parents.len());
    for ((parent, translation_m), local_rotation) in
        parents.iter().zip(translations_m).zip(local_rotations)
    {
        let (position, rotation) = match *parent {
            None => (*translation_m, *local_rotation),
            Some(p) => (
                positions[p] + rotations[p] * translation_m,
                rotations[p] * local_rotation,
            ),
        };
        positions.push(position);
        rotations.push(rotation);
    }
    HumanFrame {
        positions,
        rotations,
    }
}

impl HumanMotion {
    /// Converts a parsed BVH: skips frame 0 if asked, converts to metres and robot axes, resamples to
    /// `config.target_fps` and runs forward kinematics on every output frame.
    pub fn from_bvh(bvh: &Bvh, config: &HumanMotionConfig) -> Result<Self, HumanMotionError> {
        if !(config.unit_m.is_finite() && config.unit_m > 0.0) {
            return Err(HumanMotionError::InvalidUnit(config.unit_m));
        }
        let source_fps = bvh.fps();
        let fps = config.target_fps.unwrap_or(source_fps);
        if !(fps.is_finite() && fps > 0.0) {
            return Err(HumanMotionError::InvalidTargetFps(fps));
        }
        if !config.axes.is_valid() {
            return Err(HumanMotionError::InvalidAxes { up: config.axes.up, left: config.axes.left });
        }
        let map = config.axes.robot_axes();
        let first_frame = usize::from(config.skip_first_frame);
        let local = LocalPoses::from_bvh(bvh, first_frame, config.unit_m, &map);
        let num_source_frames = local.num_frames();
        if num_source_frames == 0 {
            return Err(HumanMotionError::NoFrames {
                available: bvh.num_frames(),
                skipped: config.skip_first_frame,
            });
        }

        let joints = bvh.joints();
        let parents: Vec<Option<usize>> = joints.iter().map(|j| j.parent).collect();
        // Source frames advanced per output frame.
        let step = source_fps / fps;
        let last_source = num_source_frames - 1;
        let num_frames = if step == 1.0 {
            num_source_frames
        } else {
            // 1e-9 frame of slack so that an exact end time is not lost to rounding.
            let num_frames = (last_source as f64 / step + 1e-9).floor() + 1.0;
            if num_frames > MAX_FRAMES as f64 {
                return Err(HumanMotionError::TooManyFrames { fps, num_frames });
            }
            num_frames as usize
        };

        let mut frames = Vec::with_capacity(num_frames);
        let mut translations_m = Vec::with_capacity(joints.len());
        let mut rotations = Vec::with_capacity(joints.len());
        for k in 0..num_frames {
            let source_pos = k as f64 * step;
            let i = source_pos.floor() as usize;
            let t = source_pos - i as f64;
            if i >= last_source || t == 0.0 {
                let (tr, rot) = local.frame(i.min(last_source));
                frames.push(forward_kinematics(&parents, tr, rot));
                continue;
            }
            let (tr0, rot0) = local.frame(i);
            let (tr1, rot1) = local.frame(i + 1);
            translations_m.clear();
            translations_m.extend(tr0.iter().zip(tr1).map(|(a, b)| a + (b - a) * t));
            rotations.clear();
            rotations.extend(rot0.iter().zip(rot1).map(|(a, b)| slerp(a, b, t)));
            frames.push(forward_kinematics(&parents, &translations_m, &rotations));
        }

        let joint_names = joints
            .iter()
            .map(|j| config.joint_names.get(&j.name).unwrap_or(&j.name).clone())
            .collect();
        Ok(Self {
            joint_names,
            parents,
            rest_offsets_m: joints
                .iter()
                .map(|j| to_robot_m(&j.offset, &map, config.unit_m))
                .collect(),
            fps,
            frames,
        })
    }

    /// Joint names in skeleton order; joint 0 is the root (`Hips` for CMU).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Parent index of each joint (`None` for the root); parents come before their children.
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }

    /// Number of joints.
    pub fn num_joints(&self) -> usize {
        self.joint_names.len()
    }

    /// Each joint's `OFFSET` from its parent, metres, in the parent's frame (robot axes); constant over the
    /// clip unless the joint has position channels. Its norm is the bone length.
    pub fn rest_offsets_m(&self) -> &[Vector3<f64>] {
        &self.rest_offsets_m
    }

    /// Frame rate, frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Time between frames, seconds.
    pub fn dt_s(&self) -> f64 {
        1.0 / self.fps
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.frames.len()
    }

    /// Time from the first to the last frame, seconds: `(num_frames - 1) / fps`.
    pub fn duration_s(&self) -> f64 {
        self.frames.len().saturating_sub(1) as f64 / self.fps
    }

    /// All frames, in time order.
    pub fn frames(&self) -> &[HumanFrame] {
        &self.frames
    }

    /// Frame `index` (at time `index / fps` seconds).
    pub fn frame(&self, index: usize) -> Option<&HumanFrame> {
        self.frames.get(index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_map_is_a_proper_rotation() {
        let c = nalgebra::Matrix3::from_columns(&[
            bvh_to_robot_m(&Vector3::x(), 1.0),
            bvh_to_robot_m(&Vector3::y(), 1.0),
            bvh_to_robot_m(&Vector3::z(), 1.0),
        ]);
        assert!((c.determinant() - 1.0).abs() < 1e-12);
        assert_eq!(c * c.transpose(), nalgebra::Matrix3::identity());
    }

    #[test]
    fn channel_rotation_equals_conjugated_bvh_rotation() {
        let c = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            Vector3::y(),
            Vector3::z(),
            Vector3::x(),
        ]));
        let axes = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];
        for (bvh_axis, &robot_axis) in ROBOT_AXIS_OF_BVH_AXIS.iter().enumerate() {
            let angle = 0.7;
            let r_bvh = nalgebra::Rotation3::from_axis_angle(&axes[bvh_axis], angle);
            let conjugated = c * r_bvh * c.transpose();
            let direct = nalgebra::Rotation3::from_axis_angle(&axes[robot_axis], angle);
            assert!(
                (conjugated.matrix() - direct.matrix()).norm() < 1e-12,
                "axis {bvh_axis}"
            );
        }
    }

    #[test]
    fn absurd_target_rates_are_errors_not_panics() {
        let text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n\
                    MOTION\nFrames: 3\nFrame Time: 0.01\n0 0 0\n1 2 3\n2 4 6\n";
        let bvh = Bvh::parse(text).expect("tiny BVH");
        for fps in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let config = HumanMotionConfig {
                target_fps: Some(fps),
                ..HumanMotionConfig::default()
            };
            assert!(matches!(
                HumanMotion::from_bvh(&bvh, &config),
                Err(HumanMotionError::InvalidTargetFps(_))
            ));
        }
        let config = HumanMotionConfig {
            target_fps: Some(1e300),
            ..HumanMotionConfig::default()
        };
        assert!(matches!(
            HumanMotion::from_bvh(&bvh, &config),
            Err(HumanMotionError::TooManyFrames { .. })
        ));
        // Two frames after the skip, 0.01 s apart: at 1 fps only the first, BVH (1, 2, 3), is kept.
        let config = HumanMotionConfig {
            target_fps: Some(1.0),
            ..HumanMotionConfig::default()
        };
        let motion = HumanMotion::from_bvh(&bvh, &config).expect("1 fps");
        assert_eq!(motion.num_frames(), 1);
        assert_eq!(
            motion.frames()[0].positions[0],
            Vector3::new(3.0, 1.0, 2.0) * CMU_UNIT_M
        );
        let config = HumanMotionConfig {
            skip_first_frame: false,
            target_fps: None,
            ..HumanMotionConfig::default()
        };
        let one = Bvh::parse(
            &text
                .replace("Frames: 3", "Frames: 1")
                .replace("1 2 3\n2 4 6\n", ""),
        )
        .expect("1 frame");
        assert_eq!(
            HumanMotion::from_bvh(&one, &config)
                .expect("no skip")
                .num_frames(),
            1
        );
        let skip = HumanMotionConfig::default();
        assert!(matches!(
            HumanMotion::from_bvh(&one, &skip),
            Err(HumanMotionError::NoFrames { available: 1, .. })
        ));
    }

    #[test]
    fn slerp_endpoints_midpoint_and_antipodal_input() {
        let a = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2);
        let b = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0);
        assert!(slerp(&a, &b, 0.0).angle_to(&a) < 1e-12);
        assert!(slerp(&a, &b, 1.0).angle_to(&b) < 1e-12);
        let mid = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.6);
        assert!(slerp(&a, &b, 0.5).angle_to(&mid) < 1e-12);
        // -b is the same rotation as b: the shorter arc is taken either way.
        let minus_b = Unit::new_unchecked(-b.into_inner());
        assert!(slerp(&a, &minus_b, 0.5).angle_to(&mid) < 1e-12);
        assert!(slerp(&a, &a, 0.3).angle_to(&a) < 1e-12);
    }
}
