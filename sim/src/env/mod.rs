//! The imitation environment: bounded residual control, observations, rewards,
//! termination, domain randomization, metrics and vectorised stepping.

pub mod action;
pub mod amp;
mod bench;
mod imitation;
pub mod metrics;
pub mod observation;
mod policy;
pub mod randomization;
pub mod rewards;
mod track;
mod vec_env;

pub use bench::{EnvBench, bench_env};
pub use action::{ActionMode, Delta, PAPER_DELTA_DEG, ResidualMap, target_from_action};
pub use imitation::{
    DoneReason, EnvConfig, ImitationEnv, Observation, PHYSICS_STEPS_PER_ACTION, StepInfo, StepOutput, Termination,
    TerrainKind,
};
pub use metrics::{MetricsSummary, RolloutReport, StepErrors};
pub use observation::{ObsLayout, ObsVersion};
pub use policy::{Policy, ZeroPolicy, delta_for};
pub use randomization::Randomization;
pub use rewards::{RewardConfig, RewardTerms};
pub use track::{END_EFFECTOR_POINTS, Track, TrackFrame, TrackInput, end_effector_points, keypoint_links};
pub use vec_env::VecEnv;
