//! Retargeting the real clips onto the real robots (DESIGN.md §11): joint limits, feet on the ground, limb-direction
//! error bounds, determinism, walking speed and the reference's own consistency.

mod common;

use ictrl_motions::retarget::{
    KinematicRetargeter, ReferenceMotion, Retargeter, retarget_with_report,
};
use ictrl_motions::{HumanMotion, MotionLibrary};
use ictrl_robots::{DataDir, Robot, robot_names};
use nalgebra::Vector3;
use std::time::Instant;

fn robots() -> Vec<Robot> {
    let data = DataDir::resolve(None).expect("data directory");
    robot_names()
        .iter()
        .map(|name| Robot::load(&data, name).expect("robot"))
        .collect()
}

fn clips(library: &MotionLibrary) -> Vec<(String, HumanMotion)> {
    library
        .list()
        .iter()
        .map(|e| (e.id.clone(), library.load_clip(&e.id).expect("clip")))
        .collect()
}

/// Upper bounds of the mean limb-direction error over all 39 clips, per robot, degrees.
///
/// Measured with the default settings (dev and release builds give the same figures): BRUCE 6.35°, H1 3.60°,
/// G1 3.72°, ATLAS 4.07°, JVRC-1 2.57°. Each bound is 10–15 % above its figure, so a regression shows while
/// harmless changes of the solver pass. What remains is kinematic: BRUCE has 2-DoF shoulders and no ankle
/// roll, H1 no ankle roll, G1 and H1 only waist yaw (the spine's bend goes to the root, the neck's forward lean
/// stays), and no robot turns its feet out from the knee's plane as people do.
const MEAN_LIMB_ERROR_BOUND_DEG: &[(&str, f64)] = &[
    ("bruce", 7.2),
    ("h1", 4.1),
    ("g1", 4.2),
    ("atlas", 4.6),
    ("jvrc1", 2.9),
];

#[test]
fn every_clip_on_every_robot_within_limits_on_the_ground() {
    let library = common::library();
    let clips = clips(&library);
    assert_eq!(clips.len(), 39);
    let retargeter = KinematicRetargeter::default();
    let start = Instant::now();
    for robot in robots() {
        let (mut frames, mut error_sum, mut contact_height_sum) = (0usize, 0.0, 0.0);
        for (id, human) in &clips {
            let (reference, report) =
                retarget_with_report(&retargeter, &robot, human, id).expect("retarget");
            assert_eq!(reference.num_frames(), human.num_frames());
            assert_eq!(report.joint_limit_violations, 0, "{} {id}", robot.name());
            for (k, frame) in reference.frames.iter().enumerate() {
                for (j, q) in robot.model.joints.iter().zip(&frame.q_ref_rad) {
                    assert!(
                        (j.lower_rad..=j.upper_rad).contains(q),
                        "{} {id} frame {k}: {} = {q}",
                        robot.name(),
                        j.name
                    );
                }
            }
            assert!(
                report.max_foot_penetration_m <= 1e-3,
                "{} {id}: {:?}",
                robot.name(),
                report.max_foot_penetration_m
            );
            frames += report.num_frames;
            error_sum += report.limb_error_mean_deg * report.num_frames as f64;
            contact_height_sum += report.contact_foot_height_mean_m * report.num_frames as f64;
        }
        let mean = error_sum / frames as f64;
        let bound = MEAN_LIMB_ERROR_BOUND_DEG
            .iter()
            .find(|(n, _)| *n == robot.name())
            .map(|b| b.1)
            .expect("bound");
        println!(
            "{}: mean limb error {mean:.2}° (bound {bound}°) over {frames} frames",
            robot.name()
        );
        assert!(
            mean < bound,
            "{}: mean limb error {mean:.2}° ≥ {bound}°",
            robot.name()
        );
        // Feet flagged in contact are on the ground, not floating (measured 0.8–2.9 mm).
        let height = contact_height_sum / frames as f64;
        assert!(
            height < 0.006,
            "{}: contact feet float {height} m on average",
            robot.name()
        );
    }
    println!(
        "all clips × all robots: {:.1} s",
        start.elapsed().as_secs_f64()
    );
}

