//! Robots for ictrl: per-robot config (`robots/config/*.toml`), URDF → kinematic model, forward kinematics,
//! the shared PD-gain rule and the data directory.
//!
//! | file | what |
//! |---|---|
//! | `data_dir.rs` | finding `--data DIR` / `ICTRL_DATA` / `../shared` |
//! | `config.rs` | the per-robot TOML config (groups, locked joints, feet, torso, scale) |
//! | `model.rs` | URDF → [`KinematicModel`] (links, actuated joints, inertias, collision geometry) |
//! | `kinematics.rs` | forward kinematics |
//! | `gains.rs` | the PD-gain rule |
//! | `robot.rs` | [`Robot`]: all of the above, loaded |

mod config;
mod data_dir;
mod error;
mod gains;
mod kinematics;
mod mesh;
mod model;
mod robot;

pub use config::{Dynamics, Groups, JointGroup, JointOverride, PaperFigures, RetargetLinks, RobotConfig, SolverSettings, robot_names};
pub use data_dir::{DATA_ENV, DataDir};
pub use error::{Result, RobotError};
pub use gains::{GRAVITY_M_S2, PdGains, PdRule, subtree_mask};
pub use mesh::read_stl_vertices;
pub use model::{ActuatedJoint, CollisionShape, Geometry, Inertial, KinematicModel, Link, LinkMotion, VisualMesh, pose_to_isometry};
pub use robot::Robot;
