//! One rapier world holding one robot on the ground, driven by PD motors at its actuated joints.
//!
//! A world is built afresh for every episode ([`RobotWorld::new`]): that makes episodes independent and a
//! rollout bit-identical for the same inputs (no warm-start or contact cache survives a reset), and it is the
//! natural place to apply per-episode randomization (masses, friction, gains). Building costs a fraction of a
//! millisecond because the shapes are shared with the [`RobotTemplate`].
//!
//! Decisions (ours): multibody (reduced-coordinate) joints, since impulse joints cannot hold a humanoid up
//! (DESIGN.md §2); force-based motors with stiffness in N·m/rad; self-collisions off (the reference motions
//! are kinematically valid and contacts between the robot's own links cost more than they add; the robot
//! collides with the ground); the robot's solver settings at 120 Hz (or a policy's); bodies never sleep (a
//! sleeping robot would ignore new PD targets, and a benchmark of sleeping robots measures nothing).

use std::sync::Arc;

use ictrl_robots::{Dynamics, SolverSettings};
use rapier3d::dynamics::MultibodyDynamics;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use super::convert;
use super::template::RobotTemplate;
use super::terrain::Terrain;
use crate::error::{Result, SimError};

/// rapier's index of a revolute joint's coordinate among a joint's six (three linear, then three angular).
const ANGULAR_X: usize = 3;

/// Under [`Dynamics::ImplicitPd`], an actuator whose PD torque at a step's start is beyond this share of its
/// effort limit is simulated as a motor constraint row for the step (ours: measured in README, "Physics speed").
pub const IMPLICIT_PD_SHARE: f64 = 0.5;

/// Under [`Dynamics::ImplicitPd`], a link other than the feet whose bounding sphere is this far above the
/// highest ground takes no part in collision detection for the step (ours: links move centimetres per step).
pub const DORMANT_MARGIN_M: f64 = 0.25;

/// Physics rate: 120 Hz (DESIGN.md §3).
pub const PHYSICS_DT_S: f64 = 1.0 / 120.0;
/// Friction coefficient of robot and ground before randomization (ours).
pub const BASE_FRICTION: f64 = 1.0;
/// Standard gravity, pointing down the world's Z axis.
pub const GRAVITY_M_S2: f64 = 9.81;
/// A shape touches the ground when its deepest contact point is closer than this (m). rapier also reports
/// speculative contacts a little way off; those do not count.
pub const TOUCH_DISTANCE_M: f64 = 0.002;

/// The state a world starts in.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    pub root_pose_world: Isometry3<f64>,
    /// Root linear velocity in the world frame (m/s).
    pub root_linvel_world: Vector3<f64>,
    /// Root angular velocity in the world frame (rad/s).
    pub root_angvel_world: Vector3<f64>,
    pub q_rad: Vec<f64>,
    pub qd_rad_s: Vec<f64>,
}

impl RobotState {
    /// At rest in pose `q_rad` with the root at `root_pose_world`.
    pub fn at_rest(root_pose_world: Isometry3<f64>, q_rad: Vec<f64>) -> Self {
        let n = q_rad.len();
        Self {
            root_pose_world,
            root_linvel_world: Vector3::zeros(),
            root_angvel_world: Vector3::zeros(),
            q_rad,
            qd_rad_s: vec![0.0; n],
        }
    }
}

/// Per-world physical parameters (the dynamics part of domain randomization, DESIGN.md §6, sets them).
#[derive(Debug, Clone, PartialEq)]
pub struct WorldParams {
    pub terrain: Terrain,
    /// Multiplies every contact's friction.
    pub friction_scale: f64,
    /// Multiplies each body's mass and inertia (one per [`RobotTemplate::bodies`]); empty means all 1.
    pub mass_scales: Vec<f64>,
    /// Multiplies kp and kd of each actuated joint; empty means all 1.
    pub gain_scales: Vec<f64>,
    /// Solver settings; `None` means the robot's own ([`ictrl_robots::RobotConfig::solver`]).
    pub solver: Option<SolverSettings>,
}

impl Default for WorldParams {
    fn default() -> Self {
        Self {
            terrain: Terrain::Flat,
            friction_scale: 1.0,
            mass_scales: Vec::new(),
            gain_scales: Vec::new(),
            solver: None,
        }
    }
}

/// Contact of one foot with the ground.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FootContact {
    pub in_contact: bool,
    /// Magnitude of the contact force over the last physics step (N).
    pub force_n: f64,
}

