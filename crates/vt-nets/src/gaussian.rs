//! Diagonal Gaussian policy with a state-independent log standard deviation.

use crate::error::{config_err, shape_err, Result};
use crate::float::Float;
use crate::kernels::Activation;
use crate::mlp::{
    mlp_backward, mlp_forward_train, mlp_taped, MlpArch, MlpCache, MlpConfig, Pool, WeightInit,
};
use crate::network::{check_backward, check_len, Network};
use crate::params::{Init, Params, ParamsBuilder};
use crate::tape::{Recorder, Taped, TapedBatch};
use dfdx::prelude::HasShape;
use dfdx::tensor::{Cpu, Tensor};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Configuration of a [`GaussianPolicy`]. Defaults follow mjrl's `MLP` policy (the NPG/DAPG
/// code the paper's SAPG baseline derives from).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaussianPolicyConfig {
    /// Observation width (default: 38, the approach phase: 30 joints + 3 + 5 distances).
    pub obs_dim: usize,
    /// Action width (default: 30, the approach phase's joints).
    pub act_dim: usize,
    /// Hidden widths of the mean network (default: `[64, 64]`, mjrl `hidden_sizes=(64,64)`).
    pub hidden: Vec<usize>,
    /// Hidden activation (default: `tanh`, mjrl's MLP policy).
    pub activation: Activation,
    /// Output activation of the mean (default: `identity`, mjrl/CleanRL; the env clips).
    pub mean_activation: Activation,
    /// Initial log σ for every action (default: 0.0, mjrl `init_log_std = 0`, CleanRL zeros).
    pub init_log_std: f64,
    /// Lower clamp of log σ (default: −3.0, mjrl `min_log_std = -3`).
    pub log_std_min: f64,
    /// Upper clamp of log σ (default: 1.0: σ ≤ e, as actions live in [−1, 1]).
    pub log_std_max: f64,
    /// Final mean-layer init bound U(±b) (default: 0.01, as mjrl scales its last layer by 1e-2:
    /// initial means ≈ 0).
    pub output_init_bound: f64,
    /// Weight initialisation of the mean network (default: `torch`, mjrl; with `orthogonal`,
    /// CleanRL's PPO, `output_init_bound` is not used).
    pub init: WeightInit,
}

impl Default for GaussianPolicyConfig {
    fn default() -> Self {
        GaussianPolicyConfig {
            obs_dim: 38,
            act_dim: 30,
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            mean_activation: Activation::Identity,
            init_log_std: 0.0,
            log_std_min: -3.0,
            log_std_max: 1.0,
            output_init_bound: 0.01,
            init: WeightInit::Torch,
        }
    }
}

