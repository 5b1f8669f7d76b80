//! [`RetargetMap`]: which robot points, segments, link frames and end effectors stand in for which human joints,
//! resolved once per (robot, skeleton) from the robot config's `[retarget]` table.
//!
//! Everything the solver and the quality metrics compare is defined here, so the two always agree:
//!
//! | item | human | robot |
//! |---|---|---|
//! | segment (direction) | unit vector between two joints | unit vector between the two configured points |
//! | frame (orientation) | joint's world rotation `R_h` (identity = BVH rest) | link rotation, target `R_h · R_link_zero_pose` |
//! | effector (position) | `s · (joint − anchor joint)` | point − anchor point (+ a standing-pose offset for feet) |
//! | root orientation | pelvis frame: hips axis + `Hips→pelvis_up_joint` up axis, relative to its rest value | root link |

use ictrl_robots::{CollisionShape, Geometry, LinkMotion, Robot};
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

use crate::human::{HumanFrame, HumanMotion};
use crate::retarget::error::{Result, RetargetError};

/// Matched segments: `(name, from joint, to joint)`, human CMU joint names. A segment is used when the robot
/// config has points for both joints.
pub const SEGMENTS: &[(&str, &str, &str)] = &[
    ("torso", "Hips", "Spine1"),
    ("head", "Spine1", "Head"),
    ("left_upper_arm", "LeftArm", "LeftForeArm"),
    ("left_forearm", "LeftForeArm", "LeftHand"),
    ("right_upper_arm", "RightArm", "RightForeArm"),
    ("right_forearm", "RightForeArm", "RightHand"),
    ("left_thigh", "LeftUpLeg", "LeftLeg"),
    ("left_shin", "LeftLeg", "LeftFoot"),
    ("right_thigh", "RightUpLeg", "RightLeg"),
    ("right_shin", "RightLeg", "RightFoot"),
];

/// Robot points every robot needs (the root, legs and arms).
pub const REQUIRED_POINTS: &[&str] = &[
    "Hips",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightArm",
    "RightForeArm",
    "RightHand",
];

/// Frames whose forward axis (link x in the zero pose) is also a limb direction of the quality metric.
pub const FOOT_FRAMES: [(&str, &str); 2] = [("left_foot", "LeftFoot"), ("right_foot", "RightFoot")];

/// A point fixed in a robot link.
#[derive(Debug, Clone)]
pub(crate) struct RobotPoint {
    pub link: usize,
    pub offset: Point3<f64>,
    /// Actuated joints (dof indices) between the root and the link, ascending.
    pub dofs: Vec<usize>,
}

/// A segment: human joints `human[0] → human[1]`, robot points `robot[0] → robot[1]`.
#[derive(Debug, Clone)]
pub(crate) struct Segment {
    pub name: &'static str,
    pub human: [usize; 2],
    pub robot: [usize; 2],
    /// Union of both points' dofs, ascending, with whether each moves the first / second point.
    pub dofs: Vec<(usize, bool, bool)>,
}

/// A link whose orientation follows a human joint's.
#[derive(Debug, Clone)]
pub(crate) struct LinkFrame {
    pub human_name: String,
    pub human: usize,
    pub link: usize,
    /// The link's world rotation in the zero pose with the root at the identity.
    pub rest: UnitQuaternion<f64>,
    pub dofs: Vec<usize>,
}

/// A hand or foot whose position relative to an anchor is matched.
#[derive(Debug, Clone)]
pub(crate) struct Effector {
    pub human: usize,
    pub human_anchor: usize,
    pub point: usize,
    /// `None`: the root link origin.
    pub anchor: Option<usize>,
    /// Human-to-robot length scale of the relative vector.
    pub scale: f64,
    /// Added to the scaled human vector, in the root's heading frame (yaw only), metres.
    pub offset_heading: Vector3<f64>,
    /// `Some(0 | 1)` for the left / right foot, `None` for a hand.
    pub foot: Option<usize>,
    pub dofs: Vec<(usize, bool, bool)>,
}

