//! The training configuration: everything a run depends on, written as `config.json` into every checkpoint
//! and read back on resume and at load time.
//!
//! Defaults and why (2-core CPU; measured in release on BRUCE with the default 8 × 256 networks):
//! - `num_envs = 32`, `num_steps = 64`: a 2,048-step batch per iteration, collected on both cores by
//!   [`ictrl_sim::env::VecEnv`] (≈ 1.0 s of BRUCE physics on a 2-core Xeon) with one batched actor and
//!   critic forward per step for all 32 envs (≈ 0.09 s per rollout).
//! - `update_epochs = 4`, `num_minibatches = 4` (512 samples, ≈ 35 ms per actor+critic step through
//!   [`crate::fused`]): at most 16 gradient steps, ≈ 0.56 s. With `target_kl` the update stopped after its
//!   first epoch in 444 of 447 iterations of a 30-minute BRUCE run, where the learner was 11 % of an
//!   iteration; a 1-epoch run made the same number of iterations and learned no better (README, "Training
//!   throughput"). CleanRL's 10 × 32 suits a 64 × 64 network on a GPU-free 1-env MuJoCo batch, not 8 × 256
//!   on a CPU. A new run from a front end takes the recipe's 2 epochs ([`recipe::UPDATE_EPOCHS`]).
//! - `learning_rate = 3e-4`, `gamma = 0.99`, `gae_lambda = 0.95`, `clip_coef = 0.2`, `vf_coef = 0.5`,
//!   `max_grad_norm = 0.5`, `ent_coef = 0`, `norm_adv`, `clip_vloss`: CleanRL `ppo_continuous_action.py`.
//!   (1e-4 ran all epochs with KL ≈ 0.025 and learned no faster over 60k steps.)
//! - `target_kl = 0.05`: a guard for the deep (8-layer) networks, whose updates overshoot more than
//!   CleanRL's 2 × 64 (CleanRL's default is off).
//! - `anneal_lr = false`: with a `--minutes` budget the schedule would depend on the wall clock.
//! - Observation normalisation (clip 10) and reward scaling (clip 10): CleanRL's wrappers; the tracking
//!   reward is up to ≈ 3.1 per step with a −20 fall penalty, so unscaled value targets reach the hundreds.
//! - `network.init_log_std = −2` (σ ≈ 0.135) instead of CleanRL's 0: see [`NetworkConfig::init_log_std`].

use std::collections::BTreeMap;
use std::path::PathBuf;

use burn::prelude::*;
use ictrl_sim::env::{ActionMode, Delta, EnvConfig, Randomization, RewardConfig, TerrainKind, Termination};
use serde::{Deserialize, Serialize};

use crate::amp::AmpConfig;
use crate::aps::ApsConfig;
use crate::error::{LearnError, Result};
use crate::networks::{ActorConfig, CriticConfig};

/// Bounds of a training configuration, far beyond what two or sixteen cores train, so that a config read from
/// a damaged or hand-edited file cannot ask for memory the machine does not have.
pub const MAX_ENVS: usize = 4096;
pub const MAX_STEPS_PER_ENV: usize = 65_536;
/// Samples per iteration (num_envs × num_steps).
pub const MAX_BATCH: usize = 1 << 22;
pub const MAX_EPOCHS: usize = 1000;
pub const MAX_HIDDEN_SIZE: usize = 8192;
pub const MAX_HIDDEN_LAYERS: usize = 64;

/// PPO hyper-parameters, with CleanRL's names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PpoConfig {
    /// Parallel environments (default 32).
    pub num_envs: usize,
    /// Steps per environment per rollout (default 64).
    pub num_steps: usize,
    /// Adam learning rate (default 3e-4).
    pub learning_rate: f64,
    /// Linearly anneal the learning rate to 0 over the budget (default false).
    pub anneal_lr: bool,
    /// Discount (default 0.99; the policy runs at 60 Hz, so the horizon is ≈ 1.7 s).
    pub gamma: f64,
    /// GAE λ (default 0.95).
    pub gae_lambda: f64,
    /// Minibatches per epoch (default 4).
    pub num_minibatches: usize,
    /// Epochs over each batch (default 4).
    pub update_epochs: usize,
    /// Normalise advantages per minibatch (default true).
    pub norm_adv: bool,
    /// Surrogate clipping ε (default 0.2).
    pub clip_coef: f64,
    /// Clip the value loss like the policy (default true).
    pub clip_vloss: bool,
    /// Entropy bonus coefficient (default 0).
    pub ent_coef: f64,
    /// Value loss coefficient (default 0.5).
    pub vf_coef: f64,
    /// Global gradient norm limit (default 0.5).
    pub max_grad_norm: f64,
    /// Stop the epochs of an update once the approximate KL exceeds this (default 0.05; `null` disables).
    pub target_kl: Option<f64>,
    /// Adapt the learning rate to keep each update's KL near this ([`crate::trainer::adapt_learning_rate`],
    /// rsl_rl's rule; default `null`: the constant `learning_rate`). Measured on BRUCE walking: with the
    /// constant 3e-4, the policy's σ shrank over 2M steps until updates reached KL 0.05–0.1 and a clip
    /// fraction of 0.4, and the run collapsed (KL 2–60, return 29 → 5 within 40 iterations).
    pub desired_kl: Option<f64>,
    /// Scale rewards by the running std of the discounted return (default true).
    pub norm_reward: bool,
    /// Clip of normalised observations (default 10).
    pub obs_clip: f64,
    /// Clip of scaled rewards (default 10).
    pub reward_clip: f64,
    /// Environments stepped together through a rollout: the first `env_group` take all `num_steps` steps,
    /// then the next group, and so on (default 0: all environments at once, every step, the order of runs
    /// from before the setting). A small group's worlds stay in the core's cache between its steps, at the
    /// cost of smaller inference batches; the samples are the same in distribution, the order of the random
    /// draws and of the normalisers' updates is not (docs/DESIGN.md §8).
    pub env_group: usize,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            num_envs: 32,
            num_steps: 64,
            learning_rate: 3e-4,
            anneal_lr: false,
            gamma: 0.99,
            gae_lambda: 0.95,
            num_minibatches: 4,
            update_epochs: 4,
            norm_adv: true,
            clip_coef: 0.2,
            clip_vloss: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: Some(0.05),
            desired_kl: None,
            norm_reward: true,
            obs_clip: 10.0,
            reward_clip: 10.0,
            env_group: 0,
        }
    }
}

impl PpoConfig {
    /// Environments per group of the rollout ([`Self::env_group`]): all of them for 0 or a group as large.
    pub fn group_size(&self) -> usize {
        if self.env_group == 0 { self.num_envs } else { self.env_group.min(self.num_envs) }
    }

    /// Samples per iteration: `num_envs × num_steps`.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }

    /// Samples per minibatch.
    pub fn minibatch_size(&self) -> usize {
        self.batch_size() / self.num_minibatches.max(1)
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(LearnError::Invalid(what));
        if !(1..=MAX_ENVS).contains(&self.num_envs) {
            return bad(format!("num_envs must be between 1 and {MAX_ENVS}, got {}", self.num_envs));
        }
        if !(1..=MAX_STEPS_PER_ENV).contains(&self.num_steps) {
            return bad(format!("num_steps must be between 1 and {MAX_STEPS_PER_ENV}, got {}", self.num_steps));
        }
        if self.batch_size() > MAX_BATCH {
            return bad(format!("num_envs × num_steps must be at most {MAX_BATCH}, got {}", self.batch_size()));
        }
        if self.env_group > MAX_ENVS {
            return bad(format!("env_group must be at most {MAX_ENVS} (0: all environments), got {}", self.env_group));
        }
        if self.num_minibatches == 0 || self.num_minibatches > self.batch_size() {
            return bad(format!(
                "num_minibatches must be between 1 and the batch size {} (num_envs × num_steps), got {}",
                self.batch_size(),
                self.num_minibatches
            ));
        }
        if !(1..=MAX_EPOCHS).contains(&self.update_epochs) {
            return bad(format!("update_epochs must be between 1 and {MAX_EPOCHS}, got {}", self.update_epochs));
        }
        let positive = [
            ("learning_rate", self.learning_rate),
            ("clip_coef", self.clip_coef),
            ("max_grad_norm", self.max_grad_norm),
            ("obs_clip", self.obs_clip),
            ("reward_clip", self.reward_clip),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be a positive number, got {v}"));
            }
        }
        for (name, v) in [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(format!("{name} must be between 0 and 1, got {v}"));
            }
        }
        for (name, v) in [("ent_coef", self.ent_coef), ("vf_coef", self.vf_coef)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} must be a non-negative number, got {v}"));
            }
        }
        if let Some(kl) = self.target_kl
            && !(kl.is_finite() && kl > 0.0)
        {
            return bad(format!("target_kl must be a positive number or null, got {kl}"));
        }
        if let Some(kl) = self.desired_kl
            && !(kl.is_finite() && kl > 0.0)
        {
            return bad(format!("desired_kl must be a positive number or null, got {kl}"));
        }
        Ok(())
    }
}

