//! The network interface the learners are written against, and a plain runtime-shaped MLP that
//! implements it.
//!
//! Why a flat-parameter trait: every algorithm here needs the same few things from a network —
//! batched forward with and without a backward cache, a vector–Jacobian product that also returns
//! the gradient with respect to the input (DDPG's actor update flows through the critic's action
//! input), optionally an exact Jacobian–vector product (NPG's Fisher-vector product), and flat
//! access to parameters and gradients (Adam, gradient clipping, soft target updates, checkpoints
//! and CG all work on flat vectors). Any network type — vt-nets' dfdx networks, the visuo-tactile
//! fusion actor — plugs into every learner by implementing [`DiffNet`]; the learners hold
//! `Box<dyn DiffNet>` so agents with different network types coexist in one MADDPG learner.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::error::{bad_config, check_len, MarlError, Result};

/// A differentiable function `R^(batch × in_dim) → R^(batch × out_dim)` with flat parameters.
/// Row-major batches: row b of `x` is `x[b*in_dim..(b+1)*in_dim]`.
pub trait DiffNet: Send + Sync {
    /// A short name of the network type (stored in checkpoints).
    fn kind(&self) -> &str;
    /// Input width.
    fn in_dim(&self) -> usize;
    /// Output width.
    fn out_dim(&self) -> usize;
    /// All parameters, flat.
    fn params(&self) -> &[f32];
    /// All parameters, flat, mutable (optimisers and soft updates write here).
    fn params_mut(&mut self) -> &mut [f32];
    /// Accumulated gradients, same layout as [`DiffNet::params`].
    fn grads(&self) -> &[f32];
    /// Accumulated gradients, mutable.
    fn grads_mut(&mut self) -> &mut [f32];
    /// Parameters and gradients at once (optimiser steps without copying).
    fn params_grads_mut(&mut self) -> (&mut [f32], &mut [f32]);
    /// Inference (no cache). `out` has `batch * out_dim` entries.
    fn forward(&mut self, x: &[f32], batch: usize, out: &mut [f32]) -> Result<()>;
    /// Forward pass that keeps what [`DiffNet::backward`] needs.
    fn forward_train(&mut self, x: &[f32], batch: usize, out: &mut [f32]) -> Result<()>;
    /// Vector–Jacobian product of the last `forward_train`: adds `Jᵀ grad_out` to the parameter
    /// gradients and, if asked, writes the input gradient (`batch * in_dim`).
    fn backward(&mut self, grad_out: &[f32], grad_in: Option<&mut [f32]>) -> Result<()>;
    /// Exact Jacobian–vector product with respect to the parameters: writes `J(x) · tangent`
    /// (`batch * out_dim`). Needed by NPG only.
    fn jvp(&mut self, x: &[f32], batch: usize, tangent: &[f32], out: &mut [f32]) -> Result<()> {
        let _ = (x, batch, tangent, out);
        Err(MarlError::Unsupported {
            net: self.kind().to_string(),
            op: "jvp",
        })
    }
    /// Sets the gradients to zero.
    fn zero_grad(&mut self) {
        self.grads_mut().fill(0.0);
    }
    /// A boxed deep copy (target networks).
    fn clone_box(&self) -> Box<dyn DiffNet>;
}

impl Clone for Box<dyn DiffNet> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// Nonlinearity of an MLP layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// Identity.
    Identity,
    /// tanh.
    Tanh,
    /// max(0, x).
    Relu,
}

/// Weight initialisation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Init {
    /// PyTorch's `nn.Linear` default: W, b ~ U(−1/√fan_in, 1/√fan_in).
    TorchDefault,
    /// Orthogonal weights times `gain` (hidden layers) / `output_gain` (last layer), zero biases
    /// (CleanRL's `layer_init`, PyTorch `nn.init.orthogonal_`).
    Orthogonal {
        /// Gain of hidden layers (CleanRL: √2).
        gain: f32,
        /// Gain of the output layer (CleanRL: 0.01 actor, 1.0 critic).
        output_gain: f32,
    },
}