/// A rapier world simulating one robot.
pub struct RobotWorld {
    template: Arc<RobotTemplate>,
    world: PhysicsWorld,
    body_handles: Vec<RigidBodyHandle>,
    /// Multibody link id of every body.
    link_ids: Vec<usize>,
    multibody: MultibodyIndex,
    ground: ColliderHandle,
    /// Colliders of the left and right foot bodies.
    foot_colliders: [Vec<ColliderHandle>; 2],
    /// Non-foot colliders with the model link each belongs to.
    other_colliders: Vec<(ColliderHandle, usize)>,
    /// Under `implicit_pd`, each non-foot collider's bounding sphere (centre in its body's frame, radius),
    /// and the height above which it is dormant (see `wake_near_colliders`).
    other_spheres: Vec<(Vector3<f64>, f64)>,
    dormant_above_m: f64,
    kp: Vec<f64>,
    kd: Vec<f64>,
    effort: Vec<f64>,
    q_target_rad: Vec<f64>,
    torque_nm: Vec<f64>,
    /// The PD law as implicit joint springs and dampers ([`Dynamics::ImplicitPd`]) instead of motor rows.
    implicit_pd: bool,
    /// Under `implicit_pd`, the actuators simulated as motor rows this step (near their effort limit).
    near_limit: Vec<bool>,
    /// rapier's damping of each actuated joint as built (its default), to which `implicit_pd` adds kd.
    joint_damping: Vec<f32>,
    /// Under `implicit_pd`, how many actuator-steps were simulated as motor rows.
    motor_row_steps: u64,
    /// Under `implicit_pd`, how many actuator-steps simulated as springs ended with a torque past the limit.
    spring_steps_past_limit: u64,
    steps: u64,
    diverged: bool,
    /// The joint angles and velocities `step` reads (policy order), kept to spare an allocation a step.
    scratch_q: Vec<f64>,
    scratch_qd: Vec<f64>,
}

/// rapier's options for each of our [`Dynamics`] (each adds one change to the one before).
fn rapier_dynamics(dynamics: Dynamics) -> MultibodyDynamics {
    let rapier = MultibodyDynamics::default();
    match dynamics {
        Dynamics::Rapier => rapier,
        Dynamics::Crb => MultibodyDynamics { composite_rigid_body: true, ..rapier },
        Dynamics::CrbExplicit => MultibodyDynamics { composite_rigid_body: true, explicit_coriolis: true, ..rapier },
        Dynamics::Fast => MultibodyDynamics { tree_factorization: false, ..MultibodyDynamics::FAST },
        Dynamics::ImplicitPd => MultibodyDynamics::FAST,
    }
}

impl RobotWorld {
    /// Builds a world with the robot in `state` and PD targets equal to `state.q_rad`.
    pub fn new(template: Arc<RobotTemplate>, state: &RobotState, params: &WorldParams) -> Result<Self> {
        let robot = &template.robot;
        let dof = robot.dof();
        if state.q_rad.len() != dof || state.qd_rad_s.len() != dof {
            return Err(SimError::Invalid(format!("state has {} joint angles, {} expects {dof}", state.q_rad.len(), robot.name())));
        }
        let nb = template.bodies.len();
        let scale_of = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(1.0);
        if !params.mass_scales.is_empty() && params.mass_scales.len() != nb {
            return Err(SimError::Invalid(format!("{} mass scales for {nb} bodies", params.mass_scales.len())));
        }
        if !params.gain_scales.is_empty() && params.gain_scales.len() != dof {
            return Err(SimError::Invalid(format!("{} gain scales for {dof} joints", params.gain_scales.len())));
        }

        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -GRAVITY_M_S2 as f32);
        world.integration_parameters.dt = PHYSICS_DT_S as f32;
        // rapier recomputes the multibody mass matrix in every substep (`solver_iterations`), the dominant
        // cost of a step; Gauss-Seidel iterations within a substep are cheap (see `SolverSettings`).
        let solver = params.solver.unwrap_or_else(|| robot.config.solver());
        solver.validate().map_err(SimError::Invalid)?;
        world.integration_parameters.num_solver_iterations = solver.solver_iterations;
        world.integration_parameters.num_internal_pgs_iterations = solver.pgs_iterations;
        // No continuous collision detection. rapier 0.36 sweeps every body it judges fast against the ground
        // each step, recomputing the convex hulls' mass properties as it goes: a quarter of the step's cost
        // for BRUCE (perf, see README "Where the time goes"). A link moves centimetres at most in a 1/120 s
        // step, which rapier's speculative contacts catch without sweeping; the shipped policy's evaluation is
        // the same with and without it.
        world.integration_parameters.max_ccd_substeps = 0;
        // `length_unit` is 1 (metres), so the normalised distance is the distance.
        world.integration_parameters.normalized_prediction_distance = solver.prediction_distance_m as f32;

        let friction = (BASE_FRICTION * params.friction_scale) as f32;
        let ground = params.terrain.insert(&mut world, friction);

