//! The physics description of a robot, computed once per robot and shared by every world that simulates it:
//! rigid bodies (links merged across fixed and locked joints), their mass properties, collision shapes
//! (primitives as they are, meshes as convex hulls) and the revolute joints between them.

use std::sync::Arc;

use ictrl_robots::{Geometry, LinkMotion, Robot};
use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};
use rapier3d::math::Vector;
use rapier3d::prelude::{MassProperties, SharedShape};

use super::convert;
use super::hull::IndexedHull;
use crate::error::{Result, SimError};

/// One rigid body of the simulated robot: a link plus the links rigidly attached to it.
#[derive(Clone)]
pub struct BodyTemplate {
    /// The model link whose frame is this body's frame.
    pub link: usize,
    /// Parent body and the revolute joint to it; `None` for the floating root.
    pub joint: Option<JointTemplate>,
    /// Mass properties in the body frame.
    pub mass: MassProperties,
    /// Collision shapes with their pose in the body frame.
    pub shapes: Vec<(SharedShape, Isometry3<f64>)>,
    /// True for the bodies of the two feet (they may touch the ground).
    pub is_foot: bool,
}

/// A revolute joint between a body and its parent body.
#[derive(Clone)]
pub struct JointTemplate {
    pub parent_body: usize,
    /// Actuated joint index (policy order).
    pub dof: usize,
    /// Joint frame in the parent body frame at angle 0.
    pub frame_in_parent: Isometry3<f64>,
    /// Rotation axis in the joint frame (= child body frame).
    pub axis: Unit<Vector3<f64>>,
}

/// Everything needed to build a world for one robot.
#[derive(Clone)]
pub struct RobotTemplate {
    pub robot: Arc<Robot>,
    /// Bodies in topological order (`bodies[0]` is the root).
    pub bodies: Vec<BodyTemplate>,
    /// For every model link: its body and its pose in that body's frame.
    pub link_body: Vec<(usize, Isometry3<f64>)>,
    /// For every actuated joint: the body it moves.
    pub dof_body: Vec<usize>,
}

impl RobotTemplate {
    /// Builds the physics description of `robot`.
    pub fn new(robot: Arc<Robot>) -> Result<Self> {
        let model = &robot.model;
        let mut link_body: Vec<(usize, Isometry3<f64>)> = Vec::with_capacity(model.links.len());
        let mut bodies: Vec<BodyTemplate> = Vec::new();
        let mut dof_body = vec![usize::MAX; model.dof()];
        let feet = [robot.left_foot_link, robot.right_foot_link];
        for (li, link) in model.links.iter().enumerate() {
            match (&link.motion, link.parent) {
                (LinkMotion::Revolute { axis, dof }, Some(parent)) => {
                    let (parent_body, parent_in_body) = link_body[parent];
                    let body = bodies.len();
                    bodies.push(BodyTemplate {
                        link: li,
                        joint: Some(JointTemplate {
                            parent_body,
                            dof: *dof,
                            frame_in_parent: parent_in_body * link.origin,
                            axis: *axis,
                        }),
                        mass: MassProperties::default(),
                        shapes: Vec::new(),
                        is_foot: false,
                    });
                    dof_body[*dof] = body;
                    link_body.push((body, Isometry3::identity()));
                }
                (_, None) | (LinkMotion::Root, _) => {
                    bodies.push(BodyTemplate {
                        link: li,
                        joint: None,
                        mass: MassProperties::default(),
                        shapes: Vec::new(),
                        is_foot: false,
                    });
                    link_body.push((bodies.len() - 1, Isometry3::identity()));
                }
                (LinkMotion::Fixed { .. }, Some(parent)) => {
                    let (b, parent_in_body) = link_body[parent];
                    link_body.push((b, parent_in_body * link.origin));
                }
            }
            let (b, in_body) = link_body[li];
            let body = &mut bodies[b];
            body.is_foot |= feet.contains(&li);
            if let Some(inertial) = &link.inertial {
                let frame = in_body * inertial.frame;
                let local = MassProperties::with_inertia_matrix(
                    Vector::ZERO,
                    inertial.mass_kg as f32,
                    convert::mat3(&inertial.inertia_kgm2),
                );
                body.mass += local.transform_by(&convert::pose(&frame));
            }
            for c in &link.collisions {
                let shape = shape_of(&c.geometry).ok_or_else(|| {
                    SimError::Physics(format!("cannot build a collision shape for link '{}'", link.name))
                })?;
                body.shapes.push((shape, in_body * c.origin * shape_frame(&c.geometry)));
            }
        }
        for body in bodies.iter_mut().filter(|b| !b.is_foot) {
            for (shape, _) in &mut body.shapes {
                if let Some(lighter) = lighter_hull(shape) {
                    *shape = lighter;
                }
            }
        }
        // Every hull finds its support face toward the ground from a table (the same faces as parry's pass
        // over all of them: `hull.rs`).
        for body in &mut bodies {
            for (shape, _) in &mut body.shapes {
                *shape = IndexedHull::wrap(shape);
            }
        }
        if bodies.iter().any(|b| b.mass.mass() <= 0.0) {
            let names: Vec<&str> = bodies
                .iter()
                .filter(|b| b.mass.mass() <= 0.0)
                .map(|b| model.links[b.link].name.as_str())
                .collect();
            return Err(SimError::Physics(format!("massless bodies: {}", names.join(", "))));
        }
        Ok(Self { robot, bodies, link_body, dof_body })
    }
}

