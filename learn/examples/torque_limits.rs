//! How often a policy's joints work at their effort limits: plays each clip once from its first frame (the
//! evaluation's setting, σ = 0) and prints, per clip, the steps played, how it ended, the root's mean offset
//! along the reference's heading, and the share of policy steps at which each of the most-saturated joints
//! applied at least 99 % of its effort limit. A robot that runs slower than its clip while its ankles sit at
//! their limit is limited by its motors in this physics, not by what the policy has learned.
//!   cargo run --release -p ictrl-learn --example torque_limits -- CHECKPOINT ROBOT CLIP[,CLIP...] [JOINTS]
//! (JOINTS: how many joints to list per clip, default 4). Uses $ICTRL_DATA like `ictrl`.

use std::sync::Arc;

use ictrl_learn::CheckpointPolicy;
use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{KinematicConfig, KinematicRetargeter, Retargeter};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{EnvConfig, ImitationEnv, Policy, Track};
use ictrl_sim::physics::RobotTemplate;

/// A torque at or above this share of its joint's effort limit counts as at the limit.
const AT_LIMIT: f64 = 0.99;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let usage = "usage: torque_limits CHECKPOINT ROBOT CLIP[,CLIP...] [JOINTS]";
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or(usage)?;
    let name = args.next().ok_or(usage)?;
    let clips = args.next().ok_or(usage)?;
    let shown: usize = args.next().map_or(Ok(4), |s| s.parse().map_err(|e| format!("JOINTS: {e}")))?;
    let data = DataDir::resolve(None)?;
    let robot = Arc::new(Robot::load(&data, &name)?);
    let lib = MotionLibrary::load(&data.motions_dir())?;
    let mut policy = CheckpointPolicy::load(&dir)?;
    let template = Arc::new(RobotTemplate::new(robot.clone())?);
    let joints = &robot.model.joints;
    for motion in clips.split(',') {
        let mut reference =
            KinematicRetargeter::new(KinematicConfig::default()).retarget(&robot, &lib.load_clip(motion)?)?;
        reference.motion_id = motion.to_string();
        let track = Arc::new(Track::from_reference(&robot, &reference)?);
        // As `ictrl eval` plays it: its own δ, observation, action and the physics it was trained in.
        let config = EnvConfig { delta: policy.config().delta, ..EnvConfig::evaluation() }.for_policy(&policy);
        let mut env = ImitationEnv::new(template.clone(), config)?;
        let mut obs = env.reset(track, 0, 0)?.actor_obs;
        let mut at_limit = vec![0usize; joints.len()];
        let mut steps = 0usize;
        while !env.is_done() {
            let u = policy.act(&obs);
            obs = env.step(&u)?.actor_obs;
            let world = env.world().ok_or("no physics world")?;
            for ((n, tau), joint) in at_limit.iter_mut().zip(world.torques_nm()).zip(joints) {
                *n += usize::from(tau.abs() >= AT_LIMIT * joint.effort_nm);
            }
            steps += 1;
        }
        let r = env.report();
        let mut order: Vec<usize> = (0..joints.len()).collect();
        order.sort_by_key(|&j| std::cmp::Reverse(at_limit[j]));
        let cells: Vec<String> = order
            .iter()
            .take(shown)
            .map(|&j| {
                let share = 100.0 * at_limit[j] as f64 / steps.max(1) as f64;
                format!("{} ({:.0} N·m) {share:.0} %", joints[j].name, joints[j].effort_nm)
            })
            .collect();
        println!(
            "{motion}: {} steps, {}, root ahead {:+.3} m; at the effort limit: {}",
            r.frames,
            r.end,
            r.root_ahead_m,
            cells.join(", ")
        );
    }
    Ok(())
}
