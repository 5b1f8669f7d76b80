//! Human forward kinematics on the real clips: units, axes, floor, speeds, T-pose skip and resampling.

mod common;

use common::median;
use ictrl_motions::{Bvh, CMU_UNIT_M, HumanMotion, HumanMotionConfig, MotionLibrary};
use nalgebra::{Rotation3, Vector3};

/// The clip at the file's 120 fps, with or without the T-pose frame 0.
fn at_source_rate(library: &MotionLibrary, id: &str, skip_first_frame: bool) -> HumanMotion {
    let config = HumanMotionConfig {
        skip_first_frame,
        target_fps: None,
        ..HumanMotionConfig::default()
    };
    library
        .load_clip_with(id, &config)
        .unwrap_or_else(|e| panic!("{id}: {e}"))
}

fn joint(motion: &HumanMotion, name: &str) -> usize {
    motion
        .joint_index(name)
        .unwrap_or_else(|| panic!("no joint {name}"))
}

/// Mean horizontal root speed over the clip, m/s: horizontal path length / duration.
fn mean_horizontal_speed_mps(motion: &HumanMotion) -> f64 {
    let path_m: f64 = motion
        .frames()
        .windows(2)
        .map(|w| (w[1].positions[0] - w[0].positions[0]).xy().norm())
        .sum();
    path_m / motion.duration_s()
}

