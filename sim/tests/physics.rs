//! Real robots in real rapier physics: kinematics agree, PD holds them up, random targets never blow up.

use std::sync::Arc;

use ictrl_robots::{DataDir, Dynamics, Robot, SolverSettings, robot_names};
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

/// The five robots simulated with `dynamics` by default.
fn templates_with(dynamics: Dynamics) -> Vec<Arc<RobotTemplate>> {
    let data = DataDir::resolve(None).expect("data directory");
    robot_names()
        .into_iter()
        .map(|n| {
            let mut robot = Robot::load(&data, n).expect(n);
            robot.config.dynamics = dynamics;
            Arc::new(RobotTemplate::new(Arc::new(robot)).expect(n))
        })
        .collect()
}

/// `world`'s physics with its robot's solver settings but `dynamics`.
fn params_with(t: &RobotTemplate, dynamics: Dynamics) -> WorldParams {
    WorldParams { solver: Some(SolverSettings { dynamics, ..t.robot.config.solver() }), ..WorldParams::default() }
}

/// A random state in the air: joints anywhere in their limits, moving, the root tilted and turning.
fn random_state(robot: &Robot, rng: &mut impl Rng) -> RobotState {
    let q = random_q(robot, rng);
    let root = Isometry3::from_parts(
        Translation3::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), 0.3 + robot.config.scale),
        UnitQuaternion::from_euler_angles(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-3.0..3.0),
        ),
    );
    let mut state = RobotState::at_rest(root, q);
    state.qd_rad_s.iter_mut().for_each(|v| *v = rng.random_range(-2.0..2.0));
    state.root_angvel_world = nalgebra::Vector3::new(0.5, -0.3, 0.2);
    state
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
    for dynamics in [Dynamics::Rapier, Dynamics::Fast, Dynamics::ImplicitPd] {
        for t in templates_with(dynamics) {
            let report = ictrl_sim::stand(&t, 10.0).expect("stand");
            assert!(!report.fell, "{} fell under {dynamics}: {report:?}", report.robot);
            assert!(report.max_abs_joint_err_rad < 0.2, "{dynamics}: {report:?}");
        }
    }
}

/// The composite-rigid-body algorithm computes the same joint-space mass matrix as rapier's sum of every
/// link's `Jᵀ·M·J`, up to single-precision rounding (rapier's `Real` is `f32`, so the entries agree to
/// ~1e-6 of the matrix's scale, not to 1e-9): random poses of all five robots, anywhere on the floor plane,
/// turned any way.
#[test]
fn the_composite_rigid_body_mass_matrix_equals_the_sum_over_links() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut worst: f32 = 0.0;
    for t in templates() {
        for _ in 0..10 {
            let mut world = RobotWorld::new(t.clone(), &random_state(&t.robot, &mut rng), &WorldParams::default())
                .expect("world");
            world.step();
            let summed = world.mass_matrix(Dynamics::Rapier).expect("mass matrix");
            let crb = world.mass_matrix(Dynamics::Crb).expect("mass matrix");
            assert!(summed.nrows() >= 6 + t.robot.dof() && summed.is_square(), "{}", t.robot.name());
            assert_eq!(crb.shape(), summed.shape(), "{}", t.robot.name());
            let scale = summed.amax();
            let error = (&crb - &summed).amax() / scale;
            worst = worst.max(error);
            assert!(error < 2e-6, "{}: largest difference {error:.2e} of the largest entry", t.robot.name());
            let asymmetry = (&crb - crb.transpose()).amax();
            assert_eq!(asymmetry, 0.0, "{}: the composite-rigid-body matrix is not symmetric", t.robot.name());
            assert!(crb.clone().cholesky().is_some(), "{}: not positive definite", t.robot.name());
        }
    }
    eprintln!("largest difference over all poses: {worst:.2e} of the largest entry");
}

