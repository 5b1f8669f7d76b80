//! Shared helpers of the integration tests: the real BRUCE robot, a standing reference, small configs.

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::Arc;

use ictrl_learn::{Budget, TrainConfig};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{Randomization, Track};
use ictrl_sim::physics::RobotTemplate;

pub fn robot(name: &str) -> Arc<Robot> {
    let data = DataDir::resolve(None).expect("data directory");
    Arc::new(Robot::load(&data, name).expect(name))
}

pub fn template(name: &str) -> Arc<RobotTemplate> {
    Arc::new(RobotTemplate::new(robot(name)).expect("template"))
}

/// A standing reference of `frames` frames at 60 Hz, named `motion`.
pub fn standing(robot: &Robot, frames: usize, motion: &str) -> Arc<Track> {
    let mut t = Track::standing(robot, frames, 1.0 / 60.0).expect("track");
    t.motion = motion.to_string();
    Arc::new(t)
}

/// A fresh, empty directory under the system temp dir.
pub fn tmpdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ictrl-learn-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A quick configuration: 8 envs × 16 steps, default (8 × 256) networks, 2 × 2 minibatch epochs.
pub fn quick_config(robot: &str, iterations: u64) -> TrainConfig {
    let mut c = TrainConfig::new(robot);
    c.ppo.num_envs = 8;
    c.ppo.num_steps = 16;
    c.ppo.num_minibatches = 2;
    c.ppo.update_epochs = 2;
    c.env.randomization = Randomization::OFF;
    c.budget = Budget::steps(iterations * 8 * 16);
    c.checkpoint_every = 1;
    c.seed = 7;
    c
}
