//! The fuzz targets, one per kind of file ictrl reads, and what "accepted" must mean for each.

pub mod checkpoint;
pub mod reference;
pub mod robot;

use std::sync::Arc;

use ictrl_sim::env::{DoneReason, EnvConfig, ImitationEnv, Track};
use ictrl_sim::physics::RobotTemplate;

/// An accepted robot or reference must simulate: `steps` zero-residual steps from the start of `track`, with
/// finite observations and rewards, ending only by a named reason, `diverged` whenever the physics is not
/// finite. `Err` says what went wrong.
pub(crate) fn simulate(template: Arc<RobotTemplate>, track: Arc<Track>, steps: usize) -> Result<(), String> {
    let mut env = ImitationEnv::new(template, EnvConfig::default()).map_err(|e| format!("accepted, but no env: {e}"))?;
    env.reset(track, 0, 1).map_err(|e| format!("accepted, but the episode cannot start: {e}"))?;
    let zero = vec![0.0; env.template().robot.dof()];
    for k in 0..steps {
        let s = env.step(&zero).map_err(|e| format!("accepted, but step {k} failed: {e}"))?;
        if !s.actor_obs.iter().chain(&s.critic_obs).all(|x| x.is_finite()) || !s.reward.is_finite() {
            return Err(format!("accepted, but step {k} gave a non-finite observation or reward"));
        }
        let finite = env.world().is_some_and(|w| w.is_finite());
        if !finite && s.done != Some(DoneReason::Diverged) {
            return Err(format!("accepted, but the physics went non-finite at step {k} without ending as diverged"));
        }
        if s.done.is_some() {
            break;
        }
    }
    Ok(())
}
