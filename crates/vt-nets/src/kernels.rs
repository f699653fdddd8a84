//! Plain-Rust forward/backward kernels over row-major slices.
//!
//! Why not dfdx's own ops: measured on this machine (one core, batch 256, 17 visual tokens, width
//! 32) a single cross-attention block built from dfdx 0.13 tensor ops took ~7 ms forward and
//! ~13 ms backward — its broadcasts, permutes and batched matmuls over many tiny heads are
//! generic strided loops and one `gemm` call per (batch, head). The same block here is a few
//! large `matrixmultiply` products (through `ndarray`) plus tight loops over the heads; acting's
//! small products (one or two samples' tokens) use [`gemm`]'s own register-blocked path. The
//! networks register these kernels on dfdx's tape (see `tape.rs`), so dfdx still owns the
//! autodiff graph, the tensors and the gradients.
//!
//! The per-sample kernels ([`attn_fwd`], [`attn_bwd`], the layer norms and `gemm`'s small
//! path) are compiled twice by [`multiversion`]: for baseline x86-64 (SSE2, 4 lanes) and for
//! AVX2 (8 lanes), picked at run time by CPU detection, so one binary runs everywhere and uses
//! the wider registers where they exist. The AVX2 copy gets no FMA: Rust never fuses a
//! multiply and an add on its own, so both copies do the same operations in the same order and
//! give the same bits (the fusion actor's golden values and gradient checks hold for either).
//!
//! Conventions: matrices are row-major; a linear layer's weight is stored `(in, out)` so that
//! `y = x · W + b` (PyTorch stores `(out, in)` and computes `x · Wᵀ + b`).

use crate::float::Float;
use multiversion::multiversion;
use ndarray::{ArrayView2, ArrayViewMut2, ShapeBuilder};
use serde::{Deserialize, Serialize};

/// `c (m×n, row stride c_rs) = beta·c + a (m×k, strides a_s) · b (k×n, strides b_s)`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn gemm<E: Float>(
    m: usize,
    k: usize,
    n: usize,
    a: &[E],
    a_s: (usize, usize),
    b: &[E],
    b_s: (usize, usize),
    beta: E,
    c: &mut [E],
    c_rs: usize,
) {
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        for i in 0..m {
            for v in &mut c[i * c_rs..i * c_rs + n] {
                *v *= beta;
            }
        }
        return;
    }
    if m <= SMALL_M && k <= SMALL_K && a_s.1 == 1 && b_s.1 == 1 {
        return gemm_small(m, k, n, a, a_s, b, b_s.0, beta, c, c_rs);
    }
    let a_need = (m - 1) * a_s.0 + (k - 1) * a_s.1 + 1;
    let b_need = (k - 1) * b_s.0 + (n - 1) * b_s.1 + 1;
    let c_need = (m - 1) * c_rs + n;
    let av = ArrayView2::from_shape((m, k).strides(a_s), &a[..a_need]).expect("gemm a view");
    let bv = ArrayView2::from_shape((k, n).strides(b_s), &b[..b_need]).expect("gemm b view");
    let mut cv = ArrayViewMut2::from_shape((m, n).strides((c_rs, 1)), &mut c[..c_need])
        .expect("gemm c view");
    ndarray::linalg::general_mat_mul(E::one(), &av, &bv, beta, &mut cv);
}

/// The machine's arithmetic rate for this crate's matrix product (GFLOP/s, f32): every thread
/// of the current rayon pool multiplies its own `512×512 · 512×512` matrices through [`gemm`]
/// (matrixmultiply's AVX2/FMA kernel at a shape it runs near the core's peak) for about
/// `seconds`, and the threads' rates are summed.
///
/// Why: a network's or an update round's GFLOP/s says little until it is set against what the
/// same machine does at its best, measured in the same run (machines of one kind differ by 3×
/// from day to day). `vt-magic bench-nets` and `bench-train` report it beside their own rates
/// and turn it into bounds (the fastest a step could be if all its arithmetic ran at this
/// rate). A 2 × 512³ product is 268 MFLOP: a few milliseconds, so `seconds` of 0.3 or more
/// gives a stable figure; at least one product per thread is always timed.
pub fn machine_gemm_gflop_per_s(seconds: f64) -> f64 {
    const N: usize = 512;
    let rates = rayon::broadcast(|ctx| {
        let a: Vec<f32> = (0..N * N)
            .map(|i| (((i + ctx.index()) * 7 % 13) as f32 - 6.0) * 0.01)
            .collect();
        let b: Vec<f32> = (0..N * N)
            .map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.01)
            .collect();
        let mut c = vec![0.0f32; N * N];
        let product = |c: &mut [f32]| gemm(N, N, N, &a, (N, 1), &b, (N, 1), 0.0, c, N);
        product(&mut c); // warm-up: pages and caches
        let t0 = std::time::Instant::now();
        let mut n = 0u64;
        loop {
            product(std::hint::black_box(&mut c));
            n += 1;
            let t = t0.elapsed().as_secs_f64();
            if t >= seconds {
                break (2 * N * N * N) as f64 * n as f64 / t / 1e9;
            }
        }
    });
    rates.iter().sum()
}