/// A multi-layer perceptron's shape and initialisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MlpConfig {
    /// Layer widths, input first, output last (default: `[1, 64, 64, 1]`).
    pub sizes: Vec<usize>,
    /// Hidden nonlinearity (default: ReLU).
    pub hidden_activation: Activation,
    /// Output nonlinearity (default: identity; tanh for deterministic actors).
    pub output_activation: Activation,
    /// Initialisation (default: PyTorch's).
    pub init: Init,
    /// Factor applied to the last layer after initialisation (default: 1.0; mjrl's policy uses 0.01).
    pub last_layer_scale: f32,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self {
            sizes: vec![1, 64, 64, 1],
            hidden_activation: Activation::Relu,
            output_activation: Activation::Identity,
            init: Init::TorchDefault,
            last_layer_scale: 1.0,
        }
    }
}

impl MlpConfig {
    /// An MLP `input → hidden… → output`.
    pub fn new(input: usize, hidden: &[usize], output: usize, act: Activation) -> Self {
        let mut sizes = vec![input];
        sizes.extend_from_slice(hidden);
        sizes.push(output);
        Self {
            sizes,
            hidden_activation: act,
            ..Self::default()
        }
    }
    /// Sets the output activation.
    pub fn with_output(mut self, act: Activation) -> Self {
        self.output_activation = act;
        self
    }
    /// Sets the initialisation.
    pub fn with_init(mut self, init: Init) -> Self {
        self.init = init;
        self
    }
    /// Sets the last-layer scale.
    pub fn with_last_layer_scale(mut self, s: f32) -> Self {
        self.last_layer_scale = s;
        self
    }

    /// Validates and builds the network, initialised from `seed`.
    pub fn build(&self, seed: u64) -> Result<Mlp> {
        if self.sizes.len() < 2 || self.sizes.contains(&0) {
            return Err(bad_config(
                "MlpConfig",
                "sizes",
                format!("{:?}", self.sizes),
                "needs >= 2 entries, all > 0",
            ));
        }
        if !self.last_layer_scale.is_finite() {
            return Err(bad_config(
                "MlpConfig",
                "last_layer_scale",
                self.last_layer_scale,
                "must be finite",
            ));
        }
        let mut offsets = Vec::new();
        let mut n = 0;
        for w in self.sizes.windows(2) {
            offsets.push(n);
            n += w[0] * w[1] + w[1];
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = vec![0.0f32; n];
        let layers = self.sizes.len() - 1;
        for l in 0..layers {
            let (din, dout) = (self.sizes[l], self.sizes[l + 1]);
            let off = offsets[l];
            let (w, b) = params[off..off + dout * din + dout].split_at_mut(dout * din);
            match self.init {
                Init::TorchDefault => {
                    let bound = 1.0 / (din as f32).sqrt();
                    for v in w.iter_mut() {
                        *v = rng.gen_range(-bound..bound);
                    }
                    for v in b.iter_mut() {
                        *v = rng.gen_range(-bound..bound);
                    }
                }
                Init::Orthogonal { gain, output_gain } => {
                    let g = if l + 1 == layers { output_gain } else { gain };
                    orthogonal(dout, din, g, &mut rng, w);
                    b.fill(0.0);
                }
            }
            if l + 1 == layers {
                for v in w.iter_mut().chain(b.iter_mut()) {
                    *v *= self.last_layer_scale;
                }
            }
        }
        Ok(Mlp {
            cfg: self.clone(),
            offsets,
            grads: vec![0.0; n],
            params,
            acts: vec![Vec::new(); layers + 1],
            batch: 0,
            scratch: [Vec::new(), Vec::new()],
        })
    }
}

/// Fills `w` (rows × cols, row-major) with a random orthogonal matrix times `gain`
/// (PyTorch `orthogonal_`: QR of a Gaussian matrix, signs fixed by R's diagonal).
fn orthogonal(rows: usize, cols: usize, gain: f32, rng: &mut ChaCha8Rng, w: &mut [f32]) {
    // Work on the tall orientation (r ≥ c), orthonormalise its columns (modified Gram–Schmidt).
    let (r, c, transpose) = if rows >= cols {
        (rows, cols, false)
    } else {
        (cols, rows, true)
    };
    let mut a: Vec<f64> = (0..r * c)
        .map(|_| rng.sample::<f64, _>(StandardNormal))
        .collect();
    for j in 0..c {
        for k in 0..j {
            let dot: f64 = (0..r).map(|i| a[i * c + j] * a[i * c + k]).sum();
            for i in 0..r {
                a[i * c + j] -= dot * a[i * c + k];
            }
        }
        let norm: f64 = (0..r)
            .map(|i| a[i * c + j].powi(2))
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        for i in 0..r {
            a[i * c + j] /= norm;
        }
    }
    for i in 0..rows {
        for j in 0..cols {
            let v = if transpose {
                a[j * c + i]
            } else {
                a[i * c + j]
            };
            w[i * cols + j] = gain * v as f32;
        }
    }
}

/// A runtime-shaped MLP on flat f32 parameters, layer l storing `W_l` (out × in, row-major) then
/// `b_l`. PyTorch equivalent: `nn.Sequential(nn.Linear, act, …, nn.Linear, out_act)`.
#[derive(Clone, Debug)]
pub struct Mlp {
    cfg: MlpConfig,
    offsets: Vec<usize>,
    params: Vec<f32>,
    grads: Vec<f32>,
    /// acts[0] = last training input, acts[l+1] = output of layer l (after its activation).
    acts: Vec<Vec<f32>>,
    batch: usize,
    scratch: [Vec<f32>; 2],
}

fn activate(act: Activation, z: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Tanh => z.iter_mut().for_each(|v| *v = v.tanh()),
        Activation::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
    }
}

