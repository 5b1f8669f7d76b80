//! A trained policy loaded from its inference export, as an [`ictrl_sim::env::Policy`]: deterministic
//! (the Gaussian mean), actor observation normalised with the saved statistics, inference through the
//! fused MLP ([`crate::fused`], the code training uses) on weights read from the burn record.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::prelude::*;
use ictrl_robots::SolverSettings;
use ictrl_sim::env::{ActionMode, Delta, ObsLayout, ObsVersion, Policy, RewardConfig};

use crate::checkpoint::{
    self, ACTOR_FILE, CHECKPOINT_FORMAT, CONFIG_FILE, LATEST_FILE, NORMALIZER_FILE, POLICY_DIR, PolicyConfig,
};
use crate::error::{LearnError, Result};
use crate::fused::{Net, net_from_burn};
use crate::normalizer::ObsNormalizer;

/// A policy read from a checkpoint.
#[derive(Debug, Clone)]
pub struct CheckpointPolicy {
    name: String,
    dir: PathBuf,
    config: PolicyConfig,
    /// The actor's mean network.
    actor: Net,
    normalizer: ObsNormalizer,
}

impl CheckpointPolicy {
    /// Loads a policy from any of: a run directory (follows `latest.json`), a checkpoint directory
    /// (`ckpt-…/`, reads its `policy/`), or a `policy/` directory itself.
    pub fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let given = dir.as_ref();
        let policy_dir = resolve_policy_dir(given)?;
        let config: PolicyConfig = checkpoint::read_json(&policy_dir.join(CONFIG_FILE))?;
        let mismatch = |detail: String| LearnError::Mismatch { path: policy_dir.clone(), detail };
        if config.format != CHECKPOINT_FORMAT {
            return Err(mismatch(format!("policy format {} (this build reads {CHECKPOINT_FORMAT})", config.format)));
        }
        if config.joints.len() != config.actor.action_dim {
            return Err(LearnError::CorruptCheckpoint {
                path: policy_dir.join(CONFIG_FILE),
                detail: format!("{} joints but {} actions", config.joints.len(), config.actor.action_dim),
            });
        }
        let normalizer: ObsNormalizer = checkpoint::read_json(&policy_dir.join(NORMALIZER_FILE))?;
        if normalizer.dim() != config.actor.obs_dim {
            return Err(LearnError::CorruptCheckpoint {
                path: policy_dir.join(NORMALIZER_FILE),
                detail: format!("normaliser of size {} for observations of {}", normalizer.dim(), config.actor.obs_dim),
            });
        }
        normalizer
            .check()
            .map_err(|detail| LearnError::CorruptCheckpoint { path: policy_dir.join(NORMALIZER_FILE), detail })?;
        let device = Device::flex();
        let actor_path = policy_dir.join(ACTOR_FILE);
        let record = checkpoint::load_record(&actor_path)?;
        let a = &config.actor;
        if a.hidden_size == 0
            || a.hidden_size > 8192
            || a.hidden_layers > 64
            || a.obs_dim > 100_000
            || a.action_dim > 1000
        {
            return Err(LearnError::CorruptCheckpoint {
                path: policy_dir.join(CONFIG_FILE),
                detail: format!("implausible actor network {} × {}", a.hidden_layers, a.hidden_size),
            });
        }
        let actor =
            a.init_for_record(&device).try_load_record(record).map_err(|e| LearnError::corrupt(&actor_path, e))?.valid();
        let name = checkpoint_id(given);
        let actor = net_from_burn(&actor.mlp).map_err(|e| LearnError::corrupt(&actor_path, e))?;
        let policy = Self { name, dir: policy_dir, config, actor, normalizer };
        // Weights that are finite can still overflow (a damaged exponent): such a network is not a policy.
        if !policy.act_batch(&vec![0.0; policy.obs_dim()])?.iter().all(|u| u.is_finite()) {
            return Err(LearnError::corrupt(&actor_path, "its actions are not finite numbers (damaged weights?)"));
        }
        Ok(policy)
    }

    /// The policy's id: the run (or checkpoint) directory name.
    pub fn id(&self) -> &str {
        &self.name
    }

    /// The `policy/` directory it was read from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    pub fn robot(&self) -> &str {
        &self.config.robot
    }

    /// Actions per step (the robot's actuated joints).
    pub fn dof(&self) -> usize {
        self.config.actor.action_dim
    }

    /// Expected actor observation length.
    pub fn obs_dim(&self) -> usize {
        self.config.actor.obs_dim
    }

    /// Checks that the policy drives `robot` with `dof` joints (the layout of this build's observations).
    pub fn check_robot(&self, robot: &str, dof: usize) -> Result<()> {
        let mismatch = |detail: String| LearnError::Mismatch { path: self.dir.clone(), detail };
        if self.config.robot != robot {
            return Err(mismatch(format!("the policy was trained for {}, not {robot}", self.config.robot)));
        }
        let obs = ObsLayout::actor(self.config.observation, dof).size();
        if self.dof() != dof || self.obs_dim() != obs {
            return Err(mismatch(format!(
                "the policy expects {} joints and {}-value observations, {robot} has {dof} and {obs}",
                self.dof(),
                self.obs_dim()
            )));
        }
        Ok(())
    }

    /// Mean actions for a batch of raw actor observations (`[n, obs_dim]` row-major) → `[n, dof]`. One
    /// observation goes through matrix-vector products, batches through matrix products (equal up to float
    /// summation order).
    pub fn act_batch(&self, actor_obs: &[f32]) -> Result<Vec<f32>> {
        let d = self.obs_dim();
        if !actor_obs.len().is_multiple_of(d) || actor_obs.is_empty() {
            return Err(LearnError::Invalid(format!("observations of {} values are not rows of {d}", actor_obs.len())));
        }
        let n = actor_obs.len() / d;
        let obs = self.normalizer.normalize(actor_obs);
        Ok(self.actor.forward(&obs, n))
    }
}

