//! Standing check: the robot starts in its default pose on flat ground and PD holds that pose.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Translation3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::Result;
use crate::physics::{PHYSICS_DT_S, RobotState, RobotTemplate, RobotWorld, WorldParams};

/// Clearance between the lowest collision point and the ground at the start (m).
pub const START_CLEARANCE_M: f64 = 0.002;

/// What `ictrl stand` reports.
#[derive(Debug, Clone, Serialize)]
pub struct StandReport {
    pub robot: String,
    pub seconds: f64,
    /// True when the torso dropped below 80 % of its start height or a non-foot link touched the ground.
    pub fell: bool,
    /// Why it counts as a fall (`torso_drop`, `not_finite`, or `contact:<link>`), when it fell.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fall_reason: Option<String>,
    pub min_torso_height_m: f64,
    pub max_abs_joint_err_rad: f64,
    pub sim_steps_per_s: f64,
}

/// A world with the robot standing in its default pose on flat ground.
pub fn standing_world(template: &Arc<RobotTemplate>) -> Result<RobotWorld> {
    let robot = &template.robot;
    let mut root = robot.standing_root();
    root.translation = Translation3::new(0.0, 0.0, root.translation.z + START_CLEARANCE_M);
    let state = RobotState::at_rest(root, robot.default_q_rad.clone());
    RobotWorld::new(template.clone(), &state, &WorldParams::default())
}

/// Holds the default pose for `seconds` of simulated time.
pub fn stand(template: &Arc<RobotTemplate>, seconds: f64) -> Result<StandReport> {
    let robot = &template.robot;
    let mut world = standing_world(template)?;
    let torso = robot.torso_link;
    let start_h = world.link_poses()[torso].translation.z;
    let steps = (seconds / PHYSICS_DT_S).round() as u64;
    let mut min_h = start_h;
    let mut max_err: f64 = 0.0;
    let mut fall_reason: Option<String> = None;
    let t0 = Instant::now();
    for _ in 0..steps {
        world.step();
        let h = world.link_poses()[torso].translation.z;
        min_h = min_h.min(h);
        for (q, q0) in world.q().iter().zip(&robot.default_q_rad) {
            max_err = max_err.max((q - q0).abs());
        }
        if fall_reason.is_none() {
            fall_reason = if !world.is_finite() {
                Some("not_finite".into())
            } else if h < 0.8 * start_h {
                Some("torso_drop".into())
            } else {
                world.non_foot_link_on_ground().map(|l| format!("contact:{}", robot.model.links[l].name))
            };
        }
    }
    let elapsed = t0.elapsed().as_secs_f64();
    Ok(StandReport {
        robot: robot.name().to_string(),
        seconds,
        fell: fall_reason.is_some(),
        fall_reason,
        min_torso_height_m: min_h,
        max_abs_joint_err_rad: max_err,
        sim_steps_per_s: steps as f64 / elapsed.max(1e-9),
    })
}

/// What `ictrl bench sim` reports.
#[derive(Debug, Clone, Serialize)]
pub struct SimBench {
    pub robot: String,
    pub envs: usize,
    pub threads: usize,
    /// Physics steps taken, over all worlds.
    pub steps: u64,
    /// Physics steps per second over all worlds.
    pub sim_steps_per_s: f64,
    pub sim_steps_per_s_per_core: f64,
}

/// Steps `envs` standing worlds in parallel (rayon, all cores) for about `seconds` of wall time, or, with
/// `steps`, exactly that many steps each (the same work whatever the machine's load, for instruction counts).
pub fn bench_sim(template: &Arc<RobotTemplate>, envs: usize, seconds: f64, steps: Option<u64>) -> Result<SimBench> {
    let mut worlds = (0..envs.max(1)).map(|_| standing_world(template)).collect::<Result<Vec<_>>>()?;
    let threads = rayon::current_num_threads().min(worlds.len());
    let chunk = 60; // steps between clock checks
    let t0 = Instant::now();
    let mut per_world: u64 = 0;
    loop {
        let n = match steps {
            Some(total) => chunk.min(total - per_world),
            None if t0.elapsed().as_secs_f64() < seconds => chunk,
            None => 0,
        };
        if n == 0 {
            break;
        }
        worlds.par_iter_mut().for_each(|w| {
            for _ in 0..n {
                w.step();
            }
        });
        per_world += n;
    }
    let total = per_world * worlds.len() as u64;
    let rate = total as f64 / t0.elapsed().as_secs_f64();
    Ok(SimBench {
        robot: template.robot.name().to_string(),
        envs: worlds.len(),
        threads,
        steps: total,
        sim_steps_per_s: rate,
        sim_steps_per_s_per_core: rate / threads.max(1) as f64,
    })
}
