//! The Automatic Priority Scheduler (DESIGN.md §7, the paper's Algorithm 1).
//!
//! Every motion `M_j` has a completion count `N_j = 0`, a priority `P_j = 0` and a random start frame
//! `S_j`; training runs on the clip `C_j = M_j[S_j..]`. A motion `i` is sampled with weight `P_j + ε`.
//! When the policy reaches the end of `C_i`:
//! - if `S_i == 0` (the whole motion was done): `N_i += 1`, `P_i = 1 − N_i / max(N)`, resample `i`;
//! - else `S_i = random(0, S_i)` (a longer clip of the same motion).
//!
//! A failed episode (fall) changes nothing: the same clip is tried again.
//!
//! Decisions (ours):
//! - `ε` = [`ApsConfig::epsilon`], default 0.1: without it every priority starts at 0 (Algorithm 1 line 2)
//!   and the most-completed motion would never be drawn again. With 0.1 a motion of priority 0 is drawn
//!   1/11 as often as one of priority 1.
//! - `random(a, b)` is uniform over the integers `a ≤ x < b`. A start frame must leave at least one frame
//!   to track, so the initial `S_j` is drawn from `0 ≤ S_j < len − 1`.
//! - Vectorised training: each environment works on its own motion `i`; `N`, `P`, `S` are shared. An
//!   episode counts as a completion when *it* started at frame 0 (the literal `S_i == 0` test would also
//!   count a partial clip whose `S_i` another environment had meanwhile shortened to 0). A partial clip's
//!   success shortens the motion's current `S_i`.
//! - Only `P_i` is recomputed at a completion, as Algorithm 1 line 12 says; other priorities keep the
//!   value of their last completion (never-completed motions keep 0). [`ApsConfig::recompute_all`]
//!   recomputes every `P_j = 1 − N_j / max(N)` instead, so that rarely completed motions are preferred.
//! - A failed episode retries the same clip (Algorithm 1). Over a library this is absorbing: an environment
//!   leaves a motion only by completing it, so the environments gather on the motions the policy cannot yet
//!   complete, and the ones it has learned are seldom played again (BRUCE's library run, after 11.6 M samples:
//!   53 of its 64 environments on the 8 motions never completed, 11 on the other 26; `scripts/aps-state`). With
//!   [`ApsConfig::redraw_on_failure`] a failed episode's environment draws its next motion by the priorities
//!   instead; it needs `recompute_all`, since Algorithm 1 leaves a never-completed motion at priority 0, the
//!   least likely draw. A motion's clip `S_j` keeps its progress either way.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};
use crate::rng::RngState;

/// APS options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ApsConfig {
    /// Added to every priority when sampling (default 0.1).
    pub epsilon: f64,
    /// Recompute every motion's priority at each completion instead of only the completed one's
    /// (default false, Algorithm 1 as written).
    pub recompute_all: bool,
    /// Start motions at a random frame (Algorithm 1 line 3). False starts every motion at frame 0, so each
    /// episode plays a whole motion (default true).
    pub random_start: bool,
    /// Fraction of episodes that start at a uniformly random frame of their motion instead of at `S_j`
    /// (DeepMimic's reference state initialisation, not part of Algorithm 1; default 0, i.e. APS alone). Such
    /// an episode changes no `N`, `P` or `S` when it reaches the end. Ours: with one short motion, Algorithm 1
    /// trains every episode from the same `S_j` and a policy learns the clip one stride at a time; random
    /// starts let it practise every part of the clip at once.
    pub rsi_fraction: f64,
    /// After a failed episode the environment draws its next motion by the priorities instead of retrying
    /// the same clip (default false, Algorithm 1 as written; ours). Requires `recompute_all`.
    pub redraw_on_failure: bool,
}

impl Default for ApsConfig {
    fn default() -> Self {
        Self { epsilon: 0.1, recompute_all: false, random_start: true, rsi_fraction: 0.0, redraw_on_failure: false }
    }
}

