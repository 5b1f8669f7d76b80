//! Adversarial Motion Priors (Peng et al. 2021), the paper's second baseline: a discriminator `D` learns to
//! tell the reference's state transitions from the policy's, and its score becomes the policy's style reward.
//!
//! - **Features**: each state as [`ictrl_sim::env::amp`] describes it; a transition is the features of two
//!   consecutive policy steps (1/60 s apart), `x = (φ(s), φ(s′))`. Reference transitions are consecutive
//!   frames of the training clips. Both are normalised by the mean and standard deviation of the reference's
//!   features (fixed: the reference does not change), each value clipped to ±5.
//! - **Discriminator**: an MLP with ReLU hidden layers and one linear output, a burn module trained by burn's
//!   autodiff and Adam.
//! - **Loss** (least-squares GAN with a gradient penalty on the reference samples, AMP eq. 8):
//!   `mean((D(x_ref) − 1)²) + mean((D(x_π) + 1)²) + (w_gp / 2)·mean(‖∇ₓD(x_ref)‖²)`.
//!   burn has no second-order autodiff, so `∇ₓD` is written out as tensor operations (the MLP's backward
//!   pass for one output: `g ← (g ⊙ 1[z_l > 0])·W_lᵀ` from the output layer down), which burn then
//!   differentiates like any other expression. For ReLU this is exact: the masks' own derivative is zero.
//! - **Style reward** (AMP eq. 7): `r_S = max(0, 1 − ¼·(D(x) − 1)²)`, added to the environment's task
//!   reward with weight [`AmpConfig::style_weight`] before reward scaling and GAE.
//! - **Samples**: every rollout's transitions go into a replay buffer of the latest
//!   [`AmpConfig::replay_size`]; each iteration takes [`AmpConfig::updates_per_iteration`] minibatches of
//!   policy transitions from it and as many reference transitions, both drawn uniformly with replacement.
//!
//! A checkpoint holds the discriminator (`discriminator.bpk`), its Adam state (`discriminator-optimizer.bpk`)
//! and, in `state.json`, its random stream; the replay buffer is not saved, so a resumed run refills it from
//! its first rollout.

use std::path::Path;
use std::sync::Arc;

use burn::module::Module;
use burn::nn::Linear;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::activation::relu;
use ictrl_sim::env::Track;
use ictrl_sim::env::amp::frame_features;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{load_record, read_bytes, save_record, sync_file};
use crate::error::{LearnError, Result};
use crate::networks::{orthogonal_linear, tensor2, to_vec};
use crate::rng::{RngState, derive_seed, stream};

pub const DISCRIMINATOR_FILE: &str = "discriminator.bpk";
pub const DISCRIMINATOR_OPTIMIZER_FILE: &str = "discriminator-optimizer.bpk";

/// Normalised features are clipped to this many standard deviations.
const FEATURE_CLIP: f32 = 5.0;
/// Smallest standard deviation a feature is normalised by (a joint the reference barely moves would
/// otherwise turn small deviations into huge inputs).
const MIN_FEATURE_STD: f32 = 0.05;

/// The discriminator and how it is trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AmpConfig {
    /// Units of the hidden ReLU layers (default 256, 256).
    pub hidden: Vec<usize>,
    /// Adam's learning rate for the discriminator (default 1e-4).
    pub learning_rate: f64,
    /// `w_gp`, the weight of the gradient penalty (default 10, AMP's for humanoids).
    pub grad_penalty: f64,
    /// Weight of the style reward beside the environment's task reward (default 0.5, with the task's 0.5).
    pub style_weight: f64,
    /// Policy transitions per discriminator minibatch, and as many reference transitions (default 512).
    pub minibatch_size: usize,
    /// Discriminator minibatches per PPO iteration (default 4).
    pub updates_per_iteration: usize,
    /// Policy transitions kept for the discriminator (default 16,384: the last 8 rollouts of 32 × 64).
    pub replay_size: usize,
}

