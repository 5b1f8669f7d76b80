//! The kinematic tree of a robot, built from its URDF and config: links in topological order, the actuated
//! joints in policy order, inertias and collision geometry. Forward kinematics, retargeting, physics, metrics
//! and rendering all read this one model.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::config::{JointGroup, RobotConfig};
use crate::error::{Result, RobotError};
use crate::mesh::read_stl_vertices;

/// How a link moves relative to its parent.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkMotion {
    /// The root link: its pose is the floating base.
    Root,
    /// Rigidly attached: a URDF `fixed` joint, or a joint this project locks at 0 (`locked = true`).
    Fixed { locked: bool },
    /// A revolute joint about `axis` (in the joint frame), driven by actuated joint `dof`.
    Revolute { axis: Unit<Vector3<f64>>, dof: usize },
}

/// Mass properties of one link, in its own frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    pub mass_kg: f64,
    /// Centre of mass and the frame the inertia tensor is expressed in, in the link frame.
    pub frame: Isometry3<f64>,
    /// Inertia tensor about the centre of mass, in `frame` (kg·m²).
    pub inertia_kgm2: Matrix3<f64>,
}

/// Collision geometry, in the shape's own frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    Box { half_extents: Vector3<f64> },
    /// Axis along the shape frame's Z (the URDF convention).
    Cylinder { radius: f64, half_length: f64 },
    /// Axis along the shape frame's Z (the URDF convention).
    Capsule { radius: f64, half_length: f64 },
    Sphere { radius: f64 },
    /// Vertices of a mesh; physics uses their convex hull.
    Points(Arc<Vec<Point3<f64>>>),
}

impl Geometry {
    /// Lowest z of the shape in world coordinates when the shape frame is `pose`.
    pub fn min_z(&self, pose: &Isometry3<f64>) -> f64 {
        let r = pose.rotation.to_rotation_matrix();
        let z_row = r.matrix().row(2).transpose(); // world z of each shape-frame axis
        let c = pose.translation.vector.z;
        match self {
            Geometry::Box { half_extents } => c - z_row.abs().dot(half_extents),
            Geometry::Sphere { radius } => c - radius,
            Geometry::Cylinder { radius, half_length } => {
                let axis_z = z_row.z.abs();
                c - half_length * axis_z - radius * (1.0 - axis_z * axis_z).max(0.0).sqrt()
            }
            Geometry::Capsule { radius, half_length } => c - half_length * z_row.z.abs() - radius,
            Geometry::Points(points) => {
                points.iter().map(|p| (pose * p).z).fold(f64::INFINITY, f64::min)
            }
        }
    }

    /// Highest z of the shape in world coordinates when the shape frame is `pose`.
    pub fn max_z(&self, pose: &Isometry3<f64>) -> f64 {
        let flip = Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0));
        let mirrored = flip * pose;
        -self.min_z(&mirrored)
    }
}

/// One collision shape of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionShape {
    /// Shape frame in the link frame.
    pub origin: Isometry3<f64>,
    pub geometry: Geometry,
}

/// One visual mesh of a link, for renderers (the browser loads the URDF itself; rerun uses these).
#[derive(Debug, Clone, PartialEq)]
pub struct VisualMesh {
    pub origin: Isometry3<f64>,
    /// Mesh file path relative to the URDF's folder, as written in the URDF.
    pub filename: String,
    pub scale: [f64; 3],
}

/// One link of the kinematic tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// Index of the parent link; `None` for the root. Parents always come before children.
    pub parent: Option<usize>,
    /// Name of the URDF joint between parent and this link (empty for the root).
    pub joint_name: String,
    /// This link's frame in its parent's frame at joint angle 0 (the URDF joint origin).
    pub origin: Isometry3<f64>,
    pub motion: LinkMotion,
    pub inertial: Option<Inertial>,
    pub collisions: Vec<CollisionShape>,
    pub visuals: Vec<VisualMesh>,
}

/// An actuated joint: one component of `q`, the policy's action and the PD targets.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatedJoint {
    pub name: String,
    /// The link this joint moves.
    pub link: usize,
    pub group: JointGroup,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub effort_nm: f64,
    pub velocity_rad_s: f64,
}