        // Bodies at their poses for q = 0 (the multibody moves them to `state` below).
        let zero_q = vec![0.0; dof];
        let link_poses = robot.model.forward_kinematics(&state.root_pose_world, &zero_q);
        let mut body_handles = Vec::with_capacity(nb);
        let mut foot_colliders: [Vec<ColliderHandle>; 2] = [Vec::new(), Vec::new()];
        let mut other_colliders = Vec::new();
        let mut other_spheres = Vec::new();
        for (bi, body) in template.bodies.iter().enumerate() {
            let pose = link_poses[body.link];
            let mut mass = body.mass;
            let s = scale_of(&params.mass_scales, bi) as f32;
            mass.set_mass(mass.mass() * s, true);
            let rb = RigidBodyBuilder::dynamic()
                .pose(convert::pose(&pose))
                .additional_mass_properties(mass)
                .can_sleep(false)
                .build();
            let handle = world.bodies.insert(rb);
            for (shape, in_body) in &body.shapes {
                let mut collider = ColliderBuilder::new(shape.clone())
                    .position(convert::pose(in_body))
                    // The body's mass comes from the URDF inertias; skip computing hull mass properties.
                    .mass_properties(MassProperties::new(Vector::ZERO, 0.0, Vector::ZERO))
                    .friction(friction)
                    .build();
                // Under `implicit_pd` the broad phase bounds a hull by its local box carried with the link
                // rather than by a pass over its vertices every step (the feet's hulls have ~200); contacts
                // are still computed from the hull.
                collider.set_local_aabb_bound(solver.dynamics == Dynamics::ImplicitPd);
                let ch = world.colliders.insert_with_parent(collider, handle, &mut world.bodies);
                if body.is_foot {
                    let side = usize::from(template.link_body[robot.right_foot_link].0 == bi);
                    foot_colliders[side].push(ch);
                } else {
                    other_colliders.push((ch, body.link));
                    let sphere = shape.compute_local_bounding_sphere();
                    let c = sphere.center();
                    let centre = in_body * nalgebra::Point3::new(c.x as f64, c.y as f64, c.z as f64);
                    other_spheres.push((centre.coords, sphere.radius() as f64));
                }
            }
            body_handles.push(handle);
        }

        let mut kp = Vec::with_capacity(dof);
        let mut kd = Vec::with_capacity(dof);
        for (j, g) in robot.gains.iter().enumerate() {
            let s = scale_of(&params.gain_scales, j);
            kp.push(g.kp * s);
            kd.push(g.kd * s);
        }
        let effort: Vec<f64> = robot.model.joints.iter().map(|j| j.effort_nm).collect();

