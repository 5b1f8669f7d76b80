//! Rewards, the same for every robot (DESIGN.md §5): `r = Σ ω·exp(−λ·D)` over six tracking terms, plus the
//! contact and termination penalties. One small function per term; weights and λ only in [`RewardConfig`].
//!
//! Taken literally from the paper's table, the energy term is `1e-6 · exp(−‖τ·q̇‖)`: at most 1e-6, so it
//! barely shapes learning. We keep it as written (and log it) rather than invent another form.

use serde::{Deserialize, Serialize};

/// Weight ω and sharpness λ of one exponential term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExpTerm {
    pub weight: f64,
    pub lambda: f64,
}

impl ExpTerm {
    /// `ω · exp(−λ·D)`.
    pub fn eval(&self, distance: f64) -> f64 {
        self.weight * (-self.lambda * distance).exp()
    }
}

/// All reward weights (DESIGN.md §5; defaults are the paper's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RewardConfig {
    pub torso_pos: ExpTerm,
    pub torso_rot: ExpTerm,
    pub joint: ExpTerm,
    pub foot: ExpTerm,
    pub energy: ExpTerm,
    pub smooth: ExpTerm,
    /// Penalty λ when a foot's contact differs from the reference's.
    pub contact_penalty: f64,
    /// Penalty λ when the robot falls.
    pub terminate_penalty: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            torso_pos: ExpTerm { weight: 0.5, lambda: 10.0 },
            torso_rot: ExpTerm { weight: 0.5, lambda: 10.0 },
            joint: ExpTerm { weight: 1.0, lambda: 5.0 },
            foot: ExpTerm { weight: 0.5, lambda: 10.0 },
            energy: ExpTerm { weight: 1e-6, lambda: 1.0 },
            smooth: ExpTerm { weight: 0.3, lambda: 0.1 },
            contact_penalty: 1.0,
            terminate_penalty: 20.0,
        }
    }
}

/// Every term of one step's reward (named as in the config; logged as `reward/<name>`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    pub torso_pos: f64,
    pub torso_rot: f64,
    pub joint: f64,
    pub foot: f64,
    pub energy: f64,
    pub smooth: f64,
    pub contact: f64,
    pub terminate: f64,
}

impl RewardTerms {
    pub const NAMES: [&'static str; 8] =
        ["torso_pos", "torso_rot", "joint", "foot", "energy", "smooth", "contact", "terminate"];

    /// The step's reward: the sum of all terms.
    pub fn total(&self) -> f64 {
        self.values().iter().sum()
    }

    /// Values in the order of [`Self::NAMES`].
    pub fn values(&self) -> [f64; 8] {
        [self.torso_pos, self.torso_rot, self.joint, self.foot, self.energy, self.smooth, self.contact, self.terminate]
    }

    /// Adds `other` term by term (for averages).
    pub fn add(&mut self, other: &RewardTerms) {
        self.torso_pos += other.torso_pos;
        self.torso_rot += other.torso_rot;
        self.joint += other.joint;
        self.foot += other.foot;
        self.energy += other.energy;
        self.smooth += other.smooth;
        self.contact += other.contact;
        self.terminate += other.terminate;
    }

    /// Multiplies every term by `k`.
    pub fn scaled(&self, k: f64) -> RewardTerms {
        let v = self.values().map(|x| x * k);
        RewardTerms {
            torso_pos: v[0],
            torso_rot: v[1],
            joint: v[2],
            foot: v[3],
            energy: v[4],
            smooth: v[5],
            contact: v[6],
            terminate: v[7],
        }
    }
}

/// `‖p_torso − p_ref_torso‖₂` (m).
pub fn torso_pos_distance(p: &[f64; 3], p_ref: &[f64; 3]) -> f64 {
    l2(p.iter().zip(p_ref).map(|(a, b)| a - b))
}

/// Rotation angle between the torso and the reference torso orientations (rad), from unit quaternions
/// `[w, x, y, z]`.
pub fn torso_rot_distance(q: &[f64; 4], q_ref: &[f64; 4]) -> f64 {
    let dot: f64 = q.iter().zip(q_ref).map(|(a, b)| a * b).sum();
    2.0 * dot.abs().clamp(0.0, 1.0).acos()
}

/// `‖q − q_ref‖₂` (rad).
pub fn joint_distance(q: &[f64], q_ref: &[f64]) -> f64 {
    l2(q.iter().zip(q_ref).map(|(a, b)| a - b))
}

/// `‖p_foot − p_ref_foot‖₂` over both feet stacked (m).
pub fn foot_distance(feet: &[[f64; 3]; 2], feet_ref: &[[f64; 3]; 2]) -> f64 {
    l2(feet.iter().flatten().zip(feet_ref.iter().flatten()).map(|(a, b)| a - b))
}

/// `‖τ ⊙ q̇‖₂`, the joint power vector's norm (W).
pub fn energy_distance(tau_nm: &[f64], qd_rad_s: &[f64]) -> f64 {
    l2(tau_nm.iter().zip(qd_rad_s).map(|(t, v)| t * v))
}

/// `‖q̈‖₂` from two joint-velocity samples `dt_s` apart (rad/s²).
pub fn smooth_distance(qd_rad_s: &[f64], qd_prev_rad_s: &[f64], dt_s: f64) -> f64 {
    l2(qd_rad_s.iter().zip(qd_prev_rad_s).map(|(a, b)| (a - b) / dt_s))
}

/// `−λ` when either foot's contact differs from the reference's, else 0.
pub fn contact_penalty(contacts: [bool; 2], contacts_ref: [bool; 2], lambda: f64) -> f64 {
    if contacts != contacts_ref { -lambda } else { 0.0 }
}

/// `−λ` when the robot fell, else 0.
pub fn terminate_penalty(fell: bool, lambda: f64) -> f64 {
    if fell { -lambda } else { 0.0 }
}

fn l2(it: impl Iterator<Item = f64>) -> f64 {
    it.map(|x| x * x).sum::<f64>().sqrt()
}
