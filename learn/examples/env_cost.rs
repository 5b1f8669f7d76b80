//! Times env reset and step for a robot: `cargo run -p ictrl-learn --example env_cost -- bruce`.
use std::sync::Arc;
use std::time::Instant;

use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{EnvConfig, ImitationEnv, Track, VecEnv};
use ictrl_sim::physics::RobotTemplate;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "bruce".into());
    let robot = Arc::new(Robot::load(&DataDir::resolve(None)?, &name)?);
    let t = Arc::new(RobotTemplate::new(robot.clone())?);
    let track = Arc::new(Track::standing(&robot, 2000, 1.0 / 60.0)?);
    let mut env = ImitationEnv::new(t.clone(), EnvConfig::default())?;
    let t0 = Instant::now();
    for s in 0..50 {
        env.reset(track.clone(), 0, s)?;
    }
    println!("reset: {:.2} ms", t0.elapsed().as_secs_f64() * 1e3 / 50.0);
    env.reset(track.clone(), 0, 1)?;
    let u = vec![0.0f32; robot.dof()];
    let t0 = Instant::now();
    let mut n = 0;
    for _ in 0..1000 {
        n += 1;
        if env.step(&u)?.done.is_some() {
            env.reset(track.clone(), 0, 1)?;
        }
    }
    println!("step (1 thread): {:.3} ms", t0.elapsed().as_secs_f64() * 1e3 / n as f64);
    let envs: Vec<_> = (0..32).map(|_| ImitationEnv::new(t.clone(), EnvConfig::default())).collect::<Result<_, _>>()?;
    let mut v = VecEnv::new(envs);
    for (i, e) in v.envs.iter_mut().enumerate() {
        e.reset(track.clone(), 0, i as u64)?;
    }
    let us = vec![0.0f32; 32 * robot.dof()];
    let t0 = Instant::now();
    let mut done = 0;
    for _ in 0..64 {
        for e in v.envs.iter_mut() {
            if e.step(&u)?.done.is_some() {
                done += 1;
                e.reset(track.clone(), 0, 3)?;
            }
        }
    }
    println!("sequential 32 envs: {:.0} env-steps/s ({done} dones)", 64.0 * 32.0 / t0.elapsed().as_secs_f64());
    let t0 = Instant::now();
    for _ in 0..64 {
        for r in v.step(&us) {
            r?;
        }
    }
    println!("vec step 32 envs: {:.0} env-steps/s", 64.0 * 32.0 / t0.elapsed().as_secs_f64());
    Ok(())
}
