//! `ictrl robots`: the robot list.

use anyhow::Result;
use ictrl_robots::{DataDir, Robot, robot_names};

use crate::views::RobotSummary;

pub fn run(data: &DataDir, json: bool) -> Result<()> {
    let robots = robot_names().into_iter().map(|n| Robot::load(data, n)).collect::<Result<Vec<_>, _>>()?;
    if json {
        return super::print_json(&robots.iter().map(RobotSummary::from).collect::<Vec<_>>());
    }
    println!("{:<8} {:<12} {:>4} {:>9} {:>9} {:>6}", "name", "robot", "dof", "mass kg", "height m", "scale");
    for r in &robots {
        println!(
            "{:<8} {:<12} {:>4} {:>9.2} {:>9.2} {:>6.2}",
            r.name(),
            r.config.display_name,
            r.dof(),
            r.model.total_mass_kg(),
            r.height_m(),
            r.config.scale
        );
    }
    Ok(())
}
