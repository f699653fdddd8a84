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
    for r in 0..rows {
        y[r * o..(r + 1) * o].copy_from_slice(&b[..o]);
    }
    gemm(rows, i, o, x, (i, 1), w, (o, 1), E::one(), y, o);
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
                    *v = v.max(E::zero());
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

/// Layer norm over rows of width `d` (biased variance, eps inside the square root, as PyTorch's
/// `nn.LayerNorm(d, eps)`). Writes `y`, and caches `xhat` and `rstd` for the backward pass.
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
    for r in 0..rows {
        let xr = &x[r * d..(r + 1) * d];
        let mut mean = E::zero();
        for v in xr {
            mean += *v;
        }
        mean *= inv_d;
        let mut var = E::zero();
        for v in xr {
            let c = *v - mean;
            var += c * c;
        }
        var *= inv_d;
        let rs = E::one() / (var + eps).sqrt();
        rstd[r] = rs;
        let xh = &mut xhat[r * d..(r + 1) * d];
        let yr = &mut y[r * d..(r + 1) * d];
        for j in 0..d {
            let h = (xr[j] - mean) * rs;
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
    for r in 0..rows {
        let dyr = &dy[r * d..(r + 1) * d];
        let xh = &xhat[r * d..(r + 1) * d];
        let mut m1 = E::zero();
        let mut m2 = E::zero();
        for j in 0..d {
            dg[j] += dyr[j] * xh[j];
            db[j] += dyr[j];
            let dh = dyr[j] * g[j];
            m1 += dh;
            m2 += dh * xh[j];
        }
        m1 *= inv_d;
        m2 *= inv_d;
        let rs = rstd[r];
        let dxr = &mut dx[r * d..(r + 1) * d];
        for j in 0..d {
            let dh = dyr[j] * g[j];
            dxr[j] = rs * (dh - m1 - xh[j] * m2);
        }
    }
}

/// Shapes of one scaled-dot-product attention call: `batch` samples, `nq` query tokens and
/// `nk` key/value tokens, `heads` heads of width `dh` (model width `heads·dh`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct AttnDims {
    pub batch: usize,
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

/// Multi-head scaled-dot-product attention core on projected `q (B·nq × D)`, `k`, `v
/// (B·nk × D)`, all contiguous: `o = softmax(q kᵀ / √dh) v` per sample and head. Caches the
/// attention weights `p (B·H·nq·nk)`.
pub(crate) fn attn_fwd<E: Float>(a: AttnDims, q: &[E], k: &[E], v: &[E], p: &mut [E], o: &mut [E]) {
    let d = a.width();
    let scale = E::one() / E::of(a.dh as f64).sqrt();
    for b in 0..a.batch {
        for h in 0..a.heads {
            let c0 = h * a.dh;
            for i in 0..a.nq {
                let qi = &q[(b * a.nq + i) * d + c0..(b * a.nq + i) * d + c0 + a.dh];
                let prow = &mut p[((b * a.heads + h) * a.nq + i) * a.nk
                    ..((b * a.heads + h) * a.nq + i + 1) * a.nk];
                let mut mx = E::of(f64::NEG_INFINITY);
                for (j, pj) in prow.iter_mut().enumerate() {
                    let kj = &k[(b * a.nk + j) * d + c0..(b * a.nk + j) * d + c0 + a.dh];
                    let mut s = E::zero();
                    for t in 0..a.dh {
                        s += qi[t] * kj[t];
                    }
                    let s = s * scale;
                    *pj = s;
                    mx = mx.max(s);
                }
                let mut sum = E::zero();
                for pj in prow.iter_mut() {
                    *pj = (*pj - mx).exp();
                    sum += *pj;
                }
                let inv = E::one() / sum;
                for pj in prow.iter_mut() {
                    *pj *= inv;
                }
                let oi = &mut o[(b * a.nq + i) * d + c0..(b * a.nq + i) * d + c0 + a.dh];
                oi.fill(E::zero());
                for (j, pj) in prow.iter().enumerate() {
                    let vj = &v[(b * a.nk + j) * d + c0..(b * a.nk + j) * d + c0 + a.dh];
                    for t in 0..a.dh {
                        oi[t] += *pj * vj[t];
                    }
                }
            }
        }
    }
}

/// Backward of [`attn_fwd`]: given `do (B·nq × D)`, overwrites `dq`, `dk`, `dv`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn attn_bwd<E: Float>(
    a: AttnDims,
    q: &[E],
    k: &[E],
    v: &[E],
    p: &[E],
    d_o: &[E],
    dq: &mut [E],
    dk: &mut [E],
    dv: &mut [E],
    ds: &mut Vec<E>,
) {
    let d = a.width();
    let scale = E::one() / E::of(a.dh as f64).sqrt();
    dq.fill(E::zero());
    dk.fill(E::zero());
    dv.fill(E::zero());
    ds.resize(a.nk, E::zero());
    for b in 0..a.batch {
        for h in 0..a.heads {
            let c0 = h * a.dh;
            for i in 0..a.nq {
                let prow = &p[((b * a.heads + h) * a.nq + i) * a.nk
                    ..((b * a.heads + h) * a.nq + i + 1) * a.nk];
                let doi = &d_o[(b * a.nq + i) * d + c0..(b * a.nq + i) * d + c0 + a.dh];
                // dP_ij = do_i · v_j ; dv_j += P_ij do_i
                let mut dot = E::zero();
                for j in 0..a.nk {
                    let vr = (b * a.nk + j) * d + c0;
                    let vj = &v[vr..vr + a.dh];
                    let mut s = E::zero();
                    for t in 0..a.dh {
                        s += doi[t] * vj[t];
                    }
                    ds[j] = s;
                    dot += s * prow[j];
                    let dvj = &mut dv[vr..vr + a.dh];
                    for t in 0..a.dh {
                        dvj[t] += prow[j] * doi[t];
                    }
                }
                // dS_ij = P_ij (dP_ij − Σ_j' P_ij' dP_ij') · scale
                let qr = (b * a.nq + i) * d + c0;
                for j in 0..a.nk {
                    let g = prow[j] * (ds[j] - dot) * scale;
                    let kr = (b * a.nk + j) * d + c0;
                    for t in 0..a.dh {
                        dq[qr + t] += g * k[kr + t];
                        dk[kr + t] += g * q[qr + t];
                    }
                }
            }
        }
    }
}
