//! Rewards, the same for every robot (DESIGN.md §5): `r = Σ ω·exp(−λ·D)` over six tracking terms, plus the
//! contact and termination penalties.
//!
//! Rewards are data: [`TERMS`] is the one list of terms, each a row with its name, the key and default of its
//! weight in [`RewardConfig`], and the function that measures it on a step ([`StepScene`]). A new term is one
//! measure function and one row; [`score`] is the only place that turns measures into reward, and the config,
//! the per-step [`RewardTerms`], their logs (`reward/<name>`) and their JSON all follow the table.
//!
//! The table also holds DeepMimic's imitation reward (Peng et al. 2018, eq. 4–8: pose, velocity, end-effector
//! and centre-of-mass terms, weights 0.65 / 0.1 / 0.15 / 0.1), the `dm_*` terms, for the DeepMimic baseline
//! ([`RewardConfig::deepmimic`]). They are *optional* terms: unused (weight 0) in I-CTRL runs, and then left
//! out of configs, reports and logs, which therefore read as they did before the terms existed. The AMP
//! baseline's task reward, `root_follow`, is optional in the same way ([`RewardConfig::amp`]).
//!
//! Taken literally from the paper's table, the energy term is `1e-6 · exp(−‖τ·q̇‖)`: at most 1e-6, so it
//! barely shapes learning. We keep it as written (and log it) rather than invent another form.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::de::Error as _;
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::track::TrackFrame;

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

/// How a term turns its measure into reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Weight {
    /// `ω · exp(−λ·D)` of a distance `D` (written `{"weight": ω, "lambda": λ}`).
    Exp(ExpTerm),
    /// `−λ` when the event happened (measure 1), else 0 (written as the number λ).
    Penalty(f64),
}

impl Weight {
    /// A weight that gives no reward whatever the measure.
    pub fn is_zero(&self) -> bool {
        match self {
            Weight::Exp(t) => t.weight == 0.0,
            Weight::Penalty(lambda) => *lambda == 0.0,
        }
    }

    /// The reward of `measure`.
    pub fn eval(&self, measure: f64) -> f64 {
        match self {
            Weight::Exp(t) => t.eval(measure),
            Weight::Penalty(lambda) => {
                if measure > 0.5 {
                    -lambda
                } else {
                    0.0
                }
            }
        }
    }
}

/// What a term is measured on: the robot after one step and the (clean) reference frame it should match.
pub struct StepScene<'a> {
    pub goal: &'a TrackFrame,
    pub root: &'a Isometry3<f64>,
    pub torso: &'a Isometry3<f64>,
    /// Joint positions (rad) and velocities (rad/s) after the step, and the velocities one step before.
    pub q: &'a [f64],
    pub qd: &'a [f64],
    pub prev_qd: &'a [f64],
    pub dt_s: f64,
    /// Left and right foot link origins in the world (m).
    pub feet: [[f64; 3]; 2],
    /// Hands and feet (the track's end-effector points) in the world (m), in the order of the goal's.
    pub end_effectors: &'a [[f64; 3]],
    /// Centre of mass in the world (m).
    pub com: [f64; 3],
    pub contacts: [bool; 2],
    /// The largest joint power norm `‖τ ⊙ q̇‖` over the step's physics substeps (W).
    pub power_w: f64,
    pub fell: bool,
}

/// One reward term.
pub struct Term {
    /// Its name in logs and reports (`reward/<name>`, `reward_terms.<name>`).
    pub name: &'static str,
    /// The key of its weight in [`RewardConfig`]'s JSON.
    pub key: &'static str,
    /// Its weight by default (the paper's).
    pub default: Weight,
    /// A term runs do not use by default (weight 0): configs, reports and logs leave it out while it is
    /// unused, and read its absence as unused.
    pub optional: bool,
    /// Its measure: a distance for an exponential term, 1 or 0 (the event happened or not) for a penalty.
    pub measure: fn(&StepScene) -> f64,
}

const fn exp(weight: f64, lambda: f64) -> Weight {
    Weight::Exp(ExpTerm { weight, lambda })
}

fn event(happened: bool) -> f64 {
    if happened { 1.0 } else { 0.0 }
}

