//! Forward kinematics: floating-base pose + actuated joint angles → every link's world pose.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::model::{KinematicModel, LinkMotion};

impl KinematicModel {
    /// World pose of every link (indexed like `self.links`) for root pose `root_world` and joint angles `q_rad`
    /// (policy order, `self.dof()` long; locked joints stay at 0).
    ///
    /// # Panics
    /// If `q_rad.len() != self.dof()` (a programming error).
    pub fn forward_kinematics(&self, root_world: &Isometry3<f64>, q_rad: &[f64]) -> Vec<Isometry3<f64>> {
        let mut out = Vec::with_capacity(self.links.len());
        self.forward_kinematics_into(root_world, q_rad, &mut out);
        out
    }

    /// Like [`Self::forward_kinematics`], reusing `out`'s allocation.
    pub fn forward_kinematics_into(&self, root_world: &Isometry3<f64>, q_rad: &[f64], out: &mut Vec<Isometry3<f64>>) {
        assert_eq!(q_rad.len(), self.dof(), "q has {} entries, the robot {} dof", q_rad.len(), self.dof());
        out.clear();
        for link in &self.links {
            let pose = match (link.parent, &link.motion) {
                (None, _) | (_, LinkMotion::Root) => *root_world,
                (Some(p), LinkMotion::Fixed { .. }) => out[p] * link.origin,
                (Some(p), LinkMotion::Revolute { axis, dof }) => {
                    out[p] * link.origin * UnitQuaternion::from_axis_angle(axis, q_rad[*dof])
                }
            };
            out.push(pose);
        }
    }

    /// World centre of mass for link poses `poses` (from forward kinematics).
    pub fn center_of_mass(&self, poses: &[Isometry3<f64>]) -> Point3<f64> {
        let mut sum = Vector3::zeros();
        let mut mass = 0.0;
        for (link, pose) in self.links.iter().zip(poses) {
            if let Some(i) = &link.inertial {
                sum += (pose * Point3::from(i.frame.translation.vector)).coords * i.mass_kg;
                mass += i.mass_kg;
            }
        }
        Point3::from(sum / mass.max(f64::MIN_POSITIVE))
    }

    /// The root pose that puts the lowest collision point on the ground (z = 0) with the root above the
    /// origin, for joint angles `q_rad`.
    pub fn standing_root(&self, q_rad: &[f64]) -> Isometry3<f64> {
        let (lo, _) = self.collision_z_range(q_rad);
        Isometry3::from_parts(Translation3::new(0.0, 0.0, -lo), UnitQuaternion::identity())
    }
}
