//! The imitation environment on real robots: rewards, the bounded residual, randomization, determinism,
//! divergence.

use std::sync::Arc;

use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::rewards::{self, ExpTerm};
use ictrl_sim::env::{Delta, DoneReason, EnvConfig, ImitationEnv, Randomization, RewardConfig, Track};
use ictrl_sim::physics::RobotTemplate;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn template(name: &str) -> Arc<RobotTemplate> {
    let data = DataDir::resolve(None).expect("data directory");
    Arc::new(RobotTemplate::new(Arc::new(Robot::load(&data, name).expect(name))).expect(name))
}

fn standing_track(t: &RobotTemplate, frames: usize) -> Arc<Track> {
    Arc::new(Track::standing(&t.robot, frames, 1.0 / 60.0).expect("track"))
}

#[test]
fn reward_terms_match_hand_computed_values() {
    let c = RewardConfig::default();
    // torso_pos: D = |(0.3, 0.4, 0)| = 0.5 → 0.5·e^{-5}
    let d = rewards::torso_pos_distance(&[1.3, 2.4, 0.8], &[1.0, 2.0, 0.8]);
    assert!((d - 0.5).abs() < 1e-12);
    assert!((c.weight("torso_pos").expect("torso_pos").eval(d) - 0.5 * (-5.0f64).exp()).abs() < 1e-12);
    // torso_rot: 90° about z vs identity → π/2
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let d = rewards::torso_rot_distance(&[h, 0.0, 0.0, h], &[1.0, 0.0, 0.0, 0.0]);
    assert!((d - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    // the same rotation written with the opposite quaternion sign is distance 0
    assert!(rewards::torso_rot_distance(&[-h, 0.0, 0.0, -h], &[h, 0.0, 0.0, h]).abs() < 1e-7);
    // joint: D = |(3, 4)| = 5 → 1·e^{-25}
    let d = rewards::joint_distance(&[3.0, 4.0], &[0.0, 0.0]);
    assert!((c.weight("joint").expect("joint").eval(d) - (-25.0f64).exp()).abs() < 1e-20);
    // foot: both feet 0.1 m off in x → D = √0.02
    let d = rewards::foot_distance(&[[0.1, 0.0, 0.0], [0.1, 0.0, 0.0]], &[[0.0; 3], [0.0; 3]]);
    assert!((d - 0.02f64.sqrt()).abs() < 1e-12);
    // energy: τ = (2, 3), q̇ = (4, 1) → |(8, 3)| = √73, reward 1e-6·e^{-√73}
    let d = rewards::energy_distance(&[2.0, 3.0], &[4.0, 1.0]);
    assert!((d - 73f64.sqrt()).abs() < 1e-12);
    assert!((c.weight("energy").expect("energy").eval(d) - 1e-6 * (-(73f64.sqrt())).exp()).abs() < 1e-18);
    // smooth: q̇ from (0, 0) to (1, 0) in 0.5 s → q̈ = (2, 0), reward 0.3·e^{-0.2}
    let d = rewards::smooth_distance(&[1.0, 0.0], &[0.0, 0.0], 0.5);
    assert!((c.weight("smooth").expect("smooth").eval(d) - 0.3 * (-0.2f64).exp()).abs() < 1e-12);
    // contact and terminate penalties: −λ when the event happened
    assert_eq!(c.weight("contact").expect("contact").eval(1.0), -1.0);
    assert_eq!(c.weight("contact").expect("contact").eval(0.0), 0.0);
    assert_eq!(c.weight("terminate").expect("terminate").eval(1.0), -20.0);
    assert_eq!(c.weight("terminate").expect("terminate").eval(0.0), 0.0);
    assert_eq!(ExpTerm { weight: 2.0, lambda: 1.0 }.eval(0.0), 2.0);
}

#[test]
fn residual_stays_within_delta_under_random_actions_and_live_changes() {
    let t = template("g1");
    let mut env = ImitationEnv::new(t.clone(), EnvConfig::evaluation()).expect("env");
    let track = standing_track(&t, 400);
    env.reset(track, 0, 3).expect("reset");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let groups: Vec<_> = t.robot.model.joints.iter().map(|j| j.group).collect();
    let mut delta = Delta::default();
    for step in 0..300 {
        if step % 25 == 0 {
            delta = Delta {
                legs_deg: rng.random_range(0.0..60.0),
                torso_deg: rng.random_range(0.0..60.0),
                arms_deg: rng.random_range(0.0..60.0),
            };
            env.set_delta(&delta).expect("delta");
        }
        let u: Vec<f32> = (0..t.robot.dof()).map(|_| rng.random_range(-50.0..50.0)).collect();
        let out = env.step(&u).expect("step");
        for (a, g) in out.info.residual_rad.iter().zip(&groups) {
            assert!(a.abs() <= delta.of(*g).to_radians() + 1e-12, "step {step}: |{a}| > δ {}", delta.of(*g));
        }
        if out.done.is_some() {
            break;
        }
    }
}

#[test]
fn bad_delta_and_noise_are_rejected_with_a_message() {
    let t = template("bruce");
    let mut env = ImitationEnv::new(t, EnvConfig::evaluation()).expect("env");
    for bad in [-1.0, f64::NAN, 181.0, f64::NEG_INFINITY] {
        let err = env.set_delta(&Delta { legs_deg: bad, ..Delta::default() }).expect_err("bad delta");
        assert!(err.to_string().contains("legs"), "{err}");
    }
    env.set_delta(&Delta::UNBOUNDED).expect("infinity means unbounded");
    assert!(env.set_eval_noise_deg(f64::NAN).is_err());
    assert!(env.set_eval_noise_deg(-3.0).is_err());
}

#[test]
fn randomization_draws_stay_within_the_paper_ranges() {
    let r = Randomization::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2000 {
        let d = r.draw_dynamics(21, 20, &mut rng);
        assert!(d.gain_scales.iter().all(|&g| (0.75..=1.25).contains(&g)));
        assert!(d.mass_scales.iter().all(|&m| (0.7..=1.3).contains(&m)));
        assert!((0.5..=2.0).contains(&d.friction_scale));
        let (mut q, mut qd, mut w) = (vec![0.0; 21], vec![0.0; 21], [0.0; 3]);
        r.add_sensor_noise(&mut q, &mut qd, &mut w, &mut rng);
        assert!(q.iter().all(|x| x.abs() <= 0.1) && qd.iter().all(|x| x.abs() <= 1.0) && w.iter().all(|x| x.abs() <= 0.1));
    }
    let off = Randomization::OFF.draw_dynamics(21, 20, &mut rng);
    assert!(off.gain_scales.is_empty() && off.mass_scales.is_empty() && off.friction_scale == 1.0);
}

fn rollout(t: &Arc<RobotTemplate>, config: EnvConfig, seed: u64) -> Vec<(Vec<f32>, f64)> {
    let mut env = ImitationEnv::new(t.clone(), config).expect("env");
    env.reset(standing_track(t, 120), 0, seed).expect("reset");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    loop {
        let u: Vec<f32> = (0..t.robot.dof()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s = env.step(&u).expect("step");
        out.push((s.actor_obs, s.reward));
        if s.done.is_some() {
            return out;
        }
    }
}

#[test]
fn same_seed_gives_a_bit_identical_rollout() {
    let t = template("h1");
    let config = EnvConfig::default(); // with domain randomization
    let a = rollout(&t, config.clone(), 42);
    let b = rollout(&t, config.clone(), 42);
    assert_eq!(a, b);
    let c = rollout(&t, config, 43);
    assert_ne!(a, c, "another seed draws other randomization");
}

#[test]
fn zero_residual_standing_runs_to_the_end_with_all_metrics() {
    let t = template("jvrc1");
    let mut env = ImitationEnv::new(t.clone(), EnvConfig::evaluation()).expect("env");
    let obs = env.reset(standing_track(&t, 180), 0, 0).expect("reset");
    assert_eq!(obs.actor_obs.len(), env.actor_layout().size());
    assert_eq!(obs.critic_obs.len(), env.critic_layout().size());
    let zero = vec![0.0f32; t.robot.dof()];
    let mut last = None;
    while !env.is_done() {
        last = env.step(&zero).expect("step").done;
    }
    assert_eq!(last, Some(DoneReason::MotionEnd));
    let r = env.report();
    assert_eq!(r.frames, 179);
    assert!(!r.fell && r.success, "{r:?}");
    assert!(r.style_dist_m < 0.05 && r.root_pos_dist_m < 0.05 && r.root_rot_dist_deg < 5.0, "{r:?}");
    assert!(r.reward_terms.get("joint").expect("joint") > 0.5 && r.reward_mean > 1.0, "{r:?}");
}

#[test]
fn root_offset_is_reported_along_and_across_the_reference_heading() {
    // A standing reference turned to face world +y, whose root stands 0.2 m behind and 0.1 m to the right
    // of where the robot starts (from the second frame on): a robot that stands still is 0.2 m ahead of its
    // reference and 0.1 m to its left.
    let t = template("jvrc1");
    let mut track = Track::standing(&t.robot, 120, 1.0 / 60.0).expect("track");
    let yaw = nalgebra::Isometry3::rotation(nalgebra::Vector3::z() * std::f64::consts::FRAC_PI_2);
    let turn = |p: &mut [f64; 3]| {
        let v = yaw * nalgebra::Point3::from(*p);
        *p = [v.x, v.y, v.z];
    };
    for (i, f) in track.frames.iter_mut().enumerate() {
        let shift = if i == 0 { nalgebra::Vector3::zeros() } else { nalgebra::Vector3::new(0.1, -0.2, 0.0) };
        let moved = nalgebra::Translation3::from(shift) * yaw;
        f.root_pose_world = moved * f.root_pose_world;
        f.torso_pose_world = moved * f.torso_pose_world;
        f.feet_world.iter_mut().for_each(&turn);
        f.end_effectors_world.iter_mut().for_each(&turn);
        turn(&mut f.com_world);
    }
    let track = Arc::new(track);
    let mut env = ImitationEnv::new(t.clone(), EnvConfig::evaluation()).expect("env");
    env.reset(track.clone(), 0, 0).expect("reset");
    let zero = vec![0.0f32; t.robot.dof()];
    let mut steps = Vec::new();
    while !env.is_done() {
        steps.push(env.step(&zero).expect("step").info.errors);
    }
    for e in &steps {
        assert!((e.root_ahead_m - 0.2).abs() < 0.02 && (e.root_left_m - 0.1).abs() < 0.02, "{e:?}");
        let horizontal = e.root_ahead_m.hypot(e.root_left_m);
        assert!(horizontal <= e.root_pos_dist_m + 1e-12, "{e:?}");
    }
    let r = env.report();
    assert!(!r.fell && r.success, "0.22 m is inside JVRC-1's success radius: {r:?}");
    let mean = |f: fn(&ictrl_sim::env::StepErrors) -> f64| steps.iter().map(f).sum::<f64>() / steps.len() as f64;
    assert!((r.root_ahead_m - mean(|e| e.root_ahead_m)).abs() < 1e-12, "{r:?}");
    assert!((r.root_left_m - mean(|e| e.root_left_m)).abs() < 1e-12, "{r:?}");

    // Ending on root deviation: 0.22 m is within one success radius (0.4 m for JVRC-1), not within 0.4 of one (0.16 m).
    for (factor, end) in [(1.0, DoneReason::MotionEnd), (0.4, DoneReason::RootDeviation)] {
        let mut config = EnvConfig::evaluation();
        config.termination.end_on_root_deviation = true;
        config.termination.root_deviation_factor = factor;
        let mut env = ImitationEnv::new(t.clone(), config).expect("env");
        env.reset(track.clone(), 0, 0).expect("reset");
        let mut last = None;
        while !env.is_done() {
            last = env.step(&zero).expect("step").done;
        }
        assert_eq!(last, Some(end), "factor {factor}");
    }
    let mut config = EnvConfig::evaluation();
    config.termination.root_deviation_factor = 0.0;
    assert!(ImitationEnv::new(t.clone(), config).is_err(), "a factor of 0 is refused");
}

#[test]
fn exploding_physics_ends_the_episode_as_diverged() {
    let t = template("bruce");
    let mut env = ImitationEnv::new(t.clone(), EnvConfig::evaluation()).expect("env");
    // A reference that starts the robot with absurd joint velocities: physics cannot stay finite.
    let base = Track::standing(&t.robot, 60, 1.0 / 60.0).expect("track");
    let mut track = base.clone();
    track.frames[0].qd_rad_s.iter_mut().for_each(|v| *v = 1e9);
    track.frames[0].root_linvel_world.x = 1e9;
    env.reset(Arc::new(track), 0, 0).expect("reset");
    let zero = vec![0.0f32; t.robot.dof()];
    let mut reason = None;
    for _ in 0..59 {
        let s = env.step(&zero).expect("step never panics");
        assert!(s.actor_obs.iter().all(|x| x.is_finite()));
        if s.done.is_some() {
            reason = s.done;
            break;
        }
    }
    assert_eq!(reason, Some(DoneReason::Diverged));
    assert!(env.step(&zero).is_err(), "stepping a finished episode is an error, not a panic");
}

/// A policy that knows the physics it was trained in.
struct TrainedIn(ictrl_robots::SolverSettings);

impl ictrl_sim::env::Policy for TrainedIn {
    fn name(&self) -> &str {
        "trained-in"
    }
    fn act(&mut self, _actor_obs: &[f32]) -> Vec<f32> {
        Vec::new()
    }
    fn solver(&self) -> Option<ictrl_robots::SolverSettings> {
        Some(self.0)
    }
}

#[test]
fn a_policy_runs_in_the_physics_it_was_trained_in_unless_told_otherwise() {
    use ictrl_robots::SolverSettings;
    let trained = SolverSettings { solver_iterations: 4, pgs_iterations: 1, dynamics: Default::default(), prediction_distance_m: 0.02 };
    let chosen = SolverSettings { solver_iterations: 2, pgs_iterations: 2, dynamics: Default::default(), prediction_distance_m: 0.02 };
    let policy = TrainedIn(trained);
    assert_eq!(EnvConfig::evaluation().for_policy(&policy).solver, Some(trained));
    let explicit = EnvConfig { solver: Some(chosen), ..EnvConfig::evaluation() };
    assert_eq!(explicit.for_policy(&policy).solver, Some(chosen));
    let zero = ictrl_sim::env::ZeroPolicy { dof: 16 };
    assert_eq!(EnvConfig::evaluation().for_policy(&zero).solver, None, "the robot's own");
    // The settings reach the physics: a zero-residual walk differs between them, and bad ones are refused.
    let t = template("bruce");
    let track = standing_track(&t, 40);
    let walk = |config: EnvConfig| {
        let mut env = ImitationEnv::new(t.clone(), config).expect("env");
        env.reset(track.clone(), 0, 3).expect("reset");
        let mut rewards = Vec::new();
        while !env.is_done() && rewards.len() < 30 {
            rewards.push(env.step(&[0.3; 16]).expect("step").reward);
        }
        rewards
    };
    assert_ne!(walk(EnvConfig::evaluation().for_policy(&policy)), walk(EnvConfig::evaluation()));
    let bad = EnvConfig { solver: Some(SolverSettings { solver_iterations: 1, pgs_iterations: 0, dynamics: Default::default(), prediction_distance_m: 0.02 }), ..EnvConfig::evaluation() };
    let err = ImitationEnv::new(t.clone(), bad).err().expect("0 iterations refused");
    assert!(err.to_string().contains("pgs_iterations"), "{err}");
}

/// The values of block `name` of an observation laid out by `layout`.
fn block<'a>(layout: &ictrl_sim::env::ObsLayout, obs: &'a [f32], name: &str) -> &'a [f32] {
    let b = layout.blocks.iter().find(|b| b.name == name).unwrap_or_else(|| panic!("no block {name}"));
    &obs[b.start..b.start + b.len]
}

#[test]
fn v2_observes_the_goal_relative_to_the_robot_in_its_heading_frame() {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    let t = template("bruce");
    let base = Track::standing(&t.robot, 30, 1.0 / 60.0).expect("track");
    // Every goal after frame 0 is the standing pose turned 90° about the vertical through the root and moved
    // 0.1 m along world x: the robot (at frame 0) is 0.1 m behind and 90° off the goal's heading, while its
    // feet, relative to its root and heading, are exactly where the goal's are.
    let mut track = base.clone();
    let p0 = base.frames[0].root_pose_world.translation.vector;
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
    let move_pose = |pose: &Isometry3<f64>| {
        let p = p0 + turn * (pose.translation.vector - p0) + Vector3::new(0.1, 0.0, 0.0);
        Isometry3::from_parts(Translation3::from(p), turn * pose.rotation)
    };
    for f in track.frames.iter_mut().skip(1) {
        f.root_pose_world = move_pose(&f.root_pose_world);
        f.torso_pose_world = move_pose(&f.torso_pose_world);
        for foot in &mut f.feet_world {
            let p = p0 + turn * (Vector3::new(foot[0], foot[1], foot[2]) - p0) + Vector3::new(0.1, 0.0, 0.0);
            *foot = [p.x, p.y, p.z];
        }
    }
    let mut env = ImitationEnv::new(t.clone(), EnvConfig::evaluation()).expect("env");
    assert_eq!(env.config().observation, ictrl_sim::env::ObsVersion::V2);
    let obs = env.reset(Arc::new(track), 0, 0).expect("reset");
    let layout = env.actor_layout().clone();
    assert_eq!(obs.actor_obs.len(), layout.size());
    // The standing robot faces world x (heading 0), so its heading frame is the world's up to its yaw.
    let yaw = {
        let x = base.frames[0].root_pose_world.rotation * Vector3::x();
        x.y.atan2(x.x)
    };
    let expect = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -yaw) * Vector3::new(0.1, 0.0, 0.0);
    let pos = block(&layout, &obs.actor_obs, "root_pos_err_heading");
    for (a, b) in pos.iter().zip(expect.iter()) {
        assert!((f64::from(*a) - b).abs() < 1e-5, "root position error {pos:?}, expected {expect:?}");
    }
    // R_rootᵀ·R_goal = R0ᵀ·Rz(90°)·R0: a 90° turn about the root's own vertical axis (R0 is upright).
    let r0 = base.frames[0].root_pose_world.rotation;
    let rel = (r0.inverse() * turn * r0).to_rotation_matrix();
    let rot = block(&layout, &obs.actor_obs, "root_rot_err_6d");
    let m = rel.matrix();
    let expect6: Vec<f64> = m.column(0).iter().chain(m.column(1).iter()).copied().collect();
    for (a, b) in rot.iter().zip(&expect6) {
        assert!((f64::from(*a) - b).abs() < 1e-5, "rotation error {rot:?}, expected {expect6:?}");
    }
    let feet = block(&layout, &obs.actor_obs, "feet_err_heading");
    assert!(feet.iter().all(|x| x.abs() < 1e-3), "feet match the goal's in the heading frame: {feet:?}");
    // The first layout has none of these blocks.
    let v1 = EnvConfig { observation: ictrl_sim::env::ObsVersion::V1, ..EnvConfig::evaluation() };
    let env1 = ImitationEnv::new(t.clone(), v1).expect("v1 env");
    assert_eq!(env1.actor_layout().size() + 15, layout.size());
    assert!(env1.actor_layout().blocks.iter().all(|b| b.name != "root_pos_err_heading"));
}

