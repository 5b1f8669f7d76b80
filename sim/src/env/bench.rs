//! Environment throughput: full policy steps (physics, observations, rewards, resets) per second.

use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::imitation::{EnvConfig, ImitationEnv};
use super::track::Track;
use super::vec_env::VecEnv;
use crate::error::Result;
use crate::physics::RobotTemplate;

/// What `ictrl bench env` reports.
#[derive(Debug, Clone, Serialize)]
pub struct EnvBench {
    pub robot: String,
    pub motion: String,
    pub envs: usize,
    pub threads: usize,
    pub env_steps: u64,
    pub resets: u64,
    pub env_steps_per_s: f64,
    pub env_steps_per_s_per_core: f64,
}

/// Steps `envs` environments on `track` with small random actions (u ~ U(−0.3, 0.3)), resetting each at a
/// random frame when its episode ends, for about `seconds` of wall time.
pub fn bench_env(template: &Arc<RobotTemplate>, track: Arc<Track>, envs: usize, seconds: f64) -> Result<EnvBench> {
    let dof = template.robot.dof();
    let mut vec = VecEnv::new(
        (0..envs.max(1)).map(|_| ImitationEnv::new(template.clone(), EnvConfig::default())).collect::<Result<_>>()?,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let last_start = track.len().saturating_sub(2);
    for (i, env) in vec.envs.iter_mut().enumerate() {
        env.reset(track.clone(), rng.random_range(0..=last_start), i as u64)?;
    }
    let threads = rayon::current_num_threads().min(vec.len());
    let mut actions = vec![0.0f32; vec.len() * dof];
    let (mut steps, mut resets) = (0u64, 0u64);
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        actions.iter_mut().for_each(|a| *a = rng.random_range(-0.3..0.3));
        let outs = vec.step(&actions);
        steps += outs.len() as u64;
        for (env, out) in vec.envs.iter_mut().zip(outs) {
            if out?.done.is_some() {
                env.reset(track.clone(), rng.random_range(0..=last_start), steps)?;
                resets += 1;
            }
        }
    }
    let rate = steps as f64 / t0.elapsed().as_secs_f64();
    Ok(EnvBench {
        robot: template.robot.name().to_string(),
        motion: track.motion.clone(),
        envs: vec.len(),
        threads,
        env_steps: steps,
        resets,
        env_steps_per_s: rate,
        env_steps_per_s_per_core: rate / threads.max(1) as f64,
    })
}
