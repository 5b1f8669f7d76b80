//! Real robots in real rapier physics: kinematics agree, PD holds them up, random targets never blow up.

use std::sync::Arc;

use ictrl_robots::{DataDir, Robot, SolverSettings, robot_names};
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
    let other = SolverSettings { solver_iterations: 4, pgs_iterations: 1 };
    assert_ne!(run(None), run(Some(other)), "other settings, other physics");
    let bad = WorldParams { solver: Some(SolverSettings { solver_iterations: 0, pgs_iterations: 4 }), ..WorldParams::default() };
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
        let mut world = RobotWorld::new(t.clone(), &state, &WorldParams::default()).expect("world");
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
