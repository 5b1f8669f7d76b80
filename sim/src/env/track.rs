//! The reference the environment tracks: a retargeted motion with everything the observations, rewards and
//! metrics need per frame, precomputed once (torso and feet by forward kinematics of `q_ref`).

use ictrl_robots::Robot;
use nalgebra::{Isometry3, Point3, Vector3};

use crate::error::{Result, SimError};

/// One reference frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackFrame {
    pub root_pose_world: Isometry3<f64>,
    pub root_linvel_world: Vector3<f64>,
    pub root_angvel_world: Vector3<f64>,
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
    pub torso_pose_world: Isometry3<f64>,
    /// Left and right foot link origins (world, m).
    pub feet_world: [[f64; 3]; 2],
    pub contacts: [bool; 2],
    /// Origins of the links that carry a joint, and the root, in the root frame (m): the style metric.
    pub keypoints_root: Vec<Vector3<f64>>,
    /// Hands and feet ([`end_effector_points`]) in the world (m).
    pub end_effectors_world: Vec<[f64; 3]>,
    /// The whole robot's centre of mass in the world (m).
    pub com_world: [f64; 3],
}

/// A reference motion ready for simulation.
#[derive(Debug, Clone)]
pub struct Track {
    pub robot: String,
    pub motion: String,
    /// Time between frames (s); the policy runs at this rate (60 Hz).
    pub dt_s: f64,
    pub frames: Vec<TrackFrame>,
}

/// The per-frame inputs of a [`Track`].
pub struct TrackInput<'a> {
    pub root_pose_world: &'a [Isometry3<f64>],
    pub root_linvel_world: &'a [Vector3<f64>],
    pub root_angvel_world: &'a [Vector3<f64>],
    pub q_rad: &'a [Vec<f64>],
    pub qd_rad_s: &'a [Vec<f64>],
    pub contacts: &'a [[bool; 2]],
}

/// Model links whose origins are the style metric's keypoints: the root and every actuated joint's link.
pub fn keypoint_links(robot: &Robot) -> Vec<usize> {
    std::iter::once(0).chain(robot.model.joints.iter().map(|j| j.link)).collect()
}

/// The retargeting points that stand for the human's hands and feet: DeepMimic's end effectors.
pub const END_EFFECTOR_POINTS: [&str; 4] = ["LeftHand", "RightHand", "LeftFoot", "RightFoot"];

/// The robot's end effectors as (link, point in the link frame), from its retargeting points (every robot
/// config names all four, the retargeter needs them); a point the config lacks is left out.
pub fn end_effector_points(robot: &Robot) -> Vec<(usize, Vector3<f64>)> {
    END_EFFECTOR_POINTS
        .iter()
        .filter_map(|name| {
            let point = robot.config.retarget.points.get(*name)?;
            Some((robot.model.link_index(&point.link)?, Vector3::from(point.offset_m)))
        })
        .collect()
}

/// World positions of end-effector `points` for link poses `poses`.
pub fn end_effectors_world(points: &[(usize, Vector3<f64>)], poses: &[Isometry3<f64>]) -> Vec<[f64; 3]> {
    points
        .iter()
        .map(|(link, offset)| {
            let p = poses[*link] * Point3::from(*offset);
            [p.x, p.y, p.z]
        })
        .collect()
}

/// Keypoints of link poses `poses` in the frame of `root`.
pub fn keypoints_in_root(robot: &Robot, root: &Isometry3<f64>, poses: &[Isometry3<f64>]) -> Vec<Vector3<f64>> {
    keypoint_links(robot)
        .into_iter()
        .map(|l| root.inverse_transform_point(&Point3::from(poses[l].translation.vector)).coords)
        .collect()
}

