//! Physics: the robot as a rapier multibody on the ground, under PD control.

pub mod convert;
mod hull;
mod template;
mod terrain;
mod world;

/// Chooses, for the whole process, which multibody code rapier runs: `false` (the default) our patch's fast
/// paths (each link's `Jᵀ·M·J` over its ancestors' columns only, no row (or, with several substeps, no solve)
/// for a joint-limit row that cannot act, forward kinematics skipped when its inputs are unchanged: `third_party/README.md`), `true` released
/// rapier's code. Both give bit-identical physics;
/// benchmarks compare them and tests check that they agree.
pub fn set_released_multibody(released: bool) {
    rapier3d::dynamics::set_sparse_multibody(!released);
}

/// Whether released rapier's multibody code is in use.
pub fn released_multibody() -> bool {
    !rapier3d::dynamics::sparse_multibody()
}

pub use hull::IndexedHull;
pub use template::{BodyTemplate, JointTemplate, RobotTemplate};
pub use terrain::Terrain;
pub use world::{BASE_FRICTION, FootContact, GRAVITY_M_S2, IMPLICIT_PD_SHARE, PHYSICS_DT_S, RobotState, RobotWorld, TOUCH_DISTANCE_M, WorldParams};
