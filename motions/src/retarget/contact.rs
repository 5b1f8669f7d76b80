//! Foot contacts of a human motion, from the height and speed of the toe and ankle joints.
//!
//! A foot is in contact at a frame when its toe joint (`LeftToeBase`) is below `toe_height_m` and slower than
//! `speed_m_s`, or its ankle joint (`LeftFoot`) is below `ankle_height_m` and slower than `speed_m_s`.
//! Heights are the joints' world z in human metres (the CMU floor is z ≈ 0: a planted toe joint sits at
//! 0.02–0.065 m, a planted ankle joint at 0.06–0.12 m in the shipped clips, a swinging toe passes 0.05 m at
//! 4–5 m/s); speeds are central differences. Single-frame contacts and single-frame gaps are then removed
//! (a 3-frame majority filter).

use serde::{Deserialize, Serialize};

use crate::human::HumanMotion;

/// Thresholds of the human foot-contact rule (defaults measured on the shipped CMU clips, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactThresholds {
    /// Toe joint height below which the toe may be in contact, m (default: `0.08`).
    pub toe_height_m: f64,
    /// Ankle joint height below which the heel may be in contact, m (default: `0.12`).
    pub ankle_height_m: f64,
    /// Joint speed below which a low joint is in contact, m/s (default: `0.5`).
    pub speed_m_s: f64,
}

impl Default for ContactThresholds {
    fn default() -> Self {
        Self {
            toe_height_m: 0.08,
            ankle_height_m: 0.12,
            speed_m_s: 0.5,
        }
    }
}

/// Per-frame contacts `[left, right]` of `human`; `feet` are the `[toe, ankle]` joint indices of each foot.
pub(crate) fn detect_contacts(
    human: &HumanMotion,
    feet: [[usize; 2]; 2],
    t: &ContactThresholds,
) -> Vec<[bool; 2]> {
    let frames = human.frames();
    let n = frames.len();
    let fps = human.fps();
    let speed = |k: usize, j: usize| {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        if a == b {
            return 0.0;
        }
        (frames[b].positions[j] - frames[a].positions[j]).norm() * fps / (b - a) as f64
    };
    let raw: Vec<[bool; 2]> = (0..n)
        .map(|k| {
            feet.map(|[toe, ankle]| {
                let p = &frames[k].positions;
                (p[toe].z < t.toe_height_m && speed(k, toe) < t.speed_m_s)
                    || (p[ankle].z < t.ankle_height_m && speed(k, ankle) < t.speed_m_s)
            })
        })
        .collect();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            [0, 1].map(|f| {
                if k == 0 || k + 1 == n {
                    return raw[k][f];
                }
                let votes = [raw[a][f], raw[k][f], raw[b][f]]
                    .iter()
                    .filter(|c| **c)
                    .count();
                votes >= 2
            })
        })
        .collect()
}
