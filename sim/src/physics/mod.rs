//! Physics: the robot as a rapier multibody on the ground, under PD control.

pub mod convert;
mod template;
mod terrain;
mod world;

pub use template::{BodyTemplate, JointTemplate, RobotTemplate};
pub use terrain::Terrain;
pub use world::{BASE_FRICTION, FootContact, GRAVITY_M_S2, PHYSICS_DT_S, RobotState, RobotWorld, TOUCH_DISTANCE_M, WorldParams};
