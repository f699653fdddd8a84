//! Multi-layer perceptrons, and the MLP-based deterministic actor and value function.

use crate::error::{config_err, Result};
use crate::float::Float;
use crate::kernels::{gemm, linear_bwd, linear_fwd, Activation};
use crate::network::{check_backward, check_len, Network};
use crate::params::{orthogonal, Init, Params, ParamsBuilder};
use crate::tape::{Recorder, TapedBatch};
use dfdx::prelude::HasShape;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// Configuration of an [`Mlp`]. PyTorch equivalent: `nn.Sequential(Linear, act, …, Linear,
/// out_act)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MlpConfig {
    /// Input width (default: 8; set it to your observation size).
    pub in_dim: usize,
    /// Output width (default: 2).
    pub out_dim: usize,
    /// Hidden layer widths (default: `[64, 64]`, openai/maddpg's `num_units = 64`).
    pub hidden: Vec<usize>,
    /// Hidden activation (default: `relu`, openai/maddpg).
    pub activation: Activation,
    /// Output activation (default: `identity`).
    pub output_activation: Activation,
    /// If set, the last layer's weights and biases are drawn from U(−b, b) instead of PyTorch's
    /// default U(±1/√fan_in) (default: none; DDPG uses 3e-3 for actors, Lillicrap et al. 2016;
    /// mjrl's policy scales PyTorch's default by 0.01, i.e. b = 0.01/√fan_in). Only with
    /// [`WeightInit::Torch`].
    pub output_init_bound: Option<f64>,
    /// How the weights are drawn (default: `torch`, PyTorch's `nn.Linear` default).
    pub init: WeightInit,
}

/// Weight initialisation of the MLP-based networks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WeightInit {
    /// PyTorch's `nn.Linear` default: weights and biases U(±1/√fan_in) (or U(±b) on the last
    /// layer with `output_init_bound`).
    #[default]
    Torch,
    /// Orthogonal weights times `gain` on the hidden layers and `output_gain` on the last one,
    /// zero biases: CleanRL's `layer_init` (PPO: gain √2, output 0.01 for the policy mean and
    /// 1.0 for the value). PyTorch: `nn.init.orthogonal_(w, gain)`, `nn.init.constant_(b, 0)`.
    Orthogonal {
        /// Gain of the hidden layers.
        gain: f64,
        /// Gain of the last layer.
        output_gain: f64,
    },
}

impl Default for MlpConfig {
    fn default() -> Self {
        MlpConfig {
            in_dim: 8,
            out_dim: 2,
            hidden: vec![64, 64],
            activation: Activation::Relu,
            output_activation: Activation::Identity,
            output_init_bound: None,
            init: WeightInit::Torch,
        }
    }
}

impl MlpConfig {
    /// Validates and builds with parameters drawn from `seed` (the same seed gives bitwise the
    /// same network; f32 and f64 builds hold the same values up to rounding).
    pub fn build<E: Float>(&self, seed: u64) -> Result<Mlp<E>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pb = ParamsBuilder::new(&mut rng);
        let arch = MlpArch::add_to(self, "", &mut pb)?;
        Ok(Mlp::from_parts(arch, pb.finish(), "mlp"))
    }

    /// Number of parameters this config builds (without building it).
    pub fn num_params(&self) -> usize {
        let mut dims = vec![self.in_dim];
        dims.extend(&self.hidden);
        dims.push(self.out_dim);
        dims.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }

    /// Floating-point operations per sample, counted analytically (see [`Flops`]): per layer
    /// `2·in·out` (product), `out` (bias) and `out` (activation).
    pub fn flops_per_sample(&self) -> Flops {
        let mut dims = vec![self.in_dim];
        dims.extend(&self.hidden);
        dims.push(self.out_dim);
        Flops::of_layers(&dims)
    }
}

/// Floating-point operations per sample of one network, counted analytically from its config
/// (not measured): a multiply–add is 2 FLOPs, an exp or a division 1. The backward pass is
/// counted as two gradient products per forward product (dX and dW, or dQ and dK, dP and dV in
/// attention) and twice the forward's elementwise work, so a training step
/// (`forward_train` + `backward`) is ≈ 3 × `forward`. The point is a floor for timing ratios:
/// two networks at the same arithmetic efficiency take times in the ratio of their FLOPs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Flops {
    /// Of the forward pass: matrix products only.
    pub forward_matmul: usize,
    /// Of the forward pass: everything (products, biases, activations, softmax, layer norms).
    pub forward: usize,
    /// Of the backward pass (gradients w.r.t. parameters and inputs).
    pub backward: usize,
}

