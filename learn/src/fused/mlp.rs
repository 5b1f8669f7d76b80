//! One MLP (`hidden_layers` × (Linear → ELU), then a linear output) over a flat parameter vector:
//! forward with the activations kept, backward into a flat gradient vector, and inference.
//!
//! Layout: layer after layer, each its weight `[d_in, d_out]` row-major (burn's `Linear` layout) then its
//! bias `[d_out]`, the order in which burn visits a `networks::Mlp`'s parameters. Rows of every matrix
//! are samples.
//!
//! Batches go through GEMM and the vectorised ELU. A single row (a controller's action for one step: the
//! player, rollouts, evaluation) goes through matrix-vector products with fused multiply-adds and the
//! standard library's `expm1`, the arithmetic of the batch-1 path that the shipped policies were evaluated
//! with, so they play and evaluate bit for bit as before.

use super::kernels::{self, MatRef};

/// The sizes of an MLP: `dims = [d_input, hidden, …, hidden, d_output]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MlpShape {
    dims: Vec<usize>,
}

/// Where one layer lives in the flat parameters.
#[derive(Debug, Clone, Copy)]
struct LayerAt {
    w: usize,
    b: usize,
    d_in: usize,
    d_out: usize,
}

impl MlpShape {
    pub fn new(d_input: usize, hidden_size: usize, hidden_layers: usize, d_output: usize) -> Self {
        let mut dims = vec![d_input];
        dims.extend(std::iter::repeat_n(hidden_size, hidden_layers));
        dims.push(d_output);
        Self { dims }
    }

    pub fn input_dim(&self) -> usize {
        self.dims[0]
    }

    pub fn output_dim(&self) -> usize {
        self.dims[self.dims.len() - 1]
    }

    /// Linear layers, the output layer included.
    pub fn layers(&self) -> usize {
        self.dims.len() - 1
    }

    /// `(d_in, d_out)` of layer `l`.
    pub fn layer_dims(&self, l: usize) -> (usize, usize) {
        (self.dims[l], self.dims[l + 1])
    }

    pub fn num_params(&self) -> usize {
        (0..self.layers()).map(|l| self.dims[l] * self.dims[l + 1] + self.dims[l + 1]).sum()
    }

    fn layer(&self, l: usize) -> LayerAt {
        let w = (0..l).map(|i| self.dims[i] * self.dims[i + 1] + self.dims[i + 1]).sum();
        let (d_in, d_out) = self.layer_dims(l);
        LayerAt { w, b: w + d_in * d_out, d_in, d_out }
    }

    /// Floating-point operations of one forward pass over `rows` samples (multiply-adds count two).
    pub fn forward_flops(&self, rows: usize) -> f64 {
        (0..self.layers()).map(|l| 2.0 * (rows * self.dims[l] * self.dims[l + 1]) as f64).sum()
    }
}

/// The activations of one forward pass, kept for the backward pass, and the backward's scratch.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// Output of each hidden layer after ELU, `[rows, hidden]`.
    hidden: Vec<Vec<f32>>,
    /// The network's output, `[rows, d_output]`.
    pub out: Vec<f32>,
    /// Gradient flowing backward, two buffers used in turn.
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
    rows: usize,
}

impl Workspace {
    /// Rows of the last forward pass.
    pub fn rows(&self) -> usize {
        self.rows
    }
}

/// ELU on a layer's output: the batch-1 arithmetic for one row, the vectorised kernel for batches.
fn activate(h: &mut [f32], rows: usize) {
    if rows == 1 { kernels::elu_libm(h) } else { kernels::elu(h) }
}

/// `out = x·W + b` for a layer (`out` resized to `rows × d_out`).
fn linear(params: &[f32], at: LayerAt, x: &[f32], rows: usize, out: &mut Vec<f32>) {
    let (w, b) = (&params[at.w..at.b], &params[at.b..at.b + at.d_out]);
    out.clear();
    if rows == 1 {
        out.extend_from_slice(b);
        kernels::gemv_acc(w, &x[..at.d_in], out);
        return;
    }
    for _ in 0..rows {
        out.extend_from_slice(b);
    }
    kernels::matmul(out, MatRef::row_major(x, rows, at.d_in), MatRef::row_major(w, at.d_in, at.d_out), true);
}