impl GaussianPolicyConfig {
    /// Validates and builds (seeded).
    pub fn build<E: Float>(&self, seed: u64) -> Result<GaussianPolicy<E>> {
        if !(self.log_std_min.is_finite()
            && self.log_std_max.is_finite()
            && self.log_std_min <= self.log_std_max)
        {
            return Err(config_err(
                "log_std_min",
                format!(
                    "[{}, {}] is not a finite range",
                    self.log_std_min, self.log_std_max
                ),
            ));
        }
        if !(self.log_std_min..=self.log_std_max).contains(&self.init_log_std) {
            return Err(config_err(
                "init_log_std",
                format!(
                    "{} is outside [{}, {}]",
                    self.init_log_std, self.log_std_min, self.log_std_max
                ),
            ));
        }
        let mcfg = MlpConfig {
            in_dim: self.obs_dim,
            out_dim: self.act_dim,
            hidden: self.hidden.clone(),
            activation: self.activation,
            output_activation: self.mean_activation,
            output_init_bound: Some(self.output_init_bound),
            init: self.init,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pb = ParamsBuilder::<E, _>::new(&mut rng);
        let arch = MlpArch::add_to(&mcfg, "mean.", &mut pb)?;
        let ls = pb.add("log_std", &[self.act_dim], Init::Const(self.init_log_std));
        Ok(GaussianPolicy {
            arch: Arc::new(arch),
            params: pb.finish(),
            ls_off: ls,
            min: E::of(self.log_std_min),
            max: E::of(self.log_std_max),
            pool: Pool::default(),
            train: MlpCache::default(),
            dmean: Vec::new(),
        })
    }
}

/// π(a|s) = N(μ(s), diag σ²) with μ an MLP and log σ a learned vector independent of s, clamped
/// to `[log_std_min, log_std_max]` when used (the gradient is zero outside the range).
///
/// θ = [mean-MLP parameters | log σ] (tensor names `mean.layers.*`, `log_std`).
/// PyTorch equivalent: mjrl's `MLP` policy / CleanRL's `Agent.actor_mean` + `actor_logstd`,
/// with `torch.distributions.Normal(mu, log_std.clamp(lo, hi).exp())`.
///
/// As a [`Network`] its output is the mean (the deterministic evaluation action).
#[derive(Debug)]
pub struct GaussianPolicy<E: Float = f32> {
    arch: Arc<MlpArch>,
    params: Params<E>,
    ls_off: usize,
    min: E,
    max: E,
    pool: Pool<MlpCache<E>>,
    /// Activations of the last `forward_train` / `log_prob_train`.
    train: MlpCache<E>,
    /// Scratch: dL/dμ of the last `log_prob_backward`.
    dmean: Vec<E>,
}

impl<E: Float> Clone for GaussianPolicy<E> {
    fn clone(&self) -> Self {
        GaussianPolicy {
            arch: self.arch.clone(),
            params: self.params.clone(),
            ls_off: self.ls_off,
            min: self.min,
            max: self.max,
            pool: Pool::default(),
            train: MlpCache::default(),
            dmean: Vec::new(),
        }
    }
}

const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

impl<E: Float> GaussianPolicy<E> {
    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.arch.out_dim()
    }
    /// Offset of log σ in θ (the last `act_dim` entries).
    pub fn log_std_offset(&self) -> usize {
        self.ls_off
    }
    /// The clamped log σ, and per entry whether it is inside the clamp range (gradient flows).
    fn log_std_ind(p: &[E], off: usize, a: usize, min: E, max: E) -> (Vec<E>, Vec<bool>) {
        let raw = &p[off..off + a];
        (
            raw.iter().map(|v| v.max(min).min(max)).collect(),
            raw.iter().map(|v| *v >= min && *v <= max).collect(),
        )
    }
    /// The clamped log σ (length `act_dim`).
    pub fn log_std(&self) -> Vec<E> {
        Self::log_std_ind(
            self.params.as_slice(),
            self.ls_off,
            self.act_dim(),
            self.min,
            self.max,
        )
        .0
    }

    /// Writes the clamped log σ into `out` (`act_dim` entries; no allocation).
    pub fn log_std_into(&self, out: &mut [E]) -> Result<()> {
        check_len(
            "GaussianPolicy::log_std_into out",
            out.len(),
            1,
            self.act_dim(),
        )?;
        let raw = &self.params.as_slice()[self.ls_off..self.ls_off + self.act_dim()];
        for (o, v) in out.iter_mut().zip(raw) {
            *o = v.max(self.min).min(self.max);
        }
        Ok(())
    }

    /// Projects the stored log σ into `[log_std_min, log_std_max]` (mjrl clamps after every
    /// update, so an entry that reached a bound keeps a gradient and can come back; without
    /// the projection an entry beyond a bound would get zero gradient for ever).
    pub fn clamp_log_std(&mut self) {
        let (off, a, lo, hi) = (self.ls_off, self.act_dim(), self.min, self.max);
        let raw = &self.params.as_slice()[off..off + a];
        if raw.iter().all(|v| *v >= lo && *v <= hi) {
            return; // no copy-on-write of θ when nothing changes
        }
        for v in &mut self.params.as_mut_slice()[off..off + a] {
            *v = v.max(lo).min(hi);
        }
    }

    /// log π(a|s) per row given the means (`mean`, `actions`: `batch × act_dim`), using the
    /// clamped log σ: what a rollout records next to the action it sampled from `mean`.
    pub fn log_prob_of_mean(
        &self,
        mean: &[E],
        actions: &[E],
        batch: usize,
        out: &mut [E],
    ) -> Result<()> {
        let a = self.act_dim();
        check_len(
            "GaussianPolicy::log_prob_of_mean mean",
            mean.len(),
            batch,
            a,
        )?;
        check_len(
            "GaussianPolicy::log_prob_of_mean actions",
            actions.len(),
            batch,
            a,
        )?;
        check_len("GaussianPolicy::log_prob_of_mean out", out.len(), batch, 1)?;
        log_prob_rows(mean, actions, &self.log_std(), batch, out);
        Ok(())
    }

