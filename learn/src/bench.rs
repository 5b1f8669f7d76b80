//! Inference speed of a checkpoint's policy: batch-1 latency (what a real-time controller pays per
//! step) and batched throughput (what vectorised rollouts and evaluation pay).

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::policy::CheckpointPolicy;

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

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * q).round() as usize;
    v.get(i).copied().unwrap_or(f64::NAN)
}
