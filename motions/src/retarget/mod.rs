//! Retargeting (docs/DESIGN.md §11): a human motion → a robot reference motion, its quality report and a disk cache.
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
//! All 39 shipped clips (13,310 frames at 60 fps) onto each robot with [`KinematicRetargeter::default`], in a
//! release build on one thread of the 2-core development machine, measured with
//!
//! ```text
//! cargo run --release -p ictrl-motions --example retarget_bench
//! ```
//!
//! | robot | limb error mean / max (°) | worst clip (mean °) | limit violations | max foot penetration (mm) | contact foot height (mm) | foot slide per contact, robot / human × scale (mm) | frames per CPU-second |
//! |---|---:|---:|---:|---:|---:|---:|---:|
//! | BRUCE | 6.35 / 136.7 | cmu_05_16 (10.7) | 0 | 0.000 | 1.3 | 63.6 / 43.4 | 16,600 |
//! | H1 | 3.60 / 130.6 | cmu_05_16 (7.6) | 0 | 0.000 | 2.0 | 101.8 / 96.4 | 31,000 |
//! | G1 | 3.72 / 67.5 | cmu_05_10 (7.0) | 0 | 0.000 | 1.0 | 74.1 / 72.3 | 30,200 |
//! | ATLAS | 4.07 / 143.0 | cmu_05_16 (7.8) | 0 | 0.000 | 2.9 | 150.2 / 96.4 | 17,600 |
//! | JVRC-1 | 2.57 / 98.6 | cmu_05_16 (6.1) | 0 | 0.000 | 0.8 | 82.6 / 77.1 | 18,900 |
//!
//! Frames per CPU-second count the retargeting alone (three runs agreed within 3 %; wall-clock rates were the
//! same on an idle core and 30–40 % lower while other builds shared the machine). For scale: GMR, the
//! best-known IK retargeter, reports 35–70 frames/s. Per category the mean error is lowest for walking and
//! running (1.8–3.2°; BRUCE 3.7° and 5.4°) and highest for dance and bending (3.6–10.6°); maxima above 72° occur
//! only in single frames of one dance clip (cmu_05_16), where a limb leaves the robot's joint range. Human feet
//! slide by this measure too: a planted ankle rolls forward over the toes before the foot lifts.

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
    load_or_retarget, load_or_retarget_traced, read_cached, sha256_hex,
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
