//! The training loop: budget, logging, checkpoints and resume around [`Ppo::iterate`].
//!
//! ```text
//! train(config, tracks, out_dir, resume, cancel, progress) -> TrainSummary
//! ```
//! - `config`: [`TrainConfig`] with a budget (`budget.minutes` of wall time for this call and/or
//!   `budget.steps` total environment steps of the run).
//! - `tracks`: the reference motions, all for `config.robot` (from the retargeter).
//! - `out_dir`: the run directory (see [`crate::checkpoint`]); `metrics.jsonl` there gets one line per
//!   iteration.
//! - `resume`: continue the run in `out_dir` from its latest checkpoint (step counter, APS, normalisers,
//!   optimizer, random streams). The saved config is used, except `budget`, `checkpoint_every`,
//!   `keep_checkpoints`, `data_dir`, `aps.rsi_fraction`, `aps.redraw_on_failure` with `aps.recompute_all`,
//!   `ppo.desired_kl` and `env.ref_noise_max_deg`, which come from `config` (so a resumed run can add
//!   random-start episodes, the scheduler's redraw rule, an adaptive learning rate or reference noise);
//!   robot and motions must match.
//!   Without `resume`, `out_dir` must not hold a run yet. A directory whose run died before its first
//!   checkpoint holds no run: it can be started again, with or without `resume`.
//! - `cancel`: raise it (Ctrl-C, the server's cancel) to stop within about a second; the run writes a
//!   checkpoint and returns normally with [`StopReason::Cancelled`].
//! - `progress`: called after every iteration with its [`IterationLog`].
//!
//! Environments are not serialisable (physics worlds), so a resumed run starts fresh episodes: each
//! environment restarts the motion it was on, at that motion's current APS start frame.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{ObsLayout, Track};
use ictrl_sim::physics::RobotTemplate;
use serde::{Deserialize, Serialize};

use crate::amp::Amp;
use crate::aps::{Aps, MotionPriority};
use crate::checkpoint::{self, CHECKPOINT_FORMAT, TrainState};
use crate::config::TrainConfig;
use crate::error::{LearnError, Result};
use crate::metrics::{self, MetricsLine};
use crate::eval::check_tracks;
use crate::ppo::{IterationStats, Ppo};
use crate::rng::{derive_seed, stream};
use crate::rollout::TrainEnvs;

/// One iteration's log (CleanRL metric names; see [`IterationLog::metrics`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    pub iteration: u64,
    pub global_step: u64,
    /// Training wall time of the run so far, over all calls (s).
    pub time_s: f64,
    /// `charts/SPS`, `charts/episodic_return`, `charts/episodic_length` (only when episodes finished),
    /// `charts/learning_rate`, `losses/policy_loss`, `losses/value_loss`, `losses/entropy`,
    /// `losses/old_approx_kl`, `losses/approx_kl`, `losses/clipfrac`, `losses/explained_variance`,
    /// `losses/grad_norm`, `reward/<term>` (mean per step) and `reward/total`, `train/living_rate` and
    /// `train/success_rate` (over episodes finished in the iteration), `train/episodes`,
    /// `aps/completions`, `aps/mean_priority`, `aps/mean_start_frac`, `aps/envs_on_uncompleted` (the share of
    /// environments playing a motion never completed), `perf/rollout_s` (of which `perf/env_s` and `perf/inference_s`), `perf/learner_s`,
    /// `perf/learner_ms_per_minibatch`,
    /// `perf/iteration_SPS`; in an AMP run also `amp/loss`, `amp/grad_penalty`, `amp/d_reference`,
    /// `amp/d_policy` (the discriminator's update) and `reward/amp_style` (the mean style reward per step,
    /// before its weight; `reward/total` includes it weighted, `charts/episodic_return` is the task reward).
    pub metrics: BTreeMap<String, f64>,
    /// The scheduler's state (`[{motion, frames, N, P, S}]`).
    pub aps: Vec<MotionPriority>,
    /// The checkpoint written after this iteration, if one was.
    pub checkpoint: Option<PathBuf>,
}

