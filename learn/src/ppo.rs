//! Proximal Policy Optimization (Schulman et al. 2017), in the order of CleanRL's
//! `ppo_continuous_action.py`: (1) rollout over the vectorised environments, (2) GAE, (3) clipped losses
//! over `update_epochs × num_minibatches`, (4) statistics for the log. Implementation details follow
//! "The 37 implementation details of PPO" (Huang et al. 2022); the numbers in comments refer to it.
//!
//! The networks are the fused CPU implementation of [`crate::fused`]: rollout inference is one batched
//! actor and critic forward per step for all environments; each minibatch's losses are differentiated by
//! hand here (the Gaussian log-density, the clipped surrogate, the clipped value loss and the entropy
//! bonus), the actor's and the critic's backward passes run on the two cores at once, then one global-norm
//! clip and one Adam step update both. Actions are sampled on the CPU from the Gaussian with a resumable
//! ChaCha8 stream.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use ictrl_sim::env::RewardTerms;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::amp::{Amp, AmpStats};
use crate::buffer::{Minibatch, RolloutBuffer};
use crate::config::PpoConfig;
use crate::error::{LearnError, Result};
use crate::fused::{FusedAgent, PolicyNet, ValueNet};
use crate::networks::{ActorConfig, CriticConfig, HALF_LN_2PI};
use crate::normalizer::{ObsNormalizer, RewardScaler};
use crate::rng::{RngState, derive_seed, stream};
use crate::rollout::{EpisodeRecord, RolloutEnv};

/// The learner: agent (with its Adam state), normalisers, random streams and the rollout buffer.
pub struct Ppo {
    pub config: PpoConfig,
    pub actor_config: ActorConfig,
    pub critic_config: CriticConfig,
    pub agent: FusedAgent,
    pub actor_norm: ObsNormalizer,
    pub critic_norm: ObsNormalizer,
    /// Used when `config.norm_reward`.
    pub reward_scaler: RewardScaler,
    /// Draws the exploration noise of the rollouts.
    pub action_rng: ChaCha8Rng,
    /// Shuffles the minibatches.
    pub minibatch_rng: ChaCha8Rng,
    /// The AMP baseline's discriminator: its style reward joins every step's reward, and it trains after
    /// every update ([`crate::amp`]).
    pub amp: Option<Amp>,
    buffer: RolloutBuffer,
}

/// Everything a learner keeps besides its weights and optimizer moments: the observation normalisers, the
/// reward scaler and the random streams. A checkpoint saves it as one value and a resume restores it as one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    pub actor_norm: ObsNormalizer,
    pub critic_norm: ObsNormalizer,
    pub reward_scaler: RewardScaler,
    pub action_rng: RngState,
    pub minibatch_rng: RngState,
}

/// Losses and diagnostics of one update (means over the minibatches taken).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub old_approx_kl: f64,
    pub approx_kl: f64,
    pub clipfrac: f64,
    pub explained_variance: f64,
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    pub epochs: usize,
    pub minibatches: usize,
    /// The discriminator's update and the style rewards of the rollout, in an AMP run.
    pub amp: Option<AmpStats>,
}

/// What one iteration did.
#[derive(Debug, Clone, Default)]
pub struct IterationStats {
    /// Environment steps collected (`num_envs × num_steps`).
    pub env_steps: usize,
    pub finished: Vec<EpisodeRecord>,
    /// Mean raw reward per environment step (in an AMP run, with the weighted style reward).
    pub reward_mean: f64,
    /// Mean of every reward term per environment step.
    pub reward_terms: RewardTerms,
    pub update: UpdateStats,
    pub rollout_s: f64,
    /// Part of `rollout_s` spent stepping and resetting the environments.
    pub env_s: f64,
    /// Part of `rollout_s` spent in network inference (actor and critic forwards).
    pub inference_s: f64,
    pub learner_s: f64,
    /// The update stopped early because of the cancel flag.
    pub cancelled: bool,
}

/// Runs `work` on a thread of rayon's pool (at once when called from one). A rollout and an update make
/// thousands of parallel calls (inference, environment steps, the learner's kernels); made from a thread
/// outside the pool, each would hand its work to the pool and sleep until it is done, a thread switch per
/// call, and the worlds and weights would be touched from two cores.
fn on_pool<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| work())
}

impl Ppo {
    /// The learner's state besides its weights (see [`LearnerState`]).
    pub fn state(&self) -> LearnerState {
        LearnerState {
            actor_norm: self.actor_norm.clone(),
            critic_norm: self.critic_norm.clone(),
            reward_scaler: self.reward_scaler.clone(),
            action_rng: RngState::capture(&self.action_rng),
            minibatch_rng: RngState::capture(&self.minibatch_rng),
        }
    }

