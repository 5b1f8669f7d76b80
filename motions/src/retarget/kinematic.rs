//! [`KinematicRetargeter`]: the default retargeter (docs/DESIGN.md §11), an optimisation per frame.
//!
//! For every human frame:
//!
//! 1. root position = human `Hips` position × `robot.config.scale`; root orientation = the human pelvis frame
//!    (hips left–right axis, `Hips→Spine` or `Hips→Spine1` up axis as the robot config says) relative to its rest
//!    value ([`RetargetMap::root_rotation`]);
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
use sha2::{Digest, Sha256};

use crate::human::HumanMotion;
use crate::retarget::contact::{ContactThresholds, detect_contacts};
use crate::retarget::error::{Result, RetargetError};
use crate::retarget::ground::root_offsets;
use crate::retarget::ik::{FrameTargets, IkSolver};
use crate::retarget::mapping::{RetargetMap, heading_rad};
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
    /// Weight of the foot sole normal (the foot link's zero-pose z axis) against the human foot's; moderate,
    /// because H1 and BRUCE have no ankle roll and a tilted human sole would twist their legs (default: `0.5`).
    pub foot_sole_weight: f64,
    /// Weight of the foot forward axis (zero-pose x) against the human foot's (default: `1.0`). Human feet turn
    /// out from the knee's plane by about 13° in the clips and robot feet cannot, so this trades foot against
    /// thigh and shin directions.
    pub foot_heading_weight: f64,
    /// Weight of the torso orientation (default: `0.5`).
    pub torso_frame_weight: f64,
    /// Weight of a swinging foot's position relative to the root, per m (default: `2.0`).
    pub foot_position_weight: f64,
    /// Weight of the position of a foot in contact, per m; high so planted feet stay planted (default: `8.0`).
    pub contact_foot_position_weight: f64,
    /// Weight of the height difference of the two feet's lowest points while both are in contact, per m; levels
    /// the mocap floor, which differs by up to 3 cm between steps in the CMU data (default: `20.0`).
    pub double_support_level_weight: f64,
    /// Time constant with which a swinging foot's standing offset turns with the root heading, s (default: `0.1`).
    pub foot_heading_time_constant_s: f64,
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
    /// A segment off by more than this after the warm-started solve, with a joint of its chain at a limit (caught
    /// on the wrong side of it), triggers re-solves of that chain from other seeds, degrees (default: `15`).
    pub restart_threshold_deg: f64,
    /// Iterations of each re-solve (default: `30`).
    pub restart_iterations: usize,
    /// Frames without re-solves after re-solves that found nothing better (default: `10`).
    pub restart_cooldown_frames: usize,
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
            foot_sole_weight: 0.5,
            foot_heading_weight: 1.0,
            torso_frame_weight: 0.5,
            foot_position_weight: 2.0,
            contact_foot_position_weight: 8.0,
            double_support_level_weight: 20.0,
            foot_heading_time_constant_s: 0.1,
            hand_position_weight: 1.0,
            smoothness_weight: 0.1,
            default_pose_weight: 0.02,
            max_iterations: 8,
            first_frame_iterations: 100,
            restart_threshold_deg: 15.0,
            restart_iterations: 30,
            restart_cooldown_frames: 10,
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

/// What [`frame_targets`] carries from one frame to the next.
#[derive(Debug, Clone)]
pub(crate) struct TargetState {
    /// Root orientation of the last frame (used if a pelvis is degenerate).
    pub root_rotation: UnitQuaternion<f64>,
    /// Heading (yaw about world z, rad) the standing offset of each foot turns with.
    pub foot_headings_rad: [f64; 2],
}

impl Default for TargetState {
    fn default() -> Self {
        Self {
            root_rotation: UnitQuaternion::identity(),
            foot_headings_rad: [0.0; 2],
        }
    }
}

