//! `ictrl stand`: does PD hold the robot up in its default pose?

use std::sync::Arc;

use anyhow::Result;
use ictrl_robots::DataDir;
use ictrl_sim::physics::RobotTemplate;

use crate::cli::StandArgs;

pub fn run(data: &DataDir, args: &StandArgs) -> Result<()> {
    let seconds = super::positive("seconds", args.seconds)?;
    let robot = super::load_robot(data, &args.robot, &args.solver)?;
    let template = Arc::new(RobotTemplate::new(robot)?);
    let report = ictrl_sim::stand(&template, seconds)?;
    if args.json {
        return super::print_json(&report);
    }
    println!(
        "{}: {} after {:.1} s; lowest torso {:.3} m; largest joint error {:.4} rad; {:.0} physics steps/s",
        report.robot,
        report.fall_reason.as_deref().map_or("standing".to_string(), |r| format!("FELL ({r})")),
        report.seconds,
        report.min_torso_height_m,
        report.max_abs_joint_err_rad,
        report.sim_steps_per_s
    );
    Ok(())
}
