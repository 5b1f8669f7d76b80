//! What drives an environment: anything that maps an actor observation to a raw action `u`.

/// A policy acting on actor observations (layout: [`super::ObsLayout::actor`] of [`Policy::observation`]).
pub trait Policy: Send {
    /// Name for logs and reports (`zero`, or a checkpoint id).
    fn name(&self) -> &str;
    /// The raw action `u` (one entry per actuated joint) for one actor observation.
    fn act(&mut self, actor_obs: &[f32]) -> Vec<f32>;
    /// The physics solver settings the policy was trained in, when known (a closed-loop policy can fail in
    /// other physics); `None` runs it in the robot's own.
    fn solver(&self) -> Option<ictrl_robots::SolverSettings> {
        None
    }
    /// The residual bound the policy was trained with, when known: the δ to play it with unless the user
    /// chooses another (an unbounded policy squashed into the paper's bounds is another policy).
    fn delta(&self) -> Option<super::Delta> {
        None
    }
    /// The observation the policy reads, when it reads any (a checkpoint); `None` for policies that ignore
    /// observations.
    fn observation(&self) -> Option<super::ObsVersion> {
        None
    }
    /// How the policy's actions become PD targets, when known (a checkpoint): a DeepMimic policy outputs the
    /// targets themselves.
    fn action(&self) -> Option<super::ActionMode> {
        None
    }
    /// The reward the policy was trained with, when it is not the default one (a DeepMimic policy's): the
    /// reward its rollouts and evaluations report.
    fn rewards(&self) -> Option<super::RewardConfig> {
        None
    }
}

/// The δ to run `policy` with: the one given, else the policy's own, else the paper's.
pub fn delta_for(given: Option<super::Delta>, policy: &dyn Policy) -> super::Delta {
    given.or_else(|| policy.delta()).unwrap_or_default()
}

/// `u = 0`: the reference tracked by PD alone (the paper's "ImitationNet reference" baseline).
#[derive(Debug, Clone)]
pub struct ZeroPolicy {
    pub dof: usize,
}

impl Policy for ZeroPolicy {
    fn name(&self) -> &str {
        "zero"
    }

    fn act(&mut self, _actor_obs: &[f32]) -> Vec<f32> {
        vec![0.0; self.dof]
    }
}
