//! [`KinematicRetargeter`]: the default retargeter (SPEC §11), an optimisation per frame.
//!
//! For every human frame:
//!
//! 1. root position = human `Hips` position × `robot.config.scale`; root orientation = the human pelvis frame
//!    (hips left–right axis, `Hips→Spine` up axis) relative to its rest value ([`RetargetMap::root_rotation`]);
//! 2. the actuated joint angles minimise the weighted mismatch of segment directions, foot and torso
//!    orientations and hand/foot positions ([`RetargetMap`], `ik.rs`), strictly within the joint limits,
//!    warm-started from the previous frame and pulled towards it (smoothness);
//! 3. after all frames, the root height is shifted so the feet in contact touch the ground and no foot is below
//!    it (`ground.rs`); foot contacts come from the human (`contact.rs`).
//!
//! The output is deterministic: the same robot, motion and config give bit-identical references.

use ictrl_robots::Robot;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::human::HumanMotion;
use crate::retarget::contact::{ContactThresholds, detect_contacts};
use crate::retarget::error::{Result, RetargetError};
use crate::retarget::ground::root_offsets;
use crate::retarget::ik::{FrameTargets, IkSolver};
use crate::retarget::mapping::{RetargetMap, heading};
use crate::retarget::reference::{PoseTrajectory, ReferenceMotion};
use crate::retarget::retargeter::Retargeter;

/// Revision of the algorithm; bump it when the output changes for the same settings.
const ALGORITHM_REVISION: u32 = 1;

/// Settings of the [`KinematicRetargeter`]. Weights multiply residuals (their squares weigh the cost): a
/// direction residual is a unit-vector difference (≈ the angle in rad), a position residual is in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinematicConfig {
    /// Weight of each segment direction (default: `1.0`).
    pub segment_weight: f64,
    /// Weight of the foot orientations (default: `1.0`).
    pub foot_frame_weight: f64,
    /// Weight of the torso orientation (default: `0.5`).
    pub torso_frame_weight: f64,
    /// Weight of the foot positions relative to the root, per m (default: `2.0`).
    pub foot_position_weight: f64,
    /// Weight of the hand positions relative to the shoulders, per m (default: `1.0`).
    pub hand_position_weight: f64,
    /// Weight of `q − q_previous_frame`, per rad (default: `0.1`).
    pub smoothness_weight: f64,
    /// Weight of `q − q_default`, per rad; resolves redundant joints (default: `0.02`).
    pub default_pose_weight: f64,
    /// Iterations per frame after the first (default: `8`).
    pub max_iterations: usize,
    /// Iterations of the first frame, started from the default pose (default: `100`).
    pub first_frame_iterations: usize,
    /// Stop when no joint moves more than this in a step, rad (default: `1e-5`).
    pub tolerance_rad: f64,
    /// Initial Levenberg–Marquardt damping (default: `1e-3`).
    pub lm_initial_damping: f64,
    /// Half width of the root-height smoothing window, frames (default: `2`).
    pub ground_half_window: usize,
    /// Human foot-contact thresholds.
    pub contact: ContactThresholds,
}

impl Default for KinematicConfig {
    fn default() -> Self {
        Self {
            segment_weight: 1.0,
            foot_frame_weight: 1.0,
            torso_frame_weight: 0.5,
            foot_position_weight: 2.0,
            hand_position_weight: 1.0,
            smoothness_weight: 0.1,
            default_pose_weight: 0.02,
            max_iterations: 8,
            first_frame_iterations: 100,
            tolerance_rad: 1e-5,
            lm_initial_damping: 1e-3,
            ground_half_window: 2,
            contact: ContactThresholds::default(),
        }
    }
}

/// The optimisation-based retargeter (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct KinematicRetargeter {
    pub config: KinematicConfig,
}

impl KinematicRetargeter {
    pub fn new(config: KinematicConfig) -> Self {
        Self { config }
    }
}

/// Per-frame targets of the solver for human frame `k`.
pub(crate) fn frame_targets(map: &RetargetMap, human: &HumanMotion, k: usize, scale: f64, prev_rot: &mut UnitQuaternion<f64>, out: &mut FrameTargets) {
    let frame = &human.frames()[k];
    let p = &frame.positions;
    let rot = map.root_rotation(frame).unwrap_or(*prev_rot);
    *prev_rot = rot;
    let hips = p[map.pelvis[0]];
    out.root = Isometry3::from_parts(Translation3::from(hips * scale), rot);
    out.segment_dirs.clear();
    for s in &map.segments {
        let d = p[s.human[1]] - p[s.human[0]];
        out.segment_dirs.push(d.try_normalize(1e-9).unwrap_or_else(Vector3::z));
    }
    out.frame_axes.clear();
    for f in &map.frames {
        let r = frame.rotations[f.human];
        out.frame_axes.push([r * Vector3::x(), r * Vector3::z()]);
    }
    let yaw = heading(&rot);
    out.effector_rel.clear();
    for e in &map.effectors {
        out.effector_rel.push((p[e.human] - p[e.human_anchor]) * e.scale + yaw * e.offset_heading);
    }
}

impl Retargeter for KinematicRetargeter {
    fn id(&self) -> &str {
        "kinematic"
    }

    fn version(&self) -> String {
        let settings = serde_json::to_string(&self.config).unwrap_or_default();
        format!("r{ALGORITHM_REVISION}:{settings}")
    }

    fn retarget(&self, robot: &Robot, human: &HumanMotion) -> Result<ReferenceMotion> {
        let n = human.num_frames();
        if n == 0 {
            return Err(RetargetError::NoFrames);
        }
        let map = RetargetMap::new(robot, human)?;
        let contacts = detect_contacts(human, map.human_feet, &self.config.contact);
        let mut solver = IkSolver::new(robot, &map, &self.config);
        let scale = robot.config.scale;

        let mut q = solver.default_q().to_vec();
        let mut q_prev = q.clone();
        let mut targets = FrameTargets::default();
        let mut prev_rot = UnitQuaternion::identity();
        let mut poses = PoseTrajectory {
            q_rad: Vec::with_capacity(n),
            root_world: Vec::with_capacity(n),
            contacts: contacts.clone(),
        };
        let mut feet_min_z = Vec::with_capacity(n);
        for k in 0..n {
            frame_targets(&map, human, k, scale, &mut prev_rot, &mut targets);
            let iterations = if k == 0 { self.config.first_frame_iterations } else { self.config.max_iterations };
            solver.solve(&mut q, &q_prev, &targets, iterations);
            if !q.iter().all(|v| v.is_finite()) {
                return Err(RetargetError::NotFinite { frame: k });
            }
            // The solver always ends linearised at its returned `q`: its link poses are those of `q`.
            feet_min_z.push(map.feet_min_z(solver.poses()));
            poses.q_rad.push(q.clone());
            poses.root_world.push(targets.root);
            q_prev.copy_from_slice(&q);
        }
        let dz = root_offsets(&feet_min_z, &contacts, self.config.ground_half_window);
        for (root, d) in poses.root_world.iter_mut().zip(&dz) {
            root.translation.vector.z += d;
        }
        ReferenceMotion::from_poses(robot, "", &self.tag(), human.fps(), &poses)
    }
}