/// The resolved correspondence between one robot and one human skeleton.
#[derive(Debug, Clone)]
pub struct RetargetMap {
    pub(crate) points: Vec<RobotPoint>,
    pub(crate) segments: Vec<Segment>,
    pub(crate) frames: Vec<LinkFrame>,
    pub(crate) effectors: Vec<Effector>,
    /// Human joints of the pelvis frame: Hips, LeftUpLeg, RightUpLeg, the up joint.
    pub(crate) pelvis: [usize; 4],
    /// Pelvis frame of the human rest pose (inverse applied so the rest maps to the identity).
    pub(crate) pelvis_rest_inv: UnitQuaternion<f64>,
    /// Collision shapes of each foot (the foot link and the links below it), with their link.
    pub(crate) foot_shapes: [Vec<(usize, CollisionShape)>; 2],
    /// The same shapes with meshes cut down to their extreme vertices in [`SUPPORT_DIRECTIONS`] directions, for
    /// the solver (a lowest point within a few mm; the ground placement uses the full shapes).
    pub(crate) foot_shapes_coarse: [Vec<(usize, CollisionShape)>; 2],
    /// Human toe and ankle joints `[toe, ankle]` of the left and right foot (contacts).
    pub(crate) human_feet: [[usize; 2]; 2],
    /// Dofs that move the torso point (`Spine1`, else `Hips`): shared by both arms.
    pub(crate) torso_dofs: Vec<usize>,
    /// Dofs that move the left foot, the right foot, or both (ascending, with which).
    pub(crate) feet_dofs: Vec<(usize, bool, bool)>,
    /// The robot's human-to-robot scale (root positions).
    pub(crate) scale: f64,
}

fn dof_chain(robot: &Robot, link: usize) -> Vec<usize> {
    let links = &robot.model.links;
    let mut dofs = Vec::new();
    let mut at = Some(link);
    while let Some(l) = at {
        if let LinkMotion::Revolute { dof, .. } = links[l].motion {
            dofs.push(dof);
        }
        at = links[l].parent;
    }
    dofs.sort_unstable();
    dofs
}

fn union(a: &[usize], b: &[usize]) -> Vec<(usize, bool, bool)> {
    let mut all: Vec<usize> = a.iter().chain(b).copied().collect();
    all.sort_unstable();
    all.dedup();
    all.into_iter()
        .map(|d| (d, a.contains(&d), b.contains(&d)))
        .collect()
}

/// Pelvis frame from joint positions: y from the right to the left hip, z the up joint's direction made
/// orthogonal to y, x = y × z.
pub(crate) fn pelvis_frame(
    positions: &[Vector3<f64>],
    pelvis: [usize; 4],
) -> Option<UnitQuaternion<f64>> {
    let [hips, left, right, up] = pelvis;
    let y = (positions[left] - positions[right]).try_normalize(1e-9)?;
    let up = positions[up] - positions[hips];
    let z = (up - y * up.dot(&y)).try_normalize(1e-9)?;
    let x = y.cross(&z);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Some(UnitQuaternion::from_rotation_matrix(&r))
}

/// Rest-pose (all angles zero) world positions of every human joint, root at the origin.
fn rest_positions(human: &HumanMotion) -> Vec<Vector3<f64>> {
    let mut rest: Vec<Vector3<f64>> = Vec::with_capacity(human.num_joints());
    for (j, parent) in human.parents().iter().enumerate() {
        let p = match parent {
            Some(p) => rest[*p] + human.rest_offsets_m()[j],
            None => Vector3::zeros(),
        };
        rest.push(p);
    }
    rest
}