impl Flops {
    /// Forward + backward: one training step per sample (without the optimiser).
    pub fn training(&self) -> usize {
        self.forward + self.backward
    }
    /// Adds an `(·, k) · (k, n)` product for one row.
    pub(crate) fn add_matmul(&mut self, k: usize, n: usize) {
        self.forward_matmul += 2 * k * n;
        self.forward += 2 * k * n;
        self.backward += 4 * k * n;
    }
    /// Adds `n` elementwise operations.
    pub(crate) fn add_elementwise(&mut self, n: usize) {
        self.forward += n;
        self.backward += 2 * n;
    }
    /// Of an MLP with these layer widths (input first): per layer `2·in·out` (product), `out`
    /// (bias) and `out` (activation).
    pub(crate) fn of_layers(dims: &[usize]) -> Flops {
        let mut f = Flops::default();
        for w in dims.windows(2) {
            f.add_matmul(w[0], w[1]);
            f.add_elementwise(2 * w[1]);
        }
        f
    }
}

/// The layer structure of an MLP whose parameters live at `offset` in some flat vector.
/// (Shared by [`Mlp`], the critic, the Gaussian policy and the fusion actor's head.)
#[derive(Clone, Debug)]
pub(crate) struct MlpArch {
    pub dims: Vec<usize>,
    pub act: Activation,
    pub out_act: Activation,
    /// Offsets of (weight, bias) per layer.
    pub offs: Vec<(usize, usize)>,
}

/// Activations of one forward pass: `acts[0]` is the input, `acts[l+1]` layer l's output.
#[derive(Debug, Default)]
pub(crate) struct MlpCache<E> {
    pub acts: Vec<Vec<E>>,
    pub rows: usize,
    /// Backward scratch (gradient w.r.t. the current layer's output, and its input).
    d: Vec<E>,
    dprev: Vec<E>,
}

impl MlpArch {
    /// [`MlpConfig::flops_per_sample`] of this layer structure.
    pub fn flops_per_sample(&self) -> Flops {
        Flops::of_layers(&self.dims)
    }

    pub(crate) fn add_to<E: Float, R: rand::Rng>(
        cfg: &MlpConfig,
        prefix: &str,
        pb: &mut ParamsBuilder<'_, E, R>,
    ) -> Result<MlpArch> {
        if cfg.in_dim == 0 {
            return Err(config_err(&format!("{prefix}in_dim"), "must be > 0"));
        }
        if cfg.out_dim == 0 {
            return Err(config_err(&format!("{prefix}out_dim"), "must be > 0"));
        }
        if let Some(i) = cfg.hidden.iter().position(|h| *h == 0) {
            return Err(config_err(&format!("{prefix}hidden[{i}]"), "must be > 0"));
        }
        if let Some(b) = cfg.output_init_bound {
            if !(b.is_finite() && b >= 0.0) {
                return Err(config_err(
                    &format!("{prefix}output_init_bound"),
                    format!("{b} must be finite and >= 0"),
                ));
            }
        }
        if let WeightInit::Orthogonal { gain, output_gain } = cfg.init {
            if !(gain.is_finite() && output_gain.is_finite()) {
                return Err(config_err(
                    &format!("{prefix}init"),
                    format!("orthogonal gains {gain}, {output_gain} must be finite"),
                ));
            }
        }
        let mut dims = vec![cfg.in_dim];
        dims.extend(&cfg.hidden);
        dims.push(cfg.out_dim);
        let nl = dims.len() - 1;
        let mut offs = Vec::with_capacity(nl);
        for l in 0..nl {
            let (i, o) = (dims[l], dims[l + 1]);
            if let WeightInit::Orthogonal { gain, output_gain } = cfg.init {
                let g = if l + 1 == nl { output_gain } else { gain };
                // PyTorch's weight is (out, in); ours is its transpose.
                let wt = orthogonal(o, i, g, pb.rng());
                let w: Vec<f64> = (0..i * o).map(|k| wt[(k % o) * i + k / o]).collect();
                let w = pb.add_values(format!("{prefix}layers.{l}.weight"), &[i, o], &w);
                let b = pb.add(format!("{prefix}layers.{l}.bias"), &[o], Init::Const(0.0));
                offs.push((w, b));
                continue;
            }
            let bound = match cfg.output_init_bound {
                Some(b) if l + 1 == nl => b,
                _ => 1.0 / (i as f64).sqrt(),
            };
            let w = pb.add(
                format!("{prefix}layers.{l}.weight"),
                &[i, o],
                Init::Uniform(bound),
            );
            let b = pb.add(
                format!("{prefix}layers.{l}.bias"),
                &[o],
                Init::Uniform(bound),
            );
            offs.push((w, b));
        }
        Ok(MlpArch {
            dims,
            act: cfg.activation,
            out_act: cfg.output_activation,
            offs,
        })
    }