impl ApsConfig {
    pub fn validate(&self) -> Result<()> {
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(LearnError::Invalid(format!("APS epsilon must be a positive number, got {}", self.epsilon)));
        }
        if !(self.rsi_fraction.is_finite() && (0.0..=1.0).contains(&self.rsi_fraction)) {
            return Err(LearnError::Invalid(format!("rsi_fraction must be between 0 and 1, got {}", self.rsi_fraction)));
        }
        if self.redraw_on_failure && !self.recompute_all {
            return Err(LearnError::Invalid(
                "APS redraw_on_failure needs recompute_all: without it a motion never completed keeps priority 0 \
                 and is drawn least"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// The scheduler's record of one motion (serialised with the paper's letters `N`, `P`, `S`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionPriority {
    pub motion: String,
    /// Frames of the motion.
    pub frames: usize,
    /// `N_j`: how often the whole motion was completed.
    #[serde(rename = "N")]
    pub completions: u64,
    /// `P_j`: the priority.
    #[serde(rename = "P")]
    pub priority: f64,
    /// `S_j`: the start frame of the motion's current clip.
    #[serde(rename = "S")]
    pub start_frame: usize,
}

/// What happened when an episode reached the end of its clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClipEnd {
    /// The whole motion was played: its count went up and `next` is the newly sampled motion.
    Completed { next: usize },
    /// A partial clip was played: the same motion continues from the (earlier) start frame.
    Extended { start_frame: usize },
}

/// The serialisable state of a scheduler (saved in checkpoints, shown in logs and the browser).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ApsState {
    pub config: ApsConfig,
    pub motions: Vec<MotionPriority>,
    pub rng: RngState,
}

/// The Automatic Priority Scheduler.
#[derive(Debug, Clone)]
pub struct Aps {
    config: ApsConfig,
    motions: Vec<MotionPriority>,
    rng: ChaCha8Rng,
}

impl Aps {
    /// A scheduler over `motions` (id and frame count each), seeded by `seed`.
    pub fn new(motions: &[(String, usize)], config: ApsConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        if motions.is_empty() {
            return Err(LearnError::Invalid("the scheduler needs at least one motion".into()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut list = Vec::with_capacity(motions.len());
        for (motion, frames) in motions {
            if *frames < 2 {
                return Err(LearnError::Invalid(format!("motion '{motion}' has {frames} frames; at least 2 needed")));
            }
            let start_frame = if config.random_start { rng.random_range(0..frames - 1) } else { 0 };
            list.push(MotionPriority {
                motion: motion.clone(),
                frames: *frames,
                completions: 0,
                priority: 0.0,
                start_frame,
            });
        }
        Ok(Self { config, motions: list, rng })
    }

    /// Restores a scheduler; `motions` must list the same motions (ids and lengths) in the same order.
    pub fn from_state(state: ApsState, motions: &[(String, usize)]) -> Result<Self> {
        state.config.validate()?;
        let same = state.motions.len() == motions.len()
            && state.motions.iter().zip(motions).all(|(m, (id, frames))| &m.motion == id && m.frames == *frames);
        if !same {
            return Err(LearnError::Invalid(
                "the saved scheduler lists other motions (or lengths) than the tracks given".into(),
            ));
        }
        if let Some(m) = state.motions.iter().find(|m| m.start_frame + 1 >= m.frames || !m.priority.is_finite()) {
            return Err(LearnError::Invalid(format!("the saved scheduler state of motion '{}' is invalid", m.motion)));
        }
        let rng = state.rng.restore().map_err(LearnError::Invalid)?;
        Ok(Self { config: state.config, motions: state.motions, rng })
    }

    pub fn state(&self) -> ApsState {
        ApsState { config: self.config.clone(), motions: self.motions.clone(), rng: RngState::capture(&self.rng) }
    }

    pub fn config(&self) -> &ApsConfig {
        &self.config
    }

    pub fn motions(&self) -> &[MotionPriority] {
        &self.motions
    }

    pub fn len(&self) -> usize {
        self.motions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.motions.is_empty()
    }

    /// `S_i`: where the current clip of motion `i` starts.
    pub fn start_frame(&self, i: usize) -> usize {
        self.motions[i].start_frame
    }

    /// Where the next episode of motion `i` starts, and whether it is a random start (see
    /// [`ApsConfig::rsi_fraction`]) rather than the APS clip `C_i`.
    pub fn episode_start(&mut self, i: usize) -> (usize, bool) {
        let rsi = self.config.rsi_fraction;
        if rsi > 0.0 && self.rng.random::<f64>() < rsi {
            (self.rng.random_range(0..self.motions[i].frames - 1), true)
        } else {
            (self.motions[i].start_frame, false)
        }
    }

    /// Replaces the options (a resumed run may change the share of random starts and the redraw rule); the
    /// counts, priorities and clips stay.
    pub fn set_config(&mut self, config: ApsConfig) -> Result<()> {
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// The motion an environment plays after a failed episode of motion `i`: `i` again (Algorithm 1), or a
    /// new draw with [`ApsConfig::redraw_on_failure`].
    pub fn after_failure(&mut self, i: usize) -> usize {
        if self.config.redraw_on_failure { self.sample() } else { i }
    }

    /// Samples a motion with probability proportional to `P_j + ε`.
    pub fn sample(&mut self) -> usize {
        let eps = self.config.epsilon;
        let total: f64 = self.motions.iter().map(|m| m.priority.max(0.0) + eps).sum();
        let mut x = self.rng.random::<f64>() * total;
        for (j, m) in self.motions.iter().enumerate() {
            x -= m.priority.max(0.0) + eps;
            if x < 0.0 {
                return j;
            }
        }
        self.motions.len() - 1
    }

    /// Algorithm 1's update when an episode of motion `i` that started at `episode_start` reached the end
    /// of its clip.
    pub fn on_clip_end(&mut self, i: usize, episode_start: usize) -> ClipEnd {
        if episode_start == 0 {
            self.motions[i].completions += 1;
            let max_n = self.motions.iter().map(|m| m.completions).max().unwrap_or(1).max(1) as f64;
            if self.config.recompute_all {
                for m in &mut self.motions {
                    m.priority = 1.0 - m.completions as f64 / max_n;
                }
            } else {
                let m = &mut self.motions[i];
                m.priority = 1.0 - m.completions as f64 / max_n;
            }
            ClipEnd::Completed { next: self.sample() }
        } else {
            let s = self.motions[i].start_frame;
            if s > 0 {
                self.motions[i].start_frame = self.rng.random_range(0..s);
            }
            ClipEnd::Extended { start_frame: self.motions[i].start_frame }
        }
    }

    /// Whether motion `i` was ever completed (`N_i > 0`).
    pub fn completed(&self, i: usize) -> bool {
        self.motions[i].completions > 0
    }

    /// Sum of `N_j` and means of `P_j` and of `S_j / len_j` (for the metrics log).
    pub fn summary(&self) -> (u64, f64, f64) {
        let n = self.motions.len().max(1) as f64;
        let completions = self.motions.iter().map(|m| m.completions).sum();
        let priority = self.motions.iter().map(|m| m.priority).sum::<f64>() / n;
        let start = self.motions.iter().map(|m| m.start_frame as f64 / m.frames as f64).sum::<f64>() / n;
        (completions, priority, start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motions(lens: &[usize]) -> Vec<(String, usize)> {
        lens.iter().enumerate().map(|(i, &l)| (format!("m{i}"), l)).collect()
    }

    #[test]
    fn random_starts_cover_the_motion_and_leave_the_schedule_alone() {
        let mut aps = Aps::new(&motions(&[100]), ApsConfig::default(), 3).expect("aps");
        let s = aps.start_frame(0);
        for _ in 0..200 {
            assert_eq!(aps.episode_start(0), (s, false), "rsi 0: always the APS clip");
        }
        let rsi = |f: f64| ApsConfig { rsi_fraction: f, ..ApsConfig::default() };
        aps.set_config(rsi(1.0)).expect("rsi 1");
        let starts: Vec<usize> = (0..2000).map(|_| aps.episode_start(0)).map(|(f, rsi)| {
            assert!(rsi);
            f
        }).collect();
        assert!(starts.iter().all(|&f| f < 99), "a start leaves a frame to track");
        assert!(starts.iter().min() < Some(&10) && starts.iter().max() > Some(&89), "spread over the motion");
        assert_eq!(aps.start_frame(0), s, "S unchanged");
        aps.set_config(rsi(0.5)).expect("rsi 0.5");
        let random = (0..4000).filter(|_| aps.episode_start(0).1).count();
        assert!((1800..2200).contains(&random), "about half: {random}");
        assert!(aps.set_config(rsi(1.5)).is_err() && aps.set_config(rsi(f64::NAN)).is_err());
    }

    #[test]
    fn initial_state_is_algorithm_1_lines_2_to_4() {
        let aps = Aps::new(&motions(&[50, 2, 300, 10]), ApsConfig::default(), 7).expect("aps");
        for m in aps.motions() {
            assert_eq!(m.completions, 0);
            assert_eq!(m.priority, 0.0);
            assert!(m.start_frame < m.frames - 1, "{m:?}");
        }
        assert_eq!(aps.start_frame(1), 0, "a 2-frame motion can only start at 0");
        // With many motions the random starts are spread out, not all 0.
        let many = Aps::new(&motions(&[100; 40]), ApsConfig::default(), 1).expect("aps");
        assert!(many.motions().iter().filter(|m| m.start_frame > 0).count() > 30);
        let fixed =
            Aps::new(&motions(&[100; 5]), ApsConfig { random_start: false, ..Default::default() }, 1).expect("aps");
        assert!(fixed.motions().iter().all(|m| m.start_frame == 0));
    }

    #[test]
    fn equal_priorities_sample_uniformly() {
        let mut aps = Aps::new(&motions(&[10; 4]), ApsConfig::default(), 3).expect("aps");
        let mut counts = [0usize; 4];
        for _ in 0..8000 {
            counts[aps.sample()] += 1;
        }
        for c in counts {
            assert!((1800..2200).contains(&c), "{counts:?}");
        }
    }

    #[test]
    fn sampling_weight_is_priority_plus_epsilon() {
        let mut aps = Aps::new(&motions(&[10; 3]), ApsConfig::default(), 5).expect("aps");
        aps.motions[0].priority = 1.0;
        aps.motions[1].priority = 0.5;
        aps.motions[2].priority = 0.0; // weight ε = 0.1 only, still drawn
        let mut counts = [0usize; 3];
        let n = 32_000;
        for _ in 0..n {
            counts[aps.sample()] += 1;
        }
        let total = 1.1 + 0.6 + 0.1;
        for (c, w) in counts.iter().zip([1.1, 0.6, 0.1]) {
            let expected = n as f64 * w / total;
            assert!((*c as f64 - expected).abs() < 0.1 * expected, "{counts:?}");
        }
    }

    #[test]
    fn partial_clip_success_lengthens_the_clip_of_the_same_motion() {
        let mut aps = Aps::new(&motions(&[200, 200]), ApsConfig::default(), 11).expect("aps");
        aps.motions[0].start_frame = 120;
        let before = aps.motions().to_vec();
        let ClipEnd::Extended { start_frame } = aps.on_clip_end(0, 120) else { panic!("not a completion") };
        assert!(start_frame < 120);
        assert_eq!(aps.start_frame(0), start_frame);
        assert_eq!(aps.motions[0].completions, 0);
        assert_eq!(aps.motions[0].priority, 0.0);
        assert_eq!(aps.motions[1], before[1]);
        // Repeated successes reach frame 0 (S shrinks strictly while positive).
        let mut s = start_frame;
        for _ in 0..200 {
            if s == 0 {
                break;
            }
            let ClipEnd::Extended { start_frame } = aps.on_clip_end(0, s) else { panic!("partial") };
            assert!(start_frame < s);
            s = start_frame;
        }
        assert_eq!(s, 0);
    }

    #[test]
    fn completion_counts_updates_priority_and_resamples() {
        let mut aps = Aps::new(&motions(&[30, 30, 30]), ApsConfig::default(), 2).expect("aps");
        for m in &mut aps.motions {
            m.start_frame = 0;
        }
        // Motion 1 completed: N = [0, 1, 0], max 1 → P_1 = 0.
        assert!(matches!(aps.on_clip_end(1, 0), ClipEnd::Completed { .. }));
        assert_eq!(aps.motions[1].completions, 1);
        assert_eq!(aps.motions[1].priority, 0.0);
        // Motion 1 twice more, motion 0 once: N = [1, 3, 0], P_0 = 1 − 1/3 at its completion.
        aps.on_clip_end(1, 0);
        aps.on_clip_end(1, 0);
        aps.on_clip_end(0, 0);
        assert_eq!(aps.motions[0].completions, 1);
        assert!((aps.motions[0].priority - (1.0 - 1.0 / 3.0)).abs() < 1e-12);
        assert_eq!(aps.motions[1].priority, 0.0, "P_1 was set at its last completion (3/3)");
        assert_eq!(aps.motions[2].priority, 0.0, "never completed: Algorithm 1 leaves P_2 at 0");
        // Completing keeps S at 0 (the whole motion stays the clip).
        assert_eq!(aps.start_frame(0), 0);
        // The resampled motion follows the priorities: motion 0 now dominates.
        let mut counts = [0usize; 3];
        for _ in 0..3000 {
            counts[aps.sample()] += 1;
        }
        assert!(counts[0] > counts[1] * 3 && counts[0] > counts[2] * 3, "{counts:?}");
    }

    #[test]
    fn recompute_all_prefers_rarely_completed_motions() {
        let cfg = ApsConfig { recompute_all: true, random_start: false, ..Default::default() };
        let mut aps = Aps::new(&motions(&[30, 30, 30]), cfg, 2).expect("aps");
        aps.on_clip_end(1, 0);
        aps.on_clip_end(1, 0);
        aps.on_clip_end(0, 0);
        let p: Vec<f64> = aps.motions().iter().map(|m| m.priority).collect();
        assert_eq!(p, vec![0.5, 0.0, 1.0]);
    }

    #[test]
    fn a_failed_episode_retries_its_motion_unless_redraw_is_on() {
        let mut aps = Aps::new(&motions(&[30; 4]), ApsConfig::default(), 4).expect("aps");
        assert!((0..100).all(|_| aps.after_failure(2) == 2), "Algorithm 1: the same motion again");
        // Motions 0, 1 and 3 completed often, 2 never: redrawn environments go mostly to motion 2.
        let cfg = ApsConfig { recompute_all: true, redraw_on_failure: true, random_start: false, ..Default::default() };
        let mut aps = Aps::new(&motions(&[30; 4]), cfg, 4).expect("aps");
        for i in [0, 1, 3, 0, 1, 3, 0, 1, 3] {
            assert!(matches!(aps.on_clip_end(i, 0), ClipEnd::Completed { .. }));
        }
        assert!(aps.completed(0) && !aps.completed(2));
        let mut counts = [0usize; 4];
        for _ in 0..4000 {
            counts[aps.after_failure(0)] += 1;
        }
        // Weights P + ε: 0.1, 0.1, 1.1, 0.1.
        assert!(counts[2] > 2 * (counts[0] + counts[1] + counts[3]), "{counts:?}");
        assert!(counts.iter().all(|&c| c > 0), "every motion still drawn: {counts:?}");
        let lone = ApsConfig { redraw_on_failure: true, ..Default::default() };
        let err = Aps::new(&motions(&[30]), lone, 0).expect_err("redraw without recompute_all");
        assert!(err.to_string().contains("recompute_all"), "{err}");
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let mut a = Aps::new(&motions(&[40, 80, 120]), ApsConfig::default(), 9).expect("aps");
        a.on_clip_end(2, a.start_frame(2).max(1));
        let json = serde_json::to_string(&a.state()).expect("json");
        assert!(json.contains("\"N\"") && json.contains("\"P\"") && json.contains("\"S\""));
        let state: ApsState = serde_json::from_str(&json).expect("json");
        assert_eq!(state, a.state());
        let mut b = Aps::from_state(state, &motions(&[40, 80, 120])).expect("restore");
        for k in 0..50 {
            let i = k % 3;
            assert_eq!(a.on_clip_end(i, a.start_frame(i)), b.on_clip_end(i, b.start_frame(i)));
            assert_eq!(a.sample(), b.sample());
        }
        assert_eq!(a.state(), b.state());
        assert!(Aps::from_state(a.state(), &motions(&[40, 80])).is_err());
    }

    #[test]
    fn bad_inputs_are_refused() {
        assert!(Aps::new(&[], ApsConfig::default(), 0).is_err());
        assert!(Aps::new(&motions(&[1]), ApsConfig::default(), 0).is_err());
        for eps in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let cfg = ApsConfig { epsilon: eps, ..Default::default() };
            assert!(Aps::new(&motions(&[10]), cfg, 0).is_err(), "epsilon {eps}");
        }
    }
}
