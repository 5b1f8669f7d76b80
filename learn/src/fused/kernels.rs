//! The numeric kernels of the fused networks, and the only `unsafe` code of the learn crate.
//!
//! - [`matmul`]: `C (+)= A·B` on the `gemm` crate (runtime dispatch to AVX-512, AVX2+FMA or SSE kernels).
//!   Its entry point takes raw pointers and strides; [`MatRef`] checks every extent against its slice
//!   before the call, so the public functions here are safe.
//! - [`gemv_acc`]: `y += xᵀW` for one input row (batch-1 inference), where a GEMM's packing costs more than
//!   the product.
//! - [`elu`] / [`elu_backward`]: ELU (α = 1) with a branch-free, vectorisable `expm1`; [`elu_libm`], the
//!   standard library's, for batch-1 inference.
//! - [`adam`]: gradient scaling and one Adam step over a flat parameter slice, with burn's formula.
//!
//! The element-wise kernels are written once as plain loops (`*_body`, `#[inline(always)]`) and compiled
//! three times: as is, and inside `#[target_feature]` functions for AVX2 + FMA and for AVX-512, chosen at
//! run time by what the CPU has, so the release build (plain x86-64) still gets 8- or 16-wide vectors.
#![allow(unsafe_code)]

/// A read-only matrix view: element `(i, j)` is `data[i·rs + j·cs]`.
#[derive(Debug, Clone, Copy)]
pub struct MatRef<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> MatRef<'a> {
    /// `data` as a row-major `rows × cols` matrix. Panics if `data` is shorter.
    pub fn row_major(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert!(data.len() >= rows * cols, "{} values for a {rows} × {cols} matrix", data.len());
        Self { data, rows, cols, rs: cols, cs: 1 }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self { data: self.data, rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs }
    }

    /// One past the largest index the view reads.
    fn extent(&self) -> usize {
        if self.rows == 0 || self.cols == 0 { 0 } else { (self.rows - 1) * self.rs + (self.cols - 1) * self.cs + 1 }
    }
}

/// `c = a·b`, or `c += a·b` when `accumulate`; `c` is row-major `a.rows × b.cols`. Single-threaded (the
/// networks run one per core). Panics on mismatched shapes.
pub fn matmul(c: &mut [f32], a: MatRef<'_>, b: MatRef<'_>, accumulate: bool) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(b.rows, k, "inner dimensions differ: {m} × {k} times {} × {n}", b.rows);
    assert_eq!(c.len(), m * n, "destination of {} values for a {m} × {n} product", c.len());
    assert!(a.extent() <= a.data.len() && b.extent() <= b.data.len(), "a view reaches past its slice");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c.fill(0.0);
        }
        return;
    }
    let stride = |s: usize| isize::try_from(s).expect("stride fits isize");
    // SAFETY: `c` holds exactly m·n values written row-major (row stride n, column stride 1); every element
    // the kernel reads of `a` and `b` lies below their extents, checked above against the slices' lengths.
    // The slices are borrowed for the whole call and `c` is exclusive, so nothing aliases the destination.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            stride(n),
            accumulate,
            a.data.as_ptr(),
            stride(a.cs),
            stride(a.rs),
            b.data.as_ptr(),
            stride(b.cs),
            stride(b.rs),
            1.0, // dst := 1·dst + 1·(a·b) when accumulating; dst is not read otherwise
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// Whether the AVX2 + FMA versions of the element-wise kernels can run (cached by the standard library).
#[cfg(target_arch = "x86_64")]
fn avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// Whether the AVX-512 versions can run.
#[cfg(target_arch = "x86_64")]
fn avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f") && avx2_fma()
}

