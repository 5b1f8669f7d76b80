//! The imitation environment: a robot in a rapier world tracking a reference motion with a bounded residual
//! policy. Control at 60 Hz (one reference frame per step), physics at 120 Hz (two steps per action).
//!
//! Step semantics: at frame `f` the observation carries the robot's state and the goal of frame `f + 1`;
//! `step(u)` sets `q_des = q_ref[f + 1] + a(u)` (or, for a DeepMimic policy, the targets `u` stands for:
//! [`ActionMode`]), simulates 1/60 s and scores the robot against frame `f + 1`.
//! The episode ends when the last frame is reached (`motion_end`), on a fall (`fell`), when physics blows up
//! (`diverged`) or, if [`Termination::end_on_root_deviation`] is set, when the root strays too far.

use std::sync::Arc;

use ictrl_robots::SolverSettings;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::amp;
use super::action::{ActionMode, Delta, ResidualMap, target_from_action};
use super::metrics::{MetricsAccumulator, RolloutReport, StepErrors};
use super::observation::{ObsLayout, ObsVersion};
use super::policy::Policy;
use super::randomization::Randomization;
use super::rewards::{self, RewardConfig, RewardTerms, StepScene};
use super::track::{Track, end_effector_points, end_effectors_world, keypoints_in_root};
use crate::error::{Result, SimError};
use crate::physics::{RobotState, RobotTemplate, RobotWorld, Terrain, WorldParams};

/// Physics steps per policy step (120 Hz / 60 Hz).
pub const PHYSICS_STEPS_PER_ACTION: usize = 2;

/// Which ground to train or evaluate on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TerrainKind {
    #[default]
    Flat,
    /// [`Terrain::rough`], with a new heightfield every episode (seeded).
    Rough,
}

/// When an episode counts as failed.
///
/// A fall (ours): a link other than the feet touches the ground, or the torso is lower than
/// `min_torso_height_frac` of the reference torso height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Termination {
    /// Default 0.6.
    pub min_torso_height_frac: f64,
    /// End a training episode when the root is more than `root_deviation_factor × 0.5 m × scale` from the
    /// reference. Default false.
    pub end_on_root_deviation: bool,
    /// The distance that ends an episode under `end_on_root_deviation`, as a multiple of the success radius
    /// (default 1: an episode ends as soon as it can no longer succeed; larger, only a wild drift ends one).
    /// Configurations saved before the field existed read as 1, the rule they were trained with.
    #[serde(default = "one")]
    pub root_deviation_factor: f64,
}

fn one() -> f64 {
    1.0
}

/// The largest `root_deviation_factor` accepted (20 success radii: 10 m for a full-size robot).
const MAX_ROOT_DEVIATION_FACTOR: f64 = 20.0;

impl Default for Termination {
    fn default() -> Self {
        Self { min_torso_height_frac: 0.6, end_on_root_deviation: false, root_deviation_factor: 1.0 }
    }
}

/// Everything that configures an environment (all robots share the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvConfig {
    /// The observation layout ([`ObsVersion`]). New configurations get the newest; configurations saved
    /// before the field existed read as `v1`, the layout they were trained on.
    #[serde(default = "ObsVersion::legacy")]
    pub observation: ObsVersion,
    pub delta: Delta,
    /// How actions become PD targets (default: the bounded residual; configurations saved before the field
    /// existed are residual).
    #[serde(default, skip_serializing_if = "ActionMode::is_residual")]
    pub action: ActionMode,
    pub rewards: RewardConfig,
    pub randomization: Randomization,
    pub terrain: TerrainKind,
    pub termination: Termination,
    /// σ of the Gaussian noise added to `q_ref` (degrees), for the noise-robustness evaluation. Default 0.
    pub eval_noise_deg: f64,
    /// Training with reference noise: when above 0, every episode draws its own σ uniformly from
    /// `[0, ref_noise_max_deg]` (degrees) instead of using `eval_noise_deg`, so the policy meets clean and
    /// noisy references alike. Default 0.
    #[serde(default)]
    pub ref_noise_max_deg: f64,
    /// Physics solver settings; `None` (the default) means the robot's own. Training records the settings it
    /// used, and rollouts of a policy use the policy's ([`EnvConfig::for_policy`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverSettings>,
    /// The critic sees privileged state ([`ObsLayout::critic`], the default); when false it sees exactly
    /// what the actor sees (the paper's single-clip comparison of methods trains so).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub privileged_critic: bool,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            delta: Delta::default(),
            action: ActionMode::Residual,
            rewards: RewardConfig::default(),
            randomization: Randomization::default(),
            terrain: TerrainKind::Flat,
            termination: Termination::default(),
            eval_noise_deg: 0.0,
            ref_noise_max_deg: 0.0,
            solver: None,
            observation: ObsVersion::default(),
            privileged_critic: true,
        }
    }
}