#[test]
fn training_reference_noise_varies_per_episode_and_only_the_actor_sees_it() {
    let t = template("bruce");
    let track = standing_track(&t, 30);
    let clean: Vec<f64> = track.frames[1].q_rad.clone();
    let config = EnvConfig { ref_noise_max_deg: 10.0, randomization: Randomization::OFF, ..EnvConfig::evaluation() };
    let mut env = ImitationEnv::new(t.clone(), config).expect("env");
    let (actor, critic) = (env.actor_layout().clone(), env.critic_layout().clone());
    let mut rms = Vec::new();
    for seed in 0..24 {
        let obs = env.reset(track.clone(), 0, seed).expect("reset");
        let noisy = block(&actor, &obs.actor_obs, "q_ref");
        let seen_by_critic = block(&critic, &obs.critic_obs, "q_ref");
        for (c, q) in seen_by_critic.iter().zip(&clean) {
            assert!((f64::from(*c) - q).abs() < 1e-6, "the critic sees the clean reference");
        }
        let r = (noisy.iter().zip(&clean).map(|(a, q)| (f64::from(*a) - q).powi(2)).sum::<f64>() / clean.len() as f64)
            .sqrt();
        rms.push(r.to_degrees());
    }
    let (lo, hi) = rms.iter().fold((f64::MAX, 0.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
    // σ ~ U(0, 10°) per episode: some episodes nearly clean, some near 10°, none far beyond.
    assert!(lo < 3.0 && hi > 6.0 && hi < 20.0, "per-episode noise rms {rms:?}");

    // A fixed evaluation σ replaces the per-episode draw.
    env.set_eval_noise_deg(0.0).expect("σ = 0");
    let obs = env.reset(track.clone(), 0, 99).expect("reset");
    let q = block(&actor, &obs.actor_obs, "q_ref");
    assert!(q.iter().zip(&clean).all(|(a, b)| (f64::from(*a) - b).abs() < 1e-6), "no noise at σ = 0");

    // In the first layout (as its policies were trained) the critic saw the noisy reference too.
    let v1 = EnvConfig { observation: ictrl_sim::env::ObsVersion::V1, eval_noise_deg: 5.0, ..EnvConfig::evaluation() };
    let mut env = ImitationEnv::new(t.clone(), v1).expect("v1 env");
    let obs = env.reset(track, 0, 3).expect("reset");
    assert_eq!(
        block(env.actor_layout(), &obs.actor_obs, "q_ref"),
        block(env.critic_layout(), &obs.critic_obs, "q_ref")
    );
}

/// DeepMimic's action mode: the raw action stands for the PD targets themselves (u = 0 → each joint's
/// midpoint, ±1 → its limits), the residual the step reports is measured from q_ref, and the DeepMimic reward
/// is positive and tracks the reference: standing on the reference scores higher than falling away from it.
#[test]
fn in_target_mode_the_action_is_the_pd_target_and_deepmimic_s_reward_tracks_the_reference() {
    use ictrl_sim::env::{ActionMode, target_from_action};
    let t = template("bruce");
    let joints = &t.robot.model.joints;
    let track = standing_track(&t, 120);
    let config = EnvConfig { action: ActionMode::Targets, rewards: RewardConfig::deepmimic(), ..EnvConfig::evaluation() };
    let mut env = ImitationEnv::new(t.clone(), config).expect("env");
    env.reset(track.clone(), 0, 1).expect("reset");
    let q_ref = &track.frames[1].q_rad;
    let out = env.step(&vec![0.0; joints.len()]).expect("step");
    for ((j, r), q) in joints.iter().zip(&out.info.residual_rad).zip(q_ref) {
        let mid = 0.5 * (j.lower_rad + j.upper_rad);
        assert!((r - (mid - q)).abs() < 1e-12, "{}: q_des − q_ref = {r}, midpoint {mid}, q_ref {q}", j.name);
    }
    assert_eq!(target_from_action(1.0, -0.5, 1.5), 1.5);
    assert_eq!(target_from_action(-3.0, -0.5, 1.5), -0.5, "clamped to the limit");
    assert_eq!(target_from_action(f32::NAN, -0.5, 1.5), 0.5);
    let only_deepmimic = out.terms.get("joint") == Some(0.0) && out.terms.get("dm_pose").is_some_and(|v| v > 0.0);
    assert!(only_deepmimic, "{:?}", out.terms);

    // Targets that are the reference itself (u such that m + h·u = q_ref) against targets 60 % of the way to
    // every joint's upper limit.
    let u_ref: Vec<f32> = joints
        .iter()
        .zip(&track.frames[0].q_rad)
        .map(|(j, q)| ((q - 0.5 * (j.lower_rad + j.upper_rad)) / (0.5 * (j.upper_rad - j.lower_rad))) as f32)
        .collect();
    let mut mean_reward = |u: &[f32]| {
        env.reset(track.clone(), 0, 1).expect("reset");
        let mut sum = 0.0;
        let mut n = 0;
        while !env.is_done() && n < 60 {
            sum += env.step(u).expect("step").reward;
            n += 1;
        }
        sum / 60.0
    };
    let (tracking, off) = (mean_reward(&u_ref), mean_reward(&vec![0.6; joints.len()]));
    assert!(tracking > off + 0.1, "tracking the reference {tracking} vs targets away from it {off}");
    assert!(tracking > 0.5 && tracking <= 1.0, "DeepMimic's reward is at most 1: {tracking}");
}

/// Without a privileged critic the critic's observation is the actor's, noise included, at every step; the
/// environment's AMP features are there from the first reset and follow the robot.
#[test]
fn a_plain_critic_sees_what_the_actor_sees() {
    let t = template("bruce");
    let config = EnvConfig { privileged_critic: false, ..EnvConfig::default() };
    let mut env = ImitationEnv::new(t.clone(), config.clone()).expect("env");
    assert_eq!(env.critic_layout(), env.actor_layout());
    assert_eq!(config.critic_layout(t.robot.dof()).size(), env.actor_layout().size());
    assert!(env.amp_features().is_none(), "no state before the first reset");
    let obs = env.reset(standing_track(&t, 30), 0, 5).expect("reset");
    assert_eq!(obs.critic_obs, obs.actor_obs);
    let before = env.amp_features().expect("features");
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let u: Vec<f32> = (0..t.robot.dof()).map(|_| rng.random_range(-1.0..1.0)).collect();
    let out = env.step(&u).expect("step");
    assert_eq!(out.critic_obs, out.actor_obs);
    let after = env.amp_features().expect("features");
    assert_eq!(before.len(), ictrl_sim::env::amp::features_len(t.robot.dof(), 4));
    assert_ne!(before, after, "the features follow the robot");
    let privileged = ImitationEnv::new(t.clone(), EnvConfig::default()).expect("env");
    assert!(privileged.critic_layout().size() > privileged.actor_layout().size());
    let written = serde_json::to_value(&config).expect("json");
    assert_eq!(written["privileged_critic"], false);
    assert!(serde_json::to_value(EnvConfig::default()).expect("json").get("privileged_critic").is_none());
}
