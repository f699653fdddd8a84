//! Plain-Rust forward/backward kernels over row-major slices.
//!
//! Why not dfdx's own ops: measured on this machine (one core, batch 256, 17 visual tokens, width
//! 32) a single cross-attention block built from dfdx 0.13 tensor ops took ~7 ms forward and
//! ~13 ms backward — its broadcasts, permutes and batched matmuls over many tiny heads are
//! generic strided loops and one `gemm` call per (batch, head). The same block here is a few
//! large `matrixmultiply` products (through `ndarray`) plus tight loops over the heads. The
//! networks register these kernels on dfdx's tape (see `tape.rs`), so dfdx still owns the
//! autodiff graph, the tensors and the gradients.
//!
//! Conventions: matrices are row-major; a linear layer's weight is stored `(in, out)` so that
//! `y = x · W + b` (PyTorch stores `(out, in)` and computes `x · Wᵀ + b`).

use crate::float::Float;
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
    // Tiny row counts (single-sample acting): an axpy loop beats packing for matrixmultiply.
    if m <= 2 && b_s.1 == 1 {
        for i in 0..m {
            let crow = &mut c[i * c_rs..i * c_rs + n];
            if beta == E::zero() {
                crow.fill(E::zero());
            } else if beta != E::one() {
                for v in crow.iter_mut() {
                    *v *= beta;
                }
            }
            for p in 0..k {
                let av = a[i * a_s.0 + p * a_s.1];
                let brow = &b[p * b_s.0..p * b_s.0 + n];
                for (cv, bv) in crow.iter_mut().zip(brow) {
                    *cv += av * *bv;
                }
            }
        }
        return;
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

/// Copies head `h` of rows `r0..r0+n` of a `(·, d)` matrix into `out (n × dh)` and, transposed,
/// into `out_t (dh × n)`.
#[allow(clippy::too_many_arguments)]
fn gather_head<E: Float>(
    m: &[E],
    r0: usize,
    n: usize,
    d: usize,
    c0: usize,
    dh: usize,
    out: &mut [E],
    out_t: &mut [E],
) {
    for j in 0..n {
        let src = &m[(r0 + j) * d + c0..(r0 + j) * d + c0 + dh];
        let dst = &mut out[j * dh..(j + 1) * dh];
        for (t, (o, v)) in dst.iter_mut().zip(src).enumerate() {
            *o = *v;
            out_t[t * n + j] = *v;
        }
    }
}

/// `y = a · x`.
#[inline(always)]
fn scaled<E: Float>(y: &mut [E], a: E, x: &[E]) {
    for (u, v) in y.iter_mut().zip(x) {
        *u = a * *v;
    }
}

/// `y += a · x` (the loop every attention product reduces to; vectorises).
#[inline(always)]
fn axpy<E: Float>(y: &mut [E], a: E, x: &[E]) {
    for (u, v) in y.iter_mut().zip(x) {
        *u += a * *v;
    }
}

/// Multi-head scaled-dot-product attention core on projected `q (B·nq × D)` and `kv (B·nk × 2D)`
/// (keys | values), contiguous: `o = softmax(q kᵀ / √dh) v` per sample and head. Caches the
/// attention weights `p (B·H·nq·nk)`, row `(b, h, i)` contiguous over the keys.
///
/// Per (sample, head) the head's K is gathered transposed, so every product is an axpy over
/// keys or over the head width: no horizontal sums, which dominated a dot-product version.
fn attn_fwd_rows<E: Float>(a: AttnDims, q: &[E], kv: &[E], p: &mut [E], o: &mut [E]) {
    let d = a.width();
    let (h, dh, nq, nk) = (a.heads, a.dh, a.nq, a.nk);
    let scale = E::one() / E::of(dh as f64).sqrt();
    let mut kh = vec![E::zero(); nk * dh];
    let mut kt = vec![E::zero(); nk * dh];
    let mut vh = vec![E::zero(); nk * dh];
    let mut vt = vec![E::zero(); nk * dh];
    for b in 0..a.batch {
        for hh in 0..h {
            let c0 = hh * dh;
            gather_head(kv, b * nk, nk, 2 * d, c0, dh, &mut kh, &mut kt);
            gather_head(&kv[d..], b * nk, nk, 2 * d, c0, dh, &mut vh, &mut vt);
            for i in 0..nq {
                let qi = &q[(b * nq + i) * d + c0..(b * nq + i) * d + c0 + dh];
                let row = &mut p[((b * h + hh) * nq + i) * nk..((b * h + hh) * nq + i + 1) * nk];
                scaled(row, qi[0] * scale, &kt[..nk]);
                for (t, qv) in qi.iter().enumerate().skip(1) {
                    axpy(row, *qv * scale, &kt[t * nk..(t + 1) * nk]);
                }
                let mx = row.iter().fold(E::of(f64::NEG_INFINITY), |m, x| m.max(*x));
                for x in row.iter_mut() {
                    *x = (*x - mx).exp_nonpos();
                }
                let sum = row.iter().fold(E::zero(), |s, x| s + *x);
                let inv = E::one() / sum;
                for x in row.iter_mut() {
                    *x *= inv;
                }
                let oi = &mut o[(b * nq + i) * d + c0..(b * nq + i) * d + c0 + dh];
                scaled(oi, row[0], &vh[..dh]);
                for (j, pj) in row.iter().enumerate().skip(1) {
                    axpy(oi, *pj, &vh[j * dh..(j + 1) * dh]);
                }
            }
        }
    }
}

/// Backward of [`attn_fwd`]: given `do (B·nq × D)`, overwrites `dq (B·nq × D)` and `dkv (B·nk × 2D)`.
#[allow(clippy::too_many_arguments)]
fn attn_bwd_rows<E: Float>(
    a: AttnDims,
    q: &[E],
    kv: &[E],
    p: &[E],
    d_o: &[E],
    dq: &mut [E],
    dkv: &mut [E],
    ds: &mut Vec<E>,
) {
    let d = a.width();
    let (h, dh, nq, nk) = (a.heads, a.dh, a.nq, a.nk);
    let scale = E::one() / E::of(dh as f64).sqrt();
    ds.clear();
    ds.resize(nk, E::zero());
    let mut kh = vec![E::zero(); nk * dh];
    let mut kt = vec![E::zero(); nk * dh];
    let mut vh = vec![E::zero(); nk * dh];
    let mut vt = vec![E::zero(); nk * dh];
    dkv.fill(E::zero());
    for b in 0..a.batch {
        for hh in 0..h {
            let c0 = hh * dh;
            gather_head(kv, b * nk, nk, 2 * d, c0, dh, &mut kh, &mut kt);
            gather_head(&kv[d..], b * nk, nk, 2 * d, c0, dh, &mut vh, &mut vt);
            for i in 0..nq {
                let r = (b * nq + i) * d + c0;
                let row = &p[((b * h + hh) * nq + i) * nk..((b * h + hh) * nq + i + 1) * nk];
                let doi = &d_o[r..r + dh];
                // dP_i = do_i · Vᵀ (axpy over keys); dV_j += P_ij do_i
                scaled(ds, doi[0], &vt[..nk]);
                for (t, g) in doi.iter().enumerate().skip(1) {
                    axpy(ds, *g, &vt[t * nk..(t + 1) * nk]);
                }
                for (j, pj) in row.iter().enumerate() {
                    let rr = (b * nk + j) * 2 * d + d + c0;
                    axpy(&mut dkv[rr..rr + dh], *pj, doi);
                }
                // dS_ij = P_ij (dP_ij − Σ_j' P_ij' dP_ij') · scale
                let dot = row
                    .iter()
                    .zip(ds.iter())
                    .fold(E::zero(), |s, (x, y)| s + *x * *y);
                for (g, pj) in ds.iter_mut().zip(row) {
                    *g = *pj * (*g - dot) * scale;
                }
                // dq_i = Σ_j dS_ij k_j ; dk_j += dS_ij q_i
                let qi = &q[r..r + dh];
                let dqi = &mut dq[r..r + dh];
                scaled(dqi, ds[0], &kh[..dh]);
                for (j, g) in ds.iter().enumerate() {
                    if j > 0 {
                        axpy(dqi, *g, &kh[j * dh..(j + 1) * dh]);
                    }
                    let rr = (b * nk + j) * 2 * d + c0;
                    axpy(&mut dkv[rr..rr + dh], *g, qi);
                }
            }
        }
    }
}

/// Transposes rows into lane rows: `dst[c·bn + b] = src[b·w + c]` for samples `b < bn` and
/// columns `c < n` (tiles of 8 samples: fixed-size inner loops, no per-element index checks).
#[inline(always)]
fn rows_to_lanes<E: Float>(src: &[E], w: usize, n: usize, bn: usize, dst: &mut [E]) {
    const T: usize = 8;
    let full = bn - bn % T;
    for b0 in (0..full).step_by(T) {
        let rows: [&[E]; T] = std::array::from_fn(|k| &src[(b0 + k) * w..(b0 + k) * w + n]);
        for c in 0..n {
            let out = &mut dst[c * bn + b0..c * bn + b0 + T];
            for k in 0..T {
                out[k] = rows[k][c];
            }
        }
    }
    for b in full..bn {
        for c in 0..n {
            dst[c * bn + b] = src[b * w + c];
        }
    }
}

/// The inverse of [`rows_to_lanes`]: `dst[b·w + c] = src[c·bn + b]`.
#[inline(always)]
fn lanes_to_rows<E: Float>(src: &[E], n: usize, bn: usize, dst: &mut [E], w: usize) {
    const T: usize = 8;
    let full = bn - bn % T;
    for b0 in (0..full).step_by(T) {
        let cols = &src[..n * bn];
        for k in 0..T {
            let row = &mut dst[(b0 + k) * w..(b0 + k) * w + n];
            for (c, x) in row.iter_mut().enumerate() {
                *x = cols[c * bn + b0 + k];
            }
        }
    }
    for b in full..bn {
        for c in 0..n {
            dst[b * w + c] = src[c * bn + b];
        }
    }
}

/// Row `row` of a matrix of lane rows of width `bn`.
#[inline(always)]
fn lane_row<E>(m: &[E], row: usize, bn: usize) -> &[E] {
    &m[row * bn..(row + 1) * bn]
}

/// Lanes per register-resident chunk in [`sum_of_products`]: eight SSE registers of f32 (the
/// workspace builds for baseline x86-64), half the register file.
const CHUNK: usize = 32;

/// `out[b] = Σ_{t<n} x_t[b]·y_t[b]` over lane rows `(x_t, y_t) = rows(t)` (each at least
/// `out.len()` long). The sum runs per chunk of [`CHUNK`] lanes in registers (one store per lane
/// instead of a load and a store per term), in the order t = 0, 1, …: the same values as
/// `out.fill(0)` followed by `n` axpy passes.
#[inline(always)]
fn sum_of_products<'a, E: Float>(
    out: &mut [E],
    n: usize,
    rows: impl Fn(usize) -> (&'a [E], &'a [E]),
) {
    let len = out.len();
    let full = len - len % CHUNK;
    for (k, o) in out[..full].chunks_exact_mut(CHUNK).enumerate() {
        let b0 = k * CHUNK;
        let mut acc = [E::zero(); CHUNK];
        for t in 0..n {
            let (x, y) = rows(t);
            let (x, y) = (&x[b0..b0 + CHUNK], &y[b0..b0 + CHUNK]);
            for l in 0..CHUNK {
                acc[l] += x[l] * y[l];
            }
        }
        o.copy_from_slice(&acc);
    }
    let tail = &mut out[full..];
    tail.fill(E::zero());
    for t in 0..n {
        let (x, y) = rows(t);
        for ((o, u), v) in tail.iter_mut().zip(&x[full..len]).zip(&y[full..len]) {
            *o += *u * *v;
        }
    }
}

