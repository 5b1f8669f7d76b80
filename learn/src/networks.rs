//! The actor and the critic (DESIGN.md §8: MLPs of 8 fully connected layers of 256 units).
//!
//! - [`Actor`]: a Gaussian policy over the raw action `u` (one entry per actuated joint). The MLP gives the
//!   mean; the standard deviation is a learned, state-independent `log_std` vector (CleanRL
//!   `ppo_continuous_action.py`). The environment squashes `u` into the bounded residual `a = δ ⊙ tanh(u)`
//!   (DESIGN.md §3), so the policy itself is an unsquashed Gaussian and needs no tanh log-prob correction.
//! - [`Critic`]: the value function on the privileged critic observation (DESIGN.md §4, asymmetric actor-critic).
//! - [`Agent`]: both, as one module, optimised by one Adam with one global gradient norm (as CleanRL's
//!   `Agent`).
//!
//! These burn modules define the networks, their initialisation and the checkpoint format; training and
//! inference run the same networks through [`crate::fused`], which converts at checkpoint boundaries.
//!
//! Activation: **ELU**. Eight hidden layers are deep for an MLP; tanh saturates and shrinks gradients
//! through such a stack, while ELU keeps them flowing and stays smooth (unlike ReLU). ELU is also what the
//! IsaacGym locomotion stack (legged_gym / rsl_rl) uses for these policies.
//!
//! Initialisation (CleanRL `layer_init`): orthogonal weights with gain √2 in the hidden layers, 0.01 for the
//! policy mean's output layer (the initial mean is ≈ 0, i.e. the reference tracked by PD), 1.0 for the
//! value output; biases 0. Weights come from a ChaCha8 stream seeded by the config's `init_seed`, so a
//! network is reproducible whatever else runs in the process (burn's device RNG is global).

use burn::module::{Module, Param};
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::TensorData;
use burn::tensor::activation::elu;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// `ln(2π) / 2`, the constant of the Gaussian log-density.
pub const HALF_LN_2PI: f32 = 0.918_938_5;

/// ELU's α (the value it approaches for very negative inputs, negated).
const ELU_ALPHA: f64 = 1.0;

/// A plain MLP: `hidden_layers` × (Linear → ELU), then a linear output layer.
#[derive(Module, Debug)]
pub struct Mlp {
    pub hidden: Vec<Linear>,
    pub output: Linear,
}

impl Mlp {
    /// Builds an MLP with orthogonal weights (gain √2 hidden, `output_gain` last) and zero biases.
    fn new(
        d_input: usize,
        d_output: usize,
        hidden_size: usize,
        hidden_layers: usize,
        output_gain: f64,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Self {
        let mut hidden = Vec::with_capacity(hidden_layers);
        let mut d_in = d_input;
        for _ in 0..hidden_layers {
            hidden.push(orthogonal_linear(d_in, hidden_size, std::f64::consts::SQRT_2, rng, device));
            d_in = hidden_size;
        }
        let output = orthogonal_linear(d_in, d_output, output_gain, rng, device);
        Self { hidden, output }
    }

    /// The same shape with zero weights and biases: a shell for a checkpoint's record to fill. Loading a
    /// policy through it skips the orthogonal draw, which costs more than reading the record.
    fn zeros(d_input: usize, d_output: usize, hidden_size: usize, hidden_layers: usize, device: &Device) -> Self {
        let zero = |d_in, d_out| LinearConfig::new(d_in, d_out).with_initializer(Initializer::Zeros).init(device);
        let mut hidden = Vec::with_capacity(hidden_layers);
        let mut d_in = d_input;
        for _ in 0..hidden_layers {
            hidden.push(zero(d_in, hidden_size));
            d_in = hidden_size;
        }
        Self { hidden, output: zero(d_in, d_output) }
    }

    /// # Shapes
    /// - `x`: `[batch, d_input]`
    /// - returns `[batch, d_output]`
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let mut x = x;
        for layer in &self.hidden {
            x = elu(layer.forward(x), ELU_ALPHA); // [batch, hidden]
        }
        self.output.forward(x)
    }
}