/// Products with at most this many rows and [`SMALL_K`] inner terms, both operands row-major
/// (acting's token matrices of one or two samples; the attention's per-sample products at any
/// batch size), skip matrixmultiply, whose packing and edge handling cost more than the
/// arithmetic at these sizes (a single-sample fusion `act` spent ~120 k instructions in
/// matrixmultiply for ~175 k FLOPs). Training's projections (tiles of 64 samples: ≥ 256 rows,
/// or a transposed operand in the weight gradients) stay with matrixmultiply, whose AVX2/FMA
/// kernel is faster there.
const SMALL_M: usize = 48;
/// See [`SMALL_M`].
const SMALL_K: usize = 512;

/// [`gemm`] for small `m` and `k` with row-major `b` (row stride `b_rs`): two rows of `c` at a
/// time (each load of `b` serves both), in column blocks of 16, 8 and 4 held in registers
/// across the `k` terms (then single columns), summed in order `β·c + a₀b₀ + a₁b₁ + …` (with
/// `β = 0`, `c` is not read: stale contents are fine).
#[multiversion(targets("x86_64+avx2"))]
#[allow(clippy::too_many_arguments)]
fn gemm_small<E: Float>(
    m: usize,
    k: usize,
    n: usize,
    a: &[E],
    a_s: (usize, usize),
    b: &[E],
    b_rs: usize,
    beta: E,
    c: &mut [E],
    c_rs: usize,
) {
    let mut i = 0;
    while i < m {
        let r = if m - i >= 2 { 2 } else { 1 };
        let mut j0 = 0;
        while j0 < n {
            let w = match n - j0 {
                16.. => 16,
                8.. => 8,
                4.. => 4,
                _ => 1,
            };
            let blk = Blk {
                k,
                a: &a[i * a_s.0..],
                a_s,
                b: &b[j0..],
                b_rs,
                beta,
            };
            let cc = &mut c[i * c_rs + j0..];
            match (r, w) {
                (2, 16) => blk.run::<2, 16>(cc, c_rs),
                (2, 8) => blk.run::<2, 8>(cc, c_rs),
                (2, 4) => blk.run::<2, 4>(cc, c_rs),
                (2, _) => blk.run::<2, 1>(cc, c_rs),
                (_, 16) => blk.run::<1, 16>(cc, c_rs),
                (_, 8) => blk.run::<1, 8>(cc, c_rs),
                (_, 4) => blk.run::<1, 4>(cc, c_rs),
                _ => blk.run::<1, 1>(cc, c_rs),
            }
            j0 += w;
        }
        i += r;
    }
}

/// One register block of [`gemm_small`]: `a` starts at the block's first row, `b` at its first
/// column.
struct Blk<'a, E> {
    k: usize,
    a: &'a [E],
    a_s: (usize, usize),
    b: &'a [E],
    b_rs: usize,
    beta: E,
}

