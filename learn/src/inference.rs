//! Batch-1 inference of a trained MLP with plain matrix-vector products.
//!
//! A real-time controller (the browser player, a robot) asks for one action at a time. Through the tensor
//! library that cost about 105 µs for the 8 × 256 actor (`ictrl bench policy`), much of it per-operation
//! overhead: 17 tensor operations, each allocating, for 0.5 M multiply-adds. This copies the weights once
//! into column-major matrices (each input's weights to every output contiguous, as burn stores them) and
//! runs the same layers as `y = b + Σ_j x_j W[:, j]` with ELU in place. On x86-64 CPUs with AVX2 and FMA
//! (checked at run time) the loop is compiled for them, eight multiply-adds per instruction. Batches keep
//! going through burn, where matrix-matrix products pay off.
//!
//! Results equal burn's up to float rounding (summation order, fused multiply-add): relative differences
//! of about 1e-6 (see the tests).

use burn::nn::Linear;

use crate::error::Result;
use crate::networks::Mlp;
use crate::ppo::to_vec;

/// One dense layer: `w` is `[out, in]` column-major.
#[derive(Debug, Clone)]
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    d_in: usize,
}

impl Dense {
    fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut y = self.b.clone();
        gemv(&self.w, x, &mut y);
        y
    }
}

/// An [`Mlp`]'s weights for batch-1 inference: hidden layers with ELU (α = 1), then a linear output.
#[derive(Debug, Clone)]
pub struct DenseMlp {
    hidden: Vec<Dense>,
    output: Dense,
}

impl DenseMlp {
    /// Copies the weights of `mlp`.
    pub fn from_mlp(mlp: &Mlp) -> Result<Self> {
        Ok(Self { hidden: mlp.hidden.iter().map(dense).collect::<Result<_>>()?, output: dense(&mlp.output)? })
    }

    /// Input length.
    pub fn input_dim(&self) -> usize {
        self.hidden.first().unwrap_or(&self.output).d_in
    }

    /// `x` (length [`Self::input_dim`]) through the network.
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut x = x.to_vec();
        for layer in &self.hidden {
            x = layer.forward(&x);
            for v in &mut x {
                if *v < 0.0 {
                    *v = v.exp_m1();
                }
            }
        }
        self.output.forward(&x)
    }
}

/// `y += W x` for `W` of `[y.len(), x.len()]`, column-major.
fn gemv(w: &[f32], x: &[f32], y: &mut [f32]) {
    debug_assert_eq!(w.len(), x.len() * y.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // The one unsafe call of the project (`unsafe_code` is denied elsewhere): calling a function compiled
        // for CPU features is sound once they are detected.
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        #[allow(unsafe_code)]
        unsafe {
            gemv_avx2_fma(w, x, y)
        };
        return;
    }
    gemv_portable(w, x, y);
}

fn gemv_portable(w: &[f32], x: &[f32], y: &mut [f32]) {
    for (col, &xj) in w.chunks_exact(y.len()).zip(x) {
        for (yi, &wij) in y.iter_mut().zip(col) {
            *yi += wij * xj;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn gemv_avx2_fma(w: &[f32], x: &[f32], y: &mut [f32]) {
    for (col, &xj) in w.chunks_exact(y.len()).zip(x) {
        for (yi, &wij) in y.iter_mut().zip(col) {
            *yi = wij.mul_add(xj, *yi);
        }
    }
}

fn dense(layer: &Linear) -> Result<Dense> {
    let [d_in, d_out] = layer.weight.val().dims();
    let w = to_vec(layer.weight.val())?;
    let b = match &layer.bias {
        Some(b) => to_vec(b.val())?,
        None => vec![0.0; d_out],
    };
    // burn's weight is [in, out] row-major: row j (input j's weights to every output) is column j of W.
    Ok(Dense { w, b, d_in })
}

#[cfg(test)]
mod tests {
    use burn::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::networks::ActorConfig;
    use crate::ppo::tensor2;

    #[test]
    fn the_cpu_specific_and_portable_products_agree() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (rows, cols) = (37, 53); // not multiples of the vector width
        let w: Vec<f32> = (0..rows * cols).map(|_| rng.random_range(-1.0..1.0)).collect();
        let x: Vec<f32> = (0..cols).map(|_| rng.random_range(-1.0..1.0)).collect();
        let b: Vec<f32> = (0..rows).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (mut fast, mut portable) = (b.clone(), b.clone());
        gemv(&w, &x, &mut fast);
        gemv_portable(&w, &x, &mut portable);
        for i in 0..rows {
            let exact: f64 = b[i] as f64 + (0..cols).map(|j| w[j * rows + i] as f64 * x[j] as f64).sum::<f64>();
            assert!((fast[i] as f64 - exact).abs() < 1e-4 && (portable[i] as f64 - exact).abs() < 1e-4, "row {i}");
        }
    }

    #[test]
    fn dense_inference_equals_the_tensor_forward() {
        let device = Device::flex();
        // Hidden gain √2 and output gain 1 so that the outputs are of order 1 (a trained actor's are).
        let actor = ActorConfig::new(96, 16).with_output_gain(1.0).with_init_seed(3).init(&device);
        let dense = DenseMlp::from_mlp(&actor.mlp).expect("dense");
        assert_eq!(dense.input_dim(), 96);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..20 {
            let obs: Vec<f32> = (0..96).map(|_| rng.random_range(-3.0..3.0)).collect();
            let want = to_vec(actor.forward(tensor2(obs.clone(), 1, 96, &device))).expect("burn");
            let got = dense.forward(&obs);
            assert_eq!(got.len(), 16);
            let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
            assert!(scale > 0.1, "outputs of order 1, got {scale}");
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-4 * scale, "{g} vs {w}");
            }
        }
    }
}