/// Multiplies `d` by the activation's derivative, given the activation's output `y`.
fn activate_grad(act: Activation, y: &[f32], d: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Tanh => d.iter_mut().zip(y).for_each(|(g, y)| *g *= 1.0 - y * y),
        Activation::Relu => d.iter_mut().zip(y).for_each(|(g, y)| {
            if *y <= 0.0 {
                *g = 0.0
            }
        }),
    }
}

/// `z (b × dout) = x (b × din) · Wᵀ + bias` (overwrites `z`).
fn linear(x: &[f32], b: usize, din: usize, dout: usize, wb: &[f32], z: &mut [f32]) {
    use ndarray::{linalg::general_mat_mul, ArrayView2, ArrayViewMut2};
    let (w, bias) = wb.split_at(dout * din);
    for row in z.chunks_exact_mut(dout) {
        row.copy_from_slice(&bias[..dout]);
    }
    let xv = ArrayView2::from_shape((b, din), &x[..b * din]).expect("shape checked by caller");
    let wv = ArrayView2::from_shape((dout, din), w).expect("shape checked by caller");
    let mut zv = ArrayViewMut2::from_shape((b, dout), &mut z[..b * dout]).expect("shape checked");
    general_mat_mul(1.0, &xv, &wv.t(), 1.0, &mut zv);
}

impl Mlp {
    /// The config it was built from.
    pub fn config(&self) -> &MlpConfig {
        &self.cfg
    }
    fn layers(&self) -> usize {
        self.cfg.sizes.len() - 1
    }
    fn act_of(&self, l: usize) -> Activation {
        if l + 1 == self.layers() {
            self.cfg.output_activation
        } else {
            self.cfg.hidden_activation
        }
    }
    fn check_io(&self, x: usize, batch: usize, out: usize) -> Result<()> {
        check_len("mlp input", batch * self.in_dim(), x)?;
        check_len("mlp output", batch * self.out_dim(), out)
    }
}

