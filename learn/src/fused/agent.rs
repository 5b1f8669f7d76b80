//! The actor and the critic as flat parameter groups with their gradients and Adam moments, converted
//! to and from burn's modules and optimizer record at checkpoint boundaries.

use std::path::Path;

use burn::module::{Param, ParamId};
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::TensorData;
use burn_pack::{DType, Reader, Scalar, Writer};

use super::kernels::{self, AdamStep};
use super::mlp::{self, InferBuffers, MlpShape, Net, Workspace};
use crate::error::{LearnError, Result};
use crate::networks::{Actor, ActorConfig, Agent, Critic, CriticConfig, Mlp};

/// Adam's β₁, β₂ (burn's and PyTorch's defaults) and ε (CleanRL's 1e-5).
pub const ADAM_BETAS: (f32, f32) = (0.9, 0.999);
pub const ADAM_EPS: f32 = 1e-5;

/// One tensor's worth of trainable values with its gradient and Adam moments.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamGroup {
    pub value: Vec<f32>,
    pub grad: Vec<f32>,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

impl ParamGroup {
    fn new(value: Vec<f32>) -> Self {
        let n = value.len();
        Self { value, grad: vec![0.0; n], m: vec![0.0; n], v: vec![0.0; n] }
    }
}

/// The policy network: the mean MLP and the state-independent `log σ`.
#[derive(Debug, Clone)]
pub struct PolicyNet {
    pub shape: MlpShape,
    pub mlp: ParamGroup,
    pub log_std: ParamGroup,
    pub ws: Workspace,
    infer: InferBuffers,
}

/// The value network.
#[derive(Debug, Clone)]
pub struct ValueNet {
    pub shape: MlpShape,
    pub mlp: ParamGroup,
    pub ws: Workspace,
    infer: InferBuffers,
}

impl PolicyNet {
    /// Means `[rows, action_dim]` for normalised observations `[rows, obs_dim]`, nothing kept.
    pub fn mean(&mut self, obs: &[f32], rows: usize) -> &[f32] {
        mlp::infer(&self.shape, &self.mlp.value, obs, rows, &mut self.infer)
    }

    /// Training forward pass; the means are `self.ws.out`.
    pub fn forward(&mut self, obs: &[f32], rows: usize) {
        mlp::forward(&self.shape, &self.mlp.value, obs, rows, &mut self.ws);
    }

    /// Backward of the last [`Self::forward`] on `obs` with `∂loss/∂mean`; `d_log_std` is written as is.
    pub fn backward(&mut self, obs: &[f32], d_mean: &[f32], d_log_std: &[f32]) {
        mlp::backward(&self.shape, &self.mlp.value, obs, &mut self.ws, d_mean, &mut self.mlp.grad);
        self.log_std.grad.copy_from_slice(d_log_std);
    }
}

impl PolicyNet {
    /// `Σ g²` over this network's gradients.
    pub fn grad_squares(&self) -> f64 {
        kernels::sum_squares(&self.mlp.grad) + kernels::sum_squares(&self.log_std.grad)
    }
}

impl ValueNet {
    /// `Σ g²` over this network's gradients.
    pub fn grad_squares(&self) -> f64 {
        kernels::sum_squares(&self.mlp.grad)
    }

    /// Values `[rows]` for normalised critic observations `[rows, obs_dim]`, nothing kept.
    pub fn value(&mut self, obs: &[f32], rows: usize) -> &[f32] {
        mlp::infer(&self.shape, &self.mlp.value, obs, rows, &mut self.infer)
    }

    /// Training forward pass; the values are `self.ws.out`.
    pub fn forward(&mut self, obs: &[f32], rows: usize) {
        mlp::forward(&self.shape, &self.mlp.value, obs, rows, &mut self.ws);
    }

    pub fn backward(&mut self, obs: &[f32], d_value: &[f32]) {
        mlp::backward(&self.shape, &self.mlp.value, obs, &mut self.ws, d_value, &mut self.mlp.grad);
    }
}

/// Actor and critic, trained by one Adam with one global gradient norm.
#[derive(Debug, Clone)]
pub struct FusedAgent {
    pub actor: PolicyNet,
    pub critic: ValueNet,
    /// Adam steps taken.
    pub adam_time: usize,
    /// burn's parameter ids in visiting order (actor layers, `log_std`, critic layers), kept so that the
    /// module record and the optimizer record written at a checkpoint refer to each other.
    ids: Vec<ParamId>,
}