/// Per-frame targets of the solver for human frame `k` (frames must come in order).
pub(crate) fn frame_targets(
    map: &RetargetMap,
    human: &HumanMotion,
    k: usize,
    cfg: &KinematicConfig,
    contacts: [bool; 2],
    state: &mut TargetState,
    out: &mut FrameTargets,
) {
    let frame = &human.frames()[k];
    let p = &frame.positions;
    let rot = map.root_rotation(frame).unwrap_or(state.root_rotation);
    state.root_rotation = rot;
    let hips = p[map.pelvis[0]];
    out.root = Isometry3::from_parts(Translation3::from(hips * map.scale), rot);
    out.segment_dirs.clear();
    for s in &map.segments {
        let d = p[s.human[1]] - p[s.human[0]];
        out.segment_dirs
            .push(d.try_normalize(1e-9).unwrap_or_else(Vector3::z));
    }
    out.frame_axes.clear();
    for f in &map.frames {
        let r = frame.rotations[f.human];
        out.frame_axes.push([r * Vector3::x(), r * Vector3::z()]);
    }
    let yaw = heading_rad(&rot);
    // A foot's standing offset turns with the root's heading while the foot swings (smoothly, time constant
    // `foot_heading_time_constant_s`) and stays put while it is planted, so a planted foot's target does not
    // move when the pelvis twists.
    let follow = if k == 0 {
        1.0
    } else {
        1.0 - (-human.dt_s() / cfg.foot_heading_time_constant_s.max(1e-9)).exp()
    };
    for (f, h) in state.foot_headings_rad.iter_mut().enumerate() {
        if !contacts[f] || k == 0 {
            let diff = (yaw - *h + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            *h += diff * follow;
        }
    }
    out.level_feet = contacts == [true, true];
    out.effector_rel.clear();
    out.effector_weights.clear();
    for e in &map.effectors {
        let turn = e.foot.map_or(yaw, |f| state.foot_headings_rad[f]);
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn);
        out.effector_rel
            .push((p[e.human] - p[e.human_anchor]) * e.scale + turn * e.offset_heading);
        out.effector_weights.push(match e.foot {
            None => cfg.hand_position_weight,
            Some(f) if contacts[f] => cfg.contact_foot_position_weight,
            Some(_) => cfg.foot_position_weight,
        });
    }
}

impl Retargeter for KinematicRetargeter {
    fn id(&self) -> &str {
        "kinematic"
    }

    /// `r<revision>-<first 12 hex digits of the SHA-256 of the settings as JSON>`.
    fn version(&self) -> String {
        let settings = serde_json::to_string(&self.config).unwrap_or_default();
        let digest = Sha256::digest(settings.as_bytes());
        let short: String = digest.iter().take(6).map(|b| format!("{b:02x}")).collect();
        format!("r{ALGORITHM_REVISION}-{short}")
    }

    fn retarget(&self, robot: &Robot, human: &HumanMotion) -> Result<ReferenceMotion> {
        let n = human.num_frames();
        if n == 0 {
            return Err(RetargetError::NoFrames);
        }
        let map = RetargetMap::new(robot, human)?;
        let contacts = detect_contacts(human, map.human_feet, &self.config.contact);
        let mut solver = IkSolver::new(robot, &map, &self.config);

        let mut q = solver.default_q().to_vec();
        let mut q_prev = q.clone();
        let mut targets = FrameTargets::default();
        let mut state = TargetState::default();
        let mut poses = PoseTrajectory {
            q_rad: Vec::with_capacity(n),
            root_world: Vec::with_capacity(n),
            contacts: contacts.clone(),
        };
        let mut feet_min_z = Vec::with_capacity(n);
        let (mut stuck, mut seed) = (Vec::new(), Vec::new());
        let mut next_restart = 0;
        let restart_rad = self.config.restart_threshold_deg.to_radians();
        // Re-seeds: the default pose and the middle of the limits (for the stuck dofs only).
        let seeds: [Vec<f64>; 2] = [
            solver.default_q().to_vec(),
            robot
                .model
                .joints
                .iter()
                .map(|j| 0.5 * (j.lower_rad + j.upper_rad))
                .collect(),
        ];
        for (k, &contact) in contacts.iter().enumerate() {
            frame_targets(
                &map,
                human,
                k,
                &self.config,
                contact,
                &mut state,
                &mut targets,
            );
            let iterations = if k == 0 {
                self.config.first_frame_iterations
            } else {
                self.config.max_iterations
            };
            let mut cost = solver.solve(&mut q, &q_prev, &targets, iterations);
            if k >= next_restart {
                solver.stuck_dofs(&q, &targets, restart_rad, &mut stuck);
            } else {
                stuck.clear();
            }
            if !stuck.is_empty() {
                let mut improved = false;
                for s in &seeds {
                    seed.clone_from(&q);
                    for &d in &stuck {
                        seed[d] = s[d];
                    }
                    let c =
                        solver.solve(&mut seed, &q_prev, &targets, self.config.restart_iterations);
                    if c < cost {
                        cost = c;
                        q.clone_from(&seed);
                        improved = true;
                    }
                }
                if !improved {
                    next_restart = k + 1 + self.config.restart_cooldown_frames;
                }
                // Leave the solver linearised at the kept `q` (its poses give the feet below).
                solver.evaluate(&q, &q_prev, &targets);
            }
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
