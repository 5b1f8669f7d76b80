//! PD gains from one rule shared by every robot (DESIGN.md §2: no per-robot tuning).
//!
//! For actuated joint `j` with effort limit `τ_max` (N·m):
//!
//! * **Stiffness** `kp = max(τ_max / θ_sat, c_grav · m_load · g · r_load)` (N·m/rad). The first term uses the
//!   motor's strength: an error of `θ_sat` saturates it. The second guarantees the joint is stiffer than the
//!   gravity load it holds (an inverted pendulum of mass `m` at lever `r` falls when the stiffness is below
//!   `m·g·r`; weaker ankles tipped robots over in `ictrl stand`, DESIGN.md §2). The load of a leg joint is everything on the far side
//!   of it from the foot (in single support one leg carries the whole body); the load of a torso or arm joint
//!   is its subtree. `r_load` is the distance of the load's centre of mass from the joint axis, in the default
//!   pose.
//! * **Damping** `kd = 2 ζ √(kp · I_sub)` (N·m·s/rad): critical damping (ζ = 1) of the joint's own subtree
//!   inertia about its axis, `I_sub`, so a swinging limb settles without overshoot; in stance the ground adds
//!   damping. (Measured: damping leg joints for the whole body they carry in stance, or for the geometric
//!   mean of both loads, made H1, G1 and JVRC-1 fall in `ictrl stand`; this rule keeps all five up.)
//! * The torque is clamped to `±τ_max` by the physics.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::JointGroup;
use crate::model::{KinematicModel, LinkMotion};

/// Standard gravity (m/s²).
pub const GRAVITY_M_S2: f64 = 9.81;

/// Parameters of the shared PD rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PdRule {
    /// Joint error that saturates the motor (rad). Default 0.25.
    pub saturation_rad: f64,
    /// Factor over the gravity stiffness `m·g·r`. Default 2.
    pub gravity_factor: f64,
    /// Damping ratio ζ. Default 1 (critical).
    pub damping_ratio: f64,
}

impl Default for PdRule {
    fn default() -> Self {
        Self { saturation_rad: 0.25, gravity_factor: 2.0, damping_ratio: 1.0 }
    }
}

/// PD gains of one actuated joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PdGains {
    /// Stiffness (N·m/rad).
    pub kp: f64,
    /// Damping (N·m·s/rad).
    pub kd: f64,
}

impl PdRule {
    /// Gains for every actuated joint of `model` around joint angles `q_default_rad`.
    pub fn gains(&self, model: &KinematicModel, q_default_rad: &[f64]) -> Vec<PdGains> {
        let poses = model.forward_kinematics(&Isometry3::identity(), q_default_rad);
        model
            .joints
            .iter()
            .map(|joint| {
                let link = &model.links[joint.link];
                let LinkMotion::Revolute { axis, .. } = &link.motion else {
                    unreachable!("actuated joints are revolute")
                };
                let frame = poses[joint.link];
                let axis_world = frame.rotation * axis.into_inner();
                let origin = Point3::from(frame.translation.vector);
                let subtree = subtree_mask(model, joint.link);
                let load_mask: Vec<bool> = match joint.group {
                    JointGroup::Legs => subtree.iter().map(|s| !s).collect(),
                    JointGroup::Torso | JointGroup::Arms => subtree.clone(),
                };
                let (m_load, com_load) = mass_and_com(model, &poses, &load_mask);
                let r_load = distance_to_axis(&com_load, &origin, &axis_world);
                let i_sub = inertia_about_axis(model, &poses, &subtree, &origin, &axis_world);

                let kp = (joint.effort_nm / self.saturation_rad)
                    .max(self.gravity_factor * m_load * GRAVITY_M_S2 * r_load);
                let kd = 2.0 * self.damping_ratio * (kp * i_sub).sqrt();
                PdGains { kp, kd }
            })
            .collect()
    }
}

/// `mask[i]` is true for link `root` and every link below it.
pub fn subtree_mask(model: &KinematicModel, root: usize) -> Vec<bool> {
    let mut mask = vec![false; model.links.len()];
    mask[root] = true;
    for (i, link) in model.links.iter().enumerate() {
        if let Some(p) = link.parent {
            if mask[p] {
                mask[i] = true;
            }
        }
    }
    mask
}

fn mass_and_com(model: &KinematicModel, poses: &[Isometry3<f64>], mask: &[bool]) -> (f64, Point3<f64>) {
    let mut m = 0.0;
    let mut sum = Vector3::zeros();
    for ((link, pose), _) in model.links.iter().zip(poses).zip(mask).filter(|(_, on)| **on) {
        if let Some(i) = &link.inertial {
            m += i.mass_kg;
            sum += (pose * Point3::from(i.frame.translation.vector)).coords * i.mass_kg;
        }
    }
    (m, Point3::from(sum / m.max(f64::MIN_POSITIVE)))
}

fn distance_to_axis(p: &Point3<f64>, origin: &Point3<f64>, axis: &Vector3<f64>) -> f64 {
    let d = p - origin;
    (d - axis * axis.dot(&d)).norm()
}

fn inertia_about_axis(
    model: &KinematicModel,
    poses: &[Isometry3<f64>],
    mask: &[bool],
    origin: &Point3<f64>,
    axis: &Vector3<f64>,
) -> f64 {
    let mut total = 0.0;
    for ((link, pose), _) in model.links.iter().zip(poses).zip(mask).filter(|(_, on)| **on) {
        if let Some(i) = &link.inertial {
            let frame = pose * i.frame;
            let r = frame.rotation.to_rotation_matrix();
            let a_local = r.inverse() * axis;
            let com = Point3::from(frame.translation.vector);
            let d = distance_to_axis(&com, origin, axis);
            total += a_local.dot(&(i.inertia_kgm2 * a_local)) + i.mass_kg * d * d;
        }
    }
    total
}