/// Shape of the actor and critic MLPs (the observation and action sizes come from the robot).
#[derive(Config, Debug, PartialEq)]
pub struct NetworkConfig {
    /// Units per hidden layer (default 256, DESIGN.md §8).
    #[config(default = 256)]
    pub hidden_size: usize,
    /// Hidden layers (default 8, DESIGN.md §8).
    #[config(default = 8)]
    pub hidden_layers: usize,
    /// Initial `log σ` of the policy (default −2: σ ≈ 0.135, i.e. residual noise ≈ 4° on the legs and 1.4°
    /// on the arms at the paper's δ). Measured on BRUCE standing (DR off, 60k steps): with CleanRL's σ = 1
    /// every episode falls within 0.6 s and PPO did not change the return (−1.0 per step); with σ = e⁻²
    /// the reward is +0.6 per step from the start, the critic's explained variance reaches 0.6–0.8 and KL
    /// and clip fraction stay in PPO's usual range. Bounded residual RL starts from a reference that PD
    /// already tracks; exploration should be small against δ (AMP/PHC-style IsaacGym humanoid imitation
    /// uses a fixed σ = e^−2.9).
    #[config(default = -2.0)]
    pub init_log_std: f64,
    /// Initial gain of the policy mean's output layer (default 0.01, so the first policy is ≈ the PD
    /// reference; larger values start from a random, state-dependent residual).
    #[config(default = 0.01)]
    pub actor_output_gain: f64,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self::new()
    }
}

impl NetworkConfig {
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_HIDDEN_SIZE).contains(&self.hidden_size) || !(1..=MAX_HIDDEN_LAYERS).contains(&self.hidden_layers) {
            return Err(LearnError::Invalid(format!(
                "networks need 1 to {MAX_HIDDEN_LAYERS} hidden layers of 1 to {MAX_HIDDEN_SIZE} units, got {} × {}",
                self.hidden_layers, self.hidden_size
            )));
        }
        if !(self.actor_output_gain.is_finite() && (0.0..=100.0).contains(&self.actor_output_gain)) {
            return Err(LearnError::Invalid(format!(
                "actor_output_gain must be in [0, 100], got {}",
                self.actor_output_gain
            )));
        }
        if !(self.init_log_std.is_finite() && (-10.0..=2.0).contains(&self.init_log_std)) {
            return Err(LearnError::Invalid(format!("init_log_std must be in [-10, 2], got {}", self.init_log_std)));
        }
        Ok(())
    }
}

/// When a training call stops (whichever comes first). At least one must be set.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// Wall-clock minutes of this call (`--minutes M`).
    pub minutes: Option<f64>,
    /// Total environment steps of the run, counted across resumes (`--steps N`).
    pub steps: Option<u64>,
}

impl Budget {
    pub fn minutes(m: f64) -> Self {
        Self { minutes: Some(m), steps: None }
    }

    pub fn steps(n: u64) -> Self {
        Self { minutes: None, steps: Some(n) }
    }

    pub fn validate(&self) -> Result<()> {
        if self.minutes.is_none() && self.steps.is_none() {
            return Err(LearnError::Invalid("give a training budget: minutes or steps".into()));
        }
        if let Some(m) = self.minutes
            && !(m.is_finite() && m > 0.0)
        {
            return Err(LearnError::Invalid(format!("minutes must be a positive number, got {m}")));
        }
        if self.steps == Some(0) {
            return Err(LearnError::Invalid("steps must be at least 1".into()));
        }
        Ok(())
    }
}

/// The whole training configuration (`config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Robot name (`bruce`, `g1`, ...); every track must be for it.
    pub robot: String,
    /// Motion ids, in track order. Empty means "take them from the tracks" (filled in by the trainer).
    #[serde(default)]
    pub motions: Vec<String>,
    /// Run seed; every random stream derives from it (default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The environment for training (default: DR on, paper δ).
    #[serde(default)]
    pub env: EnvConfig,
    #[serde(default)]
    pub ppo: PpoConfig,
    #[serde(default)]
    pub network: NetworkConfig,
    #[serde(default)]
    pub aps: ApsConfig,
    #[serde(default)]
    pub budget: Budget,
    /// Write a checkpoint every this many iterations (default 10; also at the end and on cancel).
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
    /// Complete checkpoints kept in the run directory (default 2, at least 1).
    #[serde(default = "default_keep")]
    pub keep_checkpoints: usize,
    /// The AMP baseline's discriminator; absent in every other run ([`Method::Amp`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amp: Option<AmpConfig>,
    /// Data directory with the robots (default: `DataDir::resolve(None)`). Not part of what the run means.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data_dir: Option<PathBuf>,
}

fn default_seed() -> u64 {
    1
}

fn default_checkpoint_every() -> u64 {
    10
}

fn default_keep() -> usize {
    2
}

impl TrainConfig {
    /// Defaults for `robot`, with a budget still to be set.
    pub fn new(robot: &str) -> Self {
        Self {
            robot: robot.to_string(),
            motions: Vec::new(),
            seed: default_seed(),
            env: EnvConfig::default(),
            ppo: PpoConfig::default(),
            network: NetworkConfig::default(),
            aps: ApsConfig::default(),
            budget: Budget::default(),
            checkpoint_every: default_checkpoint_every(),
            keep_checkpoints: default_keep(),
            amp: None,
            data_dir: None,
        }
    }

    /// What the run trains: AMP when it has a discriminator, else the method of its action mode.
    pub fn method(&self) -> Method {
        if self.amp.is_some() { Method::Amp } else { Method::of(self.env.action) }
    }

    pub fn validate(&self) -> Result<()> {
        if self.robot.is_empty() {
            return Err(LearnError::Invalid("robot name is empty".into()));
        }
        self.env.validate()?;
        self.ppo.validate()?;
        self.network.validate()?;
        self.aps.validate()?;
        self.budget.validate()?;
        if let Some(amp) = &self.amp {
            amp.validate()?;
            if self.env.action != ActionMode::Targets {
                return Err(LearnError::Invalid("an AMP run's policy outputs PD targets (env.action \"targets\")".into()));
            }
        }
        if self.checkpoint_every == 0 {
            return Err(LearnError::Invalid("checkpoint_every must be at least 1".into()));
        }
        if self.keep_checkpoints == 0 {
            return Err(LearnError::Invalid("keep_checkpoints must be at least 1".into()));
        }
        Ok(())
    }

    /// The actor's configuration for a robot with `dof` joints and actor observations of `obs_dim`.
    pub fn actor_config(&self, obs_dim: usize, dof: usize) -> ActorConfig {
        ActorConfig::new(obs_dim, dof)
            .with_hidden_size(self.network.hidden_size)
            .with_hidden_layers(self.network.hidden_layers)
            .with_init_log_std(self.network.init_log_std)
            .with_output_gain(self.network.actor_output_gain)
            .with_init_seed(crate::rng::derive_seed(self.seed, crate::rng::stream::ACTOR_INIT, 0))
    }

