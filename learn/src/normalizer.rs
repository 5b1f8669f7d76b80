//! Running normalisation of observations and rewards (CleanRL's `NormalizeObservation` /
//! `NormalizeReward` wrappers, "The 37 implementation details of PPO", details 5–7 of the continuous
//! section).
//!
//! - [`ObsNormalizer`]: per-dimension running mean and variance (Chan et al.'s parallel update of
//!   Welford's algorithm, batch by batch), `o ↦ clip((o − μ) / (σ + 0.01), ±clip)`. The actor and the
//!   critic each have their own; the actor's ships with the policy. The 0.01 floor is rsl_rl's
//!   `EmpiricalNormalization` (legged_gym): many observations of a humanoid tracking a slow or standing
//!   reference are almost constant (reference torso height, projected gravity, root velocity), and
//!   `√(σ² + 1e-8)` (gym's form) would blow their float noise up to unit variance.
//! - [`RewardScaler`]: divides rewards by the running standard deviation of the discounted return (no
//!   mean subtraction) and clips them.
//!
//! Both are plain serde data, saved in the checkpoint; JSON round-trips them bit-exactly.

use serde::{Deserialize, Serialize};

/// Added to the variance before the square root (reward scaling, gym).
const VAR_EPS: f64 = 1e-8;

/// Added to the standard deviation of observations (rsl_rl `EmpiricalNormalization`).
pub const OBS_STD_EPS: f64 = 1e-2;

/// Running mean and variance of a vector quantity (f64 accumulators).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    /// Number of samples seen; starts at 1e-4 as in gym so the first update is well defined.
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(dim: usize) -> Self {
        Self { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4 }
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Checks statistics read from a file: equal lengths, finite means, finite non-negative variances and a
    /// positive count.
    pub fn check(&self) -> Result<(), String> {
        if self.var.len() != self.mean.len() {
            return Err(format!("{} means but {} variances", self.mean.len(), self.var.len()));
        }
        if let Some(i) = self.mean.iter().position(|m| !m.is_finite()) {
            return Err(format!("mean {i} is {} (not a finite number)", self.mean[i]));
        }
        if let Some(i) = self.var.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(format!("variance {i} is {} (not a finite non-negative number)", self.var[i]));
        }
        if !(self.count.is_finite() && self.count > 0.0) {
            return Err(format!("count is {} (not a positive number)", self.count));
        }
        Ok(())
    }

    /// Merges a batch of `rows.len() / dim` samples (row-major) into the statistics.
    pub fn update(&mut self, rows: &[f32]) {
        let dim = self.dim();
        if dim == 0 || rows.len() < dim {
            return;
        }
        let n = rows.len() / dim;
        let mut batch_mean = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for (m, &x) in batch_mean.iter_mut().zip(row) {
                *m += f64::from(x);
            }
        }
        batch_mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut batch_var = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for ((v, &x), m) in batch_var.iter_mut().zip(row).zip(&batch_mean) {
                let d = f64::from(x) - m;
                *v += d * d;
            }
        }
        batch_var.iter_mut().for_each(|v| *v /= n as f64);
        self.merge(&batch_mean, &batch_var, n as f64);
    }

    /// Chan et al.'s parallel combination of (mean, var, count) with a batch's moments.
    fn merge(&mut self, batch_mean: &[f64], batch_var: &[f64], batch_count: f64) {
        let total = self.count + batch_count;
        for i in 0..self.dim() {
            let delta = batch_mean[i] - self.mean[i];
            let m_a = self.var[i] * self.count;
            let m_b = batch_var[i] * batch_count;
            let m2 = m_a + m_b + delta * delta * self.count * batch_count / total;
            self.mean[i] += delta * batch_count / total;
            self.var[i] = m2 / total;
        }
        self.count = total;
    }
}

/// Observation normalisation with clipping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObsNormalizer {
    pub stats: RunningMeanStd,
    /// Normalised values are clipped to `[-clip, clip]` (default 10, CleanRL).
    pub clip: f64,
}

impl ObsNormalizer {
    pub fn new(dim: usize, clip: f64) -> Self {
        Self { stats: RunningMeanStd::new(dim), clip }
    }

    pub fn dim(&self) -> usize {
        self.stats.dim()
    }

    /// Checks a normaliser read from a file (see [`RunningMeanStd::check`]; the clip a positive number).
    pub fn check(&self) -> Result<(), String> {
        self.stats.check()?;
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return Err(format!("clip is {} (not a positive number)", self.clip));
        }
        Ok(())
    }

    /// Adds a batch of observations (row-major, `dim` per row) to the statistics.
    pub fn update(&mut self, rows: &[f32]) {
        self.stats.update(rows);
    }

    /// Normalises rows in place. Non-finite inputs become 0 (the mean).
    pub fn normalize_in_place(&self, rows: &mut [f32]) {
        let dim = self.dim().max(1);
        let clip = self.clip;
        for row in rows.chunks_mut(dim) {
            for ((x, m), v) in row.iter_mut().zip(&self.stats.mean).zip(&self.stats.var) {
                let z = (f64::from(*x) - m) / (v.max(0.0).sqrt() + OBS_STD_EPS);
                *x = if z.is_finite() { z.clamp(-clip, clip) as f32 } else { 0.0 };
            }
        }
    }

    /// Normalised copy of `rows`.
    pub fn normalize(&self, rows: &[f32]) -> Vec<f32> {
        let mut out = rows.to_vec();
        self.normalize_in_place(&mut out);
        out
    }
}