/// Forward pass over `rows` samples of `x` (`[rows, d_input]`), keeping what [`backward`] needs; the result
/// is `ws.out`.
pub fn forward(shape: &MlpShape, params: &[f32], x: &[f32], rows: usize, ws: &mut Workspace) {
    assert_eq!(params.len(), shape.num_params(), "parameters of another shape");
    assert_eq!(x.len(), rows * shape.input_dim(), "input of {} values for {rows} rows", x.len());
    let hidden = shape.layers() - 1;
    ws.hidden.resize_with(hidden, Vec::new);
    ws.rows = rows;
    for l in 0..hidden {
        let (done, rest) = ws.hidden.split_at_mut(l);
        let input: &[f32] = if l == 0 { x } else { &done[l - 1] };
        linear(params, shape.layer(l), input, rows, &mut rest[0]);
        activate(&mut rest[0], rows);
    }
    let input: &[f32] = if hidden == 0 { x } else { &ws.hidden[hidden - 1] };
    linear(params, shape.layer(hidden), input, rows, &mut ws.out);
}

/// Backward pass of the last [`forward`] (same `x` and `params`): given `d_out = ∂loss/∂out`
/// (`[rows, d_output]`), writes `∂loss/∂params` into `grads` (overwritten, same layout as `params`). The
/// gradient with respect to `x` is not formed.
pub fn backward(shape: &MlpShape, params: &[f32], x: &[f32], ws: &mut Workspace, d_out: &[f32], grads: &mut [f32]) {
    let rows = ws.rows;
    assert_eq!(grads.len(), params.len(), "gradient buffer of another shape");
    assert_eq!(d_out.len(), rows * shape.output_dim(), "output gradient of another shape");
    let hidden = shape.layers() - 1;
    let mut d = std::mem::take(&mut ws.grad_a);
    let mut next = std::mem::take(&mut ws.grad_b);
    d.clear();
    d.extend_from_slice(d_out);
    for l in (0..=hidden).rev() {
        let at = shape.layer(l);
        let input: &[f32] = if l == 0 { x } else { &ws.hidden[l - 1] };
        let (gw, gb) = grads[at.w..at.b + at.d_out].split_at_mut(at.d_in * at.d_out);
        // ∂W = inputᵀ·d, ∂b = Σ_rows d
        kernels::matmul(gw, MatRef::row_major(input, rows, at.d_in).t(), MatRef::row_major(&d, rows, at.d_out), false);
        kernels::column_sums(&d, gb);
        if l > 0 {
            // ∂input = d·Wᵀ, then through the ELU that produced the input.
            next.resize(rows * at.d_in, 0.0);
            let w = &params[at.w..at.b];
            kernels::matmul(&mut next, MatRef::row_major(&d, rows, at.d_out), MatRef::row_major(w, at.d_in, at.d_out).t(), false);
            kernels::elu_backward(&ws.hidden[l - 1], &mut next);
            std::mem::swap(&mut d, &mut next);
        }
    }
    ws.grad_a = d;
    ws.grad_b = next;
}

/// Inference buffers: two activations used in turn.
#[derive(Debug, Clone, Default)]
pub struct InferBuffers {
    a: Vec<f32>,
    b: Vec<f32>,
}

/// The output of the network for `rows` samples of `x`, nothing kept; one row goes through matrix-vector
/// products.
pub fn infer<'a>(shape: &MlpShape, params: &[f32], x: &[f32], rows: usize, buf: &'a mut InferBuffers) -> &'a [f32] {
    assert_eq!(params.len(), shape.num_params(), "parameters of another shape");
    assert_eq!(x.len(), rows * shape.input_dim(), "input of {} values for {rows} rows", x.len());
    let hidden = shape.layers() - 1;
    let InferBuffers { a, b } = buf;
    for l in 0..hidden {
        let input: &[f32] = if l == 0 { x } else { a };
        linear(params, shape.layer(l), input, rows, b);
        activate(b, rows);
        std::mem::swap(a, b);
    }
    let input: &[f32] = if hidden == 0 { x } else { a };
    linear(params, shape.layer(hidden), input, rows, b);
    b
}

/// An MLP's shape and weights for inference only (a loaded policy).
#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    pub shape: MlpShape,
    pub params: Vec<f32>,
}

impl Net {
    /// The outputs `[rows, d_output]` for inputs `[rows, d_input]` (one row: matrix-vector products).
    pub fn forward(&self, x: &[f32], rows: usize) -> Vec<f32> {
        infer(&self.shape, &self.params, x, rows, &mut InferBuffers::default()).to_vec()
    }
}