    /// Puts a saved state back; `Err` names what does not fit this learner (sizes, values) and changes nothing.
    pub fn restore(&mut self, state: &LearnerState) -> std::result::Result<(), String> {
        if state.actor_norm.dim() != self.actor_config.obs_dim || state.critic_norm.dim() != self.critic_config.obs_dim
        {
            return Err("normaliser sizes differ from the observation sizes".into());
        }
        state.actor_norm.check().map_err(|e| format!("actor_norm: {e}"))?;
        state.critic_norm.check().map_err(|e| format!("critic_norm: {e}"))?;
        state.reward_scaler.check(self.config.num_envs).map_err(|e| format!("reward_scaler: {e}"))?;
        let action_rng = state.action_rng.restore()?;
        let minibatch_rng = state.minibatch_rng.restore()?;
        self.actor_norm = state.actor_norm.clone();
        self.critic_norm = state.critic_norm.clone();
        self.reward_scaler = state.reward_scaler.clone();
        self.action_rng = action_rng;
        self.minibatch_rng = minibatch_rng;
        Ok(())
    }

    /// A fresh learner for environments of the given sizes.
    pub fn new(config: PpoConfig, actor: &ActorConfig, critic: &CriticConfig, seed: u64) -> Result<Self> {
        Self::with_agent(config, actor, critic, seed, FusedAgent::new(actor, critic)?)
    }