/// Reward scaling by the running standard deviation of the discounted return, one return per environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RewardScaler {
    pub stats: RunningMeanStd,
    pub gamma: f64,
    /// Scaled rewards are clipped to `[-clip, clip]` (default 10, CleanRL).
    pub clip: f64,
    /// The running discounted return of each environment (reset at episode ends).
    pub returns: Vec<f64>,
}

impl RewardScaler {
    pub fn new(num_envs: usize, gamma: f64, clip: f64) -> Self {
        Self { stats: RunningMeanStd::new(1), gamma, clip, returns: vec![0.0; num_envs] }
    }

    /// Checks a scaler read from a file for `num_envs` environments: its statistics, γ in [0, 1], a positive
    /// clip and one finite running return per environment.
    pub fn check(&self, num_envs: usize) -> Result<(), String> {
        self.stats.check()?;
        if self.stats.dim() != 1 {
            return Err(format!("statistics of {} values, not 1", self.stats.dim()));
        }
        if !(self.gamma.is_finite() && (0.0..=1.0).contains(&self.gamma)) {
            return Err(format!("gamma is {} (not between 0 and 1)", self.gamma));
        }
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return Err(format!("clip is {} (not a positive number)", self.clip));
        }
        if self.returns.len() != num_envs || !self.returns.iter().all(|r| r.is_finite()) {
            return Err(format!("{} running returns for {num_envs} environments, or not finite", self.returns.len()));
        }
        Ok(())
    }

    /// Scales one step's rewards (one per environment) and updates the statistics; `ended[e]` resets the
    /// return of environment `e` after this step.
    pub fn scale(&mut self, rewards: &[f64], ended: &[bool]) -> Vec<f64> {
        if self.returns.len() != rewards.len() {
            self.returns = vec![0.0; rewards.len()];
        }
        self.scale_group(0, rewards, ended)
    }

    /// [`Self::scale`] for the environments `first..first + rewards.len()` of the scaler's.
    pub fn scale_group(&mut self, first: usize, rewards: &[f64], ended: &[bool]) -> Vec<f64> {
        if self.returns.len() < first + rewards.len() {
            self.returns.resize(first + rewards.len(), 0.0);
        }
        let returns = &mut self.returns[first..first + rewards.len()];
        for (ret, r) in returns.iter_mut().zip(rewards) {
            *ret = *ret * self.gamma + r;
        }
        let rows: Vec<f32> = returns.iter().map(|&x| x as f32).collect();
        self.stats.update(&rows);
        let std = (self.stats.var[0] + VAR_EPS).sqrt();
        for (ret, &e) in returns.iter_mut().zip(ended) {
            if e {
                *ret = 0.0;
            }
        }
        rewards.iter().map(|r| (r / std).clamp(-self.clip, self.clip)).collect()
    }

    /// The current divisor (the running std of the return).
    pub fn std(&self) -> f64 {
        (self.stats.var[0] + VAR_EPS).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Environments scaled group by group keep the discounted returns they would have all at once, and the
    /// statistics see the same returns.
    #[test]
    fn a_group_s_rewards_go_into_its_own_environments_returns() {
        let (mut all, mut grouped) = (RewardScaler::new(3, 0.5, 10.0), RewardScaler::new(3, 0.5, 10.0));
        for (rewards, ended) in [([1.0, 2.0, 3.0], [false, true, false]), ([4.0, 5.0, 6.0], [false; 3])] {
            all.scale(&rewards, &ended);
            grouped.scale_group(0, &rewards[..2], &ended[..2]);
            grouped.scale_group(2, &rewards[2..], &ended[2..]);
        }
        assert_eq!(all.returns, vec![4.5, 5.0, 7.5]);
        assert_eq!(grouped.returns, all.returns);
        assert!((grouped.stats.count - all.stats.count).abs() < 1e-9);
        assert!((grouped.stats.mean[0] - all.stats.mean[0]).abs() < 1e-9, "{:?} {:?}", grouped.stats, all.stats);
    }

    #[test]
    fn batched_updates_match_the_moments_of_all_samples() {
        let data: Vec<f32> = (0..60).map(|i| ((i * 37) % 17) as f32 * 0.3 - 2.0).collect(); // 20 rows × 3
        let mut rms = RunningMeanStd::new(3);
        for chunk in data.chunks(9) {
            rms.update(chunk);
        }
        for d in 0..3 {
            let col: Vec<f64> = data.iter().skip(d).step_by(3).map(|&x| f64::from(x)).collect();
            let n = col.len() as f64;
            let mean = col.iter().sum::<f64>() / n;
            let var = col.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
            // the 1e-4 prior sample pulls the estimate a hair towards (0, 1)
            assert!((rms.mean[d] - mean).abs() < 1e-4, "{} vs {mean}", rms.mean[d]);
            assert!((rms.var[d] - var).abs() < 1e-3, "{} vs {var}", rms.var[d]);
        }
    }

    #[test]
    fn normalise_clips_and_zeroes_non_finite() {
        let mut n = ObsNormalizer::new(2, 5.0);
        n.update(&[0.0, 10.0, 2.0, 10.0, 4.0, 10.0]);
        let out = n.normalize(&[2.0, 1e9, f32::NAN, 10.0]);
        assert!(out[0].abs() < 1e-3);
        assert_eq!(out[1], 5.0);
        assert_eq!(out[2], 0.0);
        assert!(out[3].abs() < 0.01, "a constant input stays ≈ 0: {}", out[3]);
    }

    #[test]
    fn json_round_trip_is_bit_exact() {
        let mut n = ObsNormalizer::new(3, 10.0);
        n.update(&[0.1, 0.2, 0.3, 1.7, -2.9, 1e-7]);
        let back: ObsNormalizer = serde_json::from_str(&serde_json::to_string(&n).expect("json")).expect("json");
        assert_eq!(n, back);
    }
}
