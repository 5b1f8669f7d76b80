//! Reading a BVH from any common source: which joint is which, which axis is up, what the length unit is and
//! whether frame 0 is a synthetic T-pose, found from the file itself ([`detect`]).
//!
//! The retargeter looks joints up by this project's CMU names. A file named otherwise is mapped by
//! [`NAMINGS`]: for each naming, the file names of every joint the retargeter needs. Names are compared without
//! a namespace prefix (`mixamorig:Hips`, `mixamorig1:Hips`, `mixamorig_Hips` are `Hips`) and ignoring ASCII
//! case. Of the namings that map every required joint, the one mapping the most joints is used (the first on a
//! tie); when none does, the error names the joints the closest naming could not find.
//!
//! The rest pose is the hierarchy's `OFFSET`s with every rotation zero (the BVH convention; for CMU and most
//! rigs a T-pose). From it:
//!
//! * **up** is the file axis closest to the direction from the feet to the head, and **left** the axis closest
//!   to the direction from the right hip to the left hip (when the rest pose is not upright, up and left come
//!   from the median over the clip's frames of the same directions);
//! * the **unit** is the common one (m, cm, mm, inch, or CMU's 0.056444 m) that makes
//!   the feet-to-head height closest to [`TYPICAL_HEAD_HEIGHT_M`];
//! * **frame 0** is dropped when it is a T-pose (arms horizontal and sideways, legs straight down) that the
//!   clip jumps away from (the cgspeed CMU conversion starts every clip so); a clip that starts in motion, or
//!   stands in a T-pose before moving off smoothly, keeps it.
//!
//! Every choice can be overridden ([`ImportOptions`]) and is recorded with the clip ([`ImportSettings`]) so it is
//! loaded the same way every time.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::bvh::Bvh;
use crate::human::{CMU_UNIT_M, FileAxes, HumanMotion, HumanMotionConfig, HumanMotionError, SignedAxis};

/// Height of the head joint above the ankle joints of a standing adult, metres (the unit guess aims here).
pub const TYPICAL_HEAD_HEIGHT_M: f64 = 1.35;

/// The joints the retargeter needs, by their CMU names.
pub const REQUIRED_JOINTS: &[&str] = &[
    "Hips",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
    "Spine",
    "Spine1",
    "Head",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightArm",
    "RightForeArm",
    "RightHand",
];

/// Joints mapped when present (not needed by the retargeter, named for the human preview).
pub const OPTIONAL_JOINTS: &[&str] = &["LowerBack", "Neck", "LeftShoulder", "RightShoulder"];

/// A skeleton naming: for each CMU joint name, the names it may have in the file (first match wins).
pub struct Naming {
    pub name: &'static str,
    pub joints: &'static [(&'static str, &'static [&'static str])],
}

