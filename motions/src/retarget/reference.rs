//! [`ReferenceMotion`]: a retargeted motion, everything the simulator tracks per frame (docs/DESIGN.md §4, §5, §11).
//!
//! # JSON format
//!
//! A reference serialises (serde) to one JSON object:
//!
//! | field | meaning |
//! |---|---|
//! | `robot` | robot name (`g1`, ...) |
//! | `motion_id` | clip id (`cmu_07_01`); empty when made from a bare [`HumanMotion`](crate::HumanMotion) |
//! | `retargeter` | `<id>/<version>` of the retargeter that made it |
//! | `fps` | frames per second (60) |
//! | `joint_names` | actuated joints in policy order (`robot.model.joints`) |
//! | `frames` | list of [`ReferenceFrame`] objects, one per frame, `k / fps` seconds after the first |
//!
//! Each frame has `q_ref_rad` and `qd_ref_rad_s` (one value per joint name), `root_pos_world_m` `[x, y, z]`,
//! `root_quat_wxyz` `[w, x, y, z]` (unit, sign continuous over frames), root velocities
//! `root_linvel_world_m_s`, `root_angvel_world_rad_s`, `root_linvel_root_m_s`, `root_angvel_root_rad_s`
//! (`[x, y, z]`, the last two in the root link's frame), `torso_height_m` (world z of the torso link origin),
//! `left_foot_pos_world_m` / `right_foot_pos_world_m` (foot link origins) and `contacts` `[left, right]`.
//! World is Z-up, X-forward, metres; the ground is z = 0.
//!
//! Velocities are finite differences of the stored positions: central `(x[k+1] − x[k−1]) / 2dt` inside, one-sided
//! at the first and last frame; angular velocities are the rotation vector of `R[k+1]·R[k−1]ᵀ` over `2dt`.

use ictrl_robots::Robot;
use nalgebra::{Isometry3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::retarget::error::{Result, RetargetError};

/// One frame of a [`ReferenceMotion`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceFrame {
    /// Joint angles, policy order, rad.
    pub q_ref_rad: Vec<f64>,
    /// Joint velocities, policy order, rad/s.
    pub qd_ref_rad_s: Vec<f64>,
    /// Root link origin, world, m.
    pub root_pos_world_m: [f64; 3],
    /// Root link orientation, world, unit quaternion `[w, x, y, z]`.
    pub root_quat_wxyz: [f64; 4],
    /// Root linear velocity in the world frame, m/s.
    pub root_linvel_world_m_s: [f64; 3],
    /// Root angular velocity in the world frame, rad/s.
    pub root_angvel_world_rad_s: [f64; 3],
    /// Root linear velocity in the root frame, m/s.
    pub root_linvel_root_m_s: [f64; 3],
    /// Root angular velocity in the root frame, rad/s.
    pub root_angvel_root_rad_s: [f64; 3],
    /// World z of the torso link origin, m.
    pub torso_height_m: f64,
    /// World position of the left foot link origin, m.
    pub left_foot_pos_world_m: [f64; 3],
    /// World position of the right foot link origin, m.
    pub right_foot_pos_world_m: [f64; 3],
    /// Whether the left and right foot are in contact with the ground (from the human, see `contact.rs`).
    pub contacts: [bool; 2],
}

impl ReferenceFrame {
    /// Root link pose in the world.
    pub fn root_pose_world(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.root_pos_world_m)),
            self.root_rotation_world(),
        )
    }

    /// Root link orientation in the world.
    pub fn root_rotation_world(&self) -> UnitQuaternion<f64> {
        let [w, x, y, z] = self.root_quat_wxyz;
        Unit::new_normalize(Quaternion::new(w, x, y, z))
    }

    pub fn root_linvel_world(&self) -> Vector3<f64> {
        Vector3::from(self.root_linvel_world_m_s)
    }

    pub fn root_angvel_world(&self) -> Vector3<f64> {
        Vector3::from(self.root_angvel_world_rad_s)
    }

    pub fn root_linvel_root(&self) -> Vector3<f64> {
        Vector3::from(self.root_linvel_root_m_s)
    }

    pub fn root_angvel_root(&self) -> Vector3<f64> {
        Vector3::from(self.root_angvel_root_rad_s)
    }

    /// Foot link origins `[left, right]`, world, m.
    pub fn feet_pos_world(&self) -> [Vector3<f64>; 2] {
        [
            Vector3::from(self.left_foot_pos_world_m),
            Vector3::from(self.right_foot_pos_world_m),
        ]
    }
}