/// Under `implicit_pd` the mass matrix is factorised along the kinematic tree (`M = Lᵀ·D·L`, no fill-in off
/// the chains to the root) instead of by rapier's dense LU: its solutions must be as accurate as the LU's, in
/// the same single precision, against a double-precision solve of the same matrix. Random poses of all five
/// robots, right-hand sides with every degree of freedom non-zero and like a contact's (non-zero on one
/// link's chain only). The LU's own error is ~1e-6 of the solution here; the test allows the tree's twice it,
/// plus 1e-6.
#[test]
fn the_tree_factorisation_solves_the_mass_matrix_as_accurately_as_the_lu() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let (mut worst_tree, mut worst_lu): (f64, f64) = (0.0, 0.0);
    for t in templates() {
        let name = t.robot.name();
        for pose in 0..8 {
            let mut world = RobotWorld::new(t.clone(), &random_state(&t.robot, &mut rng), &WorldParams::default())
                .expect("world");
            world.step();
            let m = world.mass_matrix(Dynamics::ImplicitPd).expect("mass matrix");
            let n = m.nrows();
            let mut b = nalgebra::DMatrix::<f32>::from_fn(n, 4, |_, _| rng.random_range(-1.0..1.0));
            // A contact's column: zero but for the root's 6 and the last joint's chain (the rows above it).
            let last = rng.random_range(6..n);
            for r in 6..n {
                if r > last {
                    b[(r, 3)] = 0.0;
                }
            }
            let (tree, tree_used) = world.mass_matrix_solve(Dynamics::ImplicitPd, &b).expect("solve");
            let (lu, lu_tree) = world.mass_matrix_solve(Dynamics::Fast, &b).expect("solve");
            assert!(tree_used, "{name}: implicit_pd did not factorise along the tree");
            assert!(!lu_tree, "{name}: fast factorised along the tree");
            let exact = m.cast::<f64>().lu().solve(&b.cast::<f64>()).expect("invertible");
            let error = |x: &nalgebra::DMatrix<f32>| (x.clone().cast::<f64>() - &exact).amax() / exact.amax();
            let (e_tree, e_lu) = (error(&tree), error(&lu));
            worst_tree = worst_tree.max(e_tree);
            worst_lu = worst_lu.max(e_lu);
            assert!(
                e_tree <= 2.0 * e_lu + 1e-6,
                "{name}, pose {pose}: the tree's solution is {e_tree:.2e} off, the LU's {e_lu:.2e}"
            );
        }
    }
    eprintln!("largest error of a solution: tree {worst_tree:.2e}, LU {worst_lu:.2e} (of the largest entry)");
}