    /// A learner around given weights (a checkpoint's), with fresh statistics and random streams.
    pub fn with_agent(
        config: PpoConfig,
        actor: &ActorConfig,
        critic: &CriticConfig,
        seed: u64,
        agent: FusedAgent,
    ) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            agent,
            actor_norm: ObsNormalizer::new(actor.obs_dim, config.obs_clip),
            critic_norm: ObsNormalizer::new(critic.obs_dim, config.obs_clip),
            reward_scaler: RewardScaler::new(config.num_envs, config.gamma, config.reward_clip),
            action_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, stream::ACTIONS, 0)),
            minibatch_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, stream::MINIBATCHES, 0)),
            amp: None,
            buffer: RolloutBuffer::new(
                config.num_steps,
                config.num_envs,
                actor.obs_dim,
                critic.obs_dim,
                actor.action_dim,
            ),
            config,
            actor_config: actor.clone(),
            critic_config: critic.clone(),
        })
    }

    /// One PPO iteration: collect a rollout, compute GAE, update. Returns `None` when `cancel` was raised
    /// during the rollout (nothing is learned from a partial rollout); a cancel during the update ends it
    /// early, like the KL early stop.
    pub fn iterate<E: RolloutEnv + Send>(
        &mut self,
        envs: &mut E,
        learning_rate: f64,
        cancel: &AtomicBool,
    ) -> Result<Option<IterationStats>> {
        on_pool(|| self.iterate_on_pool(envs, learning_rate, cancel))
    }

    fn iterate_on_pool<E: RolloutEnv + Send>(
        &mut self,
        envs: &mut E,
        learning_rate: f64,
        cancel: &AtomicBool,
    ) -> Result<Option<IterationStats>> {
        let Some(mut stats) = self.collect(envs, cancel)? else { return Ok(None) };
        let t1 = Instant::now();
        let (update, cancelled) = self.update(learning_rate, cancel)?;
        stats.update = update;
        stats.cancelled = cancelled;
        stats.learner_s = t1.elapsed().as_secs_f64();
        Ok(Some(stats))
    }

    /// (1) Rollout and (2) GAE into the buffer, without learning from it (what [`Self::iterate`] does
    /// first; alone, it measures the environments and inference of a training iteration).
    pub fn collect<E: RolloutEnv + Send>(&mut self, envs: &mut E, cancel: &AtomicBool) -> Result<Option<IterationStats>> {
        if envs.num_envs() != self.config.num_envs {
            return Err(LearnError::Invalid("environment count differs from the PPO config".into()));
        }
        let t0 = Instant::now();
        let Some(mut stats) = on_pool(|| self.collect_rollout(envs, cancel))? else { return Ok(None) };
        stats.rollout_s = t0.elapsed().as_secs_f64();
        Ok(Some(stats))
    }

    fn collect_rollout<E: RolloutEnv>(&mut self, envs: &mut E, cancel: &AtomicBool) -> Result<Option<IterationStats>> {
        let (n, steps) = (self.config.num_envs, self.config.num_steps);
        let (dof, actor_dim, critic_dim) = (envs.dof(), envs.actor_dim(), envs.critic_dim());
        let log_std = self.agent.actor.log_std.value.clone();
        let std: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
        // log N(u | μ, σ) = −½ε² − Σ log σ − A·½ ln 2π with u = μ + σ ε
        let logp_const = -log_std.iter().sum::<f32>() - dof as f32 * HALF_LN_2PI;
        let mut stats = IterationStats::default();
        let mut reward_sum = 0.0;
        let mut terms = RewardTerms::default();
        // Group after group of environments, each through every step of the rollout (all at once by default).
        let size = self.config.group_size();
        for group in (0..n).step_by(size.max(1)).map(|first| first..(first + size).min(n)) {
            let g = group.len();
            for t in 0..steps {
                if cancel.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                // Observation normalisation (detail: running mean/std, updated with every observation).
                let raw_actor = &envs.actor_obs()[group.start * actor_dim..group.end * actor_dim];
                let raw_critic = &envs.critic_obs()[group.start * critic_dim..group.end * critic_dim];
                self.actor_norm.update(raw_actor);
                self.critic_norm.update(raw_critic);
                let actor_obs = self.actor_norm.normalize(raw_actor);
                let critic_obs = self.critic_norm.normalize(raw_critic);
                let ti = Instant::now();
                let FusedAgent { actor, critic, .. } = &mut self.agent;
                let (mean, values) =
                    rayon::join(|| actor.mean(&actor_obs, g).to_vec(), || critic.value(&critic_obs, g).to_vec());
                stats.inference_s += ti.elapsed().as_secs_f64();

                let mut actions = vec![0.0f32; g * dof];
                let mut logprobs = vec![logp_const; g];
                for e in 0..g {
                    for j in 0..dof {
                        let eps: f32 = StandardNormal.sample(&mut self.action_rng);
                        actions[e * dof + j] = mean[e * dof + j] + std[j] * eps;
                        logprobs[e] -= 0.5 * eps * eps;
                    }
                }

                let te = Instant::now();
                let mut batch = envs.step(group.clone(), &actions)?;
                stats.env_s += te.elapsed().as_secs_f64();
                if let Some(amp) = &mut self.amp {
                    let transitions = batch.amp_transitions.as_deref().ok_or_else(|| {
                        LearnError::Invalid("AMP training needs environments that report their transitions".into())
                    })?;
                    let ti = Instant::now();
                    let style = amp.reward(transitions)?;
                    stats.inference_s += ti.elapsed().as_secs_f64();
                    let w = amp.config.style_weight;
                    batch.rewards.iter_mut().zip(style).for_each(|(r, s)| *r += w * s);
                }
                reward_sum += batch.rewards.iter().sum::<f64>();
                terms.add(&batch.terms);
                let mut rewards: Vec<f64> = if self.config.norm_reward {
                    self.reward_scaler.scale_group(group.start, &batch.rewards, &batch.ended)
                } else {
                    batch.rewards.clone()
                };
                // Time-limit bootstrap: the clip ended, not the robot; add γ·V(final observation).
                let finals: Vec<usize> = (0..g).filter(|&e| batch.final_critic_obs[e].is_some()).collect();
                if !finals.is_empty() {
                    let mut rows = Vec::with_capacity(finals.len() * critic_dim);
                    for obs in batch.final_critic_obs.iter().flatten() {
                        rows.extend(self.critic_norm.normalize(obs));
                    }
                    let ti = Instant::now();
                    let v = self.agent.critic.value(&rows, finals.len());
                    for (&e, &v) in finals.iter().zip(v) {
                        rewards[e] += self.config.gamma * f64::from(v);
                    }
                    stats.inference_s += ti.elapsed().as_secs_f64();
                }
                let rewards: Vec<f32> = rewards.iter().map(|&r| r as f32).collect();
                self.buffer.store(
                    t,
                    group.start,
                    &actor_obs,
                    &critic_obs,
                    &actions,
                    &logprobs,
                    &values,
                    &rewards,
                    &batch.ended,
                );
                stats.finished.extend(batch.finished);
            }
        }
        let critic_obs = self.critic_norm.normalize(envs.critic_obs());
        let next_values = self.agent.critic.value(&critic_obs, n).to_vec();
        self.buffer.compute_gae(&next_values, self.config.gamma, self.config.gae_lambda);

        let count = (n * steps) as f64;
        stats.env_steps = n * steps;
        stats.reward_mean = reward_sum / count;
        stats.reward_terms = terms.scaled(1.0 / count);
        Ok(Some(stats))
    }

    /// (3) The clipped-surrogate update over shuffled minibatches. Returns the stats and whether `cancel`
    /// cut it short.
    fn update(&mut self, learning_rate: f64, cancel: &AtomicBool) -> Result<(UpdateStats, bool)> {
        let cfg = self.config.clone();
        let batch = self.buffer.len();
        let mb_size = cfg.minibatch_size();
        let mut idx: Vec<usize> = (0..batch).collect();
        let mut s = UpdateStats::default();
        let mut cancelled = false;
        'epochs: for _epoch in 0..cfg.update_epochs {
            idx.shuffle(&mut self.minibatch_rng);
            let mut last_kl = 0.0;
            for k in 0..cfg.num_minibatches {
                if cancel.load(Ordering::Relaxed) {
                    cancelled = true;
                    break 'epochs;
                }
                let mb = Minibatch::gather(&self.buffer, &idx[k * mb_size..(k + 1) * mb_size], cfg.norm_adv);
                let losses = self.step_minibatch(&mb, learning_rate);
                s.policy_loss += losses.policy_loss;
                s.value_loss += losses.value_loss;
                s.entropy += losses.entropy;
                s.old_approx_kl += losses.old_approx_kl;
                s.approx_kl += losses.approx_kl;
                s.clipfrac += losses.clipfrac;
                s.grad_norm += losses.grad_norm;
                s.minibatches += 1;
                last_kl = losses.approx_kl;
            }
            s.epochs += 1;
            // KL early stop (detail: CleanRL checks after each epoch with the last minibatch's estimate).
            if let Some(target) = cfg.target_kl
                && last_kl > target
            {
                break;
            }
        }
        let m = s.minibatches.max(1) as f64;
        for v in [
            &mut s.policy_loss,
            &mut s.value_loss,
            &mut s.entropy,
            &mut s.old_approx_kl,
            &mut s.approx_kl,
            &mut s.clipfrac,
            &mut s.grad_norm,
        ] {
            *v /= m;
        }
        s.explained_variance = self.buffer.explained_variance();
        if let Some(amp) = &mut self.amp
            && !cancelled
        {
            s.amp = Some(amp.update());
        }
        Ok((s, cancelled))
    }

    fn step_minibatch(&mut self, mb: &Minibatch, learning_rate: f64) -> UpdateStats {
        learner_step(&mut self.agent, mb, &self.config, learning_rate)
    }
}

