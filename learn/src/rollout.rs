//! The training environments: a [`VecEnv`] plus what PPO and the scheduler need around it: the current
//! observations, each environment's motion and episode bookkeeping, and auto-reset.
//!
//! Auto-reset: when an episode ends, the [`Aps`] decides the next clip (a failure retries the same clip;
//! reaching the end of a clip lengthens it or, for a whole motion, resamples the motion) and the environment
//! is reset with a fresh seed `derive_seed(run_seed, EPISODES, k)` for the run's `k`-th episode, so seeds
//! are deterministic from the run seed. Resets run in parallel like steps.

use std::ops::Range;
use std::sync::Arc;

use ictrl_sim::env::{DoneReason, EnvConfig, ImitationEnv, RewardTerms, Track, VecEnv};
use ictrl_sim::physics::RobotTemplate;
use rayon::prelude::*;

use crate::aps::{Aps, ClipEnd};
use crate::error::{LearnError, Result};
use crate::rng::{derive_seed, stream};

/// One environment's current episode.
#[derive(Debug, Clone, Copy)]
struct Slot {
    motion: usize,
    start_frame: usize,
    /// The episode started at a random frame, not at the APS clip start.
    random_start: bool,
    episode_return: f64,
    episode_length: usize,
}

/// A finished training episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    pub motion: usize,
    pub start_frame: usize,
    /// Undiscounted sum of raw rewards.
    pub episode_return: f64,
    pub episode_length: usize,
    pub end: DoneReason,
    /// The robot never fell (DESIGN.md §9 living).
    pub lived: bool,
    /// Lived and the root stayed within the success radius (DESIGN.md §9 success).
    pub success: bool,
}

/// What one vectorised step of a group of environments returns, one entry per environment of the group.
#[derive(Debug, Clone, Default)]
pub struct StepBatch {
    /// Raw rewards, one per environment.
    pub rewards: Vec<f64>,
    /// The step ended the environment's episode.
    pub ended: Vec<bool>,
    /// For episodes that reached the end of their clip (a time limit): the final critic observation, for
    /// bootstrapping. `None` for running episodes and failures.
    pub final_critic_obs: Vec<Option<Vec<f32>>>,
    pub finished: Vec<EpisodeRecord>,
    /// Sum of the reward terms over the environments.
    pub terms: RewardTerms,
    /// With AMP features on ([`TrainEnvs::enable_amp_features`]): each environment's transition as AMP's
    /// discriminator sees it, `[group, 2 × features]` row-major, the state before the step then the state
    /// after it (the state the episode ended in, for an episode that ended).
    pub amp_transitions: Option<Vec<f32>>,
}

/// What PPO collects rollouts from: vectorised environments that reset themselves. [`TrainEnvs`] is the
/// real one; tests drive PPO with toy problems through the same interface.
pub trait RolloutEnv {
    fn num_envs(&self) -> usize;
    fn actor_dim(&self) -> usize;
    fn critic_dim(&self) -> usize;
    /// Action length per environment.
    fn dof(&self) -> usize;
    /// Current actor observations, `[num_envs, actor_dim]` row-major (raw, not normalised).
    fn actor_obs(&self) -> &[f32];
    /// Current critic observations, `[num_envs, critic_dim]`.
    fn critic_obs(&self) -> &[f32];
    /// Steps the environments `group` (a range of `0..num_envs`) with their rows of `actions` (`[group, dof]`)
    /// and resets the finished ones; the others wait. A rollout steps every environment once per step, all at
    /// once or group after group ([`crate::PpoConfig::env_group`]).
    fn step(&mut self, group: Range<usize>, actions: &[f32]) -> Result<StepBatch>;
}

/// The vectorised training environments with auto-reset.
pub struct TrainEnvs {
    envs: VecEnv,
    tracks: Vec<Arc<Track>>,
    aps: Aps,
    slots: Vec<Slot>,
    actor_obs: Vec<f32>,
    critic_obs: Vec<f32>,
    actor_dim: usize,
    critic_dim: usize,
    dof: usize,
    run_seed: u64,
    episodes_started: u64,
    /// With AMP features on: every environment's current state features, `[num_envs, amp_dim]`.
    amp_current: Option<Vec<f32>>,
    amp_dim: usize,
}