#[test]
fn references_are_bit_identical_on_repeat() {
    let library = common::library();
    let human = library.load_clip("cmu_05_10").expect("clip");
    let retargeter = KinematicRetargeter::default();
    for robot in robots() {
        let a = retargeter.retarget(&robot, &human).expect("first");
        let b = retargeter.retarget(&robot, &human).expect("second");
        let bits = |r: &ReferenceMotion| -> Vec<u64> {
            r.frames
                .iter()
                .flat_map(|f| {
                    f.q_ref_rad
                        .iter()
                        .chain(&f.root_pos_world_m)
                        .chain(&f.root_quat_wxyz)
                })
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "{}", robot.name());
        assert_eq!(a, b, "{}", robot.name());
        assert_eq!(
            serde_json::to_string(&a).expect("json"),
            serde_json::to_string(&b).expect("json")
        );
    }
}

#[test]
fn walking_moves_the_root_forward_at_human_speed_times_scale() {
    let library = common::library();
    let entry = library.get("cmu_07_01").expect("walking clip");
    let stats = entry.stats.as_ref().expect("stats");
    let human = library.load_clip("cmu_07_01").expect("clip");
    let retargeter = KinematicRetargeter::default();
    for robot in robots() {
        let reference = retargeter.retarget(&robot, &human).expect("retarget");
        let scale = robot.config.scale;
        let path: f64 = reference
            .frames
            .windows(2)
            .map(|w| {
                (Vector3::from(w[1].root_pos_world_m) - Vector3::from(w[0].root_pos_world_m))
                    .xy()
                    .norm()
            })
            .sum();
        let speed = path / reference.duration_s();
        // The manifest's mean root speed of this clip is 1.32 m/s: a normal walk.
        assert!((0.9..1.7).contains(&stats.mean_root_speed_mps));
        let expected = stats.mean_root_speed_mps * scale;
        assert!(
            (speed - expected).abs() < 0.05 * expected,
            "{}: {speed} m/s, expected {expected}",
            robot.name()
        );
        // Forward in the robot's own frame: the robot walks where it faces.
        let forward: f64 = reference
            .frames
            .iter()
            .map(|f| f.root_linvel_root_m_s[0])
            .sum::<f64>()
            / reference.num_frames() as f64;
        assert!(
            forward > 0.8 * expected,
            "{}: forward speed {forward} m/s",
            robot.name()
        );
        // Both feet step: alternating contact phases.
        for foot in 0..2 {
            let phases = reference
                .frames
                .windows(2)
                .filter(|w| w[1].contacts[foot] && !w[0].contacts[foot])
                .count();
            assert!(phases >= 1, "{}: foot {foot} never lands", robot.name());
        }
        let contact = reference
            .frames
            .iter()
            .filter(|f| f.contacts.iter().any(|c| *c))
            .count();
        assert!(
            contact as f64 > 0.9 * reference.num_frames() as f64,
            "walking has a foot down almost always"
        );
    }
}