/// One learner step on a minibatch: the losses and their gradients (actor and critic on two threads),
/// global gradient clipping and an Adam step. Returns the losses and diagnostics of the minibatch.
pub fn learner_step(agent: &mut FusedAgent, mb: &Minibatch, cfg: &PpoConfig, learning_rate: f64) -> UpdateStats {
    let FusedAgent { actor, critic, .. } = agent;
    let ((policy, actor_sq), (value_loss, critic_sq)) = rayon::join(
        || (policy_loss(actor, mb, cfg), actor.grad_squares()),
        || (value_loss(critic, mb, cfg), critic.grad_squares()),
    );
    let grad_norm = agent.clip_and_step_with(learning_rate, cfg.max_grad_norm, actor_sq + critic_sq);
    UpdateStats { value_loss, grad_norm, ..policy }
}

/// The policy's part of the loss, `pg_loss − ent_coef · entropy`, and its gradient into the actor
/// (`∂/∂mean` through the MLP, `∂/∂log σ` directly). Returns the policy statistics (value loss and gradient
/// norm left at 0).
///
/// With `z = (u − μ)/σ`: `log π = Σⱼ (−½zⱼ² − log σⱼ − ½ ln 2π)`, `r = exp(log π − log π_old)`,
/// `pg_loss = mean(max(−A·r, −A·clip(r, 1 ± ε)))` (detail 8). The gradient flows through `r` only where the
/// unclipped term is the larger (elsewhere the clipped term is constant in `r`):
/// `∂pg/∂log πᵢ = −Aᵢ·rᵢ/m`, `∂log πᵢ/∂μᵢⱼ = zᵢⱼ/σⱼ`, `∂log πᵢ/∂log σⱼ = zᵢⱼ² − 1`, and the entropy
/// `Σⱼ (log σⱼ + ½ + ½ ln 2π)` has `∂/∂log σⱼ = 1`.
pub fn policy_loss(actor: &mut PolicyNet, mb: &Minibatch, cfg: &PpoConfig) -> UpdateStats {
    let rows = mb.rows;
    actor.forward(&mb.actor_obs, rows);
    let dim = actor.log_std.value.len();
    let log_std = &actor.log_std.value;
    let inv_std: Vec<f32> = log_std.iter().map(|l| 1.0 / l.exp()).collect();
    let clip = cfg.clip_coef as f32;
    let inv_m = 1.0 / rows as f32;
    let mut d_mean = vec![0.0f32; rows * dim];
    let mut d_log_std = vec![0.0f64; dim];
    let (mut pg_loss, mut old_kl, mut kl, mut clipped) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    let mut z = vec![0.0f32; dim];
    for i in 0..rows {
        let mean = &actor.ws.out[i * dim..(i + 1) * dim];
        let actions = &mb.actions[i * dim..(i + 1) * dim];
        let mut logp = 0.0f32;
        for j in 0..dim {
            z[j] = (actions[j] - mean[j]) * inv_std[j];
            logp += (z[j] * z[j] * -0.5 - log_std[j]) - HALF_LN_2PI;
        }
        let logratio = logp - mb.logprobs[i];
        let ratio = logratio.exp();
        // Diagnostics (detail 12): KL estimators and the clip fraction.
        old_kl += f64::from(-logratio);
        kl += f64::from((ratio - 1.0) - logratio);
        clipped += usize::from((ratio - 1.0).abs() > clip);

        let adv = mb.advantages[i];
        let unclipped = -adv * ratio;
        let clipped_term = -adv * ratio.clamp(1.0 - clip, 1.0 + clip);
        pg_loss += f64::from(unclipped.max(clipped_term));
        if unclipped >= clipped_term {
            let d_logp = -adv * inv_m * ratio;
            for j in 0..dim {
                d_mean[i * dim + j] = d_logp * z[j] * inv_std[j];
                d_log_std[j] += f64::from(d_logp * (z[j] * z[j] - 1.0));
            }
        }
    }
    let ent_coef = cfg.ent_coef as f32;
    let d_log_std: Vec<f32> = d_log_std.iter().map(|&d| d as f32 - ent_coef).collect();
    let entropy = log_std.iter().map(|&l| f64::from(l) + 0.5 + f64::from(HALF_LN_2PI)).sum::<f64>();
    actor.backward(&mb.actor_obs, &d_mean, &d_log_std);
    let k = rows.max(1) as f64;
    UpdateStats {
        policy_loss: pg_loss / k,
        entropy,
        old_approx_kl: old_kl / k,
        approx_kl: kl / k,
        clipfrac: clipped as f64 / k,
        ..Default::default()
    }
}