/// A retargeted motion for one robot (see the module doc for the JSON format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceMotion {
    pub robot: String,
    pub motion_id: String,
    /// `<id>/<version>` of the retargeter that made this reference.
    pub retargeter: String,
    /// Frames per second (60 for the shipped clips).
    pub fps: f64,
    /// Actuated joint names in policy order (`robot.model.joints`).
    pub joint_names: Vec<String>,
    pub frames: Vec<ReferenceFrame>,
}

/// Per-frame poses a retargeter produces; [`ReferenceMotion::from_poses`] derives the rest.
#[derive(Debug, Clone, Default)]
pub struct PoseTrajectory {
    /// Joint angles per frame, policy order, rad.
    pub q_rad: Vec<Vec<f64>>,
    /// Root link pose per frame, world.
    pub root_world: Vec<Isometry3<f64>>,
    /// Foot contacts `[left, right]` per frame.
    pub contacts: Vec<[bool; 2]>,
}

fn central<T>(n: usize, k: usize, dt_s: f64, diff: impl Fn(usize, usize) -> T) -> (T, f64) {
    let (a, b) = (k.saturating_sub(1), (k + 1).min(n.saturating_sub(1)));
    let span = (b - a) as f64 * dt_s;
    (diff(a, b), if span > 0.0 { 1.0 / span } else { 0.0 })
}

impl ReferenceMotion {
    /// Builds a reference from poses: velocities by finite differences, torso height and feet by forward
    /// kinematics. Fails if the arrays differ in length, a frame has the wrong number of joints, or a value
    /// is not finite.
    pub fn from_poses(
        robot: &Robot,
        motion_id: &str,
        retargeter: &str,
        fps: f64,
        poses: &PoseTrajectory,
    ) -> Result<Self> {
        let n = poses.q_rad.len();
        let invalid = |detail: String| RetargetError::InvalidReference {
            robot: robot.name().to_string(),
            motion: motion_id.to_string(),
            detail,
        };
        if n == 0 {
            return Err(RetargetError::NoFrames);
        }
        if poses.root_world.len() != n || poses.contacts.len() != n {
            return Err(invalid(
                "q, root and contact arrays differ in length".into(),
            ));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(invalid(format!("fps must be positive, got {fps}")));
        }
        let dt_s = 1.0 / fps;
        // Sign-continuous root quaternions.
        let mut rotations: Vec<UnitQuaternion<f64>> = Vec::with_capacity(n);
        for pose in &poses.root_world {
            let mut r = pose.rotation;
            if let Some(prev) = rotations.last()
                && prev.coords.dot(&r.coords) < 0.0
            {
                r = Unit::new_unchecked(-r.into_inner());
            }
            rotations.push(r);
        }
        let mut link_poses = Vec::new();
        let mut frames = Vec::with_capacity(n);
        for k in 0..n {
            let q = &poses.q_rad[k];
            if q.len() != robot.dof() {
                return Err(invalid(format!(
                    "frame {k} has {} joint angles, the robot {}",
                    q.len(),
                    robot.dof()
                )));
            }
            let (dq, inv) = central(n, k, dt_s, |a, b| {
                poses.q_rad[b]
                    .iter()
                    .zip(&poses.q_rad[a])
                    .map(|(x, y)| x - y)
                    .collect::<Vec<_>>()
            });
            let qd: Vec<f64> = dq.iter().map(|d| d * inv).collect();
            let (dp, inv) = central(n, k, dt_s, |a, b| {
                poses.root_world[b].translation.vector - poses.root_world[a].translation.vector
            });
            let v_world = dp * inv;
            let (dr, inv) = central(n, k, dt_s, |a, b| {
                (rotations[b] * rotations[a].inverse()).scaled_axis()
            });
            let w_world = dr * inv;
            let r = rotations[k];
            let root = Isometry3::from_parts(poses.root_world[k].translation, r);
            robot
                .model
                .forward_kinematics_into(&root, q, &mut link_poses);
            let v3 = |v: Vector3<f64>| [v.x, v.y, v.z];
            let foot = |l: usize| v3(link_poses[l].translation.vector);
            let frame = ReferenceFrame {
                q_ref_rad: q.clone(),
                qd_ref_rad_s: qd,
                root_pos_world_m: v3(root.translation.vector),
                root_quat_wxyz: [r.w, r.i, r.j, r.k],
                root_linvel_world_m_s: v3(v_world),
                root_angvel_world_rad_s: v3(w_world),
                root_linvel_root_m_s: v3(r.inverse() * v_world),
                root_angvel_root_rad_s: v3(r.inverse() * w_world),
                torso_height_m: link_poses[robot.torso_link].translation.vector.z,
                left_foot_pos_world_m: foot(robot.left_foot_link),
                right_foot_pos_world_m: foot(robot.right_foot_link),
                contacts: poses.contacts[k],
            };
            if let Some(problem) = frame_problem(&frame) {
                return Err(invalid(format!("frame {k} {problem}")));
            }
            frames.push(frame);
        }
        Ok(Self {
            robot: robot.name().to_string(),
            motion_id: motion_id.to_string(),
            retargeter: retargeter.to_string(),
            fps,
            joint_names: robot.model.joints.iter().map(|j| j.name.clone()).collect(),
            frames,
        })
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.frames.len()
    }