/// Why training stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Budget,
    Cancelled,
}

/// What a training call did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    pub run_dir: PathBuf,
    /// The latest checkpoint directory.
    pub checkpoint: Option<PathBuf>,
    pub stop: StopReason,
    /// Iterations and environment steps of the run (including earlier calls when resumed).
    pub iterations: u64,
    pub global_step: u64,
    /// Environment steps per second of this call, end to end (rollout + learning + logging).
    pub sps: f64,
    pub last: Option<IterationLog>,
}

/// Actor and critic observation sizes of a run's robot with `dof` joints.
fn obs_dims(config: &TrainConfig, dof: usize) -> (usize, usize) {
    (ObsLayout::actor(config.env.observation, dof).size(), config.env.critic_layout(dof).size())
}

/// Trains a policy; see the module docs for the arguments. Loads the config's robot from its data directory.
pub fn train(
    config: TrainConfig,
    tracks: Vec<Arc<Track>>,
    out_dir: &Path,
    resume: bool,
    cancel: Arc<AtomicBool>,
    progress: impl FnMut(&IterationLog),
) -> Result<TrainSummary> {
    config.validate()?;
    let data = DataDir::resolve(config.data_dir.as_deref())?;
    let robot = Arc::new(Robot::load(&data, &config.robot)?);
    let template = Arc::new(RobotTemplate::new(robot)?);
    train_with(template, config, tracks, out_dir, resume, cancel, progress)
}