impl Default for AmpConfig {
    fn default() -> Self {
        Self {
            hidden: vec![256, 256],
            learning_rate: 1e-4,
            grad_penalty: 10.0,
            style_weight: 0.5,
            minibatch_size: 512,
            updates_per_iteration: 4,
            replay_size: 16_384,
        }
    }
}

impl AmpConfig {
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(LearnError::Invalid(format!("amp: {m}")));
        if self.hidden.is_empty() || self.hidden.iter().any(|&h| h == 0 || h > 4096) {
            return bad(format!("hidden layers must be 1 to 4096 units, at least one layer, got {:?}", self.hidden));
        }
        for (name, v) in [("learning_rate", self.learning_rate), ("grad_penalty", self.grad_penalty), ("style_weight", self.style_weight)] {
            if !(v.is_finite() && v >= 0.0) || (name == "learning_rate" && v == 0.0) {
                return bad(format!("{name} must be a finite number above 0, got {v}"));
            }
        }
        if self.minibatch_size == 0 || self.updates_per_iteration == 0 {
            return bad("minibatch_size and updates_per_iteration must be at least 1".into());
        }
        if self.replay_size < self.minibatch_size {
            return bad(format!("replay_size {} is smaller than minibatch_size {}", self.replay_size, self.minibatch_size));
        }
        Ok(())
    }
}

/// `D(x)`: ReLU hidden layers, one linear output.
#[derive(Module, Debug)]
pub struct Discriminator {
    pub hidden: Vec<Linear>,
    pub output: Linear,
}

impl Discriminator {
    /// Orthogonal weights (gain √2 hidden, 1 for the output), zero biases, from a ChaCha8 stream of `seed`.
    pub fn new(input: usize, hidden: &[usize], seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut d_in = input;
        let mut layers = Vec::with_capacity(hidden.len());
        for &h in hidden {
            layers.push(orthogonal_linear(d_in, h, std::f64::consts::SQRT_2, &mut rng, device));
            d_in = h;
        }
        Self { hidden: layers, output: orthogonal_linear(d_in, 1, 1.0, &mut rng, device) }
    }

    /// `x`: `[batch, input]` → `[batch, 1]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let mut h = x;
        for layer in &self.hidden {
            h = relu(layer.forward(h));
        }
        self.output.forward(h)
    }

    /// `D(x)` (`[batch, 1]`) and its gradient with respect to each row of `x` (`[batch, input]`), the latter
    /// as an expression of the weights that autodiff can differentiate.
    pub fn forward_with_input_gradient(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let mut h = x;
        let mut masks = Vec::with_capacity(self.hidden.len());
        for layer in &self.hidden {
            let z = layer.forward(h);
            masks.push(z.clone().greater_elem(0.0).float());
            h = relu(z);
        }
        let d = self.output.forward(h);
        // ∂D/∂h_L is the output layer's weight column, the same for every row.
        let mut g = self.output.weight.val().transpose(); // [1, h_L]
        for (layer, mask) in self.hidden.iter().zip(masks).rev() {
            g = (mask * g).matmul(layer.weight.val().transpose()); // ∂D/∂h_{l−1} = (∂D/∂h_l ⊙ 1[z_l > 0])·W_lᵀ
        }
        (d, g)
    }
}

/// The figures of discriminator updates (means over the minibatches) and of the style rewards handed out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AmpStats {
    /// The whole loss.
    pub loss: f64,
    /// `mean(‖∇ₓD(x_ref)‖²)`, before its weight.
    pub grad_penalty: f64,
    /// Mean `D` on the reference and on the policy's transitions (targets +1 and −1).
    pub d_reference: f64,
    pub d_policy: f64,
    pub updates: usize,
    /// Mean style reward of the rollout's transitions (before its weight).
    pub style_reward: f64,
}