impl EnvConfig {
    /// Evaluation settings: no randomization, flat ground, paper δ.
    pub fn evaluation() -> Self {
        Self { randomization: Randomization::OFF, ..Self::default() }
    }

    /// These settings with the policy's solver settings, when the policy knows the physics it was trained in
    /// and none are set here, and with the observation layout, action mode and (when not the default) reward
    /// the policy was trained with.
    pub fn for_policy(self, policy: &dyn Policy) -> Self {
        Self {
            solver: self.solver.or_else(|| policy.solver()),
            observation: policy.observation().unwrap_or(self.observation),
            action: policy.action().unwrap_or(self.action),
            rewards: policy.rewards().unwrap_or(self.rewards),
            ..self
        }
    }

    /// The critic's observation layout for a robot with `dof` joints.
    pub fn critic_layout(&self, dof: usize) -> ObsLayout {
        if self.privileged_critic { ObsLayout::critic(self.observation, dof) } else { ObsLayout::actor(self.observation, dof) }
    }

    pub fn validate(&self) -> Result<()> {
        self.delta.validate()?;
        if let Some(solver) = &self.solver {
            solver.validate().map_err(SimError::Invalid)?;
        }
        for (what, v) in [("noise", self.eval_noise_deg), ("training reference noise", self.ref_noise_max_deg)] {
            if !(v.is_finite() && (0.0..=90.0).contains(&v)) {
                return Err(SimError::Invalid(format!("{what} must be between 0 and 90 degrees, got {v}")));
            }
        }
        let factor = self.termination.root_deviation_factor;
        if !(factor.is_finite() && factor > 0.0 && factor <= MAX_ROOT_DEVIATION_FACTOR) {
            return Err(SimError::Invalid(format!(
                "root_deviation_factor must be a positive number of at most {MAX_ROOT_DEVIATION_FACTOR} (success radii), got {factor}"
            )));
        }
        Ok(())
    }
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DoneReason {
    MotionEnd,
    Fell,
    Diverged,
    RootDeviation,
}

impl DoneReason {
    pub fn as_str(self) -> &'static str {
        match self {
            DoneReason::MotionEnd => "motion_end",
            DoneReason::Fell => "fell",
            DoneReason::Diverged => "diverged",
            DoneReason::RootDeviation => "root_deviation",
        }
    }

    /// True when the episode was cut short by failure (value bootstrapping stops there).
    pub fn is_failure(self) -> bool {
        !matches!(self, DoneReason::MotionEnd)
    }
}

/// Extra per-step information.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StepInfo {
    /// The reference frame the robot is now at.
    pub frame: usize,
    pub errors: StepErrors,
    /// `q_des − q_ref` per joint (rad): the residual actually applied (before joint-limit clamping).
    pub residual_rad: Vec<f64>,
    pub fell: bool,
}

/// What one step returns.
#[derive(Debug, Clone)]
pub struct StepOutput {
    pub actor_obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub reward: f64,
    pub terms: RewardTerms,
    pub done: Option<DoneReason>,
    pub info: StepInfo,
}