    /// Training forward of log π(a|s) (the policy-gradient path of PPO and NPG): writes
    /// `logp (B)` and keeps the means for [`GaussianPolicy::log_prob_backward`].
    pub fn log_prob_train(
        &mut self,
        obs: &[E],
        actions: &[E],
        batch: usize,
        logp: &mut [E],
    ) -> Result<()> {
        let a = self.act_dim();
        check_len(
            "GaussianPolicy::log_prob_train obs",
            obs.len(),
            batch,
            self.arch.in_dim(),
        )?;
        check_len(
            "GaussianPolicy::log_prob_train actions",
            actions.len(),
            batch,
            a,
        )?;
        check_len("GaussianPolicy::log_prob_train logp", logp.len(), batch, 1)?;
        self.arch
            .forward(self.params.as_slice(), obs, batch, &mut self.train);
        let ls = self.log_std();
        log_prob_rows(
            self.train.acts.last().expect("mean"),
            actions,
            &ls,
            batch,
            logp,
        );
        Ok(())
    }

    /// Backward of [`GaussianPolicy::log_prob_train`]: `grad += ∂(Σ_b dlogp_b · log π(a_b|s_b))/∂θ`
    /// (mean network and the unclamped log σ entries), with ∂log π/∂μ = (a − μ)/σ² and
    /// ∂log π/∂log σ = ((a − μ)/σ)² − 1. `actions` are the ones given to the forward pass.
    pub fn log_prob_backward(&mut self, actions: &[E], dlogp: &[E], grad: &mut [E]) -> Result<()> {
        let a = self.act_dim();
        let b = self.train.rows;
        check_backward("gaussian_policy", self.train.acts.len(), b, 1, dlogp.len())?;
        check_len(
            "GaussianPolicy::log_prob_backward actions",
            actions.len(),
            b,
            a,
        )?;
        check_len(
            "GaussianPolicy::log_prob_backward grad",
            grad.len(),
            1,
            self.num_params(),
        )?;
        let (ls, ind) =
            Self::log_std_ind(self.params.as_slice(), self.ls_off, a, self.min, self.max);
        let inv_var: Vec<E> = ls.iter().map(|l| (-(*l + *l)).exp()).collect();
        let mut dmean = std::mem::take(&mut self.dmean);
        dmean.resize(b * a, E::zero());
        {
            let mean = self.train.acts.last().expect("mean");
            for r in 0..b {
                for j in 0..a {
                    let z = actions[r * a + j] - mean[r * a + j];
                    dmean[r * a + j] = dlogp[r] * z * inv_var[j];
                    if ind[j] {
                        grad[self.ls_off + j] += dlogp[r] * (z * z * inv_var[j] - E::one());
                    }
                }
            }
        }
        self.arch.backward(
            self.params.as_slice(),
            &mut self.train,
            &dmean,
            Some(grad),
            None,
        );
        self.dmean = dmean;
        Ok(())
    }

    /// Adds `d · ∂H/∂θ` to `grad`, H the entropy (∂H/∂log σ_j = 1 for unclamped entries): the
    /// gradient of an entropy term `d · H` in a loss.
    pub fn entropy_grad(&self, d: E, grad: &mut [E]) -> Result<()> {
        check_len(
            "GaussianPolicy::entropy_grad grad",
            grad.len(),
            1,
            self.num_params(),
        )?;
        let (_, ind) = Self::log_std_ind(
            self.params.as_slice(),
            self.ls_off,
            self.act_dim(),
            self.min,
            self.max,
        );
        for (j, i) in ind.iter().enumerate() {
            if *i {
                grad[self.ls_off + j] += d;
            }
        }
        Ok(())
    }

    /// Samples `action = μ(obs) + σ ⊙ ε`, ε ~ N(0, I) from `rng` (`obs.len() == obs_dim`,
    /// `action.len() == act_dim`).
    pub fn sample(&self, obs: &[E], rng: &mut dyn RngCore, action: &mut [E]) -> Result<()> {
        self.forward_into(obs, 1, action)?;
        for (a, ls) in action.iter_mut().zip(self.log_std()) {
            let eps: f64 = StandardNormal.sample(rng);
            *a += ls.exp() * E::of(eps);
        }
        Ok(())
    }

    /// log π(a|s) per row, tape-free: `obs (B × obs_dim)`, `actions (B × act_dim)`, `out (B)`.
    pub fn log_prob_into(
        &self,
        obs: &[E],
        actions: &[E],
        batch: usize,
        out: &mut [E],
    ) -> Result<()> {
        let a = self.act_dim();
        check_len("GaussianPolicy::log_prob actions", actions.len(), batch, a)?;
        check_len("GaussianPolicy::log_prob out", out.len(), batch, 1)?;
        let mut mean = vec![E::zero(); batch * a];
        self.forward_into(obs, batch, &mut mean)?;
        let ls = self.log_std();
        log_prob_rows(&mean, actions, &ls, batch, out);
        Ok(())
    }

