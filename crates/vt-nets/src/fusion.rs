//! The paper's visuo-tactile fusion actor (Fig. 1 and 3, "Visuo-Tactile Based MADRL").

use crate::error::{config_err, shape_err, Result};
use crate::float::Float;
use crate::kernels::{
    attn_bwd, attn_fwd, gemm, layer_norm_bwd, layer_norm_fwd, linear_bwd, linear_fwd, Activation,
    AttnDims,
};
use crate::mlp::{Flops, MlpArch, MlpCache, MlpConfig, Pool};
use crate::network::{check_len, Network};

use crate::params::{Init, Params, ParamsBuilder};
use crate::tape::{Recorder, TapedBatch};
use dfdx::prelude::HasShape;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How the tactile stream is switched (paper: "once contact occurs, tactile feedback is
/// activated"; ablation VT-MAGIC-NF: no force).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TactileGate {
    /// The tactile stream is always on (default).
    #[default]
    Always,
    /// The tactile stream is always masked (the no-force ablation VT-MAGIC-NF): the same
    /// network and inputs, but nothing tactile reaches the output.
    Off,
    /// The input has one extra, last column g ∈ [0, 1] per sample (clamped): g = 0 masks the
    /// tactile stream for that sample, 1 passes it. The task writes 0 before the hand's first
    /// contact and 1 after. (The gate's gradient is exact inside (0, 1) and 0 at the ends.)
    InputColumn,
}

/// Configuration of a [`FusionActor`]. Defaults are sized for the index finger and for the
/// benchmark goals (≤ 50 µs acting, ≤ 10 ms per training step at batch 256 on one core; see
/// `vt-magic bench-nets`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionActorConfig {
    /// Visual-state width V: own joint angles, adjacent fingers' joint angles, fingertip →
    /// reference-target distance (default: 17 = the index finger: own 4 + thumb 5 + middle 4 +
    /// 3-D distance + scalar distance). One token per scalar.
    pub visual_dim: usize,
    /// Tactile-state width T: contact-force magnitudes on the finger's links, N (default: 4).
    /// One token per scalar.
    pub tactile_dim: usize,
    /// Action width (default: 4, the index finger's joints).
    pub act_dim: usize,
    /// Token width D (default: 16: the widest that meets the 10 ms training-step goal with
    /// 21 tokens; see the benchmark notes in the crate README).
    pub d_model: usize,
    /// Attention heads; must divide `d_model` (default: 2, head width 8).
    pub heads: usize,
    /// Hidden width of each block's feed-forward sublayer; 0 removes it (default: 32 = 2·D).
    pub ffn_hidden: usize,
    /// Self-attention blocks per modality, the "primary cortex" (default: 1, as Fig. 3).
    pub self_layers: usize,
    /// Hidden widths of the head over the concatenated fused streams (default: `[]`, the
    /// paper's "mapped through a fully connected layer"; the attention blocks' feed-forward
    /// sublayers supply the nonlinearity. `[64]` costs ~10 % more per training step).
    pub head_hidden: Vec<usize>,
    /// Activation of the feed-forward sublayers and the head (default: `relu`).
    pub activation: Activation,
    /// The tactile switch (default: `always`).
    pub tactile_gate: TactileGate,
    /// Layer-norm epsilon (default: 1e-5, PyTorch).
    pub ln_eps: f64,
    /// Final-layer init bound U(±b) (default: 3e-3, DDPG actors, Lillicrap et al. 2016).
    pub output_init_bound: f64,
}

impl Default for FusionActorConfig {
    fn default() -> Self {
        FusionActorConfig {
            visual_dim: 17,
            tactile_dim: 4,
            act_dim: 4,
            d_model: 16,
            heads: 2,
            ffn_hidden: 32,
            self_layers: 1,
            head_hidden: vec![],
            activation: Activation::Relu,
            tactile_gate: TactileGate::Always,
            ln_eps: 1e-5,
            output_init_bound: 3e-3,
        }
    }
}

impl FusionActorConfig {
    /// Input width: `visual_dim + tactile_dim` (+1 with [`TactileGate::InputColumn`]).
    pub fn in_dim(&self) -> usize {
        self.visual_dim
            + self.tactile_dim
            + usize::from(self.tactile_gate == TactileGate::InputColumn)
    }

    /// The head's MLP config (input = all fused tokens, flattened).
    fn head(&self) -> MlpConfig {
        MlpConfig {
            in_dim: (self.visual_dim + self.tactile_dim) * self.d_model,
            out_dim: self.act_dim,
            hidden: self.head_hidden.clone(),
            activation: self.activation,
            output_activation: Activation::Tanh,
            output_init_bound: Some(self.output_init_bound),
            init: crate::mlp::WeightInit::Torch,
        }
    }

    /// Number of parameters this config builds.
    pub fn num_params(&self) -> usize {
        let d = self.d_model;
        let f = self.ffn_hidden;
        let block = 3 * d * d
            + 3 * d
            + d * d
            + d
            + 2 * d
            + if f > 0 {
                d * f + f + f * d + d + 2 * d
            } else {
                0
            };
        let tokens = 2 * (self.visual_dim + self.tactile_dim) * d;
        tokens + block * (2 * self.self_layers + 2) + self.head().num_params()
    }