    pub(crate) fn in_dim(&self) -> usize {
        self.dims[0]
    }
    pub(crate) fn out_dim(&self) -> usize {
        *self.dims.last().expect("mlp dims")
    }
    fn layer(&self, l: usize) -> (usize, usize, (usize, usize)) {
        (self.dims[l], self.dims[l + 1], self.offs[l])
    }

    /// Forward over `rows` rows of `x`; the output is `cache.acts.last()`.
    pub(crate) fn forward<E: Float>(&self, p: &[E], x: &[E], rows: usize, cache: &mut MlpCache<E>) {
        let nl = self.offs.len();
        cache.rows = rows;
        cache.acts.resize_with(nl + 1, Vec::new);
        cache.acts[0].clear();
        cache.acts[0].extend_from_slice(x);
        for l in 0..nl {
            let (i, o, (wo, bo)) = self.layer(l);
            let (prev, next) = cache.acts.split_at_mut(l + 1);
            let y = &mut next[0];
            y.resize(rows * o, E::zero());
            linear_fwd(&prev[l], rows, i, o, &p[wo..wo + i * o], &p[bo..bo + o], y);
            if l + 1 == nl {
                self.out_act.apply(y);
            } else {
                self.act.apply(y);
            }
        }
    }

    /// Backward from `dy` (rows × out): accumulates into `dp` (the whole flat gradient) if
    /// given, and writes `dx` (rows × in) if given. Scratch lives in the cache (no allocation
    /// after warm-up).
    pub(crate) fn backward<E: Float>(
        &self,
        p: &[E],
        cache: &mut MlpCache<E>,
        dy: &[E],
        dp: Option<&mut [E]>,
        dx: Option<&mut [E]>,
    ) {
        self.backward_cols(p, cache, dy, dp, dx, 0..self.in_dim());
    }

    /// [`MlpArch::backward`] with `dx` only the input gradient's columns `cols`
    /// (rows × `cols.len()`): the first layer's input product over those rows of `W`.
    pub(crate) fn backward_cols<E: Float>(
        &self,
        p: &[E],
        cache: &mut MlpCache<E>,
        dy: &[E],
        mut dp: Option<&mut [E]>,
        dx: Option<&mut [E]>,
        cols: std::ops::Range<usize>,
    ) {
        let nl = self.offs.len();
        let rows = cache.rows;
        let mut d = std::mem::take(&mut cache.d);
        let mut dprev = std::mem::take(&mut cache.dprev);
        d.clear();
        d.extend_from_slice(dy);
        let mut dx = dx;
        for l in (0..nl).rev() {
            let (i, o, (wo, bo)) = self.layer(l);
            let act = if l + 1 == nl { self.out_act } else { self.act };
            act.backward(&cache.acts[l + 1], &mut d);
            let w = &p[wo..wo + i * o];
            let x = &cache.acts[l];
            let want_dx = l > 0 || dx.is_some();
            if want_dx {
                dprev.resize(rows * i, E::zero());
            }
            let mut dxl: Option<&mut [E]> = match (l > 0, want_dx) {
                (true, _) => Some(&mut dprev[..]),
                (false, true) => dx.take(),
                (false, false) => None,
            };
            // Some of the first layer's input columns only: dx[:, cols] = d · W[cols, :]ᵀ.
            let part = (l == 0 && cols != (0..i)).then(|| dxl.take()).flatten();
            match dp.as_deref_mut() {
                Some(dp) => {
                    let (dw, db) = split2(dp, wo, i * o, bo, o);
                    linear_bwd(x, rows, i, o, w, &d, dw, db, dxl);
                }
                None => {
                    if let Some(dxl) = dxl {
                        gemm(rows, o, i, &d, (o, 1), w, (1, o), E::zero(), dxl, i);
                    }
                }
            }
            if let Some(dxc) = part {
                let n = cols.len();
                let wc = &w[cols.start * o..];
                gemm(rows, o, n, &d, (o, 1), wc, (1, o), E::zero(), dxc, n);
            }
            if l > 0 {
                std::mem::swap(&mut d, &mut dprev);
            }
        }
        cache.d = d;
        cache.dprev = dprev;
    }

