//! Retargeting (SPEC §11): a human motion → a robot reference motion, its quality report and a disk cache.
//!
//! | file | what |
//! |---|---|
//! | `retargeter.rs` | [`Retargeter`], the one interface of all retargeters |
//! | `kinematic.rs` | [`KinematicRetargeter`], the default: per-frame optimisation + ground placement |
//! | `ik.rs` | its per-frame box-constrained Levenberg–Marquardt with analytic Jacobians |
//! | `mapping.rs` | [`RetargetMap`]: robot points/segments/frames/effectors ↔ human joints (robot config `[retarget]`) |
//! | `contact.rs` | human foot contacts ([`ContactThresholds`]) |
//! | `ground.rs` | root height: contact feet on the ground, no foot below it |
//! | `reference.rs` | [`ReferenceMotion`], what the simulator tracks (documented JSON) |
//! | `quality.rs` | [`RetargetReport`]: limb-direction error, limit violations, penetration, sliding, speed |
//! | `cache.rs` | [`load_or_retarget`]: references cached on disk, keyed and checksummed |
//!
//! # Measured quality and speed
//!
//! All 39 shipped clips (13,659 frames at 60 fps) per robot, [`KinematicRetargeter::default`], release build,
//! one core of the 2-core development machine, measured with
//! `cargo run --release -p ictrl-motions --example retarget_bench`:
//!
//! MEASUREMENTS

mod cache;
mod contact;
mod error;
mod ground;
mod ik;
mod kinematic;
mod mapping;
mod quality;
mod reference;
mod retargeter;

use std::time::Instant;

use ictrl_robots::Robot;

use crate::human::HumanMotion;

pub use cache::{
    CACHE_ENV, CacheOutcome, Cached, cache_dir_from, cache_path, default_cache_dir,
    load_or_retarget, load_or_retarget_traced,
};
pub use contact::ContactThresholds;
pub use error::{Result, RetargetError};
pub use kinematic::{KinematicConfig, KinematicRetargeter};
pub use mapping::{FOOT_FRAMES, REQUIRED_POINTS, RetargetMap, SEGMENTS};
pub use quality::{LimbError, RetargetReport, evaluate};
pub use reference::{PoseTrajectory, ReferenceFrame, ReferenceMotion};
pub use retargeter::Retargeter;

/// Retargets `human` (clip `motion_id`) with `retargeter`, timing it, and measures the result.
pub fn retarget_with_report(
    retargeter: &dyn Retargeter,
    robot: &Robot,
    human: &HumanMotion,
    motion_id: &str,
) -> Result<(ReferenceMotion, RetargetReport)> {
    let start = Instant::now();
    let mut reference = retargeter.retarget(robot, human)?;
    let elapsed_s = start.elapsed().as_secs_f64();
    reference.motion_id = motion_id.to_string();
    let report = evaluate(robot, human, &reference, elapsed_s)?;
    Ok((reference, report))
}