/// Configuration of the [`Actor`].
#[derive(Config, Debug, PartialEq)]
pub struct ActorConfig {
    /// Length of the actor observation (`ObsLayout::actor(dof).size()`).
    pub obs_dim: usize,
    /// Length of the action `u`: the robot's actuated joints.
    pub action_dim: usize,
    /// Units per hidden layer (default 256, the paper's).
    #[config(default = 256)]
    pub hidden_size: usize,
    /// Hidden layers (default 8, the paper's).
    #[config(default = 8)]
    pub hidden_layers: usize,
    /// Initial `log σ` of every action dimension (default 0: σ = 1, CleanRL; training uses
    /// `NetworkConfig::init_log_std`, default −2).
    #[config(default = 0.0)]
    pub init_log_std: f64,
    /// Gain of the mean's output layer at initialisation (default 0.01, CleanRL: the initial mean is ≈ 0).
    #[config(default = 0.01)]
    pub output_gain: f64,
    /// Seed of the weight initialisation (default 0; the trainer derives it from the run seed).
    #[config(default = 0)]
    pub init_seed: u64,
}

/// The Gaussian policy `π(u | o) = N(μ(o), diag(σ²))`.
#[derive(Module, Debug)]
pub struct Actor {
    pub mlp: Mlp,
    /// `log σ` per action dimension, state-independent.
    pub log_std: Param<Tensor<1>>,
}

impl ActorConfig {
    pub fn init(&self, device: &Device) -> Actor {
        let mut rng = ChaCha8Rng::seed_from_u64(self.init_seed);
        let mlp = Mlp::new(
            self.obs_dim,
            self.action_dim,
            self.hidden_size,
            self.hidden_layers,
            self.output_gain,
            &mut rng,
            device,
        );
        let log_std = vec![self.init_log_std as f32; self.action_dim];
        Actor { mlp, log_std: Param::from_data(TensorData::new(log_std, [self.action_dim]), device) }
    }

    /// An actor of this shape with zero parameters, to load a record into (see [`Mlp::zeros`]).
    pub fn init_for_record(&self, device: &Device) -> Actor {
        let mlp = Mlp::zeros(self.obs_dim, self.action_dim, self.hidden_size, self.hidden_layers, device);
        Actor {
            mlp,
            log_std: Param::from_data(TensorData::new(vec![0.0f32; self.action_dim], [self.action_dim]), device),
        }
    }
}

impl Actor {
    /// The mean action `μ(o)`.
    ///
    /// # Shapes
    /// - `obs`: `[batch, obs_dim]` (normalised actor observations)
    /// - returns `[batch, action_dim]`
    pub fn forward(&self, obs: Tensor<2>) -> Tensor<2> {
        self.mlp.forward(obs)
    }

    /// `log σ`, shape `[action_dim]`.
    pub fn log_std(&self) -> Tensor<1> {
        self.log_std.val()
    }

    /// Log-density of `actions` under `N(mean, σ²)`, summed over action dimensions.
    ///
    /// # Shapes
    /// - `mean`, `actions`: `[batch, action_dim]`
    /// - returns `[batch]`
    pub fn log_prob(&self, mean: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        let [batch, dim] = mean.dims();
        let log_std = self.log_std().reshape([1, dim]); // [1, action_dim]
        let z = (actions - mean) / log_std.clone().exp(); // [batch, action_dim]
        let per_dim = (z.powi_scalar(2).mul_scalar(-0.5) - log_std).sub_scalar(HALF_LN_2PI);
        per_dim.sum_dim(1).reshape([batch])
    }

    /// Entropy of the policy, summed over action dimensions (the same for every state): shape `[1]`.
    pub fn entropy(&self) -> Tensor<1> {
        self.log_std().add_scalar(0.5 + HALF_LN_2PI).sum()
    }
}

/// Configuration of the [`Critic`].
#[derive(Config, Debug, PartialEq)]
pub struct CriticConfig {
    /// Length of the privileged critic observation (`ObsLayout::critic(dof).size()`).
    pub obs_dim: usize,
    #[config(default = 256)]
    pub hidden_size: usize,
    #[config(default = 8)]
    pub hidden_layers: usize,
    #[config(default = 0)]
    pub init_seed: u64,
}

