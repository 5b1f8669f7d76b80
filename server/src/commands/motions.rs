//! `ictrl motions`: the motion library, filtered and searched; `ictrl motions add|remove`: the user's own clips.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use ictrl_motions::import::ImportOptions;
use ictrl_motions::user::{self, MAX_BVH_BYTES, NewMotion};
use ictrl_motions::{MotionEntry, MotionFilter, MotionLibrary, SignedAxis};
use ictrl_robots::{DataDir, Robot, robot_names};
use serde_json::json;

use crate::cli::{MotionsAction, MotionsArgs};
use crate::references::ReferenceStore;
use crate::views::MotionSummary;

pub fn run(data: &DataDir, args: &MotionsArgs) -> Result<()> {
    match &args.action {
        Some(MotionsAction::Add { file, text, category, unit_m, up, skip_first_frame, no_retarget, json }) => {
            let up = match up {
                Some(text) => Some(SignedAxis::parse(text).with_context(|| {
                    format!("--up must be one of x, y, z, -x, -y, -z, got '{text}'")
                })?),
                None => None,
            };
            let options = ImportOptions { unit_m: *unit_m, up, skip_first_frame: *skip_first_frame };
            let new = NewMotion {
                file_name: file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                text: text.clone(),
                category: category.clone(),
                options,
            };
            add(data, file, &new, !*no_retarget, *json)
        }
        Some(MotionsAction::Remove { id }) => {
            let lib = MotionLibrary::from_data(data)?;
            let removed = user::remove(&lib, id)?;
            println!("removed {} ({})", removed.id, removed.file);
            Ok(())
        }
        None => list(data, args),
    }
}

fn list(data: &DataDir, args: &MotionsArgs) -> Result<()> {
    let lib = MotionLibrary::from_data(data)?;
    let entries: Vec<&MotionEntry> =
        lib.find(&MotionFilter {
            search: args.search.as_deref(),
            category: args.category.as_deref(),
            user: args.user.then_some(true),
            ..Default::default()
        })?;
    if args.json {
        return super::print_json(&entries.iter().map(|e| MotionSummary::from(*e)).collect::<Vec<_>>());
    }
    for e in entries {
        let text = e.texts.first().map(String::as_str).unwrap_or("");
        let mark = if e.user { " (yours)" } else { "" };
        println!("{:<12} {:<9} {:>6.1} s  {text}{mark}", e.id, e.category, e.duration_s);
    }
    Ok(())
}

fn add(data: &DataDir, file: &Path, new: &NewMotion, retarget: bool, as_json: bool) -> Result<()> {
    let size = std::fs::metadata(file).with_context(|| format!("reading {}", file.display()))?.len();
    if size > MAX_BVH_BYTES as u64 {
        bail!("{} is {size} bytes, more than the limit of {MAX_BVH_BYTES}", file.display());
    }
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let lib = MotionLibrary::from_data(data)?;
    let added = user::add(&lib, &bytes, new)?;
    let id = added.entry.id.clone();
    let mut reports = Vec::new();
    if retarget {
        let store = ReferenceStore::new(Arc::new(MotionLibrary::from_data(data)?))?;
        for name in robot_names() {
            let robot = Robot::load(data, name)?;
            reports.push(match store.get(&robot, &id) {
                Ok(loaded) => json!({ "robot": name, "report": loaded.report }),
                Err(e) => json!({ "robot": name, "error": format!("{e:#}") }),
            });
        }
    }
    if as_json {
        return super::print_json(&json!({ "motion": added.entry, "import": added.import, "retarget": reports }));
    }
    let s = &added.import.settings;
    println!("added {id} ({:.1} s, {} frames at {} fps) to {}", added.entry.duration_s, added.entry.frames, added.entry.fps,
        lib.user_dir().map(|d| d.display().to_string()).unwrap_or_default());
    println!(
        "  read as: {} names, up {}, left {}, unit {} ({} m; head {:.2} m above the feet), frame 0 {}",
        s.naming, s.axes.up, s.axes.left, added.import.unit, s.unit_m, added.import.head_height_m, added.import.first_frame
    );
    for r in &reports {
        let robot = r["robot"].as_str().unwrap_or("");
        match r.get("report") {
            Some(rep) => println!(
                "  {robot:<6} limb error mean {:.2}° max {:.1}°, joint-limit violations {}, foot penetration {:.1} mm",
                rep["limb_error_mean_deg"].as_f64().unwrap_or(f64::NAN),
                rep["limb_error_max_deg"].as_f64().unwrap_or(f64::NAN),
                rep["joint_limit_violations"],
                rep["max_foot_penetration_m"].as_f64().unwrap_or(f64::NAN) * 1e3,
            ),
            None => println!("  {robot:<6} retargeting failed: {}", r["error"].as_str().unwrap_or("")),
        }
    }
    Ok(())
}
