//! The bounded residual action, the paper's core idea (DESIGN.md §3):
//! `q_des = q_ref + a`, `a = δ_g ⊙ tanh(u)` per joint group `g`, or `a = action_scale · u` when δ = ∞
//! (the "w/o constraints" ablation). `u = 0` tracks the reference with PD alone.

use ictrl_robots::JointGroup;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// The paper's bounds: arms 10°, legs and torso 30°.
pub const PAPER_DELTA_DEG: Delta = Delta { legs_deg: 30.0, torso_deg: 30.0, arms_deg: 10.0 };

/// Largest finite δ accepted (degrees); larger values are an input error, ∞ means unbounded.
pub const MAX_FINITE_DELTA_DEG: f64 = 180.0;

/// Scale of the unbounded residual: `a = action_scale · u` (rad per unit of `u`). Ours: 0.5 rad, so that the
/// initial policy's `u ~ N(0, 1)` perturbs about as much as δ = 30°.
pub const UNBOUNDED_ACTION_SCALE_RAD: f64 = 0.5;

/// How the policy's raw action `u` becomes the PD targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// I-CTRL: `q_des = q_ref + a(u)`, the bounded residual ([`ResidualMap`]).
    #[default]
    Residual,
    /// DeepMimic: the policy outputs the PD targets themselves, `q_des = m + h·u` per joint with `m` and `h`
    /// the midpoint and half-width of its limits (ours: `u ∈ [−1, 1]` spans the joint); the reference
    /// reaches the policy only through its observation.
    Targets,
}

impl ActionMode {
    pub fn is_residual(&self) -> bool {
        *self == ActionMode::Residual
    }
}

/// The PD target of raw output `u` in [`ActionMode::Targets`] for a joint with limits `[lower, upper]` (rad),
/// clamped to them. A non-finite `u` counts as 0; a joint without finite limits is centred on 0 with a
/// half-width of π.
pub fn target_from_action(u: f32, lower: f64, upper: f64) -> f64 {
    let u = if u.is_finite() { u as f64 } else { 0.0 };
    let (mid, half) = if lower.is_finite() && upper.is_finite() {
        (0.5 * (lower + upper), 0.5 * (upper - lower))
    } else {
        (0.0, std::f64::consts::PI)
    };
    (mid + half * u).clamp(lower, upper)
}

/// Residual bound per joint group, in degrees. `f64::INFINITY` means unbounded; in JSON write `null`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Delta {
    #[serde(with = "inf_as_null")]
    pub legs_deg: f64,
    #[serde(with = "inf_as_null")]
    pub torso_deg: f64,
    #[serde(with = "inf_as_null")]
    pub arms_deg: f64,
}

impl Default for Delta {
    fn default() -> Self {
        PAPER_DELTA_DEG
    }
}

impl Delta {
    /// All groups unbounded (the "w/o constraints" ablation).
    pub const UNBOUNDED: Delta = Delta { legs_deg: f64::INFINITY, torso_deg: f64::INFINITY, arms_deg: f64::INFINITY };

    /// δ of `group` in degrees.
    pub fn of(&self, group: JointGroup) -> f64 {
        match group {
            JointGroup::Legs => self.legs_deg,
            JointGroup::Torso => self.torso_deg,
            JointGroup::Arms => self.arms_deg,
        }
    }

    /// Checks every bound: a number in `[0, 180]` degrees, or +∞. NaN, negative and larger values fail.
    pub fn validate(&self) -> Result<()> {
        for g in JointGroup::ALL {
            let d = self.of(g);
            let ok = d == f64::INFINITY || (d.is_finite() && (0.0..=MAX_FINITE_DELTA_DEG).contains(&d));
            if !ok {
                return Err(SimError::Invalid(format!(
                    "delta for {} must be between 0 and {MAX_FINITE_DELTA_DEG} degrees (or unbounded), got {d}",
                    g.as_str()
                )));
            }
        }
        Ok(())
    }
}

/// Maps raw policy outputs to joint targets for one robot.
#[derive(Debug, Clone)]
pub struct ResidualMap {
    groups: Vec<JointGroup>,
    /// δ per joint in radians (∞ for unbounded).
    delta_rad: Vec<f64>,
}

impl ResidualMap {
    pub fn new(groups: Vec<JointGroup>, delta: &Delta) -> Result<Self> {
        let mut map = Self { delta_rad: vec![0.0; groups.len()], groups };
        map.set_delta(delta)?;
        Ok(map)
    }

    /// Changes δ; allowed at any time, also mid-episode.
    pub fn set_delta(&mut self, delta: &Delta) -> Result<()> {
        delta.validate()?;
        for (d, g) in self.delta_rad.iter_mut().zip(&self.groups) {
            *d = delta.of(*g).to_radians();
        }
        Ok(())
    }

    /// δ per joint (rad).
    pub fn delta_rad(&self) -> &[f64] {
        &self.delta_rad
    }

    /// The residual `a` for raw output `u` (non-finite entries of `u` count as 0).
    pub fn residual(&self, u: &[f32], out: &mut [f64]) {
        for ((a, &ui), &d) in out.iter_mut().zip(u).zip(&self.delta_rad) {
            let ui = if ui.is_finite() { ui as f64 } else { 0.0 };
            *a = if d.is_infinite() { UNBOUNDED_ACTION_SCALE_RAD * ui } else { d * ui.tanh() };
        }
    }
}

mod inf_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_infinite() && *v > 0.0 { s.serialize_none() } else { s.serialize_f64(*v) }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}