impl TrainEnvs {
    /// Builds `num_envs` environments and starts an episode in each: on `env_motions[e]` when given (resume),
    /// else on a motion sampled by the scheduler. `episodes_started` continues the episode-seed counter.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        template: Arc<RobotTemplate>,
        config: &EnvConfig,
        tracks: Vec<Arc<Track>>,
        mut aps: Aps,
        num_envs: usize,
        run_seed: u64,
        episodes_started: u64,
        env_motions: Option<&[usize]>,
    ) -> Result<Self> {
        if num_envs == 0 {
            return Err(LearnError::Invalid("num_envs must be at least 1".into()));
        }
        if tracks.len() != aps.len() {
            return Err(LearnError::Invalid("scheduler and track list differ in length".into()));
        }
        let envs = (0..num_envs)
            .map(|_| ImitationEnv::new(template.clone(), config.clone()))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let actor_dim = envs[0].actor_layout().size();
        let critic_dim = envs[0].critic_layout().size();
        let dof = template.robot.dof();
        let motions: Vec<usize> = match env_motions {
            Some(m) if m.len() == num_envs && m.iter().all(|&i| i < tracks.len()) => m.to_vec(),
            Some(_) => return Err(LearnError::Invalid("saved environment motions do not fit the run".into())),
            None => (0..num_envs).map(|_| aps.sample()).collect(),
        };
        let slots = motions
            .iter()
            .map(|&m| Slot { motion: m, start_frame: 0, random_start: false, episode_return: 0.0, episode_length: 0 })
            .collect();
        let mut me = Self {
            envs: VecEnv::new(envs),
            tracks,
            aps,
            slots,
            actor_obs: vec![0.0; num_envs * actor_dim],
            critic_obs: vec![0.0; num_envs * critic_dim],
            actor_dim,
            critic_dim,
            dof,
            run_seed,
            episodes_started,
            amp_current: None,
            amp_dim: 0,
        };
        let all: Vec<usize> = (0..num_envs).collect();
        me.reset_envs(&all)?;
        Ok(me)
    }

    /// Makes every step report its transitions as AMP's discriminator sees them
    /// ([`StepBatch::amp_transitions`]). Returns the length of one state's features.
    pub fn enable_amp_features(&mut self) -> usize {
        let current = self.current_amp_features();
        self.amp_dim = current.len() / self.num_envs();
        self.amp_current = Some(current);
        self.amp_dim
    }

    fn current_amp_features(&self) -> Vec<f32> {
        self.group_amp_features(0..self.num_envs())
    }

    fn group_amp_features(&self, group: Range<usize>) -> Vec<f32> {
        // Every environment has been reset by `new`, so each has a state.
        self.envs.envs[group].iter().flat_map(|env| env.amp_features().unwrap_or_default()).collect()
    }

    pub fn aps(&self) -> &Aps {
        &self.aps
    }

    /// Episodes started so far in the run (the index of the next episode seed).
    pub fn episodes_started(&self) -> u64 {
        self.episodes_started
    }

    /// The motion each environment is working on.
    pub fn env_motions(&self) -> Vec<usize> {
        self.slots.iter().map(|s| s.motion).collect()
    }

    fn step_and_reset(&mut self, group: Range<usize>, actions: &[f32]) -> Result<StepBatch> {
        if group.is_empty() || group.end > self.num_envs() {
            return Err(LearnError::Invalid(format!("environments {group:?} of {}", self.num_envs())));
        }
        let n = group.len();
        if actions.len() != n * self.dof {
            return Err(LearnError::Invalid(format!(
                "{} actions for {n} environments of {} joints",
                actions.len(),
                self.dof
            )));
        }
        let outputs = self.envs.step_group(group.clone(), actions);
        let mut batch = StepBatch {
            rewards: vec![0.0; n],
            ended: vec![false; n],
            final_critic_obs: vec![None; n],
            ..Default::default()
        };
        let mut to_reset = Vec::new();
        for (i, out) in outputs.into_iter().enumerate() {
            let out = out?;
            let e = group.start + i;
            let slot = &mut self.slots[e];
            slot.episode_return += out.reward;
            slot.episode_length += 1;
            batch.rewards[i] = out.reward;
            batch.terms.add(&out.terms);
            self.actor_obs[e * self.actor_dim..(e + 1) * self.actor_dim].copy_from_slice(&out.actor_obs);
            self.critic_obs[e * self.critic_dim..(e + 1) * self.critic_dim].copy_from_slice(&out.critic_obs);
            let Some(end) = out.done else { continue };
            let report = self.envs.envs[e].report();
            batch.ended[i] = true;
            batch.finished.push(EpisodeRecord {
                motion: slot.motion,
                start_frame: slot.start_frame,
                episode_return: slot.episode_return,
                episode_length: slot.episode_length,
                end,
                lived: !report.fell,
                success: report.success,
            });
            if end.is_failure() {
                // Algorithm 1: nothing changes on failure; the same clip is tried again (unless redrawn).
                slot.motion = self.aps.after_failure(slot.motion);
            } else {
                batch.final_critic_obs[i] = Some(out.critic_obs);
                if slot.random_start {
                    // Not an APS clip: the scheduler is not told.
                } else if let ClipEnd::Completed { next } = self.aps.on_clip_end(slot.motion, slot.start_frame) {
                    slot.motion = next;
                }
            }
            to_reset.push(e);
        }
        if let Some(mut current) = self.amp_current.take() {
            let (d, next) = (self.amp_dim, self.group_amp_features(group.clone()));
            let mut transitions = Vec::with_capacity(2 * next.len());
            for (i, e) in group.clone().enumerate() {
                transitions.extend_from_slice(&current[e * d..(e + 1) * d]);
                transitions.extend_from_slice(&next[i * d..(i + 1) * d]);
            }
            batch.amp_transitions = Some(transitions);
            self.reset_envs(&to_reset)?;
            current[group.start * d..group.end * d].copy_from_slice(&next);
            for &e in &to_reset {
                let fresh = self.envs.envs[e].amp_features().unwrap_or_default();
                current[e * d..(e + 1) * d].copy_from_slice(&fresh);
            }
            self.amp_current = Some(current);
            return Ok(batch);
        }
        self.reset_envs(&to_reset)?;
        Ok(batch)
    }

    /// Starts a new episode in each of `which` (sorted env indices) at its motion's current clip start. Only
    /// the environments from the first to the last of `which` are visited, so a group's resets stay with the
    /// group's worlds.
    fn reset_envs(&mut self, which: &[usize]) -> Result<()> {
        let (Some(&first), Some(&last)) = (which.first(), which.last()) else { return Ok(()) };
        let mut plan: Vec<Option<(Arc<Track>, usize, u64)>> = vec![None; last + 1 - first];
        for &e in which {
            let slot = &mut self.slots[e];
            (slot.start_frame, slot.random_start) = self.aps.episode_start(slot.motion);
            slot.episode_return = 0.0;
            slot.episode_length = 0;
            let seed = derive_seed(self.run_seed, stream::EPISODES, self.episodes_started);
            self.episodes_started += 1;
            plan[e - first] = Some((self.tracks[slot.motion].clone(), slot.start_frame, seed));
        }
        let results: Vec<_> = self.envs.envs[first..=last]
            .par_iter_mut()
            .zip(plan.into_par_iter())
            .map(|(env, p)| p.map(|(track, start, seed)| env.reset(track, start, seed)))
            .collect();
        for (e, r) in (first..).zip(results) {
            if let Some(r) = r {
                let obs = r?;
                self.actor_obs[e * self.actor_dim..(e + 1) * self.actor_dim].copy_from_slice(&obs.actor_obs);
                self.critic_obs[e * self.critic_dim..(e + 1) * self.critic_dim].copy_from_slice(&obs.critic_obs);
            }
        }
        Ok(())
    }
}

impl RolloutEnv for TrainEnvs {
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    fn actor_dim(&self) -> usize {
        self.actor_dim
    }

    fn critic_dim(&self) -> usize {
        self.critic_dim
    }

    fn dof(&self) -> usize {
        self.dof
    }

    fn actor_obs(&self) -> &[f32] {
        &self.actor_obs
    }

    fn critic_obs(&self) -> &[f32] {
        &self.critic_obs
    }

    fn step(&mut self, group: Range<usize>, actions: &[f32]) -> Result<StepBatch> {
        self.step_and_reset(group, actions)
    }
}