    /// Floating-point operations per sample, counted analytically (see [`Flops`]; the default
    /// config: forward ≈ 234 k, of which 203 k matrix products; training ≈ 3 × that, ≈ 10.8 ×
    /// its matched MLP's). Per block with `nq` query and `nk` key/value tokens: products
    /// `2·nq·D²` (Q) + `4·nk·D²` (K, V) + `4·nq·nk·D` (scores and weighted sums over all
    /// heads) + `2·nq·D²` (output) + `4·nq·D·F` (FFN); elementwise: biases, residuals, 5 per
    /// attention score (scale, max, exp, sum, normalise), 8 per layer-norm element, the FFN
    /// activation. Plus the tokeniser (`2·D` per token) and the head MLP.
    pub fn flops_per_sample(&self) -> Flops {
        let (d, f, h) = (self.d_model, self.ffn_hidden, self.heads);
        let (nv, nt) = (self.visual_dim, self.tactile_dim);
        let mut fl = Flops::default();
        fl.add_elementwise(2 * (nv + nt) * d);
        let mut block = |nq: usize, nk: usize| {
            for _ in 0..nq {
                fl.add_matmul(d, d); // Q
                fl.add_matmul(d, d); // output projection
            }
            for _ in 0..nk {
                fl.add_matmul(d, 2 * d); // K, V
            }
            for _ in 0..nq * nk {
                fl.add_matmul(d, 1); // scores, all heads
                fl.add_matmul(d, 1); // weighted sums of the values
            }
            fl.add_elementwise(5 * h * nq * nk);
            // Biases (Q, K, V, output), residual, layer norm.
            fl.add_elementwise(2 * nq * d + 2 * nk * d + nq * d + 8 * nq * d);
            if f > 0 {
                for _ in 0..nq {
                    fl.add_matmul(d, f);
                    fl.add_matmul(f, d);
                }
                fl.add_elementwise(nq * (2 * f + 2 * d + 8 * d));
            }
        };
        for _ in 0..self.self_layers {
            block(nv, nv);
            block(nt, nt);
        }
        block(nv, nt);
        block(nt, nv);
        let head = self.head().flops_per_sample();
        Flops {
            forward_matmul: fl.forward_matmul + head.forward_matmul,
            forward: fl.forward + head.forward,
            backward: fl.backward + head.backward,
        }
    }

    /// Validates and builds (seeded).
    pub fn build<E: Float>(&self, seed: u64) -> Result<FusionActor<E>> {
        if self.visual_dim == 0 {
            return Err(config_err("visual_dim", "must be > 0"));
        }
        if self.tactile_dim == 0 {
            return Err(config_err(
                "tactile_dim",
                "must be > 0 (use an MLP actor for agents without touch)",
            ));
        }
        if self.act_dim == 0 {
            return Err(config_err("act_dim", "must be > 0"));
        }
        if self.d_model == 0 || self.heads == 0 || self.d_model % self.heads != 0 {
            return Err(config_err(
                "heads",
                format!(
                    "{} heads must divide d_model {} (both > 0)",
                    self.heads, self.d_model
                ),
            ));
        }
        if !(self.ln_eps.is_finite() && self.ln_eps > 0.0) {
            return Err(config_err("ln_eps", format!("{} must be > 0", self.ln_eps)));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pb = ParamsBuilder::<E, _>::new(&mut rng);
        let d = self.d_model;
        let tb = 1.0 / (d as f64).sqrt();
        let tok = |pb: &mut ParamsBuilder<'_, E, _>, name: &str, n: usize| {
            let w = pb.add(format!("{name}.weight"), &[n, d], Init::Uniform(tb));
            let b = pb.add(format!("{name}.bias"), &[n, d], Init::Uniform(tb));
            (w, b)
        };
        let tok_v = tok(&mut pb, "visual_tokens", self.visual_dim);
        let tok_t = tok(&mut pb, "tactile_tokens", self.tactile_dim);
        let mut self_v = Vec::new();
        let mut self_t = Vec::new();
        for l in 0..self.self_layers {
            self_v.push(Block::add(
                &mut pb,
                &format!("visual_self.{l}"),
                d,
                self.ffn_hidden,
            ));
            self_t.push(Block::add(
                &mut pb,
                &format!("tactile_self.{l}"),
                d,
                self.ffn_hidden,
            ));
        }
        let cross_v = Block::add(&mut pb, "visual_cross", d, self.ffn_hidden);
        let cross_t = Block::add(&mut pb, "tactile_cross", d, self.ffn_hidden);
        let head = MlpArch::add_to(&self.head(), "head.", &mut pb)?;
        let arch = FusionArch {
            nv: self.visual_dim,
            nt: self.tactile_dim,
            d,
            heads: self.heads,
            ffn: self.ffn_hidden,
            act: self.activation,
            gate: self.tactile_gate,
            eps: self.ln_eps,
            tok_v,
            tok_t,
            self_v,
            self_t,
            cross_v,
            cross_t,
            head,
        };
        Ok(FusionActor {
            arch: Arc::new(arch),
            params: pb.finish(),
            cfg: self.clone(),
            pool: Arc::default(),
            scratch: Arc::default(),
            train: None,
        })
    }
}

/// Offsets of a feed-forward sublayer: linear1 (weight, bias), linear2 (weight, bias), norm2
/// (weight, bias).
type Ffn = (usize, usize, usize, usize, (usize, usize));

/// Offsets of one attention block's parameters: attention (in-projection `(D, 3D)` = [Wq|Wk|Wv],
/// its bias, out-projection `(D, D)`, bias), layer norm 1, and optionally the feed-forward
/// sublayer and layer norm 2.
#[derive(Clone, Debug)]
struct Block {
    w_in: usize,
    b_in: usize,
    w_out: usize,
    b_out: usize,
    ln1: (usize, usize),
    ffn: Option<Ffn>,
}

