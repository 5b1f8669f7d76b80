//! [`RetargetReport`]: how well a reference follows its human motion (docs/DESIGN.md §11), for any retargeter.
//!
//! * Limb-direction error: per frame, the angle between each robot segment (between the configured points,
//!   see [`RetargetMap`]) and the same human segment, and between each robot foot's forward axis (its zero-pose
//!   x axis) and the human foot's; mean and max over all frames and limbs, and per limb.
//! * Joint-limit violations: joint values outside `[lower_rad, upper_rad]` (frames × joints).
//! * Foot penetration: the deepest point of any foot collision shape below z = 0.
//! * Floating: mean height of the lowest point of the feet flagged in contact.
//! * Foot sliding: horizontal travel of a foot link origin between consecutive frames in which that foot is in
//!   contact, summed over the clip (total) and divided by the number of contact phases; the same measure of
//!   the human ankle joints × scale is given for comparison (a human foot rolls heel to toe, so it is not 0).

use std::collections::BTreeMap;

use ictrl_robots::Robot;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::human::HumanMotion;
use crate::retarget::error::{Result, RetargetError};
use crate::retarget::mapping::{FOOT_FRAMES, RetargetMap};
use crate::retarget::reference::ReferenceMotion;

/// Mean and max direction error of one limb, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LimbError {
    pub mean_deg: f64,
    pub max_deg: f64,
}

/// Quality of one retargeted reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RetargetReport {
    pub robot: String,
    pub motion_id: String,
    /// `<id>/<version>` of the retargeter.
    pub retargeter: String,
    pub num_frames: usize,
    /// Mean limb-direction error over all frames and limbs, degrees.
    pub limb_error_mean_deg: f64,
    /// Largest limb-direction error of any frame and limb, degrees.
    pub limb_error_max_deg: f64,
    /// Per limb (`left_thigh`, `left_foot`, ...).
    pub limbs: BTreeMap<String, LimbError>,
    /// Joint values outside their limits (must be 0).
    pub joint_limit_violations: usize,
    /// Deepest foot collision point below the ground over the clip, m (0 if none).
    pub max_foot_penetration_m: f64,
    /// Mean height of the lowest point of the feet in contact, m (floating; 0 is ideal).
    pub contact_foot_height_mean_m: f64,
    /// Horizontal travel of the feet while in contact, summed over the clip, m.
    pub foot_slide_total_m: f64,
    /// `foot_slide_total_m` per contact phase, m.
    pub foot_slide_per_contact_m: f64,
    /// Number of contact phases (runs of contact frames of one foot).
    pub contact_phases: usize,
    /// The same sliding measure for the human ankle joints, scaled by `robot.config.scale`, m.
    pub human_foot_slide_total_m: f64,
    /// Wall time of the retargeting, s.
    pub elapsed_s: f64,
    /// Frames retargeted per second of wall time (one core).
    pub frames_per_s: f64,
}