impl Track {
    /// Builds a track, checking sizes and finiteness.
    pub fn new(robot: &Robot, motion: &str, dt_s: f64, input: TrackInput<'_>) -> Result<Self> {
        let n = input.q_rad.len();
        let bad = |what: &str| SimError::Invalid(format!("reference '{motion}' for {}: {what}", robot.name()));
        if n < 2 {
            return Err(bad("needs at least 2 frames"));
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(bad("frame time must be positive"));
        }
        let lens = [
            input.root_pose_world.len(),
            input.root_linvel_world.len(),
            input.root_angvel_world.len(),
            input.qd_rad_s.len(),
            input.contacts.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(bad("per-frame arrays differ in length"));
        }
        let dof = robot.dof();
        let effectors = end_effector_points(robot);
        let mut frames = Vec::with_capacity(n);
        let mut poses = Vec::new();
        for i in 0..n {
            let (q, qd) = (&input.q_rad[i], &input.qd_rad_s[i]);
            if q.len() != dof || qd.len() != dof {
                return Err(bad(&format!("frame {i} has {} joint angles, expected {dof}", q.len())));
            }
            let root = input.root_pose_world[i];
            let finite = q.iter().chain(qd).all(|x| x.is_finite())
                && root.translation.vector.iter().all(|x| x.is_finite())
                && root.rotation.coords.iter().all(|x| x.is_finite());
            if !finite {
                return Err(bad(&format!("frame {i} is not finite")));
            }
            robot.model.forward_kinematics_into(&root, q, &mut poses);
            let foot = |l: usize| {
                let t = poses[l].translation.vector;
                [t.x, t.y, t.z]
            };
            frames.push(TrackFrame {
                root_pose_world: root,
                root_linvel_world: input.root_linvel_world[i],
                root_angvel_world: input.root_angvel_world[i],
                q_rad: q.clone(),
                qd_rad_s: qd.clone(),
                torso_pose_world: poses[robot.torso_link],
                feet_world: [foot(robot.left_foot_link), foot(robot.right_foot_link)],
                contacts: input.contacts[i],
                keypoints_root: keypoints_in_root(robot, &root, &poses),
                end_effectors_world: end_effectors_world(&effectors, &poses),
                com_world: robot.model.center_of_mass(&poses).coords.into(),
            });
        }
        Ok(Self { robot: robot.name().to_string(), motion: motion.to_string(), dt_s, frames })
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// A track that stands still in the robot's default pose for `frames` frames (tests and benchmarks).
    pub fn standing(robot: &Robot, frames: usize, dt_s: f64) -> Result<Self> {
        let mut root = robot.standing_root();
        root.translation.vector.z += crate::stand::START_CLEARANCE_M;
        let n = frames.max(2);
        let zeros = vec![Vector3::zeros(); n];
        Track::new(
            robot,
            "stand",
            dt_s,
            TrackInput {
                root_pose_world: &vec![root; n],
                root_linvel_world: &zeros,
                root_angvel_world: &zeros,
                q_rad: &vec![robot.default_q_rad.clone(); n],
                qd_rad_s: &vec![vec![0.0; robot.dof()]; n],
                contacts: &vec![[true, true]; n],
            },
        )
    }
}

impl Track {
    /// The track of a retargeted reference motion (checked against `robot`: name and joint order).
    pub fn from_reference(robot: &Robot, reference: &ictrl_motions::retarget::ReferenceMotion) -> Result<Self> {
        if reference.robot != robot.name() {
            return Err(SimError::Invalid(format!(
                "reference '{}' is for {}, not {}",
                reference.motion_id,
                reference.robot,
                robot.name()
            )));
        }
        let names: Vec<&str> = robot.model.joints.iter().map(|j| j.name.as_str()).collect();
        if reference.joint_names.iter().map(String::as_str).ne(names.iter().copied()) {
            return Err(SimError::Invalid(format!(
                "reference '{}' lists other joints than {} (stale reference?)",
                reference.motion_id,
                robot.name()
            )));
        }
        let f = &reference.frames;
        let root: Vec<Isometry3<f64>> = f.iter().map(|x| x.root_pose_world()).collect();
        let linvel: Vec<Vector3<f64>> = f.iter().map(|x| x.root_linvel_world()).collect();
        let angvel: Vec<Vector3<f64>> = f.iter().map(|x| x.root_angvel_world()).collect();
        let q: Vec<Vec<f64>> = f.iter().map(|x| x.q_ref_rad.clone()).collect();
        let qd: Vec<Vec<f64>> = f.iter().map(|x| x.qd_ref_rad_s.clone()).collect();
        let contacts: Vec<[bool; 2]> = f.iter().map(|x| x.contacts).collect();
        Track::new(
            robot,
            &reference.motion_id,
            1.0 / reference.fps,
            TrackInput {
                root_pose_world: &root,
                root_linvel_world: &linvel,
                root_angvel_world: &angvel,
                q_rad: &q,
                qd_rad_s: &qd,
                contacts: &contacts,
            },
        )
    }
}
