//! Adam over a network's flat parameters, with optional global gradient-norm clipping.

use crate::error::{config_err, NetError, Result};
use crate::float::Float;
use crate::params::Params;
use crate::tape::Grads;
use serde::{Deserialize, Serialize};

/// Configuration of [`Adam`]. PyTorch equivalent: `torch.optim.Adam(lr, betas, eps,
/// weight_decay)` preceded by `torch.nn.utils.clip_grad_norm_(params, max_grad_norm)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdamConfig {
    /// Step size (default: 1e-3, Kingma & Ba 2015 / PyTorch).
    pub lr: f64,
    /// First-moment decay β1 (default: 0.9, Kingma & Ba 2015).
    pub beta1: f64,
    /// Second-moment decay β2 (default: 0.999, Kingma & Ba 2015).
    pub beta2: f64,
    /// Denominator epsilon (default: 1e-8, Kingma & Ba 2015 / PyTorch).
    pub eps: f64,
    /// L2 penalty added to the gradient, as PyTorch's `weight_decay` (default: 0.0).
    pub weight_decay: f64,
    /// If set, the gradient is rescaled so its global L2 norm is at most this (default: none;
    /// PPO implementations use 0.5).
    pub max_grad_norm: Option<f64>,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            max_grad_norm: None,
        }
    }
}

impl AdamConfig {
    /// Validates and builds an optimiser for `num_params` parameters.
    pub fn build<E: Float>(&self, num_params: usize) -> Result<Adam<E>> {
        let pos = |f: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(config_err(f, format!("{v} must be > 0")))
            }
        };
        pos("lr", self.lr)?;
        pos("eps", self.eps)?;
        for (f, v) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&v) {
                return Err(config_err(f, format!("{v} is outside [0, 1)")));
            }
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return Err(config_err(
                "weight_decay",
                format!("{} must be >= 0", self.weight_decay),
            ));
        }
        if let Some(m) = self.max_grad_norm {
            pos("max_grad_norm", m)?;
        }
        Ok(Adam {
            cfg: self.clone(),
            m: vec![E::zero(); num_params],
            v: vec![E::zero(); num_params],
            t: 0,
            scratch: Vec::new(),
        })
    }
}

/// Adam state for one network (moments laid out like θ).
#[derive(Clone, Debug)]
pub struct Adam<E: Float = f32> {
    cfg: AdamConfig,
    m: Vec<E>,
    v: Vec<E>,
    t: u64,
    scratch: Vec<E>,
}

impl<E: Float> Adam<E> {
    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }
    /// Changes the learning rate (schedules).
    pub fn set_lr(&mut self, lr: f64) {
        self.cfg.lr = lr;
    }
    /// The config in force.
    pub fn config(&self) -> &AdamConfig {
        &self.cfg
    }
    /// The optimiser state (first moments, second moments, steps), for checkpoints.
    pub fn state(&self) -> (&[E], &[E], u64) {
        (&self.m, &self.v, self.t)
    }
    /// Restores a state from [`Adam::state`] (typed error if the lengths differ; nothing is
    /// changed then).
    pub fn restore(&mut self, m: &[E], v: &[E], t: u64) -> Result<()> {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return Err(NetError::LayoutMismatch {
                reason: format!(
                    "Adam for {} params restored from {} first and {} second moments",
                    self.m.len(),
                    m.len(),
                    v.len()
                ),
            });
        }
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = t;
        Ok(())
    }

    /// One Adam step on `params` with the flat gradient `grad` (laid out like θ). Returns the
    /// gradient's global L2 norm before clipping.
    pub fn step(&mut self, params: &mut Params<E>, grad: &[E]) -> Result<f64> {
        if grad.len() != params.len() || self.m.len() != params.len() {
            return Err(NetError::LayoutMismatch {
                reason: format!(
                    "Adam for {} params got {} params and {} gradients",
                    self.m.len(),
                    params.len(),
                    grad.len()
                ),
            });
        }
        let norm = grad.iter().map(|g| g.f64() * g.f64()).sum::<f64>().sqrt();
        let mut scale = 1.0;
        if let Some(maxn) = self.cfg.max_grad_norm {
            let c = maxn / (norm + 1e-6);
            if c < 1.0 {
                scale = c;
            }
        }
        self.t += 1;
        let c = &self.cfg;
        let bc1 = 1.0 - c.beta1.powi(self.t.min(i32::MAX as u64) as i32);
        let bc2 = 1.0 - c.beta2.powi(self.t.min(i32::MAX as u64) as i32);
        let (b1, b2) = (E::of(c.beta1), E::of(c.beta2));
        let (ob1, ob2) = (E::one() - b1, E::one() - b2);
        let step = E::of(c.lr / bc1);
        let inv_sqrt_bc2 = E::of(1.0 / bc2.sqrt());
        let eps = E::of(c.eps);
        let wd = E::of(c.weight_decay);
        let sc = E::of(scale);
        let theta = params.as_mut_slice();
        for i in 0..theta.len() {
            let g = grad[i] * sc + wd * theta[i];
            self.m[i] = b1 * self.m[i] + ob1 * g;
            self.v[i] = b2 * self.v[i] + ob2 * g * g;
            theta[i] -= step * self.m[i] / (self.v[i].sqrt() * inv_sqrt_bc2 + eps);
        }
        Ok(norm)
    }

    /// [`Adam::step`] with the network's gradient read from a backward pass.
    pub fn step_from(&mut self, params: &mut Params<E>, grads: &mut Grads<E>) -> Result<f64> {
        let mut g = std::mem::take(&mut self.scratch);
        g.clear();
        g.extend_from_slice(params.grads(grads)?);
        let r = self.step(params, &g);
        self.scratch = g;
        r
    }
}

/// Global L2 norm of several gradient vectors (summed in f64).
pub fn grad_norm<E: Float>(grads: &[&[E]]) -> f64 {
    grads
        .iter()
        .flat_map(|g| g.iter())
        .map(|v| v.f64() * v.f64())
        .sum::<f64>()
        .sqrt()
}

/// Scales several gradient vectors jointly so that their global L2 norm is at most `max_norm`
/// (factor `max_norm / (norm + 1e-6)` when that is < 1); returns the norm before clipping.
/// PyTorch equivalent: `torch.nn.utils.clip_grad_norm_(params, max_norm)` over all of them
/// (CleanRL's PPO clips the policy and the value network together). For one network,
/// [`AdamConfig::max_grad_norm`] does the same inside the step.
pub fn clip_grad_norm<E: Float>(grads: &mut [&mut [E]], max_norm: f64) -> f64 {
    let norm = grad_norm(&grads.iter().map(|g| &**g).collect::<Vec<_>>());
    let c = max_norm / (norm + 1e-6);
    if c < 1.0 {
        let c = E::of(c);
        for g in grads.iter_mut() {
            for v in g.iter_mut() {
                *v *= c;
            }
        }
    }
    norm
}