impl DiffNet for Mlp {
    fn kind(&self) -> &str {
        "mlp"
    }
    fn in_dim(&self) -> usize {
        self.cfg.sizes[0]
    }
    fn out_dim(&self) -> usize {
        *self.cfg.sizes.last().expect("validated")
    }
    fn params(&self) -> &[f32] {
        &self.params
    }
    fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }
    fn grads(&self) -> &[f32] {
        &self.grads
    }
    fn grads_mut(&mut self) -> &mut [f32] {
        &mut self.grads
    }
    fn params_grads_mut(&mut self) -> (&mut [f32], &mut [f32]) {
        (&mut self.params, &mut self.grads)
    }

    fn forward(&mut self, x: &[f32], batch: usize, out: &mut [f32]) -> Result<()> {
        self.check_io(x.len(), batch, out.len())?;
        let layers = self.layers();
        let [mut a, mut b] = std::mem::take(&mut self.scratch);
        for l in 0..layers {
            let (din, dout) = (self.cfg.sizes[l], self.cfg.sizes[l + 1]);
            let wb = &self.params[self.offsets[l]..self.offsets[l] + dout * din + dout];
            let input: &[f32] = if l == 0 { x } else { &a };
            if l + 1 == layers {
                linear(input, batch, din, dout, wb, out);
                activate(self.act_of(l), out);
            } else {
                b.resize(batch * dout, 0.0);
                linear(input, batch, din, dout, wb, &mut b);
                activate(self.act_of(l), &mut b);
                std::mem::swap(&mut a, &mut b);
            }
        }
        self.scratch = [a, b];
        Ok(())
    }

    fn forward_train(&mut self, x: &[f32], batch: usize, out: &mut [f32]) -> Result<()> {
        self.check_io(x.len(), batch, out.len())?;
        let layers = self.layers();
        self.batch = batch;
        let mut acts = std::mem::take(&mut self.acts);
        acts[0].clear();
        acts[0].extend_from_slice(x);
        for l in 0..layers {
            let (din, dout) = (self.cfg.sizes[l], self.cfg.sizes[l + 1]);
            let wb = &self.params[self.offsets[l]..self.offsets[l] + dout * din + dout];
            let (lo, hi) = acts.split_at_mut(l + 1);
            hi[0].resize(batch * dout, 0.0);
            linear(&lo[l], batch, din, dout, wb, &mut hi[0]);
            activate(self.act_of(l), &mut hi[0]);
        }
        out.copy_from_slice(&acts[layers]);
        self.acts = acts;
        Ok(())
    }

    fn backward(&mut self, grad_out: &[f32], grad_in: Option<&mut [f32]>) -> Result<()> {
        use ndarray::{linalg::general_mat_mul, ArrayView2, ArrayViewMut2};
        let batch = self.batch;
        check_len("mlp grad_out", batch * self.out_dim(), grad_out.len())?;
        check_len(
            "mlp cached batch",
            batch * self.in_dim(),
            self.acts[0].len(),
        )?;
        if let Some(g) = &grad_in {
            check_len("mlp grad_in", batch * self.in_dim(), g.len())?;
        }
        let layers = self.layers();
        let [mut d, mut dx] = std::mem::take(&mut self.scratch);
        d.clear();
        d.extend_from_slice(grad_out);
        let want_in = grad_in.is_some();
        for l in (0..layers).rev() {
            let (din, dout) = (self.cfg.sizes[l], self.cfg.sizes[l + 1]);
            activate_grad(self.act_of(l), &self.acts[l + 1], &mut d);
            let off = self.offsets[l];
            {
                let (gw, gb) = self.grads[off..off + dout * din + dout].split_at_mut(dout * din);
                let dv = ArrayView2::from_shape((batch, dout), &d[..]).expect("checked");
                let xv = ArrayView2::from_shape((batch, din), &self.acts[l][..]).expect("checked");
                let mut gwv = ArrayViewMut2::from_shape((dout, din), gw).expect("checked");
                general_mat_mul(1.0, &dv.t(), &xv, 1.0, &mut gwv);
                for row in d.chunks_exact(dout) {
                    for (g, v) in gb.iter_mut().zip(row) {
                        *g += v;
                    }
                }
            }
            if l > 0 || want_in {
                dx.resize(batch * din, 0.0);
                let w = &self.params[off..off + dout * din];
                let dv = ArrayView2::from_shape((batch, dout), &d[..]).expect("checked");
                let wv = ArrayView2::from_shape((dout, din), w).expect("checked");
                let mut dxv =
                    ArrayViewMut2::from_shape((batch, din), &mut dx[..]).expect("checked");
                general_mat_mul(1.0, &dv, &wv, 0.0, &mut dxv);
                std::mem::swap(&mut d, &mut dx);
            }
        }
        if let Some(g) = grad_in {
            g.copy_from_slice(&d);
        }
        self.scratch = [d, dx];
        Ok(())
    }

    fn jvp(&mut self, x: &[f32], batch: usize, tangent: &[f32], out: &mut [f32]) -> Result<()> {
        self.check_io(x.len(), batch, out.len())?;
        check_len("mlp tangent", self.params.len(), tangent.len())?;
        let layers = self.layers();
        let mut h = x.to_vec();
        let mut dh: Option<Vec<f32>> = None;
        for l in 0..layers {
            let (din, dout) = (self.cfg.sizes[l], self.cfg.sizes[l + 1]);
            let off = self.offsets[l];
            let wb = &self.params[off..off + dout * din + dout];
            let twb = &tangent[off..off + dout * din + dout];
            let mut z = vec![0.0; batch * dout];
            linear(&h, batch, din, dout, wb, &mut z);
            // dz = h · dWᵀ + db + dh · Wᵀ
            let mut dz = vec![0.0; batch * dout];
            linear(&h, batch, din, dout, twb, &mut dz);
            if let Some(dh) = &dh {
                let mut tmp = vec![0.0; batch * dout];
                let zero_bias: Vec<f32> = wb[..dout * din]
                    .iter()
                    .copied()
                    .chain(std::iter::repeat_n(0.0, dout))
                    .collect();
                linear(dh, batch, din, dout, &zero_bias, &mut tmp);
                dz.iter_mut().zip(&tmp).for_each(|(a, b)| *a += b);
            }
            activate(self.act_of(l), &mut z);
            activate_grad(self.act_of(l), &z, &mut dz);
            h = z;
            dh = Some(dz);
        }
        out.copy_from_slice(&dh.expect("at least one layer"));
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn DiffNet> {
        Box::new(self.clone())
    }
}