/// The loss of one minibatch and its parts (see the module docs).
pub fn discriminator_loss(d: &Discriminator, reference: Tensor<2>, policy: Tensor<2>, grad_penalty: f64) -> (Tensor<1>, AmpStats) {
    let (d_ref, grad) = d.forward_with_input_gradient(reference);
    let d_pi = d.forward(policy);
    let gp = grad.square().sum_dim(1).mean();
    let loss = d_ref.clone().sub_scalar(1.0).square().mean() + d_pi.clone().add_scalar(1.0).square().mean() + gp.clone().mul_scalar(grad_penalty / 2.0);
    let scalar = |t: Tensor<1>| f64::from(t.into_scalar::<f32>());
    let stats = AmpStats {
        loss: scalar(loss.clone()),
        grad_penalty: scalar(gp),
        d_reference: scalar(d_ref.mean()),
        d_policy: scalar(d_pi.mean()),
        updates: 1,
        style_reward: 0.0,
    };
    (loss, stats)
}

/// AMP's style reward for a discriminator output.
pub fn style_reward(d: f32) -> f32 {
    (1.0 - 0.25 * (d - 1.0) * (d - 1.0)).max(0.0)
}

/// What a checkpoint keeps of the AMP learner besides its files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AmpState {
    pub rng: RngState,
    /// Discriminator minibatch steps taken.
    pub updates: u64,
}

/// The discriminator with its optimizer, normaliser, reference transitions and replay buffer.
pub struct Amp {
    pub config: AmpConfig,
    /// Length of one state's features (a transition is twice this).
    pub feature_dim: usize,
    device: Device,
    disc: Discriminator,
    /// The discriminator without autodiff, for rewards; rebuilt after every update.
    inference: Discriminator,
    optim: ModuleOptimizer,
    mean: Vec<f32>,
    inv_std: Vec<f32>,
    /// Normalised reference transitions, `[n, 2 × feature_dim]`.
    reference: Vec<f32>,
    /// Normalised policy transitions, a ring of `replay_size` rows.
    replay: Vec<f32>,
    replay_len: usize,
    replay_next: usize,
    rng: ChaCha8Rng,
    updates: u64,
    style_sum: f64,
    style_count: usize,
}

impl Amp {
    /// A fresh learner whose reference transitions are the consecutive frames of `tracks`.
    pub fn new(config: &AmpConfig, tracks: &[Arc<Track>], seed: u64) -> Result<Self> {
        let feature_dim = tracks.first().and_then(|t| t.frames.first()).map_or(0, |f| frame_features(f).len());
        Self::with_reference(config, &Self::reference_transitions(tracks), feature_dim, seed)
    }