/// The dynamics settings against each other and against a finer simulation, in the regime a policy drives:
/// the standing pose on the ground, and the same dropped from 0.2 m, joints moving at up to 1 rad/s towards
/// PD targets within 0.3 rad of it, 60 steps (0.5 s), joint angles and root position compared after each.
///
/// - `crb` against `rapier`, and `fast` against `crb_explicit`, compute the same quantities another way: they
///   stay within rounding (amplified a little by the contacts).
/// - `crb_explicit` against `crb` changes the integrator (Coriolis and gyroscopic forces explicit instead of
///   semi-implicit). Neither is exact at the robots' 1/120 s step, so each is compared with `crb` at 8 substeps
///   per step (whose two integrators agree within ~1e-2 rad): the explicit one's error must be the
///   semi-implicit one's within 5 % on average over the runs, and within 30 % in each. (Measured when this
///   was written: the ratio 0.75–1.21 per run, mean 1.00; both errors 0.02–0.45 rad, while the two
///   integrators part by at most 0.12 rad.)
///
/// In violent motion (an arm at 70 rad/s swinging to a random target) the two integrators part by radians
/// within 30 steps, as any two do there; `random_targets_for_ten_thousand_steps_stay_finite` checks that such
/// motion stays finite.
#[test]
fn the_dynamics_settings_agree_and_the_explicit_integrator_is_as_accurate() {
    type Trace = Vec<(Vec<f64>, nalgebra::Vector3<f64>)>;
    let steps = 60;
    let run = |t: &Arc<RobotTemplate>, dynamics: Dynamics, substeps: usize, seed: u64, drop_m: f64| -> Trace {
        let robot = &t.robot;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut root = robot.standing_root();
        root.translation.z += 0.002 + drop_m;
        let mut state = RobotState::at_rest(root, robot.default_q_rad.clone());
        state.qd_rad_s.iter_mut().for_each(|v| *v = rng.random_range(-1.0..1.0));
        let targets: Vec<f64> = robot.default_q_rad.iter().map(|q| q + rng.random_range(-0.3..0.3)).collect();
        let solver = SolverSettings { dynamics, solver_iterations: substeps, ..t.robot.config.solver() };
        let params = WorldParams { solver: Some(solver), ..WorldParams::default() };
        let mut world = RobotWorld::new(t.clone(), &state, &params).expect("world");
        world.set_targets(&targets);
        (0..steps)
            .map(|_| {
                world.step();
                (world.q(), world.root_pose().translation.vector)
            })
            .collect()
    };
    // The largest joint and root differences of two traces.
    let apart = |a: &Trace, b: &Trace| {
        a.iter().zip(b).fold((0.0f64, 0.0f64), |(dq, dp), ((qa, pa), (qb, pb))| {
            (qa.iter().zip(qb).fold(dq, |m, (x, y)| m.max((x - y).abs())), dp.max((pa - pb).norm()))
        })
    };
    let mut link_solves_used = false;
    let (mut ratio_sums, mut cases) = ([0.0f64; 2], 0);
    // What the docs quote, over all runs: the largest joint differences of the rounding-level pairs and of the
    // two integrators, the range of the joint error ratio and of the semi-implicit joint error.
    let (mut rounding_q, mut integrators_q): (f64, f64) = (0.0, 0.0);
    let (mut ratio_range, mut semi_range) = ((f64::INFINITY, 0.0f64), (f64::INFINITY, 0.0f64));
    let widen = |range: &mut (f64, f64), x: f64| *range = (range.0.min(x), range.1.max(x));
    for t in templates() {
        let name = t.robot.name();
        for seed in 0..2 {
            for drop_m in [0.0, 0.2] {
                let case = format!("{name}, seed {seed}, drop {drop_m} m");
                let [rapier, crb, explicit, fast] =
                    [Dynamics::Rapier, Dynamics::Crb, Dynamics::CrbExplicit, Dynamics::Fast].map(|d| run(&t, d, 1, seed, drop_m));
                for (what, (dq, dp)) in [("crb vs rapier", apart(&crb, &rapier)), ("fast vs crb_explicit", apart(&fast, &explicit))] {
                    assert!(dq < 1e-2 && dp < 1e-3, "{case}, {what}: {dq:.2e} rad, {dp:.2e} m apart");
                    rounding_q = rounding_q.max(dq);
                }
                integrators_q = integrators_q.max(apart(&explicit, &crb).0);
                link_solves_used |= apart(&fast, &explicit).0 > 0.0;
                let reference = run(&t, Dynamics::Crb, 8, seed, drop_m);
                let (semi_q, semi_p) = apart(&crb, &reference);
                let (explicit_q, explicit_p) = apart(&explicit, &reference);
                let ratios = [explicit_q / semi_q, explicit_p / semi_p];
                ratio_sums.iter_mut().zip(ratios).for_each(|(sum, r)| *sum += r);
                cases += 1;
                widen(&mut ratio_range, ratios[0]);
                widen(&mut semi_range, semi_q);
                assert!(
                    ratios.iter().all(|r| *r < 1.3),
                    "{case}: against 8 substeps, explicit {explicit_q:.2e} rad / {explicit_p:.2e} m, semi-implicit \
                     {semi_q:.2e} rad / {semi_p:.2e} m"
                );
            }
        }
    }
    let means = ratio_sums.map(|sum| sum / cases as f64);
    eprintln!("explicit / semi-implicit error against 8 substeps, mean over {cases} runs: joints {:.3}, root {:.3}", means[0], means[1]);
    eprintln!(
        "joint error ratio per run {:.2}-{:.2}; semi-implicit joint error {:.2}-{:.2} rad; the two integrators at most \
         {integrators_q:.2} rad apart; rounding-level settings at most {rounding_q:.1e} rad from the one before",
        ratio_range.0, ratio_range.1, semi_range.0, semi_range.1
    );
    assert!(means.iter().all(|m| *m < 1.05), "the explicit integrator is less accurate on average: {means:?}");
    // The feet's contact rows went through the per-link solves (which differ from per-row solves by rounding).
    assert!(link_solves_used, "fast and crb_explicit simulated bit-identically: no link solve was used");
}

