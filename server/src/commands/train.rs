//! `ictrl train` and `ictrl eval`: PPO training with APS, and DESIGN.md §9 evaluation.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use ictrl_learn::{EvalOptions, TrainOptions};
use ictrl_motions::{MotionChoice, MotionLibrary, SelectError};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{EnvConfig, Track};

use crate::cli::{EvalArgs, MotionSelection, TrainArgs};
use crate::references::ReferenceStore;

/// Motion ids chosen on the command line.
pub fn motion_ids(lib: &MotionLibrary, sel: &MotionSelection) -> Result<Vec<String>> {
    let choice = if sel.all {
        MotionChoice::All
    } else if let Some(c) = &sel.category {
        MotionChoice::Category(c.clone())
    } else if let Some(list) = &sel.motions {
        MotionChoice::Ids(list.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect())
    } else {
        bail!("choose motions with --motions ID,ID, --category C or --all");
    };
    let mut ids = lib.select(&choice).map_err(|e| match e {
        SelectError::UnknownMotion(_) => anyhow::anyhow!("{e} (see `ictrl motions`)"),
        _ => e.into(),
    })?;
    if let Some(list) = &sel.exclude {
        for id in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            if lib.get(id).is_none() {
                bail!("--exclude: unknown motion '{id}' (see `ictrl motions`)");
            }
            ids.retain(|m| m != id);
        }
        if ids.is_empty() {
            bail!("--exclude leaves no motions");
        }
    }
    Ok(ids)
}

/// Retargeted tracks for `ids` on `robot`.
pub fn tracks(data: &DataDir, robot: &Robot, ids: &[String]) -> Result<Vec<Arc<Track>>> {
    let store = ReferenceStore::new(Arc::new(MotionLibrary::from_data(data)?))?;
    ids.iter().map(|id| Ok(store.get(robot, id)?.track.clone())).collect()
}

/// Raises `flag` on Ctrl-C (the trainer then checkpoints and stops).
fn cancel_on_ctrl_c() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond Ctrl-C: exiting without waiting for the checkpoint");
            std::process::exit(130);
        }
        eprintln!("\nCtrl-C: writing a checkpoint, then stopping (press again to exit at once)");
    })
    .context("installing the Ctrl-C handler")?;
    Ok(flag)
}

pub fn train(data: &DataDir, args: &TrainArgs) -> Result<()> {
    let robot = Robot::load(data, &args.robot)?;
    let lib = MotionLibrary::from_data(data)?;
    let ids = motion_ids(&lib, &args.motions)?;
    if let Some(m) = args.minutes {
        super::positive("minutes", m)?;
    }
    let has_checkpoint = ictrl_learn::checkpoint::read_latest(&args.out)?.is_some();
    if args.resume && args.out.is_dir() && !has_checkpoint {
        eprintln!("{} has no checkpoint yet (the run stopped before its first): starting it again", args.out.display());
    }
    let saved = if args.resume && has_checkpoint { Some(ictrl_learn::checkpoint::load(&args.out)?.config) } else { None };
    let options = TrainOptions::try_from(args)?;
    let config = options.resolve(&ids, Some(data.root().to_path_buf()), saved.as_ref())?;
    if saved.is_some() {
        let kept = options.kept_on_resume(&ids, &config);
        if !kept.is_empty() {
            eprintln!("resuming {}: the run keeps its own settings where this call's differ:", args.out.display());
            for line in kept {
                eprintln!("  {line}");
            }
        }
    }
    eprintln!("retargeting {} motion(s) onto {} ...", ids.len(), robot.name());
    let tracks = tracks(data, &robot, &ids)?;
    let cancel = cancel_on_ctrl_c()?;
    let out = &args.out;
    let summary = ictrl_learn::train(config, tracks, out, args.resume, cancel, |log| {
        let m = &log.metrics;
        let get = |k: &str| m.get(k).copied().unwrap_or(f64::NAN);
        eprintln!(
            "iter {:>5}  steps {:>9}  {:>7.0} s  SPS {:>6.0}  return {:>8.2}  reward/step {:>6.3}  living {:>4.2}  success {:>4.2}{}",
            log.iteration,
            log.global_step,
            log.time_s,
            get("charts/SPS"),
            get("charts/episodic_return"),
            get("reward/total"),
            get("train/living_rate"),
            get("train/success_rate"),
            log.checkpoint.as_ref().map(|c| format!("  checkpoint {}", c.display())).unwrap_or_default(),
        );
    })?;
    eprintln!(
        "stopped ({:?}) after {} iterations, {} env steps; latest checkpoint {}; metrics in {}",
        summary.stop,
        summary.iterations,
        summary.global_step,
        summary.checkpoint.as_ref().map(|c| c.display().to_string()).unwrap_or_else(|| "none".into()),
        out.join(ictrl_learn::METRICS_FILE).display()
    );
    Ok(())
}