/// Directions whose extreme vertices make the lighter hull of a link that is not a foot (ours).
pub const LIGHT_HULL_DIRECTIONS: usize = 64;

/// The convex hull of a mesh's extreme vertices in [`LIGHT_HULL_DIRECTIONS`] directions spread evenly over
/// the sphere (a Fibonacci lattice), for hulls with more vertices than that; `None` for other shapes.
///
/// Decision (ours): only the feet's contacts shape the motion (self-collisions are off), while any other
/// link touching the ground ends the episode as a fall, so those links need their extent, not every vertex
/// of their mesh (the lighter hull lies inside the full one, its extent within 5 % of the link's size in any
/// direction: see the test). rapier recomputes each hull's bounding box from all its vertices every step: G1's
/// meshes have 23,091 hull vertices, 1,236 after this; BRUCE's 2,481, 1,136
/// (`cargo run --release -p ictrl-sim --example hull_sizes`). The feet keep their full hulls.
fn lighter_hull(shape: &SharedShape) -> Option<SharedShape> {
    let points = shape.as_convex_polyhedron()?.points();
    if points.len() <= LIGHT_HULL_DIRECTIONS {
        return None;
    }
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut keep: Vec<usize> = (0..LIGHT_HULL_DIRECTIONS)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f32 + 0.5) / LIGHT_HULL_DIRECTIONS as f32;
            let r = (1.0 - z * z).sqrt();
            let d = Vector::new(r * (golden * k as f32).cos(), r * (golden * k as f32).sin(), z);
            (0..points.len()).max_by(|&a, &b| points[a].dot(d).total_cmp(&points[b].dot(d))).unwrap_or(0)
        })
        .collect();
    keep.sort_unstable();
    keep.dedup();
    let kept: Vec<Vector> = keep.iter().map(|&i| points[i]).collect();
    SharedShape::convex_hull(&kept)
}

/// rapier's cylinders and capsules lie along Y; URDF's along Z. This turns Y into Z.
fn shape_frame(geometry: &Geometry) -> Isometry3<f64> {
    match geometry {
        Geometry::Cylinder { .. } | Geometry::Capsule { .. } => Isometry3::from_parts(
            nalgebra::Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        ),
        _ => Isometry3::identity(),
    }
}

fn shape_of(geometry: &Geometry) -> Option<SharedShape> {
    Some(match geometry {
        Geometry::Box { half_extents: h } => SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
        Geometry::Sphere { radius } => SharedShape::ball(*radius as f32),
        Geometry::Cylinder { radius, half_length } => SharedShape::cylinder(*half_length as f32, *radius as f32),
        Geometry::Capsule { radius, half_length } => SharedShape::capsule_y(*half_length as f32, *radius as f32),
        Geometry::Points(points) => {
            let pts: Vec<Vector> = points.iter().map(|p: &Point3<f64>| convert::vec3(&p.coords)).collect();
            SharedShape::convex_hull(&pts)?
        }
    })
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn support(points: &[Vector], d: Vector) -> f32 {
        points.iter().map(|p| p.dot(d)).fold(f32::MIN, f32::max)
    }

    #[test]
    fn a_lighter_hull_keeps_the_extent_of_a_dense_one() {
        // 3,000 points on an ellipsoid of half-axes 10 × 5 × 3 cm, like a dense link mesh.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let unit = |rng: &mut ChaCha8Rng| loop {
            let v = Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if v.length() > 0.1 && v.length() <= 1.0 {
                return v / v.length();
            }
        };
        let cloud: Vec<Vector> = (0..3000).map(|_| unit(&mut rng) * Vector::new(0.10, 0.05, 0.03)).collect();
        let dense = SharedShape::convex_hull(&cloud).expect("hull");
        let full = dense.as_convex_polyhedron().expect("polyhedron").points().to_vec();
        assert!(full.len() > LIGHT_HULL_DIRECTIONS);
        let light = lighter_hull(&dense).expect("lighter");
        let kept = light.as_convex_polyhedron().expect("polyhedron").points().to_vec();
        assert!(kept.len() <= LIGHT_HULL_DIRECTIONS, "{} vertices", kept.len());
        assert!(kept.iter().all(|p| full.contains(p)), "only vertices of the original");
        // Inside the original, and its extent in any direction within 5 % of the largest half-axis.
        for _ in 0..500 {
            let d = unit(&mut rng);
            let (a, b) = (support(&full, d), support(&kept, d));
            assert!(b <= a + 1e-6 && a - b < 0.005, "direction {d:?}: {b} vs {a}");
        }
        // Small hulls and primitives are left as they are.
        assert!(lighter_hull(&SharedShape::cuboid(0.1, 0.1, 0.1)).is_none());
        assert!(lighter_hull(&SharedShape::convex_hull(&kept).expect("hull")).is_none());
    }
}
