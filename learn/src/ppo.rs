//! Proximal Policy Optimization (Schulman et al. 2017), in the order of CleanRL's
//! `ppo_continuous_action.py`: (1) rollout over the vectorised environments, (2) GAE, (3) clipped losses
//! over `update_epochs × num_minibatches`, (4) statistics for the log. Implementation details follow
//! "The 37 implementation details of PPO" (Huang et al. 2022); the numbers in comments refer to it.
//!
//! Rollout inference runs on a `.valid()` snapshot of the agent (no autodiff graph, FACTS.md), batched over
//! the environments: one actor and one critic forward per step for all of them. Actions are sampled on the
//! CPU from the Gaussian with a resumable ChaCha8 stream. The update runs on the autodiff device.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::TensorData;
use ictrl_sim::env::RewardTerms;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::buffer::RolloutBuffer;
use crate::config::PpoConfig;
use crate::error::{LearnError, Result};
use crate::networks::{ActorConfig, Agent, CriticConfig, HALF_LN_2PI};
use crate::normalizer::{ObsNormalizer, RewardScaler};
use crate::rng::{derive_seed, stream};
use crate::rollout::{EpisodeRecord, RolloutEnv};

/// Adam's ε (CleanRL sets 1e-5, detail 3).
const ADAM_EPS: f32 = 1e-5;

/// The learner: agent, optimizer, normalisers, random streams and the rollout buffer.
pub struct Ppo {
    pub config: PpoConfig,
    pub actor_config: ActorConfig,
    pub critic_config: CriticConfig,
    /// The training device (autodiff).
    device: Device,
    pub agent: Agent,
    pub optimizer: ModuleOptimizer,
    pub actor_norm: ObsNormalizer,
    pub critic_norm: ObsNormalizer,
    /// Used when `config.norm_reward`.
    pub reward_scaler: RewardScaler,
    /// Draws the exploration noise of the rollouts.
    pub action_rng: ChaCha8Rng,
    /// Shuffles the minibatches.
    pub minibatch_rng: ChaCha8Rng,
    buffer: RolloutBuffer,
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
}