#[test]
fn reference_is_consistent_with_itself_and_round_trips_through_json() {
    let library = common::library();
    let human = library.load_clip("cmu_02_04").expect("jump clip");
    let data = DataDir::resolve(None).expect("data");
    let robot = Robot::load(&data, "g1").expect("g1");
    let (reference, report) =
        retarget_with_report(&KinematicRetargeter::default(), &robot, &human, "cmu_02_04")
            .expect("retarget");
    assert_eq!(reference.motion_id, "cmu_02_04");
    assert_eq!(report.motion_id, "cmu_02_04");
    assert_eq!(reference.robot, "g1");
    assert_eq!(reference.fps, 60.0);
    assert!((reference.dt_s() - 1.0 / 60.0).abs() < 1e-15);
    assert_eq!(reference.num_frames(), human.num_frames());
    let names: Vec<&str> = robot.model.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(reference.joint_names, names);
    assert!(reference.frame(reference.num_frames()).is_none());
    assert_eq!(reference.frame_at(1.0), reference.frame(60));
    let dt = reference.dt_s();
    let n = reference.num_frames();
    let mut poses = Vec::new();
    for k in 0..n {
        let f = &reference.frames[k];
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let span = (b - a) as f64 * dt;
        for j in 0..names.len() {
            let fd = (reference.frames[b].q_ref_rad[j] - reference.frames[a].q_ref_rad[j]) / span;
            assert!((f.qd_ref_rad_s[j] - fd).abs() < 1e-9);
        }
        let fd = (Vector3::from(reference.frames[b].root_pos_world_m)
            - Vector3::from(reference.frames[a].root_pos_world_m))
            / span;
        assert!((f.root_linvel_world() - fd).norm() < 1e-9);
        let r = f.root_rotation_world();
        assert!((f.root_quat_wxyz.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((r.inverse() * f.root_linvel_world() - f.root_linvel_root()).norm() < 1e-9);
        assert!((r.inverse() * f.root_angvel_world() - f.root_angvel_root()).norm() < 1e-9);
        if k > 0 {
            // Sign-continuous quaternions.
            let prev = &reference.frames[k - 1].root_quat_wxyz;
            assert!(
                prev.iter()
                    .zip(&f.root_quat_wxyz)
                    .map(|(x, y)| x * y)
                    .sum::<f64>()
                    > 0.0
            );
        }
        robot
            .model
            .forward_kinematics_into(&f.root_pose_world(), &f.q_ref_rad, &mut poses);
        assert!((poses[robot.torso_link].translation.vector.z - f.torso_height_m).abs() < 1e-12);
        assert!(
            (poses[robot.left_foot_link].translation.vector - f.feet_pos_world()[0]).norm() < 1e-12
        );
        assert!(
            (poses[robot.right_foot_link].translation.vector - f.feet_pos_world()[1]).norm()
                < 1e-12
        );
    }
    // This clip has two-footed hops: there are frames with both feet off the ground, and the root climbs.
    assert!(
        reference
            .frames
            .iter()
            .any(|f| f.contacts == [false, false])
    );
    let heights: Vec<f64> = reference
        .frames
        .iter()
        .map(|f| f.root_pos_world_m[2])
        .collect();
    let (lo, hi) = heights
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), z| {
            (l.min(*z), h.max(*z))
        });
    assert!(hi - lo > 0.2 * robot.config.scale, "hop height {}", hi - lo);

    let json = serde_json::to_string(&reference).expect("serialise");
    let back: ReferenceMotion = serde_json::from_str(&json).expect("parse");
    back.check(&robot).expect("fits the robot");
    assert_eq!(back.num_frames(), reference.num_frames());
    for (x, y) in back.frames.iter().zip(&reference.frames) {
        for (a, b) in x.q_ref_rad.iter().zip(&y.q_ref_rad) {
            assert!((a - b).abs() <= 1e-15 * b.abs().max(1.0));
        }
        assert_eq!(x.contacts, y.contacts);
    }
    let other = Robot::load(&data, "h1").expect("h1");
    assert!(
        reference.check(&other).is_err(),
        "a G1 reference does not fit H1"
    );
}

#[test]
fn one_walking_clip_per_robot_report_figures() {
    let library = common::library();
    let human = library.load_clip("cmu_08_01").expect("walking clip");
    let retargeter = KinematicRetargeter::default();
    for robot in robots() {
        let (_, report) =
            retarget_with_report(&retargeter, &robot, &human, "cmu_08_01").expect("retarget");
        assert_eq!(report.joint_limit_violations, 0);
        assert!(
            report.limb_error_mean_deg < 8.0,
            "{}: {}",
            robot.name(),
            report.limb_error_mean_deg
        );
        assert!(
            report.contact_phases >= 4,
            "{}: {} contact phases",
            robot.name(),
            report.contact_phases
        );
        // Planted feet stay planted: the robot's feet travel no more than the human's ankles (× scale) do while
        // in contact (the ankle rises and rolls forward over the toes before a foot leaves the ground), plus 25 %.
        assert!(
            report.foot_slide_total_m <= 1.25 * report.human_foot_slide_total_m + 0.01,
            "{}: robot feet slide {} m, human {} m",
            robot.name(),
            report.foot_slide_total_m,
            report.human_foot_slide_total_m
        );
        assert!(report.frames_per_s > 0.0);
        for name in [
            "left_thigh",
            "left_shin",
            "left_upper_arm",
            "left_forearm",
            "left_foot",
            "torso",
        ] {
            assert!(
                report.limbs.contains_key(name),
                "{}: no {name} in the report",
                robot.name()
            );
        }
    }
}