#[test]
fn random_targets_for_ten_thousand_steps_stay_finite() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let all = [Dynamics::Rapier, Dynamics::Fast, Dynamics::ImplicitPd].map(templates_with);
    for t in all.into_iter().flatten() {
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

/// Joints driven to random targets across their whole range every 0.25 s (links at hundreds of rad/s) with
/// the Coriolis, centripetal and gyroscopic forces explicit. Before their energy was bounded per substep
/// (third_party/README.md), H1 with seed 1 diverged within 180 steps in both explicit settings and G1 within
/// 900 steps with seeds 2 (`crb_explicit`) and 3 (`fast`). The bound must leave ordinary motion alone: it
/// acts in no substep of standing for 10 s, and in under 5 % of 10 s of swinging every joint ±0.5 rad at
/// 1 Hz around the stance (measured when written: 0 standing; 0–28 of 1,200 swinging, ATLAS the most).
/// `implicit_pd`, explicit in the same way, is held to the same.
#[test]
fn violent_motion_stays_finite_with_explicit_bias_forces() {
    let data = DataDir::resolve(None).expect("data directory");
    for name in robot_names() {
        let mut robot = Robot::load(&data, name).expect(name);
        robot.config.dynamics = Dynamics::Fast;
        let t = Arc::new(RobotTemplate::new(Arc::new(robot)).expect(name));
        let mut standing = ictrl_sim::standing_world(&t).expect("world");
        let mut swinging = ictrl_sim::standing_world(&t).expect("world");
        for step in 0..1200 {
            standing.step();
            let phase = step as f64 / 120.0 * std::f64::consts::TAU;
            let targets: Vec<f64> =
                t.robot.default_q_rad.iter().enumerate().map(|(i, q)| q + 0.5 * (phase + i as f64).sin()).collect();
            swinging.set_targets(&targets);
            swinging.step();
        }
        let (stand, swing) = (standing.explicit_bias_caps(), swinging.explicit_bias_caps());
        eprintln!("{name}: bias bounded in {stand} substeps of 1,200 standing, {swing} swinging");
        assert_eq!(stand, 0, "{name}: the bound acted while standing");
        assert!(swing < 60, "{name}: the bound acted in {swing} of 1,200 substeps of ordinary motion");
    }
    for name in ["h1", "g1"] {
        for dynamics in [Dynamics::CrbExplicit, Dynamics::Fast, Dynamics::ImplicitPd] {
            let mut robot = Robot::load(&data, name).expect(name);
            robot.config.dynamics = dynamics;
            let t = Arc::new(RobotTemplate::new(Arc::new(robot)).expect(name));
            for seed in 0..4 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut world = ictrl_sim::standing_world(&t).expect("world");
                for step in 0..1000 {
                    if step % 30 == 0 {
                        world.set_targets(&random_q(&t.robot, &mut rng));
                    }
                    world.step();
                    assert!(world.is_finite(), "{name} {dynamics:?} seed {seed}: not finite at step {step}");
                }
                assert!(world.explicit_bias_caps() > 0, "{name} {dynamics:?} seed {seed}: the bound never acted");
            }
        }
    }
}