/// What one iteration did.
#[derive(Debug, Clone, Default)]
pub struct IterationStats {
    /// Environment steps collected (`num_envs × num_steps`).
    pub env_steps: usize,
    pub finished: Vec<EpisodeRecord>,
    /// Mean raw reward per environment step.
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

impl Ppo {
    /// A fresh learner for environments of the given sizes.
    pub fn new(
        config: PpoConfig,
        actor: &ActorConfig,
        critic: &CriticConfig,
        seed: u64,
        device: &Device,
    ) -> Result<Self> {
        config.validate()?;
        let device = device.clone().autodiff();
        let agent = Agent::new(actor, critic, &device);
        Ok(Self {
            optimizer: adam(),
            actor_norm: ObsNormalizer::new(actor.obs_dim, config.obs_clip),
            critic_norm: ObsNormalizer::new(critic.obs_dim, config.obs_clip),
            reward_scaler: RewardScaler::new(config.num_envs, config.gamma, config.reward_clip),
            action_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, stream::ACTIONS, 0)),
            minibatch_rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, stream::MINIBATCHES, 0)),
            buffer: RolloutBuffer::new(
                config.num_steps,
                config.num_envs,
                actor.obs_dim,
                critic.obs_dim,
                actor.action_dim,
            ),
            agent,
            device,
            config,
            actor_config: actor.clone(),
            critic_config: critic.clone(),
        })
    }

    /// The training device (autodiff).
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// One PPO iteration: collect a rollout, compute GAE, update. Returns `None` when `cancel` was raised
    /// during the rollout (nothing is learned from a partial rollout); a cancel during the update ends it
    /// early, like the KL early stop.
    pub fn iterate<E: RolloutEnv>(
        &mut self,
        envs: &mut E,
        learning_rate: f64,
        cancel: &AtomicBool,
    ) -> Result<Option<IterationStats>> {
        if envs.num_envs() != self.config.num_envs {
            return Err(LearnError::Invalid("environment count differs from the PPO config".into()));
        }
        let t0 = Instant::now();
        let Some(mut stats) = self.collect_rollout(envs, cancel)? else { return Ok(None) };
        stats.rollout_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let (update, cancelled) = self.update(learning_rate, cancel)?;
        stats.update = update;
        stats.cancelled = cancelled;
        stats.learner_s = t1.elapsed().as_secs_f64();
        Ok(Some(stats))
    }

    /// (1) Rollout and (2) GAE into the buffer.
    fn collect_rollout<E: RolloutEnv>(&mut self, envs: &mut E, cancel: &AtomicBool) -> Result<Option<IterationStats>> {
        let (n, steps) = (self.config.num_envs, self.config.num_steps);
        let (da, dc, dof) = (envs.actor_dim(), envs.critic_dim(), envs.dof());
        let policy = self.agent.valid(); // inference snapshot, no autodiff
        let infer = self.device.clone().without_autodiff();
        let log_std = to_vec(policy.actor.log_std())?;
        let std: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
        // log N(u | μ, σ) = −½ε² − Σ log σ − A·½ ln 2π with u = μ + σ ε
        let logp_const = -log_std.iter().sum::<f32>() - dof as f32 * HALF_LN_2PI;
        let mut stats = IterationStats::default();
        let mut reward_sum = 0.0;
        let mut terms = RewardTerms::default();
        for t in 0..steps {
            if cancel.load(Ordering::Relaxed) {
                return Ok(None);
            }
            // Observation normalisation (detail: running mean/std, updated with every observation).
            self.actor_norm.update(envs.actor_obs());
            self.critic_norm.update(envs.critic_obs());
            let actor_obs = self.actor_norm.normalize(envs.actor_obs());
            let critic_obs = self.critic_norm.normalize(envs.critic_obs());
            let ti = Instant::now();
            let mean = to_vec(policy.actor.forward(tensor2(actor_obs.clone(), n, da, &infer)))?;
            let values = to_vec(policy.critic.forward(tensor2(critic_obs.clone(), n, dc, &infer)))?;
            stats.inference_s += ti.elapsed().as_secs_f64();

            let mut actions = vec![0.0f32; n * dof];
            let mut logprobs = vec![logp_const; n];
            for e in 0..n {
                for j in 0..dof {
                    let eps: f32 = StandardNormal.sample(&mut self.action_rng);
                    actions[e * dof + j] = mean[e * dof + j] + std[j] * eps;
                    logprobs[e] -= 0.5 * eps * eps;
                }
            }

            let te = Instant::now();
            let batch = envs.step(&actions)?;
            stats.env_s += te.elapsed().as_secs_f64();
            reward_sum += batch.rewards.iter().sum::<f64>();
            terms.add(&batch.terms);
            let mut rewards: Vec<f64> = if self.config.norm_reward {
                self.reward_scaler.scale(&batch.rewards, &batch.ended)
            } else {
                batch.rewards.clone()
            };
            // Time-limit bootstrap: the clip ended, not the robot; add γ·V(final observation).
            let finals: Vec<usize> = (0..n).filter(|&e| batch.final_critic_obs[e].is_some()).collect();
            if !finals.is_empty() {
                let mut rows = Vec::with_capacity(finals.len() * dc);
                for obs in batch.final_critic_obs.iter().flatten() {
                    rows.extend(self.critic_norm.normalize(obs));
                }
                let ti = Instant::now();
                let v = to_vec(policy.critic.forward(tensor2(rows, finals.len(), dc, &infer)))?;
                stats.inference_s += ti.elapsed().as_secs_f64();
                for (&e, v) in finals.iter().zip(v) {
                    rewards[e] += self.config.gamma * f64::from(v);
                }
            }
            let rewards: Vec<f32> = rewards.iter().map(|&r| r as f32).collect();
            self.buffer.store(t, &actor_obs, &critic_obs, &actions, &logprobs, &values, &rewards, &batch.ended);
            stats.finished.extend(batch.finished);
        }
        let critic_obs = self.critic_norm.normalize(envs.critic_obs());
        let next_values = to_vec(policy.critic.forward(tensor2(critic_obs, n, dc, &infer)))?;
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
        let mut agent = self.agent.clone();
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
                let mb = self.minibatch(&idx[k * mb_size..(k + 1) * mb_size], cfg.norm_adv);
                let (next, losses) = self.step_minibatch(agent, mb, learning_rate)?;
                agent = next;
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
        self.agent = agent;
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
        Ok((s, cancelled))
    }

    /// Gathers the rows `rows` of the buffer into tensors on the training device.
    fn minibatch(&self, rows: &[usize], norm_adv: bool) -> Minibatch {
        let b = &self.buffer;
        let gather = |src: &[f32], dim: usize| {
            let mut out = Vec::with_capacity(rows.len() * dim);
            for &r in rows {
                out.extend_from_slice(&src[r * dim..(r + 1) * dim]);
            }
            out
        };
        let mut adv = gather(&b.advantages, 1);
        if norm_adv && adv.len() > 1 {
            // Per-minibatch advantage normalisation (detail 7), unbiased std as torch.
            let n = adv.len() as f64;
            let mean = adv.iter().map(|&a| f64::from(a)).sum::<f64>() / n;
            let var = adv.iter().map(|&a| (f64::from(a) - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let std = var.sqrt() + 1e-8;
            adv.iter_mut().for_each(|a| *a = ((f64::from(*a) - mean) / std) as f32);
        }
        let d = &self.device;
        let m = rows.len();
        Minibatch {
            actor_obs: tensor2(gather(&b.actor_obs, b.actor_dim), m, b.actor_dim, d),
            critic_obs: tensor2(gather(&b.critic_obs, b.critic_dim), m, b.critic_dim, d),
            actions: tensor2(gather(&b.actions, b.action_dim), m, b.action_dim, d),
            logprobs: tensor1(gather(&b.logprobs, 1), d),
            advantages: tensor1(adv, d),
            returns: tensor1(gather(&b.returns, 1), d),
            values: tensor1(gather(&b.values, 1), d),
        }
    }

    /// Losses on one minibatch, backward, global gradient clipping and an Adam step.
    fn step_minibatch(&mut self, agent: Agent, mb: Minibatch, learning_rate: f64) -> Result<(Agent, UpdateStats)> {
        let cfg = &self.config;
        let clip = cfg.clip_coef as f32;
        let mean = agent.actor.forward(mb.actor_obs); // [mb, A]
        let newlogprob = agent.actor.log_prob(mean, mb.actions); // [mb]
        let entropy = agent.actor.entropy(); // [1]
        let newvalue = agent.critic.forward(mb.critic_obs); // [mb]
        let logratio = newlogprob - mb.logprobs; // [mb]
        let ratio = logratio.clone().exp();

        // Diagnostics without gradient: KL estimators (detail 12) and the clip fraction.
        let lr_v = to_vec(logratio.detach())?;
        let r_v = to_vec(ratio.clone().detach())?;
        let k = lr_v.len().max(1) as f64;
        let old_approx_kl = lr_v.iter().map(|&l| -f64::from(l)).sum::<f64>() / k;
        let approx_kl = r_v.iter().zip(&lr_v).map(|(&r, &l)| f64::from((r - 1.0) - l)).sum::<f64>() / k;
        let clipfrac = r_v.iter().filter(|&&r| (r - 1.0).abs() > clip).count() as f64 / k;

        // Clipped surrogate objective (detail 8).
        let adv = mb.advantages;
        let pg_loss1 = adv.clone().neg() * ratio.clone();
        let pg_loss2 = adv.neg() * ratio.clamp(1.0 - clip, 1.0 + clip);
        let pg_loss = pg_loss1.max_pair(pg_loss2).mean();

        // Value loss, optionally clipped (detail 9).
        let v_loss = if cfg.clip_vloss {
            let unclipped = (newvalue.clone() - mb.returns.clone()).powi_scalar(2);
            let clipped = mb.values.clone() + (newvalue - mb.values).clamp(-clip, clip);
            let clipped = (clipped - mb.returns).powi_scalar(2);
            unclipped.max_pair(clipped).mean().mul_scalar(0.5)
        } else {
            (newvalue - mb.returns).powi_scalar(2).mean().mul_scalar(0.5)
        };

        // Entropy bonus and the total loss (detail 10).
        let loss = pg_loss.clone() - entropy.clone().mul_scalar(cfg.ent_coef) + v_loss.clone().mul_scalar(cfg.vf_coef);
        let stats = UpdateStats {
            policy_loss: f64::from(pg_loss.into_scalar::<f32>()),
            value_loss: f64::from(v_loss.into_scalar::<f32>()),
            entropy: f64::from(entropy.into_scalar::<f32>()),
            old_approx_kl,
            approx_kl,
            clipfrac,
            ..Default::default()
        };

        let mut grads = GradientsParams::from_grads(loss.backward(), &agent);
        // Global gradient clipping (detail 11; burn's own clipping is per parameter tensor).
        let grad_norm = clip_grad_norm(&agent, &mut grads, cfg.max_grad_norm);
        let agent = self.optimizer.step(learning_rate, agent, grads);
        Ok((agent, UpdateStats { grad_norm, ..stats }))
    }
}

/// Adam with CleanRL's ε.
pub fn adam() -> ModuleOptimizer {
    AdamConfig::new().with_epsilon(ADAM_EPS).init()
}

/// Tensors of one minibatch (training device).
struct Minibatch {
    actor_obs: Tensor<2>,
    critic_obs: Tensor<2>,
    actions: Tensor<2>,
    logprobs: Tensor<1>,
    advantages: Tensor<1>,
    returns: Tensor<1>,
    values: Tensor<1>,
}

/// Scales all gradients by `min(1, max_norm / ‖g‖)` with `‖g‖` the norm over every parameter together
/// (PyTorch `clip_grad_norm_`). Returns `‖g‖` before clipping.
fn clip_grad_norm<M: Module>(module: &M, grads: &mut GradientsParams, max_norm: f64) -> f64 {
    struct SquaredNorm<'a> {
        grads: &'a GradientsParams,
        sum: f64,
    }
    impl ModuleVisitor for SquaredNorm<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                self.sum += f64::from(g.square().sum().into_scalar::<f32>());
            }
        }
    }
    struct Scale<'a> {
        grads: &'a mut GradientsParams,
        factor: f32,
    }
    impl ModuleVisitor for Scale<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.remove::<D>(param.id) {
                self.grads.register(param.id, g.mul_scalar(self.factor));
            }
        }
    }
    let mut norm = SquaredNorm { grads, sum: 0.0 };
    module.visit(&mut norm);
    let total = norm.sum.sqrt();
    let factor = max_norm / (total + 1e-6);
    if factor < 1.0 {
        module.visit(&mut Scale { grads, factor: factor as f32 });
    }
    total
}