    /// The critic's configuration for critic observations of `obs_dim`.
    pub fn critic_config(&self, obs_dim: usize) -> CriticConfig {
        CriticConfig::new(obs_dim)
            .with_hidden_size(self.network.hidden_size)
            .with_hidden_layers(self.network.hidden_layers)
            .with_init_seed(crate::rng::derive_seed(self.seed, crate::rng::stream::CRITIC_INIT, 0))
    }
}

/// Every option of a training run, in one shape for every front end: `ictrl train` (its flags are these
/// names with dashes), the train jobs of the API (`{kind: "train", name, resume, motions, ...options}`) and
/// the browser's training form. What the run trains on (robot aside: the motions) each front end selects in
/// its own syntax and passes to [`Self::resolve`] as ids. An option left out takes the recipe's default in a
/// new run; for a resumed run see [`Self::resolve`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainOptions {
    pub robot: String,
    /// What is trained (default I-CTRL); see [`Method`].
    #[serde(default)]
    pub method: Method,
    /// Wall-clock budget of this call (minutes).
    #[serde(default)]
    pub minutes: Option<f64>,
    /// Budget in environment steps, counted over the whole run (a resumed run's earlier steps included).
    /// With `minutes` too, the run stops at whichever comes first; at least one is needed.
    #[serde(default)]
    pub steps: Option<u64>,
    /// The residual bounds δ (default: the paper's).
    #[serde(default)]
    pub delta: Delta,
    /// Domain randomization (default on).
    #[serde(default = "yes")]
    pub dr: bool,
    #[serde(default)]
    pub terrain: TerrainKind,
    #[serde(default = "one")]
    pub seed: u64,
    /// Parallel environments (default 32, at most 256).
    #[serde(default)]
    pub envs: Option<usize>,
    /// Steps per environment per iteration (default 64, at most 4096).
    #[serde(default)]
    pub num_steps: Option<usize>,
    /// PPO epochs over each batch (default 4, at most 64).
    #[serde(default)]
    pub update_epochs: Option<usize>,
    /// Minibatches per epoch (default 4).
    #[serde(default)]
    pub num_minibatches: Option<usize>,
    /// Adam's learning rate, or the starting one with `desired_kl` (default 3e-4, at most 0.01).
    #[serde(default)]
    pub learning_rate: Option<f64>,
    /// Hidden layers of the actor and of the critic (default 8, at most 16).
    #[serde(default)]
    pub hidden_layers: Option<usize>,
    /// Units per hidden layer (default 256, at most 1024).
    #[serde(default)]
    pub hidden_size: Option<usize>,
    /// The policy's initial `log σ` (default −1, the recipe's; in [−10, 2]).
    #[serde(default)]
    pub init_log_std: Option<f64>,
    /// Checkpoint every this many iterations (default 10).
    #[serde(default)]
    pub checkpoint_every: Option<u64>,
    /// Complete checkpoints kept (default 2).
    #[serde(default)]
    pub keep_checkpoints: Option<usize>,
    /// Fraction of episodes started at a random frame instead of the scheduler's clip start (default 0).
    #[serde(default)]
    pub rsi: Option<f64>,
    /// Adapt the learning rate to keep each update's KL near this (default 0.01, the recipe's; 0: a constant
    /// learning rate).
    #[serde(default)]
    pub desired_kl: Option<f64>,
    /// Reference noise in training: each episode draws σ uniformly from `[0, ref_noise_deg]` degrees for the
    /// Gaussian noise on `q_ref` (default 0).
    #[serde(default)]
    pub ref_noise_deg: Option<f64>,
    /// End training episodes when the root strays beyond the success radius (default off). Not given, a
    /// resumed run keeps its own; given, it switches a resumed run's rule from there on (a fine-tuning stage
    /// that asks a policy which already lives to stay on the reference's path).
    #[serde(default)]
    pub end_on_root_deviation: Option<bool>,
    /// Under `end_on_root_deviation`, how far the root may stray before an episode ends, in success radii
    /// (default 1; larger: a looser rule, for a policy that drifts far). Not given, a resumed run keeps its
    /// own; given, it changes from the resumed iteration on.
    #[serde(default)]
    pub root_deviation_factor: Option<f64>,
    /// After a failed episode the environment draws its next motion by the scheduler's priorities, every
    /// priority recomputed at each completion, instead of retrying the same clip (default false, the paper's
    /// Algorithm 1; see [`ApsConfig::redraw_on_failure`]). Not given, a resumed run keeps its own.
    #[serde(default)]
    pub aps_redraw: Option<bool>,
    /// The critic sees privileged state (default); false: it sees what the actor sees.
    #[serde(default = "yes")]
    pub privileged_critic: bool,
    /// Reward weights replacing the method's defaults, by the term's config key (`contact_penalty`,
    /// `joint`, ...): an exponential term's ω (its λ kept) or a penalty's λ. A resumed run keeps its own
    /// weights but those given here, which replace the run's from the resumed iteration on (a fine-tuning
    /// stage, e.g. `root_follow` to reward keeping up with the reference's root). An I-CTRL run's contact
    /// penalty is the recipe's 0 unless given here (the paper's is 1).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub reward_weights: BTreeMap<String, f64>,
    /// Environments stepped together through a rollout (default 8, the recipe's; 0: all at once; see
    /// [`PpoConfig::env_group`]). Not given, a resumed run keeps its own; given, it changes from the resumed
    /// iteration on.
    #[serde(default)]
    pub env_group: Option<usize>,
}

/// The training method: I-CTRL or one of the paper's baselines, in the same networks, PPO and physics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The bounded residual on the reference with the paper's tracking reward.
    #[default]
    Ictrl,
    /// DeepMimic (Peng et al. 2018): the policy outputs the PD targets themselves
    /// ([`ActionMode::Targets`]), DeepMimic's imitation reward ([`RewardConfig::deepmimic`]), reference state
    /// initialisation (every episode starts at a random frame unless `rsi` says otherwise) and early
    /// termination on a fall. δ does not apply.
    Deepmimic,
    /// AMP (Peng et al. 2021): PD-target actions as DeepMimic, a discriminator of reference and policy
    /// transitions trained beside PPO ([`crate::amp`]) whose style reward is mixed half and half with a task
    /// reward that follows the reference root ([`RewardConfig::amp`]); reference state initialisation and
    /// early termination as DeepMimic.
    Amp,
}

impl Method {
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Ictrl => "ictrl",
            Method::Deepmimic => "deepmimic",
            Method::Amp => "amp",
        }
    }

    /// The method whose policies act in `action` mode, when nothing else is known (a policy written before
    /// policies recorded their method; AMP's act in the same mode as DeepMimic's).
    pub fn of(action: ActionMode) -> Self {
        match action {
            ActionMode::Residual => Method::Ictrl,
            ActionMode::Targets => Method::Deepmimic,
        }
    }
}

fn yes() -> bool {
    true
}

fn one() -> u64 {
    1
}

/// Largest `envs` a run may ask for.
pub const MAX_OPTION_ENVS: usize = 256;
/// Largest `num_steps` a run may ask for.
pub const MAX_OPTION_NUM_STEPS: usize = 4096;
/// Largest `update_epochs` a run may ask for.
pub const MAX_OPTION_UPDATE_EPOCHS: usize = 64;
/// Largest `hidden_layers` a run may ask for.
pub const MAX_OPTION_HIDDEN_LAYERS: usize = 16;
/// Largest `hidden_size` a run may ask for.
pub const MAX_OPTION_HIDDEN_SIZE: usize = 1024;
/// Largest `learning_rate` a run may ask for.
pub const MAX_OPTION_LEARNING_RATE: f64 = 0.01;

