//! Real robots in real rapier physics: kinematics agree, PD holds them up, random targets never blow up.

use std::sync::Arc;

use ictrl_robots::{DataDir, MassSolver, Robot, SolverSettings, robot_names};
use ictrl_sim::physics::{RobotState, RobotTemplate, RobotWorld, WorldParams};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn templates() -> Vec<Arc<RobotTemplate>> {
    let data = DataDir::resolve(None).expect("data directory");
    robot_names()
        .into_iter()
        .map(|n| Arc::new(RobotTemplate::new(Arc::new(Robot::load(&data, n).expect(n))).expect(n)))
        .collect()
}

fn random_q(robot: &Robot, rng: &mut impl Rng) -> Vec<f64> {
    robot.model.joints.iter().map(|j| rng.random_range(j.lower_rad..=j.upper_rad)).collect()
}

#[test]
fn forward_kinematics_matches_rapier_link_poses() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for t in templates() {
        let robot = &t.robot;
        for _ in 0..5 {
            let q = random_q(robot, &mut rng);
            let root = Isometry3::from_parts(
                Translation3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 1.5),
                UnitQuaternion::from_euler_angles(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-3.0..3.0),
                ),
            );
            let world = RobotWorld::new(t.clone(), &RobotState::at_rest(root, q.clone()), &WorldParams::default())
                .expect("world");
            let fk = robot.model.forward_kinematics(&root, &q);
            for (i, (a, b)) in fk.iter().zip(world.link_poses()).enumerate() {
                let dp = (a.translation.vector - b.translation.vector).norm();
                let dr = a.rotation.angle_to(&b.rotation);
                assert!(dp < 1e-3 && dr < 1e-3, "{} link {}: {dp} m, {dr} rad", robot.name(), robot.model.links[i].name);
            }
            for (qa, qb) in q.iter().zip(world.q()) {
                assert!((qa - qb).abs() < 1e-5, "{}: joint angle read back {qb} for {qa}", robot.name());
            }
        }
    }
}

#[test]
fn every_robot_stands_for_ten_seconds() {
    for t in templates() {
        let report = ictrl_sim::stand(&t, 10.0).expect("stand");
        assert!(!report.fell, "{} fell: {report:?}", report.robot);
        assert!(report.max_abs_joint_err_rad < 0.2, "{report:?}");
    }
}

#[test]
fn random_targets_for_ten_thousand_steps_stay_finite() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for t in templates() {
        let mut world = ictrl_sim::standing_world(&t).expect("world");
        for step in 0..10_000 {
            if step % 30 == 0 {
                let q = random_q(&t.robot, &mut rng);
                world.set_targets(&q);
            }
            world.step();
            assert!(world.is_finite(), "{} not finite at step {step}", t.robot.name());
            assert!(world.torques_nm().iter().all(|x| x.is_finite()));
        }
    }
}

#[test]
fn feet_touch_the_ground_when_standing() {
    for t in templates() {
        let mut world = ictrl_sim::standing_world(&t).expect("world");
        for _ in 0..60 {
            world.step();
        }
        let contacts = world.foot_contacts();
        assert!(contacts.iter().all(|c| c.in_contact), "{}: {contacts:?}", t.robot.name());
        let weight = t.robot.model.total_mass_kg() * 9.81;
        let total: f64 = contacts.iter().map(|c| c.force_n).sum();
        assert!((total - weight).abs() < 0.3 * weight, "{}: feet carry {total} N of {weight} N", t.robot.name());
        assert!(!world.non_foot_ground_contact(), "{}", t.robot.name());
    }
}

#[test]
fn solver_settings_are_applied_and_checked() {
    let t = templates().into_iter().find(|t| t.robot.name() == "bruce").expect("bruce");
    let state = |t: &Arc<RobotTemplate>| {
        let mut root = t.robot.standing_root();
        root.translation.z += 0.002;
        RobotState::at_rest(root, t.robot.default_q_rad.clone())
    };
    let run = |solver: Option<SolverSettings>| {
        let params = WorldParams { solver, ..WorldParams::default() };
        let mut world = RobotWorld::new(t.clone(), &state(&t), &params).expect("world");
        let mut q = t.robot.default_q_rad.clone();
        q[3] += 0.4; // bend a knee, so that the robot moves
        world.set_targets(&q);
        for _ in 0..60 {
            world.step();
        }
        world.q()
    };
    let own = t.robot.config.solver();
    assert_eq!(run(None), run(Some(own)), "None means the robot's own settings");
    let other = SolverSettings { solver_iterations: 4, pgs_iterations: 1, ..own };
    assert_ne!(run(None), run(Some(other)), "other settings, other physics");
    let bad = WorldParams { solver: Some(SolverSettings { solver_iterations: 0, ..own }), ..WorldParams::default() };
    let err = RobotWorld::new(t.clone(), &state(&t), &bad).err().expect("0 substeps refused");
    assert!(err.to_string().contains("solver_iterations"), "{err}");
}

