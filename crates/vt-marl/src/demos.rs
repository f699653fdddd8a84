//! Demonstrations for the on-policy learners: DAPG (Rajeswaran et al. 2018, "Learning Complex
//! Dexterous Manipulation with Deep Reinforcement Learning and Demonstrations"; mjrl's
//! `algos/dapg.py`). Behaviour cloning first ([`behaviour_clone`]), then every policy-gradient
//! step gains the demonstrations' log-likelihood gradient with the weight `λ0 · λ1^k` at
//! iteration k ([`DapgConfig::weight`]): [`Npg`](crate::Npg) adds it to the vanilla gradient
//! before the natural step (as mjrl), [`Ppo`](crate::Ppo) to each minibatch's loss.
//!
//! Why here: MADDPG learns from demonstrations through its replay buffer
//! ([`Transition::demo`](crate::Transition)); an on-policy learner cannot replay them, and DAPG
//! is how the Adroit hand's own benchmark gives them one.

use crate::error::{bad_config, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vt_nets::{AdamConfig, GaussianPolicy, Network};

/// A set of demonstrated `(observation, action)` pairs (row-major, one row per step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Demonstrations {
    obs_dim: usize,
    act_dim: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
}

impl Demonstrations {
    /// An empty set for observations of `obs_dim` and actions of `act_dim`.
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Demonstrations {
            obs_dim,
            act_dim,
            ..Default::default()
        }
    }
    /// Adds one step (the action in the learner's units: the env's box).
    pub fn push(&mut self, obs: &[f32], action: &[f32]) -> Result<()> {
        vt_nets::check_len("Demonstrations::push obs", obs.len(), 1, self.obs_dim)?;
        vt_nets::check_len("Demonstrations::push action", action.len(), 1, self.act_dim)?;
        if let Some(v) = obs.iter().chain(action).find(|v| !v.is_finite()) {
            return Err(bad_config(
                "Demonstrations",
                "push",
                v,
                "observations and actions must be finite",
            ));
        }
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(action);
        Ok(())
    }
    /// Steps held.
    pub fn len(&self) -> usize {
        self.obs.len() / self.obs_dim.max(1)
    }
    /// No steps.
    pub fn is_empty(&self) -> bool {
        self.obs.is_empty()
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// Observations, `(len, obs_dim)`.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }
    /// Actions, `(len, act_dim)`.
    pub fn actions(&self) -> &[f32] {
        &self.actions
    }
    /// Checks the widths against a learner's.
    pub(crate) fn check(&self, obs_dim: usize, act_dim: usize) -> Result<()> {
        if self.obs_dim != obs_dim || self.act_dim != act_dim {
            return Err(bad_config(
                "Demonstrations",
                "obs_dim/act_dim",
                format!("{}/{}", self.obs_dim, self.act_dim),
                "must equal the learner's observation and action widths",
            ));
        }
        Ok(())
    }
}

/// DAPG's settings (defaults: hand_dapg's example configs for the Adroit tasks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DapgConfig {
    /// λ0, the demonstrations' weight relative to the normalised advantages (default: 0.01;
    /// 0 turns the augmented gradient off).
    pub lambda0: f32,
    /// λ1, the weight's decay per iteration (default: 0.95).
    pub lambda1: f32,
    /// Behaviour-cloning epochs before the first iteration (default: 5; 0: none).
    pub bc_epochs: usize,
    /// Behaviour-cloning minibatch (default: 32).
    pub bc_batch: usize,
    /// Behaviour-cloning Adam step size (default: 1e-3).
    pub bc_lr: f32,
    /// After cloning, set log σ to the log of the demonstrated actions' standard deviation per
    /// dimension (mjrl `BC.set_variance_with_data`, which hand_dapg calls; clamped to the
    /// policy's range) (default: true. Why: the baselines' policies start at σ = 1 on actions in
    /// [−1, 1], and on the ball the cloned policy's 50 % of 20 held-aside placements fell to 0
    /// within three NPG iterations at that noise).
    pub bc_set_std: bool,
}

impl Default for DapgConfig {
    fn default() -> Self {
        DapgConfig {
            lambda0: 0.01,
            lambda1: 0.95,
            bc_epochs: 5,
            bc_batch: 32,
            bc_lr: 1e-3,
            bc_set_std: true,
        }
    }
}

impl DapgConfig {
    /// The demonstrations' weight at iteration `k`: `λ0 · λ1^k`.
    pub fn weight(&self, k: u64) -> f32 {
        self.lambda0 * self.lambda1.powf(k as f32)
    }
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.lambda0 >= 0.0 && self.lambda0.is_finite()) {
            return Err(bad_config(
                "DapgConfig",
                "lambda0",
                self.lambda0,
                "must be ≥ 0",
            ));
        }
        if !(self.lambda1 > 0.0 && self.lambda1 <= 1.0) {
            return Err(bad_config(
                "DapgConfig",
                "lambda1",
                self.lambda1,
                "must be in (0, 1]",
            ));
        }
        if self.bc_batch == 0 {
            return Err(bad_config("DapgConfig", "bc_batch", 0, "must be > 0"));
        }
        if !(self.bc_lr > 0.0 && self.bc_lr.is_finite()) {
            return Err(bad_config("DapgConfig", "bc_lr", self.bc_lr, "must be > 0"));
        }
        Ok(())
    }
}