/// Runs `$body(args…)` compiled for AVX-512 or AVX2 + FMA when the CPU has them, else the plain build.
macro_rules! dispatch {
    ($body:ident, ($($arg:ident: $ty:ty),*)) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx2,fma")]
        fn wide($($arg: $ty),*) {
            $body($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn narrow($($arg: $ty),*) {
            $body($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        {
            if avx512() {
                // SAFETY: calling a function compiled for CPU features is sound once they are detected: the
                // CPU has AVX-512F, AVX2 and FMA (checked just above).
                unsafe { wide($($arg),*) };
                return;
            }
            if avx2_fma() {
                // SAFETY: as above, for AVX2 and FMA.
                unsafe { narrow($($arg),*) };
                return;
            }
        }
        $body($($arg),*)
    };
}

/// `y += xᵀW` for `W` row-major `[x.len(), y.len()]` (burn's `[in, out]` weight layout), input by input.
/// With AVX2 + FMA each step is a fused multiply-add (one rounding), else a multiply and an add.
pub fn gemv_acc(w: &[f32], x: &[f32], y: &mut [f32]) {
    assert_eq!(w.len(), x.len() * y.len(), "a {} × {} matrix of {} values", x.len(), y.len(), w.len());
    #[cfg(target_arch = "x86_64")]
    if avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        unsafe { gemv_fma(w, x, y) };
        return;
    }
    gemv_body(w, x, y);
}

fn gemv_body(w: &[f32], x: &[f32], y: &mut [f32]) {
    for (row, &xj) in w.chunks_exact(y.len()).zip(x) {
        for (yi, &wij) in y.iter_mut().zip(row) {
            *yi += wij * xj;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn gemv_fma(w: &[f32], x: &[f32], y: &mut [f32]) {
    for (row, &xj) in w.chunks_exact(y.len()).zip(x) {
        for (yi, &wij) in y.iter_mut().zip(row) {
            *yi = wij.mul_add(xj, *yi);
        }
    }
}

/// ELU with α = 1 in place through the standard library's `expm1` (one call per negative value): the
/// batch-1 path, whose results must not change under a policy already evaluated with it.
pub fn elu_libm(x: &mut [f32]) {
    for v in x.iter_mut() {
        if *v < 0.0 {
            *v = v.exp_m1();
        }
    }
}

/// ELU with α = 1 in place: `x` for `x > 0`, `eˣ − 1` otherwise.
pub fn elu(x: &mut [f32]) {
    dispatch!(elu_body, (x: &mut [f32]));
}

/// `ELU(x) = max(x, 0) + (e^min(x, 0) − 1)`: the second term is 0 for `x ≥ 0` and the first for `x ≤ 0`, so
/// there is no select (and no masked store) in the vectorised loop.
#[inline(always)]
fn elu_body(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = v.max(0.0) + expm1_nonpositive(v.min(0.0));
    }
}

/// `d ⊙ ELU'(pre)` in place, from the layer's output `h = ELU(pre)`: ELU' is 1 where `h > 0` and
/// `e^pre = h + 1` elsewhere, so the pre-activation is not needed.
pub fn elu_backward(h: &[f32], d: &mut [f32]) {
    assert_eq!(h.len(), d.len());
    dispatch!(elu_backward_body, (h: &[f32], d: &mut [f32]));
}

#[inline(always)]
fn elu_backward_body(h: &[f32], d: &mut [f32]) {
    for (dv, &hv) in d.iter_mut().zip(h) {
        let slope = if hv > 0.0 { 1.0 } else { hv + 1.0 };
        *dv *= slope;
    }
}

/// `eˣ − 1` for `x ≤ 0`, branch-free so that loops over it vectorise. `x = n·ln 2 + r` with `|r| ≤ ln 2 / 2`
/// (Cody–Waite split of ln 2), `eʳ − 1 = r + r²·P(r)` with the degree-5 polynomial of Cephes' `expf`
/// (relative error ≈ 1e-7), and `eˣ − 1 = 2ⁿ·(eʳ − 1) + (2ⁿ − 1)`, which keeps full relative precision near
/// 0 (n = 0) where `eˣ − 1` computed as a difference would not. Below −87 the result is −1 (as in f32).
#[inline(always)]
fn expm1_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5 · 2²³: adding it rounds to the nearest integer and leaves that integer in the low mantissa bits.
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = ((((1.987_569_2e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 5.000_000_1e-1;
    let q = r + r * r * p;
    let two_n = f32::from_bits(((t.to_bits() as i32 - ROUND.to_bits() as i32 + 127) << 23) as u32);
    two_n * q + (two_n - 1.0)
}

/// The scalars of one Adam step (burn's `AdaptiveMomentum`, PyTorch's formula).
#[derive(Debug, Clone, Copy)]
pub struct AdamStep {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
    pub learning_rate: f32,
    /// Factor applied to every gradient first (global-norm clipping; 1 when not clipping).
    pub grad_scale: f32,
    /// The step number, from 1.
    pub time: i32,
}

/// One Adam step over `params` with gradients `grads` and moments `m`, `v` (all the same length):
/// `g ← s·g`, `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
/// `p ← p − lr · m·√(1−β₂ᵗ)/(1−β₁ᵗ) / (√v + ε√(1−β₂ᵗ))`, operation for operation as burn computes it.
pub fn adam(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], step: AdamStep) {
    let n = params.len();
    assert!(grads.len() == n && m.len() == n && v.len() == n, "Adam over slices of different lengths");
    dispatch!(adam_body, (params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], step: AdamStep));
}

#[inline(always)]
fn adam_body(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    let bias_correction2_sqrt = (1.0 - s.beta_2.powi(s.time)).sqrt();
    let combined = bias_correction2_sqrt / (1.0 - s.beta_1.powi(s.time));
    let eps = s.epsilon * bias_correction2_sqrt;
    let (b1, b2) = (s.beta_1, s.beta_2);
    let (c1, c2) = (1.0 - b1, 1.0 - b2);
    for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m.iter_mut()).zip(v.iter_mut()) {
        let g = g * s.grad_scale;
        *m = *m * b1 + g * c1;
        *v = *v * b2 + (g * g) * c2;
        *p -= (*m * combined) / (v.sqrt() + eps) * s.learning_rate;
    }
}

/// `Σ x²` in f64.
pub fn sum_squares(x: &[f32]) -> f64 {
    let mut total = 0.0;
    sum_squares_into(x, &mut total);
    total
}

fn sum_squares_into(x: &[f32], total: &mut f64) {
    dispatch!(sum_squares_body, (x: &[f32], total: &mut f64));
}

#[inline(always)]
fn sum_squares_body(x: &[f32], total: &mut f64) {
    // Blocks of 16 f32 lanes (vectorisable), each block's sum added up in f64.
    for block in x.chunks(256) {
        let mut lanes = [0.0f32; 16];
        let mut chunks = block.chunks_exact(16);
        for c in &mut chunks {
            for (l, v) in lanes.iter_mut().zip(c) {
                *l += v * v;
            }
        }
        let tail: f32 = chunks.remainder().iter().map(|v| v * v).sum();
        *total += f64::from(lanes.iter().sum::<f32>() + tail);
    }
}

/// `out[j] = Σ_i d[i, j]` for row-major `d` of `out.len()` columns (the gradient of a bias).
pub fn column_sums(d: &[f32], out: &mut [f32]) {
    out.fill(0.0);
    for row in d.chunks_exact(out.len()) {
        for (o, &v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn random(n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    #[test]
    fn matmul_equals_the_f64_triple_loop_for_every_transpose() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (m, k, n) = (37, 53, 29); // not multiples of any vector width
        let a = random(m * k, &mut rng);
        let b = random(k * n, &mut rng);
        let at = random(k * m, &mut rng); // stored [k, m]: used transposed
        let bt = random(n * k, &mut rng); // stored [n, k]
        let c0 = random(m * n, &mut rng);
        let cases: [(MatRef, MatRef, &dyn Fn(usize, usize) -> f64, &dyn Fn(usize, usize) -> f64); 3] = [
            (MatRef::row_major(&a, m, k), MatRef::row_major(&b, k, n), &|i, p| a[i * k + p] as f64, &|p, j| {
                b[p * n + j] as f64
            }),
            (MatRef::row_major(&at, k, m).t(), MatRef::row_major(&b, k, n), &|i, p| at[p * m + i] as f64, &|p, j| {
                b[p * n + j] as f64
            }),
            (MatRef::row_major(&a, m, k), MatRef::row_major(&bt, n, k).t(), &|i, p| a[i * k + p] as f64, &|p, j| {
                bt[j * k + p] as f64
            }),
        ];
        for (case, (av, bv, ae, be)) in cases.into_iter().enumerate() {
            for accumulate in [false, true] {
                let mut c = c0.clone();
                matmul(&mut c, av, bv, accumulate);
                for i in 0..m {
                    for j in 0..n {
                        let dot: f64 = (0..k).map(|p| ae(i, p) * be(p, j)).sum();
                        let want = dot + if accumulate { c0[i * n + j] as f64 } else { 0.0 };
                        let got = c[i * n + j] as f64;
                        assert!((got - want).abs() < 1e-4, "case {case}, accumulate {accumulate}, ({i},{j})");
                    }
                }
            }
        }
    }

    #[test]
    #[should_panic(expected = "inner dimensions differ")]
    fn matmul_refuses_mismatched_shapes() {
        let a = vec![0.0; 6];
        let mut c = vec![0.0; 4];
        matmul(&mut c, MatRef::row_major(&a, 2, 3), MatRef::row_major(&a, 2, 3), false);
    }

    #[test]
    fn gemv_equals_the_f64_loop() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (d_in, d_out) = (53, 37);
        let w = random(d_in * d_out, &mut rng);
        let x = random(d_in, &mut rng);
        let y0 = random(d_out, &mut rng);
        let mut y = y0.clone();
        gemv_acc(&w, &x, &mut y);
        let mut portable = y0.clone();
        gemv_body(&w, &x, &mut portable);
        for o in 0..d_out {
            let want = y0[o] as f64 + (0..d_in).map(|i| w[i * d_out + o] as f64 * x[i] as f64).sum::<f64>();
            assert!((y[o] as f64 - want).abs() < 1e-4 && (portable[o] as f64 - want).abs() < 1e-4, "{o}");
        }
    }

    #[test]
    fn the_vectorised_expm1_is_accurate_over_its_whole_range() {
        // Relative error against f64 over [−90, 0], including tiny arguments where eˣ − 1 cancels.
        let mut worst = 0.0f64;
        let mut x = -90.0f64;
        while x < 0.0 {
            for v in [x, -(10f64.powf(x / 10.0))] {
                let got = f64::from(expm1_nonpositive(v as f32));
                let want = (v as f32 as f64).exp_m1();
                worst = worst.max((got - want).abs() / want.abs().max(1e-30));
            }
            x += 0.0137;
        }
        assert!(worst < 5e-7, "worst relative error {worst}");
        assert_eq!(expm1_nonpositive(-1e4), -1.0);
        assert_eq!(expm1_nonpositive(0.0), 0.0);
    }

    #[test]
    fn elu_and_its_derivative() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pre: Vec<f32> = (0..1003).map(|_| rng.random_range(-8.0..8.0)).collect();
        let mut h = pre.clone();
        elu(&mut h);
        let mut portable = pre.clone();
        elu_body(&mut portable);
        let d = random(pre.len(), &mut rng);
        let mut back = d.clone();
        elu_backward(&h, &mut back);
        for i in 0..pre.len() {
            let x = f64::from(pre[i]);
            let want = if x > 0.0 { x } else { x.exp_m1() };
            assert!((f64::from(h[i]) - want).abs() <= 1e-6 * want.abs().max(1e-3), "elu({x})");
            assert_eq!(h[i], portable[i], "both builds compute the same");
            let slope = if x > 0.0 { 1.0 } else { x.exp() };
            assert!((f64::from(back[i]) - f64::from(d[i]) * slope).abs() < 1e-6, "elu'({x})");
        }
    }

    #[test]
    fn adam_matches_the_textbook_formula() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let n = 301;
        let mut p = random(n, &mut rng);
        let (mut m, mut v) = (vec![0.0; n], vec![0.0; n]);
        let (p0, g) = (p.clone(), random(n, &mut rng));
        let step = |time| AdamStep {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-5,
            learning_rate: 1e-3,
            grad_scale: 0.5,
            time,
        };
        adam(&mut p, &g, &mut m, &mut v, step(1));
        adam(&mut p, &g, &mut m, &mut v, step(2));
        for i in 0..n {
            // Two steps with the same scaled gradient: m̂ = g, v̂ = g² at both, so each step moves by
            // lr·g/(|g| + ε) (ε scaled as burn does, which for equal m̂, v̂ is the textbook ε).
            let gs = f64::from(g[i]) * 0.5;
            let one = 1e-3 * gs / (gs.abs() + 1e-5);
            let want = f64::from(p0[i]) - 2.0 * one;
            assert!((f64::from(p[i]) - want).abs() < 1e-6, "{i}: {} vs {want}", p[i]);
        }
    }

    #[test]
    fn sums() {
        let d: Vec<f32> = (0..12).map(|i| i as f32).collect();
        let mut out = vec![0.0; 4];
        column_sums(&d, &mut out);
        assert_eq!(out, vec![12.0, 15.0, 18.0, 21.0]);
        assert_eq!(sum_squares(&[3.0, 4.0]), 25.0);
    }
}