    /// Forward-mode tangent: `t = (∂f/∂θ)·v` for the rows of `x`; writes the output too.
    pub(crate) fn jvp<E: Float>(
        &self,
        p: &[E],
        v: &[E],
        x: &[E],
        rows: usize,
        out: &mut [E],
        tangent: &mut [E],
    ) {
        let nl = self.offs.len();
        let mut h = x.to_vec();
        let mut t = vec![E::zero(); rows * self.dims[0]];
        for l in 0..nl {
            let (i, o, (wo, bo)) = self.layer(l);
            // z = h W + b ; dz = t W + h dW + db
            let mut z = vec![E::zero(); rows * o];
            linear_fwd(&h, rows, i, o, &p[wo..wo + i * o], &p[bo..bo + o], &mut z);
            let mut dz = vec![E::zero(); rows * o];
            linear_fwd(&h, rows, i, o, &v[wo..wo + i * o], &v[bo..bo + o], &mut dz);
            gemm(
                rows,
                i,
                o,
                &t,
                (i, 1),
                &p[wo..wo + i * o],
                (o, 1),
                E::one(),
                &mut dz,
                o,
            );
            let act = if l + 1 == nl { self.out_act } else { self.act };
            act.apply(&mut z);
            act.backward(&z, &mut dz);
            h = z;
            t = dz;
        }
        out.copy_from_slice(&h);
        tangent.copy_from_slice(&t);
    }
}

/// Two disjoint mutable sub-slices `[a, a+na)` and `[b, b+nb)` of `v` (a < b).
pub(crate) fn split2<E>(
    v: &mut [E],
    a: usize,
    na: usize,
    b: usize,
    nb: usize,
) -> (&mut [E], &mut [E]) {
    debug_assert!(a + na <= b);
    let (lo, hi) = v.split_at_mut(b);
    (&mut lo[a..a + na], &mut hi[..nb])
}

/// A pool of forward caches, so tape-free inference allocates nothing after warm-up.
#[derive(Debug, Default)]
pub(crate) struct Pool<C>(Mutex<Vec<C>>);

impl<C: Default> Pool<C> {
    pub(crate) fn take(&self) -> C {
        self.0
            .lock()
            .map(|mut v| v.pop())
            .ok()
            .flatten()
            .unwrap_or_default()
    }
    pub(crate) fn give(&self, c: C) {
        if let Ok(mut v) = self.0.lock() {
            if v.len() < 8 {
                v.push(c);
            }
        }
    }
}

/// A multi-layer perceptron `(B, in) → (B, out)`.
///
/// PyTorch equivalent: `nn.Sequential(nn.Linear(in, h1), nn.ReLU(), …, nn.Linear(hk, out))`
/// (weights stored transposed, `(in, out)`; default init as PyTorch's `nn.Linear`:
/// U(±1/√fan_in) for weights and biases).
#[derive(Debug)]
pub struct Mlp<E: Float = f32> {
    arch: Arc<MlpArch>,
    params: Params<E>,
    pub(crate) kind: &'static str,
    pool: Pool<MlpCache<E>>,
    /// Activations of the last `forward_train`.
    train: MlpCache<E>,
}

impl<E: Float> Clone for Mlp<E> {
    fn clone(&self) -> Self {
        Mlp {
            arch: self.arch.clone(),
            params: self.params.clone(),
            kind: self.kind,
            pool: Pool::default(),
            train: MlpCache::default(),
        }
    }
}

impl<E: Float> Mlp<E> {
    pub(crate) fn from_parts(arch: MlpArch, params: Params<E>, kind: &'static str) -> Self {
        Mlp {
            arch: Arc::new(arch),
            params,
            kind,
            pool: Pool::default(),
            train: MlpCache::default(),
        }
    }
    pub(crate) fn arch_arc(&self) -> Arc<MlpArch> {
        self.arch.clone()
    }
    /// Layer widths, input first.
    pub fn dims(&self) -> &[usize] {
        &self.arch.dims
    }
}

