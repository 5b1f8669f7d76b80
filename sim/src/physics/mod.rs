//! Physics: the robot as a rapier multibody on the ground, under PD control.

pub mod convert;
mod template;
mod terrain;
mod world;

/// Chooses, for the whole process, how rapier assembles each robot's multibody mass matrix: `false` (the
/// default) adds every link's `Jᵀ·M·J` over the columns of its ancestors only (our patch of rapier,
/// `third_party/README.md`), `true` over all columns as released rapier does. Both give bit-identical
/// physics; benchmarks compare them and tests check that they agree.
pub fn set_dense_mass_matrix(dense: bool) {
    rapier3d::dynamics::set_sparse_mass_matrix_assembly(!dense);
}

/// Whether the dense (released rapier's) mass-matrix assembly is in use.
pub fn dense_mass_matrix() -> bool {
    !rapier3d::dynamics::sparse_mass_matrix_assembly()
}

pub use template::{BodyTemplate, JointTemplate, RobotTemplate};
pub use terrain::Terrain;
pub use world::{BASE_FRICTION, FootContact, GRAVITY_M_S2, PHYSICS_DT_S, RobotState, RobotWorld, TOUCH_DISTANCE_M, WorldParams};
