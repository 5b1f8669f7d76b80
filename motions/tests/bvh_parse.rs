//! Every shipped CMU clip parses, with the frame counts, skeleton and rate the manifest and README give.

mod common;

use ictrl_motions::{Bvh, Channel, HumanMotion, HumanMotionConfig};

/// The CMU skeleton of `motions/README.md`, in file order, as `(joint, parent)`.
const CMU_JOINTS: [(&str, Option<&str>); 31] = [
    ("Hips", None),
    ("LHipJoint", Some("Hips")),
    ("LeftUpLeg", Some("LHipJoint")),
    ("LeftLeg", Some("LeftUpLeg")),
    ("LeftFoot", Some("LeftLeg")),
    ("LeftToeBase", Some("LeftFoot")),
    ("RHipJoint", Some("Hips")),
    ("RightUpLeg", Some("RHipJoint")),
    ("RightLeg", Some("RightUpLeg")),
    ("RightFoot", Some("RightLeg")),
    ("RightToeBase", Some("RightFoot")),
    ("LowerBack", Some("Hips")),
    ("Spine", Some("LowerBack")),
    ("Spine1", Some("Spine")),
    ("Neck", Some("Spine1")),
    ("Neck1", Some("Neck")),
    ("Head", Some("Neck1")),
    ("LeftShoulder", Some("Spine1")),
    ("LeftArm", Some("LeftShoulder")),
    ("LeftForeArm", Some("LeftArm")),
    ("LeftHand", Some("LeftForeArm")),
    ("LeftFingerBase", Some("LeftHand")),
    ("LeftHandIndex1", Some("LeftFingerBase")),
    ("LThumb", Some("LeftHand")),
    ("RightShoulder", Some("Spine1")),
    ("RightArm", Some("RightShoulder")),
    ("RightForeArm", Some("RightArm")),
    ("RightHand", Some("RightForeArm")),
    ("RightFingerBase", Some("RightHand")),
    ("RightHandIndex1", Some("RightFingerBase")),
    ("RThumb", Some("RightHand")),
];

#[test]
fn every_clip_parses_with_the_manifest_frame_count_and_the_cmu_skeleton() {
    let library = common::library();
    assert_eq!(library.len(), 39);
    for entry in library.list() {
        let bvh = library
            .load_bvh(&entry.id)
            .unwrap_or_else(|e| panic!("{}: {e}", entry.id));
        assert_eq!(bvh.num_frames(), entry.frames, "{}: frame count", entry.id);
        assert_eq!(
            entry.motion_frames,
            [1, entry.frames],
            "{}: motion_frames",
            entry.id
        );
        assert_eq!(entry.motion_frame_count(), entry.frames - 1, "{}", entry.id);
        assert_eq!(bvh.fps(), entry.fps, "{}: fps", entry.id);
        assert_eq!(bvh.frames().count(), entry.frames, "{}", entry.id);
        assert_eq!(bvh.num_channels(), 96, "{}", entry.id);

        let names: Vec<&str> = bvh.joints().iter().map(|j| j.name.as_str()).collect();
        let expected: Vec<&str> = CMU_JOINTS.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, expected, "{}: joints", entry.id);
        for (joint, (_, parent)) in bvh.joints().iter().zip(CMU_JOINTS) {
            let parent_name = joint.parent.map(|p| bvh.joints()[p].name.as_str());
            assert_eq!(
                parent_name, parent,
                "{}: parent of {}",
                entry.id, joint.name
            );
        }
        use Channel::*;
        assert_eq!(
            bvh.joints()[0].channels,
            [
                Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation
            ]
        );
        for joint in &bvh.joints()[1..] {
            assert_eq!(
                joint.channels,
                [Zrotation, Yrotation, Xrotation],
                "{}: {}",
                entry.id,
                joint.name
            );
        }
        let with_end_site: Vec<&str> = bvh
            .joints()
            .iter()
            .filter(|j| j.end_site.is_some())
            .map(|j| j.name.as_str())
            .collect();
        assert_eq!(
            with_end_site,
            [
                "LeftToeBase",
                "RightToeBase",
                "Head",
                "LeftHandIndex1",
                "LThumb",
                "RightHandIndex1",
                "RThumb"
            ]
        );
    }
}

#[test]
fn channel_values_land_in_the_right_place() {
    // 02_01: the first two frame lines, checked by hand.
    let library = common::library();
    let bvh = library.load_bvh("cmu_02_01").expect("parse");
    let frame0 = bvh.frame(0).expect("frame 0");
    assert_eq!(&frame0[..6], &[10.4194, 16.7048, -30.1003, 0.0, 0.0, 0.0]);
    let left_up_leg = &bvh.joints()[bvh.joint_index("LeftUpLeg").expect("joint")];
    assert_eq!(left_up_leg.first_channel, 9);
    assert_eq!(frame0[left_up_leg.first_channel], -21.0);
    assert_eq!(left_up_leg.offset.as_slice(), &[1.65674, -1.80282, 0.62477]);
    assert_eq!(bvh.frame_time_s(), 0.0083333);
    assert!(bvh.frame(bvh.num_frames()).is_none());
}

#[test]
fn parsing_is_deterministic_bit_for_bit() {
    let library = common::library();
    let text = common::clip_text(&library, "cmu_07_01");
    let a = Bvh::parse(&text).expect("parse");
    let b = Bvh::parse(&text).expect("parse");
    assert_eq!(a.joints(), b.joints());
    let bits = |bvh: &Bvh| {
        bvh.frames()
            .flatten()
            .map(|v| v.to_bits())
            .collect::<Vec<u64>>()
    };
    assert_eq!(bits(&a), bits(&b));

    let config = HumanMotionConfig {
        target_fps: Some(50.0),
        ..HumanMotionConfig::default()
    };
    let ha = HumanMotion::from_bvh(&a, &config).expect("convert");
    let hb = HumanMotion::from_bvh(&b, &config).expect("convert");
    let pose_bits = |h: &HumanMotion| {
        h.frames()
            .iter()
            .flat_map(|f| {
                let p = f.positions.iter().flat_map(|p| p.iter().copied());
                let q = f.rotations.iter().flat_map(|q| q.coords.iter().copied());
                p.chain(q).collect::<Vec<f64>>()
            })
            .map(f64::to_bits)
            .collect::<Vec<u64>>()
    };
    assert_eq!(pose_bits(&ha), pose_bits(&hb));
}

#[test]
fn crlf_line_endings_parse_the_same() {
    let library = common::library();
    let text = common::clip_text(&library, "cmu_09_03");
    let lf = Bvh::parse(&text).expect("LF");
    let crlf = Bvh::parse(&text.replace('\n', "\r\n")).expect("CRLF");
    assert_eq!(lf, crlf);
}
