//! Learning for ictrl: the actor-critic networks (burn), PPO with the Automatic Priority Scheduler,
//! checkpoints, evaluation and the training loop (DESIGN.md §7–§9).
//!
//! | file | what lives there |
//! |---|---|
//! | `networks.rs` | [`Actor`] (Gaussian policy over the raw action `u`), [`Critic`] (privileged value), [`Agent`], their configs |
//! | `normalizer.rs` | running observation normalisation and reward scaling |
//! | `amp.rs` | the AMP baseline's discriminator: features, loss with gradient penalty, style reward, replay |
//! | `aps.rs` | the Automatic Priority Scheduler, paper Algorithm 1 |
//! | `buffer.rs` | the rollout buffer and GAE |
//! | `rollout.rs` | [`RolloutEnv`], and [`TrainEnvs`]: the vectorised environments with auto-reset driven by the APS |
//! | `fused/` | the networks as fused CPU code (GEMM, ELU, hand-derived backward, clipping + Adam) for training and inference |
//! | `ppo.rs` | PPO: rollout → GAE → clipped losses (and their gradients) over minibatch epochs |
//! | `config.rs` | [`TrainConfig`] (env, networks, PPO hyper-parameters, APS, budget) and its defaults |
//! | `checkpoint.rs` | the run directory, atomic checkpoints, resume, the inference export |
//! | `policy.rs` | [`CheckpointPolicy`], a trained policy as an [`ictrl_sim::env::Policy`] |
//! | `eval.rs` | evaluation of any policy over motions × episodes × noise levels (DESIGN.md §9 metrics) |
//! | `metrics.rs` | `metrics.jsonl`: append, cut back on resume, read (a torn last line skipped) |
//! | `trainer.rs` | [`train`]: the loop with budget, logging, checkpoints and cancel |
//! | `bench.rs` | [`bench_policy`]: inference latency and throughput; [`bench_train`]: training throughput |
//! | `rng.rs` | seed derivation and resumable random streams |
//!
//! Entry points for the CLI and the server:
//! - [`train`]`(config, tracks, out_dir, resume, cancel, progress) -> Result<TrainSummary>`
//! - [`evaluate`]`(policy, template, tracks, options) -> Result<EvalReport>`, [`evaluate_checkpoint`],
//!   [`evaluate_policy`], [`evaluate_zero`]
//! - [`CheckpointPolicy::load`]`(dir)`
//! - [`bench_policy`]`(dir) -> Result<PolicyBench>`
//! - [`checkpoint::describe`]`(run_dir) -> Result<CheckpointInfo>` (for listing checkpoints)
//!
//! The networks are burn modules (definition, initialisation, checkpoint records); training and inference
//! run them through [`fused`], which converts at checkpoint boundaries.

pub mod amp;
pub mod aps;
pub mod bench;
pub mod buffer;
pub mod checkpoint;
pub mod config;
mod error;
pub mod eval;
pub mod fused;
pub mod metrics;
pub mod networks;
pub mod normalizer;
pub mod policy;
pub mod ppo;
pub mod rng;
pub mod rollout;
pub mod trainer;

pub use amp::{Amp, AmpConfig, AmpStats, Discriminator};
pub use aps::{Aps, ApsConfig, ApsState, ClipEnd, MotionPriority};
pub use bench::{BENCH_BATCH, PolicyBench, TrainBench, bench_policy, bench_policy_with, bench_train};
pub use checkpoint::{CheckpointInfo, LoadedCheckpoint, PolicyConfig, TrainState};
pub use config::{Budget, Method, NetworkConfig, PpoConfig, TrainConfig, TrainOptions};
pub use error::{LearnError, Result};
pub use eval::{
    EvalControl, EvalOptions, EvalReport, MotionEval, NoiseLevelEval, evaluate, evaluate_checkpoint, evaluate_policy,
    evaluate_with, evaluate_zero,
};
pub use networks::{Actor, ActorConfig, Agent, Critic, CriticConfig};
pub use normalizer::{ObsNormalizer, RewardScaler, RunningMeanStd};
pub use policy::CheckpointPolicy;
pub use ppo::{IterationStats, Ppo, UpdateStats};
pub use rollout::{EpisodeRecord, RolloutEnv, StepBatch, TrainEnvs};
pub use metrics::{METRICS_FILE, MetricsLine, read_metrics};
pub use trainer::{IterationLog, StopReason, TrainSummary, train, train_with};
