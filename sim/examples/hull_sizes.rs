//! Collision hulls of every robot: how many vertices rapier works with, feet and other links apart.
//! `cargo run --release -p ictrl-sim --example hull_sizes`

use std::sync::Arc;

use ictrl_robots::{DataDir, Robot, robot_names};
use ictrl_sim::physics::{IndexedHull, RobotTemplate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = DataDir::resolve(None)?;
    for name in robot_names() {
        let t = RobotTemplate::new(Arc::new(Robot::load(&data, name)?))?;
        let (mut feet, mut other, mut hulls) = (0, 0, 0);
        for b in &t.bodies {
            for (shape, _) in &b.shapes {
                let hull = shape.as_shape::<IndexedHull>().map(IndexedHull::hull).or_else(|| shape.as_convex_polyhedron());
                if let Some(hull) = hull {
                    hulls += 1;
                    *if b.is_foot { &mut feet } else { &mut other } += hull.points().len();
                }
            }
        }
        println!("{name}: {} bodies, {hulls} hulls, {feet} vertices on the feet, {other} on other links", t.bodies.len());
    }
    Ok(())
}