/// Our rapier patch assembles each link's share of the multibody mass matrix over its ancestors' columns
/// only, and skips the solve of joint-limit rows whose limit is not violated. The arithmetic of every
/// computed value is rapier's own, so a simulation must be bit-identical to one with released rapier's code:
/// random poses, velocities and PD targets on all five robots, in the air and landing on the ground, with
/// and without contacts, with joints inside their limits and past them (both kinds of limit row occur).
#[test]
fn the_patched_multibody_simulates_bit_identically_to_released_rapier() {
    use ictrl_sim::physics::set_released_multibody;
    let mut steps_past_a_limit = 0;
    let mut run = |t: &Arc<RobotTemplate>, released: bool, seed: u64| {
        let robot = &t.robot;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let q = random_q(robot, &mut rng);
        let root = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.3 + robot.config.scale),
            UnitQuaternion::from_euler_angles(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), 0.0),
        );
        let mut state = RobotState::at_rest(root, q);
        state.qd_rad_s.iter_mut().for_each(|v| *v = rng.random_range(-2.0..2.0));
        state.root_angvel_world = nalgebra::Vector3::new(0.5, -0.3, 0.2);
        set_released_multibody(released);
        assert_eq!(ictrl_sim::physics::released_multibody(), released);
        // Released rapier's factorisation: the tree one changes the rounding (tested below).
        let dense = SolverSettings { mass_solver: MassSolver::DenseLu, ..robot.config.solver() };
        let params = WorldParams { solver: Some(dense), ..WorldParams::default() };
        let mut world = RobotWorld::new(t.clone(), &state, &params).expect("world");
        let mut trace = Vec::new();
        for k in 0..120 {
            if k % 10 == 0 {
                world.set_targets(&random_q(robot, &mut rng));
            }
            world.step();
            let pose = world.root_pose();
            let joints = &robot.model.joints;
            if world.q().iter().zip(joints).any(|(q, j)| *q < j.lower_rad || *q > j.upper_rad) {
                steps_past_a_limit += 1;
            }
            trace.extend(world.q().iter().chain(&world.qd()).map(|x| x.to_bits()));
            trace.extend(pose.translation.vector.iter().chain(pose.rotation.coords.iter()).map(|x| x.to_bits()));
        }
        set_released_multibody(false);
        trace
    };
    for t in templates() {
        for seed in 0..2 {
            let released = run(&t, true, seed);
            let patched = run(&t, false, seed);
            assert_eq!(released.len(), patched.len());
            let first = released.iter().zip(&patched).position(|(a, b)| a != b);
            assert_eq!(first, None, "{}: the simulations differ from value {first:?} on", t.robot.name());
        }
    }
    assert!(steps_past_a_limit > 0, "no joint went past a limit: the active limit rows were not exercised");
}

/// A random pose in the air with random joint and root velocities (the mass matrix depends on the pose; the
/// first step assembles and factors it).
fn random_flying_state(robot: &Robot, rng: &mut impl Rng) -> RobotState {
    let q = random_q(robot, rng);
    let root = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.5 + robot.config.scale),
        UnitQuaternion::from_euler_angles(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-3.0..3.0)),
    );
    let mut state = RobotState::at_rest(root, q);
    state.qd_rad_s.iter_mut().for_each(|v| *v = rng.random_range(-2.0..2.0));
    state.root_angvel_world = nalgebra::Vector3::new(0.5, -0.3, 0.2);
    state
}