/// A robot's kinematic tree.
#[derive(Debug, Clone)]
pub struct KinematicModel {
    /// All URDF links, topologically ordered: `links[0]` is the root.
    pub links: Vec<Link>,
    /// Actuated joints in policy order (legs, torso, arms as the config lists them).
    pub joints: Vec<ActuatedJoint>,
    /// The URDF file this model was read from.
    pub urdf_path: PathBuf,
}

impl KinematicModel {
    /// Reads `urdf_path` and applies `config` (actuated set, locked joints, limit overrides).
    pub fn from_urdf(urdf_path: &Path, config: &RobotConfig) -> Result<Self> {
        let urdf_err = |detail: String| RobotError::Urdf { path: urdf_path.to_path_buf(), detail };
        if !urdf_path.is_file() {
            return Err(urdf_err("file not found".into()));
        }
        let text = std::fs::read_to_string(urdf_path).map_err(|e| urdf_err(e.to_string()))?;
        Self::from_urdf_text(&text, urdf_path, config)
    }

    /// Like [`Self::from_urdf`] for URDF text already read; `urdf_path` names it in errors and is where mesh
    /// paths are resolved from.
    pub fn from_urdf_text(text: &str, urdf_path: &Path, config: &RobotConfig) -> Result<Self> {
        let urdf = urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf {
            path: urdf_path.to_path_buf(),
            detail: format!("not a valid URDF: {e}"),
        })?;
        Self::from_parsed(&urdf, urdf_path, config)
    }

    fn from_parsed(urdf: &urdf_rs::Robot, urdf_path: &Path, config: &RobotConfig) -> Result<Self> {
        let structure = |detail: String| RobotError::UrdfStructure { path: urdf_path.to_path_buf(), detail };
        check_numbers(urdf).map_err(structure)?;
        let urdf_dir = urdf_path.parent().unwrap_or(Path::new("."));

        // Tree structure: find the root (the one link that is no joint's child) and order links by BFS.
        let link_index = |name: &str| urdf.links.iter().position(|l| l.name == name);
        let mut parent_joint: Vec<Option<usize>> = vec![None; urdf.links.len()];
        for (ji, j) in urdf.joints.iter().enumerate() {
            let child = link_index(&j.child.link)
                .ok_or_else(|| structure(format!("joint '{}' names unknown child link '{}'", j.name, j.child.link)))?;
            link_index(&j.parent.link)
                .ok_or_else(|| structure(format!("joint '{}' names unknown parent link '{}'", j.name, j.parent.link)))?;
            if parent_joint[child].replace(ji).is_some() {
                return Err(structure(format!("link '{}' is the child of two joints", j.child.link)));
            }
        }
        let roots: Vec<usize> = (0..urdf.links.len()).filter(|&i| parent_joint[i].is_none()).collect();
        let [root] = roots[..] else {
            return Err(structure(format!("expected exactly one root link, found {}", roots.len())));
        };
        let mut order = vec![root];
        let mut k = 0;
        while k < order.len() {
            let name = &urdf.links[order[k]].name;
            for j in urdf.joints.iter().filter(|j| &j.parent.link == name) {
                if let Some(c) = link_index(&j.child.link) {
                    order.push(c);
                }
            }
            k += 1;
            if order.len() > urdf.links.len() {
                return Err(structure("the joints form a cycle".into()));
            }
        }
        if order.len() != urdf.links.len() {
            return Err(structure("some links are not connected to the root".into()));
        }

        // Which URDF joints are actuated (and as which dof), which are locked.
        let actuated = config.actuated();
        for (name, _) in &actuated {
            let Some(j) = urdf.joints.iter().find(|j| j.name == *name) else {
                return Err(structure(format!("config names actuated joint '{name}', which the URDF lacks")));
            };
            if !matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous) {
                return Err(structure(format!("actuated joint '{name}' is not revolute")));
            }
        }
        for name in &config.locked {
            if !urdf.joints.iter().any(|j| &j.name == name) {
                return Err(structure(format!("config locks joint '{name}', which the URDF lacks")));
            }
        }
        for j in &urdf.joints {
            let listed = actuated.iter().any(|(n, _)| *n == j.name) || config.locked.contains(&j.name);
            if j.joint_type != urdf_rs::JointType::Fixed && !listed {
                return Err(structure(format!(
                    "joint '{}' moves but the config neither actuates nor locks it",
                    j.name
                )));
            }
        }

        let mut links = Vec::with_capacity(order.len());
        let mut new_index = vec![usize::MAX; urdf.links.len()];
        for (i, &ui) in order.iter().enumerate() {
            new_index[ui] = i;
        }
        let mut joints: Vec<Option<ActuatedJoint>> = vec![None; actuated.len()];
        for &ui in &order {
            let ul = &urdf.links[ui];
            let (parent, joint_name, origin, motion) = match parent_joint[ui] {
                None => (None, String::new(), Isometry3::identity(), LinkMotion::Root),
                Some(ji) => {
                    let j = &urdf.joints[ji];
                    let parent = link_index(&j.parent.link).map(|p| new_index[p]);
                    let origin = pose_to_isometry(&j.origin);
                    let motion = match actuated.iter().position(|(n, _)| *n == j.name) {
                        Some(dof) => {
                            let a = Vector3::from(j.axis.xyz.0);
                            let axis = Unit::try_new(a, 1e-9)
                                .ok_or_else(|| structure(format!("joint '{}' has a zero axis", j.name)))?;
                            let (lower_rad, upper_rad, effort_nm, velocity_rad_s) =
                                match config.joint_overrides.get(&j.name) {
                                    Some(o) => (o.lower_rad, o.upper_rad, o.effort_nm, o.velocity_rad_s),
                                    None => (j.limit.lower, j.limit.upper, j.limit.effort, j.limit.velocity),
                                };
                            let finite = [lower_rad, upper_rad, effort_nm, velocity_rad_s].iter().all(|x| x.is_finite());
                            if !finite || lower_rad >= upper_rad || effort_nm <= 0.0 || velocity_rad_s < 0.0 {
                                return Err(structure(format!(
                                    "actuated joint '{}' has unusable limits (lower {lower_rad}, upper {upper_rad}, \
                                     effort {effort_nm}); give joint_overrides in the robot config",
                                    j.name
                                )));
                            }
                            joints[dof] = Some(ActuatedJoint {
                                name: j.name.clone(),
                                link: new_index[ui],
                                group: actuated[dof].1,
                                lower_rad,
                                upper_rad,
                                effort_nm,
                                velocity_rad_s,
                            });
                            LinkMotion::Revolute { axis, dof }
                        }
                        None => LinkMotion::Fixed { locked: j.joint_type != urdf_rs::JointType::Fixed },
                    };
                    (parent, j.name.clone(), origin, motion)
                }
            };
            let inertial = (ul.inertial.mass.value > 0.0).then(|| {
                let i = &ul.inertial.inertia;
                Inertial {
                    mass_kg: ul.inertial.mass.value,
                    frame: pose_to_isometry(&ul.inertial.origin),
                    inertia_kgm2: Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz),
                }
            });
            let collisions = ul
                .collision
                .iter()
                .map(|c| {
                    Ok(CollisionShape {
                        origin: pose_to_isometry(&c.origin),
                        geometry: read_geometry(&c.geometry, urdf_dir, config, &ul.name)?,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let visuals = ul
                .visual
                .iter()
                .filter_map(|v| match &v.geometry {
                    urdf_rs::Geometry::Mesh { filename, scale } => Some(VisualMesh {
                        origin: pose_to_isometry(&v.origin),
                        filename: filename.clone(),
                        scale: scale.map(|s| s.0).unwrap_or([1.0; 3]),
                    }),
                    _ => None,
                })
                .collect();
            links.push(Link { name: ul.name.clone(), parent, joint_name, origin, motion, inertial, collisions, visuals });
        }
        let joints = joints.into_iter().collect::<Option<Vec<_>>>().ok_or_else(|| structure("missing joints".into()))?;
        let model = Self { links, joints, urdf_path: urdf_path.to_path_buf() };
        for link in [&config.torso_link, &config.left_foot, &config.right_foot] {
            model.link_index(link).ok_or_else(|| structure(format!("config names link '{link}', which the URDF lacks")))?;
        }
        Ok(model)
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the actuated joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Number of actuated joints (the policy's action size).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Sum of all link masses (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().filter_map(|l| l.inertial.as_ref()).map(|i| i.mass_kg).sum()
    }

    /// Lowest and highest z of all collision geometry with the root at the origin and joint angles `q`.
    pub fn collision_z_range(&self, q: &[f64]) -> (f64, f64) {
        let poses = self.forward_kinematics(&Isometry3::identity(), q);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (link, pose) in self.links.iter().zip(&poses) {
            for c in &link.collisions {
                let p = pose * c.origin;
                lo = lo.min(c.geometry.min_z(&p));
                hi = hi.max(c.geometry.max_z(&p));
            }
        }
        (lo, hi)
    }
}

/// Every number the model uses is finite, masses and inertia diagonals are non-negative and shape sizes and
/// mesh scales positive; `Err` names the link or joint and the value.
fn check_numbers(urdf: &urdf_rs::Robot) -> std::result::Result<(), String> {
    let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
    let pose_ok = |p: &urdf_rs::Pose| finite(&p.xyz.0) && finite(&p.rpy.0);
    for j in &urdf.joints {
        if !pose_ok(&j.origin) || !finite(&j.axis.xyz.0) {
            return Err(format!("joint '{}' has an origin or axis that is not finite", j.name));
        }
    }
    for l in &urdf.links {
        let m = &l.inertial;
        let i = &m.inertia;
        if !pose_ok(&m.origin) || !finite(&[m.mass.value, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]) {
            return Err(format!("link '{}' has an inertial that is not finite", l.name));
        }
        if m.mass.value < 0.0 || i.ixx < 0.0 || i.iyy < 0.0 || i.izz < 0.0 {
            return Err(format!("link '{}' has a negative mass or inertia ({} kg)", l.name, m.mass.value));
        }
        let geometries = l.collision.iter().map(|c| (&c.origin, &c.geometry)).chain(l.visual.iter().map(|v| (&v.origin, &v.geometry)));
        for (origin, geometry) in geometries {
            let sizes: Vec<f64> = match geometry {
                urdf_rs::Geometry::Box { size } => size.0.to_vec(),
                urdf_rs::Geometry::Cylinder { radius, length } | urdf_rs::Geometry::Capsule { radius, length } => {
                    vec![*radius, *length]
                }
                urdf_rs::Geometry::Sphere { radius } => vec![*radius],
                urdf_rs::Geometry::Mesh { scale, .. } => scale.map(|s| s.0.to_vec()).unwrap_or_default(),
            };
            if !pose_ok(origin) || !sizes.iter().all(|x| x.is_finite() && *x > 0.0) {
                return Err(format!("link '{}' has a shape whose origin or sizes are not finite and positive", l.name));
            }
        }
    }
    Ok(())
}

/// A URDF origin (xyz, roll-pitch-yaw about fixed axes) as an isometry.
pub fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, p, yaw))
}

fn read_geometry(geometry: &urdf_rs::Geometry, urdf_dir: &Path, config: &RobotConfig, link: &str) -> Result<Geometry> {
    Ok(match geometry {
        urdf_rs::Geometry::Box { size } => Geometry::Box { half_extents: Vector3::from(size.0) / 2.0 },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder { radius: *radius, half_length: length / 2.0 },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule { radius: *radius, half_length: length / 2.0 },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let mut path = urdf_dir.join(filename);
            let is_stl = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("stl"));
            if !is_stl {
                let Some(dir) = &config.collision_mesh_dir else {
                    return Err(RobotError::Mesh {
                        path,
                        link: link.into(),
                        detail: "only STL collision meshes are supported; set collision_mesh_dir to STL hulls".into(),
                    });
                };
                let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                path = urdf_dir.join(dir).join(format!("{stem}.stl"));
            }
            let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            let points = read_stl_vertices(&path, scale)
                .map_err(|detail| RobotError::Mesh { path: path.clone(), link: link.into(), detail })?;
            Geometry::Points(Arc::new(points))
        }
    })
}