/// The namings [`detect`] knows, tried in this order.
pub const NAMINGS: &[Naming] = &[
    Naming {
        name: "cmu",
        joints: &[
            ("Hips", &["Hips"]),
            ("LeftUpLeg", &["LeftUpLeg"]),
            ("LeftLeg", &["LeftLeg"]),
            ("LeftFoot", &["LeftFoot"]),
            ("LeftToeBase", &["LeftToeBase"]),
            ("RightUpLeg", &["RightUpLeg"]),
            ("RightLeg", &["RightLeg"]),
            ("RightFoot", &["RightFoot"]),
            ("RightToeBase", &["RightToeBase"]),
            ("LowerBack", &["LowerBack"]),
            ("Spine", &["Spine"]),
            ("Spine1", &["Spine1"]),
            ("Neck", &["Neck"]),
            ("Head", &["Head"]),
            ("LeftShoulder", &["LeftShoulder"]),
            ("LeftArm", &["LeftArm"]),
            ("LeftForeArm", &["LeftForeArm"]),
            ("LeftHand", &["LeftHand"]),
            ("RightShoulder", &["RightShoulder"]),
            ("RightArm", &["RightArm"]),
            ("RightForeArm", &["RightForeArm"]),
            ("RightHand", &["RightHand"]),
        ],
    },
    // Mixamo (with or without the `mixamorig:` prefix) and LAFAN1 / Ubisoft, which differ only in the toe:
    // three spine joints, the last one carrying the neck and shoulders.
    Naming {
        name: "mixamo",
        joints: &[
            ("Hips", &["Hips"]),
            ("LeftUpLeg", &["LeftUpLeg"]),
            ("LeftLeg", &["LeftLeg"]),
            ("LeftFoot", &["LeftFoot"]),
            ("LeftToeBase", &["LeftToeBase", "LeftToe"]),
            ("RightUpLeg", &["RightUpLeg"]),
            ("RightLeg", &["RightLeg"]),
            ("RightFoot", &["RightFoot"]),
            ("RightToeBase", &["RightToeBase", "RightToe"]),
            ("LowerBack", &["Spine"]),
            ("Spine", &["Spine1"]),
            ("Spine1", &["Spine2"]),
            ("Neck", &["Neck"]),
            ("Head", &["Head"]),
            ("LeftShoulder", &["LeftShoulder"]),
            ("LeftArm", &["LeftArm"]),
            ("LeftForeArm", &["LeftForeArm"]),
            ("LeftHand", &["LeftHand"]),
            ("RightShoulder", &["RightShoulder"]),
            ("RightArm", &["RightArm"]),
            ("RightForeArm", &["RightForeArm"]),
            ("RightHand", &["RightHand"]),
        ],
    },
    // SMPL / SMPL-X body joints as BVH exporters of AMASS write them (`L_Hip` or `left_hip`).
    Naming {
        name: "smpl",
        joints: &[
            ("Hips", &["Pelvis"]),
            ("LeftUpLeg", &["L_Hip", "left_hip"]),
            ("LeftLeg", &["L_Knee", "left_knee"]),
            ("LeftFoot", &["L_Ankle", "left_ankle"]),
            ("LeftToeBase", &["L_Foot", "left_foot"]),
            ("RightUpLeg", &["R_Hip", "right_hip"]),
            ("RightLeg", &["R_Knee", "right_knee"]),
            ("RightFoot", &["R_Ankle", "right_ankle"]),
            ("RightToeBase", &["R_Foot", "right_foot"]),
            ("LowerBack", &["Spine1"]),
            ("Spine", &["Spine2"]),
            ("Spine1", &["Spine3"]),
            ("Neck", &["Neck"]),
            ("Head", &["Head"]),
            ("LeftShoulder", &["L_Collar", "left_collar"]),
            ("LeftArm", &["L_Shoulder", "left_shoulder"]),
            ("LeftForeArm", &["L_Elbow", "left_elbow"]),
            ("LeftHand", &["L_Wrist", "left_wrist"]),
            ("RightShoulder", &["R_Collar", "right_collar"]),
            ("RightArm", &["R_Shoulder", "right_shoulder"]),
            ("RightForeArm", &["R_Elbow", "right_elbow"]),
            ("RightHand", &["R_Wrist", "right_wrist"]),
        ],
    },
];

/// Length units [`detect`] chooses from: name and metres per unit.
/// CMU's unit is among them: its clips are passed around renamed. An inch file of a person under about 1.1 m
/// reads as CMU units; [`ImportOptions::unit_m`] sets the unit by hand.
pub const UNITS: &[(&str, f64)] =
    &[("m", 1.0), ("cm", 0.01), ("mm", 0.001), ("inch", 0.0254), ("cmu", CMU_UNIT_M)];

/// Choices the caller makes instead of [`detect`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportOptions {
    /// Metres per file length unit.
    pub unit_m: Option<f64>,
    /// The file axis pointing up.
    pub up: Option<SignedAxis>,
    /// Whether frame 0 is a T-pose to drop.
    pub skip_first_frame: Option<bool>,
}

/// How a clip is read, as [`detect`] found it (stored with a user's clip).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImportSettings {
    /// The skeleton naming (`cmu`, `mixamo`, `smpl`).
    pub naming: String,
    /// File joint name → CMU name, for every joint renamed.
    pub joint_names: BTreeMap<String, String>,
    pub unit_m: f64,
    pub axes: FileAxes,
    pub skip_first_frame: bool,
}

impl ImportSettings {
    /// The conversion of this clip at `target_fps` (`None`: the file's rate).
    pub fn config(&self, target_fps: Option<f64>) -> HumanMotionConfig {
        HumanMotionConfig {
            unit_m: self.unit_m,
            skip_first_frame: self.skip_first_frame,
            target_fps,
            axes: self.axes,
            joint_names: self.joint_names.clone(),
        }
    }
}

