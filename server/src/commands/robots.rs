//! `ictrl robots`: the robot list.

use anyhow::Result;
use ictrl_robots::{DataDir, JointGroup, Robot, robot_names};
use serde_json::{Value, json};

/// The JSON summary of one robot (also served by the API).
pub fn robot_summary(robot: &Robot) -> Value {
    let groups: serde_json::Map<String, Value> =
        JointGroup::ALL.iter().map(|g| (g.as_str().to_string(), json!(robot.group_joints(*g)))).collect();
    json!({
        "name": robot.name(),
        "display_name": robot.config.display_name,
        "dof": robot.dof(),
        "mass_kg": robot.model.total_mass_kg(),
        "height_m": robot.height_m(),
        "scale": robot.config.scale,
        "groups": groups,
        "paper": robot.config.paper,
    })
}

pub fn run(data: &DataDir, json: bool) -> Result<()> {
    let robots = robot_names().into_iter().map(|n| Robot::load(data, n)).collect::<Result<Vec<_>, _>>()?;
    if json {
        return super::print_json(&robots.iter().map(robot_summary).collect::<Vec<_>>());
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