    /// log π(a|s) per row on the tape, `(B,)`: gradients reach the mean network, log σ and
    /// (through `obs`) whatever produced the observations. `actions` are constants
    /// (row-major `B × act_dim`).
    pub fn log_prob_taped(
        &self,
        obs: TapedBatch<E>,
        actions: &[E],
    ) -> Result<Tensor<(usize,), E, Cpu, Taped<E>>> {
        let (b, i) = *obs.shape();
        let a = self.act_dim();
        if i != self.arch.in_dim() {
            return Err(shape_err(
                "GaussianPolicy::log_prob_taped obs",
                &[b, self.arch.in_dim()],
                &[b, i],
            ));
        }
        check_len(
            "GaussianPolicy::log_prob_taped actions",
            actions.len(),
            b,
            a,
        )?;
        let (datas, rec) = Recorder::start(vec![obs]);
        let p = self.params.shared();
        let mut cache = MlpCache::default();
        self.arch.forward(&p, &datas[0], b, &mut cache);
        let (ls, ind) = Self::log_std_ind(&p, self.ls_off, a, self.min, self.max);
        let mut out = vec![E::zero(); b];
        log_prob_rows(cache.acts.last().expect("mean"), actions, &ls, b, &mut out);
        let acts = actions.to_vec();
        let arch = self.arch.clone();
        let off = self.ls_off;
        rec.finish(out, (b,), Some(self.params.key()), move |dy, dxs, dp| {
            let mean = cache.acts.last().expect("mean");
            let mut dmean = vec![E::zero(); b * a];
            for r in 0..b {
                for j in 0..a {
                    let inv_var = (-(ls[j] + ls[j])).exp();
                    let z = acts[r * a + j] - mean[r * a + j];
                    dmean[r * a + j] = dy[r] * z * inv_var;
                    if ind[j] {
                        dp[off + j] += dy[r] * (z * z * inv_var - E::one());
                    }
                }
            }
            let mut cache = cache;
            arch.backward(&p, &mut cache, &dmean, Some(dp), Some(&mut dxs[0]));
        })
    }

    /// Entropy of π(·|s) (the same for every s): Σ_j (log σ_j + ½ ln 2πe).
    pub fn entropy(&self) -> E {
        self.log_std()
            .iter()
            .fold(E::zero(), |s, l| s + *l + E::of(HALF_LN_2PI + 0.5))
    }

    /// [`GaussianPolicy::entropy`] on a fresh tape (for an entropy bonus; gradient to log σ).
    pub fn entropy_taped(&self) -> Result<Tensor<(), E, Cpu, Taped<E>>> {
        let (_, rec) = Recorder::<E>::start(vec![]);
        let (_, ind) = Self::log_std_ind(
            self.params.as_slice(),
            self.ls_off,
            self.act_dim(),
            self.min,
            self.max,
        );
        let off = self.ls_off;
        rec.finish(
            vec![self.entropy()],
            (),
            Some(self.params.key()),
            move |dy, _, dp| {
                for (j, i) in ind.iter().enumerate() {
                    if *i {
                        dp[off + j] += dy[0];
                    }
                }
            },
        )
    }

    /// Mean over the batch of KL(old ‖ self) between the two policies' action distributions.
    pub fn mean_kl(&self, old: &GaussianPolicy<E>, obs: &[E], batch: usize) -> Result<E> {
        self.params.check_same_layout(&old.params)?;
        let a = self.act_dim();
        let mut mn = vec![E::zero(); batch * a];
        let mut mo = vec![E::zero(); batch * a];
        self.forward_into(obs, batch, &mut mn)?;
        old.forward_into(obs, batch, &mut mo)?;
        let (ln, lo) = (self.log_std(), old.log_std());
        let mut kl = E::zero();
        for r in 0..batch {
            for j in 0..a {
                let vo = (lo[j] + lo[j]).exp();
                let vn = (ln[j] + ln[j]).exp();
                let dm = mo[r * a + j] - mn[r * a + j];
                kl += ln[j] - lo[j] + (vo + dm * dm) / (vn + vn) - E::of(0.5);
            }
        }
        Ok(kl / E::of(batch.max(1) as f64))
    }