/// What [`detect`] decided and why, for the user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImportReport {
    pub settings: ImportSettings,
    /// `m`, `cm`, `mm`, `inch`, `cmu` or `given`.
    pub unit: String,
    /// Feet-to-head height of the rest pose (or of the clip's median frame), metres.
    pub head_height_m: f64,
    /// Whether up and left were read from the rest pose (else from the clip's frames).
    pub axes_from_rest_pose: bool,
    /// Why frame 0 was kept or dropped.
    pub first_frame: String,
    /// Frame rate and frames of the file.
    pub source_fps: f64,
    pub source_frames: usize,
    /// File joints that no required or optional joint maps to (kept under their own names).
    pub unmapped_joints: Vec<String>,
}

/// Why a BVH cannot be read as a human motion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    #[error(
        "cannot map the skeleton's joints: the closest naming ({naming}) finds no {}; the file's joints are {}",
        missing.join(", "), joints.join(", ")
    )]
    UnmappedJoints {
        naming: String,
        missing: Vec<String>,
        joints: Vec<String>,
    },
    #[error("the skeleton is degenerate: {0}")]
    Degenerate(String),
    #[error("the length unit must be a positive, finite number of metres, got {0}")]
    BadUnit(f64),
    #[error(transparent)]
    Human(#[from] HumanMotionError),
}

/// A joint name without a namespace prefix (`mixamorig:`, `mixamorig1_`, `rig:`), lower-cased.
fn bare(name: &str) -> String {
    let name = name.rsplit(':').next().unwrap_or(name);
    let lower = name.to_ascii_lowercase();
    if let Some(rest) = lower.strip_prefix("mixamorig") {
        let rest = rest.trim_start_matches(|c: char| c.is_ascii_digit());
        if let Some(rest) = rest.strip_prefix('_') {
            return rest.to_string();
        }
    }
    lower
}

/// The file joint for each CMU name under `naming`, and the required names it lacks.
fn map_names(naming: &Naming, file_names: &[String]) -> (BTreeMap<String, String>, Vec<String>) {
    let bare_names: Vec<String> = file_names.iter().map(|n| bare(n)).collect();
    let mut used = BTreeSet::new();
    let mut map = BTreeMap::new();
    let mut missing = Vec::new();
    for (cmu, aliases) in naming.joints {
        let found = aliases.iter().find_map(|alias| {
            let alias = alias.to_ascii_lowercase();
            (0..file_names.len()).find(|&i| bare_names[i] == alias && !used.contains(&i))
        });
        match found {
            Some(i) => {
                used.insert(i);
                map.insert(file_names[i].clone(), (*cmu).to_string());
            }
            None if REQUIRED_JOINTS.contains(cmu) => {
                missing.push(format!("{cmu} (as {})", aliases.join(" or ")));
            }
            None => {}
        }
    }
    (map, missing)
}

/// Rest-pose positions of every joint (file units and axes), root at the origin.
fn rest_positions(bvh: &Bvh) -> Vec<Vector3<f64>> {
    let mut rest: Vec<Vector3<f64>> = Vec::with_capacity(bvh.joints().len());
    for joint in bvh.joints() {
        let p = match joint.parent {
            Some(p) => rest[p] + joint.offset,
            None => Vector3::zeros(),
        };
        rest.push(p);
    }
    rest
}

/// Median of each component.
fn median(vectors: &[Vector3<f64>]) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    for k in 0..3 {
        let mut c: Vec<f64> = vectors.iter().map(|v| v[k]).filter(|x| x.is_finite()).collect();
        if c.is_empty() {
            continue;
        }
        c.sort_by(f64::total_cmp);
        out[k] = c[c.len() / 2];
    }
    out
}

/// Whether `v` lies within ~37° of one axis (its largest component is at least 0.8 of its length).
fn axis_aligned(v: &Vector3<f64>) -> bool {
    let n = v.norm();
    n > 0.0 && v.amax() >= 0.8 * n
}