impl<E: Float> Blk<'_, E> {
    /// `c[r·c_rs ..][..W] = β·c + Σ_p a[r, p] · b[p, ..W]` for the block's `R` rows.
    #[inline(always)]
    fn run<const R: usize, const W: usize>(&self, c: &mut [E], c_rs: usize) {
        let (k, (ars, acs)) = (self.k, self.a_s);
        let mut acc = [[E::zero(); W]; R];
        if self.beta != E::zero() {
            for (r, accr) in acc.iter_mut().enumerate() {
                for (u, v) in accr.iter_mut().zip(&c[r * c_rs..r * c_rs + W]) {
                    *u = self.beta * *v;
                }
            }
        }
        let a = &self.a[..(R - 1) * ars + (k - 1) * acs + 1];
        let b = &self.b[..(k - 1) * self.b_rs + W];
        for p in 0..k {
            let br: &[E; W] = b[p * self.b_rs..p * self.b_rs + W]
                .try_into()
                .expect("W columns");
            for (r, accr) in acc.iter_mut().enumerate() {
                let av = a[r * ars + p * acs];
                for l in 0..W {
                    accr[l] += av * br[l];
                }
            }
        }
        for (r, accr) in acc.iter().enumerate() {
            c[r * c_rs..r * c_rs + W].copy_from_slice(accr);
        }
    }
}

/// `y (rows×o) = x (rows×i) · W (i×o) + b`.
pub(crate) fn linear_fwd<E: Float>(
    x: &[E],
    rows: usize,
    i: usize,
    o: usize,
    w: &[E],
    b: &[E],
    y: &mut [E],
) {
    gemm(rows, i, o, x, (i, 1), w, (o, 1), E::zero(), y, o);
    add_rows(y, rows, o, &b[..o]);
}

/// Adds `b` to each of the `rows` rows of `y` (row width `o`). (Written as an add, not a copy,
/// so small rows do not become `memcpy` calls.)
#[inline]
pub(crate) fn add_rows<E: Float>(y: &mut [E], rows: usize, o: usize, b: &[E]) {
    for row in y[..rows * o].chunks_exact_mut(o) {
        for (u, v) in row.iter_mut().zip(b) {
            *u += *v;
        }
    }
}

/// Backward of [`linear_fwd`]: `dW += xᵀ·dy`, `db += Σ_rows dy`, and (if given)
/// `dx = dy·Wᵀ` (overwritten).
#[allow(clippy::too_many_arguments)]
pub(crate) fn linear_bwd<E: Float>(
    x: &[E],
    rows: usize,
    i: usize,
    o: usize,
    w: &[E],
    dy: &[E],
    dw: &mut [E],
    db: &mut [E],
    dx: Option<&mut [E]>,
) {
    gemm(i, rows, o, x, (1, i), dy, (o, 1), E::one(), dw, o);
    for r in 0..rows {
        for (g, d) in db[..o].iter_mut().zip(&dy[r * o..(r + 1) * o]) {
            *g += *d;
        }
    }
    if let Some(dx) = dx {
        gemm(rows, o, i, dy, (o, 1), w, (1, o), E::zero(), dx, i);
    }
}

/// Elementwise nonlinearity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// `max(0, x)`. PyTorch: `nn.ReLU`.
    #[default]
    Relu,
    /// `tanh(x)`. PyTorch: `nn.Tanh`.
    Tanh,
    /// `x`. PyTorch: `nn.Identity`.
    Identity,
}

impl Activation {
    /// Applies the activation in place.
    pub(crate) fn apply<E: Float>(self, y: &mut [E]) {
        match self {
            Activation::Relu => {
                for v in y {
                    // Compare-select (vectorises; NaN → 0 as with `max`).
                    *v = if *v > E::zero() { *v } else { E::zero() };
                }
            }
            Activation::Tanh => {
                for v in y {
                    *v = v.tanh();
                }
            }
            Activation::Identity => {}
        }
    }
    /// `dz = dy · f'(z)` in place on `d`, written in terms of the OUTPUT `y = f(z)`.
    pub(crate) fn backward<E: Float>(self, y: &[E], d: &mut [E]) {
        match self {
            Activation::Relu => {
                for (g, v) in d.iter_mut().zip(y) {
                    if *v <= E::zero() {
                        *g = E::zero();
                    }
                }
            }
            Activation::Tanh => {
                for (g, v) in d.iter_mut().zip(y) {
                    *g *= E::one() - *v * *v;
                }
            }
            Activation::Identity => {}
        }
    }
}

