//! Per-robot configuration: one TOML file per robot in the repository's `robots/config/` folder.
//!
//! The files are compiled into the binary, so `ictrl` runs from anywhere; the URDF and meshes they point at
//! live in the data directory. A config says only what differs between robots (DESIGN.md §2: kinematics, PD gains,
//! feet/torso links, scale); rewards, δ, PPO and network settings are shared.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Result, RobotError};

/// The robots this project ships, in display order, with their config text.
const CONFIGS: &[(&str, &str)] = &[
    ("bruce", include_str!("../config/bruce.toml")),
    ("h1", include_str!("../config/h1.toml")),
    ("g1", include_str!("../config/g1.toml")),
    ("atlas", include_str!("../config/atlas.toml")),
    ("jvrc1", include_str!("../config/jvrc1.toml")),
];

/// Names of all shipped robots, in display order.
pub fn robot_names() -> Vec<&'static str> {
    CONFIGS.iter().map(|(n, _)| *n).collect()
}

/// A joint group; δ (the residual bound) is set per group (DESIGN.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointGroup {
    Legs,
    Torso,
    Arms,
}

impl JointGroup {
    pub const ALL: [JointGroup; 3] = [JointGroup::Legs, JointGroup::Torso, JointGroup::Arms];

    pub fn as_str(self) -> &'static str {
        match self {
            JointGroup::Legs => "legs",
            JointGroup::Torso => "torso",
            JointGroup::Arms => "arms",
        }
    }
}

/// The paper's figures for a robot (its Table), kept for comparison with the URDF.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperFigures {
    pub dof: usize,
    pub mass_kg: f64,
    pub height_m: f64,
}

/// Actuated joints per group, in the order the policy sees them (legs, then torso, then arms).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Groups {
    pub legs: Vec<String>,
    #[serde(default)]
    pub torso: Vec<String>,
    pub arms: Vec<String>,
}

/// Replaces a URDF joint limit where the upstream file has none that makes sense (BRUCE's URDF gives
/// `lower = upper` and zero effort for every joint).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointOverride {
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub effort_nm: f64,
    pub velocity_rad_s: f64,
}

/// A point fixed in a robot link that stands in for a human joint (DESIGN.md §11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RetargetPoint {
    /// Link the point is fixed in.
    pub link: String,
    /// Position of the point in the link frame, metres (default: the link origin, `[0, 0, 0]`).
    #[serde(default)]
    pub offset_m: [f64; 3],
}

/// How the kinematic retargeter maps a human (CMU) skeleton onto this robot (DESIGN.md §11); the `[retarget]`
/// table of the robot config.
///
/// The retargeter matches the directions of the human segments between joints named in `points` (torso
/// `Hips→Spine1`, head `Spine1→Head`, upper arm `LeftArm→LeftForeArm`, forearm `LeftForeArm→LeftHand`, thigh
/// `LeftUpLeg→LeftLeg`, shin `LeftLeg→LeftFoot`, and the right side) with the directions between the robot
/// points, the hand and foot positions (`LeftHand`, `LeftFoot`, ...), and the orientation of the links in
/// `frames` with the human joint's orientation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RetargetLinks {
    /// Human joint name → the robot point standing in for it. A segment is matched when both its ends are
    /// here; `Hips`, the hips, knees, feet, shoulders, elbows and hands are needed.
    #[serde(default)]
    pub points: BTreeMap<String, RetargetPoint>,
    /// Human joint name → robot link whose world orientation follows that joint's (relative to the link's
    /// orientation in the zero pose, which must match the human's rest pose: feet flat, torso upright).
    #[serde(default)]
    pub frames: BTreeMap<String, String>,
    /// Human joint whose direction from `Hips` is the root's up axis (with the hips' left–right axis): `Spine`
    /// (lower back) for robots whose waist can pitch, so the waist takes the upper spine's bend; `Spine1` (the
    /// whole spine) for robots without, so the root takes it. Default: `Spine`.
    #[serde(default = "default_pelvis_up_joint")]
    pub pelvis_up_joint: String,
}