        for (bi, body) in template.bodies.iter().enumerate() {
            let Some(joint) = &body.joint else { continue };
            let axis = joint.axis.into_inner();
            let align = UnitQuaternion::rotation_between(&Vector3::x(), &axis)
                .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI));
            let align = Isometry3::from_parts(nalgebra::Translation3::identity(), align);
            let j = &robot.model.joints[joint.dof];
            let mut data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(convert::pose(&(joint.frame_in_parent * align)))
                .local_frame2(convert::pose(&align))
                .limits(JointAxis::AngX, [j.lower_rad as f32, j.upper_rad as f32])
                .build();
            data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            data.set_motor_position(
                JointAxis::AngX,
                state.q_rad[joint.dof] as f32,
                kp[joint.dof] as f32,
                kd[joint.dof] as f32,
            );
            data.set_motor_max_force(JointAxis::AngX, effort[joint.dof] as f32);
            world
                .multibody_joints
                .insert(body_handles[joint.parent_body], body_handles[bi], data, true)
                .ok_or_else(|| SimError::Physics(format!("rapier refused joint {}", j.name)))?;
        }

        let root_link = world
            .multibody_joints
            .rigid_body_link(body_handles[0])
            .copied()
            .ok_or_else(|| SimError::Physics("robot has no joints".into()))?;
        let multibody = root_link.multibody;
        world
            .multibody_joints
            .get_multibody_mut(multibody)
            .ok_or_else(|| SimError::Physics("the robot's multibody vanished".into()))?
            .set_dynamics(rapier_dynamics(solver.dynamics));
        let link_ids = body_handles
            .iter()
            .map(|h| world.multibody_joints.rigid_body_link(*h).map(|l| l.id))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| SimError::Physics("a body is not part of the multibody".into()))?;
        let joint_damping = {
            let mb = world.multibody_joints.get_multibody(multibody).ok_or_else(|| SimError::Physics("the robot's multibody vanished".into()))?;
            let damping = mb.damping();
            template.dof_body.iter().map(|&bi| mb.link(link_ids[bi]).map_or(0.0, |l| damping[l.assembly_id()])).collect()
        };

        let mut out = Self {
            template,
            world,
            body_handles,
            link_ids,
            multibody,
            ground,
            foot_colliders,
            other_colliders,
            other_spheres,
            dormant_above_m: params.terrain.max_height_m() + DORMANT_MARGIN_M,
            kp,
            kd,
            effort,
            q_target_rad: state.q_rad.clone(),
            torque_nm: vec![0.0; dof],
            implicit_pd: solver.dynamics == Dynamics::ImplicitPd,
            near_limit: vec![false; dof],
            scratch_q: vec![0.0; dof],
            scratch_qd: vec![0.0; dof],
            joint_damping,
            motor_row_steps: 0,
            spring_steps_past_limit: 0,
            steps: 0,
            diverged: false,
        };
        out.set_state(state)?;
        Ok(out)
    }

    /// Moves the robot to `state` (joint angles, root pose and all velocities).
    fn set_state(&mut self, state: &RobotState) -> Result<()> {
        let template = self.template.clone();
        let bodies = &mut self.world.bodies;
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .ok_or_else(|| SimError::Physics("multibody vanished".into()))?;
        mb.set_self_contacts_enabled(false);
        let ndofs = mb.ndofs();
        let mut disp = vec![0.0f32; ndofs];
        let mut vel = vec![0.0f32; ndofs];
        // Root: the free joint's 6 coordinates (3 linear, 3 angular, world frame).
        let root = mb.root();
        let root_assembly = root.assembly_id();
        let current = convert::to_iso(root.local_to_world());
        let dt = state.root_pose_world.translation.vector - current.translation.vector;
        let dr = (state.root_pose_world.rotation * current.rotation.inverse()).scaled_axis();
        for k in 0..3 {
            disp[root_assembly + k] = dt[k] as f32;
            disp[root_assembly + 3 + k] = dr[k] as f32;
            vel[root_assembly + k] = state.root_linvel_world[k] as f32;
            vel[root_assembly + 3 + k] = state.root_angvel_world[k] as f32;
        }
        for (dof, &bi) in template.dof_body.iter().enumerate() {
            let link = mb.link(self.link_ids[bi]).ok_or_else(|| SimError::Physics("link vanished".into()))?;
            let a = link.assembly_id();
            disp[a] = state.q_rad[dof] as f32 - link.joint().coords()[ANGULAR_X];
            vel[a] = state.qd_rad_s[dof] as f32;
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(&vel);
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, true);
        Ok(())
    }

    pub fn template(&self) -> &Arc<RobotTemplate> {
        &self.template
    }

    /// Sets the PD position targets (rad, policy order); they hold until changed.
    pub fn set_targets(&mut self, q_target_rad: &[f64]) {
        self.q_target_rad.copy_from_slice(q_target_rad);
        if self.implicit_pd {
            return; // `step` sets the springs
        }
        let Some(mb) = self.world.multibody_joints.get_multibody_mut(self.multibody) else { return };
        for (dof, &bi) in self.template.dof_body.iter().enumerate() {
            if let Some(link) = mb.link_mut(self.link_ids[bi]) {
                link.joint.data.set_motor_position(
                    JointAxis::AngX,
                    q_target_rad[dof] as f32,
                    self.kp[dof] as f32,
                    self.kd[dof] as f32,
                );
            }
        }
    }

    /// Advances the physics by one step of [`PHYSICS_DT_S`]. Once the state is no longer finite (or rapier
    /// fails) the world is marked diverged and further steps do nothing; see [`Self::is_finite`].
    pub fn step(&mut self) {
        let (mut q, mut qd) = (std::mem::take(&mut self.scratch_q), std::mem::take(&mut self.scratch_qd));
        self.joint_state_into(&mut q, &mut qd);
        if self.diverged || !self.state_is_finite(&q, &qd) {
            self.diverged = true;
            (self.scratch_q, self.scratch_qd) = (q, qd);
            return;
        }
        // The PD torque the motors apply this step (rapier does not report multibody motor impulses).
        for j in 0..q.len() {
            let tau = self.kp[j] * (self.q_target_rad[j] - q[j]) - self.kd[j] * qd[j];
            self.torque_nm[j] = tau.clamp(-self.effort[j], self.effort[j]);
            self.near_limit[j] = tau.abs() > IMPLICIT_PD_SHARE * self.effort[j];
        }
        if self.implicit_pd {
            self.motor_row_steps += self.near_limit.iter().filter(|r| **r).count() as u64;
            self.set_implicit_pd();
            self.wake_near_colliders();
        }
        // rapier asserts on non-finite intermediate values; a blown-up simulation must end the episode, not
        // the process.
        let world = &mut self.world;
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| world.step())).is_err() {
            self.diverged = true;
        }
        if self.implicit_pd {
            // An implicit spring and damper act with the state at the end of the step.
            self.joint_state_into(&mut q, &mut qd);
            for j in (0..q.len()).filter(|&j| !self.near_limit[j]) {
                self.torque_nm[j] = self.kp[j] * (self.q_target_rad[j] - q[j]) - self.kd[j] * qd[j];
                self.spring_steps_past_limit += u64::from(self.torque_nm[j].abs() > self.effort[j]);
            }
        }
        (self.scratch_q, self.scratch_qd) = (q, qd);
        self.steps += 1;
    }

    /// Joint angles and velocities (policy order, as [`Self::q`] and [`Self::qd`]) into `q` and `qd` (one
    /// entry per actuated joint), in one pass over the links.
    fn joint_state_into(&self, q: &mut [f64], qd: &mut [f64]) {
        let mb = self.mb();
        for ((&bi, q), qd) in self.template.dof_body.iter().zip(q.iter_mut()).zip(qd.iter_mut()) {
            let link = mb.and_then(|mb| mb.link(self.link_ids[bi]).map(|l| (mb, l)));
            (*q, *qd) = link.map_or((f64::NAN, f64::NAN), |(mb, l)| {
                (l.joint().coords()[3] as f64, mb.joint_velocity(l)[0] as f64)
            });
        }
    }

    /// The PD law of [`Dynamics::ImplicitPd`] for the coming step. The same implicit PD law (the torque
    /// `kp·(q* − q⁺) − kd·q̇⁺` at the end of the step) is simulated two ways: an actuator whose torque at the
    /// step's start is within [`IMPLICIT_PD_SHARE`] of its effort limit as a joint spring of stiffness kp
    /// towards its target and a joint damper of kd (rapier's, `dt·kd + dt²·kp` on the mass matrix's diagonal:
    /// no constraint row, solved exactly with the rest of the dynamics), one nearer or past its limit as
    /// rapier's motor constraint row, whose impulse the solver bounds by the limit (one solve and one
    /// Gauss-Seidel row each).
    fn set_implicit_pd(&mut self) {
        let template = self.template.clone();
        let Some(mb) = self.world.multibody_joints.get_multibody_mut(self.multibody) else { return };
        for (dof, &bi) in template.dof_body.iter().enumerate() {
            let Some(link) = mb.link_mut(self.link_ids[bi]) else { continue };
            let (kp, kd, target) = (self.kp[dof] as f32, self.kd[dof] as f32, self.q_target_rad[dof] as f32);
            let row = self.near_limit[dof];
            let data = &mut link.joint.data;
            if row {
                data.set_motor_position(JointAxis::AngX, target, kp, kd);
            } else {
                data.motor_axes.remove(JointAxesMask::ANG_X);
            }
            link.joint.set_spring(ANGULAR_X, if row { 0.0 } else { kp }, target);
            // rapier's own joint damping (0.1 N·m·s/rad on every revolute joint) stays, as under the rows.
            let a = link.assembly_id();
            mb.damping_mut()[a] = self.joint_damping[dof] + if row { 0.0 } else { kd };
        }
    }

    /// Under [`Dynamics::ImplicitPd`], a collider of a link other than the feet whose bounding sphere is more
    /// than [`DORMANT_MARGIN_M`] above the highest ground is disabled for the step: it cannot reach the ground
    /// within one step, so rapier need not update its bounding box nor compute its contact with the ground
    /// (the robot's own links do not collide). The feet are never disabled.
    fn wake_near_colliders(&mut self) {
        for ((ch, _), (centre, radius)) in self.other_colliders.iter().zip(&self.other_spheres) {
            let Some(collider) = self.world.colliders.get(*ch) else { continue };
            let Some(parent) = collider.parent() else { continue };
            let body = convert::to_iso(self.world.bodies[parent].position());
            let lowest = (body * nalgebra::Point3::from(*centre)).z - radius;
            let near = lowest < self.dormant_above_m;
            if collider.is_enabled() != near {
                if let Some(collider) = self.world.colliders.get_mut(*ch) {
                    collider.set_enabled(near);
                }
            }
        }
    }

    /// Under [`Dynamics::ImplicitPd`], how many actuator-steps so far were simulated as motor rows (the
    /// actuators near their effort limit); 0 under the other dynamics, where every actuator is a row.
    pub fn motor_row_steps(&self) -> u64 {
        self.motor_row_steps
    }

    /// Under [`Dynamics::ImplicitPd`], how many actuator-steps simulated as springs ended with a torque past
    /// the effort limit (a spring has no bound; the margin [`IMPLICIT_PD_SHARE`] keeps this rare).
    pub fn spring_steps_past_limit(&self) -> u64 {
        self.spring_steps_past_limit
    }

    /// Number of physics steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The robot's joint-space mass matrix at its current pose (armature on the diagonal) as `dynamics`
    /// computes it, in rapier's order of the degrees of freedom (the floating base's 6 first); the world keeps
    /// its own setting. The bodies' mass properties in the world frame are those of the last step, so call it
    /// after one.
    pub fn mass_matrix(&mut self, dynamics: Dynamics) -> Option<nalgebra::DMatrix<f32>> {
        let mb = self.world.multibody_joints.get_multibody_mut(self.multibody)?;
        let own = mb.dynamics();
        mb.set_dynamics(rapier_dynamics(dynamics));
        let matrix = mb.mass_matrix(&self.world.bodies);
        mb.set_dynamics(own);
        Some(matrix)
    }

    /// Solves `M·x = b` for every column of `b` with the mass matrix of [`Self::mass_matrix`] as `dynamics`
    /// factorises it (a dense LU, or along the kinematic tree under `implicit_pd`); also says whether it was
    /// the tree factorisation. `None` without a multibody or if `b` has not one row per degree of freedom.
    pub fn mass_matrix_solve(
        &mut self,
        dynamics: Dynamics,
        b: &nalgebra::DMatrix<f32>,
    ) -> Option<(nalgebra::DMatrix<f32>, bool)> {
        let mb = self.world.multibody_joints.get_multibody_mut(self.multibody)?;
        let own = mb.dynamics();
        mb.set_dynamics(rapier_dynamics(dynamics));
        let dofs = mb.mass_matrix(&self.world.bodies).nrows();
        let solved = (b.nrows() == dofs).then(|| {
            let mut x = b.clone();
            mb.solve_augmented_mass_mut(&mut x);
            (x, mb.tree_factorized())
        });
        mb.set_dynamics(own);
        solved
    }

    /// How many substeps so far had the energy of their explicit Coriolis, centripetal and gyroscopic forces
    /// bounded (the `crb_explicit` and `fast` dynamics; third_party/README.md): 0 in ordinary motion.
    pub fn explicit_bias_caps(&self) -> u64 {
        self.mb().map_or(0, |mb| mb.explicit_bias_caps())
    }

    fn mb(&self) -> Option<&Multibody> {
        self.world.multibody_joints.get_multibody(self.multibody)
    }

    /// Joint angles (rad, policy order).
    pub fn q(&self) -> Vec<f64> {
        let Some(mb) = self.mb() else { return vec![f64::NAN; self.template.dof_body.len()] };
        self.template
            .dof_body
            .iter()
            .map(|&bi| mb.link(self.link_ids[bi]).map_or(f64::NAN, |l| l.joint().coords()[3] as f64))
            .collect()
    }

    /// Joint velocities (rad/s, policy order).
    pub fn qd(&self) -> Vec<f64> {
        let Some(mb) = self.mb() else { return vec![f64::NAN; self.template.dof_body.len()] };
        self.template
            .dof_body
            .iter()
            .map(|&bi| mb.link(self.link_ids[bi]).map_or(f64::NAN, |l| mb.joint_velocity(l)[0] as f64))
            .collect()
    }

    /// PD torques applied during the last step (N·m, policy order, clamped to the effort limits; under
    /// [`Dynamics::ImplicitPd`] a spring's is the torque it applied, which its margin keeps within them, see
    /// [`Self::spring_steps_past_limit`]).
    pub fn torques_nm(&self) -> &[f64] {
        &self.torque_nm
    }

    /// Current PD gains (after randomization).
    pub fn gains(&self) -> (&[f64], &[f64]) {
        (&self.kp, &self.kd)
    }

    /// Root pose in the world.
    pub fn root_pose(&self) -> Isometry3<f64> {
        convert::to_iso(self.world.bodies[self.body_handles[0]].position())
    }

    /// Root linear and angular velocity in the world frame.
    pub fn root_velocity_world(&self) -> (Vector3<f64>, Vector3<f64>) {
        let rb = &self.world.bodies[self.body_handles[0]];
        (convert::to_vec(&rb.linvel()), convert::to_vec(&rb.angvel()))
    }

    /// World pose of every model link (indexed like `robot.model.links`).
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        self.template
            .link_body
            .iter()
            .map(|(b, in_body)| convert::to_iso(self.world.bodies[self.body_handles[*b]].position()) * in_body)
            .collect()
    }

    /// World linear velocity of the origin of model link `link` (m/s).
    pub fn link_velocity(&self, link: usize) -> Vector3<f64> {
        let (b, in_body) = self.template.link_body[link];
        let rb = &self.world.bodies[self.body_handles[b]];
        let p = convert::to_iso(rb.position()) * nalgebra::Point3::from(in_body.translation.vector);
        convert::to_vec(&rb.velocity_at_point(convert::vec3(&p.coords)))
    }

    /// Ground contact of the left and right foot.
    pub fn foot_contacts(&self) -> [FootContact; 2] {
        let dt = PHYSICS_DT_S;
        self.foot_colliders.each_ref().map(|colliders| {
            let mut c = FootContact::default();
            for ch in colliders {
                if let Some(pair) = self.world.narrow_phase.contact_pair(self.ground, *ch) {
                    if touching(pair) {
                        c.in_contact = true;
                    }
                    c.force_n += pair.total_impulse_magnitude() as f64 / dt;
                }
            }
            c
        })
    }

    /// True when any link other than the feet touches the ground.
    pub fn non_foot_ground_contact(&self) -> bool {
        self.non_foot_link_on_ground().is_some()
    }

    /// The first link other than the feet that touches the ground (index into `robot.model.links` of the
    /// body's link), if any.
    pub fn non_foot_link_on_ground(&self) -> Option<usize> {
        self.other_colliders.iter().find_map(|(ch, link)| {
            self.world.narrow_phase.contact_pair(self.ground, *ch).is_some_and(touching).then_some(*link)
        })
    }

    /// True when every coordinate of the state is finite and within sane bounds.
    pub fn is_finite(&self) -> bool {
        !self.diverged && self.state_is_finite(&self.q(), &self.qd())
    }

    /// [`Self::is_finite`] without the divergence flag, given the joint angles and velocities.
    fn state_is_finite(&self, q: &[f64], qd: &[f64]) -> bool {
        let p = self.root_pose();
        let (v, w) = self.root_velocity_world();
        p.translation.vector.iter().all(|x| x.is_finite() && x.abs() < 1e4)
            && p.rotation.coords.iter().all(|x| x.is_finite())
            && v.iter().chain(w.iter()).all(|x| x.is_finite() && x.abs() < 1e3)
            && q.iter().chain(qd).all(|x| x.is_finite() && x.abs() < 1e4)
    }
}

