//! Prints every link's world position in the default pose: `cargo run -p ictrl-robots --example fk_dump -- h1`.

use ictrl_robots::{DataDir, Robot};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "h1".into());
    let robot = Robot::load(&DataDir::resolve(None)?, &name)?;
    let root = robot.standing_root();
    let poses = robot.model.forward_kinematics(&root, &robot.default_q_rad);
    for (link, pose) in robot.model.links.iter().zip(&poses) {
        let p = pose.translation.vector;
        let lo = link.collisions.iter().map(|c| c.geometry.min_z(&(pose * c.origin))).fold(f64::INFINITY, f64::min);
        println!("{:<28} {:>7.3} {:>7.3} {:>7.3}  lowest collision z {:>7.3}  {:?}", link.name, p.x, p.y, p.z, lo, link.motion);
    }
    let com = robot.model.center_of_mass(&poses);
    let lf = poses[robot.left_foot_link].translation.vector;
    let rf = poses[robot.right_foot_link].translation.vector;
    println!("COM {:.3} {:.3} {:.3}; feet {:.3} {:.3} {:.3} / {:.3} {:.3} {:.3}", com.x, com.y, com.z, lf.x, lf.y, lf.z, rf.x, rf.y, rf.z);
    for (j, g) in robot.model.joints.iter().zip(&robot.gains) {
        println!("{:<28} kp {:>8.1} kd {:>7.2} effort {:>6.1}", j.name, g.kp, g.kd, j.effort_nm);
    }
    Ok(())
}
