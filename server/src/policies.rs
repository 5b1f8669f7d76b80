//! Loading trained policies from checkpoint directories.

use std::path::Path;

use anyhow::{Context, Result, bail};
use ictrl_learn::CheckpointPolicy;
use ictrl_robots::Robot;
use ictrl_sim::env::Policy;

/// The policy stored in checkpoint directory `dir` (a run, a checkpoint or a `policy/` export), checked
/// against `robot`.
pub fn load_checkpoint_policy(dir: &Path, robot: &Robot) -> Result<Box<dyn Policy>> {
    if !dir.is_dir() {
        bail!("no checkpoint directory {} (policy must be 'zero' or a checkpoint directory)", dir.display());
    }
    let policy = CheckpointPolicy::load(dir).with_context(|| format!("loading checkpoint {}", dir.display()))?;
    policy.check_robot(robot.name(), robot.dof())?;
    Ok(Box::new(policy))
}