impl<E: Float> Network<E> for Mlp<E> {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn flops_per_sample(&self) -> Option<Flops> {
        Some(self.arch.flops_per_sample())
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
        mlp_taped(&self.arch, &self.params, x, "Mlp::forward_taped input")
    }
    fn forward_into(&self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        check_len("Mlp::forward input", x.len(), batch, self.in_dim())?;
        check_len("Mlp::forward output", out.len(), batch, self.out_dim())?;
        let mut c = self.pool.take();
        self.arch.forward(self.params.as_slice(), x, batch, &mut c);
        out.copy_from_slice(c.acts.last().expect("mlp output"));
        self.pool.give(c);
        Ok(())
    }
    fn box_clone(&self) -> Box<dyn Network<E>> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        mlp_forward_train(&self.arch, &self.params, &mut self.train, x, batch, out)
    }
    fn backward(&mut self, dy: &[E], grad: Option<&mut [E]>, dx: Option<&mut [E]>) -> Result<()> {
        mlp_backward(
            &self.arch,
            &self.params,
            &mut self.train,
            self.kind,
            dy,
            grad,
            dx,
        )
    }
    fn backward_input_cols(
        &mut self,
        dy: &[E],
        cols: std::ops::Range<usize>,
        dx: &mut [E],
    ) -> Result<()> {
        mlp_backward_input_cols(
            &self.arch,
            &self.params,
            &mut self.train,
            self.kind,
            dy,
            cols,
            dx,
        )
    }
    fn jvp(
        &self,
        x: &[E],
        batch: usize,
        dir: &[E],
        out: &mut [E],
        tangent: &mut [E],
    ) -> Result<()> {
        check_len("Mlp::jvp input", x.len(), batch, self.in_dim())?;
        check_len("Mlp::jvp direction", dir.len(), 1, self.num_params())?;
        check_len("Mlp::jvp output", out.len(), batch, self.out_dim())?;
        check_len("Mlp::jvp tangent", tangent.len(), batch, self.out_dim())?;
        self.arch
            .jvp(self.params.as_slice(), dir, x, batch, out, tangent);
        Ok(())
    }
}

/// [`Network::forward_train`] of an MLP architecture (shared by the MLP-based networks).
pub(crate) fn mlp_forward_train<E: Float>(
    arch: &MlpArch,
    params: &Params<E>,
    cache: &mut MlpCache<E>,
    x: &[E],
    batch: usize,
    out: &mut [E],
) -> Result<()> {
    check_len("forward_train input", x.len(), batch, arch.in_dim())?;
    check_len("forward_train output", out.len(), batch, arch.out_dim())?;
    arch.forward(params.as_slice(), x, batch, cache);
    out.copy_from_slice(cache.acts.last().expect("mlp output"));
    Ok(())
}

/// [`Network::backward`] of an MLP architecture after [`mlp_forward_train`].
pub(crate) fn mlp_backward<E: Float>(
    arch: &MlpArch,
    params: &Params<E>,
    cache: &mut MlpCache<E>,
    kind: &'static str,
    dy: &[E],
    grad: Option<&mut [E]>,
    dx: Option<&mut [E]>,
) -> Result<()> {
    check_backward(kind, cache.acts.len(), cache.rows, arch.out_dim(), dy.len())?;
    if let Some(g) = &grad {
        check_len("backward grad", g.len(), 1, params.len())?;
    }
    if let Some(d) = &dx {
        check_len("backward dx", d.len(), cache.rows, arch.in_dim())?;
    }
    arch.backward(params.as_slice(), cache, dy, grad, dx);
    Ok(())
}

/// [`Network::backward_input_cols`] of an MLP architecture after [`mlp_forward_train`].
pub(crate) fn mlp_backward_input_cols<E: Float>(
    arch: &MlpArch,
    params: &Params<E>,
    cache: &mut MlpCache<E>,
    kind: &'static str,
    dy: &[E],
    cols: std::ops::Range<usize>,
    dx: &mut [E],
) -> Result<()> {
    check_backward(kind, cache.acts.len(), cache.rows, arch.out_dim(), dy.len())?;
    crate::network::check_cols(kind, &cols, arch.in_dim())?;
    check_len("backward_input_cols dx", dx.len(), cache.rows, cols.len())?;
    arch.backward_cols(params.as_slice(), cache, dy, None, Some(dx), cols);
    Ok(())
}