impl RetargetMap {
    /// Resolves `robot.config.retarget` against `human`'s skeleton.
    pub fn new(robot: &Robot, human: &HumanMotion) -> Result<Self> {
        let cfg = &robot.config.retarget;
        let bad = |detail: String| RetargetError::Config {
            robot: robot.name().to_string(),
            detail,
        };
        let human_joint = |name: &str| {
            human
                .joint_index(name)
                .ok_or_else(|| RetargetError::MissingHumanJoint(name.to_string()))
        };
        let link_index = |name: &str| {
            robot
                .model
                .link_index(name)
                .ok_or_else(|| bad(format!("no link '{name}' in the URDF")))
        };
        for name in REQUIRED_POINTS {
            if !cfg.points.contains_key(*name) {
                return Err(bad(format!("points.{name} is missing")));
            }
        }
        // Points, in the config's (sorted) order; names kept for lookups below.
        let mut point_names = Vec::new();
        let mut points = Vec::new();
        for (name, p) in &cfg.points {
            human_joint(name)?;
            if !p.offset_m.iter().all(|v| v.is_finite()) {
                return Err(bad(format!("points.{name}.offset_m is not finite")));
            }
            let link = link_index(&p.link)?;
            point_names.push(name.as_str());
            points.push(RobotPoint {
                link,
                offset: Point3::from(p.offset_m),
                dofs: dof_chain(robot, link),
            });
        }
        let point = |name: &str| point_names.iter().position(|n| *n == name);

        let segments = SEGMENTS
            .iter()
            .filter_map(|&(seg, a, b)| Some((seg, a, b, point(a)?, point(b)?)))
            .map(|(name, a, b, pa, pb)| {
                Ok(Segment {
                    name,
                    human: [human_joint(a)?, human_joint(b)?],
                    robot: [pa, pb],
                    dofs: union(&points[pa].dofs, &points[pb].dofs),
                })
            })
            .collect::<Result<Vec<_>>>()?;

        let zero_q = vec![0.0; robot.dof()];
        let rest_poses = robot
            .model
            .forward_kinematics(&Isometry3::identity(), &zero_q);
        let frames = cfg
            .frames
            .iter()
            .map(|(name, link)| {
                let link = link_index(link)?;
                Ok(LinkFrame {
                    human_name: name.clone(),
                    human: human_joint(name)?,
                    link,
                    rest: rest_poses[link].rotation,
                    dofs: dof_chain(robot, link),
                })
            })
            .collect::<Result<Vec<_>>>()?;

        // Effectors. Hands: relative to the shoulder, scaled by the arm-length ratio. Feet: relative to the
        // root, scaled by the robot's human-to-robot scale (the root's scale, so a planted human foot gives a
        // planted robot foot), plus the offset that makes a human standing straight (legs vertical under the
        // hip joints) a robot standing straight in its zero pose.
        let rest_h = rest_positions(human);
        let rest_point = |i: usize| (rest_poses[points[i].link] * points[i].offset).coords;
        let req = |name: &str| point(name).ok_or_else(|| bad(format!("points.{name} is missing")));
        // Length from `parent` to `name` in the rest pose: the joint's offset when `parent` is its parent (CMU),
        // else the distance (a skeleton with twist joints between them).
        let bone = |name: &str, parent: &str| -> Result<f64> {
            let (j, p) = (human_joint(name)?, human_joint(parent)?);
            Ok(if human.parents()[j] == Some(p) {
                human.rest_offsets_m()[j].norm()
            } else {
                (rest_h[j] - rest_h[p]).norm()
            })
        };
        let mut effectors = Vec::new();
        for (hand, elbow, shoulder) in [
            ("LeftHand", "LeftForeArm", "LeftArm"),
            ("RightHand", "RightForeArm", "RightArm"),
        ] {
            let (ph, pe, ps) = (req(hand)?, req(elbow)?, req(shoulder)?);
            let robot_len =
                (rest_point(pe) - rest_point(ps)).norm() + (rest_point(ph) - rest_point(pe)).norm();
            let human_len = bone(elbow, shoulder)? + bone(hand, elbow)?;
            if !(robot_len > 1e-6 && human_len > 1e-6) {
                return Err(bad(format!("the arm ending at {hand} has zero length")));
            }
            effectors.push(Effector {
                human: human_joint(hand)?,
                human_anchor: human_joint(shoulder)?,
                point: ph,
                anchor: Some(ps),
                scale: robot_len / human_len,
                offset_heading: Vector3::zeros(),
                foot: None,
                dofs: union(&points[ph].dofs, &points[ps].dofs),
            });
        }
        let scale = robot.config.scale;
        let hips_h = human_joint("Hips")?;
        let root_rest = rest_poses[0].translation.vector;
        for (side, (foot, knee, hip)) in [
            ("LeftFoot", "LeftLeg", "LeftUpLeg"),
            ("RightFoot", "RightLeg", "RightUpLeg"),
        ]
        .into_iter()
        .enumerate()
        {
            let pf = req(foot)?;
            let leg = bone(knee, hip)? + bone(foot, knee)?;
            let standing_h =
                rest_h[human_joint(hip)?] - rest_h[hips_h] - Vector3::new(0.0, 0.0, leg);
            let robot_rel = rest_point(pf) - root_rest;
            effectors.push(Effector {
                human: human_joint(foot)?,
                human_anchor: hips_h,
                point: pf,
                anchor: None,
                scale,
                offset_heading: robot_rel - standing_h * scale,
                foot: Some(side),
                dofs: union(&points[pf].dofs, &[]),
            });
        }

        let pelvis = [
            hips_h,
            human_joint("LeftUpLeg")?,
            human_joint("RightUpLeg")?,
            human_joint(&cfg.pelvis_up_joint)?,
        ];
        let pelvis_rest_inv = pelvis_frame(&rest_h, pelvis)
            .ok_or_else(|| bad("the human rest pose has a degenerate pelvis".into()))?
            .inverse();

        let foot_shapes = [robot.left_foot_link, robot.right_foot_link].map(|foot| {
            let links = &robot.model.links;
            let below = |mut l: usize| loop {
                if l == foot {
                    break true;
                }
                match links[l].parent {
                    Some(p) => l = p,
                    None => break false,
                }
            };
            (0..links.len())
                .filter(|&l| below(l))
                .flat_map(|l| links[l].collisions.iter().map(move |c| (l, c.clone())))
                .collect::<Vec<_>>()
        });
        if foot_shapes.iter().any(Vec::is_empty) {
            return Err(bad("a foot link has no collision geometry".into()));
        }
        let human_feet = [
            [human_joint("LeftToeBase")?, human_joint("LeftFoot")?],
            [human_joint("RightToeBase")?, human_joint("RightFoot")?],
        ];
        let torso_dofs = point("Spine1")
            .or(point("Hips"))
            .map(|p| points[p].dofs.clone())
            .unwrap_or_default();
        let foot_shapes_coarse = foot_shapes.each_ref().map(|shapes| {
            shapes
                .iter()
                .map(|(l, c)| {
                    let geometry = match &c.geometry {
                        Geometry::Points(points) => {
                            Geometry::Points(Arc::new(extreme_points(points)))
                        }
                        other => other.clone(),
                    };
                    (
                        *l,
                        CollisionShape {
                            origin: c.origin,
                            geometry,
                        },
                    )
                })
                .collect::<Vec<_>>()
        });
        let feet_dofs = union(
            &dof_chain(robot, robot.left_foot_link),
            &dof_chain(robot, robot.right_foot_link),
        );
        Ok(Self {
            points,
            segments,
            frames,
            effectors,
            pelvis,
            pelvis_rest_inv,
            foot_shapes,
            foot_shapes_coarse,
            human_feet,
            torso_dofs,
            feet_dofs,
            scale,
        })
    }

