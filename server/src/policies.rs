//! Loading trained policies from checkpoint directories.

use std::path::Path;

use anyhow::{Result, bail};
use ictrl_robots::Robot;
use ictrl_sim::env::Policy;

/// The policy stored in checkpoint directory `dir`, checked against `robot`.
pub fn load_checkpoint_policy(dir: &Path, robot: &Robot) -> Result<Box<dyn Policy>> {
    if !dir.is_dir() {
        bail!("no checkpoint directory {} (policy must be 'zero' or a checkpoint directory)", dir.display());
    }
    let _ = robot;
    bail!("loading checkpoint {} needs the learning crate, which this build does not include yet", dir.display())
}