/// Per frame, the height of the lowest foot or toe joint, metres.
fn lowest_foot_z_m(motion: &HumanMotion) -> Vec<f64> {
    let feet = ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"].map(|n| joint(motion, n));
    motion
        .frames()
        .iter()
        .map(|f| {
            feet.iter()
                .map(|&j| f.positions[j].z)
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

#[test]
fn walking_clips_move_the_root_horizontally_at_walking_speed() {
    let library = common::library();
    for entry in library.in_category("walk") {
        let motion = library.load_clip(&entry.id).expect("load");
        let speed_mps = mean_horizontal_speed_mps(&motion);
        let vertical_m = motion.frames().iter().map(|f| f.positions[0].z);
        eprintln!("{}: {speed_mps:.2} m/s", entry.id);
        assert!(
            (0.8..=2.0).contains(&speed_mps),
            "{}: {speed_mps:.2} m/s",
            entry.id
        );
        // Horizontal: the hips stay at hip height while walking.
        let (lo, hi) = vertical_m.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        });
        assert!(
            hi - lo < 0.15,
            "{}: hip height varies by {:.3} m",
            entry.id,
            hi - lo
        );
    }
}

#[test]
fn hip_height_and_floor_are_plausible() {
    let library = common::library();
    let standing = [
        "cmu_02_05",
        "cmu_02_01",
        "cmu_07_01",
        "cmu_08_01",
        "cmu_09_01",
        "cmu_05_02",
    ];
    for id in standing
        .iter()
        .copied()
        .chain(library.in_category("walk").iter().map(|e| e.id.as_str()))
    {
        let motion = library.load_clip(id).expect("load");
        let hips_z_m = median(motion.frames().iter().map(|f| f.positions[0].z).collect());
        let lowest_m = lowest_foot_z_m(&motion);
        let floor_m = median(lowest_m.clone());
        // Marker noise puts single frames a few cm below the floor; the 5th percentile is robust to it.
        let mut sorted_m = lowest_m;
        sorted_m.sort_by(f64::total_cmp);
        let p5_m = sorted_m[sorted_m.len() / 20];
        eprintln!(
            "{id}: hips {hips_z_m:.3} m, lowest foot joint median {floor_m:.3} m, 5th percentile {p5_m:.3} m"
        );
        assert!(
            (0.8..=1.1).contains(&hips_z_m),
            "{id}: median hip height {hips_z_m:.3} m"
        );
        assert!(
            (-0.03..=0.06).contains(&floor_m),
            "{id}: median lowest foot joint at {floor_m:.3} m"
        );
        assert!(
            (-0.04..=0.05).contains(&p5_m),
            "{id}: 5th percentile of the lowest foot joint {p5_m:.3} m"
        );
    }
}

#[test]
fn bones_are_rigid_and_adult_sized() {
    let library = common::library();
    for entry in library.list() {
        let motion = library.load_clip(&entry.id).expect("load");
        let offsets = motion.rest_offsets_m();
        for frame in motion.frames().iter().step_by(37) {
            for (j, parent) in motion.parents().iter().enumerate() {
                let Some(p) = *parent else { continue };
                let bone_m = (frame.positions[j] - frame.positions[p]).norm();
                assert!(
                    (bone_m - offsets[j].norm()).abs() < 1e-9,
                    "{}: bone to {}",
                    entry.id,
                    motion.joint_names()[j]
                );
            }
        }
        let femur_m = offsets[joint(&motion, "LeftLeg")].norm();
        let tibia_m = offsets[joint(&motion, "LeftFoot")].norm();
        assert!(
            (0.36..=0.44).contains(&femur_m),
            "{}: femur {femur_m:.3} m",
            entry.id
        );
        assert!(
            (0.39..=0.47).contains(&tibia_m),
            "{}: tibia {tibia_m:.3} m",
            entry.id
        );
    }
}

#[test]
fn tpose_frame_is_skipped() {
    let library = common::library();
    let id = "cmu_07_01";
    let frames = library.get(id).expect("entry").frames;
    let with_tpose = at_source_rate(&library, id, false);
    let skipped = at_source_rate(&library, id, true);
    assert_eq!(with_tpose.num_frames(), frames);
    assert_eq!(skipped.num_frames(), frames - 1);
    assert_eq!(skipped.frames(), &with_tpose.frames()[1..]);

    // Frame 0 is a T-pose facing +X (robot forward), Z up, left = +Y: arms level and spread, toes forward.
    let t = &with_tpose.frames()[0].positions;
    let (hips, head) = (t[joint(&with_tpose, "Hips")], t[joint(&with_tpose, "Head")]);
    let (l_arm, l_hand) = (
        t[joint(&with_tpose, "LeftArm")],
        t[joint(&with_tpose, "LeftHand")],
    );
    let (r_arm, r_hand) = (
        t[joint(&with_tpose, "RightArm")],
        t[joint(&with_tpose, "RightHand")],
    );
    assert!(head.z - hips.z > 0.4, "head above hips");
    assert!(
        l_hand.y - l_arm.y > 0.4 && r_arm.y - r_hand.y > 0.4,
        "arms spread to the sides"
    );
    assert!(
        (l_hand.z - l_arm.z).abs() < 0.1 && (r_hand.z - r_arm.z).abs() < 0.1,
        "arms level"
    );
    for side in ["Left", "Right"] {
        let foot = t[joint(&with_tpose, &format!("{side}Foot"))];
        let toe = t[joint(&with_tpose, &format!("{side}ToeBase"))];
        assert!(toe.x - foot.x > 0.05, "{side} toes point forward (+X)");
    }
    // The first captured frame is not the T-pose.
    let first = &skipped.frames()[0].positions;
    assert!((first[joint(&skipped, "LeftHand")] - l_hand).norm() > 0.3);
}

#[test]
fn resampling_to_60_hz_halves_the_frame_count_and_keeps_every_other_frame() {
    let library = common::library();
    for entry in library.list() {
        let full = at_source_rate(&library, &entry.id, true);
        let half = library.load_clip(&entry.id).expect("load");
        assert_eq!(half.fps(), 60.0);
        let expected = (entry.frames - 1) as f64 / 2.0;
        assert!(
            (half.num_frames() as f64 - expected).abs() <= 1.0,
            "{}: {}",
            entry.id,
            half.num_frames()
        );
        // 120 -> 60 is an exact ratio: output frame k is source frame 2k, bit for bit.
        for (k, frame) in half.frames().iter().enumerate() {
            assert_eq!(frame, &full.frames()[2 * k], "{}: frame {k}", entry.id);
        }
    }
}

#[test]
fn resampling_at_a_non_integer_ratio_interpolates_by_time() {
    let library = common::library();
    let full = at_source_rate(&library, "cmu_09_01", true);
    let config = HumanMotionConfig {
        target_fps: Some(50.0),
        ..HumanMotionConfig::default()
    };
    let at_50 = library.load_clip_with("cmu_09_01", &config).expect("load");
    // Output frame k is at k / 50 s = source frame 2.4 k; the last one at or before the last source frame.
    let last_s = (full.num_frames() - 1) as f64 / 120.0;
    assert_eq!(
        at_50.num_frames(),
        (last_s * 50.0 + 1e-9).floor() as usize + 1
    );
    for k in [1, 2, 7, at_50.num_frames() - 1] {
        let u = k as f64 * 2.4;
        let (i, t) = (u.floor() as usize, u - u.floor());
        let root_m = at_50.frames()[k].positions[0];
        let expected_m = if i + 1 < full.num_frames() {
            full.frames()[i].positions[0].lerp(&full.frames()[i + 1].positions[0], t)
        } else {
            full.frames()[i].positions[0]
        };
        assert!((root_m - expected_m).norm() < 1e-12, "frame {k}");
        // Every joint lies between its neighbours' source positions (running at ~3.5 m/s moves < 3 cm a frame).
        for j in 0..full.num_joints() {
            let a = full.frames()[i].positions[j];
            let b = full.frames()[(i + 1).min(full.num_frames() - 1)].positions[j];
            let p = at_50.frames()[k].positions[j];
            assert!(
                (p - a).norm() <= (b - a).norm() + 1e-3,
                "frame {k} joint {j}"
            );
        }
    }
    // Upsampling works too and the bones stay rigid.
    let config = HumanMotionConfig {
        target_fps: Some(333.0),
        ..HumanMotionConfig::default()
    };
    let up = library.load_clip_with("cmu_09_01", &config).expect("load");
    assert!(up.num_frames() > full.num_frames() * 2);
    let f = &up.frames()[101];
    let thigh_m =
        (f.positions[joint(&up, "LeftLeg")] - f.positions[joint(&up, "LeftUpLeg")]).norm();
    assert!((thigh_m - up.rest_offsets_m()[joint(&up, "LeftLeg")].norm()).abs() < 1e-9);
}

/// Forward kinematics done independently in the BVH frame with rotation matrices, then mapped to the robot frame.
fn bvh_frame_fk_in_robot_frame_m(bvh: &Bvh, frame: usize) -> Vec<Vector3<f64>> {
    let values = bvh.frame(frame).expect("frame");
    let mut world: Vec<(Rotation3<f64>, Vector3<f64>)> = Vec::new();
    for joint in bvh.joints() {
        let mut local_rotation = Rotation3::identity();
        let mut local_translation = joint.offset;
        for (k, channel) in joint.channels.iter().enumerate() {
            let value = values[joint.first_channel + k];
            let axis =
                [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()][channel.axis_index()];
            if channel.is_rotation() {
                local_rotation *= Rotation3::from_axis_angle(&axis, value.to_radians());
            } else {
                local_translation[channel.axis_index()] += value;
            }
        }
        world.push(match joint.parent {
            None => (local_rotation, local_translation),
            Some(p) => (
                world[p].0 * local_rotation,
                world[p].1 + world[p].0 * local_translation,
            ),
        });
    }
    world
        .iter()
        .map(|(_, p)| Vector3::new(p.z, p.x, p.y) * CMU_UNIT_M)
        .collect()
}

#[test]
fn forward_kinematics_matches_an_independent_bvh_frame_computation() {
    let library = common::library();
    for id in ["cmu_05_02", "cmu_13_29", "cmu_02_06"] {
        let bvh = library.load_bvh(id).expect("parse");
        let motion = at_source_rate(&library, id, false);
        for frame in (0..bvh.num_frames()).step_by(97) {
            let expected = bvh_frame_fk_in_robot_frame_m(&bvh, frame);
            for (j, (got, want)) in motion.frames()[frame]
                .positions
                .iter()
                .zip(&expected)
                .enumerate()
            {
                assert!(
                    (got - want).norm() < 1e-9,
                    "{id} frame {frame} joint {j}: {got} vs {want}"
                );
            }
            // World orientations carry each child offset to the child's position.
            let f = &motion.frames()[frame];
            for (j, parent) in motion.parents().iter().enumerate() {
                let Some(p) = *parent else { continue };
                let via_rotation = f.positions[p] + f.rotations[p] * motion.rest_offsets_m()[j];
                assert!((via_rotation - f.positions[j]).norm() < 1e-9);
            }
        }
    }
}

#[test]
fn root_statistics_agree_with_the_manifest() {
    // The manifest's stats were computed independently from the same files (120 fps, T-pose skipped) and
    // rounded to 2 (speeds, distances) or 3 (heights) decimals.
    let library = common::library();
    for entry in library.list() {
        let stats = entry.stats.as_ref().expect("stats");
        let motion = at_source_rate(&library, &entry.id, true);
        let root_m: Vec<Vector3<f64>> = motion.frames().iter().map(|f| f.positions[0]).collect();
        let path_m: f64 = root_m.windows(2).map(|w| (w[1] - w[0]).xy().norm()).sum();
        let net_m = (root_m[root_m.len() - 1] - root_m[0]).xy().norm();
        let speed_mps = mean_horizontal_speed_mps(&motion);
        let heights_m: Vec<f64> = root_m.iter().map(|p| p.z).collect();
        let min_m = heights_m.iter().copied().fold(f64::INFINITY, f64::min);
        let max_m = heights_m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let median_m = median(heights_m);
        let id = &entry.id;
        assert!(
            (path_m - stats.path_length_m).abs() < 0.006,
            "{id}: path {path_m:.3} m vs {}",
            stats.path_length_m
        );
        assert!(
            (net_m - stats.net_displacement_m).abs() < 0.006,
            "{id}: net {net_m:.3} m"
        );
        assert!(
            (speed_mps - stats.mean_root_speed_mps).abs() < 0.006,
            "{id}: speed {speed_mps:.3} m/s"
        );
        let [lo, mid, hi] = stats.root_height_m;
        assert!(
            (min_m - lo).abs() < 0.0006 && (max_m - hi).abs() < 0.0006,
            "{id}: root height range"
        );
        assert!(
            (median_m - mid).abs() < 0.0015,
            "{id}: median root height {median_m:.4} vs {mid}"
        );
    }
}