/// Every reward term, in the order of logs and reports.
pub const TERMS: [Term; 13] = [
    Term {
        name: "torso_pos",
        key: "torso_pos",
        default: exp(0.5, 10.0),
        optional: false,
        measure: |s| torso_pos_distance(&vec3(&s.torso.translation.vector), &vec3(&s.goal.torso_pose_world.translation.vector)),
    },
    Term {
        name: "torso_rot",
        key: "torso_rot",
        default: exp(0.5, 10.0),
        optional: false,
        measure: |s| torso_rot_distance(&quat(&s.torso.rotation), &quat(&s.goal.torso_pose_world.rotation)),
    },
    Term {
        name: "joint",
        key: "joint",
        default: exp(1.0, 5.0),
        optional: false,
        measure: |s| joint_distance(s.q, &s.goal.q_rad),
    },
    Term {
        name: "foot",
        key: "foot",
        default: exp(0.5, 10.0),
        optional: false,
        measure: |s| foot_distance(&s.feet, &s.goal.feet_world),
    },
    Term { name: "energy", key: "energy", default: exp(1e-6, 1.0), optional: false, measure: |s| s.power_w },
    Term {
        name: "smooth",
        key: "smooth",
        default: exp(0.3, 0.1),
        optional: false,
        measure: |s| smooth_distance(s.qd, s.prev_qd, s.dt_s),
    },
    Term {
        name: "contact",
        key: "contact_penalty",
        default: Weight::Penalty(1.0),
        optional: false,
        measure: |s| event(s.contacts != s.goal.contacts),
    },
    Term {
        name: "terminate",
        key: "terminate_penalty",
        default: Weight::Penalty(20.0),
        optional: false,
        measure: |s| event(s.fell),
    },
    Term {
        name: "dm_pose",
        key: "dm_pose",
        default: exp(0.0, 2.0),
        optional: true,
        measure: |s| dm_pose_distance(s.q, &s.goal.q_rad, s.root, &s.goal.root_pose_world),
    },
    Term {
        name: "dm_velocity",
        key: "dm_velocity",
        default: exp(0.0, 0.1),
        optional: true,
        measure: |s| squared(s.qd.iter().zip(&s.goal.qd_rad_s).map(|(a, b)| a - b)),
    },
    Term {
        name: "dm_end_effector",
        key: "dm_end_effector",
        default: exp(0.0, 40.0),
        optional: true,
        measure: |s| dm_end_effector_distance(s.end_effectors, &s.goal.end_effectors_world),
    },
    Term {
        name: "dm_com",
        key: "dm_com",
        default: exp(0.0, 10.0),
        optional: true,
        measure: |s| squared(s.com.iter().zip(&s.goal.com_world).map(|(a, b)| a - b)),
    },
    Term {
        name: "root_follow",
        key: "root_follow",
        default: exp(0.0, 10.0),
        optional: true,
        measure: |s| squared((0..2).map(|k| s.root.translation.vector[k] - s.goal.root_pose_world.translation.vector[k])),
    },
];

/// How many terms there are.
pub const N_TERMS: usize = TERMS.len();

/// The index of the term named `name` in [`TERMS`].
pub fn term_index(name: &str) -> Option<usize> {
    TERMS.iter().position(|t| t.name == name)
}

/// Every term's reward for one step. A term at weight 0 is not measured (it gives 0 whatever its measure):
/// an I-CTRL step computes none of DeepMimic's terms, a DeepMimic step none of I-CTRL's.
pub fn score(config: &RewardConfig, scene: &StepScene) -> RewardTerms {
    RewardTerms(std::array::from_fn(|i| {
        let weight = config.weights[i];
        if weight.is_zero() { 0.0 } else { weight.eval((TERMS[i].measure)(scene)) }
    }))
}

/// The reward of a step whose physics blew up: the termination penalty alone.
pub fn diverged(config: &RewardConfig) -> RewardTerms {
    let mut terms = RewardTerms::default();
    let i = term_index("terminate").expect("the terminate term is in the table");
    terms.0[i] = config.weights[i].eval(1.0);
    terms
}

/// The weight of every term, in the order of [`TERMS`] (DESIGN.md §5; defaults are the paper's). Written as
/// one JSON object with each term's weight under its `key`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardConfig {
    pub weights: [Weight; N_TERMS],
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self { weights: TERMS.map(|t| t.default) }
    }
}