/// Samples per tile of the sample-lane attention kernels: a tile's transposed q, k, v and
/// attention weights (~370 kB for the default self-attention block) fit in L2, and the
/// backward workspace is one tile's. (The fusion actor also feeds the kernels tiles of at most
/// this size; see `fusion.rs`.)
const LANES_TILE: usize = 64;

/// Batches at least this large use the sample-lane attention kernels.
pub(crate) const LANES_MIN_BATCH: usize = 8;

/// Multi-head scaled-dot-product attention `o = softmax(q kᵀ / √dh) v` per sample and head, on
/// projected `q (B·nq × D)` and `kv (B·nk × 2D)` (keys in columns 0..D, values in D..2D).
/// Writes `o (B·nq × D)`, the attention weights `p` (B·H·nq·nk, layout private to these
/// kernels) and, for large batches, transposed copies of q, k, v in `t` for the backward pass.
///
/// Two layouts: for batches ≥ [`LANES_MIN_BATCH`] the work is transposed so the innermost loop
/// runs over the samples (every product is a long elementwise loop: no horizontal sums, no
/// per-head gathers); smaller batches (acting) use per-sample loops.
pub(crate) fn attn_fwd<E: Float>(
    a: AttnDims,
    q: &[E],
    kv: &[E],
    p: &mut [E],
    o: &mut [E],
    t: &mut Vec<E>,
) {
    if a.batch < LANES_MIN_BATCH {
        return attn_fwd_rows(a, q, kv, p, o);
    }
    let d = a.width();
    let (nq, nk) = (a.nq, a.nk);
    // Per sample: q, k, v transposed, two softmax scalars, o transposed (see attn_fwd_tile).
    let ts = (nq + 2 * nk) * d + 2 + d;
    let ps = a.heads * nq * nk;
    // Every element is written below, so stale contents from a previous call are fine.
    t.resize(a.batch * ts, E::zero());
    for b0 in (0..a.batch).step_by(LANES_TILE) {
        let b1 = (b0 + LANES_TILE).min(a.batch);
        attn_fwd_tile(
            AttnDims {
                batch: b1 - b0,
                ..a
            },
            &q[b0 * nq * d..b1 * nq * d],
            &kv[b0 * nk * 2 * d..b1 * nk * 2 * d],
            &mut p[b0 * ps..b1 * ps],
            &mut o[b0 * nq * d..b1 * nq * d],
            &mut t[b0 * ts..b1 * ts],
        );
    }
}

