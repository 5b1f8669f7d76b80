//! The rollout buffer and generalized advantage estimation (GAE, Schulman et al. 2016), as CleanRL stores
//! them: `num_steps × num_envs` rows, row `t · num_envs + e` for step `t` of environment `e`.
//!
//! One difference from CleanRL's `dones` array: `ended[t]` marks that the transition *taken at step `t`*
//! ended an episode (CleanRL stores the done flag of the observation, shifted by one). Then
//! `next_nonterminal(t) = 1 − ended[t]`, which reads the same. Episodes that reach the end of their motion
//! (a time limit, not a failure) have `γ · V(final observation)` added to their last reward before it is
//! stored ("The 37 implementation details of PPO", time-limit bootstrapping), so GAE can treat every
//! episode end alike.

/// One rollout's data (observations already normalised, rewards already scaled).
#[derive(Debug, Clone, Default)]
pub struct RolloutBuffer {
    pub num_steps: usize,
    pub num_envs: usize,
    pub actor_dim: usize,
    pub critic_dim: usize,
    pub action_dim: usize,
    /// `[num_steps · num_envs, actor_dim]`
    pub actor_obs: Vec<f32>,
    /// `[num_steps · num_envs, critic_dim]`
    pub critic_obs: Vec<f32>,
    /// Raw actions `u`, `[num_steps · num_envs, action_dim]`.
    pub actions: Vec<f32>,
    /// `log π_old(u | o)`, `[num_steps · num_envs]`.
    pub logprobs: Vec<f32>,
    /// Rewards used for learning (scaled, time-limit bootstrapped).
    pub rewards: Vec<f32>,
    /// The step's transition ended an episode (any reason).
    pub ended: Vec<bool>,
    /// `V_old(s)`.
    pub values: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
}

impl RolloutBuffer {
    pub fn new(num_steps: usize, num_envs: usize, actor_dim: usize, critic_dim: usize, action_dim: usize) -> Self {
        let n = num_steps * num_envs;
        Self {
            num_steps,
            num_envs,
            actor_dim,
            critic_dim,
            action_dim,
            actor_obs: vec![0.0; n * actor_dim],
            critic_obs: vec![0.0; n * critic_dim],
            actions: vec![0.0; n * action_dim],
            logprobs: vec![0.0; n],
            rewards: vec![0.0; n],
            ended: vec![false; n],
            values: vec![0.0; n],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
        }
    }

    /// Samples per rollout.
    pub fn len(&self) -> usize {
        self.num_steps * self.num_envs
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Stores step `t` of the environments `first..first + logprobs.len()` (every argument holds their rows).
    #[allow(clippy::too_many_arguments)]
    pub fn store(
        &mut self,
        t: usize,
        first: usize,
        actor_obs: &[f32],
        critic_obs: &[f32],
        actions: &[f32],
        logprobs: &[f32],
        values: &[f32],
        rewards: &[f32],
        ended: &[bool],
    ) {
        let n = logprobs.len();
        let row = t * self.num_envs + first;
        self.actor_obs[row * self.actor_dim..(row + n) * self.actor_dim].copy_from_slice(actor_obs);
        self.critic_obs[row * self.critic_dim..(row + n) * self.critic_dim].copy_from_slice(critic_obs);
        self.actions[row * self.action_dim..(row + n) * self.action_dim].copy_from_slice(actions);
        self.logprobs[row..row + n].copy_from_slice(logprobs);
        self.values[row..row + n].copy_from_slice(values);
        self.rewards[row..row + n].copy_from_slice(rewards);
        self.ended[row..row + n].copy_from_slice(ended);
    }

    /// GAE(γ, λ) advantages and returns (`advantages + values`), bootstrapping the unfinished episodes at the
    /// end of the rollout from `next_values` (`V` of the observation after the last step, per env).
    pub fn compute_gae(&mut self, next_values: &[f32], gamma: f64, gae_lambda: f64) {
        let (n, steps) = (self.num_envs, self.num_steps);
        let (gamma, lambda) = (gamma as f32, gae_lambda as f32);
        for (e, &bootstrap) in next_values.iter().enumerate().take(n) {
            let mut last_gae = 0.0f32;
            for t in (0..steps).rev() {
                let i = t * n + e;
                let next_nonterminal = if self.ended[i] { 0.0 } else { 1.0 };
                let next_value = if t + 1 == steps { bootstrap } else { self.values[i + n] };
                let delta = self.rewards[i] + gamma * next_value * next_nonterminal - self.values[i];
                last_gae = delta + gamma * lambda * next_nonterminal * last_gae;
                self.advantages[i] = last_gae;
            }
        }
        for ((r, a), v) in self.returns.iter_mut().zip(&self.advantages).zip(&self.values) {
            *r = a + v;
        }
    }

    /// `1 − Var(returns − values) / Var(returns)` (CleanRL's `explained_variance`; NaN if returns are constant).
    pub fn explained_variance(&self) -> f64 {
        let var = |x: &mut dyn Iterator<Item = f64>| {
            let v: Vec<f64> = x.collect();
            let n = v.len().max(1) as f64;
            let m = v.iter().sum::<f64>() / n;
            v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / n
        };
        let var_y = var(&mut self.returns.iter().map(|&r| f64::from(r)));
        let var_res = var(&mut self.returns.iter().zip(&self.values).map(|(&r, &v)| f64::from(r - v)));
        if var_y == 0.0 { f64::NAN } else { 1.0 - var_res / var_y }
    }
}

/// One minibatch (row-major, normalised observations), gathered from the rollout buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Minibatch {
    pub rows: usize,
    pub actor_obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub logprobs: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    pub values: Vec<f32>,
}