impl Policy for CheckpointPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    /// The Gaussian mean. An observation of the wrong length (a bug of the caller) gets `u = 0`, the
    /// reference tracked by PD; [`CheckpointPolicy::check_robot`] rules that out beforehand.
    fn act(&mut self, actor_obs: &[f32]) -> Vec<f32> {
        if actor_obs.len() != self.obs_dim() {
            return vec![0.0; self.dof()];
        }
        self.act_batch(actor_obs).unwrap_or_else(|_| vec![0.0; self.dof()])
    }

    fn solver(&self) -> Option<SolverSettings> {
        self.config.solver
    }

    fn delta(&self) -> Option<Delta> {
        Some(self.config.delta)
    }

    fn observation(&self) -> Option<ObsVersion> {
        Some(self.config.observation)
    }

    fn action(&self) -> Option<ActionMode> {
        Some(self.config.action)
    }

    fn rewards(&self) -> Option<RewardConfig> {
        self.config.rewards
    }
}

/// Finds the `policy/` directory for a run, checkpoint or policy path.
pub fn resolve_policy_dir(path: &Path) -> Result<PathBuf> {
    if !path.exists() {
        return Err(LearnError::MissingCheckpoint { path: path.to_path_buf(), detail: "no such directory".into() });
    }
    if !path.is_dir() {
        return Err(LearnError::MissingCheckpoint { path: path.to_path_buf(), detail: "not a directory".into() });
    }
    if path.join(LATEST_FILE).is_file() {
        let Some(ckpt) = checkpoint::latest_dir(path)? else {
            return Err(LearnError::MissingCheckpoint { path: path.to_path_buf(), detail: "no checkpoint".into() });
        };
        return Ok(ckpt.join(POLICY_DIR));
    }
    if path.join(POLICY_DIR).join(CONFIG_FILE).is_file() {
        return Ok(path.join(POLICY_DIR));
    }
    if path.join(ACTOR_FILE).is_file() || path.join(NORMALIZER_FILE).is_file() {
        return Ok(path.to_path_buf());
    }
    Err(LearnError::MissingCheckpoint {
        path: path.to_path_buf(),
        detail: format!(
            "not a run, checkpoint or policy directory (no {LATEST_FILE}, {POLICY_DIR}/{CONFIG_FILE} or {ACTOR_FILE})"
        ),
    })
}

/// A readable id for a policy path: the run directory's name (`runs/g1-walk` → `g1-walk`).
fn checkpoint_id(path: &Path) -> String {
    let mut p = path.to_path_buf();
    if p.file_name().is_some_and(|n| n == POLICY_DIR) {
        p.pop();
    }
    if p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("ckpt-"))
        && let Some(parent) = p.parent()
        && parent.join(LATEST_FILE).is_file()
    {
        p = parent.to_path_buf();
    }
    p.file_name().map_or_else(|| "checkpoint".to_string(), |n| n.to_string_lossy().to_string())
}
