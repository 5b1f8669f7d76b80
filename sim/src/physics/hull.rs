//! A convex hull that finds its support face from a table instead of a pass over all its faces.
//!
//! Contacts against the ground (a half-space) and against terrain triangles are built by parry from the
//! hull's *support face* toward a direction: the face whose outward normal has the largest dot product with
//! it, the first such face in the hull's order on a tie. parry's `ConvexPolyhedron` finds it by a pass over
//! every face, every step, for every hull near the ground: a BRUCE foot's hull has ~300 faces, and those
//! passes were about 5 % of a standing BRUCE's physics step.
//!
//! [`IndexedHull`] wraps the same `ConvexPolyhedron` and keeps, for each cell of a grid over the directions
//! (a cube map, [`CELLS_PER_SIDE`]² cells on each of its six sides), the faces that can be the support face
//! of a direction in that cell: a face `g` is kept when `∠(c, n_g) ≤ min_f ∠(c, n_f) + 2r + MARGIN_RAD`,
//! with `c` the cell's central direction and `r` the largest angle from `c` to a direction in the cell (at one
//! of its corners: a cell is bounded by great circles). For any direction `d` in the cell a face left out is
//! then more than `MARGIN_RAD` farther from `d` than the nearest kept face is, so its dot product is smaller by
//! far more than `f32` rounding can change it (`cos a − cos(a + ε) ≥ ε²/2`, 5·10⁻⁵ here): the kept faces
//! contain the support face and every face that could tie with it. Scanning them in the hull's order with
//! parry's own comparison gives parry's answer to the bit, so the physics is unchanged; the grid is built
//! once per hull (in double precision), when a robot is loaded.
//!
//! Everything else (boxes, mass properties, support points, ray casts, point queries) is the inner hull's.

use std::sync::Arc;

use rapier3d::parry::bounding_volume::{Aabb, BoundingSphere};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::parry::math::{Pose, Real, Vector};
use rapier3d::parry::query::{PointProjection, PointQuery, Ray, RayCast, RayIntersection};
use rapier3d::parry::shape::{
    ConvexPolyhedron, FeatureId, PackedFeatureId, PolygonalFeature, PolygonalFeatureMap, Shape, ShapeType,
    SharedShape, SubShapeId, SupportMap, TypedShape,
};

/// Cells along each side of the cube map (so `6 · CELLS_PER_SIDE²` cells per hull).
pub const CELLS_PER_SIDE: usize = 16;
/// How much farther than the nearest kept face a face must be, in angle, for the grid to leave it out.
pub const MARGIN_RAD: f64 = 0.01;

/// A `ConvexPolyhedron` whose support face comes from a direction table (module documentation).
#[derive(Clone, Debug)]
pub struct IndexedHull {
    hull: ConvexPolyhedron,
    /// Cell `i`'s candidate faces, ascending: `faces[starts[i]..starts[i + 1]]`.
    starts: Arc<[u32]>,
    faces: Arc<[u32]>,
}

impl IndexedHull {
    /// The hull with its direction table.
    pub fn new(hull: ConvexPolyhedron) -> Self {
        let normals: Vec<[f64; 3]> = hull
            .faces()
            .iter()
            .map(|f| unit([f.normal.x as f64, f.normal.y as f64, f.normal.z as f64]))
            .collect();
        let cells = 6 * CELLS_PER_SIDE * CELLS_PER_SIDE;
        let mut starts = Vec::with_capacity(cells + 1);
        let mut faces = Vec::new();
        let mut cosines = vec![0.0; normals.len()];
        for cell in 0..cells {
            starts.push(faces.len() as u32);
            let (centre, radius) = cell_cap(cell);
            // In cosines (angles in [0, π] decrease with them): one `acos` a cell, not one a face.
            for (c, n) in cosines.iter_mut().zip(&normals) {
                *c = centre[0] * n[0] + centre[1] * n[1] + centre[2] * n[2];
            }
            let nearest = cosines.iter().copied().fold(-1.0, f64::max).clamp(-1.0, 1.0).acos();
            let bound = nearest + 2.0 * radius + MARGIN_RAD;
            let least = if bound >= std::f64::consts::PI { f64::NEG_INFINITY } else { bound.cos() };
            faces.extend((0..normals.len()).filter(|&f| cosines[f] >= least).map(|f| f as u32));
        }
        starts.push(faces.len() as u32);
        Self { hull, starts: starts.into(), faces: faces.into() }
    }