    /// A fresh learner with the given reference transitions (raw, `[n, 2 × feature_dim]`).
    pub fn with_reference(config: &AmpConfig, reference: &[f32], feature_dim: usize, seed: u64) -> Result<Self> {
        config.validate()?;
        if feature_dim == 0 || reference.is_empty() || reference.len() % (2 * feature_dim) != 0 {
            return Err(LearnError::Invalid(format!(
                "amp: {} reference values are not transitions of {feature_dim} features per state",
                reference.len()
            )));
        }
        if !reference.iter().all(|x| x.is_finite()) {
            return Err(LearnError::Invalid("amp: the reference transitions are not finite".into()));
        }
        // The mean and standard deviation of every state in the reference transitions.
        let states = reference.len() / feature_dim;
        let mut mean = vec![0.0f64; feature_dim];
        let mut var = vec![0.0f64; feature_dim];
        for state in reference.chunks(feature_dim) {
            for (m, &x) in mean.iter_mut().zip(state) {
                *m += f64::from(x) / states as f64;
            }
        }
        for state in reference.chunks(feature_dim) {
            for ((v, &m), &x) in var.iter_mut().zip(&mean).zip(state) {
                *v += (f64::from(x) - m).powi(2) / states as f64;
            }
        }
        let device = Device::flex().autodiff();
        let disc = Discriminator::new(2 * feature_dim, &config.hidden, derive_seed(seed, stream::AMP_INIT, 0), &device);
        let mut me = Self {
            config: config.clone(),
            feature_dim,
            device,
            inference: disc.valid(),
            disc,
            optim: AdamConfig::new().init(),
            mean: mean.iter().map(|&m| m as f32).collect(),
            inv_std: var.iter().map(|&v| 1.0 / (v.sqrt() as f32).max(MIN_FEATURE_STD)).collect(),
            reference: Vec::new(),
            replay: vec![0.0; config.replay_size * 2 * feature_dim],
            replay_len: 0,
            replay_next: 0,
            rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, stream::AMP, 0)),
            updates: 0,
            style_sum: 0.0,
            style_count: 0,
        };
        me.reference = reference.chunks(2 * feature_dim).flat_map(|row| me.normalize(row)).collect();
        Ok(me)
    }

    /// One transition row normalised (both halves by the reference's feature statistics) and clipped.
    fn normalize(&self, row: &[f32]) -> Vec<f32> {
        let f = self.feature_dim;
        row.iter()
            .enumerate()
            .map(|(i, &x)| ((x - self.mean[i % f]) * self.inv_std[i % f]).clamp(-FEATURE_CLIP, FEATURE_CLIP))
            .collect()
    }

    /// `D` of normalised transition rows.
    fn score(&self, rows: Vec<f32>, n: usize) -> Result<Vec<f32>> {
        to_vec(self.inference.forward(tensor2(rows, n, 2 * self.feature_dim, &Device::flex())))
    }

    /// The style reward of each of a rollout step's transitions (`[n, 2 × feature_dim]`, raw features), which
    /// also go into the replay buffer. A transition that is not finite (physics blew up) gets 0 and is not kept.
    pub fn reward(&mut self, transitions: &[f32]) -> Result<Vec<f64>> {
        let width = 2 * self.feature_dim;
        if transitions.len() % width != 0 {
            return Err(LearnError::Invalid(format!(
                "amp: {} transition values are not rows of {width}",
                transitions.len()
            )));
        }
        let n = transitions.len() / width;
        let finite: Vec<bool> = transitions.chunks(width).map(|r| r.iter().all(|x| x.is_finite())).collect();
        let mut rows = Vec::with_capacity(transitions.len());
        for (row, &ok) in transitions.chunks(width).zip(&finite) {
            if ok { rows.extend(self.normalize(row)) } else { rows.extend(std::iter::repeat_n(0.0, width)) }
        }
        let d = self.score(rows.clone(), n)?;
        let mut rewards = Vec::with_capacity(n);
        for (i, ok) in finite.iter().enumerate() {
            if !ok {
                rewards.push(0.0);
                continue;
            }
            let r = f64::from(style_reward(d[i]));
            rewards.push(r);
            self.style_sum += r;
            self.style_count += 1;
            let at = self.replay_next * width;
            self.replay[at..at + width].copy_from_slice(&rows[i * width..(i + 1) * width]);
            self.replay_next = (self.replay_next + 1) % self.config.replay_size;
            self.replay_len = (self.replay_len + 1).min(self.config.replay_size);
        }
        Ok(rewards)
    }

    /// Trains the discriminator for one iteration (see the module docs) and returns the figures of the
    /// updates and of the rewards handed out since the last call.
    pub fn update(&mut self) -> AmpStats {
        let mut stats = AmpStats::default();
        let (width, m) = (2 * self.feature_dim, self.config.minibatch_size);
        let reference_rows = self.reference.len() / width;
        if self.replay_len > 0 && reference_rows > 0 {
            for _ in 0..self.config.updates_per_iteration {
                let mut reference = Vec::with_capacity(m * width);
                let mut policy = Vec::with_capacity(m * width);
                for _ in 0..m {
                    let r = self.rng.random_range(0..reference_rows);
                    reference.extend_from_slice(&self.reference[r * width..(r + 1) * width]);
                    let p = self.rng.random_range(0..self.replay_len);
                    policy.extend_from_slice(&self.replay[p * width..(p + 1) * width]);
                }
                let (reference, policy) = (tensor2(reference, m, width, &self.device), tensor2(policy, m, width, &self.device));
                let (loss, s) = discriminator_loss(&self.disc, reference, policy, self.config.grad_penalty);
                let grads = GradientsParams::from_grads(loss.backward(), &self.disc);
                self.disc = self.optim.step(self.config.learning_rate, self.disc.clone(), grads);
                self.updates += 1;
                stats.loss += s.loss;
                stats.grad_penalty += s.grad_penalty;
                stats.d_reference += s.d_reference;
                stats.d_policy += s.d_policy;
                stats.updates += 1;
            }
            let k = stats.updates.max(1) as f64;
            for v in [&mut stats.loss, &mut stats.grad_penalty, &mut stats.d_reference, &mut stats.d_policy] {
                *v /= k;
            }
            self.inference = self.disc.valid();
        }
        stats.style_reward = self.style_sum / self.style_count.max(1) as f64;
        (self.style_sum, self.style_count) = (0.0, 0);
        stats
    }

    /// `D` of raw transitions (`[n, 2 × feature_dim]`), for tests and diagnostics.
    pub fn discriminate(&self, transitions: &[f32]) -> Result<Vec<f32>> {
        let width = 2 * self.feature_dim;
        let rows: Vec<f32> = transitions.chunks(width).flat_map(|r| self.normalize(r)).collect();
        self.score(rows, transitions.len() / width)
    }

    /// The reference transitions, raw (tests and diagnostics): consecutive frames of `tracks`.
    pub fn reference_transitions(tracks: &[Arc<Track>]) -> Vec<f32> {
        tracks
            .iter()
            .flat_map(|t| t.frames.windows(2).flat_map(|w| [frame_features(&w[0]), frame_features(&w[1])].concat()))
            .collect()
    }

    pub fn state(&self) -> AmpState {
        AmpState { rng: RngState::capture(&self.rng), updates: self.updates }
    }

    /// Writes the discriminator and its optimizer state into a checkpoint directory.
    pub fn save(&self, dir: &Path) -> Result<()> {
        save_record(self.disc.clone().into_record(), &dir.join(DISCRIMINATOR_FILE))?;
        let path = dir.join(DISCRIMINATOR_OPTIMIZER_FILE);
        self.optim.save(&path).map_err(|e| LearnError::corrupt(&path, e))?;
        sync_file(&path)
    }

    /// Reads back what [`Self::save`] and [`Self::state`] kept.
    pub fn restore(&mut self, dir: &Path, state: &AmpState) -> Result<()> {
        let path = dir.join(DISCRIMINATOR_FILE);
        let disc = Discriminator::new(2 * self.feature_dim, &self.config.hidden, 0, &self.device)
            .try_load_record(load_record(&path)?)
            .map_err(|e| LearnError::corrupt(&path, e))?;
        let opt_path = dir.join(DISCRIMINATOR_OPTIMIZER_FILE);
        let optim =
            AdamConfig::new().init().from_bytes(read_bytes(&opt_path)?).map_err(|e| LearnError::corrupt(&opt_path, e))?;
        let rng = state.rng.restore().map_err(|detail| LearnError::CorruptCheckpoint { path: dir.join(crate::checkpoint::STATE_FILE), detail })?;
        self.inference = disc.valid();
        self.disc = disc;
        self.optim = optim;
        self.rng = rng;
        self.updates = state.updates;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use burn::module::Param;
    use burn::tensor::TensorData;
    use ictrl_robots::{DataDir, Robot};

    use super::*;

    fn device() -> Device {
        Device::flex().autodiff()
    }

    fn values(t: Tensor<2>) -> Vec<f32> {
        to_vec(t).expect("values")
    }

    /// A discriminator with the given `[in, out]` weights and biases per layer (the last is the output).
    fn by_hand(layers: &[(&[f32], &[f32])], sizes: &[usize]) -> Discriminator {
        let device = device();
        let mut d = Discriminator::new(sizes[0], &sizes[1..sizes.len() - 1], 0, &device);
        let all: Vec<&mut Linear> = d.hidden.iter_mut().chain(std::iter::once(&mut d.output)).collect();
        for (k, (layer, (w, b))) in all.into_iter().zip(layers).enumerate() {
            layer.weight = Param::from_data(TensorData::new(w.to_vec(), [sizes[k], sizes[k + 1]]), &device);
            layer.bias = Some(Param::from_data(TensorData::new(b.to_vec(), [sizes[k + 1]]), &device));
        }
        d
    }

    /// One hidden layer of two units on two inputs, every number by hand: `z = x·W1 + b1`, `D = relu(z)·w2 + b2`.
    /// For `x_ref = (1, 2)`: `z = (1·1 + 2·(−1) + 0.5, 1·2 + 2·1 − 1) = (−0.5, 3)`, so only unit 2 is on and
    /// `D = 3·2 − 0.5 = 5.5`, `∇ₓD = w2₂·(W1 column 2) = 2·(2, 1) = (4, 2)`, `‖∇ₓD‖² = 20`. For
    /// `x_π = (0, 1)`: `z = (−0.5, 0)`, both off, `D = −0.5`. Loss with `w_gp = 10`:
    /// `(5.5 − 1)² + (−0.5 + 1)² + 5·20 = 20.25 + 0.25 + 100 = 120.5`.
    #[test]
    fn the_loss_and_its_gradient_penalty_match_a_hand_computation() {
        let d = by_hand(&[(&[1.0, 2.0, -1.0, 1.0], &[0.5, -1.0]), (&[-1.0, 2.0], &[-0.5])], &[2, 2, 1]);
        let (reference, policy) = (tensor2(vec![1.0, 2.0], 1, 2, &device()), tensor2(vec![0.0, 1.0], 1, 2, &device()));
        let (dx, grad) = d.forward_with_input_gradient(reference.clone());
        assert_eq!((values(dx), values(grad)), (vec![5.5], vec![4.0, 2.0]));
        let (loss, stats) = discriminator_loss(&d, reference, policy, 10.0);
        assert_eq!((stats.loss, stats.grad_penalty, stats.d_reference, stats.d_policy), (120.5, 20.0, 5.5, -0.5));
        assert_eq!(f64::from(loss.into_scalar::<f32>()), 120.5);
        for (d, r) in [(1.0, 1.0), (-1.0, 0.0), (0.0, 0.75), (3.0, 0.0), (2.0, 0.75)] {
            assert_eq!(style_reward(d), r, "r_S({d})");
        }
    }

    /// The written-out input gradient is the derivative of `D` (central differences, away from the ReLU
    /// kinks), and autodiff through it gives the gradient penalty's derivative in the weights (the second
    /// derivative burn does not provide), checked against differences of the loss in a few weights.
    #[test]
    fn the_input_gradient_and_the_penalty_s_weight_gradient_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (input, rows) = (5, 6);
        let d = Discriminator::new(input, &[8, 6], 11, &device());
        let x: Vec<f32> = (0..rows * input).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (_, grad) = d.forward_with_input_gradient(tensor2(x.clone(), rows, input, &device()));
        let grad = values(grad);
        let eval = |x: &[f32]| values(d.forward(tensor2(x.to_vec(), rows, input, &device())));
        let h = 1e-3;
        for i in 0..rows * input {
            let (mut up, mut down) = (x.clone(), x.clone());
            up[i] += h;
            down[i] -= h;
            let fd = (eval(&up)[i / input] - eval(&down)[i / input]) / (2.0 * h);
            assert!((fd - grad[i]).abs() < 2e-3 * (1.0 + fd.abs()), "∂D/∂x[{i}]: {fd} vs {}", grad[i]);
        }
        // The penalty alone (reference = x, no policy term's influence on the weights' penalty part).
        let loss_of = |d: &Discriminator| {
            let (_, g) = d.forward_with_input_gradient(tensor2(x.clone(), rows, input, &device()));
            f64::from(g.square().sum_dim(1).mean().into_scalar::<f32>())
        };
        let (_, g) = d.forward_with_input_gradient(tensor2(x.clone(), rows, input, &device()));
        let grads = GradientsParams::from_grads(g.square().sum_dim(1).mean().backward(), &d);
        let w = values(d.hidden[1].weight.val());
        let dw = values(grads.get::<2>(d.hidden[1].weight.id).expect("gradient of the second layer"));
        for k in [0, 7, 20, 33, 47] {
            let shifted = |delta: f32| {
                let mut m = Discriminator::new(input, &[8, 6], 11, &device());
                let mut v = w.clone();
                v[k] += delta;
                m.hidden[1].weight = Param::from_data(TensorData::new(v, [8, 6]), &device());
                loss_of(&m)
            };
            let fd = (shifted(3e-3) - shifted(-3e-3)) / 6e-3;
            assert!((fd - f64::from(dw[k])).abs() < 1e-3 * (1.0 + fd.abs()), "∂gp/∂W2[{k}]: {fd} vs {}", dw[k]);
            assert!(dw.iter().any(|g| *g != 0.0));
        }
    }

    fn walk() -> Vec<Arc<Track>> {
        let data = DataDir::resolve(None).expect("data");
        let robot = Robot::load(&data, "bruce").expect("bruce");
        vec![Arc::new(Track::standing(&robot, 5, 1.0 / 60.0).expect("track"))]
    }

    /// Trained on transitions unlike the reference's, the discriminator learns to tell them apart; a checkpoint's
    /// discriminator, optimizer and stream continue exactly where they were.
    #[test]
    fn the_discriminator_separates_and_resumes_exactly() {
        let tracks = walk();
        let config = AmpConfig {
            minibatch_size: 64,
            updates_per_iteration: 20,
            learning_rate: 1e-3,
            replay_size: 64,
            ..AmpConfig::default()
        };
        let mut amp = Amp::new(&config, &tracks, 3).expect("amp");
        let reference = Amp::reference_transitions(&tracks);
        let mut fake = reference.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        fake.iter_mut().for_each(|x| *x += rng.random_range(-0.3..0.3));
        let before = amp.discriminate(&fake).expect("d");
        let first = amp.reward(&fake).expect("reward");
        assert!(first.iter().all(|r| (0.0..=1.0).contains(r)));
        let mut stats = AmpStats::default();
        for _ in 0..5 {
            amp.reward(&fake).expect("reward");
            stats = amp.update();
        }
        let (real, after) = (amp.discriminate(&reference).expect("d"), amp.discriminate(&fake).expect("d"));
        let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
        eprintln!("D(policy) {} → {}, D(reference) {}, {stats:?}", mean(&before), mean(&after), mean(&real));
        assert!(mean(&real) > mean(&after) + 1.0, "D(reference) {} vs D(policy) {}", mean(&real), mean(&after));
        assert!(stats.updates == 20 && stats.loss.is_finite());

        let dir = std::env::temp_dir().join(format!("ictrl-amp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        amp.save(&dir).expect("save");
        let mut back = Amp::new(&config, &tracks, 99).expect("amp");
        back.restore(&dir, &amp.state()).expect("restore");
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(back.discriminate(&fake).expect("d"), amp.discriminate(&fake).expect("d"));
        // The replay buffer is not saved: fill both with the same rows (16 × 4 fills the ring of 64).
        for learner in [&mut amp, &mut back] {
            for _ in 0..16 {
                learner.reward(&fake).expect("reward");
            }
            learner.update();
        }
        assert_eq!(back.discriminate(&fake).expect("d"), amp.discriminate(&fake).expect("d"), "Adam state and stream restored");
        assert_eq!(back.state(), amp.state());
        let mut nan = fake.clone();
        nan[3] = f32::NAN;
        let rewards = amp.reward(&nan).expect("reward");
        assert_eq!(rewards[0], 0.0, "a transition that is not finite earns nothing");
    }
}