/// The project's training recipe: where a new run of any front end (`ictrl train`, the jobs API, the
/// browser) starts from other values than [`TrainConfig::new`], which keeps the paper's rewards and CleanRL's
/// PPO. Each was measured against that configuration (docs/DESIGN.md §8, the README's "The paper's
/// baselines" and "Library policies"): with 8 × 256 networks a constant 3e-4 makes most updates stop after one
/// epoch on the KL guard, the paper's contact penalty slowed every robot's library run from its first million
/// samples, and σ₀ = e⁻² explored too little to learn a whole clip without the scheduler. An option given in
/// the call replaces each; a resumed run keeps its own.
pub mod recipe {
    /// KL the adaptive learning rate aims at (`desired_kl`; an option of 0 asks for the constant rate).
    pub const DESIRED_KL: f64 = 0.01;
    /// The policy's initial `log σ` (`init_log_std`).
    pub const INIT_LOG_STD: f64 = -1.0;
    /// I-CTRL's contact penalty λ (`reward_weights.contact_penalty`; the paper's is 1). DeepMimic's and AMP's
    /// rewards have no contact term.
    pub const CONTACT_PENALTY: f64 = 0.0;
    /// A failed episode draws its next motion by the scheduler's priorities (`aps_redraw`; Algorithm 1 retries
    /// the same clip): at equal samples from the first iteration it was level at 6 M samples and far ahead at
    /// 11.6 M on BRUCE's library (README, "Library policies").
    pub const APS_REDRAW: bool = true;
    /// PPO epochs over each batch (`update_epochs`; `TrainConfig::new`'s 4): the learner is most of an
    /// iteration's time on 2 cores, and with 2 epochs BRUCE's library run made 1.9× the samples an hour and was
    /// ahead per sample; G1's made 1.8× and was a little behind per sample (README, "Library policies").
    pub const UPDATE_EPOCHS: usize = 2;
    /// Environments stepped together through a rollout (`env_group`; `TrainConfig::new`'s 0, all at once): with
    /// 64 environments on one core each step missed the core's 1 MB L2 cache ~1,650 times, and in groups of 8
    /// G1's rollout took less time per sample (docs/DESIGN.md §8).
    pub const ENV_GROUP: usize = 8;
}

impl TrainOptions {
    /// Options for `robot` with every default and the given budget.
    pub fn new(robot: &str, budget: Budget) -> Self {
        Self {
            robot: robot.to_string(),
            method: Method::Ictrl,
            minutes: budget.minutes,
            steps: budget.steps,
            delta: Delta::default(),
            dr: true,
            terrain: TerrainKind::default(),
            seed: 1,
            envs: None,
            num_steps: None,
            update_epochs: None,
            num_minibatches: None,
            learning_rate: None,
            hidden_layers: None,
            hidden_size: None,
            init_log_std: None,
            checkpoint_every: None,
            keep_checkpoints: None,
            rsi: None,
            desired_kl: None,
            ref_noise_deg: None,
            end_on_root_deviation: None,
            root_deviation_factor: None,
            aps_redraw: None,
            privileged_critic: true,
            reward_weights: BTreeMap::new(),
            env_group: None,
        }
    }

    /// The configuration of a run with these options on `motions`, checked; `data_dir` is recorded in it.
    ///
    /// The resume rule lives here and only here. `saved` is the configuration of the run being resumed: it
    /// keeps its robot, motions, method, networks, PPO recipe, observation, rewards and randomization (its
    /// policy depends on them); a call may change its budget, checkpointing, random-start fraction, adaptive
    /// learning rate, reference noise, root-deviation rule, rollout grouping and the reward weights it names,
    /// and keeps the saved values of those it does not give.
    pub fn resolve(&self, motions: &[String], data_dir: Option<PathBuf>, saved: Option<&TrainConfig>) -> Result<TrainConfig> {
        let bound = |name: &str, v: Option<usize>, max: usize| match v {
            Some(n) if n == 0 || n > max => Err(LearnError::Invalid(format!("{name} must be between 1 and {max}, got {n}"))),
            _ => Ok(()),
        };
        bound("envs", self.envs, MAX_OPTION_ENVS)?;
        bound("num_steps", self.num_steps, MAX_OPTION_NUM_STEPS)?;
        bound("update_epochs", self.update_epochs, MAX_OPTION_UPDATE_EPOCHS)?;
        bound("hidden_layers", self.hidden_layers, MAX_OPTION_HIDDEN_LAYERS)?;
        bound("hidden_size", self.hidden_size, MAX_OPTION_HIDDEN_SIZE)?;
        if let Some(g) = self.env_group
            && g > MAX_OPTION_ENVS
        {
            return Err(LearnError::Invalid(format!(
                "env_group must be at most {MAX_OPTION_ENVS} (0: all environments at once), got {g}"
            )));
        }
        if let Some(lr) = self.learning_rate
            && !(lr.is_finite() && lr > 0.0 && lr <= MAX_OPTION_LEARNING_RATE)
        {
            return Err(LearnError::Invalid(format!(
                "learning_rate must be a positive number of at most {MAX_OPTION_LEARNING_RATE}, got {lr}"
            )));
        }
        if let Some(kl) = self.desired_kl
            && !(kl.is_finite() && kl >= 0.0)
        {
            return Err(LearnError::Invalid(format!(
                "desired_kl must be a positive number, or 0 for a constant learning rate, got {kl}"
            )));
        }
        let mut config = TrainConfig::new(&self.robot);
        config.motions = motions.to_vec();
        config.seed = self.seed;
        config.env = EnvConfig {
            delta: self.delta,
            terrain: self.terrain,
            randomization: if self.dr { Randomization::default() } else { Randomization::OFF },
            privileged_critic: self.privileged_critic,
            ..EnvConfig::default()
        };
        if let Some(n) = self.envs {
            config.ppo.num_envs = n;
        }
        if let Some(n) = self.num_steps {
            config.ppo.num_steps = n;
            config.ppo.num_minibatches = config.ppo.num_minibatches.min(config.ppo.batch_size().max(1));
        }
        config.ppo.update_epochs = self.update_epochs.unwrap_or(recipe::UPDATE_EPOCHS);
        if let Some(n) = self.num_minibatches {
            config.ppo.num_minibatches = n;
        }
        if let Some(lr) = self.learning_rate {
            config.ppo.learning_rate = lr;
        }
        if let Some(n) = self.hidden_layers {
            config.network.hidden_layers = n;
        }
        if let Some(n) = self.hidden_size {
            config.network.hidden_size = n;
        }
        config.network.init_log_std = self.init_log_std.unwrap_or(recipe::INIT_LOG_STD);
        config.env.termination.end_on_root_deviation = self
            .end_on_root_deviation
            .or(saved.map(|c| c.env.termination.end_on_root_deviation))
            .unwrap_or(false);
        config.env.termination.root_deviation_factor = self
            .root_deviation_factor
            .or(saved.map(|c| c.env.termination.root_deviation_factor))
            .unwrap_or(1.0);
        let default_rsi = match self.method {
            Method::Ictrl => 0.0,
            Method::Deepmimic => {
                config.env.action = ActionMode::Targets;
                config.env.rewards = RewardConfig::deepmimic();
                config.env.delta = Delta::UNBOUNDED;
                1.0
            }
            Method::Amp => {
                config.env.action = ActionMode::Targets;
                config.env.rewards = RewardConfig::amp();
                config.env.delta = Delta::UNBOUNDED;
                config.amp = Some(AmpConfig::default());
                1.0
            }
        };
        if self.method == Method::Ictrl {
            config.env.rewards.set_weight("contact_penalty", recipe::CONTACT_PENALTY).map_err(LearnError::Invalid)?;
        }
        // A resumed run starts from its own weights; the call's replace them from the resumed iteration on (a
        // fine-tuning stage with a changed reward), the run's others kept.
        if let Some(saved) = saved {
            config.env.rewards = saved.env.rewards;
        }
        for (key, &w) in &self.reward_weights {
            config.env.rewards.set_weight(key, w).map_err(LearnError::Invalid)?;
        }
        config.aps.rsi_fraction = self.rsi.or(saved.map(|c| c.aps.rsi_fraction)).unwrap_or(default_rsi);
        let saved_aps = saved.map(|c| &c.aps);
        config.aps.redraw_on_failure = self.aps_redraw.or(saved_aps.map(|a| a.redraw_on_failure)).unwrap_or(recipe::APS_REDRAW);
        config.aps.recompute_all = config.aps.redraw_on_failure || saved_aps.is_some_and(|a| a.recompute_all);
        // 0 asks for the constant learning rate; not given, a resumed run keeps its own, a new one the recipe's.
        config.ppo.desired_kl = match (self.desired_kl, saved) {
            (Some(kl), _) if kl == 0.0 => None,
            (Some(kl), _) => Some(kl),
            (None, Some(saved)) => saved.ppo.desired_kl,
            (None, None) => Some(recipe::DESIRED_KL),
        };
        config.env.ref_noise_max_deg = self.ref_noise_deg.or(saved.map(|c| c.env.ref_noise_max_deg)).unwrap_or(0.0);
        config.ppo.env_group = self.env_group.or(saved.map(|c| c.ppo.env_group)).unwrap_or(recipe::ENV_GROUP);
        config.budget = Budget { minutes: self.minutes, steps: self.steps };
        if let Some(k) = self.checkpoint_every {
            config.checkpoint_every = k;
        }
        if let Some(k) = self.keep_checkpoints {
            config.keep_checkpoints = k;
        }
        config.data_dir = data_dir;
        let config = match saved {
            Some(saved) => saved.resumed_with(&config),
            None => config,
        };
        config.validate()?;
        Ok(config)
    }