    /// `shape` as an indexed hull if it is a convex polyhedron; other shapes as they are.
    pub fn wrap(shape: &SharedShape) -> SharedShape {
        match shape.as_convex_polyhedron() {
            Some(hull) => SharedShape::new(Self::new(hull.clone())),
            None => shape.clone(),
        }
    }

    /// The hull inside.
    pub fn hull(&self) -> &ConvexPolyhedron {
        &self.hull
    }

    /// The faces that can be the support face toward `dir`: a cell's candidates, or every face for a
    /// direction the grid cannot place (zero or not finite).
    fn candidates(&self, dir: Vector) -> Option<&[u32]> {
        let cell = cell_of([dir.x as f64, dir.y as f64, dir.z as f64])?;
        Some(&self.faces[self.starts[cell] as usize..self.starts[cell + 1] as usize])
    }

    /// The grid's candidate count, largest and mean over the cells (for tests and the docs).
    pub fn candidate_counts(&self) -> (usize, f64) {
        let counts = self.starts.windows(2).map(|w| (w[1] - w[0]) as usize);
        let largest = counts.clone().max().unwrap_or(0);
        (largest, self.faces.len() as f64 / (self.starts.len() - 1) as f64)
    }
}

/// Which side of the cube (`2·axis + negative`) and cell a direction falls in; `None` for zero or non-finite.
fn cell_of(d: [f64; 3]) -> Option<usize> {
    if !d.iter().all(|v| v.is_finite()) {
        return None;
    }
    let axis = (0..3).fold(0, |best, a| if d[a].abs() > d[best].abs() { a } else { best });
    let major = d[axis].abs();
    if major == 0.0 {
        return None;
    }
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let index = |v: f64| (((v / major + 1.0) * 0.5 * CELLS_PER_SIDE as f64) as usize).min(CELLS_PER_SIDE - 1);
    let side = 2 * axis + usize::from(d[axis] < 0.0);
    Some((side * CELLS_PER_SIDE + index(d[a])) * CELLS_PER_SIDE + index(d[b]))
}

/// A cell's central direction (unit) and the largest angle from it to the cell's directions.
fn cell_cap(cell: usize) -> ([f64; 3], f64) {
    let n = CELLS_PER_SIDE;
    let (side, rest) = (cell / (n * n), cell % (n * n));
    let (i, j) = (rest / n, rest % n);
    let (axis, sign) = (side / 2, if side % 2 == 0 { 1.0 } else { -1.0 });
    let point = |u: f64, v: f64| {
        let mut p = [0.0; 3];
        p[axis] = sign;
        p[(axis + 1) % 3] = u;
        p[(axis + 2) % 3] = v;
        unit(p)
    };
    let at = |k: usize| -1.0 + 2.0 * k as f64 / n as f64;
    let centre = point(0.5 * (at(i) + at(i + 1)), 0.5 * (at(j) + at(j + 1)));
    let corners = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
    let radius = corners.iter().map(|&(u, v)| angle(&centre, &point(at(u), at(v)))).fold(0.0, f64::max);
    (centre, radius)
}

fn unit(p: [f64; 3]) -> [f64; 3] {
    let norm = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] / norm, p[1] / norm, p[2] / norm]
}

/// The angle between two directions (either need not be unit).
fn angle(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let (a, b) = (unit(*a), unit(*b));
    let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    let cos = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    sin.atan2(cos)
}