impl RewardConfig {
    /// Replaces the weight of the term whose config key is `key`: an exponential term's ω (its λ kept) or a
    /// penalty's λ. `w` must be finite and non-negative.
    pub fn set_weight(&mut self, key: &str, w: f64) -> Result<(), String> {
        let i = TERMS.iter().position(|t| t.key == key).ok_or_else(|| {
            let known: Vec<&str> = TERMS.iter().map(|t| t.key).collect();
            format!("unknown reward term '{key}' (known: {})", known.join(", "))
        })?;
        if !(w.is_finite() && w >= 0.0) {
            return Err(format!("reward weight {key}={w} must be finite and non-negative"));
        }
        self.weights[i] = match self.weights[i] {
            Weight::Exp(e) => Weight::Exp(ExpTerm { weight: w, ..e }),
            Weight::Penalty(_) => Weight::Penalty(w),
        };
        Ok(())
    }

    /// The weight of the term named `name`.
    pub fn weight(&self, name: &str) -> Option<Weight> {
        term_index(name).map(|i| self.weights[i])
    }

    /// DeepMimic's imitation reward (Peng et al. 2018): `0.65·exp(−2·Σ‖q̂ ⊖ q‖²) + 0.1·exp(−0.1·Σ‖q̇̂ − q̇‖²) +
    /// 0.15·exp(−40·Σ‖p̂_e − p_e‖²) + 0.1·exp(−10·‖p̂_c − p_c‖²)`, every I-CTRL term at weight 0. A fall ends
    /// the episode (early termination) without a penalty: the reward is positive, so an ended episode loses
    /// what it would have earned.
    pub fn deepmimic() -> Self {
        let weights = TERMS.map(|t| match (t.name, t.default) {
            ("dm_pose", _) => exp(0.65, 2.0),
            ("dm_velocity", _) => exp(0.1, 0.1),
            ("dm_end_effector", _) => exp(0.15, 40.0),
            ("dm_com", _) => exp(0.1, 10.0),
            (_, Weight::Exp(e)) => exp(0.0, e.lambda),
            (_, Weight::Penalty(_)) => Weight::Penalty(0.0),
        });
        Self { weights }
    }

    /// The task reward of the AMP baseline: follow the reference root over the ground,
    /// `0.5·exp(−10·‖p̂_xy − p_xy‖²)` (the root's horizontal position, m), every other term at weight 0. The
    /// style reward, the other half of an AMP step's reward, comes from the discriminator and is added by the
    /// learner. As for DeepMimic, a fall ends the episode without a penalty.
    pub fn amp() -> Self {
        let weights = TERMS.map(|t| match (t.name, t.default) {
            ("root_follow", _) => exp(0.5, 10.0),
            (_, Weight::Exp(e)) => exp(0.0, e.lambda),
            (_, Weight::Penalty(_)) => Weight::Penalty(0.0),
        });
        Self { weights }
    }

    /// Whether the term at `index` of [`TERMS`] is written and logged: every term but an unused optional one.
    pub fn uses(&self, index: usize) -> bool {
        !TERMS[index].optional || !self.weights[index].is_zero()
    }
}

impl Serialize for RewardConfig {
    /// Every term's weight under its key, but an unused optional term's.
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(None)?;
        for (i, (term, weight)) in TERMS.iter().zip(&self.weights).enumerate() {
            if self.uses(i) {
                map.serialize_entry(term.key, weight)?;
            }
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for RewardConfig {
    /// Every term's key must be there with a weight of its kind (an optional term's may be absent: unused);
    /// other keys are ignored.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let mut given: BTreeMap<String, serde_json::Value> = BTreeMap::deserialize(deserializer)?;
        let mut weights = TERMS.map(|t| t.default);
        for (term, weight) in TERMS.iter().zip(&mut weights) {
            let value = match given.remove(term.key) {
                Some(v) => v,
                None if term.optional => continue,
                None => return Err(D::Error::missing_field(term.key)),
            };
            *weight = match term.default {
                Weight::Exp(_) => Weight::Exp(serde_json::from_value(value).map_err(|e| {
                    D::Error::custom(format!("reward weight '{}': {e} (expected {{weight, lambda}})", term.key))
                })?),
                Weight::Penalty(_) => Weight::Penalty(serde_json::from_value(value).map_err(|e| {
                    D::Error::custom(format!("reward weight '{}': {e} (expected a number)", term.key))
                })?),
            };
        }
        Ok(Self { weights })
    }
}

/// Every term of one step's reward (or of an average), in the order of [`TERMS`]. Written as one JSON object
/// with each term's value under its name.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RewardTerms(pub [f64; N_TERMS]);

impl RewardTerms {
    /// The term names, in order.
    pub fn names() -> impl Iterator<Item = &'static str> {
        TERMS.iter().map(|t| t.name)
    }