    /// Exact Fisher-vector product of the policy at the observations `obs (B × obs_dim)`:
    /// `out = F v` with F = (1/B) Σ_s J_sᵀ Σ⁻¹ J_s on the mean parameters (J_s the Jacobian of
    /// μ(s) in θ, by forward-mode [`Network::jvp`] then a backward pass) and `2·I` on the
    /// log σ block (0 where log σ is clamped). This is the Fisher of a Gaussian with
    /// state-independent σ, what NPG/TRPO obtain from the Hessian of the KL (mjrl's
    /// `FVP`), without double backprop. `v.len() == out.len() == num_params`.
    pub fn fisher_vector_product(
        &self,
        obs: &[E],
        batch: usize,
        v: &[E],
        out: &mut [E],
    ) -> Result<()> {
        let n = self.num_params();
        let a = self.act_dim();
        check_len(
            "GaussianPolicy::fvp obs",
            obs.len(),
            batch,
            self.arch.in_dim(),
        )?;
        check_len("GaussianPolicy::fvp v", v.len(), 1, n)?;
        check_len("GaussianPolicy::fvp out", out.len(), 1, n)?;
        let p = self.params.as_slice();
        let mut mean = vec![E::zero(); batch * a];
        let mut t = vec![E::zero(); batch * a];
        self.arch.jvp(p, v, obs, batch, &mut mean, &mut t);
        let (ls, ind) = Self::log_std_ind(p, self.ls_off, a, self.min, self.max);
        let inv_b = E::one() / E::of(batch.max(1) as f64);
        for r in 0..batch {
            for j in 0..a {
                t[r * a + j] *= (-(ls[j] + ls[j])).exp() * inv_b;
            }
        }
        let mut cache = MlpCache::default();
        self.arch.forward(p, obs, batch, &mut cache);
        out.fill(E::zero());
        self.arch.backward(p, &mut cache, &t, Some(out), None);
        for j in 0..a {
            out[self.ls_off + j] = if ind[j] {
                E::of(2.0) * v[self.ls_off + j]
            } else {
                E::zero()
            };
        }
        Ok(())
    }
}

fn log_prob_rows<E: Float>(mean: &[E], actions: &[E], ls: &[E], batch: usize, out: &mut [E]) {
    let a = ls.len();
    let c: E = ls.iter().fold(E::zero(), |s, l| s + *l) + E::of(HALF_LN_2PI * a as f64);
    for r in 0..batch {
        let mut q = E::zero();
        for j in 0..a {
            let z = (actions[r * a + j] - mean[r * a + j]) * (-ls[j]).exp();
            q += z * z;
        }
        out[r] = -E::of(0.5) * q - c;
    }
}

impl<E: Float> Network<E> for GaussianPolicy<E> {
    fn kind(&self) -> &'static str {
        "gaussian_policy"
    }
    /// The mean's MLP (the state-independent log σ costs nothing per sample).
    fn flops_per_sample(&self) -> Option<crate::Flops> {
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
    /// The mean μ(s) on the tape.
    fn forward_taped(&self, x: TapedBatch<E>) -> Result<TapedBatch<E>> {
        mlp_taped(
            &self.arch,
            &self.params,
            x,
            "GaussianPolicy::forward_taped input",
        )
    }
    fn forward_into(&self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        check_len(
            "GaussianPolicy::forward input",
            x.len(),
            batch,
            self.in_dim(),
        )?;
        check_len(
            "GaussianPolicy::forward output",
            out.len(),
            batch,
            self.out_dim(),
        )?;
        let mut c = self.pool.take();
        self.arch.forward(self.params.as_slice(), x, batch, &mut c);
        out.copy_from_slice(c.acts.last().expect("mean"));
        self.pool.give(c);
        Ok(())
    }
    fn box_clone(&self) -> Box<dyn Network<E>> {
        Box::new(self.clone())
    }
    /// The mean μ(s), kept for [`Network::backward`].
    fn forward_train(&mut self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        mlp_forward_train(&self.arch, &self.params, &mut self.train, x, batch, out)
    }
    fn backward(&mut self, dy: &[E], grad: Option<&mut [E]>, dx: Option<&mut [E]>) -> Result<()> {
        mlp_backward(
            &self.arch,
            &self.params,
            &mut self.train,
            "gaussian_policy",
            dy,
            grad,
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
        check_len("GaussianPolicy::jvp input", x.len(), batch, self.in_dim())?;
        check_len(
            "GaussianPolicy::jvp direction",
            dir.len(),
            1,
            self.num_params(),
        )?;
        check_len(
            "GaussianPolicy::jvp output",
            out.len(),
            batch,
            self.out_dim(),
        )?;
        check_len(
            "GaussianPolicy::jvp tangent",
            tangent.len(),
            batch,
            self.out_dim(),
        )?;
        self.arch
            .jvp(self.params.as_slice(), dir, x, batch, out, tangent);
        Ok(())
    }
}