    /// What a resumed run keeps of its own where these options, in a new run, would give something else:
    /// `run` is the configuration [`Self::resolve`] gave for these options and `motions` (a resumed run's or
    /// a new one's); one line per setting, `path: the run's VALUE (this call: VALUE)`, empty when nothing
    /// differs (always for a new run) or when the options do not resolve. Budget, checkpointing and the data directory are the call's and never
    /// listed, nor the physics solver settings (no option: the run's are its robot's at its start); the
    /// motions are listed as counts. Front ends show these lines so that a flag the resume rule
    /// overrides (`--envs`, `--reward`, `--no-dr`, ...) is never ignored silently.
    pub fn kept_on_resume(&self, motions: &[String], run: &TrainConfig) -> Vec<String> {
        let Ok(fresh) = self.resolve(motions, None, None) else {
            return Vec::new();
        };
        let mut lines = Vec::new();
        if fresh.motions != run.motions {
            lines.push(format!("motions: the run's {} clip(s) (this call: {})", run.motions.len(), fresh.motions.len()));
        }
        let value = |c: &TrainConfig| {
            let mut v = serde_json::to_value(c).unwrap_or_default();
            if let Some(map) = v.as_object_mut() {
                for call_s in ["motions", "budget", "checkpoint_every", "keep_checkpoints", "data_dir"] {
                    map.remove(call_s);
                }
                // The physics solver is no option: a run records its robot's at its start.
                if let Some(env) = map.get_mut("env").and_then(|e| e.as_object_mut()) {
                    env.remove("solver");
                }
            }
            v
        };
        json_differences("", &value(run), &value(&fresh), &mut lines);
        lines
    }
}

/// Appends `path: the run's A (this call: B)` for every leaf where `run` and `call` differ.
fn json_differences(path: &str, run: &serde_json::Value, call: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value;
    match (run, call) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                json_differences(&sub, a.get(k).unwrap_or(&Value::Null), b.get(k).unwrap_or(&Value::Null), out);
            }
        }
        (a, b) if a != b => out.push(format!("{path}: the run's {a} (this call: {b})")),
        _ => {}
    }
}