    /// The value of the term named `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        term_index(name).map(|i| self.0[i])
    }

    /// The step's reward: the sum of all terms.
    pub fn total(&self) -> f64 {
        self.0.iter().sum()
    }

    /// Values in the order of [`TERMS`].
    pub fn values(&self) -> [f64; N_TERMS] {
        self.0
    }

    /// The terms that are written (JSON, logs, recordings): every term but an unused optional one (value 0).
    pub fn written(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        TERMS.iter().zip(self.0).filter(|(t, v)| !t.optional || *v != 0.0).map(|(t, v)| (t.name, v))
    }

    /// Adds `other` term by term (for averages).
    pub fn add(&mut self, other: &RewardTerms) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a += b;
        }
    }

    /// Multiplies every term by `k`.
    pub fn scaled(&self, k: f64) -> RewardTerms {
        RewardTerms(self.0.map(|x| x * k))
    }
}

impl Serialize for RewardTerms {
    /// Every term's value under its name, but an optional term's that is 0 (unused).
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(None)?;
        for (name, value) in self.written() {
            map.serialize_entry(name, &value)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for RewardTerms {
    /// Every term must be there (an optional term's absence reads as 0); other keys are ignored.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let given: BTreeMap<String, f64> = BTreeMap::deserialize(deserializer)?;
        let mut terms = RewardTerms::default();
        for (term, value) in TERMS.iter().zip(&mut terms.0) {
            *value = match given.get(term.name) {
                Some(v) => *v,
                None if term.optional => 0.0,
                None => return Err(D::Error::missing_field(term.name)),
            };
        }
        Ok(terms)
    }
}

fn vec3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// `[w, x, y, z]`.
fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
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

/// DeepMimic's pose distance: `Σ_j (q_j − q̂_j)²` over the joints (each one rotation axis, so the
/// quaternion difference of the paper is the angle difference) plus the squared angle between the root
/// orientations (rad²).
pub fn dm_pose_distance(q: &[f64], q_ref: &[f64], root: &Isometry3<f64>, root_ref: &Isometry3<f64>) -> f64 {
    squared(q.iter().zip(q_ref).map(|(a, b)| a - b)) + root.rotation.angle_to(&root_ref.rotation).powi(2)
}

/// DeepMimic's end-effector distance: `Σ_e ‖p_e − p̂_e‖²` (m²).
pub fn dm_end_effector_distance(p: &[[f64; 3]], p_ref: &[[f64; 3]]) -> f64 {
    squared(p.iter().flatten().zip(p_ref.iter().flatten()).map(|(a, b)| a - b))
}

fn squared(it: impl Iterator<Item = f64>) -> f64 {
    it.map(|x| x * x).sum()
}

fn l2(it: impl Iterator<Item = f64>) -> f64 {
    squared(it).sqrt()
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, Vector3};

    use super::*;

    fn frame() -> TrackFrame {
        TrackFrame {
            root_pose_world: Isometry3::identity(),
            root_linvel_world: Vector3::zeros(),
            root_angvel_world: Vector3::zeros(),
            q_rad: vec![0.0, 0.0],
            qd_rad_s: vec![0.0, 0.0],
            torso_pose_world: Isometry3::from_parts(Translation3::new(1.0, 2.0, 0.8), UnitQuaternion::identity()),
            feet_world: [[0.0; 3], [0.0; 3]],
            contacts: [true, true],
            keypoints_root: Vec::new(),
            end_effectors_world: vec![[0.0; 3], [1.0, 0.0, 0.0]],
            com_world: [0.0, 0.0, 0.5],
        }
    }