/// The value loss `½·mean((V − R)²)`, or with `clip_vloss` `½·mean(max((V − R)², (V_clip − R)²))` where
/// `V_clip = V_old + clip(V − V_old, ±ε)` (detail 9), weighted by `vf_coef`; its gradient into the critic.
/// Returns the (unweighted) value loss.
pub fn value_loss(critic: &mut ValueNet, mb: &Minibatch, cfg: &PpoConfig) -> f64 {
    let rows = mb.rows;
    critic.forward(&mb.critic_obs, rows);
    let clip = cfg.clip_coef as f32;
    let scale = cfg.vf_coef as f32 / rows as f32;
    let mut d_value = vec![0.0f32; rows];
    let mut loss = 0.0f64;
    for i in 0..rows {
        let (v, ret, old) = (critic.ws.out[i], mb.returns[i], mb.values[i]);
        let unclipped = (v - ret) * (v - ret);
        if cfg.clip_vloss {
            let delta = v - old;
            let v_clip = old + delta.clamp(-clip, clip);
            let clipped = (v_clip - ret) * (v_clip - ret);
            if unclipped >= clipped {
                loss += f64::from(unclipped);
                d_value[i] = (v - ret) * scale;
            } else {
                loss += f64::from(clipped);
                d_value[i] = if delta.abs() < clip { (v_clip - ret) * scale } else { 0.0 };
            }
        } else {
            loss += f64::from(unclipped);
            d_value[i] = (v - ret) * scale;
        }
    }
    critic.backward(&mb.critic_obs, &d_value);
    0.5 * loss / rows.max(1) as f64
}

#[cfg(test)]
mod tests {
    use burn::module::Module;
    use burn::optim::GradientsParams;
    use burn::prelude::*;
    use rand::Rng;

    use super::*;
    use crate::fused::reference::{burn_adam, burn_grads, burn_loss, burn_step, synthetic_minibatch};
    use crate::networks::{Agent, tensor2, to_vec};

    /// A learner with a tiny network and a hand-made batch: one observation (all zeros), actions drawn
    /// around the current mean, advantage = sign of the noise of action 0, returns = 1.
    fn tiny(norm_adv: bool) -> (Ppo, Vec<f32>) {
        let cfg = PpoConfig {
            num_envs: 8,
            num_steps: 32,
            num_minibatches: 2,
            update_epochs: 4,
            learning_rate: 1e-3,
            target_kl: None,
            norm_adv,
            ..PpoConfig::default()
        };
        let actor = ActorConfig::new(3, 2).with_hidden_size(16).with_hidden_layers(1);
        let critic = CriticConfig::new(4).with_hidden_size(16).with_hidden_layers(1);
        let mut ppo = Ppo::new(cfg, &actor, &critic, 5).expect("ppo");
        let mean = ppo.agent.actor.mean(&[0.0; 3], 1).to_vec();
        let n = ppo.buffer.len();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for i in 0..n {
            let mut lp = -2.0 * HALF_LN_2PI; // σ = 1
            for (j, &mu) in mean.iter().enumerate().take(2) {
                let eps: f32 = StandardNormal.sample(&mut rng);
                ppo.buffer.actions[i * 2 + j] = mu + eps;
                lp -= 0.5 * eps * eps;
                if j == 0 {
                    ppo.buffer.advantages[i] = eps.signum();
                }
            }
            ppo.buffer.logprobs[i] = lp;
            ppo.buffer.returns[i] = 1.0;
        }
        (ppo, mean)
    }

    #[test]
    fn update_moves_the_mean_towards_advantageous_actions_and_the_value_towards_returns() {
        let (mut ppo, before) = tiny(true);
        let v_before = ppo.agent.critic.value(&[0.0; 4], 1)[0];
        // Adam moves each parameter by about `lr` per step: 8 steps of 1e-2 move the output bias ≈ 0.08.
        let (stats, cancelled) = ppo.update(1e-2, &AtomicBool::new(false)).expect("update");
        assert!(!cancelled);
        assert_eq!(stats.minibatches, 8);
        let after = ppo.agent.actor.mean(&[0.0; 3], 1).to_vec();
        let v_after = ppo.agent.critic.value(&[0.0; 4], 1)[0];
        assert!(after[0] > before[0] + 0.04, "mean 0 should rise: {before:?} → {after:?}");
        assert!(v_after > v_before + 0.04, "value should approach 1: {v_before} → {v_after}");
        assert!(stats.policy_loss < 0.0, "the surrogate improves over the epochs: {stats:?}");
    }