/// Adam's hyper-parameters (PyTorch `torch.optim.Adam` defaults unless stated by the learner).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdamConfig {
    /// Learning rate (default: 1e-3; PyTorch).
    pub lr: f32,
    /// First-moment decay β1 (default: 0.9; PyTorch).
    pub beta1: f32,
    /// Second-moment decay β2 (default: 0.999; PyTorch).
    pub beta2: f32,
    /// Denominator epsilon (default: 1e-8; PyTorch; CleanRL's PPO uses 1e-5).
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

impl AdamConfig {
    /// Validates and builds an optimiser for `n` parameters.
    pub fn build(&self, n: usize) -> Result<Adam> {
        if !(self.lr.is_finite() && self.lr >= 0.0) {
            return Err(bad_config(
                "AdamConfig",
                "lr",
                self.lr,
                "must be finite and >= 0",
            ));
        }
        if !(0.0..1.0).contains(&self.beta1) || !(0.0..1.0).contains(&self.beta2) {
            return Err(bad_config(
                "AdamConfig",
                "beta1/beta2",
                format!("{}/{}", self.beta1, self.beta2),
                "must be in [0, 1)",
            ));
        }
        if !(self.eps > 0.0) {
            return Err(bad_config("AdamConfig", "eps", self.eps, "must be > 0"));
        }
        Ok(Adam {
            cfg: self.clone(),
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        })
    }
}

/// Adam on a flat parameter vector, with PyTorch's exact update:
/// `p −= lr/(1−β1ᵗ) · m / (√v/√(1−β2ᵗ) + ε)`.
#[derive(Clone, Debug)]
pub struct Adam {
    cfg: AdamConfig,
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
}

