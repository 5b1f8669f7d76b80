//! Prints a policy's evaluation rollout step by step (torso height, root deviation, contacts, what touched
//! the ground): `cargo run --release -p ictrl-learn --example policy_debug -- RUN_DIR bruce cmu_07_01`.

use std::sync::Arc;

use ictrl_learn::CheckpointPolicy;
use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{KinematicConfig, KinematicRetargeter, Retargeter};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{EnvConfig, ImitationEnv, Policy, Track};
use ictrl_sim::physics::RobotTemplate;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or("usage: policy_debug RUN_DIR [robot] [motion]")?;
    let name = args.next().unwrap_or_else(|| "bruce".into());
    let motion = args.next().unwrap_or_else(|| "cmu_07_01".into());
    let data = DataDir::resolve(None)?;
    let robot = Arc::new(Robot::load(&data, &name)?);
    let lib = MotionLibrary::load(&data.motions_dir())?;
    let mut reference = KinematicRetargeter::new(KinematicConfig::default()).retarget(&robot, &lib.load_clip(&motion)?)?;
    reference.motion_id = motion.clone();
    let track = Arc::new(Track::from_reference(&robot, &reference)?);
    let mut policy = CheckpointPolicy::load(&dir)?;
    // As `ictrl eval` plays it: its own δ, observation, action and the physics it was trained in.
    let config = EnvConfig { delta: policy.config().delta, ..EnvConfig::evaluation() }.for_policy(&policy);
    let mut env = ImitationEnv::new(Arc::new(RobotTemplate::new(robot.clone())?), config)?;
    let mut obs = env.reset(track.clone(), 0, 0)?.actor_obs;
    while !env.is_done() {
        let u = policy.act(&obs);
        let s = env.step(&u)?;
        obs = s.actor_obs.clone();
        let w = env.world().ok_or("no world")?;
        let f = &track.frames[s.info.frame];
        let poses = w.link_poses();
        let max_res = s.info.residual_rad.iter().fold(0.0f64, |m, r| m.max(r.abs())).to_degrees();
        println!(
            "frame {:>3} torso z {:.3} (ref {:.3}) root dev {:.3} rot {:>5.1}° contacts {:?} ref {:?} other {:?} |res| max {:>4.1}° r {:.2}",
            s.info.frame,
            poses[robot.torso_link].translation.z,
            f.torso_pose_world.translation.z,
            s.info.errors.root_pos_dist_m,
            s.info.errors.root_rot_dist_deg,
            w.foot_contacts().map(|c| c.in_contact),
            f.contacts,
            w.non_foot_link_on_ground().map(|l| robot.model.links[l].name.clone()),
            max_res,
            s.reward
        );
    }
    println!("{:?}", env.report());
    Ok(())
}
