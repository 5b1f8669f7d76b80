//! What the discriminator of Adversarial Motion Priors (Peng et al. 2021) sees of a state: the same features
//! for the simulated robot ([`super::ImitationEnv::amp_features`]) and for a reference frame
//! ([`frame_features`]), so that reference transitions and the policy's are comparable.
//!
//! Following AMP's character features, everything that depends on where the robot stands or which way it
//! faces is expressed in its heading frame (the yaw of the root):
//!
//! | block | length |
//! |---|---|
//! | root height above the ground | 1 |
//! | root orientation: the root's x and z axes in the heading frame | 6 |
//! | root linear and angular velocity in the heading frame | 3 + 3 |
//! | joint angles and joint velocities | 2 × dof |
//! | hands and feet relative to the root, in the heading frame | 3 per end effector |

use nalgebra::{Isometry3, Vector3};

use super::imitation::heading;
use super::track::TrackFrame;

/// One state, as the features read it.
pub struct AmpState<'a> {
    pub root: &'a Isometry3<f64>,
    pub root_linvel_world: &'a Vector3<f64>,
    pub root_angvel_world: &'a Vector3<f64>,
    pub q: &'a [f64],
    pub qd: &'a [f64],
    /// Hands and feet in the world (m).
    pub end_effectors_world: &'a [[f64; 3]],
    /// Height of the ground under the robot (m).
    pub ground_z: f64,
}

/// Length of the features of a robot with `dof` joints and `end_effectors` end effectors.
pub fn features_len(dof: usize, end_effectors: usize) -> usize {
    1 + 6 + 6 + 2 * dof + 3 * end_effectors
}

/// Appends the features of `s` to `out` (see the module docs for the layout).
pub fn features(s: &AmpState, out: &mut Vec<f32>) {
    let h_inv = heading(&s.root.rotation).inverse();
    let local = h_inv * s.root.rotation;
    let root = s.root.translation.vector;
    out.push((root.z - s.ground_z) as f32);
    for v in [local * Vector3::x(), local * Vector3::z(), h_inv * s.root_linvel_world, h_inv * s.root_angvel_world] {
        out.extend(v.iter().map(|x| *x as f32));
    }
    out.extend(s.q.iter().map(|x| *x as f32));
    out.extend(s.qd.iter().map(|x| *x as f32));
    for p in s.end_effectors_world {
        let rel = h_inv * (Vector3::from(*p) - root);
        out.extend(rel.iter().map(|x| *x as f32));
    }
}

/// The features of a reference frame (the reference stands on flat ground at height 0).
pub fn frame_features(frame: &TrackFrame) -> Vec<f32> {
    let mut out = Vec::with_capacity(features_len(frame.q_rad.len(), frame.end_effectors_world.len()));
    features(
        &AmpState {
            root: &frame.root_pose_world,
            root_linvel_world: &frame.root_linvel_world,
            root_angvel_world: &frame.root_angvel_world,
            q: &frame.q_rad,
            qd: &frame.qd_rad_s,
            end_effectors_world: &frame.end_effectors_world,
            ground_z: 0.0,
        },
        &mut out,
    );
    out
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;

    /// Turning and moving the whole scene about the vertical axis changes nothing but what is measured
    /// against the world's up direction; the layout puts each block where the docs say.
    #[test]
    fn the_features_do_not_depend_on_where_the_robot_stands_or_faces() {
        let tilt = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let root = Isometry3::from_parts(Translation3::new(0.2, -0.1, 0.5), tilt);
        let (v, w) = (Vector3::new(0.5, 0.1, -0.05), Vector3::new(0.0, 0.2, 0.4));
        let effectors = [[0.3, 0.1, 0.6], [0.1, -0.2, 0.0]];
        let (q, qd) = ([0.1, -0.4], [1.0, 2.0]);
        let of = |turn: &Isometry3<f64>| {
            let moved: Vec<[f64; 3]> =
                effectors.iter().map(|p| (turn * nalgebra::Point3::from(*p)).coords.into()).collect();
            let mut out = Vec::new();
            let root = turn * root;
            let (v, w) = (turn.rotation * v, turn.rotation * w);
            features(
                &AmpState {
                    root: &root,
                    root_linvel_world: &v,
                    root_angvel_world: &w,
                    q: &q,
                    qd: &qd,
                    end_effectors_world: &moved,
                    ground_z: 0.0,
                },
                &mut out,
            );
            out
        };
        let a = of(&Isometry3::identity());
        let b = of(&Isometry3::from_parts(Translation3::new(3.0, -2.0, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 2.0)));
        assert_eq!(a.len(), features_len(2, 2));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5, "{a:?}\n{b:?}");
        }
        assert_eq!(a[0], 0.5, "root height first");
        assert_eq!(&a[13..17], &[0.1, -0.4, 1.0, 2.0], "then the joints");
        // The root's z axis in the heading frame has the tilt's vertical component of the world.
        assert!((f64::from(a[6]) - (tilt * Vector3::z()).z).abs() < 1e-6);
    }
}
