//! `ictrl rollout`: one evaluation episode of a policy on a motion, with the SPEC §9 metrics.

use std::sync::Arc;

use anyhow::Result;
use ictrl_motions::MotionLibrary;
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{Delta, EnvConfig, ImitationEnv, Policy, TerrainKind, ZeroPolicy};
use ictrl_sim::physics::RobotTemplate;
use serde_json::json;

use crate::cli::{DeltaArgs, RolloutArgs};
use crate::references::ReferenceStore;

impl DeltaArgs {
    /// δ from the command line (paper defaults for groups not given; `inf` for unbounded).
    pub fn delta(&self) -> Result<Delta> {
        let d = Delta {
            legs_deg: self.delta_legs.unwrap_or(ictrl_sim::env::PAPER_DELTA_DEG.legs_deg),
            torso_deg: self.delta_torso.unwrap_or(ictrl_sim::env::PAPER_DELTA_DEG.torso_deg),
            arms_deg: self.delta_arms.unwrap_or(ictrl_sim::env::PAPER_DELTA_DEG.arms_deg),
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

pub fn run(data: &DataDir, args: &RolloutArgs) -> Result<()> {
    let robot = Arc::new(Robot::load(data, &args.robot)?);
    let template = Arc::new(RobotTemplate::new(robot.clone())?);
    let store = ReferenceStore::new(Arc::new(MotionLibrary::load(&data.motions_dir())?))?;
    let loaded = store.get(&robot, &args.motion)?;
    let mut policy = load_policy(&args.policy, &robot)?;
    let config = EnvConfig {
        delta: args.delta.delta()?,
        eval_noise_deg: args.noise_deg,
        terrain: args.terrain,
        ..EnvConfig::evaluation()
    };
    let mut env = ImitationEnv::new(template, config)?;
    let mut obs = env.reset(loaded.track.clone(), 0, args.seed)?.actor_obs;
    while !env.is_done() {
        let u = policy.act(&obs);
        obs = env.step(&u)?.actor_obs;
    }
    let r = env.report();
    let out = json!({
        "robot": r.robot, "motion": r.motion, "policy": policy.name(), "frames": r.frames, "fell": r.fell,
        "success": r.success, "style_dist_m": r.style_dist_m, "root_pos_dist_m": r.root_pos_dist_m,
        "root_rot_dist_deg": r.root_rot_dist_deg, "reward_mean": r.reward_mean, "reward_terms": r.reward_terms,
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