    /// World orientation of the robot root for a human frame: the human pelvis frame relative to its rest
    /// value (`None` if the pelvis is degenerate, e.g. both hips at one point).
    pub fn root_rotation(&self, frame: &HumanFrame) -> Option<UnitQuaternion<f64>> {
        pelvis_frame(&frame.positions, self.pelvis).map(|f| f * self.pelvis_rest_inv)
    }

    /// Names of the limb directions the quality report measures, in report order.
    pub fn limb_names(&self) -> Vec<&str> {
        let feet = FOOT_FRAMES
            .iter()
            .filter(|(_, joint)| self.frames.iter().any(|f| f.human_name == *joint))
            .map(|(name, _)| *name);
        self.segments.iter().map(|s| s.name).chain(feet).collect()
    }

    /// Lowest z of each foot's collision geometry, `[left, right]`, for link poses `poses`.
    pub fn feet_min_z(&self, poses: &[Isometry3<f64>]) -> [f64; 2] {
        self.foot_shapes.each_ref().map(|shapes| {
            shapes
                .iter()
                .map(|(l, c)| c.geometry.min_z(&(poses[*l] * c.origin)))
                .fold(f64::INFINITY, f64::min)
        })
    }

    /// Lowest collision point of each foot, `[left, right]`, world, for link poses `poses`.
    /// (From the coarse shapes: within a few mm of the exact lowest point.)
    pub(crate) fn feet_lowest_points(&self, poses: &[Isometry3<f64>]) -> [Vector3<f64>; 2] {
        self.foot_shapes_coarse.each_ref().map(|shapes| {
            shapes
                .iter()
                .map(|(l, c)| lowest_point(&c.geometry, &(poses[*l] * c.origin)))
                .fold(Vector3::repeat(f64::INFINITY), |a, b| {
                    if b.z < a.z { b } else { a }
                })
        })
    }

    /// World position of robot point `i` for link poses `poses`.
    pub(crate) fn point_world(&self, i: usize, poses: &[Isometry3<f64>]) -> Vector3<f64> {
        let p = &self.points[i];
        (poses[p.link] * p.offset).coords
    }
}