/// [`train`] on a robot already loaded (its name must be the config's robot).
pub fn train_with(
    template: Arc<RobotTemplate>,
    config: TrainConfig,
    tracks: Vec<Arc<Track>>,
    out_dir: &Path,
    resume: bool,
    cancel: Arc<AtomicBool>,
    mut progress: impl FnMut(&IterationLog),
) -> Result<TrainSummary> {
    config.validate()?;
    if template.robot.name() != config.robot {
        return Err(LearnError::Invalid(format!(
            "the config trains {}, the robot given is {}",
            config.robot,
            template.robot.name()
        )));
    }
    check_tracks(&config.robot, &tracks)?;
    let motions: Vec<(String, usize)> = tracks.iter().map(|t| (t.motion.clone(), t.len())).collect();
    let motion_ids: Vec<String> = motions.iter().map(|(m, _)| m.clone()).collect();
    if !config.motions.is_empty() && config.motions != motion_ids {
        return Err(LearnError::Invalid(format!(
            "config lists motions {:?} but the tracks are {:?}",
            config.motions, motion_ids
        )));
    }
    let robot = template.robot.clone();
    let dof = robot.dof();
    let joints: Vec<String> = robot.model.joints.iter().map(|j| j.name.clone()).collect();

    // Fresh run or resume. A run directory without a checkpoint (a run killed before its first one) has
    // nothing to continue from: resuming it starts the run again.
    let existing = checkpoint::read_latest(out_dir)?;
    if resume && !out_dir.is_dir() {
        return Err(LearnError::Invalid(format!("cannot resume: {} holds no checkpoint", out_dir.display())));
    }
    let resume = resume && existing.is_some();
    let (run_config, mut ppo, aps, mut state, resumed_from) = if resume {
        let ckpt = checkpoint::load(out_dir)?;
        let saved = &ckpt.config;
        if saved.robot != config.robot {
            return Err(LearnError::Mismatch {
                path: ckpt.dir.clone(),
                detail: format!("the run trains {}, not {}", saved.robot, config.robot),
            });
        }
        if saved.motions != motion_ids {
            return Err(LearnError::Mismatch {
                path: ckpt.dir.clone(),
                detail: format!("the run trains motions {:?}, the tracks given are {:?}", saved.motions, motion_ids),
            });
        }
        let run_config = saved.resumed_with(&config);
        run_config.validate()?;
        let (actor_dim, critic_dim) = obs_dims(&run_config, dof);
        let ppo = checkpoint::restore_ppo(
            &ckpt,
            &run_config.actor_config(actor_dim, dof),
            &run_config.critic_config(critic_dim),
        )?;
        let mut aps = Aps::from_state(ckpt.state.aps.clone(), &motions)?;
        aps.set_config(run_config.aps.clone())?;
        metrics::truncate(out_dir, ckpt.state.iteration)?;
        (run_config, ppo, aps, ckpt.state, Some(ckpt.dir))
    } else {
        if existing.is_some() {
            return Err(LearnError::Invalid(format!(
                "{} already holds a run; resume it or choose another directory",
                out_dir.display()
            )));
        }
        let run_config = TrainConfig { motions: motion_ids.clone(), ..config.clone() };
        // Lines logged by an attempt that died before its first checkpoint are not part of this run.
        metrics::truncate(out_dir, 0)?;
        let (actor_dim, critic_dim) = obs_dims(&run_config, dof);
        let ppo = Ppo::new(
            run_config.ppo.clone(),
            &run_config.actor_config(actor_dim, dof),
            &run_config.critic_config(critic_dim),
            run_config.seed,
        )?;
        let aps = Aps::new(&motions, run_config.aps.clone(), derive_seed(run_config.seed, stream::APS, 0))?;
        let state = TrainState {
            format: CHECKPOINT_FORMAT,
            iteration: 0,
            global_step: 0,
            elapsed_s: 0.0,
            episodes_started: 0,
            env_motions: Vec::new(),
            learner: ppo.state(),
            aps: aps.state(),
            adaptive_lr: None,
            amp: None,
        };
        (run_config, ppo, aps, state, None)
    };
    if let Some(amp_config) = &run_config.amp {
        let mut amp = Amp::new(amp_config, &tracks, run_config.seed)?;
        if let Some(dir) = &resumed_from {
            let saved = state.amp.as_ref().ok_or_else(|| LearnError::CorruptCheckpoint {
                path: dir.join(checkpoint::STATE_FILE),
                detail: "an AMP run's state has no discriminator state (\"amp\")".into(),
            })?;
            amp.restore(dir, saved)?;
        }
        ppo.amp = Some(amp);
    }
    // The physics the run trains in, recorded in its config and its policies: the robot's settings unless the
    // config (or the run being resumed) names others.
    let mut run_config = run_config;
    run_config.env.solver.get_or_insert_with(|| robot.config.solver());
    fs::create_dir_all(out_dir).map_err(LearnError::io(format!("creating {}", out_dir.display())))?;

    let env_motions = (!state.env_motions.is_empty()).then_some(state.env_motions.as_slice());
    let mut envs = TrainEnvs::new(
        template,
        &run_config.env,
        tracks,
        aps,
        run_config.ppo.num_envs,
        run_config.seed,
        state.episodes_started,
        env_motions,
    )?;
    if let Some(amp) = &ppo.amp {
        let dim = envs.enable_amp_features();
        if dim != amp.feature_dim {
            return Err(LearnError::Invalid(format!(
                "amp: the robot's state has {dim} features, the reference's {}",
                amp.feature_dim
            )));
        }
    }

    let start = Instant::now();
    let elapsed_before = state.elapsed_s;
    let first_step = state.global_step;
    let mut last_log = None;
    let mut saved_iteration = existing.filter(|_| resume).map(|l| l.iteration);
    let mut checkpoint_dir = if resume { checkpoint::latest_dir(out_dir)? } else { None };
    let budget = run_config.budget.clone();
    let stop = loop {
        let minutes = start.elapsed().as_secs_f64() / 60.0;
        if budget.steps.is_some_and(|n| state.global_step >= n) || budget.minutes.is_some_and(|m| minutes >= m) {
            break StopReason::Budget;
        }
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            break StopReason::Cancelled;
        }
        let lr = match run_config.ppo.desired_kl {
            Some(_) => state.adaptive_lr.unwrap_or(run_config.ppo.learning_rate),
            None => learning_rate(&run_config, state.global_step, minutes),
        };
        let Some(stats) = ppo.iterate(&mut envs, lr, &cancel)? else { break StopReason::Cancelled };
        state.iteration += 1;
        state.global_step += stats.env_steps as u64;
        if let Some(desired) = run_config.ppo.desired_kl {
            state.adaptive_lr = Some(adapt_learning_rate(lr, stats.update.approx_kl, desired));
        }
        state.elapsed_s = elapsed_before + start.elapsed().as_secs_f64();
        let mut log = iteration_log(&state, &stats, &envs, lr, start.elapsed().as_secs_f64(), first_step);
        // The log line first, then the checkpoint: a crash between the two leaves a line past the latest
        // checkpoint, which a resume drops and logs again; the other order would lose the line for good.
        append_metrics(out_dir, &log)?;
        if state.iteration % run_config.checkpoint_every == 0 || stats.cancelled {
            let dir = save(out_dir, &run_config, &ppo, &envs, &mut state, &joints)?;
            saved_iteration = Some(state.iteration);
            checkpoint_dir = Some(dir.clone());
            log.checkpoint = Some(dir);
        }
        progress(&log);
        last_log = Some(log);
        if stats.cancelled {
            break StopReason::Cancelled;
        }
    };
    if saved_iteration != Some(state.iteration) || checkpoint_dir.is_none() {
        state.elapsed_s = elapsed_before + start.elapsed().as_secs_f64();
        checkpoint_dir = Some(save(out_dir, &run_config, &ppo, &envs, &mut state, &joints)?);
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    Ok(TrainSummary {
        run_dir: out_dir.to_path_buf(),
        checkpoint: checkpoint_dir,
        stop,
        iterations: state.iteration,
        global_step: state.global_step,
        sps: (state.global_step - first_step) as f64 / secs,
        last: last_log,
    })
}

