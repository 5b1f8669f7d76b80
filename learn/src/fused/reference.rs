//! The PPO minibatch step as burn autodiff computes it (the learner before [`crate::fused`]): the reference
//! that the hand-derived gradients are tested against and that `examples/learner_cost.rs` times beside the
//! fused step. Not used for training.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::TensorData;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{ADAM_EPS, FusedAgent};
use crate::config::PpoConfig;
use crate::networks::{Agent, HALF_LN_2PI, tensor2, to_vec};
use crate::buffer::Minibatch;

/// Adam as the burn learner configured it (CleanRL's ε).
pub fn burn_adam() -> ModuleOptimizer {
    AdamConfig::new().with_epsilon(ADAM_EPS).init()
}

/// The total PPO loss of a minibatch: clipped surrogate − `ent_coef`·entropy + `vf_coef`·clipped value
/// loss (`clip_vloss` on), on `agent`'s device.
pub fn burn_loss(agent: &Agent, mb: &Minibatch, cfg: &PpoConfig, device: &Device) -> Tensor<1> {
    let m = mb.rows;
    let (da, dc, dof) = (mb.actor_obs.len() / m, mb.critic_obs.len() / m, mb.actions.len() / m);
    let t1 = |v: &Vec<f32>| Tensor::<1>::from_data(TensorData::new(v.clone(), [v.len()]), device);
    let clip = cfg.clip_coef as f32;
    let mean = agent.actor.forward(tensor2(mb.actor_obs.clone(), m, da, device));
    let newlogprob = agent.actor.log_prob(mean, tensor2(mb.actions.clone(), m, dof, device));
    let entropy = agent.actor.entropy();
    let newvalue = agent.critic.forward(tensor2(mb.critic_obs.clone(), m, dc, device));
    let ratio = (newlogprob - t1(&mb.logprobs)).exp();
    let adv = t1(&mb.advantages);
    let pg1 = adv.clone().neg() * ratio.clone();
    let pg2 = adv.neg() * ratio.clamp(1.0 - clip, 1.0 + clip);
    let pg_loss = pg1.max_pair(pg2).mean();
    let (returns, values) = (t1(&mb.returns), t1(&mb.values));
    let unclipped = (newvalue.clone() - returns.clone()).powi_scalar(2);
    let clipped = values.clone() + (newvalue - values).clamp(-clip, clip);
    let v_loss = unclipped.max_pair((clipped - returns).powi_scalar(2)).mean().mul_scalar(0.5);
    pg_loss - entropy.mul_scalar(cfg.ent_coef) + v_loss.mul_scalar(cfg.vf_coef)
}

/// Every gradient of `module` in visiting order.
pub fn burn_grads<M: Module>(module: &M, grads: &GradientsParams) -> Vec<Vec<f32>> {
    struct Collect<'a>(&'a GradientsParams, Vec<Vec<f32>>);
    impl ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            let g = self.0.get::<D>(p.id).map(|g| to_vec(g).unwrap_or_default());
            self.1.push(g.unwrap_or_default());
        }
    }
    let mut c = Collect(grads, Vec::new());
    module.visit(&mut c);
    c.1
}

/// The burn learner's minibatch step: loss, backward, global-norm clipping to `cfg.max_grad_norm`, Adam.
/// `agent` must be on an autodiff device. Returns the stepped agent and the gradient norm before clipping.
pub fn burn_step(
    agent: Agent,
    optim: &mut ModuleOptimizer,
    mb: &Minibatch,
    cfg: &PpoConfig,
    learning_rate: f64,
    device: &Device,
) -> (Agent, f64) {
    let loss = burn_loss(&agent, mb, cfg, device);
    let mut grads = GradientsParams::from_grads(loss.backward(), &agent);
    struct SquaredNorm<'a>(&'a GradientsParams, f64);
    impl ModuleVisitor for SquaredNorm<'_> {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            if let Some(g) = self.0.get::<D>(p.id) {
                self.1 += f64::from(g.square().sum().into_scalar::<f32>());
            }
        }
    }
    struct Scale<'a>(&'a mut GradientsParams, f32);
    impl ModuleVisitor for Scale<'_> {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            if let Some(g) = self.0.remove::<D>(p.id) {
                self.0.register(p.id, g.mul_scalar(self.1));
            }
        }
    }
    let mut norm = SquaredNorm(&grads, 0.0);
    agent.visit(&mut norm);
    let total = norm.1.sqrt();
    let factor = cfg.max_grad_norm / (total + 1e-6);
    if factor < 1.0 {
        agent.visit(&mut Scale(&mut grads, factor as f32));
    }
    (optim.step(learning_rate, agent, grads), total)
}

/// A minibatch of `rows` synthetic samples for `agent`'s networks: observations in ±2, actions drawn from
/// the current policy with behaviour log-probabilities off by up to ±0.3 (so some ratios fall outside the
/// clip range), standard-normal advantages, returns within ±1 of the current values and old values within
/// ±0.4 (so the value clip binds for some rows).
pub fn synthetic_minibatch(agent: &mut FusedAgent, rows: usize, rng: &mut ChaCha8Rng) -> Minibatch {
    let (da, dc) = (agent.actor.shape.input_dim(), agent.critic.shape.input_dim());
    let dof = agent.actor.shape.output_dim();
    let actor_obs: Vec<f32> = (0..rows * da).map(|_| rng.random_range(-2.0..2.0)).collect();
    let critic_obs: Vec<f32> = (0..rows * dc).map(|_| rng.random_range(-2.0..2.0)).collect();
    let mean = agent.actor.mean(&actor_obs, rows).to_vec();
    let log_std = agent.actor.log_std.value.clone();
    let values = agent.critic.value(&critic_obs, rows).to_vec();
    let mut actions = vec![0.0; rows * dof];
    let mut logprobs = vec![0.0; rows];
    for i in 0..rows {
        let mut lp = 0.0;
        for j in 0..dof {
            let eps: f32 = StandardNormal.sample(rng);
            actions[i * dof + j] = mean[i * dof + j] + log_std[j].exp() * eps;
            lp += -0.5 * eps * eps - log_std[j] - HALF_LN_2PI;
        }
        logprobs[i] = lp + rng.random_range(-0.3..0.3);
    }
    Minibatch {
        rows,
        actor_obs,
        critic_obs,
        actions,
        logprobs,
        advantages: (0..rows).map(|_| StandardNormal.sample(rng)).collect(),
        returns: (0..rows).map(|i| values[i] + rng.random_range(-1.0..1.0)).collect(),
        values: (0..rows).map(|i| values[i] + rng.random_range(-0.4..0.4)).collect(),
    }
}
