//! A diagonal Gaussian policy `π(a|s) = N(μ(s), diag(exp(2ℓ)))` with a state-independent
//! log-std vector ℓ (mjrl `gaussian_mlp.MLP`, CleanRL PPO's `actor_mean` + `actor_logstd`),
//! log-probabilities with their gradients, entropy, and the exact Fisher-vector product NPG needs.
//!
//! Flat parameter layout (what NPG's conjugate gradient works on): the mean network's parameters
//! followed by ℓ.

use rand::Rng;
use rand_distr::StandardNormal;

use crate::error::{check_len, Result};
use crate::nn::DiffNet;

const LOG_2PI: f32 = 1.837_877_1;

/// The Gaussian policy. `min_log_std`/`max_log_std` clamp ℓ after every update (mjrl: −3 / 1).
pub struct GaussianPolicy {
    /// μ(s).
    pub mean: Box<dyn DiffNet>,
    /// ℓ = log σ, one per action dimension.
    pub log_std: Vec<f32>,
    /// Gradient accumulated for ℓ.
    pub log_std_grad: Vec<f32>,
    /// Lower clamp of ℓ (None = unclamped).
    pub min_log_std: Option<f32>,
    /// Upper clamp of ℓ.
    pub max_log_std: Option<f32>,
    mu: Vec<f32>,
}

impl GaussianPolicy {
    /// Wraps a mean network; ℓ starts at `init_log_std`.
    pub fn new(
        mean: Box<dyn DiffNet>,
        init_log_std: f32,
        min: Option<f32>,
        max: Option<f32>,
    ) -> Self {
        let a = mean.out_dim();
        let mut p = Self {
            mean,
            log_std: vec![init_log_std; a],
            log_std_grad: vec![0.0; a],
            min_log_std: min,
            max_log_std: max,
            mu: Vec::new(),
        };
        p.clamp_log_std();
        p
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.mean.in_dim()
    }
    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.mean.out_dim()
    }
    /// Length of the flat parameter vector (mean params + ℓ).
    pub fn num_params(&self) -> usize {
        self.mean.params().len() + self.log_std.len()
    }
    /// Applies the ℓ clamps.
    pub fn clamp_log_std(&mut self) {
        for l in &mut self.log_std {
            if let Some(m) = self.min_log_std {
                *l = l.max(m);
            }
            if let Some(m) = self.max_log_std {
                *l = l.min(m);
            }
        }
    }
    /// Copies the flat parameters out.
    pub fn flat_params(&self, out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(self.mean.params());
        out.extend_from_slice(&self.log_std);
    }
    /// Sets the flat parameters (then clamps ℓ).
    pub fn set_flat_params(&mut self, p: &[f32]) -> Result<()> {
        check_len("policy params", self.num_params(), p.len())?;
        let n = self.mean.params().len();
        self.mean.params_mut().copy_from_slice(&p[..n]);
        self.log_std.copy_from_slice(&p[n..]);
        self.clamp_log_std();
        Ok(())
    }
    /// Copies the flat gradient out.
    pub fn flat_grads(&self, out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(self.mean.grads());
        out.extend_from_slice(&self.log_std_grad);
    }
    /// Zeroes all gradients.
    pub fn zero_grad(&mut self) {
        self.mean.zero_grad();
        self.log_std_grad.fill(0.0);
    }
    /// One action for one observation: the mean (`explore = false`) or a sample.
    pub fn act<R: Rng>(
        &mut self,
        obs: &[f32],
        explore: bool,
        rng: &mut R,
        action: &mut [f32],
    ) -> Result<()> {
        self.mean.forward(obs, 1, action)?;
        if explore {
            for (a, l) in action.iter_mut().zip(&self.log_std) {
                let z: f32 = rng.sample(StandardNormal);
                *a += l.exp() * z;
            }
        }
        Ok(())
    }
    /// log π(a|s) of one action given its mean.
    pub fn log_prob_given_mean(&self, mean: &[f32], action: &[f32]) -> f32 {
        let mut lp = 0.0;
        for k in 0..mean.len() {
            let z = (action[k] - mean[k]) / self.log_std[k].exp();
            lp += -0.5 * z * z - self.log_std[k] - 0.5 * LOG_2PI;
        }
        lp
    }
    /// Entropy (per sample; state-independent).
    pub fn entropy(&self) -> f32 {
        self.log_std.iter().map(|l| l + 0.5 + 0.5 * LOG_2PI).sum()
    }
    /// Training forward: writes log π(a_b|s_b) for the batch and keeps the means for
    /// [`GaussianPolicy::backward_log_prob`].
    pub fn forward_log_prob(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        batch: usize,
        logp: &mut [f32],
    ) -> Result<()> {
        let a = self.act_dim();
        check_len("policy actions", batch * a, actions.len())?;
        check_len("policy logp", batch, logp.len())?;
        self.mu.resize(batch * a, 0.0);
        let mut mu = std::mem::take(&mut self.mu);
        self.mean.forward_train(obs, batch, &mut mu)?;
        for b in 0..batch {
            logp[b] =
                self.log_prob_given_mean(&mu[b * a..(b + 1) * a], &actions[b * a..(b + 1) * a]);
        }
        self.mu = mu;
        Ok(())
    }
    /// Backpropagates `dL/dlogp_b` (and `dL/dℓ` extra, e.g. from an entropy term) into the
    /// gradients: `∂logp/∂μ = (a−μ)/σ²`, `∂logp/∂ℓ = ((a−μ)/σ)² − 1`.
    pub fn backward_log_prob(
        &mut self,
        actions: &[f32],
        dlogp: &[f32],
        extra_dlog_std: &[f32],
    ) -> Result<()> {
        let a = self.act_dim();
        let batch = dlogp.len();
        check_len("policy actions", batch * a, actions.len())?;
        check_len("policy cached means", batch * a, self.mu.len())?;
        let mut g = vec![0.0f32; batch * a];
        for b in 0..batch {
            for k in 0..a {
                let inv_var = (-2.0 * self.log_std[k]).exp();
                let d = actions[b * a + k] - self.mu[b * a + k];
                g[b * a + k] = dlogp[b] * d * inv_var;
                self.log_std_grad[k] += dlogp[b] * (d * d * inv_var - 1.0);
            }
        }
        for (g, e) in self.log_std_grad.iter_mut().zip(extra_dlog_std) {
            *g += e;
        }
        self.mean.backward(&g, None)
    }

    /// Exact Fisher-vector product of the mean-KL metric on the observations `obs` (`batch` rows):
    /// `F v = [ (1/N) Σ_n J_nᵀ Σ⁻¹ J_n v_θ ; 2 v_ℓ ] + damping · v`, where J_n is the Jacobian of
    /// μ(s_n) with respect to the mean network's parameters. This is the Hessian of mjrl's
    /// `mean_kl` at the current parameters, computed with one Jacobian-vector product and one
    /// vector-Jacobian product instead of double backpropagation. Leaves gradients zeroed.
    pub fn fisher_vector_product(
        &mut self,
        obs: &[f32],
        batch: usize,
        v: &[f32],
        damping: f32,
        out: &mut [f32],
    ) -> Result<()> {
        let n = self.mean.params().len();
        let a = self.act_dim();
        check_len("fvp vector", self.num_params(), v.len())?;
        check_len("fvp output", self.num_params(), out.len())?;
        let mut jv = vec![0.0f32; batch * a];
        self.mean.jvp(obs, batch, &v[..n], &mut jv)?;
        for b in 0..batch {
            for k in 0..a {
                jv[b * a + k] *= (-2.0 * self.log_std[k]).exp() / batch as f32;
            }
        }
        let mut mu = vec![0.0f32; batch * a];
        self.mean.zero_grad();
        self.mean.forward_train(obs, batch, &mut mu)?;
        self.mean.backward(&jv, None)?;
        out[..n].copy_from_slice(self.mean.grads());
        for k in 0..a {
            out[n + k] = 2.0 * v[n + k];
        }
        for (o, x) in out.iter_mut().zip(v) {
            *o += damping * x;
        }
        self.mean.zero_grad();
        Ok(())
    }
}