    /// Time between frames, seconds (`1 / fps`).
    pub fn dt_s(&self) -> f64 {
        1.0 / self.fps
    }

    /// Time from the first to the last frame, seconds.
    pub fn duration_s(&self) -> f64 {
        self.frames.len().saturating_sub(1) as f64 / self.fps
    }

    /// Frame `index`.
    pub fn frame(&self, index: usize) -> Option<&ReferenceFrame> {
        self.frames.get(index)
    }

    /// The frame at time `t_s` (nearest frame, clamped to the clip).
    pub fn frame_at(&self, t_s: f64) -> Option<&ReferenceFrame> {
        let last = self.frames.len().checked_sub(1)?;
        let k = (t_s * self.fps).round().clamp(0.0, last as f64) as usize;
        self.frames.get(k)
    }

    /// Checks that this reference fits `robot` (name, joint names and counts) and holds only finite values.
    pub fn check(&self, robot: &Robot) -> Result<()> {
        let invalid = |detail: String| RetargetError::InvalidReference {
            robot: self.robot.clone(),
            motion: self.motion_id.clone(),
            detail,
        };
        if self.robot != robot.name() {
            return Err(invalid(format!(
                "made for robot '{}', not '{}'",
                self.robot,
                robot.name()
            )));
        }
        let names: Vec<&str> = robot.model.joints.iter().map(|j| j.name.as_str()).collect();
        if self.joint_names != names {
            return Err(invalid("joint names differ from the robot's".into()));
        }
        if self.frames.is_empty() || !(self.fps.is_finite() && (1.0..=1000.0).contains(&self.fps)) {
            return Err(invalid(format!("no frames or a frame rate outside 1-1000 Hz ({} frames, {} Hz)", self.frames.len(), self.fps)));
        }
        for (k, f) in self.frames.iter().enumerate() {
            if f.q_ref_rad.len() != names.len() || f.qd_ref_rad_s.len() != names.len() {
                return Err(invalid(format!("frame {k} has the wrong number of joints")));
            }
            if let Some(problem) = frame_problem(f) {
                return Err(invalid(format!("frame {k} {problem}")));
            }
        }
        Ok(())
    }
}

/// Largest magnitude of any value of a reference frame (m, rad, m/s, rad/s): far beyond any human motion, small
/// enough that the observations and rewards computed from it stay finite.
pub const MAX_FRAME_MAGNITUDE: f64 = 1e4;

/// What makes a frame unusable: a value that is not finite or beyond [`MAX_FRAME_MAGNITUDE`], or a root
/// orientation that is not a unit quaternion.
fn frame_problem(f: &ReferenceFrame) -> Option<String> {
    let values = || f.q_ref_rad
        .iter()
        .chain(&f.qd_ref_rad_s)
        .chain(&f.root_pos_world_m)
        .chain(&f.root_quat_wxyz)
        .chain(&f.root_linvel_world_m_s)
        .chain(&f.root_angvel_world_rad_s)
        .chain(&f.root_linvel_root_m_s)
        .chain(&f.root_angvel_root_rad_s)
        .chain(&f.left_foot_pos_world_m)
        .chain(&f.right_foot_pos_world_m)
        .chain(std::iter::once(&f.torso_height_m));
    if !values().all(|v| v.is_finite()) {
        return Some("is not finite".into());
    }
    if let Some(v) = values().find(|v| v.abs() > MAX_FRAME_MAGNITUDE) {
        return Some(format!("holds {v:e}, beyond ±{MAX_FRAME_MAGNITUDE:e}"));
    }
    let norm = f.root_quat_wxyz.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Some(format!("has a root orientation that is not a unit quaternion (norm {norm})"));
    }
    None
}