/// Behaviour cloning of the policy's mean onto `demos` (mjrl `BC` with its MSE loss: the mean
/// network only): `cfg.bc_epochs` passes of shuffled minibatches of `cfg.bc_batch` (a last
/// short one included), Adam at `cfg.bc_lr`; then, with `cfg.bc_set_std`, log σ from the
/// demonstrations' spread. Returns the last epoch's mean loss ½‖μ(s) − a‖². Deterministic in
/// `seed`.
pub fn behaviour_clone(
    policy: &mut GaussianPolicy,
    demos: &Demonstrations,
    cfg: &DapgConfig,
    seed: u64,
) -> Result<f32> {
    cfg.validate()?;
    let (od, ad) = (policy.in_dim(), policy.out_dim());
    demos.check(od, ad)?;
    let n = demos.len();
    if n == 0 || cfg.bc_epochs == 0 {
        return Ok(0.0);
    }
    let mut opt = AdamConfig {
        lr: cfg.bc_lr as f64,
        ..AdamConfig::default()
    }
    .build(policy.num_params())?;
    let mut grad = vec![0.0f32; policy.num_params()];
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6263);
    let mut perm: Vec<usize> = (0..n).collect();
    let b = cfg.bc_batch.min(n);
    let (mut x, mut y, mut mu, mut dy) = (
        vec![0.0f32; b * od],
        vec![0.0f32; b * ad],
        vec![0.0f32; b * ad],
        vec![0.0f32; b * ad],
    );
    let mut last = 0.0f64;
    for _ in 0..cfg.bc_epochs {
        for i in (1..n).rev() {
            perm.swap(i, rng.gen_range(0..=i));
        }
        let mut sum = 0.0f64;
        for mb in perm.chunks(b) {
            let m = mb.len();
            for (r, &i) in mb.iter().enumerate() {
                x[r * od..(r + 1) * od].copy_from_slice(&demos.obs[i * od..(i + 1) * od]);
                y[r * ad..(r + 1) * ad].copy_from_slice(&demos.actions[i * ad..(i + 1) * ad]);
            }
            policy.forward_train(&x[..m * od], m, &mut mu[..m * ad])?;
            for k in 0..m * ad {
                let e = mu[k] - y[k];
                sum += 0.5 * (e * e) as f64;
                dy[k] = e / m as f32;
            }
            grad.fill(0.0);
            policy.backward(&dy[..m * ad], Some(&mut grad), None)?;
            opt.step(policy.params_mut(), &grad)?;
        }
        last = sum / n as f64;
    }
    if cfg.bc_set_std {
        let off = policy.log_std_offset();
        let theta = policy.params_mut().as_mut_slice();
        for j in 0..ad {
            let col = demos.actions.iter().skip(j).step_by(ad).map(|v| *v as f64);
            let mean = col.clone().sum::<f64>() / n as f64;
            let var = col.map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
            theta[off + j] = ((var.sqrt() + 1e-12).ln()) as f32;
        }
        policy.clamp_log_std();
    }
    Ok(last as f32)
}

/// Adds `weight / n_on · Σ_d ∇θ log π(a_d | s_d)` over all demonstrations to `grad` (mjrl's
/// DAPG gradient: the demonstrations' terms at a constant advantage, averaged over the
/// on-policy sample count `n_on`, so the weight reads against normalised advantages).
pub(crate) fn add_demo_gradient(
    policy: &mut GaussianPolicy,
    demos: &Demonstrations,
    weight: f32,
    n_on: usize,
    grad: &mut [f32],
) -> Result<()> {
    let n = demos.len();
    if n == 0 || weight == 0.0 {
        return Ok(());
    }
    let mut d = vec![0.0f32; n];
    policy.log_prob_train(&demos.obs, &demos.actions, n, &mut d)?;
    // The log-probabilities are not needed: the buffer becomes the backward's constant weights.
    d.fill(weight / n_on.max(1) as f32);
    policy.log_prob_backward(&demos.actions, &d, grad)?;
    Ok(())
}

/// Adds the gradient of `weight · mean(−log π(a|s))` over `m` demonstrations drawn with `rng` to
/// `grad` (PPO's DAPG term, per minibatch). `x`, `a`, `logp` are scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_demo_minibatch_gradient(
    policy: &mut GaussianPolicy,
    demos: &Demonstrations,
    weight: f32,
    m: usize,
    rng: &mut ChaCha8Rng,
    x: &mut Vec<f32>,
    a: &mut Vec<f32>,
    logp: &mut Vec<f32>,
    grad: &mut [f32],
) -> Result<()> {
    let n = demos.len();
    if n == 0 || weight == 0.0 || m == 0 {
        return Ok(());
    }
    let (od, ad) = (demos.obs_dim, demos.act_dim);
    x.resize(m * od, 0.0);
    a.resize(m * ad, 0.0);
    logp.resize(m, 0.0);
    for r in 0..m {
        let i = rng.gen_range(0..n);
        x[r * od..(r + 1) * od].copy_from_slice(&demos.obs[i * od..(i + 1) * od]);
        a[r * ad..(r + 1) * ad].copy_from_slice(&demos.actions[i * ad..(i + 1) * ad]);
    }
    policy.log_prob_train(x, a, m, logp)?;
    // The log-probabilities are not needed: the scratch becomes the backward's constant weights
    // (no allocation per minibatch).
    logp.fill(-weight / m as f32);
    policy.log_prob_backward(a, logp, grad)?;
    Ok(())
}