fn default_pelvis_up_joint() -> String {
    "Spine".into()
}

impl Default for RetargetLinks {
    fn default() -> Self {
        Self { points: BTreeMap::new(), frames: BTreeMap::new(), pelvis_up_joint: default_pelvis_up_joint() }
    }
}

/// One robot's configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Short name used on the command line and in URLs (`bruce`, `h1`, ...).
    pub name: String,
    /// Name for people ("Unitree H1").
    pub display_name: String,
    /// URDF path relative to `<data>/robots`.
    pub urdf: String,
    /// Human-to-robot scale for root positions and linear velocities (DESIGN.md §2).
    pub scale: f64,
    /// Link whose pose is the "torso" of the torso rewards.
    pub torso_link: String,
    /// Left and right foot links (foot rewards, contacts, "a foot may touch the ground").
    pub left_foot: String,
    pub right_foot: String,
    /// For collision meshes the physics cannot read (JVRC-1's `.dae`): a folder, relative to the URDF, of
    /// STL convex hulls with the same file stem in the same link frames.
    #[serde(default)]
    pub collision_mesh_dir: Option<String>,
    pub paper: PaperFigures,
    /// rapier solver substeps per 120 Hz physics step (rapier's `num_solver_iterations`). Default 1.
    #[serde(default = "default_solver_iterations")]
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel iterations inside each substep (rapier's `num_internal_pgs_iterations`).
    /// Default 4; more only where a robot needs it (measured with `ictrl stand`, see the robot's file).
    #[serde(default = "default_pgs_iterations")]
    pub pgs_iterations: usize,
    /// How the multibody's dynamics are computed ([`Dynamics`]). Default `implicit_pd`; policies keep the one they
    /// were trained in (theirs is recorded), so this only decides new runs, PD-only rollouts and benchmarks.
    #[serde(default = "default_dynamics")]
    pub dynamics: Dynamics,
    /// How far apart a link and the ground (or two links) may be for their contact to stay in the solver, in
    /// metres (rapier's prediction distance). Default 1.5 cm; like `dynamics`, policies keep theirs.
    #[serde(default = "default_prediction_distance_m")]
    pub prediction_distance_m: f64,
    pub groups: Groups,
    /// Non-fixed URDF joints beyond the paper's DoF: locked at 0 (DESIGN.md §2).
    #[serde(default)]
    pub locked: Vec<String>,
    /// Standing pose, radians; joints not named are 0.
    #[serde(default)]
    pub default_pose: BTreeMap<String, f64>,
    /// Joint limits that replace the URDF's (documented per robot in its file).
    #[serde(default)]
    pub joint_overrides: BTreeMap<String, JointOverride>,
    #[serde(default)]
    pub retarget: RetargetLinks,
}

fn default_solver_iterations() -> usize {
    1
}

fn default_pgs_iterations() -> usize {
    4
}

fn default_dynamics() -> Dynamics {
    Dynamics::ImplicitPd
}

/// A new run's prediction distance (m): see [`SolverSettings::prediction_distance_m`].
fn default_prediction_distance_m() -> f64 {
    0.015
}

/// rapier's own prediction distance (m), that of every policy trained before the setting was recorded.
pub const RAPIER_PREDICTION_DISTANCE_M: f64 = 0.02;

fn rapier_prediction_distance_m() -> f64 {
    RAPIER_PREDICTION_DISTANCE_M
}

fn is_rapier_prediction_distance_m(d: &f64) -> bool {
    *d == RAPIER_PREDICTION_DISTANCE_M
}