impl PolygonalFeatureMap for IndexedHull {
    fn local_support_feature(&self, dir: Vector, out_feature: &mut PolygonalFeature) {
        let Some(candidates) = self.candidates(dir) else {
            return self.hull.local_support_feature(dir, out_feature);
        };
        // parry's pass (`ConvexPolyhedron::local_support_feature`) over the candidates only: the first face
        // of largest dot product, then the face's first four vertices and edges.
        let faces = self.hull.faces();
        let mut best_fid = candidates[0] as usize;
        let mut best_dot = faces[best_fid].normal.dot(dir);
        for &fid in &candidates[1..] {
            let new_dot = faces[fid as usize].normal.dot(dir);
            if new_dot > best_dot {
                best_fid = fid as usize;
                best_dot = new_dot;
            }
        }
        let face = &faces[best_fid];
        let i1 = face.first_vertex_or_edge as usize;
        let num_vertices = face.num_vertices_or_edges.min(4) as usize;
        let (vertices, edges) = (self.hull.vertices_adj_to_face(), self.hull.edges_adj_to_face());
        for (i, (&vid, &eid)) in vertices[i1..i1 + num_vertices].iter().zip(&edges[i1..i1 + num_vertices]).enumerate() {
            out_feature.vertices[i] = self.hull.points()[vid as usize];
            out_feature.vids[i] = PackedFeatureId::vertex(vid);
            out_feature.eids[i] = PackedFeatureId::edge(eid);
        }
        out_feature.fid = PackedFeatureId::face(best_fid as u32);
        out_feature.num_vertices = num_vertices;
    }

    fn is_convex_polyhedron(&self) -> bool {
        true
    }
}

impl SupportMap for IndexedHull {
    fn local_support_point(&self, dir: Vector) -> Vector {
        self.hull.local_support_point(dir)
    }
}

impl RayCast for IndexedHull {
    fn cast_local_ray_and_get_normal(&self, ray: &Ray, max_time_of_impact: Real, solid: bool) -> Option<RayIntersection> {
        self.hull.cast_local_ray_and_get_normal(ray, max_time_of_impact, solid)
    }
}

impl PointQuery for IndexedHull {
    fn project_local_point(&self, point: Vector, solid: bool) -> PointProjection {
        self.hull.project_local_point(point, solid)
    }

    fn project_local_point_and_get_feature(&self, point: Vector) -> (PointProjection, FeatureId) {
        self.hull.project_local_point_and_get_feature(point)
    }
}

impl Shape for IndexedHull {
    fn compute_local_aabb(&self) -> Aabb {
        self.hull.compute_local_aabb()
    }

    fn compute_local_bounding_sphere(&self) -> BoundingSphere {
        self.hull.compute_local_bounding_sphere()
    }

    fn clone_dyn(&self) -> Box<dyn Shape> {
        Box::new(self.clone())
    }

    fn scale_dyn(&self, scale: Vector, num_subdivisions: u32) -> Option<Box<dyn Shape>> {
        let scaled = self.hull.scale_dyn(scale, num_subdivisions)?;
        let hull = scaled.as_convex_polyhedron()?.clone();
        Some(Box::new(Self::new(hull)))
    }

    fn compute_aabb(&self, position: &Pose) -> Aabb {
        self.hull.compute_aabb(position)
    }

    fn compute_bounding_sphere(&self, position: &Pose) -> BoundingSphere {
        self.hull.compute_bounding_sphere(position)
    }

    fn mass_properties(&self, density: Real) -> MassProperties {
        self.hull.mass_properties(density)
    }

    fn shape_type(&self) -> ShapeType {
        ShapeType::Custom
    }

