//! `/api/checkpoints`: trained policies on disk.

use std::sync::Arc;

use ictrl_robots::Robot;
use ictrl_sim::env::{Policy, ZeroPolicy};

use super::error::{AppError, ApiResult, check_id};
use super::state::AppState;

/// The policy a rollout asks for: `zero` or a checkpoint id in the checkpoints folder.
pub fn policy_for(state: &AppState, policy: &str, robot: &Arc<Robot>) -> ApiResult<Box<dyn Policy>> {
    if policy == "zero" {
        return Ok(Box::new(ZeroPolicy { dof: robot.dof() }));
    }
    check_id("checkpoint", policy)?;
    let dir = state.inner.config.checkpoints_dir.join(policy);
    if !dir.is_dir() {
        return Err(AppError::not_found(format!("unknown checkpoint '{policy}'")));
    }
    crate::policies::load_checkpoint_policy(&dir, robot).map_err(|e| AppError::bad(format!("{e:#}")))
}