/// [`attn_fwd`] on one tile of samples, in the sample-lane layout: `t` (exact size) receives
/// `[qT (nq·D·B) | kT (nk·D·B) | vT (nk·D·B) | scratch (2·B) | oT (D·B)]`, index
/// `((token·D + c)·B + b)`, and `p` the weights at `((h·nq + i)·nk + j)·B + b`.
#[inline(always)]
fn attn_fwd_tile<E: Float>(a: AttnDims, q: &[E], kv: &[E], p: &mut [E], o: &mut [E], t: &mut [E]) {
    let d = a.width();
    let (bn, h, dh, nq, nk) = (a.batch, a.heads, a.dh, a.nq, a.nk);
    let scale = E::one() / E::of(dh as f64).sqrt();
    let (nqt, nkt) = (nq * d * bn, nk * d * bn);
    let (qt, rest) = t.split_at_mut(nqt);
    let (kt, rest) = rest.split_at_mut(nkt);
    let (vt, rest) = rest.split_at_mut(nkt);
    let (tmp, ot) = rest.split_at_mut(2 * bn);
    // Transposes with the sample index innermost: contiguous writes; the strided reads of one
    // token's rows stay in L1 across the channel loop.
    for i in 0..nq {
        rows_to_lanes(
            &q[i * d..],
            nq * d,
            d,
            bn,
            &mut qt[i * d * bn..(i + 1) * d * bn],
        );
    }
    for j in 0..nk {
        let r = j * d * bn..(j + 1) * d * bn;
        rows_to_lanes(&kv[j * 2 * d..], nk * 2 * d, d, bn, &mut kt[r.clone()]);
        rows_to_lanes(&kv[j * 2 * d + d..], nk * 2 * d, d, bn, &mut vt[r]);
    }
    let (qt, kt, vt) = (&*qt, &*kt, &*vt);
    let (mx, sum) = tmp.split_at_mut(bn);
    for i in 0..nq {
        for hh in 0..h {
            let pr = &mut p[(hh * nq + i) * nk * bn..(hh * nq + i + 1) * nk * bn];
            for (j, s) in pr.chunks_exact_mut(bn).enumerate() {
                sum_of_products(s, dh, |tt| {
                    let c = hh * dh + tt;
                    (lane_row(qt, i * d + c, bn), lane_row(kt, j * d + c, bn))
                });
            }
            mx.fill(E::of(f64::NEG_INFINITY));
            for s in pr.chunks_exact(bn) {
                for (m, x) in mx.iter_mut().zip(s) {
                    // A compare-select, not `max` (whose NaN rule keeps it scalar).
                    let v = *x * scale;
                    *m = if v > *m { v } else { *m };
                }
            }
            sum.fill(E::zero());
            for s in pr.chunks_exact_mut(bn) {
                for ((x, m), z) in s.iter_mut().zip(mx.iter()).zip(sum.iter_mut()) {
                    *x = (*x * scale - *m).exp_nonpos();
                    *z += *x;
                }
            }
            for z in sum.iter_mut() {
                *z = E::one() / *z;
            }
            for s in pr.chunks_exact_mut(bn) {
                for (x, z) in s.iter_mut().zip(sum.iter()) {
                    *x *= *z;
                }
            }
            let pr = &*pr;
            for tt in 0..dh {
                let c = hh * dh + tt;
                sum_of_products(&mut ot[c * bn..(c + 1) * bn], nk, |j| {
                    (lane_row(pr, j, bn), lane_row(vt, j * d + c, bn))
                });
            }
        }
        lanes_to_rows(ot, d, bn, &mut o[i * d..], nq * d);
    }
}