    fn as_typed_shape(&self) -> TypedShape<'_> {
        TypedShape::Custom(self)
    }

    fn ccd_thickness(&self) -> Real {
        self.hull.ccd_thickness()
    }

    fn ccd_angular_thickness(&self) -> Real {
        self.hull.ccd_angular_thickness()
    }

    fn is_convex(&self) -> bool {
        true
    }

    fn as_support_map(&self) -> Option<&dyn SupportMap> {
        Some(self as &dyn SupportMap)
    }

    fn as_polygonal_feature_map(&self) -> Option<(&dyn PolygonalFeatureMap, Real)> {
        Some((self as &dyn PolygonalFeatureMap, 0.0))
    }

    fn feature_normal_at_point(&self, subshape: SubShapeId, feature: FeatureId, point: Vector) -> Option<Vector> {
        self.hull.feature_normal_at_point(subshape, feature, point)
    }

    fn compute_swept_aabb(&self, start_pos: &Pose, end_pos: &Pose) -> Aabb {
        self.hull.compute_swept_aabb(start_pos, end_pos)
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::physics::RobotTemplate;
    use ictrl_robots::{DataDir, Robot};

    /// On every hull of the five robots (feet and the lighter hulls of the other links) and 4,000 random directions
    /// each, among them directions exactly on the grid's cell borders and on face normals, the table gives
    /// parry's support face and feature to the bit.
    #[test]
    fn the_table_gives_parrys_support_face_for_every_direction() {
        let data = DataDir::resolve(None).expect("data directory");
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut hulls = 0;
        for name in ictrl_robots::robot_names() {
            let template = RobotTemplate::new(Arc::new(Robot::load(&data, name).expect("robot"))).expect("template");
            for body in &template.bodies {
                for (shape, _) in &body.shapes {
                    let Some(indexed) = shape.as_shape::<IndexedHull>() else { continue };
                    hulls += 1;
                    let hull = indexed.hull();
                    let normals: Vec<Vector> = hull.faces().iter().map(|f| f.normal).collect();
                    let mut dirs: Vec<Vector> = (0..4_000)
                        .map(|_| Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
                        .collect();
                    // Cell borders of the grid (u or v a multiple of 2 / CELLS_PER_SIDE) and cube edges.
                    for k in 0..=CELLS_PER_SIDE {
                        let u = -1.0 + 2.0 * k as f32 / CELLS_PER_SIDE as f32;
                        dirs.extend([Vector::new(1.0, u, 0.3), Vector::new(-0.2, -1.0, u), Vector::new(u, u, 1.0)]);
                    }
                    dirs.extend(normals.iter().map(|&n| -n).chain(normals.iter().copied()));
                    dirs.extend([Vector::ZERO, Vector::new(f32::NAN, 0.0, 1.0), Vector::new(0.0, 0.0, -1e-30)]);
                    for d in dirs {
                        let (mut ours, mut theirs) = (PolygonalFeature::default(), PolygonalFeature::default());
                        indexed.local_support_feature(d, &mut ours);
                        hull.local_support_feature(d, &mut theirs);
                        assert_eq!(ours.fid, theirs.fid, "{name}: direction {d:?}");
                        assert_eq!(ours.num_vertices, theirs.num_vertices, "{name}: direction {d:?}");
                        for i in 0..ours.num_vertices {
                            assert_eq!(ours.vertices[i], theirs.vertices[i], "{name}: direction {d:?}");
                            assert_eq!((ours.vids[i], ours.eids[i]), (theirs.vids[i], theirs.eids[i]), "{name}: {d:?}");
                        }
                    }
                    // The table only pays if a cell keeps few faces.
                    let (largest, mean) = indexed.candidate_counts();
                    assert!(mean < 0.25 * hull.faces().len() as f64 || hull.faces().len() < 40,
                        "{name}: {mean:.1} candidates a cell of {} faces (largest {largest})", hull.faces().len());
                }
            }
        }
        assert!(hulls >= 10, "only {hulls} hulls were checked");
    }

    /// A grid that kept too few faces would be caught: with no margin and no cell radius the nearest face to
    /// the cell's centre alone is kept, and some direction then gets another face than parry's.
    #[test]
    fn a_table_without_its_bound_gives_other_faces() {
        let data = DataDir::resolve(None).expect("data directory");
        let template = RobotTemplate::new(Arc::new(Robot::load(&data, "bruce").expect("robot"))).expect("template");
        let foot = template.bodies.iter().find(|b| b.is_foot).expect("a foot");
        let hull = foot.shapes.iter().find_map(|(s, _)| s.as_shape::<IndexedHull>()).expect("an indexed hull").hull();
        let normals: Vec<[f64; 3]> = hull.faces().iter().map(|f| [f.normal.x as f64, f.normal.y as f64, f.normal.z as f64]).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut differ = 0;
        for _ in 0..5_000 {
            let d = Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let Some(cell) = cell_of([d.x as f64, d.y as f64, d.z as f64]) else { continue };
            let (centre, _) = cell_cap(cell);
            let nearest = (0..normals.len()).min_by(|&a, &b| angle(&centre, &normals[a]).total_cmp(&angle(&centre, &normals[b])));
            let mut theirs = PolygonalFeature::default();
            hull.local_support_feature(d, &mut theirs);
            differ += usize::from(theirs.fid != PackedFeatureId::face(nearest.expect("faces") as u32));
        }
        assert!(differ > 0, "the nearest face to each cell's centre was always parry's answer");
    }
}