impl Block {
    fn add<E: Float, R: rand::Rng>(
        pb: &mut ParamsBuilder<'_, E, R>,
        name: &str,
        d: usize,
        f: usize,
    ) -> Block {
        let xav = (6.0 / (4 * d) as f64).sqrt();
        let w_in = pb.add(
            format!("{name}.attn.in_proj_weight"),
            &[d, 3 * d],
            Init::Uniform(xav),
        );
        let b_in = pb.add(
            format!("{name}.attn.in_proj_bias"),
            &[3 * d],
            Init::Const(0.0),
        );
        let w_out = pb.add(
            format!("{name}.attn.out_proj.weight"),
            &[d, d],
            Init::Uniform(1.0 / (d as f64).sqrt()),
        );
        let b_out = pb.add(format!("{name}.attn.out_proj.bias"), &[d], Init::Const(0.0));
        let ln1 = (
            pb.add(format!("{name}.norm1.weight"), &[d], Init::Const(1.0)),
            pb.add(format!("{name}.norm1.bias"), &[d], Init::Const(0.0)),
        );
        let ffn = (f > 0).then(|| {
            let b1 = 1.0 / (d as f64).sqrt();
            let b2 = 1.0 / (f as f64).sqrt();
            let w1 = pb.add(format!("{name}.linear1.weight"), &[d, f], Init::Uniform(b1));
            let c1 = pb.add(format!("{name}.linear1.bias"), &[f], Init::Uniform(b1));
            let w2 = pb.add(format!("{name}.linear2.weight"), &[f, d], Init::Uniform(b2));
            let c2 = pb.add(format!("{name}.linear2.bias"), &[d], Init::Uniform(b2));
            let ln2 = (
                pb.add(format!("{name}.norm2.weight"), &[d], Init::Const(1.0)),
                pb.add(format!("{name}.norm2.bias"), &[d], Init::Const(0.0)),
            );
            (w1, c1, w2, c2, ln2)
        });
        Block {
            w_in,
            b_in,
            w_out,
            b_out,
            ln1,
            ffn,
        }
    }
}

#[derive(Clone, Debug)]
struct FusionArch {
    nv: usize,
    nt: usize,
    d: usize,
    heads: usize,
    ffn: usize,
    act: Activation,
    gate: TactileGate,
    eps: f64,
    tok_v: (usize, usize),
    tok_t: (usize, usize),
    self_v: Vec<Block>,
    self_t: Vec<Block>,
    cross_v: Block,
    cross_t: Block,
    head: MlpArch,
}

/// Activations of one block.
#[derive(Debug, Default)]
struct BlockCache<E> {
    xq: Vec<E>,
    xkv: Vec<E>,
    q: Vec<E>,
    kv: Vec<E>,
    p: Vec<E>,
    t: Vec<E>,
    o: Vec<E>,
    a_pre: Vec<E>,
    r1: Vec<E>,
    xhat1: Vec<E>,
    rstd1: Vec<E>,
    h1: Vec<E>,
    f1: Vec<E>,
    f2: Vec<E>,
    xhat2: Vec<E>,
    rstd2: Vec<E>,
    out: Vec<E>,
}

/// Activations of one fusion forward pass.
#[derive(Debug, Default)]
struct FusionCache<E> {
    rows: usize,
    xv: Vec<E>,
    xt: Vec<E>,
    mask: Option<Vec<E>>,
    raw_gate: Vec<E>,
    tv: Vec<E>,
    tt: Vec<E>,
    self_v: Vec<BlockCache<E>>,
    self_t: Vec<BlockCache<E>>,
    cross_v: BlockCache<E>,
    cross_t: BlockCache<E>,
    z: Vec<E>,
    head: MlpCache<E>,
}

/// Reusable zeroed buffers for the backward pass (pooled with the actor, so a training step
/// does not fault in fresh pages for its temporaries).
#[derive(Debug, Default)]
struct Scratch<E>(Vec<Vec<E>>);

impl<E: Float> Scratch<E> {
    /// The pooled buffer that fits `n` best: the smallest with capacity ≥ n, else the largest
    /// (grown). Taking the last one instead reallocated buffers every step (the pool's order
    /// follows the call sequence, not the sizes), and a reallocated large buffer is fresh
    /// pages: page faults and zeroing were 5–10 % of a profiled training step.
    fn take(&mut self, n: usize) -> Vec<E> {
        let best = (0..self.0.len())
            .filter(|&k| self.0[k].capacity() >= n)
            .min_by_key(|&k| self.0[k].capacity())
            .or_else(|| (0..self.0.len()).max_by_key(|&k| self.0[k].capacity()));
        best.map(|k| self.0.swap_remove(k)).unwrap_or_default()
    }
    fn get(&mut self, n: usize) -> Vec<E> {
        let mut v = self.take(n);
        v.clear();
        v.resize(n, E::zero());
        v
    }
    /// A buffer of length `n` with unspecified (finite, stale) contents, for outputs the kernels
    /// overwrite entirely.
    fn get_dirty(&mut self, n: usize) -> Vec<E> {
        let mut v = self.take(n);
        v.resize(n, E::zero());
        v
    }
    fn put(&mut self, v: Vec<E>) {
        self.0.push(v);
    }
}

fn resize<E: Float>(v: &mut Vec<E>, n: usize) {
    v.resize(n, E::zero());
}

/// `y (rows × n) = b[c0..c0+n] + x (rows × D) · W[:, c0..c0+n]` where W is `(D, 3D)` at `w`
/// (columns 0..D are the query projection, D..3D the key and value projections).
#[allow(clippy::too_many_arguments)]
fn proj_fwd<E: Float>(
    x: &[E],
    rows: usize,
    d: usize,
    n: usize,
    p: &[E],
    w: usize,
    b: usize,
    c0: usize,
    y: &mut Vec<E>,
) {
    resize(y, rows * n);
    gemm(
        rows,
        d,
        n,
        x,
        (d, 1),
        &p[w + c0..],
        (3 * d, 1),
        E::zero(),
        y,
        n,
    );
    crate::kernels::add_rows(y, rows, n, &p[b + c0..b + c0 + n]);
}

/// Backward of [`proj_fwd`]: dW[:, c0..c0+n] += xᵀ dy, db[c0..] += Σ dy, dx += dy Wᵀ.
#[allow(clippy::too_many_arguments)]
fn proj_bwd<E: Float>(
    x: &[E],
    rows: usize,
    d: usize,
    n: usize,
    p: &[E],
    w: usize,
    b: usize,
    c0: usize,
    dy: &[E],
    dp: &mut [E],
    dx: &mut [E],
) {
    gemm(
        d,
        rows,
        n,
        x,
        (1, d),
        dy,
        (n, 1),
        E::one(),
        &mut dp[w + c0..],
        3 * d,
    );
    for row in dy[..rows * n].chunks_exact(n) {
        for (g, v) in dp[b + c0..b + c0 + n].iter_mut().zip(row) {
            *g += *v;
        }
    }
    gemm(
        rows,
        n,
        d,
        dy,
        (n, 1),
        &p[w + c0..],
        (1, 3 * d),
        E::one(),
        dx,
        d,
    );
}