/// `implicit_pd` simulates the PD law of the motor rows (`fast`) as implicit joint springs and dampers for
/// the actuators clear of their effort limit: the same equations, solved exactly instead of by Gauss-Seidel.
///
/// - In the air with targets 0.02 rad away or nearer (no actuator near its limit, no contact), all springs: the same
///   motion as the rows solved to convergence (64 iterations), to rounding, on all five robots.
/// - Targets 0.5 rad away in the air (actuators at their limits for the first steps): the rows take the
///   saturated actuators, and a spring rarely ends a step past its actuator's limit (<2 % of spring steps).
/// - Both on the ground after a 2 mm drop, 60 steps: `implicit_pd` stays as close to the converged rows as
///   `fast` with its 4–8 iterations does, within 3× (measured when written: 0.6–1.4×).
#[test]
fn implicit_pd_solves_the_motor_rows_law_exactly() {
    let trace = |t: &Arc<RobotTemplate>, dynamics: Dynamics, pgs: Option<usize>, lift_m: f64, offset: f64| {
        let robot = &t.robot;
        let mut root = robot.standing_root();
        root.translation.z += lift_m;
        let state = RobotState::at_rest(root, robot.default_q_rad.clone());
        // `offset` from the stance, or less where the PD torque of that offset would pass a quarter of the limit.
        let targets: Vec<f64> = (0..robot.dof())
            .map(|i| {
                let (joint, kp) = (&robot.model.joints[i], robot.gains[i].kp);
                let step = if offset < 0.1 { offset.min(0.25 * joint.effort_nm / kp) } else { offset };
                (robot.default_q_rad[i] + step).min(joint.upper_rad)
            })
            .collect();
        let own = robot.config.solver();
        let solver = SolverSettings { dynamics, pgs_iterations: pgs.unwrap_or(own.pgs_iterations), ..own };
        let params = WorldParams { solver: Some(solver), ..WorldParams::default() };
        let mut world = RobotWorld::new(t.clone(), &state, &params).expect("world");
        world.set_targets(&targets);
        let q: Vec<Vec<f64>> = (0..60)
            .map(|_| {
                world.step();
                world.q()
            })
            .collect();
        (q, world.motor_row_steps(), world.spring_steps_past_limit())
    };
    let apart = |a: &[Vec<f64>], b: &[Vec<f64>]| {
        a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs())).fold(0.0, f64::max)
    };
    for t in templates() {
        let name = t.robot.name();
        let springs = trace(&t, Dynamics::ImplicitPd, None, 2.0, 0.02);
        let rows = trace(&t, Dynamics::Fast, Some(64), 2.0, 0.02);
        assert_eq!(springs.1, 0, "{name}: an actuator 0.02 rad from its target was simulated as a row");
        let d = apart(&springs.0, &rows.0);
        assert!(d < 2e-4, "{name}: springs and converged rows {d:.2e} rad apart");

        let (_, row_steps, past) = trace(&t, Dynamics::ImplicitPd, None, 2.0, 0.5);
        let spring_steps = 60 * t.robot.dof() as u64 - row_steps;
        assert!(row_steps > 0, "{name}: no actuator near its limit went to a row");
        assert!(past * 50 < spring_steps, "{name}: {past} of {spring_steps} spring steps ended past the limit");

        let converged = trace(&t, Dynamics::Fast, Some(64), 0.002, 0.3).0;
        let fast = apart(&trace(&t, Dynamics::Fast, None, 0.002, 0.3).0, &converged);
        let implicit = apart(&trace(&t, Dynamics::ImplicitPd, None, 0.002, 0.3).0, &converged);
        eprintln!(
            "{name}: in the air {d:.1e} rad; {past} of {spring_steps} spring steps past the limit; on the ground, from \
             the converged rows: fast {fast:.3} rad, implicit_pd {implicit:.3} rad"
        );
        assert!(implicit < 3.0 * fast, "{name}: on the ground implicit_pd {implicit:.3} rad, fast {fast:.3} rad from the converged rows");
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
    let other = SolverSettings { solver_iterations: 4, pgs_iterations: 1, dynamics: Default::default(), prediction_distance_m: 0.02 };
    assert_ne!(run(None), run(Some(other)), "other settings, other physics");
    assert_eq!(own.dynamics, Dynamics::ImplicitPd, "the robots' default dynamics");
    assert_ne!(run(None), run(Some(SolverSettings { dynamics: Dynamics::Rapier, ..own })), "other dynamics, other physics");
    let bad = WorldParams { solver: Some(SolverSettings { solver_iterations: 0, pgs_iterations: 4, dynamics: Default::default(), prediction_distance_m: 0.02 }), ..WorldParams::default() };
    let err = RobotWorld::new(t.clone(), &state(&t), &bad).err().expect("0 substeps refused");
    assert!(err.to_string().contains("solver_iterations"), "{err}");
}

/// Our rapier patch assembles each link's share of the multibody mass matrix over its ancestors' columns
/// only, skips the solve of joint-limit rows whose limit is not violated and, with one substep, builds no
/// such row at all. The arithmetic of every
/// computed value is rapier's own, so a simulation must be bit-identical to one with released rapier's code:
/// random poses, velocities and PD targets on all five robots, in the air and landing on the ground, with
/// and without contacts, with joints inside their limits and past them (both kinds of limit row occur).
#[test]
fn the_patched_multibody_simulates_bit_identically_to_released_rapier() {
    use ictrl_sim::physics::set_released_multibody;
    let mut steps_past_a_limit = 0;
    let mut run = |t: &Arc<RobotTemplate>, dynamics: Dynamics, released: bool, seed: u64| {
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
        let mut world = RobotWorld::new(t.clone(), &state, &params_with(t, dynamics)).expect("world");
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
    // Under rapier's dynamics, the code paths are released rapier's own; under `fast` they serve the rows
    // and Jacobians that remain.
    for dynamics in [Dynamics::Rapier, Dynamics::Fast, Dynamics::ImplicitPd] {
        for t in templates() {
            for seed in 0..2 {
                let released = run(&t, dynamics, true, seed);
                let patched = run(&t, dynamics, false, seed);
                assert_eq!(released.len(), patched.len());
                let first = released.iter().zip(&patched).position(|(a, b)| a != b);
                assert_eq!(first, None, "{} ({dynamics}): the simulations differ from value {first:?} on", t.robot.name());
            }
        }
    }
    assert!(steps_past_a_limit > 0, "no joint went past a limit: the active limit rows were not exercised");
}