/// Shapes of the MLP parameters in visiting order: `[d_in, d_out]` weights and `[d_out]` biases.
fn mlp_tensor_shapes(shape: &MlpShape) -> Vec<Vec<usize>> {
    (0..shape.layers())
        .flat_map(|l| {
            let (i, o) = shape.layer_dims(l);
            [vec![i, o], vec![o]]
        })
        .collect()
}

impl FusedAgent {
    /// A fresh agent with the initial weights of the configs (burn's initialisation, copied).
    pub fn new(actor: &ActorConfig, critic: &CriticConfig) -> Result<Self> {
        Self::from_burn(&Agent::new(actor, critic, &Device::flex()))
    }

    /// Copies the weights and parameter ids of a burn agent (Adam state empty).
    pub fn from_burn(agent: &Agent) -> Result<Self> {
        let mut ids = Vec::new();
        let (actor_shape, actor_mlp) = flatten_mlp(&agent.actor.mlp, &mut ids)?;
        ids.push(agent.actor.log_std.id);
        let log_std = values(agent.actor.log_std.val())?;
        if !log_std.iter().all(|x| x.is_finite()) {
            return Err(LearnError::Invalid("the actor's log_std is not finite".into()));
        }
        if log_std.len() != actor_shape.output_dim() {
            return Err(LearnError::Invalid(format!(
                "log_std of {} values for {} actions",
                log_std.len(),
                actor_shape.output_dim()
            )));
        }
        let (critic_shape, critic_mlp) = flatten_mlp(&agent.critic.mlp, &mut ids)?;
        Ok(Self {
            actor: PolicyNet {
                shape: actor_shape,
                mlp: ParamGroup::new(actor_mlp),
                log_std: ParamGroup::new(log_std),
                ws: Workspace::default(),
                infer: InferBuffers::default(),
            },
            critic: ValueNet {
                shape: critic_shape,
                mlp: ParamGroup::new(critic_mlp),
                ws: Workspace::default(),
                infer: InferBuffers::default(),
            },
            adam_time: 0,
            ids,
        })
    }

    /// The weights as a burn agent on the CPU device, with this agent's parameter ids.
    pub fn to_burn(&self) -> Agent {
        self.to_burn_on(&Device::flex())
    }

    /// The weights as a burn agent on `device` (an autodiff device gives a trainable agent).
    pub fn to_burn_on(&self, device: &Device) -> Agent {
        let mut ids = self.ids.iter().copied();
        let actor_mlp = unflatten_mlp(&self.actor.shape, &self.actor.mlp.value, &mut ids, device);
        let log_std_id = ids.next().unwrap_or_default();
        let log_std = param(log_std_id, tensor(&self.actor.log_std.value, &[self.actor.log_std.value.len()], device));
        let critic_mlp = unflatten_mlp(&self.critic.shape, &self.critic.mlp.value, &mut ids, device);
        Agent { actor: Actor { mlp: actor_mlp, log_std }, critic: Critic { mlp: critic_mlp } }
    }

    /// The groups in visiting order with their tensor shapes: each MLP group holds several burn tensors.
    fn groups(&self) -> [(&ParamGroup, Vec<Vec<usize>>); 3] {
        [
            (&self.actor.mlp, mlp_tensor_shapes(&self.actor.shape)),
            (&self.actor.log_std, vec![vec![self.actor.log_std.value.len()]]),
            (&self.critic.mlp, mlp_tensor_shapes(&self.critic.shape)),
        ]
    }

    /// Global gradient norm over every parameter, clipping to `max_norm` (PyTorch's `clip_grad_norm_`:
    /// scale by `max_norm / (‖g‖ + 1e-6)` when that is below 1), then one Adam step. Returns `‖g‖` before
    /// clipping.
    pub fn clip_and_step(&mut self, learning_rate: f64, max_norm: f64) -> f64 {
        let squares = self.actor.grad_squares() + self.critic.grad_squares();
        self.clip_and_step_with(learning_rate, max_norm, squares)
    }