/// Backward of [`attn_fwd`]: given `do (B·nq × D)`, overwrites `dq (B·nq × D)` and
/// `dkv (B·nk × 2D)`. `t` is what the forward pass left there; `ws` is workspace.
#[allow(clippy::too_many_arguments)]
pub(crate) fn attn_bwd<E: Float>(
    a: AttnDims,
    q: &[E],
    kv: &[E],
    p: &[E],
    t: &[E],
    d_o: &[E],
    dq: &mut [E],
    dkv: &mut [E],
    ws: &mut Vec<E>,
) {
    if a.batch < LANES_MIN_BATCH {
        return attn_bwd_rows(a, q, kv, p, d_o, dq, dkv, ws);
    }
    let d = a.width();
    let (nq, nk) = (a.nq, a.nk);
    let ts = (nq + 2 * nk) * d + 2 + d;
    let ps = a.heads * nq * nk;
    for b0 in (0..a.batch).step_by(LANES_TILE) {
        let b1 = (b0 + LANES_TILE).min(a.batch);
        attn_bwd_tile(
            AttnDims {
                batch: b1 - b0,
                ..a
            },
            &p[b0 * ps..b1 * ps],
            &t[b0 * ts..b1 * ts],
            &d_o[b0 * nq * d..b1 * nq * d],
            &mut dq[b0 * nq * d..b1 * nq * d],
            &mut dkv[b0 * nk * 2 * d..b1 * nk * 2 * d],
            ws,
        );
    }
}