/// `Σ x` with eight interleaved partial sums (vectorises; a sequential float sum does not, as
/// the compiler may not reorder it). Tail entries are added last.
#[inline(always)]
fn sum8<E: Float>(x: &[E]) -> E {
    let mut a = [E::zero(); 8];
    let mut it = x.chunks_exact(8);
    for c in &mut it {
        for k in 0..8 {
            a[k] += c[k];
        }
    }
    let mut s = ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
    for v in it.remainder() {
        s += *v;
    }
    s
}

/// `(Σ x, Σ x·y)` with eight interleaved partial sums each (see [`sum8`]).
#[inline(always)]
fn sum_and_dot8<E: Float>(x: &[E], y: &[E]) -> (E, E) {
    let mut a = [E::zero(); 8];
    let mut b = [E::zero(); 8];
    let n = x.len().min(y.len());
    let (xs, ys) = (&x[..n], &y[..n]);
    let mut ix = xs.chunks_exact(8);
    let mut iy = ys.chunks_exact(8);
    for (cx, cy) in (&mut ix).zip(&mut iy) {
        for k in 0..8 {
            a[k] += cx[k];
            b[k] += cx[k] * cy[k];
        }
    }
    let fold = |a: [E; 8]| ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
    let (mut s, mut t) = (fold(a), fold(b));
    for (u, v) in ix.remainder().iter().zip(iy.remainder()) {
        s += *u;
        t += *u * *v;
    }
    (s, t)
}

/// Layer norm over rows of width `d` (biased variance, eps inside the square root, as PyTorch's
/// `nn.LayerNorm(d, eps)`). Writes `y`, and caches `xhat` and `rstd` for the backward pass.
/// (Row sums use [`sum8`]'s order: results differ from a sequential sum in the last bits.)
#[multiversion(targets("x86_64+avx2"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_norm_fwd<E: Float>(
    x: &[E],
    rows: usize,
    d: usize,
    g: &[E],
    b: &[E],
    eps: E,
    y: &mut [E],
    xhat: &mut [E],
    rstd: &mut [E],
) {
    match d {
        16 => ln_fwd::<E, 16>(x, rows, d, g, b, eps, y, xhat, rstd),
        32 => ln_fwd::<E, 32>(x, rows, d, g, b, eps, y, xhat, rstd),
        _ => ln_fwd::<E, 0>(x, rows, d, g, b, eps, y, xhat, rstd),
    }
}

/// [`layer_norm_fwd`] with the row width a constant `D` when `D > 0` (the widths the fusion
/// actor uses: its loops then compile without remainders; same operations, same order, same
/// bits), or `d` when `D = 0`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn ln_fwd<E: Float, const D: usize>(
    x: &[E],
    rows: usize,
    d: usize,
    g: &[E],
    b: &[E],
    eps: E,
    y: &mut [E],
    xhat: &mut [E],
    rstd: &mut [E],
) {
    let d = if D == 0 { d } else { D };
    let inv_d = E::one() / E::of(d as f64);
    let (g, b) = (&g[..d], &b[..d]);
    for r in 0..rows {
        let xr = &x[r * d..(r + 1) * d];
        let mean = sum8(xr) * inv_d;
        let xh = &mut xhat[r * d..(r + 1) * d];
        for (h, v) in xh.iter_mut().zip(xr) {
            *h = *v - mean;
        }
        let (_, sq) = sum_and_dot8(xh, xh);
        let rs = E::one() / (sq * inv_d + eps).sqrt();
        rstd[r] = rs;
        let yr = &mut y[r * d..(r + 1) * d];
        for j in 0..d {
            let h = xh[j] * rs;
            xh[j] = h;
            yr[j] = h * g[j] + b[j];
        }
    }
}

/// Backward of [`layer_norm_fwd`]: `dg += Σ dy·xhat`, `db += Σ dy`, `dx` overwritten.
#[multiversion(targets("x86_64+avx2"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_norm_bwd<E: Float>(
    dy: &[E],
    rows: usize,
    d: usize,
    g: &[E],
    xhat: &[E],
    rstd: &[E],
    dg: &mut [E],
    db: &mut [E],
    dx: &mut [E],
) {
    match d {
        16 => ln_bwd::<E, 16>(dy, rows, d, g, xhat, rstd, dg, db, dx),
        32 => ln_bwd::<E, 32>(dy, rows, d, g, xhat, rstd, dg, db, dx),
        _ => ln_bwd::<E, 0>(dy, rows, d, g, xhat, rstd, dg, db, dx),
    }
}