impl FusionArch {
    fn in_dim(&self) -> usize {
        self.nv + self.nt + usize::from(self.gate == TactileGate::InputColumn)
    }
    fn out_dim(&self) -> usize {
        self.head.out_dim()
    }

    fn tokenize<E: Float>(
        &self,
        x: &[E],
        rows: usize,
        n: usize,
        (w, b): (usize, usize),
        p: &[E],
        t: &mut Vec<E>,
    ) {
        let d = self.d;
        resize(t, rows * n * d);
        for r in 0..rows {
            for i in 0..n {
                let xv = x[r * n + i];
                let row = &mut t[(r * n + i) * d..(r * n + i + 1) * d];
                for j in 0..d {
                    row[j] = xv * p[w + i * d + j] + p[b + i * d + j];
                }
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn tokenize_bwd<E: Float>(
        &self,
        x: &[E],
        rows: usize,
        n: usize,
        (w, b): (usize, usize),
        p: &[E],
        dt: &[E],
        dp: &mut [E],
        dx: &mut [E],
    ) {
        let d = self.d;
        for r in 0..rows {
            for i in 0..n {
                let xv = x[r * n + i];
                let g = &dt[(r * n + i) * d..(r * n + i + 1) * d];
                let mut s = E::zero();
                for j in 0..d {
                    dp[w + i * d + j] += xv * g[j];
                    dp[b + i * d + j] += g[j];
                    s += g[j] * p[w + i * d + j];
                }
                dx[r * n + i] = s;
            }
        }
    }

    /// One block: queries from `xq (rows·nq × D)`, keys/values from `xkv (rows·nk × D)`;
    /// `mask` (per sample) scales the attention output before the residual.
    #[allow(clippy::too_many_arguments)]
    fn block_fwd<E: Float>(
        &self,
        blk: &Block,
        p: &[E],
        rows: usize,
        nq: usize,
        nk: usize,
        is_self: bool,
        mask: Option<&[E]>,
        c: &mut BlockCache<E>,
    ) {
        let d = self.d;
        let mq = rows * nq;
        let a = AttnDims {
            batch: rows,
            nq,
            nk,
            heads: self.heads,
            dh: d / self.heads,
        };
        proj_fwd(&c.xq, mq, d, d, p, blk.w_in, blk.b_in, 0, &mut c.q);
        let xkv = if is_self { &c.xq } else { &c.xkv };
        proj_fwd(
            xkv,
            rows * nk,
            d,
            2 * d,
            p,
            blk.w_in,
            blk.b_in,
            d,
            &mut c.kv,
        );
        resize(&mut c.p, rows * self.heads * nq * nk);
        resize(&mut c.o, mq * d);
        attn_fwd(a, &c.q, &c.kv, &mut c.p, &mut c.o, &mut c.t);
        resize(&mut c.r1, mq * d);
        linear_fwd(
            &c.o,
            mq,
            d,
            d,
            &p[blk.w_out..blk.w_out + d * d],
            &p[blk.b_out..blk.b_out + d],
            &mut c.r1,
        );
        if let Some(m) = mask {
            c.a_pre.clone_from(&c.r1);
            for (seg, mr) in c.r1.chunks_exact_mut(nq * d).zip(m) {
                for v in seg {
                    *v *= *mr;
                }
            }
        }
        for (r, x) in c.r1.iter_mut().zip(&c.xq) {
            *r += *x;
        }
        resize(&mut c.xhat1, mq * d);
        resize(&mut c.rstd1, mq);
        resize(&mut c.h1, mq * d);
        let eps = E::of(self.eps);
        let (g1, b1) = blk.ln1;
        layer_norm_fwd(
            &c.r1,
            mq,
            d,
            &p[g1..g1 + d],
            &p[b1..b1 + d],
            eps,
            &mut c.h1,
            &mut c.xhat1,
            &mut c.rstd1,
        );
        match blk.ffn {
            None => {
                c.out.clear();
                c.out.extend_from_slice(&c.h1);
            }
            Some((w1, c1, w2, c2, (g2, b2))) => {
                let f = self.ffn;
                resize(&mut c.f1, mq * f);
                linear_fwd(
                    &c.h1,
                    mq,
                    d,
                    f,
                    &p[w1..w1 + d * f],
                    &p[c1..c1 + f],
                    &mut c.f1,
                );
                self.act.apply(&mut c.f1);
                resize(&mut c.f2, mq * d);
                linear_fwd(
                    &c.f1,
                    mq,
                    f,
                    d,
                    &p[w2..w2 + f * d],
                    &p[c2..c2 + d],
                    &mut c.f2,
                );
                for (r, h) in c.f2.iter_mut().zip(&c.h1) {
                    *r += *h;
                }
                resize(&mut c.xhat2, mq * d);
                resize(&mut c.rstd2, mq);
                resize(&mut c.out, mq * d);
                layer_norm_fwd(
                    &c.f2,
                    mq,
                    d,
                    &p[g2..g2 + d],
                    &p[b2..b2 + d],
                    eps,
                    &mut c.out,
                    &mut c.xhat2,
                    &mut c.rstd2,
                );
            }
        }
    }

    /// Backward of [`FusionArch::block_fwd`]: accumulates into `dxq` and `dxkv`.
    #[allow(clippy::too_many_arguments)]
    fn block_bwd<E: Float>(
        &self,
        blk: &Block,
        p: &[E],
        rows: usize,
        nq: usize,
        nk: usize,
        is_self: bool,
        mask: Option<&[E]>,
        c: &BlockCache<E>,
        dout: &[E],
        dp: &mut [E],
        dxq: &mut [E],
        dxkv: &mut [E],
        dmask: &mut [E],
        sc: &mut Scratch<E>,
    ) {
        let d = self.d;
        let mq = rows * nq;
        let mk = rows * nk;
        // dH1
        let mut dh1 = sc.get_dirty(mq * d);
        match blk.ffn {
            None => dh1.copy_from_slice(dout),
            Some((w1, c1, w2, c2, (g2, b2))) => {
                let f = self.ffn;
                let mut dr2 = sc.get_dirty(mq * d);
                let (dg2, db2) = crate::mlp::split2(dp, g2, d, b2, d);
                layer_norm_bwd(
                    dout,
                    mq,
                    d,
                    &p[g2..g2 + d],
                    &c.xhat2,
                    &c.rstd2,
                    dg2,
                    db2,
                    &mut dr2,
                );
                let mut df1 = sc.get_dirty(mq * f);
                {
                    let (dw2, dc2) = crate::mlp::split2(dp, w2, f * d, c2, d);
                    linear_bwd(
                        &c.f1,
                        mq,
                        f,
                        d,
                        &p[w2..w2 + f * d],
                        &dr2,
                        dw2,
                        dc2,
                        Some(&mut df1),
                    );
                }
                self.act.backward(&c.f1, &mut df1);
                {
                    let (dw1, dc1) = crate::mlp::split2(dp, w1, d * f, c1, f);
                    linear_bwd(
                        &c.h1,
                        mq,
                        d,
                        f,
                        &p[w1..w1 + d * f],
                        &df1,
                        dw1,
                        dc1,
                        Some(&mut dh1),
                    );
                }
                for (a, b) in dh1.iter_mut().zip(&dr2) {
                    *a += *b;
                }
                sc.put(dr2);
                sc.put(df1);
            }
        }
        let mut dr1 = sc.get_dirty(mq * d);
        let (g1, b1) = blk.ln1;
        {
            let (dg1, db1) = crate::mlp::split2(dp, g1, d, b1, d);
            layer_norm_bwd(
                &dh1,
                mq,
                d,
                &p[g1..g1 + d],
                &c.xhat1,
                &c.rstd1,
                dg1,
                db1,
                &mut dr1,
            );
        }
        for (a, b) in dxq.iter_mut().zip(&dr1) {
            *a += *b;
        }
        if let Some(m) = mask {
            for r in 0..rows {
                let seg = r * nq * d..(r + 1) * nq * d;
                let mut s = E::zero();
                for (g, a) in dr1[seg.clone()].iter().zip(&c.a_pre[seg.clone()]) {
                    s += *g * *a;
                }
                dmask[r] += s;
                for v in &mut dr1[seg] {
                    *v *= m[r];
                }
            }
        }
        let mut d_o = sc.get_dirty(mq * d);
        {
            let (dwo, dbo) = crate::mlp::split2(dp, blk.w_out, d * d, blk.b_out, d);
            linear_bwd(
                &c.o,
                mq,
                d,
                d,
                &p[blk.w_out..blk.w_out + d * d],
                &dr1,
                dwo,
                dbo,
                Some(&mut d_o),
            );
        }
        let a = AttnDims {
            batch: rows,
            nq,
            nk,
            heads: self.heads,
            dh: d / self.heads,
        };
        let mut dq = sc.get_dirty(mq * d);
        let mut dkv = sc.get_dirty(mk * 2 * d);
        let mut ds = sc.get(0);
        attn_bwd(a, &c.q, &c.kv, &c.p, &d_o, &mut dq, &mut dkv, &mut ds);
        proj_bwd(&c.xq, mq, d, d, p, blk.w_in, blk.b_in, 0, &dq, dp, dxq);
        let xkv = if is_self { &c.xq } else { &c.xkv };
        proj_bwd(xkv, mk, d, 2 * d, p, blk.w_in, blk.b_in, d, &dkv, dp, dxkv);
        for b in [dh1, dr1, d_o, dq, dkv, ds] {
            sc.put(b);
        }
    }

    fn forward<E: Float>(&self, p: &[E], x: &[E], rows: usize, c: &mut FusionCache<E>) {
        let (nv, nt, d) = (self.nv, self.nt, self.d);
        let w = self.in_dim();
        c.rows = rows;
        resize(&mut c.xv, rows * nv);
        resize(&mut c.xt, rows * nt);
        for r in 0..rows {
            c.xv[r * nv..(r + 1) * nv].copy_from_slice(&x[r * w..r * w + nv]);
            c.xt[r * nt..(r + 1) * nt].copy_from_slice(&x[r * w + nv..r * w + nv + nt]);
        }
        // Buffers are reused across calls (the pool hands back the same cache): no allocation
        // after warm-up on the acting path.
        let mut m = c.mask.take().unwrap_or_default();
        m.clear();
        c.raw_gate.clear();
        c.mask = match self.gate {
            TactileGate::Always => None,
            TactileGate::Off => {
                m.resize(rows, E::zero());
                Some(m)
            }
            TactileGate::InputColumn => {
                c.raw_gate.extend((0..rows).map(|r| x[r * w + nv + nt]));
                m.extend(c.raw_gate.iter().map(|g| g.max(E::zero()).min(E::one())));
                Some(m)
            }
        };
        let mut tv = std::mem::take(&mut c.tv);
        let mut tt = std::mem::take(&mut c.tt);
        self.tokenize(&c.xv, rows, nv, self.tok_v, p, &mut tv);
        self.tokenize(&c.xt, rows, nt, self.tok_t, p, &mut tt);
        c.self_v.resize_with(self.self_v.len(), Default::default);
        c.self_t.resize_with(self.self_t.len(), Default::default);
        // The streams live in the tactile cross block's query/key buffers between blocks.
        // Buffers are swapped, not copied: the backward reads neither the tokens (`tv`, `tt`)
        // nor a self-attention block's output, so those buffers may hold stale values after
        // the forward (every buffer is the same size for a stream: no reallocation).
        let mut sv = std::mem::take(&mut c.cross_t.xkv);
        std::mem::swap(&mut sv, &mut tv);
        for (blk, bc) in self.self_v.iter().zip(c.self_v.iter_mut()) {
            std::mem::swap(&mut bc.xq, &mut sv);
            self.block_fwd(blk, p, rows, nv, nv, true, None, bc);
            std::mem::swap(&mut sv, &mut bc.out);
        }
        let mut st = std::mem::take(&mut c.cross_t.xq);
        std::mem::swap(&mut st, &mut tt);
        for (blk, bc) in self.self_t.iter().zip(c.self_t.iter_mut()) {
            std::mem::swap(&mut bc.xq, &mut st);
            self.block_fwd(blk, p, rows, nt, nt, true, None, bc);
            std::mem::swap(&mut st, &mut bc.out);
        }
        c.tv = tv;
        c.tt = tt;
        let mask = c.mask.take();
        // Visual queries over tactile keys/values; tactile queries over visual keys/values.
        c.cross_v.xq.clone_from(&sv);
        c.cross_v.xkv.clone_from(&st);
        self.block_fwd(
            &self.cross_v,
            p,
            rows,
            nv,
            nt,
            false,
            mask.as_deref(),
            &mut c.cross_v,
        );
        c.cross_t.xq = st;
        c.cross_t.xkv = sv;
        self.block_fwd(&self.cross_t, p, rows, nt, nv, false, None, &mut c.cross_t);
        let zw = (nv + nt) * d;
        resize(&mut c.z, rows * zw);
        for r in 0..rows {
            c.z[r * zw..r * zw + nv * d]
                .copy_from_slice(&c.cross_v.out[r * nv * d..(r + 1) * nv * d]);
            let m = mask.as_ref().map_or(E::one(), |m| m[r]);
            for (zv, fv) in c.z[r * zw + nv * d..(r + 1) * zw]
                .iter_mut()
                .zip(&c.cross_t.out[r * nt * d..(r + 1) * nt * d])
            {
                *zv = m * *fv;
            }
        }
        c.mask = mask;
        let z = std::mem::take(&mut c.z);
        self.head.forward(p, &z, rows, &mut c.head);
        c.z = z;
    }

    fn backward<E: Float>(
        &self,
        p: &[E],
        c: &mut FusionCache<E>,
        dy: &[E],
        dp: &mut [E],
        dx: &mut [E],
        sc: &mut Scratch<E>,
    ) {
        let (nv, nt, d) = (self.nv, self.nt, self.d);
        let rows = c.rows;
        let zw = (nv + nt) * d;
        let mut dz = sc.get_dirty(rows * zw);
        self.head
            .backward(p, &mut c.head, dy, Some(dp), Some(&mut dz));
        let mask = c.mask.as_deref();
        let mut dfv = sc.get_dirty(rows * nv * d);
        let mut dft = sc.get_dirty(rows * nt * d);
        let mut dmask = sc.get(rows);
        for r in 0..rows {
            dfv[r * nv * d..(r + 1) * nv * d].copy_from_slice(&dz[r * zw..r * zw + nv * d]);
            let m = mask.map_or(E::one(), |m| m[r]);
            let ft = &c.cross_t.out[r * nt * d..(r + 1) * nt * d];
            for ((a, b), f) in dft[r * nt * d..(r + 1) * nt * d]
                .iter_mut()
                .zip(&dz[r * zw + nv * d..(r + 1) * zw])
                .zip(ft)
            {
                *a = m * *b;
                dmask[r] += *b * *f;
            }
        }
        let mut dsv = sc.get(rows * nv * d);
        let mut dst = sc.get(rows * nt * d);
        self.block_bwd(
            &self.cross_t,
            p,
            rows,
            nt,
            nv,
            false,
            None,
            &c.cross_t,
            &dft,
            dp,
            &mut dst,
            &mut dsv,
            &mut dmask,
            sc,
        );
        self.block_bwd(
            &self.cross_v,
            p,
            rows,
            nv,
            nt,
            false,
            mask,
            &c.cross_v,
            &dfv,
            dp,
            &mut dsv,
            &mut dst,
            &mut dmask,
            sc,
        );
        for (blk, bc) in self.self_v.iter().zip(&c.self_v).rev() {
            let mut dq = sc.get(rows * nv * d);
            let mut dkv = sc.get(rows * nv * d);
            self.block_bwd(
                blk, p, rows, nv, nv, true, None, bc, &dsv, dp, &mut dq, &mut dkv, &mut dmask, sc,
            );
            for (a, b) in dq.iter_mut().zip(&dkv) {
                *a += *b;
            }
            sc.put(dkv);
            sc.put(std::mem::replace(&mut dsv, dq));
        }
        for (blk, bc) in self.self_t.iter().zip(&c.self_t).rev() {
            let mut dq = sc.get(rows * nt * d);
            let mut dkv = sc.get(rows * nt * d);
            self.block_bwd(
                blk, p, rows, nt, nt, true, None, bc, &dst, dp, &mut dq, &mut dkv, &mut dmask, sc,
            );
            for (a, b) in dq.iter_mut().zip(&dkv) {
                *a += *b;
            }
            sc.put(dkv);
            sc.put(std::mem::replace(&mut dst, dq));
        }
        let mut dxv = sc.get_dirty(rows * nv);
        let mut dxt = sc.get_dirty(rows * nt);
        self.tokenize_bwd(&c.xv, rows, nv, self.tok_v, p, &dsv, dp, &mut dxv);
        self.tokenize_bwd(&c.xt, rows, nt, self.tok_t, p, &dst, dp, &mut dxt);
        let w = self.in_dim();
        for r in 0..rows {
            dx[r * w..r * w + nv].copy_from_slice(&dxv[r * nv..(r + 1) * nv]);
            dx[r * w + nv..r * w + nv + nt].copy_from_slice(&dxt[r * nt..(r + 1) * nt]);
            if self.gate == TactileGate::InputColumn {
                // d/dg of the clamp: 1 strictly inside (0, 1), 0 at and beyond the ends.
                let g = c.raw_gate[r];
                dx[r * w + nv + nt] = if g > E::zero() && g < E::one() {
                    dmask[r]
                } else {
                    E::zero()
                };
            }
        }
    }
}

/// The visuo-tactile fusion actor of VT-MAGIC, `(B, V + T [+1]) → (B, A)` in [−1, 1].
///
/// Per finger agent (paper Fig. 1/3):
/// 1. **Tokenisation** — one token per scalar quantity, as FT-Transformer's numerical feature
///    tokenizer (Gorishniy et al. 2021): token_i = x_i · w_i + e_i with learned `w_i, e_i ∈ R^D`
///    per input slot (the slot embedding e_i says *which* joint/force it is). Works for any
///    sizes: thumb/little (5 joints) and index/middle/ring (4) differ only in `visual_dim`.
/// 2. **Primary cortex** — per modality, `self_layers` self-attention blocks: multi-head
///    scaled-dot-product attention + residual + layer norm, then (if `ffn_hidden > 0`) a ReLU
///    feed-forward sublayer + residual + layer norm (post-norm, PyTorch
///    `nn.TransformerEncoderLayer(D, heads, ffn_hidden, dropout=0, batch_first=True)`).
/// 3. **Secondary cortex** — cross-attention both ways, same block structure: visual tokens
///    query the tactile tokens, tactile tokens query the visual tokens (PyTorch:
///    `nn.MultiheadAttention(D, heads, batch_first=True)(q, kv, kv)` + the same sublayers).
///    Both streams' encoders get gradients through keys/values as well as queries.
/// 4. **Head** — the two fused streams, flattened and concatenated `(B, (V+T)·D)`, through an
///    MLP (`head_hidden`) to `act_dim` outputs with tanh.
///
/// Tactile switch ([`TactileGate`]): a masked sample's tactile stream contributes nothing: the
/// visual cross-attention output (before its residual) and the tactile half of the head input
/// are multiplied by the gate.
///
/// θ tensor names: `visual_tokens.{weight,bias}`, `tactile_tokens.*`, `visual_self.{l}.*`,
/// `tactile_self.{l}.*`, `visual_cross.*`, `tactile_cross.*` (each `attn.in_proj_weight (D,3D)`,
/// `attn.in_proj_bias`, `attn.out_proj.{weight,bias}`, `norm1.*`, `linear1.*`, `linear2.*`,
/// `norm2.*`), `head.layers.{l}.*`. Weights are `(in, out)`, i.e. PyTorch's transposed.
#[derive(Debug)]
pub struct FusionActor<E: Float = f32> {
    arch: Arc<FusionArch>,
    params: Params<E>,
    cfg: FusionActorConfig,
    pool: Arc<Pool<FusionCache<E>>>,
    scratch: Arc<Pool<Scratch<E>>>,
    /// The last `forward_train`'s activations and the backward scratch (boxed: the caches are
    /// large and most clones — target networks — never train).
    train: Option<Box<TrainState<E>>>,
}

/// Samples per tile of the tape-free paths (`forward_into`, `forward_train` / `backward`): the
/// network runs tile by tile, so one tile's activations (~70 kB per buffer for the default
/// config) stay in L2 between the kernels instead of streaming a whole batch through memory
/// at every step.
///
/// The tiles of a batch are independent tasks on rayon's pool (the caller's pool, if it
/// installed one). Why: MADDPG updates its agents in parallel, and with five fusion actors and
/// two cheap MLP actors on two threads, one thread used to finish early and wait (a grasp
/// round kept 1.84 of 2 cores busy); tiles let work-stealing fill that. Outputs and input
/// gradients are per sample, so they do not depend on how the tiles run; parameter gradients
/// are summed in tile order (tile 0 accumulates into the caller's buffer, each later tile into
/// its own zeroed buffer, added in order), so they are the same for any number of threads.
const TILE: usize = 64;

/// What [`FusionActor::forward_train`] keeps for [`FusionActor::backward`].
#[derive(Debug, Default)]
struct TrainState<E> {
    /// One cache per tile of [`TILE`] samples.
    caches: Vec<FusionCache<E>>,
    /// Rows of the last `forward_train`.
    rows: usize,
    scratch: Scratch<E>,
    /// Tiles 1.. of a backward: a parameter gradient and a scratch each (see [`TILE`]).
    tile_dp: Vec<Vec<E>>,
    tile_scratch: Vec<Scratch<E>>,
    /// Used when the caller wants no parameter gradient or no input gradient.
    dp: Vec<E>,
    dx: Vec<E>,
    ran: bool,
}

impl<E: Float> Clone for FusionActor<E> {
    fn clone(&self) -> Self {
        FusionActor {
            arch: self.arch.clone(),
            params: self.params.clone(),
            cfg: self.cfg.clone(),
            pool: Arc::default(),
            scratch: Arc::default(),
            train: None,
        }
    }
}

impl<E: Float> FusionActor<E> {
    /// The config it was built from.
    pub fn config(&self) -> &FusionActorConfig {
        &self.cfg
    }
}

impl<E: Float> Network<E> for FusionActor<E> {
    fn kind(&self) -> &'static str {
        "fusion_actor"
    }
    fn flops_per_sample(&self) -> Option<crate::Flops> {
        Some(self.cfg.flops_per_sample())
    }
    fn in_dim(&self) -> usize {
        self.arch.in_dim()
    }
    fn out_dim(&self) -> usize {
        self.arch.out_dim()
    }
    fn params(&self) -> &Params<E> {
        &self.params
    }
    fn params_mut(&mut self) -> &mut Params<E> {
        &mut self.params
    }
    fn forward_taped(&self, x: TapedBatch<E>) -> Result<TapedBatch<E>> {
        let (b, i) = *x.shape();
        if i != self.in_dim() {
            return Err(shape_err(
                "FusionActor::forward_taped input",
                &[b, self.in_dim()],
                &[b, i],
            ));
        }
        let (datas, rec) = Recorder::start(vec![x]);
        let p = self.params.shared();
        let mut cache = self.pool.take();
        self.arch.forward(&p, &datas[0], b, &mut cache);
        let out = cache.head.acts.last().expect("head output").clone();
        let arch = self.arch.clone();
        let (pool, spool) = (self.pool.clone(), self.scratch.clone());
        rec.finish(
            out,
            (b, arch.out_dim()),
            Some(self.params.key()),
            move |dy, dxs, dp| {
                let mut sc = spool.take();
                let mut cache = cache;
                arch.backward(&p, &mut cache, dy, dp, &mut dxs[0], &mut sc);
                spool.give(sc);
                pool.give(cache);
            },
        )
    }
    fn forward_into(&self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        check_len("FusionActor::forward input", x.len(), batch, self.in_dim())?;
        check_len(
            "FusionActor::forward output",
            out.len(),
            batch,
            self.out_dim(),
        )?;
        let (i, o) = (self.in_dim(), self.out_dim());
        if batch == 0 {
            return Ok(());
        }
        let p = self.params.as_slice();
        let tile = |(x, out): (&[E], &mut [E])| {
            let mut c = self.pool.take();
            self.arch.forward(p, x, x.len() / i, &mut c);
            out.copy_from_slice(c.head.acts.last().expect("head output"));
            self.pool.give(c);
        };
        if batch <= TILE {
            // Acting: one tile, on the caller's thread.
            tile((x, out));
        } else {
            x.par_chunks(TILE * i)
                .zip(out.par_chunks_mut(TILE * o))
                .for_each(tile);
        }
        Ok(())
    }
    fn box_clone(&self) -> Box<dyn Network<E>> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        check_len(
            "FusionActor::forward_train input",
            x.len(),
            batch,
            self.in_dim(),
        )?;
        check_len(
            "FusionActor::forward_train output",
            out.len(),
            batch,
            self.out_dim(),
        )?;
        let (i, o) = (self.in_dim(), self.out_dim());
        let st = self.train.get_or_insert_with(Box::default);
        let n = batch.div_ceil(TILE);
        st.caches
            .resize_with(n.max(st.caches.len()), Default::default);
        let (arch, p) = (&self.arch, self.params.as_slice());
        if batch > 0 {
            st.caches[..n]
                .par_iter_mut()
                .zip(x.par_chunks(TILE * i))
                .zip(out.par_chunks_mut(TILE * o))
                .for_each(|((c, x), out)| {
                    arch.forward(p, x, x.len() / i, c);
                    out.copy_from_slice(c.head.acts.last().expect("head output"));
                });
        }
        st.rows = batch;
        st.ran = true;
        Ok(())
    }
    fn backward(&mut self, dy: &[E], grad: Option<&mut [E]>, dx: Option<&mut [E]>) -> Result<()> {
        let (n, i) = (self.num_params(), self.in_dim());
        let Some(st) = self.train.as_deref_mut().filter(|s| s.ran) else {
            return Err(crate::error::NetError::NoForward {
                network: "fusion_actor",
                reason: "no forward_train yet".into(),
            });
        };
        let rows = st.rows;
        crate::network::check_backward("fusion_actor", 1, rows, self.arch.out_dim(), dy.len())?;
        if let Some(g) = &grad {
            check_len("FusionActor::backward grad", g.len(), 1, n)?;
        }
        if let Some(d) = &dx {
            check_len("FusionActor::backward dx", d.len(), rows, i)?;
        }
        let TrainState {
            caches,
            scratch,
            tile_dp,
            tile_scratch,
            dp,
            dx: dx_own,
            ..
        } = st;
        let dp: &mut [E] = match grad {
            Some(g) => g,
            None => {
                dp.clear();
                dp.resize(n, E::zero());
                dp
            }
        };
        let dx: &mut [E] = match dx {
            Some(d) => d,
            None => {
                dx_own.resize(rows * i, E::zero());
                dx_own
            }
        };
        let o = self.arch.out_dim();
        let n_tiles = rows.div_ceil(TILE);
        if n_tiles == 0 {
            return Ok(());
        }
        let (arch, p) = (&self.arch, self.params.as_slice());
        if n_tiles == 1 {
            // No task: `rayon::join` from outside the pool would hand the work to a pool
            // thread and wait for it.
            arch.backward(p, &mut caches[0], dy, dp, dx, scratch);
            return Ok(());
        }
        let (c0, rest) = caches[..n_tiles].split_at_mut(1);
        let (dy0, dy_rest) = dy.split_at(TILE * o);
        let (dx0, dx_rest) = dx.split_at_mut(TILE * i);
        tile_dp.resize_with(n_tiles - 1, Vec::new);
        tile_scratch.resize_with(n_tiles - 1, Default::default);
        rayon::join(
            || arch.backward(p, &mut c0[0], dy0, dp, dx0, scratch),
            || {
                rest.par_iter_mut()
                    .zip(tile_dp.par_iter_mut())
                    .zip(tile_scratch.par_iter_mut())
                    .zip(dy_rest.par_chunks(TILE * o))
                    .zip(dx_rest.par_chunks_mut(TILE * i))
                    .for_each(|((((c, g), sc), dy), dx)| {
                        g.clear();
                        g.resize(n, E::zero());
                        arch.backward(p, c, dy, g, dx, sc);
                    })
            },
        );
        for g in tile_dp.iter() {
            for (a, b) in dp.iter_mut().zip(g) {
                *a += *b;
            }
        }
        Ok(())
    }
}

/// The VT-MAGIC-MLP ablation's actor: an MLP over the same input `[visual | tactile (| gate)]`
/// with two equal hidden layers whose width is chosen so its parameter count is within ±10 %
/// of the fusion actor's (the closest width wins). Tanh output, as the fusion actor.
pub fn matched_mlp_config(fusion: &FusionActorConfig) -> MlpConfig {
    let target = fusion.num_params() as f64;
    let mut best = MlpConfig {
        in_dim: fusion.in_dim(),
        out_dim: fusion.act_dim,
        hidden: vec![1, 1],
        activation: fusion.activation,
        output_activation: Activation::Tanh,
        output_init_bound: Some(fusion.output_init_bound),
        init: crate::mlp::WeightInit::Torch,
    };
    let mut best_err = f64::INFINITY;
    for h in 1..4096 {
        let c = MlpConfig {
            hidden: vec![h, h],
            ..best.clone()
        };
        let err = (c.num_params() as f64 - target).abs();
        if err < best_err {
            best_err = err;
            best = c;
        }
    }
    best
}