/// Number of directions [`extreme_points`] keeps the extreme vertex of.
pub(crate) const SUPPORT_DIRECTIONS: usize = 128;

/// The vertices of `points` that are farthest along one of [`SUPPORT_DIRECTIONS`] directions spread evenly over
/// the sphere (a Fibonacci lattice), without duplicates, in first-found order: hull vertices that give the lowest
/// point of a mesh in any orientation to within the lattice's angular spacing (~18°).
fn extreme_points(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    if points.len() <= SUPPORT_DIRECTIONS {
        return points.to_vec();
    }
    let golden = std::f64::consts::PI * (3.0 - 5.0_f64.sqrt());
    let mut keep: Vec<usize> = Vec::with_capacity(SUPPORT_DIRECTIONS);
    for i in 0..SUPPORT_DIRECTIONS {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / SUPPORT_DIRECTIONS as f64;
        let r = (1.0 - z * z).sqrt();
        let dir = Vector3::new(
            r * (golden * i as f64).cos(),
            r * (golden * i as f64).sin(),
            z,
        );
        let best = points
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |(bi, bv), (k, p)| {
                let v = p.coords.dot(&dir);
                if v > bv { (k, v) } else { (bi, bv) }
            })
            .0;
        if !keep.contains(&best) {
            keep.push(best);
        }
    }
    keep.into_iter().map(|k| points[k]).collect()
}

/// The lowest point (world) of `geometry` with its frame at `pose`; its z equals [`Geometry::min_z`].
pub(crate) fn lowest_point(geometry: &Geometry, pose: &Isometry3<f64>) -> Vector3<f64> {
    let r = pose.rotation.to_rotation_matrix();
    let z_row = r.matrix().row(2).transpose(); // world z of each shape-frame axis
    let down = |v: f64| if v > 0.0 { -1.0 } else { 1.0 };
    let local = match geometry {
        Geometry::Box { half_extents: h } => Point3::new(
            down(z_row.x) * h.x,
            down(z_row.y) * h.y,
            down(z_row.z) * h.z,
        ),
        Geometry::Sphere { radius } => return pose.translation.vector - Vector3::z() * *radius,
        Geometry::Capsule {
            radius,
            half_length,
        } => {
            let end = pose * Point3::new(0.0, 0.0, down(z_row.z) * half_length);
            return end.coords - Vector3::z() * *radius;
        }
        Geometry::Cylinder {
            radius,
            half_length,
        } => {
            let radial = Vector3::new(z_row.x, z_row.y, 0.0)
                .try_normalize(1e-12)
                .unwrap_or_else(Vector3::zeros);
            Point3::new(
                -radial.x * radius,
                -radial.y * radius,
                down(z_row.z) * half_length,
            )
        }
        Geometry::Points(points) => {
            return points
                .iter()
                .map(|p| (pose * p).coords)
                .fold(Vector3::repeat(f64::INFINITY), |a, b| {
                    if b.z < a.z { b } else { a }
                });
        }
    };
    (pose * local).coords
}

/// Heading of `r`: the angle about world z of its x axis projected on the ground, rad.
pub(crate) fn heading_rad(r: &UnitQuaternion<f64>) -> f64 {
    let x = r * Vector3::x();
    x.y.atan2(x.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowest_point_agrees_with_min_z() {
        let poses = [
            Isometry3::identity(),
            Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, -0.5, 0.2)),
            Isometry3::new(
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
            ),
        ];
        let shapes = [
            Geometry::Box {
                half_extents: Vector3::new(0.1, 0.05, 0.02),
            },
            Geometry::Sphere { radius: 0.04 },
            Geometry::Cylinder {
                radius: 0.03,
                half_length: 0.1,
            },
            Geometry::Capsule {
                radius: 0.03,
                half_length: 0.1,
            },
            Geometry::Points(Arc::new(vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(0.1, 0.2, -0.3),
                Point3::new(-0.2, 0.1, 0.05),
            ])),
        ];
        for pose in &poses {
            for shape in &shapes {
                let p = lowest_point(shape, pose);
                assert!(
                    (p.z - shape.min_z(pose)).abs() < 1e-9,
                    "{shape:?} at {pose:?}: {} vs {}",
                    p.z,
                    shape.min_z(pose)
                );
            }
        }
    }
}