/// Finds the naming, axes, unit and first-frame handling of `bvh`, with `options` taking precedence.
pub fn detect(bvh: &Bvh, options: &ImportOptions) -> Result<ImportReport, ImportError> {
    let file_names: Vec<String> = bvh.joints().iter().map(|j| j.name.clone()).collect();
    let mut best: Option<(&Naming, Vec<String>)> = None;
    let mut chosen: Option<(&Naming, BTreeMap<String, String>)> = None;
    for naming in NAMINGS {
        let (map, missing) = map_names(naming, &file_names);
        if missing.is_empty() {
            // Namings share names (CMU's `Spine` is Mixamo's lowest spine joint): the one that maps the most
            // joints wins, the earlier one on a tie.
            if chosen.as_ref().is_none_or(|(_, m)| map.len() > m.len()) {
                chosen = Some((naming, map));
            }
        } else if best.as_ref().is_none_or(|(_, m)| missing.len() < m.len()) {
            best = Some((naming, missing));
        }
    }
    let Some((naming, mut joint_names)) = chosen else {
        let (naming, missing) = best.expect("at least one naming");
        return Err(ImportError::UnmappedJoints {
            naming: naming.name.to_string(),
            missing,
            joints: file_names,
        });
    };
    // File joints that keep their name must not shadow a CMU name given to another joint.
    let taken: BTreeSet<String> = joint_names.values().cloned().collect();
    let mut unmapped_joints = Vec::new();
    for name in &file_names {
        if joint_names.contains_key(name) {
            continue;
        }
        unmapped_joints.push(name.clone());
        if taken.contains(name) {
            joint_names.insert(name.clone(), format!("{name} (file)"));
        }
    }
    joint_names.retain(|file, cmu| file != cmu);
    let index = |cmu: &str| {
        let file = joint_names
            .iter()
            .find(|(_, c)| c.as_str() == cmu)
            .map(|(f, _)| f.as_str())
            .unwrap_or(cmu);
        bvh.joint_index(file).expect("mapped joints exist in the file")
    };
    let [head, lfoot, rfoot, lhip, rhip] = ["Head", "LeftFoot", "RightFoot", "LeftUpLeg", "RightUpLeg"].map(index);

    // Up and left from the rest pose, else from the clip (file axes, file units).
    let rest = rest_positions(bvh);
    let up_of = |p: &[Vector3<f64>]| p[head] - (p[lfoot] + p[rfoot]) / 2.0;
    let left_of = |p: &[Vector3<f64>]| p[lhip] - p[rhip];
    let mut up_vec = up_of(&rest);
    let mut left_vec = left_of(&rest);
    let from_rest = axis_aligned(&up_vec);
    if !from_rest {
        // FK in the file's own axes: up Z and left Y make the axis map the identity.
        let raw = HumanMotion::from_bvh(
            bvh,
            &HumanMotionConfig {
                unit_m: 1.0,
                skip_first_frame: false,
                target_fps: None,
                axes: FileAxes { up: SignedAxis::PosZ, left: SignedAxis::PosY },
                joint_names: BTreeMap::new(),
            },
        )?;
        let frames = raw.frames();
        let ups: Vec<Vector3<f64>> = frames.iter().map(|f| up_of(&f.positions)).collect();
        let lefts: Vec<Vector3<f64>> = frames.iter().map(|f| left_of(&f.positions)).collect();
        up_vec = median(&ups);
        left_vec = median(&lefts);
    }
    let up = match options.up {
        Some(up) => up,
        None => {
            if !(up_vec.norm() > 0.0) {
                return Err(ImportError::Degenerate("the head is where the feet are".into()));
            }
            SignedAxis::dominant(&up_vec)
        }
    };
    let mut left_flat = left_vec;
    left_flat[up.index()] = 0.0;
    let left = if axis_aligned(&left_flat) && left_flat.amax() > 0.3 * left_vec.norm() {
        SignedAxis::dominant(&left_flat)
    } else {
        // No clear hip axis: any horizontal axis only turns the whole clip about the vertical.
        let i = (up.index() + 1) % 3;
        SignedAxis::dominant(&Vector3::from_fn(|k, _| f64::from(u8::from(k == i))))
    };
    let axes = FileAxes { up, left };
    let head_height_file = up_vec.dot(&up.vector());
    if !(head_height_file > 0.0) {
        return Err(ImportError::Degenerate(format!(
            "the head is not above the feet along the up axis {up}"
        )));
    }

    let (unit, unit_m) = match options.unit_m {
        Some(u) if u.is_finite() && u > 0.0 => ("given".to_string(), u),
        Some(u) => return Err(ImportError::BadUnit(u)),
        None => {
            let (name, u) = UNITS
                .iter()
                .min_by(|a, b| {
                    let miss = |u: f64| (head_height_file * u / TYPICAL_HEAD_HEIGHT_M).ln().abs();
                    miss(a.1).total_cmp(&miss(b.1))
                })
                .expect("units");
            (name.to_string(), *u)
        }
    };

    let mut settings = ImportSettings {
        naming: naming.name.to_string(),
        joint_names,
        unit_m,
        axes,
        skip_first_frame: false,
    };
    let (skip, first_frame) = match options.skip_first_frame {
        Some(skip) => (skip, format!("{} as asked", if skip { "dropped" } else { "kept" })),
        None => {
            let motion = HumanMotion::from_bvh(bvh, &settings.config(None))?;
            first_frame_is_tpose(&motion)
        }
    };
    settings.skip_first_frame = skip;
    Ok(ImportReport {
        settings,
        unit,
        head_height_m: head_height_file * unit_m,
        axes_from_rest_pose: from_rest,
        first_frame,
        source_fps: bvh.fps(),
        source_frames: bvh.num_frames(),
        unmapped_joints,
    })
}