/// rsl_rl's KL-adaptive rule (as in legged_gym), applied once per iteration: shrink the learning rate by 1.5
/// when the update's KL exceeded twice the desired KL, grow it by 1.5 when it stayed under half, within
/// [1e-5, 1e-2]. A NaN KL shrinks it.
pub fn adapt_learning_rate(lr: f64, kl: f64, desired: f64) -> f64 {
    let next = if !(kl <= 2.0 * desired) {
        lr / 1.5
    } else if kl < desired / 2.0 {
        lr * 1.5
    } else {
        lr
    };
    next.clamp(1e-5, 1e-2)
}

/// The learning rate for this iteration: constant, or linearly annealed over the budget.
fn learning_rate(config: &TrainConfig, global_step: u64, minutes: f64) -> f64 {
    let lr = config.ppo.learning_rate;
    if !config.ppo.anneal_lr {
        return lr;
    }
    let mut done = 0.0f64;
    if let Some(n) = config.budget.steps {
        done = done.max(global_step as f64 / n as f64);
    }
    if let Some(m) = config.budget.minutes {
        done = done.max(minutes / m);
    }
    lr * (1.0 - done).clamp(0.0, 1.0)
}

/// Captures the learner and scheduler into `state` and writes a checkpoint.
fn save(
    out_dir: &Path,
    config: &TrainConfig,
    ppo: &Ppo,
    envs: &TrainEnvs,
    state: &mut TrainState,
    joints: &[String],
) -> Result<PathBuf> {
    state.episodes_started = envs.episodes_started();
    state.env_motions = envs.env_motions();
    state.learner = ppo.state();
    state.aps = envs.aps().state();
    state.amp = ppo.amp.as_ref().map(Amp::state);
    checkpoint::save(out_dir, config, ppo, state, joints.to_vec())
}

