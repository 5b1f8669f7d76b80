//! Bringing your own BVH: files derived from shipped clips the way other sources differ (joint names, no T-pose
//! frame, units, frame rates, Z up) are read back as the original and retarget like it on every robot; bad files
//! are refused with a named reason; user clips are added, listed and removed without touching the shipped data.

mod common;
#[path = "common/derive.rs"]
mod derive;

use derive::{Clip, LAFAN1, MIXAMO, SMPL};
use ictrl_motions::import::{ImportError, ImportOptions, detect};
use ictrl_motions::retarget::{KinematicRetargeter, retarget_with_report};
use ictrl_motions::user::{self, NewMotion, UserMotionError};
use ictrl_motions::{Bvh, FileAxes, HumanMotion, MotionLibrary, SignedAxis};
use ictrl_robots::{DataDir, Robot, robot_names};

/// Source frames kept of each clip (2 s at 120 fps plus the T-pose frame), to keep the test short.
const FRAMES: usize = 241;

fn original(library: &MotionLibrary, id: &str) -> Clip {
    Clip::from_bvh(&library.load_bvh(id).expect("clip")).truncated(FRAMES)
}

fn read(text: &str) -> (HumanMotion, ictrl_motions::ImportReport) {
    let bvh = Bvh::parse(text).expect("derived file parses");
    let report = detect(&bvh, &ImportOptions::default()).expect("detected");
    let motion = HumanMotion::from_bvh(&bvh, &report.settings.config(Some(60.0))).expect("converts");
    (motion, report)
}

#[test]
fn shipped_clips_are_detected_as_the_manifest_describes_them() {
    let library = common::library();
    // One clip of each category (every clip: `cargo run -p ictrl-motions --example detect_all`).
    for id in ["cmu_07_01", "cmu_09_01", "cmu_05_02", "cmu_02_04", "cmu_09_12", "cmu_02_05", "cmu_02_06", "cmu_13_29"] {
        let bvh = library.load_bvh(id).unwrap();
        let report = detect(&bvh, &ImportOptions::default()).unwrap();
        let s = &report.settings;
        assert_eq!(s.naming, "cmu", "{id}");
        assert!(s.joint_names.is_empty(), "{id}: {:?}", s.joint_names);
        assert_eq!(s.axes, FileAxes::CMU, "{id}");
        assert_eq!(report.unit, "cmu", "{id}");
        assert_eq!(s.skip_first_frame, library.get(id).unwrap().tpose_frame0, "{id}: {}", report.first_frame);
        // The detected conversion is exactly the library's.
        let detected = HumanMotion::from_bvh(&bvh, &s.config(Some(60.0))).unwrap();
        assert_eq!(detected, library.load_clip(id).unwrap(), "{id}");
    }
}

/// Each variant: name, derived text, and whether its 60 Hz frames are the original's exactly (no resampling
/// in between), so that the converted clips must match joint for joint.
fn variants(clip: &Clip) -> Vec<(&'static str, String, bool)> {
    let no_tpose = clip.clone().without_first_frame();
    vec![
        ("mixamo names with the mixamorig: prefix", clip.clone().renamed(MIXAMO, "mixamorig:").write(), true),
        ("mixamo names without prefix", clip.clone().renamed(MIXAMO, "").write(), true),
        ("LAFAN1 names", clip.clone().renamed(LAFAN1, "").write(), true),
        ("SMPL names", clip.clone().renamed(SMPL, "").write(), true),
        ("no T-pose frame", no_tpose.clone().write(), true),
        ("metres", clip.clone().scaled(0.056444).write(), true),
        ("centimetres", clip.clone().scaled(5.6444).write(), true),
        ("Z up", clip.clone().z_up().write(), true),
        ("240 fps", no_tpose.clone().resampled(240.0).write(), true),
        ("30 fps", no_tpose.clone().resampled(30.0).write(), false),
        ("24 fps", no_tpose.clone().resampled(24.0).write(), false),
        (
            "mixamo, cm, Z up, 30 fps, no T-pose",
            no_tpose.renamed(MIXAMO, "mixamorig:").scaled(5.6444).z_up().resampled(30.0).write(),
            false,
        ),
    ]
}