/// Observations after a reset.
#[derive(Debug, Clone)]
pub struct Observation {
    pub actor_obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
}

/// The imitation environment for one robot.
pub struct ImitationEnv {
    template: Arc<RobotTemplate>,
    config: EnvConfig,
    residual: ResidualMap,
    actor_layout: ObsLayout,
    critic_layout: ObsLayout,
    track: Option<Arc<Track>>,
    world: Option<RobotWorld>,
    frame: usize,
    done: bool,
    last_action: Vec<f32>,
    prev_qd: Vec<f64>,
    /// `q_ref` of the next frame with evaluation noise.
    goal_q_noisy: Vec<f64>,
    rng: ChaCha8Rng,
    noise: Option<Normal<f64>>,
    metrics: MetricsAccumulator,
    end: Option<DoneReason>,
    success_threshold_m: f64,
    /// The hands and feet as (link, point in the link frame), for the end-effector reward.
    effectors: Vec<(usize, Vector3<f64>)>,
}

impl ImitationEnv {
    pub fn new(template: Arc<RobotTemplate>, config: EnvConfig) -> Result<Self> {
        config.validate()?;
        let robot = &template.robot;
        let dof = robot.dof();
        let groups = robot.model.joints.iter().map(|j| j.group).collect();
        let residual = ResidualMap::new(groups, &config.delta)?;
        let noise = noise_dist(config.eval_noise_deg)?;
        let success_threshold_m = 0.5 * robot.config.scale;
        Ok(Self {
            residual,
            actor_layout: ObsLayout::actor(config.observation, dof),
            critic_layout: config.critic_layout(dof),
            track: None,
            world: None,
            frame: 0,
            done: true,
            last_action: vec![0.0; dof],
            prev_qd: vec![0.0; dof],
            goal_q_noisy: vec![0.0; dof],
            rng: ChaCha8Rng::seed_from_u64(0),
            noise,
            metrics: MetricsAccumulator::new(success_threshold_m),
            end: None,
            success_threshold_m,
            effectors: end_effector_points(robot),
            template,
            config,
        })
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    pub fn template(&self) -> &Arc<RobotTemplate> {
        &self.template
    }

    pub fn actor_layout(&self) -> &ObsLayout {
        &self.actor_layout
    }

    pub fn critic_layout(&self) -> &ObsLayout {
        &self.critic_layout
    }

    /// The reference frame the robot is at.
    pub fn frame(&self) -> usize {
        self.frame
    }

    pub fn track(&self) -> Option<&Arc<Track>> {
        self.track.as_ref()
    }

    pub fn world(&self) -> Option<&RobotWorld> {
        self.world.as_ref()
    }

    /// Changes δ (also mid-episode).
    pub fn set_delta(&mut self, delta: &Delta) -> Result<()> {
        self.residual.set_delta(delta)?;
        self.config.delta = *delta;
        Ok(())
    }

    /// Changes the evaluation noise σ on `q_ref` (degrees), also mid-episode; it replaces any per-episode
    /// training noise.
    pub fn set_eval_noise_deg(&mut self, sigma_deg: f64) -> Result<()> {
        let cfg = EnvConfig { eval_noise_deg: sigma_deg, ref_noise_max_deg: 0.0, ..self.config.clone() };
        cfg.validate()?;
        self.noise = noise_dist(sigma_deg)?;
        self.config.eval_noise_deg = sigma_deg;
        self.config.ref_noise_max_deg = 0.0;
        Ok(())
    }

    /// Starts an episode on `track` at `start_frame` with the robot in the reference state there.
    pub fn reset(&mut self, track: Arc<Track>, start_frame: usize, seed: u64) -> Result<Observation> {
        if track.robot != self.template.robot.name() {
            return Err(SimError::Invalid(format!(
                "reference is for {}, environment simulates {}",
                track.robot,
                self.template.robot.name()
            )));
        }
        if start_frame + 1 >= track.len() {
            return Err(SimError::Invalid(format!(
                "start frame {start_frame} leaves nothing to track in a {}-frame reference",
                track.len()
            )));
        }
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        if self.config.ref_noise_max_deg > 0.0 {
            let sigma = self.rng.random_range(0.0..=self.config.ref_noise_max_deg);
            self.noise = noise_dist(sigma)?;
        }
        let robot = &self.template.robot;
        let draw = self.config.randomization.draw_dynamics(robot.dof(), self.template.bodies.len(), &mut self.rng);
        let terrain = match self.config.terrain {
            TerrainKind::Flat => Terrain::Flat,
            TerrainKind::Rough => Terrain::rough(seed),
        };
        let f = &track.frames[start_frame];
        let mut root = f.root_pose_world;
        root.translation.vector.z += terrain.max_height_m();
        let state = RobotState {
            root_pose_world: root,
            root_linvel_world: f.root_linvel_world,
            root_angvel_world: f.root_angvel_world,
            q_rad: f.q_rad.clone(),
            qd_rad_s: f.qd_rad_s.clone(),
        };
        let params = WorldParams {
            terrain,
            friction_scale: draw.friction_scale,
            mass_scales: draw.mass_scales,
            gain_scales: draw.gain_scales,
            solver: self.config.solver,
        };
        self.world = Some(RobotWorld::new(self.template.clone(), &state, &params)?);
        self.prev_qd.clone_from(&f.qd_rad_s);
        self.last_action.iter_mut().for_each(|a| *a = 0.0);
        self.frame = start_frame;
        self.done = false;
        self.end = None;
        self.metrics = MetricsAccumulator::new(self.success_threshold_m);
        self.track = Some(track);
        self.draw_goal_noise();
        let (actor_obs, critic_obs) = self.observe();
        Ok(Observation { actor_obs, critic_obs })
    }

    /// Applies raw action `u` (one entry per actuated joint) for 1/60 s.
    pub fn step(&mut self, u: &[f32]) -> Result<StepOutput> {
        let dof = self.template.robot.dof();
        if u.len() != dof {
            return Err(SimError::Invalid(format!("action has {} entries, the robot has {dof} joints", u.len())));
        }
        if self.done {
            return Err(SimError::Invalid("episode is over; call reset".into()));
        }
        let (Some(track), Some(world)) = (self.track.clone(), self.world.as_mut()) else {
            return Err(SimError::Invalid("call reset before step".into()));
        };
        let robot = self.template.robot.clone();
        let next = self.frame + 1;
        let goal = &track.frames[next];

        let joints = &robot.model.joints;
        let q_des: Vec<f64> = match self.config.action {
            // Bounded residual → PD targets (clamped to the joint limits, which only shrinks the residual).
            ActionMode::Residual => {
                let mut residual = vec![0.0; dof];
                self.residual.residual(u, &mut residual);
                joints
                    .iter()
                    .zip(self.goal_q_noisy.iter().zip(&residual))
                    .map(|(j, (q_ref, a))| (q_ref + a).clamp(j.lower_rad, j.upper_rad))
                    .collect()
            }
            ActionMode::Targets => {
                joints.iter().zip(u).map(|(j, &x)| target_from_action(x, j.lower_rad, j.upper_rad)).collect()
            }
        };
        world.set_targets(&q_des);
        let mut energy = 0.0f64;
        for _ in 0..PHYSICS_STEPS_PER_ACTION {
            world.step();
            if !world.is_finite() {
                break;
            }
            let d = rewards::energy_distance(world.torques_nm(), &world.qd());
            energy = energy.max(d);
        }
        self.frame = next;
        for (a, &x) in self.last_action.iter_mut().zip(u) {
            *a = if x.is_finite() { x } else { 0.0 };
        }
        let info_residual: Vec<f64> = q_des.iter().zip(&self.goal_q_noisy).map(|(d, r)| d - r).collect();

        if !world.is_finite() {
            self.done = true;
            self.end = Some(DoneReason::Diverged);
            let terms = rewards::diverged(&self.config.rewards);
            let (na, nc) = (self.actor_layout.size(), self.critic_layout.size());
            self.metrics.add(&StepErrors::default(), terms.total(), &terms, true);
            return Ok(StepOutput {
                actor_obs: vec![0.0; na],
                critic_obs: vec![0.0; nc],
                reward: terms.total(),
                terms,
                done: Some(DoneReason::Diverged),
                info: StepInfo { frame: next, errors: StepErrors::default(), residual_rad: info_residual, fell: true },
            });
        }

        // Score against the clean reference frame.
        let poses = world.link_poses();
        let q = world.q();
        let qd = world.qd();
        let root = world.root_pose();
        let torso = poses[robot.torso_link];
        let feet = [robot.left_foot_link, robot.right_foot_link].map(|l| {
            let t = poses[l].translation.vector;
            [t.x, t.y, t.z]
        });
        let contacts = world.foot_contacts().map(|c| c.in_contact);
        let fell = world.non_foot_ground_contact()
            || torso.translation.z
                < self.config.termination.min_torso_height_frac * goal.torso_pose_world.translation.z
                    + self.config.terrain_height();
        let effectors = end_effectors_world(&self.effectors, &poses);
        let scene = StepScene {
            goal,
            root: &root,
            torso: &torso,
            q: &q,
            qd: &qd,
            prev_qd: &self.prev_qd,
            dt_s: track.dt_s,
            feet,
            end_effectors: &effectors,
            com: robot.model.center_of_mass(&poses).coords.into(),
            contacts,
            power_w: energy,
            fell,
        };
        let terms = rewards::score(&self.config.rewards, &scene);
        let keypoints = keypoints_in_root(&robot, &root, &poses);
        let style = keypoints.iter().zip(&goal.keypoints_root).map(|(a, b)| (a - b).norm()).sum::<f64>()
            / keypoints.len().max(1) as f64;
        let root_dev = (root.translation.vector - goal.root_pose_world.translation.vector).norm();
        let [root_ahead_m, root_left_m] = offset_along_heading(&root, &goal.root_pose_world);
        let errors = StepErrors {
            style_dist_m: style,
            root_pos_dist_m: root_dev,
            root_rot_dist_deg: root.rotation.angle_to(&goal.root_pose_world.rotation).to_degrees(),
            root_ahead_m,
            root_left_m,
        };
        let reward = terms.total();
        self.metrics.add(&errors, reward, &terms, fell);
        self.prev_qd = qd;

        let done = if fell {
            Some(DoneReason::Fell)
        } else if self.config.termination.end_on_root_deviation
            && root_dev > self.config.termination.root_deviation_factor * self.success_threshold_m
        {
            Some(DoneReason::RootDeviation)
        } else if next + 1 >= track.len() {
            Some(DoneReason::MotionEnd)
        } else {
            None
        };
        if let Some(d) = done {
            self.done = true;
            self.end = Some(d);
        } else {
            self.draw_goal_noise();
        }
        let (actor_obs, critic_obs) = self.observe();
        Ok(StepOutput {
            actor_obs,
            critic_obs,
            reward,
            terms,
            done,
            info: StepInfo { frame: next, errors, residual_rad: info_residual, fell },
        })
    }

    /// Metrics of the episode so far.
    pub fn report(&self) -> RolloutReport {
        let end = self.end.map_or("running", DoneReason::as_str);
        let (robot, motion) = self.track.as_ref().map_or(("", ""), |t| (t.robot.as_str(), t.motion.as_str()));
        self.metrics.report(robot, motion, end)
    }

    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The robot's current state as AMP's discriminator sees it ([`super::amp`]); `None` before the first
    /// reset. After a step that ends the episode it is the state the episode ended in.
    pub fn amp_features(&self) -> Option<Vec<f32>> {
        let world = self.world.as_ref()?;
        let dof = self.template.robot.dof();
        let root = world.root_pose();
        let (v, w) = world.root_velocity_world();
        let effectors = end_effectors_world(&self.effectors, &world.link_poses());
        let mut out = Vec::with_capacity(amp::features_len(dof, effectors.len()));
        amp::features(
            &amp::AmpState {
                root: &root,
                root_linvel_world: &v,
                root_angvel_world: &w,
                q: &world.q(),
                qd: &world.qd(),
                end_effectors_world: &effectors,
                ground_z: self.config.terrain_height(),
            },
            &mut out,
        );
        Some(out)
    }

    fn draw_goal_noise(&mut self) {
        let Some(track) = &self.track else { return };
        let next = (self.frame + 1).min(track.len() - 1);
        let q_ref = &track.frames[next].q_rad;
        for (g, q) in self.goal_q_noisy.iter_mut().zip(q_ref) {
            *g = *q + self.noise.as_ref().map_or(0.0, |n| n.sample(&mut self.rng));
        }
    }

    /// Builds the actor and critic observations for the current state and the next goal.
    fn observe(&mut self) -> (Vec<f32>, Vec<f32>) {
        let (Some(track), Some(world)) = (&self.track, &self.world) else {
            return (vec![0.0; self.actor_layout.size()], vec![0.0; self.critic_layout.size()]);
        };
        let robot = &self.template.robot;
        let goal = &track.frames[(self.frame + 1).min(track.len() - 1)];
        let root = world.root_pose();
        let rinv = root.rotation.inverse();
        let (v, w) = world.root_velocity_world();
        let v_local = rinv * v;
        let w_local = rinv * w;
        let gravity = rinv * Vector3::new(0.0, 0.0, -1.0);
        let q = world.q();
        let qd = world.qd();
        let g_rinv = goal.root_pose_world.rotation.inverse();
        let v_ref = g_rinv * goal.root_linvel_world;
        let w_ref = g_rinv * goal.root_angvel_world;

        let v2 = self.config.observation == ObsVersion::V2;
        let poses = world.link_poses();
        let goal_errors = v2.then(|| goal_errors_in_heading(robot, &root, &poses, goal));

        let mut critic = Vec::with_capacity(self.critic_layout.size());
        let push_actor = |out: &mut Vec<f32>, q: &[f64], qd: &[f64], w_local: &[f64; 3], q_ref: &[f64]| {
            out.extend(q.iter().map(|x| *x as f32));
            out.extend(qd.iter().map(|x| *x as f32));
            out.extend(v_local.iter().map(|x| *x as f32));
            out.extend(w_local.iter().map(|x| *x as f32));
            out.extend(self.last_action.iter().copied());
            out.extend(gravity.iter().map(|x| *x as f32));
            out.extend(q_ref.iter().map(|x| *x as f32));
            out.extend(goal.qd_rad_s.iter().map(|x| *x as f32));
            out.extend(v_ref.iter().map(|x| *x as f32));
            out.extend(w_ref.iter().map(|x| *x as f32));
            out.push(goal.torso_pose_world.translation.z as f32);
            if let Some(e) = &goal_errors {
                out.extend(e.iter().map(|x| *x as f32));
            }
        };
        // v1 (as trained): the critic saw the noisy reference too; v2: the clean one.
        let critic_q_ref = if v2 { &goal.q_rad } else { &self.goal_q_noisy };
        push_actor(&mut critic, &q, &qd, &[w_local.x, w_local.y, w_local.z], critic_q_ref);
        let (mut qn, mut qdn, mut wn) = (q.clone(), qd.clone(), [w_local.x, w_local.y, w_local.z]);
        self.config.randomization.add_sensor_noise(&mut qn, &mut qdn, &mut wn, &mut self.rng);
        let mut actor = Vec::with_capacity(self.actor_layout.size());
        push_actor(&mut actor, &qn, &qdn, &wn, &self.goal_q_noisy);
        if !self.config.privileged_critic {
            return (actor.clone(), actor);
        }

        let ground = Vector3::new(goal.root_pose_world.translation.x, goal.root_pose_world.translation.y, 0.0);
        critic.extend((root.translation.vector - ground).iter().map(|x| *x as f32));
        critic.extend(quat(&root.rotation).iter().map(|x| *x as f32));
        critic.extend((goal.root_pose_world.translation.vector - ground).iter().map(|x| *x as f32));
        critic.extend(quat(&goal.root_pose_world.rotation).iter().map(|x| *x as f32));
        for l in [robot.left_foot_link, robot.right_foot_link] {
            let p = root.inverse_transform_point(&Point3::from(poses[l].translation.vector));
            critic.extend(p.coords.iter().map(|x| *x as f32));
        }
        for l in [robot.left_foot_link, robot.right_foot_link] {
            let vf = rinv * (world.link_velocity(l) - v);
            critic.extend(vf.iter().map(|x| *x as f32));
        }
        critic.extend(world.foot_contacts().map(|c| f32::from(u8::from(c.in_contact))));
        debug_assert_eq!(actor.len(), self.actor_layout.size());
        debug_assert_eq!(critic.len(), self.critic_layout.size());
        (actor, critic)
    }
}

impl EnvConfig {
    fn terrain_height(&self) -> f64 {
        match self.terrain {
            TerrainKind::Flat => 0.0,
            TerrainKind::Rough => Terrain::rough(0).max_height_m(),
        }
    }
}

/// The yaw-only rotation of `rotation` (its heading about the world's vertical axis).
pub(super) fn heading(rotation: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let x = rotation * Vector3::x();
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), x.y.atan2(x.x))
}