/// Measures `reference` against `human` (the motion it was retargeted from); `elapsed_s` is the time the
/// retargeting took.
pub fn evaluate(
    robot: &Robot,
    human: &HumanMotion,
    reference: &ReferenceMotion,
    elapsed_s: f64,
) -> Result<RetargetReport> {
    reference.check(robot)?;
    if reference.num_frames() != human.num_frames() {
        return Err(RetargetError::InvalidReference {
            robot: reference.robot.clone(),
            motion: reference.motion_id.clone(),
            detail: format!(
                "{} frames, the human motion {}",
                reference.num_frames(),
                human.num_frames()
            ),
        });
    }
    let map = RetargetMap::new(robot, human)?;
    let names = map.limb_names();
    let feet: Vec<(usize, usize)> = FOOT_FRAMES
        .iter()
        .filter_map(|(_, joint)| {
            map.frames
                .iter()
                .find(|f| f.human_name == *joint)
                .map(|f| (f.human, f.link))
        })
        .collect();
    let foot_rest: Vec<_> = feet
        .iter()
        .map(|(_, link)| map.frames.iter().find(|f| f.link == *link).map(|f| f.rest))
        .collect();
    let mut sums = vec![0.0; names.len()];
    let mut maxes = vec![0.0_f64; names.len()];
    let mut violations = 0;
    let mut max_pen: f64 = 0.0;
    let (mut contact_height, mut contact_count) = (0.0, 0usize);
    let (mut slide, mut human_slide, mut phases) = (0.0, 0.0, 0usize);
    let scale = robot.config.scale;
    let mut poses = Vec::new();
    // Robot feet, scaled human ankles and contacts of the previous frame.
    type Feet = ([Vector3<f64>; 2], [Vector3<f64>; 2], [bool; 2]);
    let mut prev_feet: Option<Feet> = None;
    let angle = |a: Vector3<f64>, b: Vector3<f64>| {
        let (a, b) = (a.normalize(), b.normalize());
        a.cross(&b).norm().atan2(a.dot(&b)).to_degrees()
    };
    for (frame, h) in reference.frames.iter().zip(human.frames()) {
        for (j, q) in robot.model.joints.iter().zip(&frame.q_ref_rad) {
            if !(j.lower_rad..=j.upper_rad).contains(q) {
                violations += 1;
            }
        }
        robot
            .model
            .forward_kinematics_into(&frame.root_pose_world(), &frame.q_ref_rad, &mut poses);
        let mut errors = Vec::with_capacity(names.len());
        for s in &map.segments {
            let robot_dir =
                map.point_world(s.robot[1], &poses) - map.point_world(s.robot[0], &poses);
            errors.push(angle(
                robot_dir,
                h.positions[s.human[1]] - h.positions[s.human[0]],
            ));
        }
        for ((human_joint, link), rest) in feet.iter().zip(&foot_rest) {
            let rest = rest.unwrap_or_default();
            let robot_fwd = poses[*link].rotation * rest.inverse() * Vector3::x();
            errors.push(angle(robot_fwd, h.rotations[*human_joint] * Vector3::x()));
        }
        for (i, e) in errors.iter().enumerate() {
            sums[i] += e;
            maxes[i] = maxes[i].max(*e);
        }
        let low = map.feet_min_z(&poses);
        max_pen = max_pen.max(-low[0].min(low[1]));
        for (contact, z) in frame.contacts.iter().zip(low) {
            if *contact {
                contact_height += z;
                contact_count += 1;
            }
        }
        let robot_feet = frame.feet_pos_world();
        let human_feet = map.human_feet.map(|[_, ankle]| h.positions[ankle] * scale);
        if let Some((prev_r, prev_h, prev_c)) = prev_feet {
            for f in 0..2 {
                if prev_c[f] && frame.contacts[f] {
                    slide += (robot_feet[f] - prev_r[f]).xy().norm();
                    human_slide += (human_feet[f] - prev_h[f]).xy().norm();
                }
                if frame.contacts[f] && !prev_c[f] {
                    phases += 1;
                }
            }
        } else {
            phases += frame.contacts.iter().filter(|c| **c).count();
        }
        prev_feet = Some((robot_feet, human_feet, frame.contacts));
    }
    let n = reference.num_frames() as f64;
    let limbs: BTreeMap<String, LimbError> = names
        .iter()
        .zip(sums.iter().zip(&maxes))
        .map(|(name, (s, m))| {
            (
                name.to_string(),
                LimbError {
                    mean_deg: s / n,
                    max_deg: *m,
                },
            )
        })
        .collect();
    let count = names.len().max(1) as f64;
    Ok(RetargetReport {
        robot: reference.robot.clone(),
        motion_id: reference.motion_id.clone(),
        retargeter: reference.retargeter.clone(),
        num_frames: reference.num_frames(),
        limb_error_mean_deg: sums.iter().sum::<f64>() / (n * count),
        limb_error_max_deg: maxes.iter().copied().fold(0.0, f64::max),
        limbs,
        joint_limit_violations: violations,
        max_foot_penetration_m: max_pen,
        contact_foot_height_mean_m: if contact_count > 0 {
            contact_height / contact_count as f64
        } else {
            0.0
        },
        foot_slide_total_m: slide,
        foot_slide_per_contact_m: if phases > 0 {
            slide / phases as f64
        } else {
            0.0
        },
        contact_phases: phases,
        human_foot_slide_total_m: human_slide,
        elapsed_s,
        frames_per_s: if elapsed_s > 0.0 { n / elapsed_s } else { 0.0 },
    })
}