/// [`attn_bwd`] on one tile of samples (the tile [`attn_fwd_tile`] saw).
#[inline(always)]
fn attn_bwd_tile<E: Float>(
    a: AttnDims,
    p: &[E],
    t: &[E],
    d_o: &[E],
    dq: &mut [E],
    dkv: &mut [E],
    ws: &mut Vec<E>,
) {
    let d = a.width();
    let (bn, h, dh, nq, nk) = (a.batch, a.heads, a.dh, a.nq, a.nk);
    let scale = E::one() / E::of(dh as f64).sqrt();
    let (nqt, nkt) = (nq * d * bn, nk * d * bn);
    let qt = &t[..nqt];
    let kt = &t[nqt..nqt + nkt];
    let vt = &t[nqt + nkt..nqt + 2 * nkt];
    let np = h * nq * nk * bn;
    // ws = [doT (nq·D·B) | dS (H·nq·nk·B, laid out as p) | lanes (2·D·B) | dot (B)]; every
    // element is written before it is read.
    ws.resize(nqt + np + 2 * d * bn + bn, E::zero());
    let (dot_, rest) = ws.split_at_mut(nqt);
    let (ds, rest) = rest.split_at_mut(np);
    let (ln, dotp) = rest.split_at_mut(2 * d * bn);
    for i in 0..nq {
        rows_to_lanes(
            &d_o[i * d..],
            nq * d,
            d,
            bn,
            &mut dot_[i * d * bn..(i + 1) * d * bn],
        );
    }
    let dot_ = &*dot_;
    for i in 0..nq {
        for hh in 0..h {
            let r0 = (hh * nq + i) * nk * bn;
            let pr = &p[r0..r0 + nk * bn];
            let dsr = &mut ds[r0..r0 + nk * bn];
            // dP_j = Σ_t do_t ⊙ v_jt
            for (j, dpj) in dsr.chunks_exact_mut(bn).enumerate() {
                sum_of_products(dpj, dh, |tt| {
                    let c = hh * dh + tt;
                    (lane_row(dot_, i * d + c, bn), lane_row(vt, j * d + c, bn))
                });
            }
            // dS_j = P_j ⊙ (dP_j − Σ_j' P_j' ⊙ dP_j') · scale
            dotp.fill(E::zero());
            for (dpj, pj) in dsr.chunks_exact(bn).zip(pr.chunks_exact(bn)) {
                for ((z, x), w) in dotp.iter_mut().zip(dpj).zip(pj) {
                    *z += *x * *w;
                }
            }
            for (dpj, pj) in dsr.chunks_exact_mut(bn).zip(pr.chunks_exact(bn)) {
                for ((x, w), z) in dpj.iter_mut().zip(pj).zip(dotp.iter()) {
                    *x = *w * (*x - *z) * scale;
                }
            }
        }
        // dq_t = Σ_j dS_j ⊙ k_jt
        for c in 0..d {
            let r0 = (c / dh * nq + i) * nk * bn;
            let dsr = &ds[r0..r0 + nk * bn];
            sum_of_products(&mut ln[c * bn..(c + 1) * bn], nk, |j| {
                (lane_row(dsr, j, bn), lane_row(kt, j * d + c, bn))
            });
        }
        lanes_to_rows(&ln[..d * bn], d, bn, &mut dq[i * d..], nq * d);
    }
    // dk_jt = Σ_i dS_ij ⊙ q_it ; dv_jt = Σ_i P_ij ⊙ do_it
    let ds = &*ds;
    for j in 0..nk {
        let (lk, lv) = ln.split_at_mut(d * bn);
        for c in 0..d {
            let hh = c / dh;
            let row = |i: usize| (hh * nq + i) * nk + j;
            sum_of_products(&mut lk[c * bn..(c + 1) * bn], nq, |i| {
                (lane_row(ds, row(i), bn), lane_row(qt, i * d + c, bn))
            });
            sum_of_products(&mut lv[c * bn..(c + 1) * bn], nq, |i| {
                (lane_row(p, row(i), bn), lane_row(dot_, i * d + c, bn))
            });
        }
        lanes_to_rows(lk, d, bn, &mut dkv[j * 2 * d..], nk * 2 * d);
        lanes_to_rows(lv, d, bn, &mut dkv[j * 2 * d + d..], nk * 2 * d);
    }
}