/// How rapier solves one physics step: `solver_iterations` substeps of `pgs_iterations` Gauss-Seidel
/// iterations each. A policy is tied to the settings it was trained with (closed-loop control is sensitive to
/// the integrator), so checkpoints record them and rollouts of a policy use them.
///
/// Cost and accuracy (ours, measured with `ictrl stand` and `ictrl bench env`): rapier recomputes the
/// multibody mass matrix and its LU factors in every substep, the dominant cost of a step, while a PGS
/// iteration only sweeps the constraints once more. One substep of 4 iterations holds BRUCE's stance closer
/// to its target (largest joint error 0.006 rad after 10 s) than 4 substeps of 1 (0.010 rad), at 2.7 times
/// the speed.
///
/// `dynamics` is how each substep computes the multibody's mass matrix, free accelerations and constraint
/// rows ([`Dynamics`]); files written before it existed have none and read as `rapier`, the physics they
/// were trained in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    pub solver_iterations: usize,
    pub pgs_iterations: usize,
    #[serde(default, skip_serializing_if = "Dynamics::is_rapier")]
    pub dynamics: Dynamics,
    /// How far apart two colliders may be for rapier to keep their contact in the solver, in metres (rapier's
    /// `normalized_prediction_distance`, our unit being the metre). Such a speculative contact pushes only if
    /// the gap would close within the step; rapier also keeps a farther contact that closes within a step at
    /// the velocities the step starts with, so the margin covers what the step's own accelerations add.
    /// rapier's 2 cm keeps, for instance, the contacts of BRUCE's shins, which hang 2.0 cm above the ground
    /// when it stands: nine rows each every step that never push, a fifth of the step's cost. At 1.5 cm (the
    /// robots' default since this setting exists) they are gone, and links thrown onto the ground go in as
    /// deep as with 2 cm, where 1 cm and 5 mm let them go deeper (sim/src/physics/world.rs's test). Files
    /// written before it existed have none and read as 2 cm, the physics they were trained in.
    #[serde(default = "rapier_prediction_distance_m", skip_serializing_if = "is_rapier_prediction_distance_m")]
    pub prediction_distance_m: f64,
}

/// How the physics computes a multibody's dynamics each substep, in the order the changes were made and
/// measured (README, "Physics speed"); each includes the ones before it. `crb` and `fast` change the
/// simulation at rounding level (the same quantities computed another way), `crb_explicit` by the integrator,
/// `implicit_pd` by the actuator model, and a closed-loop policy can tell any of them apart over an episode, so a policy keeps the one it was
/// trained with.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dynamics {
    /// rapier's: the mass matrix summed as every link's `Jᵀ·M·J`, Coriolis and gyroscopic terms
    /// semi-implicit (a second matrix and LU factorisation every substep), one mass-matrix solve per
    /// constraint row. Every policy trained before the others existed.
    #[default]
    Rapier,
    /// The mass matrix by the composite-rigid-body algorithm.
    Crb,
    /// And Coriolis, centripetal and gyroscopic forces explicit (as MuJoCo's `implicitfast`): one matrix
    /// and one factorisation per substep, with the energy those forces add in a substep bounded (it acts only
    /// in violent motion, where the explicit step would otherwise diverge).
    CrbExplicit,
    /// And the contact rows of a link with several contact points solved once for the link.
    Fast,
    /// And the PD actuators clear of their effort limits (torque at the step's start within half of it) as
    /// rapier's implicit joint springs and dampers, on the mass matrix's diagonal, instead of a motor
    /// constraint row each (the same PD law, solved exactly; the others stay rows, which clamp at the limit);
    /// and the links other than the feet out of collision detection while they are far above the ground;
    /// and the mass matrix factorised along the kinematic tree instead of by a dense LU, with every contact
    /// link's 6 solves done together (DESIGN.md §2).
    ImplicitPd,
}

impl Dynamics {
    pub const ALL: [Dynamics; 5] =
        [Dynamics::Rapier, Dynamics::Crb, Dynamics::CrbExplicit, Dynamics::Fast, Dynamics::ImplicitPd];