/// True when a contact pair has a point closer than [`TOUCH_DISTANCE_M`].
fn touching(pair: &ContactPair) -> bool {
    pair.has_any_active_contact()
        && pair.find_deepest_contact().is_some_and(|(_, c)| (c.dist as f64) < TOUCH_DISTANCE_M)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ictrl_robots::{DataDir, Robot};

    /// Under `implicit_pd` the links other than the feet sleep out of collision detection while far above the
    /// ground. Robots falling over (targets thrown across the joints' ranges, every robot, a few seeds): after
    /// every step, each such collider whose bounding box comes within 5 cm of the ground is awake, links do
    /// touch the ground (the fall is seen), and colliders did sleep.
    #[test]
    fn colliders_far_from_the_ground_sleep_and_wake_before_they_reach_it() {
        use rand::SeedableRng;
        let data = DataDir::resolve(None).expect("data directory");
        for name in ictrl_robots::robot_names() {
            let template = implicit_pd_template(&data, name);
            let robot = &template.robot;
            let (mut asleep, mut touched) = (0, 0);
            for seed in 0..3 {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                let mut root = robot.standing_root();
                root.translation.z += 0.002;
                let mut world =
                    RobotWorld::new(template.clone(), &RobotState::at_rest(root, robot.default_q_rad.clone()), &WorldParams::default())
                        .expect("world");
                for step in 0..240 {
                    if step % 20 == 0 {
                        world.set_targets(&random_targets(robot, &mut rng));
                    }
                    world.step();
                    for (ch, _) in &world.other_colliders {
                        let collider = &world.world.colliders[*ch];
                        let low = collider.compute_aabb().mins.z as f64;
                        assert!(collider.is_enabled() || low > 0.05, "{name} seed {seed} step {step}: asleep {low:.3} m up");
                        asleep += usize::from(!collider.is_enabled());
                    }
                    touched += usize::from(world.non_foot_ground_contact());
                }
            }
            assert!(asleep > 0, "{name}: no collider slept");
            assert!(touched > 0, "{name}: no link but the feet ever touched the ground");
        }
    }

    /// A robot's template under `implicit_pd`, the setting of the collision-detection shortcuts tested here.
    fn implicit_pd_template(data: &DataDir, name: &str) -> Arc<RobotTemplate> {
        let mut robot = Robot::load(data, name).expect(name);
        robot.config.dynamics = Dynamics::ImplicitPd;
        Arc::new(RobotTemplate::new(Arc::new(robot)).expect(name))
    }

    /// The deepest penetration (m, positive inside) of any ground contact point of `world` now.
    fn deepest_ground_penetration(world: &RobotWorld) -> f64 {
        world
            .world
            .narrow_phase
            .contact_pairs_with(world.ground)
            .flat_map(|pair| pair.manifolds().iter().flat_map(|m| m.points.iter().map(|p| -p.dist as f64)))
            .fold(0.0, f64::max)
    }

    /// The robots' prediction distance (1.5 cm, `SolverSettings::prediction_distance_m`) against rapier's 2 cm.
    /// Standing, BRUCE's shins hang 2.0 cm above the ground: with 2 cm their speculative contacts (nine rows
    /// per shin every step) are in the solver, with 1.5 cm they are not, and the feet's are in both. Thrown
    /// about by random targets, the five robots' links hit the ground about as deep as with 2 cm: the steps with
    /// a point more than 1 cm inside the ground are within a quarter of 2 cm's (plus 5). 1 cm and 5 mm are
    /// measured too and fail that for some robots (the counts the docs quote: `--nocapture`).
    #[test]
    fn the_prediction_distance_drops_resting_gaps_and_still_catches_impacts() {
        use rand::SeedableRng;
        let data = DataDir::resolve(None).expect("data directory");
        let world_with = |template: &Arc<RobotTemplate>, prediction_m: f64, lift_m: f64| {
            let robot = &template.robot;
            assert_eq!(robot.config.prediction_distance_m, 0.015, "the robots' default");
            let solver = SolverSettings { prediction_distance_m: prediction_m, ..robot.config.solver() };
            let mut root = robot.standing_root();
            root.translation.z += lift_m;
            let state = RobotState::at_rest(root, robot.default_q_rad.clone());
            let world = RobotWorld::new(template.clone(), &state, &WorldParams { solver: Some(solver), ..WorldParams::default() })
                .expect("world");
            assert_eq!(world.world.integration_parameters.prediction_distance(), prediction_m as f32);
            world
        };
        let bruce = implicit_pd_template(&data, "bruce");
        for (prediction_m, shins_in_solver) in [(0.015, false), (0.02, true)] {
            let mut world = world_with(&bruce, prediction_m, 0.002);
            for _ in 0..120 {
                world.step();
            }
            assert!(world.foot_contacts().iter().all(|c| c.in_contact), "BRUCE stands on both feet");
            let in_solver: Vec<&str> = world
                .other_colliders
                .iter()
                .filter(|(ch, _)| {
                    let pair = world.world.narrow_phase.contact_pair(world.ground, *ch);
                    pair.is_some_and(|pair| pair.manifolds().iter().any(|m| !m.data.solver_contacts.is_empty()))
                })
                .map(|(_, link)| bruce.robot.model.links[*link].name.as_str())
                .collect();
            assert_eq!(!in_solver.is_empty(), shins_in_solver, "prediction {prediction_m} m: in the solver: {in_solver:?}");
        }
        let distances = [0.005, 0.01, 0.015, 0.02];
        let within = |steps: usize, of_2cm: usize| steps as f64 <= 1.25 * of_2cm as f64 + 5.0;
        let mut shorter_fail = [0usize; 2];
        for name in ictrl_robots::robot_names() {
            let template = implicit_pd_template(&data, name);
            let robot = &template.robot;
            let mut deep_steps = [0usize; 4];
            for (k, prediction_m) in distances.into_iter().enumerate() {
                for seed in 0..3 {
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                    let mut world = world_with(&template, prediction_m, 0.3);
                    for step in 0..240 {
                        if step % 20 == 0 {
                            world.set_targets(&random_targets(robot, &mut rng));
                        }
                        world.step();
                        deep_steps[k] += usize::from(deepest_ground_penetration(&world) > 0.01);
                    }
                }
            }
            eprintln!("{name}: steps with a point over 1 cm deep at 5 mm, 1 cm, 1.5 cm, 2 cm: {deep_steps:?}");
            assert!(within(deep_steps[2], deep_steps[3]), "{name}: {deep_steps:?} steps over 1 cm deep (5 mm, 1 cm, 1.5 cm, 2 cm)");
            for k in 0..2 {
                shorter_fail[k] += usize::from(!within(deep_steps[k], deep_steps[3]));
            }
        }
        // The bound tells distances apart: the shorter ones fail it.
        assert!(shorter_fail.iter().all(|&n| n > 0), "5 mm and 1 cm failed for {shorter_fail:?} robots");
    }

    /// PD targets drawn uniformly over each joint's range (they throw a robot about).
    fn random_targets(robot: &Robot, rng: &mut impl rand::Rng) -> Vec<f64> {
        robot.model.joints.iter().map(|j| rng.random_range(j.lower_rad..=j.upper_rad)).collect()
    }

    /// Under `implicit_pd` the broad phase bounds each hull by its local box carried with the link (see
    /// `RobotWorld::new`); that box must hold the hull's exact box however the link is turned, or rapier could
    /// miss a contact. The robots are thrown about by random targets.
    #[test]
    fn the_broad_phase_box_of_every_hull_holds_its_exact_box() {
        use rand::SeedableRng;
        let data = DataDir::resolve(None).expect("data directory");
        for name in ictrl_robots::robot_names() {
            let template = implicit_pd_template(&data, name);
            let robot = &template.robot;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let state = RobotState::at_rest(robot.standing_root(), robot.default_q_rad.clone());
            let mut world = RobotWorld::new(template.clone(), &state, &WorldParams::default()).expect("world");
            let mut looser = 0.0f32;
            for step in 0..120 {
                if step % 20 == 0 {
                    world.set_targets(&random_targets(robot, &mut rng));
                }
                world.step();
                let hulls = world.other_colliders.iter().map(|(ch, _)| ch).chain(world.foot_colliders.iter().flatten());
                for ch in hulls {
                    let collider = &world.world.colliders[*ch];
                    assert!(collider.local_aabb_bound(), "{name}: a hull without the bound");
                    let (bound, exact) = (collider.compute_collision_aabb(0.0), collider.compute_aabb());
                    let (below, above) = ((exact.mins - bound.mins).min_element(), (bound.maxs - exact.maxs).min_element());
                    assert!(below >= -1e-5 && above >= -1e-5, "{name} step {step}: bound {bound:?} does not hold {exact:?}");
                    looser = looser.max((bound.extents() - exact.extents()).max_element());
                }
            }
            // Turned links make the bound looser than the exact box (a sign that it is the carried box at all).
            assert!(looser > 1e-3, "{name}: the bounds were never looser than the exact boxes ({looser})");
            // An unbounded shape (the ground's half-space) has no local box to carry: it keeps its own.
            let ground = world.world.colliders.get_mut(world.ground).expect("ground collider");
            ground.set_local_aabb_bound(true);
            assert!(!ground.local_aabb_bound(), "{name}: the half-space took a local bound");
        }
    }

    /// rapier's patch skips forward kinematics at the start of a step when nothing it reads changed since
    /// the end of the last one. A state set between steps (here a teleport of the root and new joint angles
    /// and velocities) must still be seen: the simulation stays bit-identical to released rapier's code.
    #[test]
    fn a_state_set_between_steps_is_simulated_as_released_rapier_does() {
        let data = DataDir::resolve(None).expect("data directory");
        for name in ["bruce", "h1"] {
            let template = Arc::new(RobotTemplate::new(Arc::new(Robot::load(&data, name).expect(name))).expect(name));
            let robot = &template.robot;
            let mut root = robot.standing_root();
            root.translation.z += 0.1;
            let start = RobotState::at_rest(root, robot.default_q_rad.clone());
            let mut moved = start.clone();
            moved.root_pose_world.translation.vector += Vector3::new(0.3, -0.2, 0.05);
            moved.root_pose_world.rotation = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.4);
            moved.q_rad.iter_mut().enumerate().for_each(|(i, q)| *q += 0.02 * (i as f64).sin());
            moved.qd_rad_s.iter_mut().enumerate().for_each(|(i, v)| *v = 0.5 * (i as f64).cos());
            let run = |released: bool| {
                crate::physics::set_released_multibody(released);
                let mut world = RobotWorld::new(template.clone(), &start, &WorldParams::default()).expect("world");
                let mut trace = Vec::new();
                for k in 0..60 {
                    if k == 30 {
                        world.set_state(&moved).expect("state");
                    }
                    world.step();
                    trace.extend(world.q().iter().chain(&world.qd()).map(|x| x.to_bits()));
                    trace.extend(world.root_pose().translation.vector.iter().map(|x| x.to_bits()));
                }
                crate::physics::set_released_multibody(false);
                trace
            };
            let (released, patched) = (run(true), run(false));
            let first = released.iter().zip(&patched).position(|(a, b)| a != b);
            assert_eq!(first, None, "{name}: the simulations differ from value {first:?} on");
            // The root's x after step 30 against after step 29 (the last three values of a step are the root).
            let per_step = patched.len() / 60;
            let x = |step: usize| f64::from_bits(patched[per_step * (step + 1) - 3]);
            assert!(x(30) - x(29) > 0.25, "{name}: the teleport was not simulated ({} to {})", x(29), x(30));
        }
    }
}
