//! Speed figures: a checkpoint's inference (batch-1 latency, what a real-time controller pays per step,
//! and batched throughput, what vectorised rollouts and evaluation pay) and training throughput (PPO
//! iterations end to end against the environments alone).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use ictrl_sim::env::{ObsLayout, Track};
use ictrl_sim::physics::RobotTemplate;
use serde::{Deserialize, Serialize};

use crate::aps::Aps;
use crate::config::TrainConfig;
use crate::error::{LearnError, Result};
use crate::policy::CheckpointPolicy;
use crate::ppo::Ppo;
use crate::rng::{derive_seed, stream};
use crate::rollout::TrainEnvs;

/// Measured inference speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyBench {
    pub policy: String,
    pub robot: String,
    /// Batch-1 calls timed.
    pub batch1_calls: usize,
    /// Median and 99th percentile of one batch-1 call (normalise + forward + copy out), µs.
    pub batch1_median_us: f64,
    pub batch1_p99_us: f64,
    /// The batch size of the throughput measurement.
    pub batch: usize,
    /// Median time of one batched call, µs.
    pub batch_median_us: f64,
    /// Observations per second at that batch size.
    pub batch_obs_per_s: f64,
}

/// Batch size of [`bench_policy`]'s throughput measurement (a VecEnv's worth of observations).
pub const BENCH_BATCH: usize = 64;

/// Times the policy in `dir` (run, checkpoint or policy directory): 2,000 batch-1 calls and 200 calls of
/// [`BENCH_BATCH`] observations.
pub fn bench_policy(dir: &Path) -> Result<PolicyBench> {
    bench_policy_with(dir, BENCH_BATCH, 2000)
}