impl TrainConfig {
    /// This saved run continued with what `call` may change (the resume rule of [`TrainOptions::resolve`]):
    /// budget, checkpointing, data directory, random-start fraction, the scheduler's redraw rule, adaptive
    /// learning rate, reference noise, ending on root deviation (the rule and its distance), the rollout's
    /// environment groups and the reward weights from `call` (which [`TrainOptions::resolve`] builds from the
    /// run's own and the call's changes), everything else from `self`.
    pub fn resumed_with(&self, call: &TrainConfig) -> TrainConfig {
        TrainConfig {
            aps: ApsConfig {
                rsi_fraction: call.aps.rsi_fraction,
                redraw_on_failure: call.aps.redraw_on_failure,
                recompute_all: call.aps.recompute_all,
                ..self.aps.clone()
            },
            env: EnvConfig {
                ref_noise_max_deg: call.env.ref_noise_max_deg,
                rewards: call.env.rewards,
                termination: Termination {
                    end_on_root_deviation: call.env.termination.end_on_root_deviation,
                    root_deviation_factor: call.env.termination.root_deviation_factor,
                    ..self.env.termination
                },
                ..self.env.clone()
            },
            ppo: PpoConfig { desired_kl: call.ppo.desired_kl, env_group: call.ppo.env_group, ..self.ppo.clone() },
            budget: call.budget.clone(),
            checkpoint_every: call.checkpoint_every,
            keep_checkpoints: call.keep_checkpoints,
            data_dir: call.data_dir.clone(),
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> TrainOptions {
        TrainOptions::new("bruce", Budget::steps(64))
    }

    fn resolve(o: TrainOptions, saved: Option<&TrainConfig>) -> Result<TrainConfig> {
        o.resolve(&["cmu_07_01".to_string()], None, saved)
    }

    #[test]
    fn a_new_run_takes_the_recipes_epochs_an_option_replaces_them_and_a_resume_keeps_its_own() {
        let new = resolve(options(), None).expect("new run");
        assert_eq!(new.ppo.update_epochs, recipe::UPDATE_EPOCHS);
        assert_ne!(recipe::UPDATE_EPOCHS, TrainConfig::new("bruce").ppo.update_epochs, "the recipe differs from the base");
        let four = resolve(TrainOptions { update_epochs: Some(4), ..options() }, None).expect("4 epochs");
        assert_eq!(four.ppo.update_epochs, 4);
        // A run started with 4 epochs keeps them when resumed without the option, and when resumed with another.
        assert_eq!(resolve(options(), Some(&four)).expect("resumed").ppo.update_epochs, 4);
        let asked = resolve(TrainOptions { update_epochs: Some(2), ..options() }, Some(&four)).expect("resumed");
        assert_eq!(asked.ppo.update_epochs, 4);
        let lines = TrainOptions { update_epochs: Some(2), ..options() }.kept_on_resume(&four.motions, &four);
        assert!(lines.iter().any(|l| l.starts_with("ppo.update_epochs: the run's 4")), "{lines:?}");
    }

    /// A new run steps its environments in the recipe's groups; a run saved before the setting (no
    /// `env_group` in its config) reads as all at once and stays so when resumed, unless the call names a
    /// group, which then applies from the resumed iteration on.
    #[test]
    fn the_rollout_s_groups_are_the_recipe_s_for_a_new_run_and_a_run_s_own_on_resume() {
        let new = resolve(options(), None).expect("new run");
        assert_eq!(new.ppo.env_group, recipe::ENV_GROUP);
        assert_eq!(TrainConfig::new("bruce").ppo.env_group, 0, "the base steps all environments at once");
        let mut json = serde_json::to_value(&new).expect("json");
        json["ppo"].as_object_mut().expect("ppo").remove("env_group");
        let old: TrainConfig = serde_json::from_value(json).expect("a config from before the setting");
        assert_eq!(old.ppo.env_group, 0);
        assert_eq!(resolve(options(), Some(&old)).expect("resumed").ppo.env_group, 0);
        let asked = resolve(TrainOptions { env_group: Some(8), ..options() }, Some(&old)).expect("resumed");
        assert_eq!(asked.ppo.env_group, 8);
        assert_eq!(asked.resumed_with(&asked).ppo.env_group, 8, "the trainer's second application keeps it");
        let too_many = resolve(TrainOptions { env_group: Some(257), ..options() }, None).unwrap_err().to_string();
        assert!(too_many.contains("env_group must be at most 256"), "{too_many}");
        assert_eq!(PpoConfig { num_envs: 64, env_group: 8, ..PpoConfig::default() }.group_size(), 8);
        assert_eq!(PpoConfig { num_envs: 6, env_group: 8, ..PpoConfig::default() }.group_size(), 6);
        assert_eq!(PpoConfig { num_envs: 64, env_group: 0, ..PpoConfig::default() }.group_size(), 64);
    }

    #[test]
    fn the_redraw_rule_is_the_default_of_a_new_run_set_by_its_option_and_kept_on_resume() {
        let redraw = resolve(options(), None).expect("new run");
        assert_eq!((redraw.aps.redraw_on_failure, redraw.aps.recompute_all), (true, true), "the recipe's");
        let fresh = resolve(TrainOptions { aps_redraw: Some(false), ..options() }, None).expect("Algorithm 1");
        assert_eq!((fresh.aps.redraw_on_failure, fresh.aps.recompute_all), (false, false), "Algorithm 1");
        let old = resolve(options(), Some(&fresh)).expect("a run without it");
        assert!(!old.aps.redraw_on_failure && !old.aps.recompute_all, "a resumed run keeps its own rule");
        let kept = resolve(options(), Some(&redraw)).expect("kept");
        assert_eq!((kept.aps.redraw_on_failure, kept.aps.recompute_all), (true, true));
        let added = resolve(TrainOptions { aps_redraw: Some(true), ..options() }, Some(&fresh)).expect("added");
        assert_eq!((added.aps.redraw_on_failure, added.aps.recompute_all), (true, true), "a resume may turn it on");
        let off = resolve(TrainOptions { aps_redraw: Some(false), ..options() }, Some(&redraw)).expect("off");
        assert!(!off.aps.redraw_on_failure && off.aps.recompute_all, "off again: priorities stay recomputed");
    }

    #[test]
    fn choices_not_given_keep_the_resumed_run_s_and_bad_ones_are_refused() {
        let fresh = resolve(options(), None).expect("fresh");
        assert_eq!((fresh.aps.rsi_fraction, fresh.ppo.desired_kl, fresh.env.ref_noise_max_deg), (0.0, Some(0.01), 0.0));
        let noisy =
            resolve(TrainOptions { ref_noise_deg: Some(5.0), rsi: Some(0.5), desired_kl: Some(0.02), ..options() }, None)
                .expect("noisy");
        assert_eq!((noisy.aps.rsi_fraction, noisy.ppo.desired_kl, noisy.env.ref_noise_max_deg), (0.5, Some(0.02), 5.0));
        let resumed = resolve(options(), Some(&noisy)).expect("resumed");
        assert_eq!((resumed.aps.rsi_fraction, resumed.ppo.desired_kl, resumed.env.ref_noise_max_deg), (0.5, Some(0.02), 5.0));
        let constant = resolve(TrainOptions { desired_kl: Some(0.0), ..options() }, Some(&noisy)).expect("constant");
        assert_eq!(constant.ppo.desired_kl, None);
        assert_eq!(resolve(options(), Some(&constant)).expect("kept").ppo.desired_kl, None);
        for bad in [f64::NAN, -0.01] {
            let err = resolve(TrainOptions { desired_kl: Some(bad), ..options() }, None).expect_err("bad kl");
            assert!(err.to_string().contains("desired_kl"), "{err}");
        }
        let changed = resolve(TrainOptions { ref_noise_deg: Some(0.0), ..options() }, Some(&noisy)).expect("changed");
        assert_eq!(changed.env.ref_noise_max_deg, 0.0);
        for bad in [f64::NAN, -1.0, 91.0] {
            let err = resolve(TrainOptions { ref_noise_deg: Some(bad), ..options() }, None).expect_err("bad noise");
            assert!(err.to_string().contains("noise"), "{err}");
        }
    }

    /// The distance of the root-deviation rule is one success radius unless given, kept on resume unless
    /// given, read as 1 from a configuration saved before it existed, and refused when not a positive number
    /// of at most 20.
    #[test]
    fn the_root_deviation_distance_is_a_checked_option_kept_on_resume() {
        let plain = resolve(options(), None).expect("plain");
        assert_eq!(plain.env.termination.root_deviation_factor, 1.0);
        let loose = resolve(
            TrainOptions { end_on_root_deviation: Some(true), root_deviation_factor: Some(2.0), ..options() },
            None,
        )
        .expect("loose");
        assert_eq!(loose.env.termination.root_deviation_factor, 2.0);
        assert_eq!(resolve(options(), Some(&loose)).expect("kept").env.termination.root_deviation_factor, 2.0);
        let tight = resolve(TrainOptions { root_deviation_factor: Some(1.5), ..options() }, Some(&loose)).expect("tight");
        assert_eq!(tight.env.termination.root_deviation_factor, 1.5);
        assert!(tight.env.termination.end_on_root_deviation, "the rule itself is kept");
        let mut old = serde_json::to_value(&loose).expect("json");
        old["env"]["termination"].as_object_mut().expect("termination").remove("root_deviation_factor");
        let old: TrainConfig = serde_json::from_value(old).expect("an older config");
        assert_eq!(old.env.termination.root_deviation_factor, 1.0);
        for bad in [f64::NAN, 0.0, -1.0, 20.5, f64::INFINITY] {
            let err = resolve(TrainOptions { root_deviation_factor: Some(bad), ..options() }, None).expect_err("bad");
            assert!(err.to_string().contains("root_deviation_factor"), "{bad}: {err}");
        }
    }

    /// Ending on root deviation is off for a new run unless asked; a resume keeps the run's rule unless the
    /// call gives one, which then replaces it (a fine-tuning stage), with the termination's other fields kept.
    #[test]
    fn ending_on_root_deviation_is_kept_on_resume_unless_given() {
        let plain = resolve(options(), None).expect("plain");
        assert!(!plain.env.termination.end_on_root_deviation);
        let mut saved = plain.clone();
        saved.env.termination.min_torso_height_frac = 0.5;
        let kept = resolve(options(), Some(&saved)).expect("kept");
        assert!(!kept.env.termination.end_on_root_deviation);
        let on = resolve(TrainOptions { end_on_root_deviation: Some(true), ..options() }, Some(&saved)).expect("on");
        assert!(on.env.termination.end_on_root_deviation);
        assert_eq!(on.env.termination.min_torso_height_frac, 0.5, "the run's other termination settings are kept");
        assert!(resolve(options(), Some(&on)).expect("kept on").env.termination.end_on_root_deviation);
        let off = resolve(TrainOptions { end_on_root_deviation: Some(false), ..options() }, Some(&on)).expect("off");
        assert!(!off.env.termination.end_on_root_deviation);
        let call = TrainOptions { end_on_root_deviation: Some(true), ..options() };
        let motions = ["cmu_07_01".to_string()];
        assert!(
            !call.kept_on_resume(&motions, &on).iter().any(|l| l.contains("end_on_root_deviation")),
            "a rule the call gives is not reported as kept"
        );
        let lines = options().kept_on_resume(&motions, &on);
        assert!(lines.iter().any(|l| l.contains("end_on_root_deviation")), "{lines:?}");
    }

    /// Every setting the resume rule overrides is named with both values; what the call may change is not.
    #[test]
    fn a_resume_names_what_the_run_keeps_over_the_call() {
        let saved = resolve(TrainOptions { envs: Some(8), ..options() }, None).expect("saved");
        let kept_on_resume = |call: &TrainOptions, motions: &[String]| {
            call.kept_on_resume(motions, &call.resolve(motions, None, Some(&saved)).expect("resumed"))
        };
        let same = TrainOptions { envs: Some(8), steps: Some(1 << 20), keep_checkpoints: Some(5), ..options() };
        assert_eq!(kept_on_resume(&same, &["cmu_07_01".to_string()]), Vec::<String>::new());
        let fresh = TrainOptions { envs: Some(16), ..options() };
        assert_eq!(fresh.kept_on_resume(&["cmu_07_01".to_string()], &resolve(fresh.clone(), None).expect("new")), Vec::<String>::new());
        let mut weights = BTreeMap::new();
        weights.insert("contact_penalty".to_string(), 1.0);
        let call = TrainOptions { envs: Some(16), dr: false, reward_weights: weights, ..options() };
        let kept = kept_on_resume(&call, &["cmu_07_01".to_string(), "cmu_02_01".to_string()]);
        let has = |needle: &str| kept.iter().any(|l| l.contains(needle));
        assert!(has("ppo.num_envs: the run's 8 (this call: 16)"), "{kept:?}");
        assert!(has("env.randomization."), "{kept:?}");
        assert!(!has("contact_penalty"), "a reward weight given on resume is the call's: {kept:?}");
        assert!(has("motions: the run's 1 clip(s) (this call: 2)"), "{kept:?}");
        assert!(!has("budget") && !has("keep_checkpoints"), "{kept:?}");
    }

    /// Reward weights given on resume replace the run's own from there on (a fine-tuning stage); the run's
    /// other weights stay, a resume without them keeps the stage's, and bad ones are refused as for a new run.
    #[test]
    fn reward_weights_given_on_resume_start_a_stage_and_keep_the_run_s_others() {
        use ictrl_sim::env::rewards::{ExpTerm, Weight};
        let weights = |pairs: &[(&str, f64)]| pairs.iter().map(|(k, w)| (k.to_string(), *w)).collect::<BTreeMap<_, _>>();
        let saved = resolve(TrainOptions { reward_weights: weights(&[("joint", 2.0)]), ..options() }, None).expect("saved");
        assert_eq!(saved.env.rewards.weight("root_follow"), Some(Weight::Exp(ExpTerm { weight: 0.0, lambda: 10.0 })));
        let plain = resolve(options(), Some(&saved)).expect("resumed without weights");
        assert_eq!(plain.env.rewards, saved.env.rewards, "not given, the run's own");
        let stage = resolve(TrainOptions { reward_weights: weights(&[("root_follow", 0.5)]), ..options() }, Some(&saved))
            .expect("a stage");
        assert_eq!(stage.env.rewards.weight("root_follow"), Some(Weight::Exp(ExpTerm { weight: 0.5, lambda: 10.0 })));
        assert_eq!(stage.env.rewards.weight("joint"), saved.env.rewards.weight("joint"), "the run's other weights stay");
        assert_eq!(stage.env.rewards.weight("contact"), Some(Weight::Penalty(recipe::CONTACT_PENALTY)));
        let json = serde_json::to_string(&stage.env.rewards).expect("json");
        assert!(json.contains("\"root_follow\":{\"weight\":0.5"), "the stage's config records the term: {json}");
        assert_eq!(saved.resumed_with(&stage), stage, "the trainer, applying the resume rule again, keeps the stage");
        let kept = resolve(options(), Some(&stage)).expect("the stage resumed");
        assert_eq!(kept.env.rewards, stage.env.rewards);
        for (bad, word) in [(("root_folow", 0.5), "unknown reward term 'root_folow'"), (("root_follow", f64::NAN), "finite")] {
            let err = resolve(TrainOptions { reward_weights: weights(&[bad]), ..options() }, Some(&saved)).expect_err("bad weight");
            assert!(err.to_string().contains(word), "{err}");
        }
    }

    #[test]
    fn the_update_recipe_is_a_choice_checked_against_the_batch() {
        let c = resolve(TrainOptions { update_epochs: Some(2), num_minibatches: Some(8), ..options() }, None).expect("ok");
        assert_eq!((c.ppo.update_epochs, c.ppo.num_minibatches, c.ppo.minibatch_size()), (2, 8, 256));
        let err = resolve(TrainOptions { update_epochs: Some(0), ..options() }, None).expect_err("0 epochs");
        assert!(err.to_string().contains("update_epochs"), "{err}");
        let err = resolve(TrainOptions { num_minibatches: Some(4096), ..options() }, None).expect_err("too many");
        assert!(err.to_string().contains("num_minibatches"), "{err}");
    }

    /// A resumed run keeps what its policy depends on, whatever the call asks; the call's budget and
    /// checkpointing apply; the options read from JSON refuse unknown keys.
    #[test]
    fn a_resumed_run_keeps_its_recipe_and_takes_the_call_s_budget() {
        let saved = resolve(TrainOptions { envs: Some(8), update_epochs: Some(2), dr: false, ..options() }, None)
            .expect("saved");
        let call = TrainOptions {
            envs: Some(16),
            update_epochs: Some(3),
            dr: true,
            seed: 9,
            steps: Some(4096),
            keep_checkpoints: Some(7),
            ..options()
        };
        let resumed = resolve(call, Some(&saved)).expect("resumed");
        assert_eq!((resumed.ppo.num_envs, resumed.ppo.update_epochs, resumed.seed), (8, 2, 1));
        assert_eq!(resumed.env.randomization, Randomization::OFF);
        assert_eq!((resumed.budget.steps, resumed.keep_checkpoints), (Some(4096), 7));
        for (bad, word) in [(TrainOptions { envs: Some(0), ..options() }, "envs"),
            (TrainOptions { num_steps: Some(5000), ..options() }, "num_steps"),
            (TrainOptions { steps: None, ..options() }, "budget")]
        {
            let err = resolve(bad, None).expect_err(word);
            assert!(err.to_string().contains(word), "{err}");
        }
        let deepmimic = resolve(TrainOptions { method: Method::Deepmimic, ..options() }, None).expect("deepmimic");
        assert_eq!((deepmimic.env.action, deepmimic.aps.rsi_fraction), (ActionMode::Targets, 1.0));
        assert_eq!(deepmimic.env.rewards, RewardConfig::deepmimic());
        assert_eq!(Method::of(deepmimic.env.action), Method::Deepmimic);
        let kept = resolve(options(), Some(&deepmimic)).expect("resumed without --method");
        assert_eq!((Method::of(kept.env.action), kept.env.rewards), (Method::Deepmimic, RewardConfig::deepmimic()));
        let amp = resolve(TrainOptions { method: Method::Amp, ..options() }, None).expect("amp");
        assert_eq!((amp.method(), amp.env.action, amp.env.rewards), (Method::Amp, ActionMode::Targets, RewardConfig::amp()));
        assert_eq!((amp.amp.clone(), amp.aps.rsi_fraction), (Some(AmpConfig::default()), 1.0));
        let kept = resolve(options(), Some(&amp)).expect("resumed without --method");
        assert_eq!(kept.method(), Method::Amp, "a resumed AMP run keeps its discriminator");
        let back: TrainConfig = serde_json::from_str(&serde_json::to_string(&amp).expect("json")).expect("read back");
        assert_eq!(back, amp);
        let mut bad = amp.clone();
        bad.amp = Some(AmpConfig { replay_size: 1, ..AmpConfig::default() });
        assert!(bad.validate().expect_err("replay").to_string().contains("replay_size"));
        bad.amp = Some(AmpConfig { learning_rate: f64::NAN, ..AmpConfig::default() });
        assert!(bad.validate().expect_err("nan").to_string().contains("learning_rate"));
        assert_eq!(resolve(options(), None).expect("ictrl").method(), Method::Ictrl);
        let weights = |pairs: &[(&str, f64)]| pairs.iter().map(|(k, w)| (k.to_string(), *w)).collect();
        let custom = resolve(TrainOptions { reward_weights: weights(&[("contact_penalty", 0.0), ("joint", 2.0)]), ..options() }, None)
            .expect("custom rewards");
        assert_eq!(custom.env.rewards.weight("contact"), Some(ictrl_sim::env::rewards::Weight::Penalty(0.0)));
        let joint = RewardConfig::default().weight("joint");
        let Some(ictrl_sim::env::rewards::Weight::Exp(j)) = joint else { panic!("joint is exponential: {joint:?}") };
        assert_eq!(custom.env.rewards.weight("joint"), Some(ictrl_sim::env::rewards::Weight::Exp(ictrl_sim::env::rewards::ExpTerm { weight: 2.0, ..j })));
        for (bad, word) in [(("contact", 0.0), "unknown reward term 'contact'"), (("joint", -1.0), "non-negative"), (("joint", f64::NAN), "finite")] {
            let err = resolve(TrainOptions { reward_weights: weights(&[bad]), ..options() }, None).expect_err("bad weight");
            assert!(err.to_string().contains(word), "{err}");
        }
        let plain = resolve(TrainOptions { privileged_critic: false, ..options() }, None).expect("plain critic");
        assert!(!plain.env.privileged_critic && resolve(options(), Some(&plain)).expect("resumed").env.privileged_critic == false);
        let read: TrainOptions = serde_json::from_str(r#"{"robot": "g1", "minutes": 5, "rsi": 0.5}"#).expect("json");
        assert_eq!((read.robot.as_str(), read.minutes, read.rsi, read.dr, read.seed), ("g1", Some(5.0), Some(0.5), true, 1));
        let err = serde_json::from_str::<TrainOptions>(r#"{"robot": "g1", "rsi_fraction": 0.5}"#).expect_err("unknown");
        assert!(err.to_string().contains("rsi_fraction"), "{err}");
    }

    /// A run records the physics it trains in; resumed, it keeps it, also when the robots' default has
    /// changed since (runs started before the dynamics setting existed recorded none: they are `rapier`).
    #[test]
    fn a_resumed_run_keeps_the_physics_it_recorded() {
        let mut saved = resolve(options(), None).expect("saved");
        assert_eq!(saved.env.solver, None, "a new run takes its robot's settings when it starts");
        let recorded: ictrl_robots::SolverSettings =
            serde_json::from_str(r#"{"solver_iterations": 1, "pgs_iterations": 4}"#).expect("settings");
        saved.env.solver = Some(recorded);
        let resumed = resolve(options(), Some(&saved)).expect("resumed");
        assert_eq!(resumed.env.solver.map(|s| s.dynamics), Some(ictrl_robots::Dynamics::Rapier));
        assert_ne!(ictrl_robots::RobotConfig::builtin("bruce").expect("bruce").solver(), recorded);
    }

    /// The networks' shape, initial σ and learning rate are options of a new run, kept by a resumed one and
    /// refused by name out of their ranges.
    #[test]
    fn network_and_learning_rate_options_shape_a_new_run_and_are_kept_on_resume() {
        let call = TrainOptions {
            hidden_layers: Some(3),
            hidden_size: Some(128),
            init_log_std: Some(-1.5),
            learning_rate: Some(1e-4),
            ..options()
        };
        let run = resolve(call.clone(), None).expect("new run");
        assert_eq!((run.network.hidden_layers, run.network.hidden_size, run.network.init_log_std), (3, 128, -1.5));
        assert_eq!(run.ppo.learning_rate, 1e-4);
        assert_eq!((run.actor_config(10, 4).hidden_layers, run.critic_config(12).hidden_size), (3, 128));
        let resumed = resolve(options(), Some(&run)).expect("resumed");
        assert_eq!((resumed.network.clone(), resumed.ppo.learning_rate), (run.network.clone(), 1e-4));
        let kept = options().kept_on_resume(&["cmu_07_01".to_string()], &resumed);
        assert!(kept.iter().any(|l| l.contains("network.hidden_layers: the run's 3 (this call: 8)")), "{kept:?}");
        assert!(kept.iter().any(|l| l.contains("ppo.learning_rate")), "{kept:?}");
        for (bad, word) in [
            (TrainOptions { hidden_layers: Some(0), ..options() }, "hidden_layers"),
            (TrainOptions { hidden_layers: Some(17), ..options() }, "hidden_layers"),
            (TrainOptions { hidden_size: Some(4096), ..options() }, "hidden_size"),
            (TrainOptions { init_log_std: Some(f64::NAN), ..options() }, "init_log_std"),
            (TrainOptions { init_log_std: Some(3.0), ..options() }, "init_log_std"),
            (TrainOptions { learning_rate: Some(0.0), ..options() }, "learning_rate"),
            (TrainOptions { learning_rate: Some(0.5), ..options() }, "learning_rate"),
            (TrainOptions { learning_rate: Some(f64::INFINITY), ..options() }, "learning_rate"),
        ] {
            let err = resolve(bad, None).expect_err("out of range");
            assert!(err.to_string().contains(word), "{word}: {err}");
        }
    }

    /// A new run of any front end starts from the recipe, not from `TrainConfig::new`; each of its choices
    /// yields to the call's option; a run resumed from a file trained otherwise keeps its own.
    #[test]
    fn a_new_run_starts_from_the_recipe_and_an_older_run_keeps_its_own() {
        let paper = TrainConfig::new("bruce");
        let contact = |c: &TrainConfig| serde_json::to_value(c.env.rewards).expect("json")["contact_penalty"].as_f64();
        let run = resolve(options(), None).expect("new run");
        assert_eq!((run.ppo.desired_kl, run.network.init_log_std), (Some(recipe::DESIRED_KL), recipe::INIT_LOG_STD));
        assert_eq!(contact(&run), Some(recipe::CONTACT_PENALTY));
        assert_eq!((run.aps.redraw_on_failure, run.aps.recompute_all), (recipe::APS_REDRAW, recipe::APS_REDRAW));
        assert_eq!(run.ppo.update_epochs, recipe::UPDATE_EPOCHS);
        assert!(!paper.aps.redraw_on_failure && !paper.aps.recompute_all, "Algorithm 1");
        assert_eq!((paper.ppo.desired_kl, paper.network.init_log_std, contact(&paper)), (None, -2.0, Some(1.0)));
        assert_eq!(paper.ppo.update_epochs, 4);
        assert_eq!((run.ppo.env_group, paper.ppo.env_group), (recipe::ENV_GROUP, 0));
        // Everything else is TrainConfig::new's.
        let mut same = run.clone();
        same.ppo.desired_kl = paper.ppo.desired_kl;
        same.ppo.update_epochs = paper.ppo.update_epochs;
        same.ppo.env_group = paper.ppo.env_group;
        same.network.init_log_std = paper.network.init_log_std;
        same.env.rewards = paper.env.rewards.clone();
        same.aps = paper.aps.clone();
        same.motions = paper.motions.clone();
        same.budget = paper.budget.clone();
        assert_eq!(serde_json::to_value(&same).expect("json"), serde_json::to_value(&paper).expect("json"));

        let mut weights = BTreeMap::new();
        weights.insert("contact_penalty".to_string(), 1.0);
        let literal = TrainOptions {
            desired_kl: Some(0.0),
            init_log_std: Some(-2.0),
            reward_weights: weights,
            aps_redraw: Some(false),
            update_epochs: Some(4),
            ..options()
        };
        let literal = resolve(literal, None).expect("the paper's");
        assert_eq!((literal.ppo.desired_kl, literal.network.init_log_std, contact(&literal)), (None, -2.0, Some(1.0)));
        assert_eq!(literal.ppo.update_epochs, 4);
        assert!(!literal.aps.redraw_on_failure);
        let resumed = resolve(options(), Some(&literal)).expect("resumed");
        assert_eq!((resumed.ppo.desired_kl, resumed.network.init_log_std, contact(&resumed)), (None, -2.0, Some(1.0)));
        assert!(!resumed.aps.redraw_on_failure, "a resumed Algorithm-1 run keeps its rule");

        let dm = resolve(TrainOptions { method: Method::Deepmimic, ..options() }, None).expect("deepmimic");
        assert_eq!((dm.ppo.desired_kl, dm.network.init_log_std), (Some(recipe::DESIRED_KL), recipe::INIT_LOG_STD));
        assert_eq!(dm.env.rewards, RewardConfig::deepmimic());
    }
}
