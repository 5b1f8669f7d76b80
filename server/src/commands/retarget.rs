//! `ictrl retarget` and `ictrl bench retarget`: human clips onto robots, with quality figures.

use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{KinematicConfig, KinematicRetargeter, Retargeter};
use ictrl_robots::{DataDir, Robot};
use serde_json::json;

pub fn run(
    data: &DataDir,
    robot: &str,
    motion: &str,
    out: Option<&std::path::Path>,
    rrd: Option<&std::path::Path>,
    json: bool,
) -> Result<()> {
    let robot = Robot::load(data, robot)?;
    let library = MotionLibrary::from_data(data)?;
    let human = library.load_clip(motion)?;
    let retargeter = KinematicRetargeter::new(KinematicConfig::default());
    let t0 = Instant::now();
    let reference = retargeter.retarget(&robot, &human)?;
    let seconds = t0.elapsed().as_secs_f64();
    let report = ictrl_motions::retarget::evaluate(&robot, &human, &reference, seconds)?;
    if let Some(path) = out {
        let mut reference = reference.clone();
        reference.motion_id = motion.to_string();
        std::fs::write(path, serde_json::to_vec(&reference)?).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = rrd {
        // The robot's reference and the human skeleton (scaled like the root), side by side in rerun: the
        // human is shifted sideways by one robot height so both can be judged by eye.
        let rec = crate::recording::Recorder::new(&robot, crate::recording::Sink::File(path), &format!("{} {motion}", robot.name()))?;
        let shift = nalgebra::Vector3::new(0.0, robot.height_m(), 0.0);
        for (i, f) in reference.frames.iter().enumerate() {
            let poses = robot.model.forward_kinematics(&f.root_pose_world(), &f.q_ref_rad);
            let Some(h) = human.frame(i) else { break };
            let positions: Vec<nalgebra::Vector3<f64>> = h.positions.iter().map(|p| p * robot.config.scale + shift).collect();
            rec.reference_frame(i, i as f64 / reference.fps, &poses, (&positions, human.parents()))?;
        }
        rec.finish()?;
    }
    let summary = json!({
        "robot": robot.name(),
        "motion": motion,
        "frames": reference.frames.len(),
        "fps": reference.fps,
        "limb_dir_err_deg_mean": report.limb_error_mean_deg,
        "limb_dir_err_deg_max": report.limb_error_max_deg,
        "joint_limit_violations": report.joint_limit_violations,
        "max_foot_penetration_m": report.max_foot_penetration_m,
        "foot_slide_m": report.foot_slide_total_m,
        "frames_per_s": reference.frames.len() as f64 / seconds.max(1e-9),
    });
    if json {
        return super::print_json(&summary);
    }
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

/// Retargets the whole library onto one robot on one core and reports frames per second.
pub fn bench(data: &DataDir, robot: &str, json: bool) -> Result<()> {
    super::bench::warn_if_debug();
    let robot = Arc::new(Robot::load(data, robot)?);
    let library = MotionLibrary::from_data(data)?;
    let clips = library.list().iter().map(|e| library.load_clip(&e.id)).collect::<Result<Vec<_>, _>>()?;
    let retargeter = KinematicRetargeter::new(KinematicConfig::default());
    let t0 = Instant::now();
    let mut frames = 0usize;
    for human in &clips {
        frames += retargeter.retarget(&robot, human)?.frames.len();
    }
    let seconds = t0.elapsed().as_secs_f64();
    let summary = json!({
        "robot": robot.name(),
        "clips": clips.len(),
        "frames": frames,
        "seconds": seconds,
        "frames_per_s_per_core": frames as f64 / seconds.max(1e-9),
    });
    if json {
        return super::print_json(&summary);
    }
    println!("{}: {} frames of {} clips in {seconds:.2} s: {:.0} frames/s on one core", robot.name(), frames, clips.len(), frames as f64 / seconds);
    Ok(())
}