/// The value function `V(s)` on the privileged observation.
#[derive(Module, Debug)]
pub struct Critic {
    pub mlp: Mlp,
}

impl CriticConfig {
    pub fn init(&self, device: &Device) -> Critic {
        let mut rng = ChaCha8Rng::seed_from_u64(self.init_seed);
        Critic { mlp: Mlp::new(self.obs_dim, 1, self.hidden_size, self.hidden_layers, 1.0, &mut rng, device) }
    }

    /// A critic of this shape with zero parameters, to load a record into (see [`Mlp::zeros`]).
    pub fn init_for_record(&self, device: &Device) -> Critic {
        Critic { mlp: Mlp::zeros(self.obs_dim, 1, self.hidden_size, self.hidden_layers, device) }
    }
}

impl Critic {
    /// # Shapes
    /// - `obs`: `[batch, obs_dim]` (normalised critic observations)
    /// - returns `[batch]`
    pub fn forward(&self, obs: Tensor<2>) -> Tensor<1> {
        let [batch, _] = obs.dims();
        self.mlp.forward(obs).reshape([batch])
    }
}

/// Actor and critic trained together (one optimizer, one loss, as CleanRL's `Agent`).
#[derive(Module, Debug)]
pub struct Agent {
    pub actor: Actor,
    pub critic: Critic,
}

impl Agent {
    pub fn new(actor: &ActorConfig, critic: &CriticConfig, device: &Device) -> Self {
        Self { actor: actor.init(device), critic: critic.init(device) }
    }

    /// Both networks with zero parameters, to load a record into (see [`Mlp::zeros`]).
    pub fn for_record(actor: &ActorConfig, critic: &CriticConfig, device: &Device) -> Self {
        Self { actor: actor.init_for_record(device), critic: critic.init_for_record(device) }
    }
}

/// A `[rows, cols]` tensor from row-major data.
pub(crate) fn tensor2(data: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [rows, cols]), device)
}

/// A tensor's values as `f32`s.
pub(crate) fn to_vec<const D: usize>(t: Tensor<D>) -> crate::Result<Vec<f32>> {
    t.into_data().try_into_vec::<f32>().map_err(|e| crate::LearnError::Invalid(format!("tensor data: {e:?}")))
}

/// A linear layer with (semi-)orthogonal weights times `gain` and zero bias (PyTorch `orthogonal_` on the
/// `[out, in]` matrix, stored in burn's `[in, out]` layout).
pub(crate) fn orthogonal_linear(d_in: usize, d_out: usize, gain: f64, rng: &mut ChaCha8Rng, device: &Device) -> Linear {
    let w_out_in = orthogonal(d_out, d_in, rng); // row-major [out][in]
    let mut w = vec![0.0f32; d_in * d_out]; // row-major [in][out]
    for o in 0..d_out {
        for i in 0..d_in {
            w[i * d_out + o] = (gain * w_out_in[o * d_in + i]) as f32;
        }
    }
    let mut layer = LinearConfig::new(d_in, d_out).init(device);
    layer.weight = Param::from_data(TensorData::new(w, [d_in, d_out]), device);
    layer.bias = Some(Param::from_data(TensorData::new(vec![0.0f32; d_out], [d_out]), device));
    layer
}