    /// Toy environments for the whole loop: `n` environments with a constant observation of 3 values and
    /// `dof` actions; environment `e`'s `k`-th step (from 0) with action row `u` gets `(reward, ended) =
    /// outcome(e, k, u)`. Records the group of each call.
    struct Toy {
        obs: Vec<f32>,
        dof: usize,
        outcome: fn(usize, usize, &[f32]) -> (f64, bool),
        steps: Vec<usize>,
        calls: Vec<std::ops::Range<usize>>,
    }

    impl Toy {
        fn new(n: usize, dof: usize, outcome: fn(usize, usize, &[f32]) -> (f64, bool)) -> Self {
            Self { obs: vec![0.5; 3 * n], dof, outcome, steps: vec![0; n], calls: Vec::new() }
        }

        /// One-step episodes with reward `−Σ (u_j − 1)²`: a policy starting at `μ = 0, σ = 1` (expected
        /// reward −4) must move to 1.
        fn aim_at_one(n: usize) -> Self {
            Self::new(n, 2, |_, _, u| (-u.iter().map(|&x| f64::from(x - 1.0).powi(2)).sum::<f64>(), true))
        }
    }

    impl RolloutEnv for Toy {
        fn num_envs(&self) -> usize {
            self.steps.len()
        }
        fn actor_dim(&self) -> usize {
            3
        }
        fn critic_dim(&self) -> usize {
            3
        }
        fn dof(&self) -> usize {
            self.dof
        }
        fn actor_obs(&self) -> &[f32] {
            &self.obs
        }
        fn critic_obs(&self) -> &[f32] {
            &self.obs
        }
        fn step(&mut self, group: std::ops::Range<usize>, actions: &[f32]) -> Result<crate::rollout::StepBatch> {
            assert_eq!(actions.len(), group.len() * self.dof, "one action row per environment of the group");
            self.calls.push(group.clone());
            let mut batch = crate::rollout::StepBatch::default();
            for (e, u) in group.zip(actions.chunks(self.dof)) {
                let k = self.steps[e];
                let (reward, ended) = (self.outcome)(e, k, u);
                self.steps[e] = k + 1;
                batch.rewards.push(reward);
                batch.ended.push(ended);
                batch.final_critic_obs.push(None);
                if ended {
                    batch.finished.push(EpisodeRecord {
                        motion: 0,
                        start_frame: 0,
                        episode_return: reward,
                        episode_length: 1,
                        end: ictrl_sim::env::DoneReason::Fell,
                        lived: false,
                        success: false,
                    });
                }
            }
            Ok(batch)
        }
    }

    #[test]
    fn ppo_solves_a_toy_problem_through_the_whole_loop() {
        let cfg = PpoConfig { num_envs: 16, num_steps: 16, learning_rate: 3e-3, ..PpoConfig::default() };
        let actor = ActorConfig::new(3, 2).with_hidden_size(32).with_hidden_layers(2);
        let critic = CriticConfig::new(3).with_hidden_size(32).with_hidden_layers(2);
        let mut ppo = Ppo::new(cfg, &actor, &critic, 1).expect("ppo");
        let mut env = Toy::aim_at_one(16);
        let cancel = AtomicBool::new(false);
        let mut rewards = Vec::new();
        for _ in 0..40 {
            rewards.push(ppo.iterate(&mut env, 3e-3, &cancel).expect("iterate").expect("stats").reward_mean);
        }
        let first: f64 = rewards[..3].iter().sum::<f64>() / 3.0;
        let last: f64 = rewards[rewards.len() - 3..].iter().sum::<f64>() / 3.0;
        assert!(first < -3.0, "starts near −4: {rewards:?}");
        assert!(last > -1.0, "learns to aim at 1: {rewards:?}");
    }

    /// The toy problem learnt with the rollout in groups of 4 environments (and a last group of 2).
    #[test]
    fn ppo_solves_the_toy_problem_with_the_rollout_in_groups() {
        let cfg = PpoConfig { num_envs: 14, num_steps: 16, learning_rate: 3e-3, env_group: 4, ..PpoConfig::default() };
        let actor = ActorConfig::new(3, 2).with_hidden_size(32).with_hidden_layers(2);
        let critic = CriticConfig::new(3).with_hidden_size(32).with_hidden_layers(2);
        let mut ppo = Ppo::new(cfg, &actor, &critic, 1).expect("ppo");
        let mut env = Toy::aim_at_one(14);
        let cancel = AtomicBool::new(false);
        let rewards: Vec<f64> =
            (0..40).map(|_| ppo.iterate(&mut env, 3e-3, &cancel).expect("iterate").expect("stats").reward_mean).collect();
        assert!(rewards[..3].iter().sum::<f64>() / 3.0 < -3.0, "starts near −4: {rewards:?}");
        assert!(rewards[rewards.len() - 3..].iter().sum::<f64>() / 3.0 > -1.0, "learns to aim at 1: {rewards:?}");
    }