    pub fn is_rapier(&self) -> bool {
        *self == Dynamics::Rapier
    }

    /// The name used in files and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Dynamics::Rapier => "rapier",
            Dynamics::Crb => "crb",
            Dynamics::CrbExplicit => "crb_explicit",
            Dynamics::Fast => "fast",
            Dynamics::ImplicitPd => "implicit_pd",
        }
    }
}

impl std::fmt::Display for Dynamics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Dynamics {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Dynamics::ALL.into_iter().find(|d| d.name() == s).ok_or_else(|| {
            let names: Vec<_> = Dynamics::ALL.iter().map(|d| d.name()).collect();
            format!("unknown dynamics '{s}' (one of {})", names.join(", "))
        })
    }
}

impl SolverSettings {
    /// Both counts between 1 and 64, the prediction distance between 0 and 10 cm.
    pub fn validate(&self) -> std::result::Result<(), String> {
        for (name, n) in [("solver_iterations", self.solver_iterations), ("pgs_iterations", self.pgs_iterations)] {
            if !(1..=64).contains(&n) {
                return Err(format!("{name} must be between 1 and 64, got {n}"));
            }
        }
        if !(0.0..=0.1).contains(&self.prediction_distance_m) {
            return Err(format!("prediction_distance_m must be between 0 and 0.1 (m), got {}", self.prediction_distance_m));
        }
        Ok(())
    }
}

impl RobotConfig {
    /// The shipped config of robot `name`.
    pub fn builtin(name: &str) -> Result<Self> {
        Self::from_toml(name, Self::builtin_text(name)?)
    }