/// Times `CheckpointPolicy::act_batch` on the policy in `dir` with fixed observations: `calls` batch-1
/// calls, then `calls / 10` calls of `batch` observations.
pub fn bench_policy_with(dir: &Path, batch: usize, calls: usize) -> Result<PolicyBench> {
    let policy = CheckpointPolicy::load(dir)?;
    let d = policy.obs_dim();
    let obs1: Vec<f32> = (0..d).map(|i| ((i * 7919) % 13) as f32 * 0.1 - 0.6).collect();
    let batch = batch.max(1);
    let obs_n: Vec<f32> = (0..batch).flat_map(|_| obs1.iter().copied()).collect();
    let calls = calls.max(10);
    for _ in 0..20 {
        policy.act_batch(&obs1)?;
    }
    let mut t1 = Vec::with_capacity(calls);
    for _ in 0..calls {
        let t = Instant::now();
        std::hint::black_box(policy.act_batch(std::hint::black_box(&obs1))?);
        t1.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let n_calls = (calls / 10).max(5);
    policy.act_batch(&obs_n)?;
    let mut tn = Vec::with_capacity(n_calls);
    for _ in 0..n_calls {
        let t = Instant::now();
        std::hint::black_box(policy.act_batch(std::hint::black_box(&obs_n))?);
        tn.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let batch_median_us = percentile(&mut tn, 0.5);
    Ok(PolicyBench {
        policy: policy.id().to_string(),
        robot: policy.robot().to_string(),
        batch1_calls: calls,
        batch1_median_us: percentile(&mut t1.clone(), 0.5),
        batch1_p99_us: percentile(&mut t1, 0.99),
        batch,
        batch_median_us,
        batch_obs_per_s: batch as f64 / (batch_median_us * 1e-6),
    })
}

/// Training throughput of the default recipe (see [`bench_train`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainBench {
    pub robot: String,
    pub motions: Vec<String>,
    pub envs: usize,
    pub steps_per_env: usize,
    pub epochs: usize,
    pub minibatches: usize,
    pub minibatch_size: usize,
    /// Environments stepped together through a rollout (all of them when the config asks for 0).
    pub env_group: usize,
    pub iterations: usize,
    /// Worker threads (environments and the actor/critic pair run on them).
    pub threads: usize,
    /// Median over iterations after the first two of `env steps / (rollout + update)`.
    pub env_steps_per_s: f64,
    /// The same environments stepped by the same policy's inference, without learning (median over one
    /// such rollout after each counted training iteration).
    pub env_only_steps_per_s: f64,
    /// `env_steps_per_s / env_only_steps_per_s`.
    pub ratio: f64,
    /// Median time of one minibatch's forward, backward, clipping and Adam step (actor + critic), ms.
    pub learner_ms_per_minibatch: f64,
    /// Median split of one training iteration (s): stepping and resetting the environments, rollout
    /// inference, the update.
    pub env_s: f64,
    pub inference_s: f64,
    pub learner_s: f64,
}

/// Runs `iterations` PPO iterations of `config` from scratch on `tracks` with every epoch run (no KL early
/// stop, so the learner's steady-state cost is measured), each followed by a rollout without learning, and
/// reports both rates and where an iteration's time goes. Nothing is written to disk.
pub fn bench_train(
    template: Arc<RobotTemplate>,
    tracks: Vec<Arc<Track>>,
    config: &TrainConfig,
    iterations: usize,
) -> Result<TrainBench> {
    if iterations < 3 {
        return Err(LearnError::Invalid(format!("iterations must be at least 3 (the first two are not counted), got {iterations}")));
    }
    let mut config = config.clone();
    config.ppo.target_kl = None;
    config.budget = crate::config::Budget::steps((iterations * config.ppo.batch_size()) as u64);
    config.validate()?;
    let dof = template.robot.dof();
    let motions: Vec<(String, usize)> = tracks.iter().map(|t| (t.motion.clone(), t.len())).collect();
    let mut ppo = Ppo::new(
        config.ppo.clone(),
        &config.actor_config(ObsLayout::actor(config.env.observation, dof).size(), dof),
        &config.critic_config(config.env.critic_layout(dof).size()),
        config.seed,
    )?;
    let aps = Aps::new(&motions, config.aps.clone(), derive_seed(config.seed, stream::APS, 0))?;
    let mut envs = TrainEnvs::new(template.clone(), &config.env, tracks, aps, config.ppo.num_envs, config.seed, 0, None)?;
    let cancel = AtomicBool::new(false);
    let lr = config.ppo.learning_rate;
    let (mut rate, mut per_mb, mut env_s, mut inf_s, mut learn_s) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // Training iterations and rollouts without learning alternate, so both see the policy and the episodes
    // at the same stage (how often robots fall, and so reset, changes the environments' cost).
    let mut env_only = Vec::new();
    for i in 0..iterations {
        let s = ppo.iterate(&mut envs, lr, &cancel)?.ok_or(LearnError::Cancelled)?;
        let r = ppo.collect(&mut envs, &cancel)?.ok_or(LearnError::Cancelled)?;
        if i < 2 {
            continue;
        }
        rate.push(s.env_steps as f64 / (s.rollout_s + s.learner_s).max(1e-9));
        per_mb.push(1e3 * s.learner_s / s.update.minibatches.max(1) as f64);
        env_s.push(s.env_s);
        inf_s.push(s.inference_s);
        learn_s.push(s.learner_s);
        env_only.push(r.env_steps as f64 / r.rollout_s.max(1e-9));
    }
    let env_steps_per_s = percentile(&mut rate, 0.5);
    let env_only_steps_per_s = percentile(&mut env_only, 0.5);
    Ok(TrainBench {
        robot: template.robot.name().to_string(),
        motions: motions.into_iter().map(|(m, _)| m).collect(),
        envs: config.ppo.num_envs,
        steps_per_env: config.ppo.num_steps,
        epochs: config.ppo.update_epochs,
        minibatches: config.ppo.num_minibatches,
        minibatch_size: config.ppo.minibatch_size(),
        env_group: config.ppo.group_size(),
        iterations,
        threads: rayon::current_num_threads(),
        env_steps_per_s,
        env_only_steps_per_s,
        ratio: env_steps_per_s / env_only_steps_per_s,
        learner_ms_per_minibatch: percentile(&mut per_mb, 0.5),
        env_s: percentile(&mut env_s, 0.5),
        inference_s: percentile(&mut inf_s, 0.5),
        learner_s: percentile(&mut learn_s, 0.5),
    })
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * q).round() as usize;
    v.get(i).copied().unwrap_or(f64::NAN)
}