fn iteration_log(
    state: &TrainState,
    stats: &IterationStats,
    envs: &TrainEnvs,
    lr: f64,
    call_s: f64,
    first_step: u64,
) -> IterationLog {
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: f64| {
        if v.is_finite() {
            m.insert(k.to_string(), v);
        }
    };
    put("charts/SPS", (state.global_step - first_step) as f64 / call_s.max(1e-9));
    put("charts/learning_rate", lr);
    let f = &stats.finished;
    if !f.is_empty() {
        let n = f.len() as f64;
        put("charts/episodic_return", f.iter().map(|e| e.episode_return).sum::<f64>() / n);
        put("charts/episodic_length", f.iter().map(|e| e.episode_length as f64).sum::<f64>() / n);
        put("train/living_rate", f.iter().filter(|e| e.lived).count() as f64 / n);
        put("train/success_rate", f.iter().filter(|e| e.success).count() as f64 / n);
    }
    put("train/episodes", f.len() as f64);
    let u = &stats.update;
    put("losses/policy_loss", u.policy_loss);
    put("losses/value_loss", u.value_loss);
    put("losses/entropy", u.entropy);
    put("losses/old_approx_kl", u.old_approx_kl);
    put("losses/approx_kl", u.approx_kl);
    put("losses/clipfrac", u.clipfrac);
    put("losses/explained_variance", u.explained_variance);
    put("losses/grad_norm", u.grad_norm);
    put("losses/epochs", u.epochs as f64);
    if let Some(a) = &u.amp {
        put("amp/loss", a.loss);
        put("amp/grad_penalty", a.grad_penalty);
        put("amp/d_reference", a.d_reference);
        put("amp/d_policy", a.d_policy);
        put("reward/amp_style", a.style_reward);
    }
    for (name, v) in stats.reward_terms.written() {
        put(&format!("reward/{name}"), v);
    }
    put("reward/total", stats.reward_mean);
    let (completions, priority, start) = envs.aps().summary();
    put("aps/completions", completions as f64);
    put("aps/mean_priority", priority);
    put("aps/mean_start_frac", start);
    let on = envs.env_motions();
    let uncompleted = on.iter().filter(|&&i| !envs.aps().completed(i)).count();
    put("aps/envs_on_uncompleted", uncompleted as f64 / on.len().max(1) as f64);
    put("perf/rollout_s", stats.rollout_s);
    put("perf/env_s", stats.env_s);
    put("perf/inference_s", stats.inference_s);
    put("perf/learner_s", stats.learner_s);
    put("perf/learner_ms_per_minibatch", 1e3 * stats.learner_s / u.minibatches.max(1) as f64);
    put("perf/iteration_SPS", stats.env_steps as f64 / (stats.rollout_s + stats.learner_s).max(1e-9));
    IterationLog {
        iteration: state.iteration,
        global_step: state.global_step,
        time_s: state.elapsed_s,
        metrics: m,
        aps: envs.aps().motions().to_vec(),
        checkpoint: None,
    }
}

/// The iteration's line of `metrics.jsonl` (what the jobs API streams, too).
impl From<&IterationLog> for MetricsLine {
    fn from(log: &IterationLog) -> Self {
        MetricsLine { iteration: log.iteration, global_step: log.global_step, time_s: log.time_s, metrics: log.metrics.clone() }
    }
}

/// Appends the iteration's line to `metrics.jsonl`.
fn append_metrics(out_dir: &Path, log: &IterationLog) -> Result<()> {
    metrics::append(out_dir, &MetricsLine::from(log))
}

#[cfg(test)]
mod tests {
    use super::adapt_learning_rate;

    #[test]
    fn the_learning_rate_follows_the_kl() {
        assert_eq!(adapt_learning_rate(3e-4, 0.05, 0.01), 3e-4 / 1.5, "too large a step shrinks it");
        assert_eq!(adapt_learning_rate(3e-4, 0.001, 0.01), 3e-4 * 1.5, "too small a step grows it");
        assert_eq!(adapt_learning_rate(3e-4, 0.012, 0.01), 3e-4, "near the target it stays");
        assert_eq!(adapt_learning_rate(3e-4, f64::NAN, 0.01), 3e-4 / 1.5, "NaN shrinks it");
        assert_eq!(adapt_learning_rate(1e-5, 1.0, 0.01), 1e-5, "floor");
        assert_eq!(adapt_learning_rate(1e-2, 0.0, 0.01), 1e-2, "ceiling");
    }
}
