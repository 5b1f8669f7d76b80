//! Retargets every clip of the motion library onto every robot and prints the quality and speed per robot
//! (the table in `motions/src/retarget/mod.rs`):
//!
//! ```text
//! cargo run --release -p ictrl-motions --example retarget_bench [-- <robot> ...]
//! ```
//!
//! Speed counts the retargeting alone (not BVH parsing, not the quality evaluation), on one thread: frames per
//! second of wall time, and frames per CPU-second of this process (`/proc/self/stat`, 10 ms ticks), which is
//! the per-core figure when other jobs share the machine. Set `VERBOSE=1` for one line per clip,
//! `KINEMATIC_CONFIG='{"smoothness_weight": 0.2}'` (JSON) to change settings.

use std::time::Instant;

use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{KinematicRetargeter, Retargeter, evaluate};
use ictrl_robots::{DataDir, Robot, robot_names};

/// User + system CPU time of this process, seconds (Linux; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name in parentheses; utime and stime are fields 14 and 15 (1-based).
    let Some((_, rest)) = stat.rsplit_once(')') else {
        return 0.0;
    };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = DataDir::resolve(None)?;
    let library = MotionLibrary::load(&data.motions_dir())?;
    let verbose = std::env::var_os("VERBOSE").is_some();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let robots: Vec<String> = if args.is_empty() {
        robot_names().iter().map(|s| s.to_string()).collect()
    } else {
        args
    };
    let clips: Vec<_> = library
        .list()
        .iter()
        .map(|e| Ok((e.id.clone(), library.load_clip(&e.id)?)))
        .collect::<Result<_, ictrl_motions::LibraryError>>()?;
    let retargeter = match std::env::var("KINEMATIC_CONFIG") {
        Ok(json) => KinematicRetargeter::new(serde_json::from_str(&json)?),
        Err(_) => KinematicRetargeter::default(),
    };
    println!(
        "| robot | frames | limb error mean / max (°) | worst clip mean (°) | limit violations | max foot penetration (mm) | contact foot height (mm) | foot slide per contact, robot / human (mm) | frames/s wall | frames per CPU-s |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for name in &robots {
        let robot = Robot::load(&data, name)?;
        // Pass 1: retarget, timed.
        let (cpu0, wall0) = (cpu_seconds(), Instant::now());
        let mut references = Vec::with_capacity(clips.len());
        let mut clip_seconds = Vec::with_capacity(clips.len());
        for (id, human) in &clips {
            let start = Instant::now();
            let mut reference = retargeter.retarget(&robot, human)?;
            clip_seconds.push(start.elapsed().as_secs_f64());
            reference.motion_id = id.clone();
            references.push(reference);
        }
        let (wall, cpu) = (wall0.elapsed().as_secs_f64(), cpu_seconds() - cpu0);
        // Pass 2: measure.
        let (mut frames, mut err_sum, mut err_max, mut worst) =
            (0usize, 0.0, 0.0_f64, (0.0, String::new()));
        let (mut violations, mut pen, mut height_sum, mut slide, mut human_slide, mut phases) =
            (0, 0.0_f64, 0.0, 0.0, 0.0, 0);
        for (((id, human), reference), seconds) in clips.iter().zip(&references).zip(&clip_seconds)
        {
            let r = evaluate(&robot, human, reference, *seconds)?;
            if verbose {
                let limbs: Vec<String> = r
                    .limbs
                    .iter()
                    .map(|(k, v)| format!("{k} {:.1}", v.mean_deg))
                    .collect();
                println!(
                    "  {name} {id}: {} frames, limb {:.2}/{:.1}°, pen {:.2} mm, contact h {:.1} mm, slide {:.1} mm/contact (human {:.1}), {:.0} fps; {}",
                    r.num_frames,
                    r.limb_error_mean_deg,
                    r.limb_error_max_deg,
                    r.max_foot_penetration_m * 1e3,
                    r.contact_foot_height_mean_m * 1e3,
                    r.foot_slide_per_contact_m * 1e3,
                    r.human_foot_slide_total_m * 1e3 / r.contact_phases.max(1) as f64,
                    r.frames_per_s,
                    limbs.join(", ")
                );
            }
            frames += r.num_frames;
            err_sum += r.limb_error_mean_deg * r.num_frames as f64;
            err_max = err_max.max(r.limb_error_max_deg);
            if r.limb_error_mean_deg > worst.0 {
                worst = (r.limb_error_mean_deg, id.clone());
            }
            violations += r.joint_limit_violations;
            pen = pen.max(r.max_foot_penetration_m);
            height_sum += r.contact_foot_height_mean_m * r.num_frames as f64;
            slide += r.foot_slide_total_m;
            human_slide += r.human_foot_slide_total_m;
            phases += r.contact_phases;
        }
        println!(
            "| {name} | {frames} | {:.2} / {:.1} | {:.2} ({}) | {violations} | {:.3} | {:.1} | {:.1} / {:.1} | {:.0} | {:.0} |",
            err_sum / frames as f64,
            err_max,
            worst.0,
            worst.1,
            pen * 1e3,
            height_sum / frames as f64 * 1e3,
            slide / phases.max(1) as f64 * 1e3,
            human_slide / phases.max(1) as f64 * 1e3,
            frames as f64 / wall,
            if cpu > 0.0 {
                frames as f64 / cpu
            } else {
                f64::NAN
            },
        );
    }
    Ok(())
}