    /// The TOML text of robot `name`'s shipped config.
    pub fn builtin_text(name: &str) -> Result<&'static str> {
        CONFIGS
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, text)| *text)
            .ok_or_else(|| RobotError::UnknownRobot { name: name.to_string(), known: robot_names().join(", ") })
    }

    /// Parses a config from TOML text.
    pub fn from_toml(name: &str, text: &str) -> Result<Self> {
        let config: RobotConfig =
            toml::from_str(text).map_err(|e| RobotError::BadConfig { name: name.into(), detail: e.to_string() })?;
        config.check()?;
        Ok(config)
    }

    /// The physics solver settings this robot is simulated with by default.
    pub fn solver(&self) -> SolverSettings {
        SolverSettings {
            solver_iterations: self.solver_iterations,
            pgs_iterations: self.pgs_iterations,
            dynamics: self.dynamics,
            prediction_distance_m: self.prediction_distance_m,
        }
    }

    /// Makes `solver` this robot's physics solver settings (what [`RobotConfig::solver`] returns).
    pub fn set_solver(&mut self, solver: SolverSettings) {
        let SolverSettings { solver_iterations, pgs_iterations, dynamics, prediction_distance_m } = solver;
        (self.solver_iterations, self.pgs_iterations, self.dynamics, self.prediction_distance_m) =
            (solver_iterations, pgs_iterations, dynamics, prediction_distance_m);
    }

    /// Actuated joint names in policy order (legs, torso, arms) with their group.
    pub fn actuated(&self) -> Vec<(&str, JointGroup)> {
        let g = &self.groups;
        g.legs
            .iter()
            .map(|j| (j.as_str(), JointGroup::Legs))
            .chain(g.torso.iter().map(|j| (j.as_str(), JointGroup::Torso)))
            .chain(g.arms.iter().map(|j| (j.as_str(), JointGroup::Arms)))
            .collect()
    }

    fn check(&self) -> Result<()> {
        let bad = |detail: String| RobotError::BadConfig { name: self.name.clone(), detail };
        let actuated = self.actuated();
        if actuated.len() != self.paper.dof {
            return Err(bad(format!(
                "{} actuated joints in [groups] but the paper's DoF is {}",
                actuated.len(),
                self.paper.dof
            )));
        }
        let mut seen = std::collections::BTreeSet::new();
        for name in actuated.iter().map(|(n, _)| *n).chain(self.locked.iter().map(String::as_str)) {
            if !seen.insert(name) {
                return Err(bad(format!("joint '{name}' is listed twice in [groups]/locked")));
            }
        }
        self.solver().validate().map_err(bad)?;
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(bad(format!("scale must be a positive number, got {}", self.scale)));
        }
        for (joint, o) in &self.joint_overrides {
            let finite = [o.lower_rad, o.upper_rad, o.effort_nm, o.velocity_rad_s].iter().all(|v| v.is_finite());
            if !finite || o.lower_rad >= o.upper_rad || o.effort_nm <= 0.0 || o.velocity_rad_s <= 0.0 {
                return Err(bad(format!("joint_overrides.{joint} needs lower < upper and positive effort/velocity")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Policies record their solver settings; those written before `dynamics` existed were trained in
    /// rapier's and must keep reading so, while the robots now default to `implicit_pd`.
    #[test]
    fn dynamics_are_read_written_and_checked() {
        let old: SolverSettings = serde_json::from_str(r#"{"solver_iterations": 1, "pgs_iterations": 4}"#).unwrap();
        assert_eq!(old.dynamics, Dynamics::Rapier);
        assert_eq!(serde_json::to_string(&old).unwrap(), r#"{"solver_iterations":1,"pgs_iterations":4}"#, "unchanged on rewrite");
        for d in Dynamics::ALL {
            let s = SolverSettings { dynamics: d, ..old };
            let back: SolverSettings = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
            assert_eq!(back, s);
            assert_eq!(d.name().parse::<Dynamics>(), Ok(d));
        }
        let err = "semi".parse::<Dynamics>().unwrap_err();
        assert!(err.contains("semi") && err.contains("crb_explicit"), "{err}");
        assert!(serde_json::from_str::<SolverSettings>(r#"{"solver_iterations": 1, "pgs_iterations": 4, "dynamics": "semi"}"#).is_err());
        for name in robot_names() {
            assert_eq!(RobotConfig::builtin(name).unwrap().solver().dynamics, Dynamics::ImplicitPd, "{name}");
        }
    }

    /// Settings written before the prediction distance was recorded read as rapier's 2 cm, the physics they
    /// were trained in, and are rewritten unchanged; the robots' default is 1.5 cm, written out; the
    /// distance is checked.
    #[test]
    fn the_prediction_distance_is_read_written_and_checked() {
        let old: SolverSettings = serde_json::from_str(r#"{"solver_iterations": 1, "pgs_iterations": 4, "dynamics": "implicit_pd"}"#).unwrap();
        assert_eq!(old.prediction_distance_m, RAPIER_PREDICTION_DISTANCE_M);
        assert_eq!(
            serde_json::to_string(&old).unwrap(),
            r#"{"solver_iterations":1,"pgs_iterations":4,"dynamics":"implicit_pd"}"#,
            "unchanged on rewrite"
        );
        for name in robot_names() {
            let new = RobotConfig::builtin(name).unwrap().solver();
            assert_eq!(new.prediction_distance_m, 0.015, "{name}");
            let text = serde_json::to_string(&new).unwrap();
            assert!(text.contains(r#""prediction_distance_m":0.015"#), "{text}");
            let mut config = RobotConfig::builtin(name).unwrap();
            config.set_solver(old);
            assert_eq!(config.solver(), old, "{name}: set_solver sets every setting");
            assert_eq!(serde_json::from_str::<SolverSettings>(&text).unwrap(), new);
            new.validate().unwrap();
        }
        for bad in [-0.001, 0.2, f64::NAN, f64::INFINITY] {
            let err = SolverSettings { prediction_distance_m: bad, ..old }.validate().unwrap_err();
            assert!(err.contains("prediction_distance_m"), "{err}");
        }
    }
}