    /// `score` over the table: every term from its measure and weight, by hand.
    #[test]
    fn a_step_scores_every_term_of_the_table() {
        let goal = frame();
        let torso = Isometry3::from_parts(
            Translation3::new(1.3, 2.4, 0.8),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2),
        );
        let root = Isometry3::identity();
        let scene = StepScene {
            goal: &goal,
            root: &root,
            torso: &torso,
            q: &[3.0, 4.0],
            qd: &[1.0, 0.0],
            prev_qd: &[0.0, 0.0],
            dt_s: 0.5,
            feet: [[0.1, 0.0, 0.0], [0.1, 0.0, 0.0]],
            end_effectors: &[[0.0; 3], [1.0, 0.0, 0.0]],
            com: [0.0, 0.0, 0.5],
            contacts: [true, false],
            power_w: 2.0,
            fell: true,
        };
        let terms = score(&RewardConfig::default(), &scene);
        let want = [
            ("torso_pos", 0.5 * (-10.0f64 * 0.5).exp()),
            ("torso_rot", 0.5 * (-10.0f64 * 0.2).exp()),
            ("joint", (-5.0f64 * 5.0).exp()),
            ("foot", 0.5 * (-10.0 * 0.02f64.sqrt()).exp()),
            ("energy", 1e-6 * (-2.0f64).exp()),
            ("smooth", 0.3 * (-0.1f64 * 2.0).exp()),
            ("contact", -1.0),
            ("terminate", -20.0),
        ];
        for (name, value) in want {
            let got = terms.get(name).expect(name);
            assert!((got - value).abs() <= 1e-9 * value.abs(), "{name}: {got} vs {value}");
        }
        assert_eq!(terms.total(), terms.values().iter().sum::<f64>());
        let calm = StepScene { contacts: [true, true], fell: false, ..scene };
        let terms = score(&RewardConfig::default(), &calm);
        assert_eq!((terms.get("contact"), terms.get("terminate")), (Some(0.0), Some(0.0)));
        let mut want = [0.0; N_TERMS];
        want[7] = -20.0;
        assert_eq!(diverged(&RewardConfig::default()).values(), want);
        for name in ["dm_pose", "dm_velocity", "dm_end_effector", "dm_com"] {
            assert_eq!(terms.get(name), Some(0.0), "{name} is unused in I-CTRL");
        }
    }

    /// The robot of the baselines' tiny cases against `goal`: joints at (0.8, 0.1) rad moving at (1, 3)
    /// rad/s, one hand at (0, 0.2, 0) and the other at (1, 0, 0), the centre of mass at 0.4 m, no foot on the
    /// ground, fallen.
    fn baseline_scene<'a>(goal: &'a TrackFrame, root: &'a Isometry3<f64>, torso: &'a Isometry3<f64>) -> StepScene<'a> {
        StepScene {
            goal,
            root,
            torso,
            q: &[0.8, 0.1],
            qd: &[1.0, 3.0],
            prev_qd: &[0.0, 0.0],
            dt_s: 1.0 / 60.0,
            feet: [[0.0; 3]; 2],
            end_effectors: &[[0.0, 0.2, 0.0], [1.0, 0.0, 0.0]],
            com: [0.0, 0.0, 0.4],
            contacts: [false, false],
            power_w: 100.0,
            fell: true,
        }
    }

    /// DeepMimic's reward on a tiny case, by hand: two joints off by 0.3 and −0.4 rad, the root turned by
    /// 0.1 rad, joint velocities off by 1 and 2 rad/s, one hand 0.2 m away, the centre of mass 0.1 m low.
    #[test]
    fn deepmimic_s_reward_matches_the_paper_s_formula() {
        let goal = TrackFrame { q_rad: vec![0.5, 0.5], qd_rad_s: vec![0.0, 1.0], ..frame() };
        let root = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1),
        );
        let torso = Isometry3::identity();
        let scene = baseline_scene(&goal, &root, &torso);
        let config = RewardConfig::deepmimic();
        let terms = score(&config, &scene);
        let pose = 0.65 * (-2.0f64 * (0.09 + 0.16 + 0.01)).exp();
        let velocity = 0.1 * (-0.1f64 * (1.0 + 4.0)).exp();
        let end_effector = 0.15 * (-40.0f64 * 0.04).exp();
        let com = 0.1 * (-10.0f64 * 0.01).exp();
        for (name, value) in [("dm_pose", pose), ("dm_velocity", velocity), ("dm_end_effector", end_effector), ("dm_com", com)] {
            let got = terms.get(name).expect(name);
            assert!((got - value).abs() <= 1e-12, "{name}: {got} vs {value}");
        }
        assert!((terms.total() - (pose + velocity + end_effector + com)).abs() <= 1e-12, "only DeepMimic's terms count");
        assert_eq!(terms.get("terminate"), Some(0.0), "early termination, no penalty");
        // Its config and terms are written with every term; I-CTRL's without the unused ones.
        let written = serde_json::to_value(config).expect("json");
        assert_eq!(written["dm_pose"], serde_json::json!({"weight": 0.65, "lambda": 2.0}));
        assert_eq!(serde_json::from_value::<RewardConfig>(written).expect("read back"), config);
        let values = serde_json::to_value(terms).expect("json");
        assert_eq!(values.as_object().map(|o| o.len()), Some(N_TERMS - 1), "all but the unused root_follow");
        assert_eq!(serde_json::from_value::<RewardTerms>(values).expect("read back"), terms);
    }

    /// AMP's task reward on a tiny case, by hand: the root 0.3 m and 0.4 m off the reference's over the
    /// ground and 1 m above it (height does not count); nothing else is scored.
    #[test]
    fn amp_s_task_reward_follows_the_root_over_the_ground() {
        let goal = frame();
        let root = Isometry3::translation(0.3, -0.4, 1.0);
        let torso = Isometry3::identity();
        let scene = baseline_scene(&goal, &root, &torso);
        let terms = score(&RewardConfig::amp(), &scene);
        let want = 0.5 * (-10.0f64 * 0.25).exp();
        assert!((terms.get("root_follow").expect("term") - want).abs() <= 1e-12, "{terms:?}");
        assert!((terms.total() - want).abs() <= 1e-12, "only the task term counts");
        let written = serde_json::to_value(RewardConfig::amp()).expect("json");
        assert_eq!(written["root_follow"], serde_json::json!({"weight": 0.5, "lambda": 10.0}));
        assert!(written.get("dm_pose").is_none(), "DeepMimic's terms are unused");
        assert_eq!(serde_json::from_value::<RewardConfig>(written).expect("read back"), RewardConfig::amp());
    }

    /// The JSON of the weights and of the terms is what checkpoints and reports have always held.
    #[test]
    fn weights_and_terms_keep_their_json() {
        let written = serde_json::to_string(&RewardConfig::default()).expect("json");
        assert_eq!(
            written,
            r#"{"torso_pos":{"weight":0.5,"lambda":10.0},"torso_rot":{"weight":0.5,"lambda":10.0},"joint":{"weight":1.0,"lambda":5.0},"foot":{"weight":0.5,"lambda":10.0},"energy":{"weight":1e-6,"lambda":1.0},"smooth":{"weight":0.3,"lambda":0.1},"contact_penalty":1.0,"terminate_penalty":20.0}"#
        );
        assert_eq!(serde_json::from_str::<RewardConfig>(&written).expect("read back"), RewardConfig::default());
        let mut tree: serde_json::Value = serde_json::from_str(&written).expect("tree");
        tree["contact_penalty"] = serde_json::json!({"weight": 1.0, "lambda": 1.0});
        let err = serde_json::from_value::<RewardConfig>(tree.clone()).expect_err("a penalty is a number");
        assert!(err.to_string().contains("contact_penalty"), "{err}");
        tree.as_object_mut().expect("object").remove("contact_penalty");
        let err = serde_json::from_value::<RewardConfig>(tree).expect_err("missing");
        assert!(err.to_string().contains("contact_penalty"), "{err}");

        let terms = RewardTerms([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let written = serde_json::to_string(&terms).expect("json");
        assert_eq!(
            written,
            r#"{"torso_pos":1.0,"torso_rot":2.0,"joint":3.0,"foot":4.0,"energy":5.0,"smooth":6.0,"contact":7.0,"terminate":8.0}"#
        );
        assert_eq!(serde_json::from_str::<RewardTerms>(&written).expect("read back"), terms);
        assert!(serde_json::from_str::<RewardTerms>(r#"{"joint": 1.0}"#).is_err());
    }
}