    /// In groups or all at once, step `t` of environment `e` lands in row `t·n + e` of the buffer, every
    /// environment takes every step of the rollout, and the groups go one after the other, each through the
    /// whole rollout.
    #[test]
    fn a_rollout_in_groups_fills_the_buffer_as_one_all_at_once_does() {
        let (n, steps) = (7, 6);
        let run = |group: usize| {
            let cfg = PpoConfig { num_envs: n, num_steps: steps, norm_reward: false, env_group: group, ..PpoConfig::default() };
            let actor = ActorConfig::new(3, 1).with_hidden_size(8).with_hidden_layers(1);
            let critic = CriticConfig::new(3).with_hidden_size(8).with_hidden_layers(1);
            let mut ppo = Ppo::new(cfg, &actor, &critic, 2).expect("ppo");
            // Environment `e`'s `k`-th step is rewarded `1000·e + k` and ends an episode every 5 steps.
            let mut env = Toy::new(n, 1, |e, k, _| (1000.0 * e as f64 + k as f64, (k + 1) % 5 == 0));
            let stats = ppo.collect(&mut env, &AtomicBool::new(false)).expect("collect").expect("not cancelled");
            assert_eq!(stats.env_steps, n * steps);
            assert_eq!(env.steps, vec![steps; n], "every environment took every step");
            (ppo.buffer, env.calls)
        };
        let (all, all_calls) = run(0);
        let (grouped, grouped_calls) = run(3);
        assert_eq!(all_calls, vec![0..7; steps]);
        let want: Vec<_> = [0..3, 3..6, 6..7].into_iter().flat_map(|g| std::iter::repeat_n(g, steps)).collect();
        assert_eq!(grouped_calls, want);
        for buffer in [&all, &grouped] {
            for t in 0..steps {
                for e in 0..n {
                    assert_eq!(buffer.rewards[t * n + e], (1000 * e + t) as f32, "reward of env {e} at step {t}");
                    assert_eq!(buffer.ended[t * n + e], (t + 1) % 5 == 0, "end of env {e} at step {t}");
                }
            }
        }
    }

    #[test]
    fn cancel_stops_the_update_at_once() {
        let (mut ppo, _) = tiny(false);
        let (stats, cancelled) = ppo.update(1e-3, &AtomicBool::new(true)).expect("update");
        assert!(cancelled);
        assert_eq!(stats.minibatches, 0);
    }

    /// `‖got − want‖ / ‖want‖` (Euclidean norms over the tensor).
    fn rel_diff(got: &[f32], want: &[f32]) -> f64 {
        assert_eq!(got.len(), want.len());
        let diff: f64 = got.iter().zip(want).map(|(&g, &w)| (f64::from(g) - f64::from(w)).powi(2)).sum();
        let norm: f64 = want.iter().map(|&w| f64::from(w).powi(2)).sum();
        (diff / norm.max(1e-300)).sqrt()
    }

    /// The fused gradients and one clipped Adam step equal burn's autodiff and optimizer on the same
    /// minibatch: BRUCE's observation and action sizes, the default 8 × 256 networks, 512 rows, σ = 1.
    /// Differences are Euclidean over each tensor (‖a − b‖/‖b‖): ~2e-6 for the critic, ~5e-6 for the actor.
    /// They come from the forward passes (other GEMM summation orders, another `expm1`) and grow as σ
    /// shrinks: `z = (u − μ)/σ` cancels, so rounding in μ is amplified by 1/σ (at σ = e⁻¹ the actor's are
    /// ~1.2e-5 while the critic's stay at ~2e-6).
    #[test]
    fn fused_gradients_and_adam_step_match_burn_autodiff() {
        let actor_cfg = ActorConfig::new(112, 16).with_output_gain(1.0).with_init_seed(4);
        let critic_cfg = CriticConfig::new(140).with_init_seed(5);
        let mut fused = FusedAgent::new(&actor_cfg, &critic_cfg).expect("agent");
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mb = synthetic_minibatch(&mut fused, 512, &mut rng);
        let device = Device::flex().autodiff();
        let mut cfg = PpoConfig { ent_coef: 0.01, ..PpoConfig::default() };

        // Gradients: burn's autodiff of the same loss on the same weights.
        let agent: Agent = fused.to_burn_on(&device);
        let loss = burn_loss(&agent, &mb, &cfg, &device);
        let want = burn_grads(&agent, &GradientsParams::from_grads(loss.backward(), &agent));
        let FusedAgent { actor, critic, .. } = &mut fused;
        let stats = policy_loss(actor, &mb, &cfg);
        value_loss(critic, &mb, &cfg);
        assert!(stats.clipfrac > 0.05 && stats.clipfrac < 0.95, "both sides of the clip: {}", stats.clipfrac);
        // The fused gradients in burn's tensor order: each MLP layer's weight and bias, then log σ.
        let split = |shape: &crate::fused::MlpShape, flat: &[f32], out: &mut Vec<Vec<f32>>| {
            let mut at = 0;
            for l in 0..shape.layers() {
                let (i, o) = shape.layer_dims(l);
                out.push(flat[at..at + i * o].to_vec());
                out.push(flat[at + i * o..at + i * o + o].to_vec());
                at += i * o + o;
            }
        };
        let mut got = Vec::new();
        split(&fused.actor.shape, &fused.actor.mlp.grad, &mut got);
        got.push(fused.actor.log_std.grad.clone());
        split(&fused.critic.shape, &fused.critic.mlp.grad, &mut got);
        assert_eq!(got.len(), want.len());
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            let d = rel_diff(g, w);
            assert!(d < 1e-5, "tensor {k}: gradient differs by {d:e} relative");
        }
        let norm = want.iter().flatten().map(|&v| f64::from(v) * f64::from(v)).sum::<f64>().sqrt();

