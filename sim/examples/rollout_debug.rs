//! Prints a zero-residual rollout step by step: `cargo run -p ictrl-sim --example rollout_debug -- h1 cmu_07_01`.

use std::sync::Arc;

use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{KinematicConfig, KinematicRetargeter, Retargeter};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{EnvConfig, ImitationEnv, Track};
use ictrl_sim::physics::RobotTemplate;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "h1".into());
    let motion = args.next().unwrap_or_else(|| "cmu_07_01".into());
    let data = DataDir::resolve(None)?;
    let robot = Arc::new(Robot::load(&data, &name)?);
    let lib = MotionLibrary::load(&data.motions_dir())?;
    let mut reference = KinematicRetargeter::new(KinematicConfig::default()).retarget(&robot, &lib.load_clip(&motion)?)?;
    reference.motion_id = motion.clone();
    let track = Arc::new(Track::from_reference(&robot, &reference)?);
    let t = Arc::new(RobotTemplate::new(robot.clone())?);
    let mut env = ImitationEnv::new(t, EnvConfig::evaluation())?;
    env.reset(track.clone(), 0, 0)?;
    let zero = vec![0.0f32; robot.dof()];
    while !env.is_done() {
        let s = env.step(&zero)?;
        let w = env.world().expect("world");
        let f = &track.frames[s.info.frame];
        let poses = w.link_poses();
        println!(
            "frame {:>3} torso z {:.3} (ref {:.3}) root dev {:.3} rot {:>5.1}° contacts {:?} ref {:?} other {:?} r {:.2}",
            s.info.frame,
            poses[robot.torso_link].translation.z,
            f.torso_pose_world.translation.z,
            s.info.errors.root_pos_dist_m,
            s.info.errors.root_rot_dist_deg,
            w.foot_contacts().map(|c| c.in_contact),
            f.contacts,
            w.non_foot_link_on_ground().map(|l| robot.model.links[l].name.clone()),
            s.reward
        );
    }
    println!("{:?}", env.report());
    Ok(())
}