pub fn eval(data: &DataDir, args: &EvalArgs) -> Result<()> {
    let robot = Robot::load(data, &args.robot)?;
    let lib = MotionLibrary::from_data(data)?;
    let ids = motion_ids(&lib, &args.motions)?;
    let noise: Vec<f64> = args
        .noise_deg
        .split(',')
        .map(|s| s.trim().parse::<f64>().with_context(|| format!("--noise-deg: '{s}' is not a number")))
        .collect::<Result<_>>()?;
    let policy = args.checkpoint.as_deref().map(ictrl_learn::CheckpointPolicy::load).transpose()?;
    let options = EvalOptions {
        env: EnvConfig {
            // A checkpoint is evaluated with its own δ for the groups not given on the command line.
            delta: args.delta.over(policy.as_ref().map_or(ictrl_sim::env::PAPER_DELTA_DEG, |p| p.config().delta))?,
            terrain: args.terrain,
            solver: args.solver.over(robot.config.solver())?,
            ..EnvConfig::evaluation()
        },
        episodes: args.episodes,
        noise_deg: noise,
        seed: args.seed,
    };
    options.validate()?;
    let tracks = tracks(data, &robot, &ids)?;
    let report = match (&policy, args.baseline.as_deref()) {
        (Some(policy), None) => ictrl_learn::evaluate_policy(policy, &tracks, &options, Some(data.root()))?,
        (None, Some("zero")) => ictrl_learn::evaluate_zero(robot.name(), &tracks, &options, Some(data.root()))?,
        (None, Some(b)) => bail!("unknown baseline '{b}' (only 'zero')"),
        _ => bail!("give exactly one of --checkpoint DIR or --baseline zero"),
    };
    if let Some(path) = &args.out {
        write_json(path, &report)?;
    }
    if args.json {
        return super::print_json(&report);
    }
    let line = |label: &str, m: &ictrl_sim::env::MetricsSummary| {
        println!(
            "{label}: living {:>5.1} %  success {:>5.1} %  style {:.3} m  root {:.3} m (ahead {:+.3})  root rot {:>4.1}°  {:>6.1} steps  ({} rollouts)",
            100.0 * m.living_rate,
            100.0 * m.success_rate,
            m.style_dist_m,
            m.root_pos_dist_m,
            m.root_ahead_m,
            m.root_rot_dist_deg,
            m.frames_mean,
            m.rollouts
        );
    };
    for level in &report.levels {
        let categories = by_category(&lib, &level.motions);
        if categories.len() > 1 {
            for (category, summary) in &categories {
                line(&format!("σ = {:>4.1}°  {category:<10}", level.noise_deg), summary);
            }
        }
        line(&format!("σ = {:>4.1}°  {:<10}", level.noise_deg, "all"), &level.mean);
    }
    Ok(())
}

/// The rollouts of each motion category (sorted by name), summarised together.
fn by_category(
    lib: &MotionLibrary,
    motions: &[ictrl_learn::MotionEval],
) -> Vec<(String, ictrl_sim::env::MetricsSummary)> {
    let mut groups: std::collections::BTreeMap<String, Vec<ictrl_sim::env::RolloutReport>> = Default::default();
    for m in motions {
        let category = lib.get(&m.motion).map_or_else(|| "other".to_string(), |e| e.category.clone());
        groups.entry(category).or_default().extend(m.rollouts.iter().cloned());
    }
    groups.into_iter().map(|(c, r)| (c, ictrl_sim::env::MetricsSummary::of(&r))).collect()
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_vec_pretty(value)?).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