/// A `rows × cols` matrix (row-major) whose rows (if `rows ≤ cols`) or columns (otherwise) are orthonormal:
/// Gram-Schmidt, twice for accuracy, on a standard-normal draw.
fn orthogonal(rows: usize, cols: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let (n, len) = if rows <= cols { (rows, cols) } else { (cols, rows) };
    let mut v: Vec<Vec<f64>> =
        (0..n).map(|_| (0..len).map(|_| StandardNormal.sample(rng)).collect::<Vec<f64>>()).collect();
    for i in 0..n {
        for _ in 0..2 {
            for j in 0..i {
                let dot: f64 = v[i].iter().zip(&v[j]).map(|(a, b)| a * b).sum();
                let (head, tail) = v.split_at_mut(i);
                for (a, b) in tail[0].iter_mut().zip(&head[j]) {
                    *a -= dot * b;
                }
            }
        }
        let norm = v[i].iter().map(|a| a * a).sum::<f64>().sqrt().max(1e-12);
        v[i].iter_mut().for_each(|a| *a /= norm);
    }
    let mut m = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            m[r * cols + c] = if rows <= cols { v[r][c] } else { v[c][r] };
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orthogonal_rows_and_columns_are_orthonormal() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for (rows, cols) in [(4, 9), (9, 4), (6, 6)] {
            let m = orthogonal(rows, cols, &mut rng);
            let (n, by_rows) = if rows <= cols { (rows, true) } else { (cols, false) };
            for a in 0..n {
                for b in 0..n {
                    let dot: f64 = if by_rows {
                        (0..cols).map(|c| m[a * cols + c] * m[b * cols + c]).sum()
                    } else {
                        (0..rows).map(|r| m[r * cols + a] * m[r * cols + b]).sum()
                    };
                    let want = if a == b { 1.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-9, "{rows}x{cols}: <{a},{b}> = {dot}");
                }
            }
        }
    }

    #[test]
    fn shapes_initial_mean_and_log_prob() {
        let device = Device::flex();
        let actor = ActorConfig::new(10, 3).with_hidden_size(32).with_hidden_layers(3).init(&device);
        let critic = CriticConfig::new(12).with_hidden_size(32).with_hidden_layers(3).init(&device);
        let obs = Tensor::<2>::ones([5, 10], &device);
        let mean = actor.forward(obs);
        assert_eq!(mean.dims(), [5, 3]);
        let m: Vec<f32> = mean.clone().into_data().try_into_vec().expect("f32");
        assert!(m.iter().all(|x| x.abs() < 0.5), "policy output gain 0.01 keeps the mean small: {m:?}");
        // log N(μ | μ, 1) = −½ ln 2π per dimension
        let lp: Vec<f32> = actor.log_prob(mean.clone(), mean).into_data().try_into_vec().expect("f32");
        assert_eq!(lp.len(), 5);
        assert!(lp.iter().all(|x| (x + 3.0 * HALF_LN_2PI).abs() < 1e-5), "{lp:?}");
        let h: f32 = actor.entropy().into_scalar();
        assert!((h - 3.0 * (0.5 + HALF_LN_2PI)).abs() < 1e-5);
        assert_eq!(critic.forward(Tensor::<2>::zeros([7, 12], &device)).dims(), [7]);
    }

    #[test]
    fn same_seed_same_weights() {
        let device = Device::flex();
        let cfg = ActorConfig::new(6, 2).with_hidden_size(8).with_hidden_layers(2).with_init_seed(9);
        let a: Vec<f32> = cfg.init(&device).mlp.hidden[0].weight.val().into_data().try_into_vec().expect("f32");
        let b: Vec<f32> = cfg.init(&device).mlp.hidden[0].weight.val().into_data().try_into_vec().expect("f32");
        assert_eq!(a, b);
    }

    #[test]
    fn a_record_loaded_into_the_zero_shell_is_the_network_saved() {
        let device = Device::flex();
        let actor = ActorConfig::new(6, 2).with_hidden_size(8).with_hidden_layers(2).with_init_seed(3);
        let critic = CriticConfig::new(7).with_hidden_size(8).with_hidden_layers(2).with_init_seed(4);
        let saved = Agent::new(&actor, &critic, &device);
        let params = |agent: &Agent| -> Vec<f32> {
            let mut out = Vec::new();
            for mlp in [&agent.actor.mlp, &agent.critic.mlp] {
                for layer in mlp.hidden.iter().chain([&mlp.output]) {
                    out.extend(to_vec(layer.weight.val()).expect("weights"));
                    out.extend(to_vec(layer.bias.as_ref().expect("bias").val()).expect("bias"));
                }
            }
            out.extend(to_vec(agent.actor.log_std()).expect("log_std"));
            out
        };
        let shell = Agent::for_record(&actor, &critic, &device);
        assert!(params(&shell).iter().all(|&x| x == 0.0));
        let loaded = shell.load_record(saved.clone().into_record());
        assert_eq!(params(&loaded), params(&saved));
    }
}
