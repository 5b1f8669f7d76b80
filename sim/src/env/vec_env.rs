//! N environments stepped in parallel on all cores (rayon). Each environment owns its RNG, so results are
//! deterministic for given seeds whatever the thread count.

use rayon::prelude::*;

use super::imitation::{ImitationEnv, StepOutput};
use crate::error::Result;

/// A batch of environments.
pub struct VecEnv {
    pub envs: Vec<ImitationEnv>,
}

impl VecEnv {
    pub fn new(envs: Vec<ImitationEnv>) -> Self {
        Self { envs }
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Steps every environment with its row of `actions` (`len() × dof`, row-major).
    pub fn step(&mut self, actions: &[f32]) -> Vec<Result<StepOutput>> {
        self.step_group(0..self.envs.len(), actions)
    }

    /// Steps the environments `group` with their rows of `actions` (`group.len() × dof`, row-major).
    pub fn step_group(&mut self, group: std::ops::Range<usize>, actions: &[f32]) -> Vec<Result<StepOutput>> {
        let dof = actions.len() / group.len().max(1);
        self.envs[group].par_iter_mut().zip(actions.par_chunks(dof.max(1))).map(|(env, u)| env.step(u)).collect()
    }
}