/// [`layer_norm_bwd`] with a constant row width (see [`ln_fwd`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn ln_bwd<E: Float, const D: usize>(
    dy: &[E],
    rows: usize,
    d: usize,
    g: &[E],
    xhat: &[E],
    rstd: &[E],
    dg: &mut [E],
    db: &mut [E],
    dx: &mut [E],
) {
    let d = if D == 0 { d } else { D };
    let inv_d = E::one() / E::of(d as f64);
    let (g, dg, db) = (&g[..d], &mut dg[..d], &mut db[..d]);
    for r in 0..rows {
        let dyr = &dy[r * d..(r + 1) * d];
        let xh = &xhat[r * d..(r + 1) * d];
        let dxr = &mut dx[r * d..(r + 1) * d];
        for j in 0..d {
            dg[j] += dyr[j] * xh[j];
            db[j] += dyr[j];
            // dx holds dh = dy·g until the last loop.
            dxr[j] = dyr[j] * g[j];
        }
        let (m1, m2) = sum_and_dot8(dxr, xh);
        let (m1, m2) = (m1 * inv_d, m2 * inv_d);
        let rs = rstd[r];
        for j in 0..d {
            dxr[j] = rs * (dxr[j] - m1 - xh[j] * m2);
        }
    }
}

/// Shapes of one scaled-dot-product attention call: `batch` samples, `nq` query tokens and
/// `nk` key/value tokens, `heads` heads of width `dh` (model width `heads·dh`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct AttnDims {
    pub batch: usize,
    /// Keys and values share one buffer of row width `2·D`: keys in columns 0..D, values in D..2D.
    pub nq: usize,
    pub nk: usize,
    pub heads: usize,
    pub dh: usize,
}

impl AttnDims {
    fn width(&self) -> usize {
        self.heads * self.dh
    }
}

/// Multi-head scaled-dot-product attention core on projected `q (B·nq × D)` and `kv (B·nk × 2D)`
/// (keys | values), contiguous: `o = softmax(q kᵀ / √dh) v` per sample and head. Caches the
/// attention weights `p (B·H·nq·nk)`, row `(b, h, i)` contiguous over the keys, for
/// [`attn_bwd`]. `ws` is workspace (one head's keys, transposed): nothing is allocated.
///
/// Per (sample, head) both products are [`gemm`]s, at these sizes (17 tokens, head width 8)
/// its register-blocked small path: the scores `Q_h K_hᵀ` (K gathered transposed, so every load
/// is contiguous) and, after the softmax (scale applied inside it), `P V_h` straight from the
/// value columns of `kv`. This replaced a kernel that transposed whole tiles of samples so the
/// innermost loops ran over samples: it took as many instructions and ~8 % more time per
/// training step, and needed a second, per-sample kernel for acting.
#[multiversion(targets("x86_64+avx2"))]
pub(crate) fn attn_fwd<E: Float>(
    a: AttnDims,
    q: &[E],
    kv: &[E],
    p: &mut [E],
    o: &mut [E],
    ws: &mut Vec<E>,
) {
    let d = a.width();
    let (h, dh, nq, nk) = (a.heads, a.dh, a.nq, a.nk);
    let scale = E::one() / E::of(dh as f64).sqrt();
    ws.resize(nk * dh, E::zero());
    let kt = &mut ws[..];
    for b in 0..a.batch {
        for hh in 0..h {
            let c0 = hh * dh;
            transpose_head(&kv[b * nk * 2 * d + c0..], 2 * d, nk, dh, kt);
            let pr = &mut p[(b * h + hh) * nq * nk..(b * h + hh + 1) * nq * nk];
            let qb = &q[b * nq * d + c0..];
            gemm(nq, dh, nk, qb, (d, 1), kt, (nk, 1), E::zero(), pr, nk);
            for row in pr.chunks_exact_mut(nk) {
                softmax_in_place(row, scale);
            }
            let vb = &kv[b * nk * 2 * d + d + c0..];
            let ob = &mut o[b * nq * d + c0..];
            gemm(nq, nk, dh, pr, (nk, 1), vb, (2 * d, 1), E::zero(), ob, d);
        }
    }
}

