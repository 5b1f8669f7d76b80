//! Prints torso height, contacts and joint errors over a standing run: `cargo run -p ictrl-sim --example stand_debug -- bruce`.

use std::sync::Arc;

use ictrl_robots::{DataDir, Robot};
use ictrl_sim::physics::RobotTemplate;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "h1".into());
    let robot = Arc::new(Robot::load(&DataDir::resolve(None)?, &name)?);
    let t = Arc::new(RobotTemplate::new(robot.clone())?);
    let mut w = ictrl_sim::standing_world(&t)?;
    for step in 0..1200 {
        w.step();
        if step % 60 == 0 || (w.non_foot_ground_contact() && step % 10 == 0) {
            let poses = w.link_poses();
            let q = w.q();
            let (ji, err) = q.iter().zip(&robot.default_q_rad).map(|(a, b)| (a - b).abs()).enumerate()
                .fold((0, 0.0), |acc, (i, e)| if e > acc.1 { (i, e) } else { acc });
            let rp = w.root_pose();
            println!(
                "t={:.2} torso z {:.3} root {:.3} {:.3} {:.3} tilt {:.3} feet {:?} other {:?} worst joint {} {:.3}",
                step as f64 / 120.0,
                poses[robot.torso_link].translation.z,
                rp.translation.x, rp.translation.y, rp.translation.z,
                rp.rotation.angle(),
                w.foot_contacts().map(|c| (c.in_contact, c.force_n.round())),
                w.non_foot_link_on_ground().map(|l| robot.model.links[l].name.clone()),
                robot.model.joints[ji].name, err
            );
        }
    }
    Ok(())
}