impl Adam {
    /// The config.
    pub fn config(&self) -> &AdamConfig {
        &self.cfg
    }
    /// Sets the learning rate (annealing).
    pub fn set_lr(&mut self, lr: f32) {
        self.cfg.lr = lr;
    }
    /// One step.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<()> {
        check_len("adam params", self.m.len(), params.len())?;
        check_len("adam grads", self.m.len(), grads.len())?;
        self.t += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
        } = self.cfg;
        let bc1 = 1.0 - beta1.powi(self.t.min(i32::MAX as u64) as i32);
        let bc2 = 1.0 - beta2.powi(self.t.min(i32::MAX as u64) as i32);
        let step = lr / bc1;
        let bc2s = bc2.sqrt();
        for i in 0..params.len() {
            let g = grads[i];
            self.m[i] = beta1 * self.m[i] + (1.0 - beta1) * g;
            self.v[i] = beta2 * self.v[i] + (1.0 - beta2) * g * g;
            params[i] -= step * self.m[i] / (self.v[i].sqrt() / bc2s + eps);
        }
        Ok(())
    }
}

/// Steps a network with its optimiser and zeroes its gradients.
pub fn adam_step(net: &mut dyn DiffNet, opt: &mut Adam) -> Result<()> {
    let (p, g) = net.params_grads_mut();
    opt.step(p, g)?;
    g.fill(0.0);
    Ok(())
}

/// Global L2 norm of several gradient vectors.
pub fn grad_norm(grads: &[&[f32]]) -> f32 {
    grads
        .iter()
        .flat_map(|g| g.iter())
        .map(|v| (*v as f64).powi(2))
        .sum::<f64>()
        .sqrt() as f32
}

/// PyTorch `clip_grad_norm_`: scales the gradients of `nets` jointly by
/// `max_norm / (norm + 1e-6)` when that is < 1. Returns the norm before clipping.
pub fn clip_grad_norm(nets: &mut [&mut dyn DiffNet], max_norm: f32) -> f32 {
    let norm = grad_norm(&nets.iter().map(|n| n.grads()).collect::<Vec<_>>());
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for n in nets.iter_mut() {
            n.grads_mut().iter_mut().for_each(|g| *g *= coef);
        }
    }
    norm
}

/// Soft (Polyak) target update, exactly CleanRL's `τ·θ + (1−τ)·θ_target`.
pub fn soft_update(target: &mut dyn DiffNet, online: &dyn DiffNet, tau: f32) {
    for (t, o) in target.params_mut().iter_mut().zip(online.params()) {
        *t = tau * o + (1.0 - tau) * *t;
    }
}