/// A `[rows, cols]` tensor from row-major data.
pub(crate) fn tensor2(data: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [rows, cols]), device)
}

fn tensor1(data: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = data.len();
    Tensor::from_data(TensorData::new(data, [n]), device)
}

/// A tensor's values as `f32`s.
pub(crate) fn to_vec<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>> {
    t.into_data().try_into_vec::<f32>().map_err(|e| LearnError::Invalid(format!("tensor data: {e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut ppo = Ppo::new(cfg, &actor, &critic, 5, &Device::flex()).expect("ppo");
        let infer = ppo.device.clone().without_autodiff();
        let policy = ppo.agent.valid();
        let mean = to_vec(policy.actor.forward(tensor2(vec![0.0; 3], 1, 3, &infer))).expect("mean");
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
        let v_before =
            to_vec(ppo.agent.valid().critic.forward(tensor2(vec![0.0; 4], 1, 4, &Device::flex()))).expect("v");
        // Adam moves each parameter by about `lr` per step: 8 steps of 1e-2 move the output bias ≈ 0.08.
        let (stats, cancelled) = ppo.update(1e-2, &AtomicBool::new(false)).expect("update");
        assert!(!cancelled);
        assert_eq!(stats.minibatches, 8);
        let after =
            to_vec(ppo.agent.valid().actor.forward(tensor2(vec![0.0; 3], 1, 3, &Device::flex()))).expect("mean");
        let v_after =
            to_vec(ppo.agent.valid().critic.forward(tensor2(vec![0.0; 4], 1, 4, &Device::flex()))).expect("v");
        assert!(after[0] > before[0] + 0.04, "mean 0 should rise: {before:?} → {after:?}");
        assert!(v_after[0] > v_before[0] + 0.04, "value should approach 1: {v_before:?} → {v_after:?}");
        assert!(stats.policy_loss < 0.0, "the surrogate improves over the epochs: {stats:?}");
    }

    #[test]
    fn the_inference_snapshot_follows_the_trained_weights() {
        let (mut ppo, _) = tiny(true);
        ppo.update(1e-2, &AtomicBool::new(false)).expect("update");
        let x = vec![0.3, -1.0, 2.0, 0.5, 0.0, -0.2];
        let plain = ppo.device.clone().without_autodiff();
        let snapshot = to_vec(ppo.agent.valid().actor.forward(tensor2(x.clone(), 2, 3, &plain))).expect("valid");
        let trained = to_vec(ppo.agent.actor.forward(tensor2(x.clone(), 2, 3, &ppo.device))).expect("autodiff");
        let fresh = to_vec(
            ActorConfig::new(3, 2)
                .with_hidden_size(16)
                .with_hidden_layers(1)
                .init(&plain)
                .forward(tensor2(x, 2, 3, &plain)),
        )
        .expect("fresh");
        assert_eq!(snapshot, trained);
        assert_ne!(snapshot, fresh);
    }

    /// A toy problem through the full loop (rollout, GAE, update): one-step episodes with reward
    /// `−Σ (u_j − 1)²`. The policy starts at `μ = 0, σ = 1` (expected reward −4) and must move.
    struct Toy {
        n: usize,
        obs: Vec<f32>,
    }

    impl RolloutEnv for Toy {
        fn num_envs(&self) -> usize {
            self.n
        }
        fn actor_dim(&self) -> usize {
            3
        }
        fn critic_dim(&self) -> usize {
            3
        }
        fn dof(&self) -> usize {
            2
        }
        fn actor_obs(&self) -> &[f32] {
            &self.obs
        }
        fn critic_obs(&self) -> &[f32] {
            &self.obs
        }
        fn step(&mut self, actions: &[f32]) -> Result<crate::rollout::StepBatch> {
            let rewards: Vec<f64> =
                actions.chunks(2).map(|u| -u.iter().map(|&x| f64::from(x - 1.0).powi(2)).sum::<f64>()).collect();
            let finished = rewards
                .iter()
                .map(|&r| EpisodeRecord {
                    motion: 0,
                    start_frame: 0,
                    episode_return: r,
                    episode_length: 1,
                    end: ictrl_sim::env::DoneReason::Fell,
                    lived: false,
                    success: false,
                })
                .collect();
            Ok(crate::rollout::StepBatch {
                ended: vec![true; self.n],
                final_critic_obs: vec![None; self.n],
                finished,
                rewards,
                terms: RewardTerms::default(),
            })
        }
    }

    #[test]
    fn ppo_solves_a_toy_problem_through_the_whole_loop() {
        let cfg = PpoConfig { num_envs: 16, num_steps: 16, learning_rate: 3e-3, ..PpoConfig::default() };
        let actor = ActorConfig::new(3, 2).with_hidden_size(32).with_hidden_layers(2);
        let critic = CriticConfig::new(3).with_hidden_size(32).with_hidden_layers(2);
        let mut ppo = Ppo::new(cfg, &actor, &critic, 1, &Device::flex()).expect("ppo");
        let mut env = Toy { n: 16, obs: vec![0.5; 48] };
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

    #[test]
    fn cancel_stops_the_update_at_once() {
        let (mut ppo, _) = tiny(false);
        let (stats, cancelled) = ppo.update(1e-3, &AtomicBool::new(true)).expect("update");
        assert!(cancelled);
        assert_eq!(stats.minibatches, 0);
    }

    #[test]
    fn global_gradient_clipping_bounds_the_norm() {
        let device = Device::flex().autodiff();
        let agent = Agent::new(
            &ActorConfig::new(3, 2).with_hidden_size(8).with_hidden_layers(1),
            &CriticConfig::new(3).with_hidden_size(8).with_hidden_layers(1),
            &device,
        );
        let x = tensor2(vec![10.0; 6], 2, 3, &device);
        let loss = agent.critic.forward(x).sum().mul_scalar(100.0);
        let mut grads = GradientsParams::from_grads(loss.backward(), &agent);
        let before = clip_grad_norm(&agent, &mut grads, 0.5);
        assert!(before > 0.5);
        let after = clip_grad_norm(&agent, &mut grads, 1e9);
        assert!((after - 0.5).abs() < 1e-3, "{before} → {after}");
    }
}