/// Whether frame 0 of `motion` (all frames, CMU names, metres, robot axes) is a T-pose the clip jumps away
/// from, and the reason in words.
fn first_frame_is_tpose(motion: &HumanMotion) -> (bool, String) {
    let frames = motion.frames();
    if frames.len() < 3 {
        return (false, "kept: the clip is too short to tell".into());
    }
    let j = |name: &str| motion.joint_index(name).expect("required joints are mapped");
    let f0 = &frames[0].positions;
    let dir = |p: &[Vector3<f64>], a: usize, b: usize| (p[b] - p[a]).try_normalize(1e-9);
    let left = (f0[j("LeftUpLeg")] - f0[j("RightUpLeg")]).xy().try_normalize(1e-9);
    let down = -Vector3::z();
    let arm_ok = |shoulder: &str, hand: &str, side: f64| {
        dir(f0, j(shoulder), j(hand)).zip(left).is_some_and(|(d, l)| {
            d.z.abs() < 25f64.to_radians().sin() && side * d.xy().dot(&l) > 35f64.to_radians().cos()
        })
    };
    let leg_ok = |hip: &str, foot: &str| {
        dir(f0, j(hip), j(foot)).is_some_and(|d| d.dot(&down) > 20f64.to_radians().cos())
    };
    let tpose = arm_ok("LeftArm", "LeftHand", 1.0)
        && arm_ok("RightArm", "RightHand", -1.0)
        && leg_ok("LeftUpLeg", "LeftFoot")
        && leg_ok("RightUpLeg", "RightFoot");
    if !tpose {
        return (false, "kept: frame 0 is not a T-pose".into());
    }
    let root = j("Hips");
    // Mean root-relative joint displacement between two frames, metres.
    let step = |a: usize, b: usize| {
        let (pa, pb) = (&frames[a].positions, &frames[b].positions);
        let n = pa.len() as f64;
        pa.iter().zip(pb).map(|(x, y)| ((y - pb[root]) - (x - pa[root])).norm()).sum::<f64>() / n
    };
    let jump = step(0, 1);
    let mut steps: Vec<f64> = (1..frames.len().min(121) - 1).map(|k| step(k, k + 1)).collect();
    steps.sort_by(f64::total_cmp);
    let typical = steps[steps.len() / 2];
    if jump > (4.0 * typical).max(0.01) {
        (true, format!(
            "dropped: frame 0 is a T-pose the clip jumps away from ({:.0} mm per joint, {:.1} mm typical)",
            jump * 1e3,
            typical * 1e3
        ))
    } else {
        (false, "kept: frame 0 is a T-pose but the clip moves on from it smoothly".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespace_prefixes_and_case_are_ignored() {
        assert_eq!(bare("mixamorig:LeftArm"), "leftarm");
        assert_eq!(bare("mixamorig1:Hips"), "hips");
        assert_eq!(bare("mixamorig_Spine2"), "spine2");
        assert_eq!(bare("Character1:rig:L_Hip"), "l_hip");
        assert_eq!(bare("Hips"), "hips");
    }

    #[test]
    fn every_naming_lists_every_required_joint() {
        for naming in NAMINGS {
            for required in REQUIRED_JOINTS {
                assert!(naming.joints.iter().any(|(c, _)| c == required), "{} lacks {required}", naming.name);
            }
            for (cmu, _) in naming.joints {
                assert!(REQUIRED_JOINTS.contains(cmu) || OPTIONAL_JOINTS.contains(cmu), "{cmu}");
            }
        }
    }

    #[test]
    fn axis_text_round_trips() {
        for text in ["x", "y", "z", "-x", "-y", "-z", "+Y"] {
            let axis = SignedAxis::parse(text).expect(text);
            assert_eq!(SignedAxis::parse(&axis.to_string()), Some(axis));
        }
        assert_eq!(SignedAxis::parse("w"), None);
    }
}