    /// [`Self::clip_and_step`] with `Σ g²` over every gradient already computed (by the threads that
    /// formed them: [`PolicyNet::grad_squares`], [`ValueNet::grad_squares`]).
    pub fn clip_and_step_with(&mut self, learning_rate: f64, max_norm: f64, grad_squares: f64) -> f64 {
        let norm = grad_squares.sqrt();
        let factor = max_norm / (norm + 1e-6);
        self.adam_time += 1;
        let step = AdamStep {
            beta_1: ADAM_BETAS.0,
            beta_2: ADAM_BETAS.1,
            epsilon: ADAM_EPS,
            learning_rate: learning_rate as f32,
            grad_scale: if factor < 1.0 { factor as f32 } else { 1.0 },
            time: i32::try_from(self.adam_time).unwrap_or(i32::MAX),
        };
        // Memory-bound (four passes' worth of traffic over ~1 M values): the actor's and the critic's halves
        // on the two cores.
        let adam = |g: &mut ParamGroup| kernels::adam(&mut g.value, &g.grad, &mut g.m, &mut g.v, step);
        let (actor, critic) = (&mut self.actor, &mut self.critic);
        rayon::join(
            || {
                adam(&mut actor.mlp);
                adam(&mut actor.log_std);
            },
            || adam(&mut critic.mlp),
        );
        norm
    }

    /// Writes the Adam state as burn's optimizer record (burnpack): per parameter id, the tensors
    /// `{id}.momentum.moment_1` and `{id}.momentum.moment_2`, the scalars `{id}.momentum.time` and
    /// `{id}.__rank`; `burn::optim::AdamConfig::init().load(path)` reads it. No state is written before
    /// the first step (as burn).
    pub fn save_optimizer(&self, path: &Path) -> Result<()> {
        let mut tensors = Vec::new();
        let mut scalars = Vec::new();
        if self.adam_time > 0 {
            let mut ids = self.ids.iter();
            for (group, shapes) in self.groups() {
                let mut at = 0;
                for shape in shapes {
                    let n: usize = shape.iter().product();
                    let id = ids.next().copied().unwrap_or_default().val();
                    for (leaf, data) in [("moment_1", &group.m[at..at + n]), ("moment_2", &group.v[at..at + n])] {
                        let (bytes, shape, dtype) = TensorData::new(data.to_vec(), shape.clone()).into_parts();
                        tensors.push(burn_pack::Tensor::new(format!("{id}.momentum.{leaf}"), dtype, shape, Some(id), bytes));
                    }
                    scalars.push((format!("{id}.momentum.time"), Scalar::from(self.adam_time)));
                    scalars.push((format!("{id}.__rank"), Scalar::from(shape.len())));
                    at += n;
                }
            }
        }
        let mut writer = Writer::new(tensors);
        for (key, value) in scalars {
            writer = writer.with_scalar(&key, value);
        }
        writer.write_to_file(path).map_err(|e| LearnError::corrupt(path, e))
    }

    /// Reads burn's optimizer record of an Adam over this agent's parameters (written by
    /// [`Self::save_optimizer`] or by burn's `ModuleOptimizer::save`). A record without state (saved
    /// before the first step) leaves the moments at zero.
    pub fn load_optimizer(&mut self, path: &Path) -> Result<()> {
        let corrupt = |detail: String| LearnError::CorruptCheckpoint { path: path.to_path_buf(), detail };
        crate::error::require_file(path)?;
        let reader = Reader::from_file(path).map_err(|e| corrupt(e.to_string()))?;
        let scalars = reader.scalars().clone();
        let mut moments = std::collections::HashMap::new();
        for t in reader.into_tensors().map_err(|e| corrupt(e.to_string()))? {
            let (name, dtype, shape, _id, bytes) = t.into_parts().map_err(|e| corrupt(e.to_string()))?;
            if dtype != DType::F32 {
                return Err(corrupt(format!("{name} is {dtype:?}, not f32")));
            }
            let data: Vec<f32> =
                TensorData::from_bytes(bytes, shape, dtype).try_into_vec().map_err(|e| corrupt(format!("{name}: {e:?}")))?;
            moments.insert(name, data);
        }
        if moments.is_empty() {
            self.adam_time = 0;
            return Ok(());
        }
        let mut time = None;
        let mut ids = self.ids.clone().into_iter();
        let mut loaded = Vec::new();
        for (group, shapes) in self.groups() {
            let (mut m, mut v) = (Vec::with_capacity(group.m.len()), Vec::with_capacity(group.v.len()));
            for shape in shapes {
                let n: usize = shape.iter().product();
                let id = ids.next().unwrap_or_default().val();
                let mut take = |leaf: &str, into: &mut Vec<f32>| -> Result<()> {
                    let name = format!("{id}.momentum.{leaf}");
                    let data = moments.remove(&name).ok_or_else(|| corrupt(format!("no {name} for parameter {id}")))?;
                    if data.len() != n {
                        return Err(corrupt(format!("{name} has {} values, the parameter {n}", data.len())));
                    }
                    if !data.iter().all(|x| x.is_finite() && (leaf == "moment_1" || *x >= 0.0)) {
                        return Err(corrupt(format!("{name} holds values that are not finite (or a negative second moment)")));
                    }
                    into.extend(data);
                    Ok(())
                };
                take("moment_1", &mut m)?;
                take("moment_2", &mut v)?;
                let t = scalars
                    .get(&format!("{id}.momentum.time"))
                    .and_then(|s| usize::try_from(*s).ok())
                    .ok_or_else(|| corrupt(format!("no step count for parameter {id}")))?;
                if time.is_some_and(|t0| t0 != t) {
                    return Err(corrupt("parameters at different Adam steps".into()));
                }
                time = Some(t);
            }
            loaded.push((m, v));
        }
        let mut loaded = loaded.into_iter();
        for g in [&mut self.actor.mlp, &mut self.actor.log_std, &mut self.critic.mlp] {
            if let Some((m, v)) = loaded.next() {
                g.m = m;
                g.v = v;
            }
        }
        self.adam_time = time.unwrap_or(0);
        Ok(())
    }