/// Conformance check for any [`DiffNet`] (run it on every network type that is plugged into a
/// learner, e.g. through [`crate::NetsNet`]): `forward` and `forward_train` agree, batch rows are
/// independent, `backward`'s parameter and input gradients and (if supported) `jvp` match central
/// finite differences, `zero_grad` zeroes, `clone_box` copies parameters, and wrong lengths are
/// errors. Finite differences use step `eps` (1e-2 suits f32 networks) and tolerance
/// `abs_tol + rel_tol·|fd|` (e.g. 3e-3 and 2e-2). Checks at most `max_params` parameters.
pub fn check_diff_net(
    net: &mut dyn DiffNet,
    seed: u64,
    eps: f32,
    abs_tol: f64,
    rel_tol: f64,
    max_params: usize,
) -> Result<()> {
    let kind = format!("network `{}`", net.kind());
    let fail = |p: String| MarlError::Conformance {
        env: kind.clone(),
        problem: p,
    };
    let (din, dout) = (net.in_dim(), net.out_dim());
    let b = 3;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f32> = (0..b * din).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let w: Vec<f32> = (0..b * dout).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut y = vec![0.0; b * dout];
    let mut y2 = vec![0.0; b * dout];
    net.forward(&x, b, &mut y)?;
    net.forward_train(&x, b, &mut y2)?;
    if y.iter().zip(&y2).any(|(a, c)| (a - c).abs() > 1e-5) {
        return Err(fail("forward and forward_train differ".into()));
    }
    let mut y1 = vec![0.0; dout];
    net.forward(&x[din..2 * din], 1, &mut y1)?;
    if y1
        .iter()
        .zip(&y[dout..2 * dout])
        .any(|(a, c)| (a - c).abs() > 1e-5)
    {
        return Err(fail(
            "row 1 of a batch differs from the same row alone".into(),
        ));
    }
    if net.forward(&x, b + 1, &mut y).is_ok() {
        return Err(fail("a wrong batch size was accepted".into()));
    }
    let weighted = |net: &mut dyn DiffNet, x: &[f32]| -> Result<f64> {
        let mut y = vec![0.0; b * dout];
        net.forward(x, b, &mut y)?;
        Ok(y.iter().zip(&w).map(|(a, c)| *a as f64 * *c as f64).sum())
    };
    net.zero_grad();
    net.forward_train(&x, b, &mut y)?;
    let mut gx = vec![0.0; b * din];
    net.backward(&w, Some(&mut gx))?;
    let g = net.grads().to_vec();
    let close = |fd: f64, an: f32| (fd - an as f64).abs() <= abs_tol + rel_tol * fd.abs();
    for i in 0..x.len() {
        let mut xp = x.clone();
        xp[i] += eps;
        let lp = weighted(net, &xp)?;
        xp[i] -= 2.0 * eps;
        let lm = weighted(net, &xp)?;
        let fd = (lp - lm) / (2.0 * eps as f64);
        if !close(fd, gx[i]) {
            return Err(fail(format!(
                "input gradient {i}: analytic {} vs finite difference {fd}",
                gx[i]
            )));
        }
    }
    let n = net.params().len();
    let stride = (n / max_params.max(1)).max(1);
    for p in (0..n).step_by(stride) {
        let orig = net.params()[p];
        net.params_mut()[p] = orig + eps;
        let lp = weighted(net, &x)?;
        net.params_mut()[p] = orig - eps;
        let lm = weighted(net, &x)?;
        net.params_mut()[p] = orig;
        let fd = (lp - lm) / (2.0 * eps as f64);
        if !close(fd, g[p]) {
            return Err(fail(format!(
                "parameter gradient {p}: analytic {} vs finite difference {fd}",
                g[p]
            )));
        }
    }
    // JVP along a random direction, if supported.
    let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut jv = vec![0.0; b * dout];
    match net.jvp(&x, b, &v, &mut jv) {
        Err(MarlError::Unsupported { .. }) => {}
        Err(e) => return Err(e),
        Ok(()) => {
            let base = net.params().to_vec();
            let (mut yp, mut ym) = (vec![0.0; b * dout], vec![0.0; b * dout]);
            let h = eps * 0.1;
            for (t, (p, d)) in net.params_mut().iter_mut().zip(base.iter().zip(&v)) {
                *t = p + h * d;
            }
            net.forward(&x, b, &mut yp)?;
            for (t, (p, d)) in net.params_mut().iter_mut().zip(base.iter().zip(&v)) {
                *t = p - h * d;
            }
            net.forward(&x, b, &mut ym)?;
            net.params_mut().copy_from_slice(&base);
            for k in 0..jv.len() {
                let fd = ((yp[k] - ym[k]) / (2.0 * h)) as f64;
                if !close(fd, jv[k]) {
                    return Err(fail(format!(
                        "jvp {k}: analytic {} vs finite difference {fd}",
                        jv[k]
                    )));
                }
            }
        }
    }
    net.zero_grad();
    if net.grads().iter().any(|g| *g != 0.0) {
        return Err(fail("zero_grad left non-zero gradients".into()));
    }
    let c = net.clone_box();
    if c.params() != net.params() || c.in_dim() != din || c.out_dim() != dout {
        return Err(fail("clone_box does not copy the network".into()));
    }
    Ok(())
}