/// Where `root` stands relative to `reference` in the reference's heading frame: `[ahead, left]` in metres
/// (the horizontal offset along and across the direction the reference root faces).
pub(super) fn offset_along_heading(root: &nalgebra::Isometry3<f64>, reference: &nalgebra::Isometry3<f64>) -> [f64; 2] {
    let offset = heading(&reference.rotation).inverse() * (root.translation.vector - reference.translation.vector);
    [offset.x, offset.y]
}

/// The `v2` goal errors: goal root position minus root position in the root's heading frame (3), the goal
/// root orientation relative to the root as the first two columns of `R_rootᵀ·R_goal` (6), and for each foot
/// the goal's root-relative position minus the robot's, each expressed in its own root's heading frame (6).
fn goal_errors_in_heading(
    robot: &ictrl_robots::Robot,
    root: &nalgebra::Isometry3<f64>,
    poses: &[nalgebra::Isometry3<f64>],
    goal: &super::track::TrackFrame,
) -> [f64; 15] {
    let h_inv = heading(&root.rotation).inverse();
    let goal_root = &goal.root_pose_world;
    let hg_inv = heading(&goal_root.rotation).inverse();
    let dp = h_inv * (goal_root.translation.vector - root.translation.vector);
    let rel = (root.rotation.inverse() * goal_root.rotation).to_rotation_matrix();
    let m = rel.matrix();
    let mut out = [0.0; 15];
    out[..3].copy_from_slice(dp.as_slice());
    out[3..6].copy_from_slice(m.column(0).as_slice());
    out[6..9].copy_from_slice(m.column(1).as_slice());
    for (k, link) in [robot.left_foot_link, robot.right_foot_link].into_iter().enumerate() {
        let f = goal.feet_world[k];
        let goal_foot = hg_inv * (Vector3::new(f[0], f[1], f[2]) - goal_root.translation.vector);
        let foot = h_inv * (poses[link].translation.vector - root.translation.vector);
        out[9 + 3 * k..12 + 3 * k].copy_from_slice((goal_foot - foot).as_slice());
    }
    out
}

fn noise_dist(sigma_deg: f64) -> Result<Option<Normal<f64>>> {
    if sigma_deg == 0.0 {
        return Ok(None);
    }
    Normal::new(0.0, sigma_deg.to_radians())
        .map(Some)
        .map_err(|e| SimError::Invalid(format!("noise σ {sigma_deg}: {e}")))
}

fn quat(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}