    /// Every trainable value in visiting order (tests compare agents with it).
    pub fn weights(&self) -> Vec<f32> {
        [&self.actor.mlp, &self.actor.log_std, &self.critic.mlp].iter().flat_map(|g| g.value.iter().copied()).collect()
    }
}

fn values<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>> {
    t.into_data().try_into_vec::<f32>().map_err(|e| LearnError::Invalid(format!("tensor data: {e:?}")))
}

/// A trainable parameter (as burn's modules make them) with the given id.
fn param<const D: usize>(id: ParamId, value: Tensor<D>) -> Param<Tensor<D>> {
    let mut p = Param::from_tensor(value);
    p.id = id;
    p
}

fn tensor<const D: usize>(data: &[f32], shape: &[usize], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(data.to_vec(), shape.to_vec()), device)
}

/// A burn MLP's weights for inference.
pub fn net_from_burn(m: &Mlp) -> Result<Net> {
    let (shape, params) = flatten_mlp(m, &mut Vec::new())?;
    Ok(Net { shape, params })
}

/// A burn MLP's weights, flat (see [`super::mlp`]), and its parameter ids pushed onto `ids`.
fn flatten_mlp(m: &Mlp, ids: &mut Vec<ParamId>) -> Result<(MlpShape, Vec<f32>)> {
    let layers: Vec<&Linear> = m.hidden.iter().chain(std::iter::once(&m.output)).collect();
    let [d_input, _] = layers[0].weight.val().dims();
    let [_, d_output] = m.output.weight.val().dims();
    let hidden_size = m.hidden.first().map_or(0, |l| l.weight.val().dims()[1]);
    let shape = MlpShape::new(d_input, hidden_size, m.hidden.len(), d_output);
    let mut flat = Vec::with_capacity(shape.num_params());
    for (l, layer) in layers.iter().enumerate() {
        let want = shape.layer_dims(l);
        let [d_in, d_out] = layer.weight.val().dims();
        if (d_in, d_out) != want {
            return Err(LearnError::Invalid(format!("layer {l} is {d_in} × {d_out}, expected {want:?}")));
        }
        let Some(bias) = &layer.bias else {
            return Err(LearnError::Invalid(format!("layer {l} has no bias")));
        };
        ids.push(layer.weight.id);
        ids.push(bias.id);
        flat.extend(values(layer.weight.val())?);
        flat.extend(values(bias.val())?);
    }
    if let Some(i) = flat.iter().position(|x| !x.is_finite()) {
        return Err(LearnError::Invalid(format!("weight {i} of the network is {} (not a finite number)", flat[i])));
    }
    Ok((shape, flat))
}

fn unflatten_mlp(shape: &MlpShape, flat: &[f32], ids: &mut impl Iterator<Item = ParamId>, device: &Device) -> Mlp {
    let mut at = 0;
    let mut layers: Vec<Linear> = (0..shape.layers())
        .map(|l| {
            let (d_in, d_out) = shape.layer_dims(l);
            let w = &flat[at..at + d_in * d_out];
            let b = &flat[at + d_in * d_out..at + d_in * d_out + d_out];
            at += d_in * d_out + d_out;
            let weight = param(ids.next().unwrap_or_default(), tensor(w, &[d_in, d_out], device));
            let bias = param(ids.next().unwrap_or_default(), tensor(b, &[d_out], device));
            Linear { weight, bias: Some(bias) }
        })
        .collect();
    let output = layers.pop().expect("an MLP has an output layer");
    Mlp { hidden: layers, output }
}