impl Clone for GaussianPolicy {
    fn clone(&self) -> Self {
        Self {
            mean: self.mean.clone_box(),
            log_std: self.log_std.clone(),
            log_std_grad: self.log_std_grad.clone(),
            min_log_std: self.min_log_std,
            max_log_std: self.max_log_std,
            mu: Vec::new(),
        }
    }
}

/// Running mean and variance over a stream of vectors (Gymnasium `RunningMeanStd`, parallel
/// update of Chan et al.; count starts at ε = 1e-4).
#[derive(Clone, Debug)]
pub struct RunningMeanStd {
    /// Mean per dimension.
    pub mean: Vec<f64>,
    /// Variance per dimension.
    pub var: Vec<f64>,
    /// Effective count.
    pub count: f64,
}

impl RunningMeanStd {
    /// Stats for vectors of width `dim`.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }
    /// Adds one sample.
    pub fn update(&mut self, x: &[f32]) {
        let batch_count = 1.0;
        let tot = self.count + batch_count;
        for i in 0..self.mean.len() {
            let delta = x[i] as f64 - self.mean[i];
            let new_mean = self.mean[i] + delta * batch_count / tot;
            let m_a = self.var[i] * self.count;
            let m2 = m_a + delta * delta * self.count * batch_count / tot;
            self.mean[i] = new_mean;
            self.var[i] = m2 / tot;
        }
        self.count = tot;
    }
    /// Writes `clip((x − mean)/√(var + 1e-8), ±clip)`.
    pub fn normalize(&self, x: &[f32], clip: f32, out: &mut [f32]) {
        for i in 0..x.len() {
            let v = (x[i] as f64 - self.mean[i]) / (self.var[i] + 1e-8).sqrt();
            out[i] = (v as f32).clamp(-clip, clip);
        }
    }
}