/// `out (w × n) = ` the first `w` columns of `n` rows of `src` (row stride `stride`),
/// transposed: one head's keys or values laid out so the products read them contiguously.
#[inline(always)]
fn transpose_head<E: Float>(src: &[E], stride: usize, n: usize, w: usize, out: &mut [E]) {
    for j in 0..n {
        for (t, v) in src[j * stride..j * stride + w].iter().enumerate() {
            out[t * n + j] = *v;
        }
    }
}

/// `x ← softmax(s·x)`: the maximum of `s·x` by compare-select (`max`'s NaN rule keeps it
/// scalar), then `e^(s·x − max)`, their sum in order, and one multiplication by its inverse per
/// entry.
#[inline(always)]
fn softmax_in_place<E: Float>(x: &mut [E], s: E) {
    let mut mx = x[0] * s;
    for v in &x[1..] {
        let v = *v * s;
        mx = if v > mx { v } else { mx };
    }
    for v in x.iter_mut() {
        *v = (*v * s - mx).exp_nonpos();
    }
    let sum = x.iter().fold(E::zero(), |acc, v| acc + *v);
    let inv = E::one() / sum;
    for v in x.iter_mut() {
        *v *= inv;
    }
}

/// Backward of [`attn_fwd`]: given `do (B·nq × D)`, overwrites `dq (B·nq × D)` and
/// `dkv (B·nk × 2D)`. Per (sample, head) four [`gemm`]s — `dP = dO Vᵀ`, then (after
/// `dS = P ⊙ (dP − Σⱼ P dP)·scale`, row by row) `dQ = dS K`, `dK = dSᵀ Q`, `dV = Pᵀ dO` — with
/// `Vᵀ`, `dSᵀ` and `Pᵀ` built in `ws`; every head's columns of `dq` and `dkv` are written once.
#[multiversion(targets("x86_64+avx2"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn attn_bwd<E: Float>(
    a: AttnDims,
    q: &[E],
    kv: &[E],
    p: &[E],
    d_o: &[E],
    dq: &mut [E],
    dkv: &mut [E],
    ws: &mut Vec<E>,
) {
    let d = a.width();
    let (h, dh, nq, nk) = (a.heads, a.dh, a.nq, a.nk);
    let scale = E::one() / E::of(dh as f64).sqrt();
    ws.resize(dh * nk + 3 * nq * nk, E::zero());
    let (vt, rest) = ws.split_at_mut(dh * nk);
    let (ds, rest) = rest.split_at_mut(nq * nk);
    let (dst, pt) = rest.split_at_mut(nq * nk);
    for b in 0..a.batch {
        for hh in 0..h {
            let c0 = hh * dh;
            transpose_head(&kv[b * nk * 2 * d + d + c0..], 2 * d, nk, dh, vt);
            let pr = &p[(b * h + hh) * nq * nk..(b * h + hh + 1) * nq * nk];
            let dob = &d_o[b * nq * d + c0..];
            gemm(nq, dh, nk, dob, (d, 1), vt, (nk, 1), E::zero(), ds, nk);
            for i in 0..nq {
                let (pi, di) = (&pr[i * nk..(i + 1) * nk], &mut ds[i * nk..(i + 1) * nk]);
                let dot = pi
                    .iter()
                    .zip(di.iter())
                    .fold(E::zero(), |acc, (x, y)| acc + *x * *y);
                for (j, (g, pj)) in di.iter_mut().zip(pi).enumerate() {
                    *g = *pj * (*g - dot) * scale;
                    dst[j * nq + i] = *g;
                    pt[j * nq + i] = *pj;
                }
            }
            let kb = &kv[b * nk * 2 * d + c0..];
            gemm(
                nq,
                nk,
                dh,
                ds,
                (nk, 1),
                kb,
                (2 * d, 1),
                E::zero(),
                &mut dq[b * nq * d + c0..],
                d,
            );
            let qb = &q[b * nq * d + c0..];
            let dkb = &mut dkv[b * nk * 2 * d + c0..];
            gemm(nk, nq, dh, dst, (nq, 1), qb, (d, 1), E::zero(), dkb, 2 * d);
            gemm(
                nk,
                nq,
                dh,
                pt,
                (nq, 1),
                dob,
                (d, 1),
                E::zero(),
                &mut dkb[d..],
                2 * d,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rate from one product per thread (`seconds` 0), on one thread and on a pool of two:
    /// finite and positive (its value is the machine's; tests never judge speed).
    #[test]
    fn machine_rate_is_a_positive_rate_on_any_pool() {
        assert!(machine_gemm_gflop_per_s(0.0).is_finite());
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let r = pool.install(|| machine_gemm_gflop_per_s(0.0));
            assert!(r.is_finite() && r > 0.0, "{threads} threads: {r}");
        }
    }

    /// `c = β·c + a·b` summed in order p = 0, 1, … (the small path's order), from strided
    /// operands.
    #[allow(clippy::too_many_arguments)]
    fn naive(
        m: usize,
        k: usize,
        n: usize,
        a: &[f32],
        a_s: (usize, usize),
        b: &[f32],
        b_rs: usize,
        beta: f32,
        c: &mut [f32],
        c_rs: usize,
    ) {
        for i in 0..m {
            for j in 0..n {
                let mut acc = if beta == 0.0 {
                    0.0
                } else {
                    beta * c[i * c_rs + j]
                };
                for p in 0..k {
                    acc += a[i * a_s.0 + p * a_s.1] * b[p * b_rs + j];
                }
                c[i * c_rs + j] = acc;
            }
        }
    }

    /// The small-matrix path of `gemm` gives the bits of an in-order triple loop on every block
    /// width (32 columns = two blocks of 16; 16, 8, 4 and single-column tails), odd and even
    /// row counts, padded row strides, and β ∈ {0, 1, ½} (β = 0 must not read the stale NaNs
    /// left in `c`); and matrixmultiply's path (larger m) agrees with it to rounding.
    #[test]
    fn small_gemm_matches_an_in_order_triple_loop() {
        let val = |i: usize, s: f32| ((i as f32) * s + 0.3).sin();
        for m in [1, 2, 3, 5, 17] {
            for n in [1, 3, 4, 7, 8, 12, 16, 21, 32, 33, 48] {
                for k in [1, 2, 16, 37] {
                    for beta in [0.0f32, 1.0, 0.5] {
                        let (a_rs, b_rs, c_rs) = (k + 3, n + 2, n + 5);
                        let a: Vec<f32> = (0..m * a_rs).map(|i| val(i, 0.37)).collect();
                        let b: Vec<f32> = (0..k * b_rs).map(|i| val(i, 0.11)).collect();
                        let c0: Vec<f32> = (0..m * c_rs)
                            .map(|i| if beta == 0.0 { f32::NAN } else { val(i, 0.05) })
                            .collect();
                        let (mut c, mut want) = (c0.clone(), c0.clone());
                        gemm(m, k, n, &a, (a_rs, 1), &b, (b_rs, 1), beta, &mut c, c_rs);
                        naive(m, k, n, &a, (a_rs, 1), &b, b_rs, beta, &mut want, c_rs);
                        for i in 0..m {
                            for j in 0..n {
                                let (x, y) = (c[i * c_rs + j], want[i * c_rs + j]);
                                assert_eq!(
                                    x.to_bits(),
                                    y.to_bits(),
                                    "m{m} n{n} k{k} β{beta} ({i},{j}): {x} vs {y}"
                                );
                            }
                            // Padding columns untouched.
                            for j in n..c_rs {
                                let (x, y) = (c[i * c_rs + j], c0[i * c_rs + j]);
                                assert!(
                                    x.to_bits() == y.to_bits(),
                                    "padding written: m{m} n{n} ({i},{j})"
                                );
                            }
                        }
                    }
                }
            }
        }
        // Past SMALL_M rows, matrixmultiply: the same product to rounding.
        let (m, k, n) = (SMALL_M + 7, 16, 32);
        let a: Vec<f32> = (0..m * k).map(|i| val(i, 0.37)).collect();
        let b: Vec<f32> = (0..k * n).map(|i| val(i, 0.11)).collect();
        let (mut c, mut want) = (vec![0.0; m * n], vec![0.0; m * n]);
        gemm(m, k, n, &a, (k, 1), &b, (n, 1), 0.0, &mut c, n);
        naive(m, k, n, &a, (k, 1), &b, n, 0.0, &mut want, n);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() <= 1e-5 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
}