impl Minibatch {
    /// Gathers the rows `rows` of the buffer.
    pub(crate) fn gather(b: &RolloutBuffer, rows: &[usize], norm_adv: bool) -> Self {
        let gather = |src: &[f32], dim: usize| {
            let mut out = Vec::with_capacity(rows.len() * dim);
            for &r in rows {
                out.extend_from_slice(&src[r * dim..(r + 1) * dim]);
            }
            out
        };
        let mut adv = gather(&b.advantages, 1);
        if norm_adv && adv.len() > 1 {
            // Per-minibatch advantage normalisation (detail 7), unbiased std as torch.
            let n = adv.len() as f64;
            let mean = adv.iter().map(|&a| f64::from(a)).sum::<f64>() / n;
            let var = adv.iter().map(|&a| (f64::from(a) - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let std = var.sqrt() + 1e-8;
            adv.iter_mut().for_each(|a| *a = ((f64::from(*a) - mean) / std) as f32);
        }
        Self {
            rows: rows.len(),
            actor_obs: gather(&b.actor_obs, b.actor_dim),
            critic_obs: gather(&b.critic_obs, b.critic_dim),
            actions: gather(&b.actions, b.action_dim),
            logprobs: gather(&b.logprobs, 1),
            advantages: adv,
            returns: gather(&b.returns, 1),
            values: gather(&b.values, 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GAE written out by hand for one environment over three steps.
    #[test]
    fn gae_matches_the_recursion_by_hand() {
        let mut b = RolloutBuffer::new(3, 1, 1, 1, 1);
        b.rewards = vec![1.0, 2.0, 3.0];
        b.values = vec![0.5, 0.25, 0.125];
        b.ended = vec![false, true, false];
        let (g, l) = (0.9f32, 0.8f32);
        b.compute_gae(&[4.0], 0.9, 0.8);
        let d2 = 3.0 + g * 4.0 - 0.125;
        let a2 = d2;
        let d1 = 2.0 - 0.25; // episode ended: no bootstrap
        let a1 = d1;
        let d0 = 1.0 + g * 0.25 - 0.5;
        let a0 = d0 + g * l * a1;
        for (got, want) in b.advantages.iter().zip([a0, a1, a2]) {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        assert!((b.returns[0] - (a0 + 0.5)).abs() < 1e-6);
    }

    #[test]
    fn environments_are_independent() {
        // Two envs interleaved; env 1 ends at step 0, env 0 never ends.
        let mut b = RolloutBuffer::new(2, 2, 1, 1, 1);
        b.rewards = vec![1.0, 5.0, 1.0, 7.0];
        b.values = vec![0.0; 4];
        b.ended = vec![false, true, false, false];
        b.compute_gae(&[0.0, 0.0], 1.0, 1.0);
        assert_eq!(b.advantages, vec![2.0, 5.0, 1.0, 7.0]);
    }
}