#[test]
fn derived_files_read_back_as_the_original_and_retarget_within_a_degree_on_every_robot() {
    let library = common::library();
    let data = DataDir::resolve(None).unwrap();
    let robots: Vec<Robot> = robot_names().iter().map(|n| Robot::load(&data, n).unwrap()).collect();
    let retargeter = KinematicRetargeter::default();
    let mut worst = (0.0f64, String::new());
    for id in ["cmu_07_01", "cmu_05_02"] {
        let clip = original(&library, id);
        let (reference_motion, reference_report) = read(&clip.write());
        assert_eq!(reference_report.settings.skip_first_frame, true);
        let baseline: Vec<f64> = robots
            .iter()
            .map(|r| retarget_with_report(&retargeter, r, &reference_motion, id).unwrap().1.limb_error_mean_deg)
            .collect();
        for (name, text, exact) in variants(&clip) {
            let (motion, report) = read(&text);
            assert!(!report.settings.skip_first_frame || !name.contains("T-pose"), "{id} {name}");
            if exact {
                assert_eq!(motion.num_frames(), reference_motion.num_frames(), "{id} {name}");
                for (k, (a, b)) in motion.frames().iter().zip(reference_motion.frames()).enumerate() {
                    for (j, joint) in ["Hips", "Head", "LeftHand", "RightToeBase", "Spine1"].iter().enumerate() {
                        let (ia, ib) = (motion.joint_index(joint).unwrap(), reference_motion.joint_index(joint).unwrap());
                        let d = (a.positions[ia] - b.positions[ib]).norm();
                        assert!(d < 1e-6, "{id} {name}: frame {k} joint {j} ({joint}) is {d} m off");
                    }
                }
            }
            for (robot, base) in robots.iter().zip(&baseline) {
                let (_, r) = retarget_with_report(&retargeter, robot, &motion, id).unwrap();
                let d = (r.limb_error_mean_deg - base).abs();
                if d > worst.0 {
                    worst = (d, format!("{id} {name} on {}", robot.name()));
                }
                assert!(
                    d < 1.0,
                    "{id} {name} on {}: limb error {:.2}° against {:.2}° for the original",
                    robot.name(),
                    r.limb_error_mean_deg,
                    base
                );
                assert_eq!(r.joint_limit_violations, 0, "{id} {name} on {}", robot.name());
            }
        }
    }
    eprintln!("largest change of the mean limb error: {:.3}° ({})", worst.0, worst.1);
}

#[test]
fn detection_says_what_it_found() {
    let library = common::library();
    let clip = original(&library, "cmu_07_01");
    let (_, r) = read(&clip.clone().renamed(MIXAMO, "mixamorig:").scaled(5.6444).z_up().write());
    assert_eq!(r.settings.naming, "mixamo");
    assert_eq!(r.unit, "cm");
    assert_eq!(r.settings.axes, FileAxes { up: SignedAxis::PosZ, left: SignedAxis::PosX });
    assert!(r.settings.skip_first_frame, "{}", r.first_frame);
    assert_eq!(r.settings.joint_names.get("mixamorig:Spine2").map(String::as_str), Some("Spine1"));
    let (_, r) = read(&clip.clone().without_first_frame().write());
    assert!(!r.settings.skip_first_frame, "{}", r.first_frame);
    // Inches: a 1.3 m head height is ~51 inches.
    let (_, r) = read(&clip.scaled(0.056444 / 0.0254).write());
    assert_eq!(r.unit, "inch");
}