/// Taped forward of an MLP architecture whose parameters are `params` (offset 0 layout).
pub(crate) fn mlp_taped<E: Float>(
    arch: &Arc<MlpArch>,
    params: &Params<E>,
    x: TapedBatch<E>,
    what: &str,
) -> Result<TapedBatch<E>> {
    let (b, i) = *x.shape();
    if i != arch.in_dim() {
        return Err(crate::error::shape_err(what, &[b, arch.in_dim()], &[b, i]));
    }
    let (datas, rec) = Recorder::start(vec![x]);
    let p = params.shared();
    let mut cache = MlpCache::default();
    arch.forward(&p, &datas[0], b, &mut cache);
    let out = cache.acts.last().expect("mlp output").clone();
    let arch = arch.clone();
    rec.finish(
        out,
        (b, arch.out_dim()),
        Some(params.key()),
        move |dy, dxs, dp| {
            let mut cache = cache;
            arch.backward(&p, &mut cache, dy, Some(dp), Some(&mut dxs[0]));
        },
    )
}

/// Deterministic actor μ(s) ∈ [−1, 1]^A: an MLP with a tanh output (DDPG/MADDPG actor; the
/// paper's arm and wrist agents). Builds an [`Mlp`] of kind `"actor"`.
/// PyTorch equivalent: `nn.Sequential(Linear, ReLU, Linear, ReLU, Linear, Tanh)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActorConfig {
    /// Observation width (default: 9 = the arm agent's 6 joints + 3-D grasp-point distance).
    pub obs_dim: usize,
    /// Action width (default: 6, the arm agent).
    pub act_dim: usize,
    /// Hidden widths (default: `[64, 64]`, openai/maddpg `num_units = 64`).
    pub hidden: Vec<usize>,
    /// Hidden activation (default: `relu`, openai/maddpg).
    pub activation: Activation,
    /// Final-layer init bound U(±b) (default: 3e-3, DDPG, Lillicrap et al. 2016, so initial
    /// actions are near 0 and tanh is not saturated).
    pub output_init_bound: f64,
}

impl Default for ActorConfig {
    fn default() -> Self {
        ActorConfig {
            obs_dim: 9,
            act_dim: 6,
            hidden: vec![64, 64],
            activation: Activation::Relu,
            output_init_bound: 3e-3,
        }
    }
}

impl ActorConfig {
    /// The equivalent MLP config.
    pub fn mlp(&self) -> MlpConfig {
        MlpConfig {
            in_dim: self.obs_dim,
            out_dim: self.act_dim,
            hidden: self.hidden.clone(),
            activation: self.activation,
            output_activation: Activation::Tanh,
            output_init_bound: Some(self.output_init_bound),
            init: WeightInit::Torch,
        }
    }
    /// Validates and builds (seeded).
    pub fn build<E: Float>(&self, seed: u64) -> Result<Mlp<E>> {
        let mut m = self.mlp().build(seed)?;
        m.kind = "actor";
        Ok(m)
    }
}

/// State-value function V(s) (B, obs) → (B, 1), for the PPO/NPG baselines. Builds an [`Mlp`] of
/// kind `"value"`. PyTorch equivalent: `nn.Sequential(Linear, ReLU, Linear, ReLU, Linear(·, 1))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ValueConfig {
    /// Observation width (default: 38 = the approach phase: 30 joints + 3-D palm distance + 5
    /// fingertip distances).
    pub obs_dim: usize,
    /// Hidden widths (default: `[128, 128]`, mjrl's `MLPBaseline`).
    pub hidden: Vec<usize>,
    /// Hidden activation (default: `relu`, mjrl's `MLPBaseline`).
    pub activation: Activation,
    /// Weight initialisation (default: `torch`, mjrl's `MLPBaseline`; CleanRL's PPO critic is
    /// orthogonal with gain √2 and output gain 1).
    pub init: WeightInit,
}

impl Default for ValueConfig {
    fn default() -> Self {
        ValueConfig {
            obs_dim: 38,
            hidden: vec![128, 128],
            activation: Activation::Relu,
            init: WeightInit::Torch,
        }
    }
}

impl ValueConfig {
    /// The equivalent MLP config.
    pub fn mlp(&self) -> MlpConfig {
        MlpConfig {
            in_dim: self.obs_dim,
            out_dim: 1,
            hidden: self.hidden.clone(),
            activation: self.activation,
            output_activation: Activation::Identity,
            output_init_bound: None,
            init: self.init,
        }
    }
    /// Validates and builds (seeded).
    pub fn build<E: Float>(&self, seed: u64) -> Result<Mlp<E>> {
        let mut m = self.mlp().build(seed)?;
        m.kind = "value";
        Ok(m)
    }
}
