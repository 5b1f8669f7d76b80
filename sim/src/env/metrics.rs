//! Rollout metrics (DESIGN.md §9), accumulated step by step and reported per motion.
//!
//! Decisions (ours): the style distance is the mean, over frames and keypoints (the root and every actuated
//! joint's link origin), of the Euclidean distance between robot and reference keypoints expressed in their
//! own root frames (so style is separate from root drift; the paper gives it in metres). Root position and
//! rotation distances are means over frames. Success: the robot never fell and its root never strayed more
//! than `0.5 m × scale` from the reference root. To say *how* a root drifts, its offset from the reference
//! root is also split along the reference root's heading (ahead, left; means over frames, signed): a robot
//! that runs slower than its clip shows a negative `root_ahead_m`, one that veers a non-zero `root_left_m`.

use serde::{Deserialize, Serialize};

use super::rewards::RewardTerms;

/// Metrics of one rollout.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutReport {
    pub robot: String,
    pub motion: String,
    /// Policy steps taken.
    pub frames: usize,
    pub fell: bool,
    pub success: bool,
    pub style_dist_m: f64,
    pub root_pos_dist_m: f64,
    pub root_rot_dist_deg: f64,
    pub max_root_dev_m: f64,
    /// Mean offset of the root from the reference root along the reference's heading, metres: negative
    /// when the robot is behind (absent, so 0, in reports written before it existed).
    #[serde(default)]
    pub root_ahead_m: f64,
    /// Mean offset of the root to the left of the reference's heading, metres (negative: to its right).
    #[serde(default)]
    pub root_left_m: f64,
    pub reward_mean: f64,
    pub reward_terms: RewardTerms,
    /// Why the rollout ended: `motion_end`, `fell`, `diverged` or `root_deviation`.
    pub end: String,
}

/// Accumulates a rollout's metrics.
#[derive(Debug, Clone, Default)]
pub struct MetricsAccumulator {
    steps: usize,
    fell: bool,
    max_root_dev_m: f64,
    style_sum: f64,
    root_pos_sum: f64,
    root_rot_sum_deg: f64,
    root_ahead_sum: f64,
    root_left_sum: f64,
    reward_sum: f64,
    terms_sum: RewardTerms,
    success_threshold_m: f64,
}

/// Per-step errors the environment reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StepErrors {
    pub style_dist_m: f64,
    pub root_pos_dist_m: f64,
    pub root_rot_dist_deg: f64,
    /// The root's offset from the reference root along the reference root's heading (positive: ahead).
    #[serde(default)]
    pub root_ahead_m: f64,
    /// The root's offset to the left of the reference root's heading.
    #[serde(default)]
    pub root_left_m: f64,
}

impl MetricsAccumulator {
    pub fn new(success_threshold_m: f64) -> Self {
        Self { success_threshold_m, ..Default::default() }
    }

    pub fn add(&mut self, errors: &StepErrors, reward: f64, terms: &RewardTerms, fell: bool) {
        self.steps += 1;
        self.fell |= fell;
        self.max_root_dev_m = self.max_root_dev_m.max(errors.root_pos_dist_m);
        self.style_sum += errors.style_dist_m;
        self.root_pos_sum += errors.root_pos_dist_m;
        self.root_rot_sum_deg += errors.root_rot_dist_deg;
        self.root_ahead_sum += errors.root_ahead_m;
        self.root_left_sum += errors.root_left_m;
        self.reward_sum += reward;
        self.terms_sum.add(terms);
    }

    pub fn steps(&self) -> usize {
        self.steps
    }

    pub fn report(&self, robot: &str, motion: &str, end: &str) -> RolloutReport {
        let n = self.steps.max(1) as f64;
        RolloutReport {
            robot: robot.to_string(),
            motion: motion.to_string(),
            frames: self.steps,
            fell: self.fell,
            success: !self.fell && self.max_root_dev_m <= self.success_threshold_m && end != "diverged",
            style_dist_m: self.style_sum / n,
            root_pos_dist_m: self.root_pos_sum / n,
            root_rot_dist_deg: self.root_rot_sum_deg / n,
            max_root_dev_m: self.max_root_dev_m,
            root_ahead_m: self.root_ahead_sum / n,
            root_left_m: self.root_left_sum / n,
            reward_mean: self.reward_sum / n,
            reward_terms: self.terms_sum.scaled(1.0 / n),
            end: end.to_string(),
        }
    }
}

/// Averages over several rollouts (one per motion, or several seeds).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsSummary {
    pub rollouts: usize,
    pub living_rate: f64,
    pub success_rate: f64,
    pub style_dist_m: f64,
    pub root_pos_dist_m: f64,
    pub root_rot_dist_deg: f64,
    /// Mean of the rollouts' `root_ahead_m` (negative: the robots were behind their references).
    #[serde(default)]
    pub root_ahead_m: f64,
    /// Mean of the rollouts' `root_left_m`.
    #[serde(default)]
    pub root_left_m: f64,
    pub reward_mean: f64,
    /// Mean policy steps played before the rollout ended (a fall, or the end of the motion): how far a
    /// policy that still falls gets.
    #[serde(default)]
    pub frames_mean: f64,
}

impl MetricsSummary {
    pub fn of(reports: &[RolloutReport]) -> Self {
        let n = reports.len().max(1) as f64;
        let mean = |f: fn(&RolloutReport) -> f64| reports.iter().map(f).sum::<f64>() / n;
        Self {
            rollouts: reports.len(),
            living_rate: mean(|r| f64::from(u8::from(!r.fell))),
            success_rate: mean(|r| f64::from(u8::from(r.success))),
            style_dist_m: mean(|r| r.style_dist_m),
            root_pos_dist_m: mean(|r| r.root_pos_dist_m),
            root_rot_dist_deg: mean(|r| r.root_rot_dist_deg),
            root_ahead_m: mean(|r| r.root_ahead_m),
            root_left_m: mean(|r| r.root_left_m),
            reward_mean: mean(|r| r.reward_mean),
            frames_mean: mean(|r| r.frames as f64),
        }
    }
}