#[test]
fn unmappable_and_broken_files_are_refused_with_the_reason() {
    let library = common::library();
    let clip = original(&library, "cmu_07_01");
    let text = clip.clone().renamed(&[("Head", "Kopf"), ("LeftHand", "HandL")], "").write();
    let bvh = Bvh::parse(&text).unwrap();
    let err = detect(&bvh, &ImportOptions::default()).unwrap_err();
    let ImportError::UnmappedJoints { naming, missing, .. } = &err else { panic!("{err}") };
    assert_eq!(naming, "cmu");
    assert!(missing.iter().any(|m| m.starts_with("Head")) && missing.iter().any(|m| m.starts_with("LeftHand")), "{err}");
    assert!(err.to_string().contains("Kopf"), "the message lists the file's joints: {err}");

    let dir = tempdir("broken");
    let lib = MotionLibrary::load_with_user(&common::motions_dir(), Some(&dir)).unwrap();
    let new = NewMotion { file_name: "cut.bvh".into(), ..NewMotion::default() };
    let full = clip.write();
    // Cut in the middle of the hierarchy: the parser's line number reaches the user.
    let cut: String = full.lines().take(40).collect::<Vec<_>>().join("\n");
    let err = user::add(&lib, cut.as_bytes(), &new).unwrap_err();
    assert!(matches!(err, UserMotionError::Bvh { .. }), "{err}");
    assert!(err.to_string().starts_with("cut.bvh: BVH line "), "{err}");
    let err = user::add(&lib, &[0xff, 0xfe, 0x00], &new).unwrap_err();
    assert!(matches!(err, UserMotionError::NotText(0)), "{err}");
    let err = user::add(&lib, &vec![b' '; user::MAX_BVH_BYTES + 1], &new).unwrap_err();
    assert!(matches!(err, UserMotionError::TooLarge { .. }), "{err}");
    let err = user::add(&lib, text.as_bytes(), &new).unwrap_err();
    assert!(matches!(err, UserMotionError::Import { .. }), "{err}");
    let bad_category = NewMotion { category: Some("Not OK".into()), ..new.clone() };
    assert!(matches!(user::add(&lib, full.as_bytes(), &bad_category), Err(UserMotionError::Invalid(_))));
    // Nothing was written by any refusal.
    assert!(!dir.join("manifest.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}

fn tempdir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ictrl-user-motions-{tag}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

#[test]
fn user_clips_are_added_listed_loaded_and_removed() {
    let shipped = common::motions_dir();
    let manifest_before = std::fs::read(shipped.join("manifest.json")).unwrap();
    let dir = tempdir("roundtrip");
    let library = MotionLibrary::load_with_user(&shipped, Some(&dir)).unwrap();
    assert_eq!(library.len(), 39);
    let clip = original(&library, "cmu_07_01").renamed(MIXAMO, "mixamorig:").z_up();
    let new = NewMotion {
        file_name: "My Walk.bvh".into(),
        text: Some("a person walks forward, from Blender".into()),
        category: Some("walk".into()),
        options: ImportOptions::default(),
    };
    let added = user::add(&library, clip.write().as_bytes(), &new).unwrap();
    assert_eq!(added.entry.id, "user_my_walk");
    let again = user::add(&library, clip.write().as_bytes(), &new).unwrap();
    assert_eq!(again.entry.id, "user_my_walk_2", "a second clip of the same name gets a fresh id");

    let library = MotionLibrary::load_with_user(&shipped, Some(&dir)).unwrap();
    assert_eq!(library.len(), 41);
    let entry = library.get("user_my_walk").unwrap();
    assert!(entry.user && entry.tags == ["user"] && entry.category == "walk");
    assert_eq!(library.search("blender")[0].entry.id, "user_my_walk");
    assert_eq!(library.in_category("walk").len(), 17 + 2);
    let stats = entry.stats.as_ref().unwrap();
    assert!(stats.mean_root_speed_mps > 0.5 && stats.mean_root_speed_mps < 2.0, "{stats:?}");
    // It loads as the original does.
    let loaded = library.load_clip("user_my_walk").unwrap();
    let (expected, _) = read(&original(&library, "cmu_07_01").write());
    assert_eq!(loaded.num_frames(), expected.num_frames());
    let hand = |m: &HumanMotion, k: usize| m.frames()[k].positions[m.joint_index("LeftHand").unwrap()];
    assert!((hand(&loaded, 50) - hand(&expected, 50)).norm() < 1e-6);

    // Shipped clips cannot be removed; user clips can, and the library no longer lists them.
    assert!(matches!(user::remove(&library, "cmu_07_01"), Err(UserMotionError::Shipped(_))));
    assert!(matches!(user::remove(&library, "nope"), Err(UserMotionError::Unknown(_))));
    user::remove(&library, "user_my_walk").unwrap();
    let library = MotionLibrary::load_with_user(&shipped, Some(&dir)).unwrap();
    assert_eq!(library.len(), 40);
    assert!(library.get("user_my_walk").is_none() && !dir.join("user_my_walk.bvh").exists());
    assert_eq!(std::fs::read(shipped.join("manifest.json")).unwrap(), manifest_before);
    std::fs::remove_dir_all(&dir).ok();
}
