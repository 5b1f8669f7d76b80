//! `ictrl rollout`: one evaluation episode of a policy on a motion, with the DESIGN.md §9 metrics.

use std::sync::Arc;

use std::path::Path;

use anyhow::{Context, Result};
use ictrl_motions::MotionLibrary;
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{
    Delta, EnvConfig, ImitationEnv, Policy, RolloutReport, StepOutput, TerrainKind, Track, ZeroPolicy, delta_for,
};
use ictrl_sim::physics::RobotTemplate;
use serde_json::json;

use crate::cli::{DeltaArgs, RolloutArgs};
use crate::recording::{Recorder, Sink};
use crate::references::ReferenceStore;

impl DeltaArgs {
    /// δ from the command line (paper defaults for groups not given; `inf` for unbounded).
    pub fn delta(&self) -> Result<Delta> {
        self.over(ictrl_sim::env::PAPER_DELTA_DEG)
    }

    /// δ from the command line, `base` for the groups not given.
    pub fn over(&self, base: Delta) -> Result<Delta> {
        let d = Delta {
            legs_deg: self.delta_legs.unwrap_or(base.legs_deg),
            torso_deg: self.delta_torso.unwrap_or(base.torso_deg),
            arms_deg: self.delta_arms.unwrap_or(base.arms_deg),
        };
        d.validate()?;
        Ok(d)
    }
}

/// The policy named on the command line: `zero` or a checkpoint directory.
pub fn load_policy(spec: &str, robot: &Robot) -> Result<Box<dyn Policy>> {
    if spec == "zero" {
        return Ok(Box::new(ZeroPolicy { dof: robot.dof() }));
    }
    crate::policies::load_checkpoint_policy(std::path::Path::new(spec), robot)
}

/// Plays one evaluation episode as the arguments say; `each_step` sees every step (for recording).
fn episode(
    data: &DataDir,
    args: &RolloutArgs,
    mut each_step: impl FnMut(&Robot, &Track, &ImitationEnv, &StepOutput) -> Result<()>,
) -> Result<(RolloutReport, String)> {
    let robot = Arc::new(Robot::load(data, &args.robot)?);
    let template = Arc::new(RobotTemplate::new(robot.clone())?);
    let store = ReferenceStore::new(Arc::new(MotionLibrary::from_data(data)?))?;
    let loaded = store.get(&robot, &args.motion)?;
    let mut policy = load_policy(&args.policy, &robot)?;
    let config = EnvConfig {
        // The policy's own δ for the groups not given (an unbounded policy stays unbounded).
        delta: args.delta.over(delta_for(None, policy.as_ref()))?,
        eval_noise_deg: args.noise_deg,
        terrain: args.terrain,
        ..EnvConfig::evaluation()
    }
    .for_policy(policy.as_ref());
    let mut env = ImitationEnv::new(template, config)?;
    let mut obs = env.reset(loaded.track.clone(), 0, args.seed)?.actor_obs;
    while !env.is_done() {
        let u = policy.act(&obs);
        let out = env.step(&u)?;
        each_step(&robot, &loaded.track, &env, &out)?;
        obs = out.actor_obs;
    }
    Ok((env.report(), policy.name().to_string()))
}

/// `ictrl record`: one episode written as a rerun recording (both robots, the human, the scalars).
pub fn record(data: &DataDir, args: &RolloutArgs, path: &Path) -> Result<()> {
    let lib = MotionLibrary::from_data(data)?;
    let human = lib.load_clip(&args.motion)?;
    let robot = Robot::load(data, &args.robot)?;
    // Fail on a bad policy before the file exists.
    load_policy(&args.policy, &robot)?;
    let title = format!("{} {} {}", args.robot, args.motion, args.policy);
    let recorder = Recorder::new(&robot, Sink::File(path), &title)?;
    let (r, policy) = episode(data, args, |robot, track, env, out| {
        let world = env.world().context("no physics world")?;
        recorder.rollout_step(robot, track, out.info.frame, &world.link_poses(), Some(&human), &out.terms, &out.info.errors)
    })?;
    recorder.finish()?;
    let entities = crate::recording::entity_paths(path)?;
    let out = json!({"robot": r.robot, "motion": r.motion, "policy": policy, "frames": r.frames, "fell": r.fell,
        "success": r.success, "style_dist_m": r.style_dist_m, "root_pos_dist_m": r.root_pos_dist_m,
        "root_rot_dist_deg": r.root_rot_dist_deg, "root_ahead_m": r.root_ahead_m, "root_left_m": r.root_left_m,
        "end": r.end, "rrd": path, "entities": entities.len()});
    if args.json {
        return super::print_json(&out);
    }
    println!(
        "wrote {} ({} frames, {}; read back: {} entities; open it with `rerun {}`)",
        path.display(),
        r.frames,
        r.end,
        entities.len(),
        path.display()
    );
    Ok(())
}

pub fn run(data: &DataDir, args: &RolloutArgs) -> Result<()> {
    let (r, policy) = episode(data, args, |_, _, _, _| Ok(()))?;
    let out = json!({
        "robot": r.robot, "motion": r.motion, "policy": policy, "frames": r.frames, "fell": r.fell,
        "success": r.success, "style_dist_m": r.style_dist_m, "root_pos_dist_m": r.root_pos_dist_m,
        "root_rot_dist_deg": r.root_rot_dist_deg, "root_ahead_m": r.root_ahead_m, "root_left_m": r.root_left_m,
        "reward_mean": r.reward_mean, "reward_terms": r.reward_terms,
        "end": r.end,
    });
    if args.json {
        return super::print_json(&out);
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// Parses `flat` or `rough`.
pub fn parse_terrain(s: &str) -> Result<TerrainKind, String> {
    match s {
        "flat" => Ok(TerrainKind::Flat),
        "rough" => Ok(TerrainKind::Rough),
        _ => Err(format!("terrain must be 'flat' or 'rough', got '{s}'")),
    }
}