        // One step with the clip binding: burn's learner step against the fused one.
        cfg.max_grad_norm = norm / 3.0;
        let lr = 3e-4;
        let mut optim = burn_adam();
        let (stepped, burn_norm) = burn_step(fused.to_burn_on(&device), &mut optim, &mb, &cfg, lr, &device);
        let fused_stats = learner_step(&mut fused, &mb, &cfg, lr);
        assert!((fused_stats.grad_norm - burn_norm).abs() < 1e-5 * burn_norm, "{} vs {burn_norm}", fused_stats.grad_norm);
        let d = rel_diff(&fused.weights(), &FusedAgent::from_burn(&stepped.valid()).expect("agent").weights());
        assert!(d < 1e-5, "weights after one step differ by {d:e} relative");

        // Adam state across the two formats: ours written as burn's optimizer record loads into burn, and
        // burn's loads into ours; the next step agrees either way.
        let dir = std::env::temp_dir().join(format!("ictrl-fused-adam-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let (ours, theirs) = (dir.join("ours.bpk"), dir.join("theirs.bpk"));
        fused.save_optimizer(&ours).expect("save");
        optim.save(&theirs).expect("burn save");
        let mut from_burn = fused.clone();
        from_burn.load_optimizer(&theirs).expect("our reader reads burn's record");
        assert_eq!(from_burn.adam_time, 1);
        assert!(rel_diff(&from_burn.critic.mlp.v, &fused.critic.mlp.v) < 1e-5);
        let mut reloaded = burn_adam().load(&ours).expect("burn reads ours");
        let (stepped2, _) = burn_step(fused.to_burn_on(&device), &mut reloaded, &mb, &cfg, lr, &device);
        learner_step(&mut fused, &mb, &cfg, lr);
        let d2 = rel_diff(&fused.weights(), &FusedAgent::from_burn(&stepped2.valid()).expect("agent").weights());
        assert!(d2 < 1e-5, "second step from a reloaded state differs by {d2:e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn inference_equals_the_training_forward_and_burn() {
        let actor_cfg = ActorConfig::new(96, 16).with_output_gain(1.0).with_init_seed(3);
        let critic_cfg = CriticConfig::new(20).with_hidden_size(32).with_hidden_layers(2);
        let mut fused = FusedAgent::new(&actor_cfg, &critic_cfg).expect("agent");
        let burn_actor = fused.to_burn().actor;
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for rows in [1usize, 7, 32] {
            let obs: Vec<f32> = (0..rows * 96).map(|_| rng.random_range(-3.0..3.0)).collect();
            let want = to_vec(burn_actor.forward(tensor2(obs.clone(), rows, 96, &device))).expect("burn");
            let infer = fused.actor.mean(&obs, rows).to_vec();
            fused.actor.forward(&obs, rows);
            assert_eq!(infer, fused.actor.ws.out, "inference and training forward are one computation");
            let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
            assert!(scale > 0.1, "outputs of order 1, got {scale}");
            assert!(rel_diff(&infer, &want) < 1e-5, "rows {rows}: {:e}", rel_diff(&infer, &want));
        }
    }

    #[test]
    fn burn_conversion_round_trips_weights_and_ids() {
        let actor_cfg = ActorConfig::new(5, 3).with_hidden_size(8).with_hidden_layers(2);
        let critic_cfg = CriticConfig::new(6).with_hidden_size(8).with_hidden_layers(2);
        let fused = FusedAgent::new(&actor_cfg, &critic_cfg).expect("agent");
        let burn = fused.to_burn();
        let again = FusedAgent::from_burn(&burn).expect("agent");
        assert_eq!(again.weights(), fused.weights());
        assert_eq!(again.to_burn().actor.log_std.id, burn.actor.log_std.id);
    }
}