/// The tree factorisation (our rapier patch, `MassSolver::TreeLtdl`) solves `M·x = b` with the multibody's
/// mass matrix as well as a dense solve does: on random poses of all five robots, for random right-hand
/// sides and unit vectors (a motor row's), the backward error `‖M·x − b‖ / (‖M‖·‖x‖)` is at f32 rounding
/// and the solution is as close to the exact (f64) one as released rapier's dense f32 LU gets.
#[test]
fn the_tree_factorisation_solves_with_the_mass_matrix_of_every_robot() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for t in templates() {
        let robot = &t.robot;
        let tree = SolverSettings { mass_solver: MassSolver::TreeLtdl, ..robot.config.solver() };
        for _ in 0..4 {
            let state = random_flying_state(robot, &mut rng);
            let mut world =
                RobotWorld::new(t.clone(), &state, &WorldParams { solver: Some(tree), ..WorldParams::default() })
                    .expect("world");
            world.step();
            let mb = world.multibody().expect("multibody");
            assert_eq!(mb.mass_matrix_solver(), rapier3d::dynamics::MassMatrixSolver::TreeLtdl);
            let m = mb.augmented_mass().clone();
            let n = m.nrows();
            assert_eq!(n, 6 + robot.model.joints.len());
            let asym = (&m - m.transpose()).amax() / m.amax();
            assert!(asym < 1e-6, "{}: M is not symmetric ({asym})", robot.name());
            let m64 = m.map(|x| x as f64);
            let lu64 = m64.clone().lu();
            let lu32 = m.clone().lu();
            for k in 0..n + 4 {
                let b: nalgebra::DVector<f32> = if k < n {
                    nalgebra::DVector::from_fn(n, |i, _| if i == k { 1.0 } else { 0.0 })
                } else {
                    nalgebra::DVector::from_fn(n, |_, _| rng.random_range(-1.0f32..1.0))
                };
                let mut x = b.clone();
                mb.solve_augmented_mass(&mut x);
                let backward = (&m * &x - &b).norm() / (m.norm() * x.norm());
                assert!(backward < 1e-6, "{} rhs {k}: backward error {backward}", robot.name());
                let exact = lu64.solve(&b.map(|v| v as f64)).expect("M is invertible");
                let err = |y: &nalgebra::DVector<f32>| (y.map(|v| v as f64) - &exact).norm() / exact.norm();
                let dense = lu32.solve(&b).expect("dense LU");
                assert!(
                    err(&x) <= 10.0 * err(&dense) + 1e-5,
                    "{} rhs {k}: tree error {} against the dense LU's {}",
                    robot.name(),
                    err(&x),
                    err(&dense)
                );
            }
        }
    }
}

/// The two factorisations give the same physics up to rounding: over a quarter of a second (30 steps), a
/// passive drop onto the ground and a PD swing of every joint towards random targets stay within 1 mrad and
/// 1 mm of each other on all five robots, and the setting reaches rapier.
#[test]
fn the_tree_factorisation_simulates_like_the_dense_lu_over_a_short_horizon() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for t in templates() {
        let robot = &t.robot;
        let state = random_flying_state(robot, &mut rng);
        let targets = random_q(robot, &mut rng);
        for pd_swing in [false, true] {
            let run = |mass_solver: MassSolver| {
                let solver = SolverSettings { mass_solver, ..robot.config.solver() };
                let mut world =
                    RobotWorld::new(t.clone(), &state, &WorldParams { solver: Some(solver), ..WorldParams::default() })
                        .expect("world");
                let expected = match mass_solver {
                    MassSolver::DenseLu => rapier3d::dynamics::MassMatrixSolver::DenseLu,
                    MassSolver::TreeLtdl => rapier3d::dynamics::MassMatrixSolver::TreeLtdl,
                };
                assert_eq!(world.multibody().expect("multibody").mass_matrix_solver(), expected);
                if pd_swing {
                    world.set_targets(&targets);
                }
                for _ in 0..30 {
                    world.step();
                }
                (world.q(), world.root_pose())
            };
            let (q_lu, root_lu) = run(MassSolver::DenseLu);
            let (q_tree, root_tree) = run(MassSolver::TreeLtdl);
            let dq = q_lu.iter().zip(&q_tree).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let dp = (root_lu.translation.vector - root_tree.translation.vector).norm();
            assert!(dq < 1e-3 && dp < 1e-3, "{} (PD swing {pd_swing}): joints {dq} rad, root {dp} m apart", robot.name());
        }
    }
}

/// Files written before the mass solver was recorded read as the dense LU they were trained with; a new
/// robot default is the tree factorisation, and is recorded.
#[test]
fn solver_settings_without_a_mass_solver_read_as_the_dense_lu() {
    let old: SolverSettings = serde_json::from_str(r#"{"solver_iterations": 1, "pgs_iterations": 4}"#).expect("old file");
    assert_eq!(old.mass_solver, MassSolver::DenseLu);
    assert_eq!(serde_json::to_string(&old).expect("json"), r#"{"solver_iterations":1,"pgs_iterations":4}"#);
    let t = templates().into_iter().next().expect("a robot");
    let new = t.robot.config.solver();
    assert_eq!(new.mass_solver, MassSolver::TreeLtdl);
    let text = serde_json::to_string(&new).expect("json");
    assert!(text.contains(r#""mass_solver":"tree_ltdl""#), "{text}");
    assert_eq!(serde_json::from_str::<SolverSettings>(&text).expect("round trip"), new);
    let bad = serde_json::from_str::<SolverSettings>(r#"{"solver_iterations":1,"pgs_iterations":4,"mass_solver":"qr"}"#);
    assert!(bad.unwrap_err().to_string().contains("unknown variant"), "an unknown solver is refused by name");
}
