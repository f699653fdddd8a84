//! Natural policy gradient as in mjrl (`algos/npg_cg.py` on top of `algos/batch_reinforce.py`),
//! the algorithm DAPG's approach phase uses.
//!
//! Per iteration: collect a batch; advantages by GAE(γ, λ) from the MLP baseline, whitened
//! (`(A − mean)/(std + 1e-6)`); vanilla gradient `g = ∇θ mean(A · log π(a|s))`; natural direction
//! `x ≈ (F + damping·I)⁻¹ g` by 10 conjugate-gradient iterations started at `x0 = g` (mjrl
//! `cg_solve(hvp, vpg_grad, x_0=vpg_grad.copy())`), where F·v is the exact Fisher-vector product of
//! [`vt_nets::GaussianPolicy::fisher_vector_product`] (plus damping); step `θ ← θ + √(δ / gᵀx) · x` (normalised step size
//! δ); clamp log σ to [−3, 1]; then fit the baseline to the discounted returns (mjrl `MLPBaseline`:
//! 128-128 ReLU on `[clip(o, ±10)/10, t/1000, (t/1000)², (t/1000)³, (t/1000)⁴]`, Adam 1e-3,
//! minibatch 64). Unlike mjrl, the returns and advantages bootstrap from V(final observation) on
//! truncation.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, Learner, Mode, UpdateStats};
use crate::buffer::{gae, RolloutBuffer};
use crate::checkpoint::Checkpoint;
use crate::demos::{add_demo_gradient, behaviour_clone, DapgConfig, Demonstrations};
use crate::env::{BoxSpace, Env, EnvSpec};
use crate::error::{bad_config, MarlError, Result};
use vt_nets::{
    Activation, Adam, AdamConfig, GaussianPolicy, GaussianPolicyConfig, Network, ValueConfig,
};

/// NPG hyper-parameters (defaults: mjrl `NPG`, `MLP` policy and `MLPBaseline`, and issue 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NpgConfig {
    /// Complete trajectories per iteration (default: 25, i.e. 5 000 Pendulum steps; mjrl
    /// `num_traj`).
    pub num_traj: usize,
    /// Length at which a trajectory of an env without a time limit is cut (and bootstrapped as
    /// truncated) (default: 1000; mjrl's `horizon`).
    pub horizon: usize,
    /// Normalised step size δ (default: 0.05; issue 5; mjrl's default is 0.01).
    pub normalized_step_size: f32,
    /// Conjugate-gradient iterations (default: 10; mjrl `FIM_invert_args['iters']`).
    pub cg_iters: usize,
    /// Fisher damping (default: 1e-4; mjrl `FIM_invert_args['damping']`).
    pub cg_damping: f32,
    /// Discount γ (default: 0.995; mjrl/DAPG examples).
    pub gamma: f32,
    /// GAE λ (default: 0.97; mjrl/DAPG examples).
    pub gae_lambda: f32,
    /// Policy hidden widths, tanh (default: [64, 64]; mjrl `MLP`).
    pub hidden: Vec<usize>,
    /// Initial log σ (default: 0.0; mjrl `init_log_std`).
    pub init_log_std: f32,
    /// log σ lower clamp (default: −3; mjrl `min_log_std`).
    pub min_log_std: f32,
    /// log σ upper clamp (default: 1; mjrl `max_log_std`).
    pub max_log_std: f32,
    /// Baseline hidden widths, ReLU (default: [128, 128]; mjrl `MLPBaseline`).
    pub baseline_hidden: Vec<usize>,
    /// Baseline Adam learning rate (default: 1e-3; mjrl `MLPBaseline`).
    pub baseline_lr: f32,
    /// Baseline minibatch (default: 64; mjrl `MLPBaseline`).
    pub baseline_batch: usize,
    /// Baseline epochs per iteration (default: 2; mjrl examples `epochs=2`).
    pub baseline_epochs: usize,
    /// Seed (default: 1).
    pub seed: u64,
    /// DAPG's settings, used once demonstrations are given ([`Npg::set_demonstrations`];
    /// default: [`DapgConfig::default`]).
    pub dapg: DapgConfig,
}

impl Default for NpgConfig {
    fn default() -> Self {
        Self {
            num_traj: 25,
            horizon: 1000,
            normalized_step_size: 0.05,
            cg_iters: 10,
            cg_damping: 1e-4,
            gamma: 0.995,
            gae_lambda: 0.97,
            hidden: vec![64, 64],
            init_log_std: 0.0,
            min_log_std: -3.0,
            max_log_std: 1.0,
            baseline_hidden: vec![128, 128],
            baseline_lr: 1e-3,
            baseline_batch: 64,
            baseline_epochs: 2,
            seed: 1,
            dapg: DapgConfig::default(),
        }
    }
}

/// The NPG learner.
pub struct Npg {
    cfg: NpgConfig,
    spec: EnvSpec,
    policy: GaussianPolicy,
    baseline: Box<dyn Network>,
    baseline_opt: Adam,
    baseline_grad: Vec<f32>,
    rng: ChaCha8Rng,
    env_steps: u64,
    iterations: u64,
    buf: RolloutBuffer,
    demos: Option<Demonstrations>,
}

/// One sampled trajectory.
struct Traj {
    obs: Vec<f32>,
    actions: Vec<f32>,
    log_probs: Vec<f32>,
    rewards: Vec<f32>,
    terminated: bool,
    final_obs: Vec<f32>,
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum()
}

/// Conjugate gradient for `A x = b` from `x0` (mjrl `utils/cg_solve.py`): `iters` iterations,
/// stopping early when the squared residual drops below 1e-10.
pub fn cg_solve(
    mut f_ax: impl FnMut(&[f32], &mut [f32]) -> Result<()>,
    b: &[f32],
    x0: &[f32],
    iters: usize,
) -> Result<Vec<f32>> {
    let n = b.len();
    let mut x = x0.to_vec();
    let mut ax = vec![0.0f32; n];
    f_ax(&x, &mut ax)?;
    let mut r: Vec<f32> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut p = r.clone();
    let mut rdotr = dot(&r, &r);
    let mut z = vec![0.0f32; n];
    for _ in 0..iters {
        if rdotr < 1e-10 {
            break;
        }
        f_ax(&p, &mut z)?;
        let pz = dot(&p, &z);
        if pz == 0.0 || !pz.is_finite() {
            break;
        }
        let v = rdotr / pz;
        for i in 0..n {
            x[i] += (v * p[i] as f64) as f32;
            r[i] -= (v * z[i] as f64) as f32;
        }
        let new = dot(&r, &r);
        let mu = new / rdotr;
        for i in 0..n {
            p[i] = r[i] + (mu * p[i] as f64) as f32;
        }
        rdotr = new;
    }
    Ok(x)
}

fn validate(cfg: &NpgConfig) -> Result<()> {
    let c = "NpgConfig";
    if cfg.num_traj == 0 || cfg.horizon == 0 {
        return Err(bad_config(
            c,
            "num_traj/horizon",
            cfg.num_traj,
            "must be > 0",
        ));
    }
    if !(cfg.normalized_step_size > 0.0) {
        return Err(bad_config(
            c,
            "normalized_step_size",
            cfg.normalized_step_size,
            "must be > 0",
        ));
    }
    if !(cfg.cg_damping >= 0.0) || cfg.cg_iters == 0 {
        return Err(bad_config(
            c,
            "cg_damping/cg_iters",
            cfg.cg_damping,
            "damping >= 0, iters > 0",
        ));
    }
    if cfg.min_log_std > cfg.max_log_std || cfg.baseline_batch == 0 {
        return Err(bad_config(
            c,
            "min_log_std/baseline_batch",
            cfg.min_log_std,
            "min <= max, batch > 0",
        ));
    }
    Ok(())
}

impl Npg {
    /// The policy config [`Npg::new`] builds: mjrl's `MLP` (tanh hidden layers, PyTorch default
    /// init, the last layer's weights and biases scaled by 0.01, i.e. U(±0.01/√fan_in); log σ
    /// starts at `init_log_std` and is kept in `[min_log_std, max_log_std]`).
    pub fn policy_config(cfg: &NpgConfig, spec: &EnvSpec) -> GaussianPolicyConfig {
        let fan_in = cfg.hidden.last().copied().unwrap_or(spec.obs_dim).max(1);
        GaussianPolicyConfig {
            obs_dim: spec.obs_dim,
            act_dim: spec.action_space.dim(),
            hidden: cfg.hidden.clone(),
            activation: Activation::Tanh,
            mean_activation: Activation::Identity,
            init_log_std: cfg.init_log_std as f64,
            log_std_min: cfg.min_log_std as f64,
            log_std_max: cfg.max_log_std as f64,
            output_init_bound: 0.01 / (fan_in as f64).sqrt(),
            ..GaussianPolicyConfig::default()
        }
    }

    /// Builds NPG with mjrl's networks ([`Npg::policy_config`]; baseline: `MLPBaseline`).
    pub fn new(cfg: NpgConfig, spec: &EnvSpec) -> Result<Self> {
        validate(&cfg)?;
        let policy =
            Self::policy_config(&cfg, spec).build::<f32>(cfg.seed.wrapping_mul(104_729))?;
        let baseline = ValueConfig {
            obs_dim: spec.obs_dim + 4,
            hidden: cfg.baseline_hidden.clone(),
            activation: Activation::Relu,
            ..ValueConfig::default()
        }
        .build::<f32>(cfg.seed.wrapping_mul(104_729).wrapping_add(1))?;
        Self::with_networks(cfg, spec, policy, Box::new(baseline))
    }

    /// Builds NPG around caller-supplied networks: a vt-nets Gaussian `policy` (its exact
    /// Fisher-vector product drives the natural gradient) and a `baseline` mapping
    /// `obs_dim + 4` features (see the module docs) to V.
    pub fn with_networks(
        cfg: NpgConfig,
        spec: &EnvSpec,
        policy: GaussianPolicy,
        baseline: Box<dyn Network>,
    ) -> Result<Self> {
        validate(&cfg)?;
        let (od, ad) = (spec.obs_dim, spec.action_space.dim());
        vt_nets::check_len("policy input", policy.in_dim(), 1, od)?;
        vt_nets::check_len("policy output", policy.out_dim(), 1, ad)?;
        vt_nets::check_len("baseline input", baseline.in_dim(), 1, od + 4)?;
        vt_nets::check_len("baseline output", baseline.out_dim(), 1, 1)?;
        let mut policy = policy;
        policy.clamp_log_std();
        Ok(Self {
            policy,
            baseline_opt: AdamConfig {
                lr: cfg.baseline_lr as f64,
                ..AdamConfig::default()
            }
            .build(baseline.num_params())?,
            baseline_grad: vec![0.0; baseline.num_params()],
            baseline,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6e7067),
            env_steps: 0,
            iterations: 0,
            buf: RolloutBuffer::new(0, 1, od, ad),
            demos: None,
            spec: spec.clone(),
            cfg,
        })
    }
    /// The config.
    pub fn config(&self) -> &NpgConfig {
        &self.cfg
    }
    /// The policy.
    pub fn policy(&self) -> &GaussianPolicy {
        &self.policy
    }
    /// The policy, mutably.
    pub fn policy_mut(&mut self) -> &mut GaussianPolicy {
        &mut self.policy
    }
    /// Gives the learner demonstrations (DAPG, [`crate::demos`]): every later
    /// [`Npg::update`] adds their log-likelihood gradient at the weight
    /// `cfg.dapg.weight(iteration)`. Not part of checkpoints: give them again after
    /// [`Learner::load`](crate::Learner::load).
    pub fn set_demonstrations(&mut self, demos: Demonstrations) -> Result<()> {
        self.cfg.dapg.validate()?;
        demos.check(self.spec.obs_dim, self.spec.action_space.dim())?;
        self.demos = Some(demos);
        Ok(())
    }
    /// DAPG's behaviour-cloning start on the demonstrations given ([`behaviour_clone`], seeded
    /// from the config's seed); returns its last epoch's loss (0 without demonstrations).
    pub fn behaviour_clone(&mut self) -> Result<f32> {
        match &self.demos {
            Some(d) => behaviour_clone(&mut self.policy, d, &self.cfg.dapg, self.cfg.seed),
            None => Ok(0.0),
        }
    }
    fn features(obs: &[f32], t: u32, out: &mut [f32]) {
        let od = obs.len();
        for i in 0..od {
            out[i] = obs[i].clamp(-10.0, 10.0) / 10.0;
        }
        let al = t as f32 / 1000.0;
        out[od] = al;
        out[od + 1] = al * al;
        out[od + 2] = al * al * al;
        out[od + 3] = al * al * al * al;
    }

    fn baseline_values(&mut self, obs: &[f32], ts: &[u32], out: &mut [f32]) -> Result<()> {
        let od = self.spec.obs_dim;
        let n = ts.len();
        let mut f = vec![0.0f32; n * (od + 4)];
        for i in 0..n {
            Self::features(
                &obs[i * od..(i + 1) * od],
                ts[i],
                &mut f[i * (od + 4)..(i + 1) * (od + 4)],
            );
        }
        Ok(self.baseline.forward_into(&f, n, out)?)
    }

    /// Collects `num_traj` complete trajectories (mjrl `sample_paths`). Trajectory k of iteration
    /// j resets with seed `episode_seed(seed, j·num_traj + k)` and samples its actions from a
    /// generator seeded the same way; trajectories are spread over the env copies in `envs` (one
    /// rayon task per copy) and gathered in order, so the batch does not depend on the number of
    /// copies, and a run resumed from a checkpoint continues bit for bit.
    pub fn collect<E: Env>(&mut self, envs: &mut [E]) -> Result<()> {
        use rayon::prelude::*;
        if envs.is_empty() {
            return Err(bad_config(
                "Npg::collect",
                "envs",
                0,
                "needs at least one env copy",
            ));
        }
        for e in envs.iter() {
            if e.spec() != &self.spec {
                return Err(bad_config(
                    "Npg::collect",
                    "envs",
                    e.spec().name.clone(),
                    "spec differs from the learner's",
                ));
            }
        }
        let w = envs.len();
        let nt = self.cfg.num_traj;
        let base = self.iterations * nt as u64;
        let seed = self.cfg.seed;
        let horizon = self.spec.max_episode_steps.unwrap_or(self.cfg.horizon);
        let spec = self.spec.clone();
        let policy = &self.policy;
        let results: Vec<Result<Vec<(usize, Traj)>>> = envs
            .par_iter_mut()
            .enumerate()
            .map(|(wi, env)| {
                let pol = policy.clone();
                let (od, ad) = (spec.obs_dim, spec.action_space.dim());
                let mut std = vec![0.0f32; ad];
                pol.log_std_into(&mut std)?;
                std.iter_mut().for_each(|l| *l = l.exp());
                let mut lp = [0.0f32];
                let mut out = Vec::new();
                let mut obs = vec![0.0f32; od];
                let mut mu = vec![0.0f32; ad];
                let mut a = vec![0.0f32; ad];
                let mut env_a = vec![0.0f32; ad];
                for k in (wi..nt).step_by(w) {
                    let s = crate::runner::episode_seed(seed, base + k as u64);
                    let mut rng = ChaCha8Rng::seed_from_u64(s ^ 0x6e7067);
                    env.reset(Some(s), &mut obs)?;
                    let mut t = Traj {
                        obs: Vec::new(),
                        actions: Vec::new(),
                        log_probs: Vec::new(),
                        rewards: Vec::new(),
                        terminated: false,
                        final_obs: Vec::new(),
                    };
                    for _ in 0..horizon {
                        t.obs.extend_from_slice(&obs);
                        pol.act(&obs, &mut mu)?;
                        for j in 0..ad {
                            let z: f32 = rng.sample(StandardNormal);
                            a[j] = mu[j] + std[j] * z;
                            env_a[j] =
                                a[j].clamp(spec.action_space.low[j], spec.action_space.high[j]);
                        }
                        pol.log_prob_of_mean(&mu, &a, 1, &mut lp)?;
                        t.log_probs.push(lp[0]);
                        t.actions.extend_from_slice(&a);
                        let st = env.step(&env_a, &mut obs)?;
                        t.rewards.push(st.reward);
                        if st.done() {
                            t.terminated = st.terminated;
                            break;
                        }
                    }
                    t.final_obs = obs.clone();
                    out.push((k, t));
                }
                Ok(out)
            })
            .collect();
        let mut trajs: Vec<(usize, Traj)> = Vec::with_capacity(nt);
        for r in results {
            trajs.extend(r?);
        }
        trajs.sort_by_key(|(k, _)| *k);
        let (od, ad) = (self.spec.obs_dim, self.spec.action_space.dim());
        let total: usize = trajs.iter().map(|(_, t)| t.rewards.len()).sum();
        let mut buf = RolloutBuffer::new(total, 1, od, ad);
        let mut i = 0;
        let mut final_obs = Vec::new();
        let mut final_t = Vec::new();
        let mut final_idx = Vec::new();
        for (_, t) in &trajs {
            let l = t.rewards.len();
            buf.obs[i * od..(i + l) * od].copy_from_slice(&t.obs);
            buf.actions[i * ad..(i + l) * ad].copy_from_slice(&t.actions);
            buf.log_probs[i..i + l].copy_from_slice(&t.log_probs);
            buf.rewards[i..i + l].copy_from_slice(&t.rewards);
            for s in 0..l {
                buf.timestep[i + s] = s as u32;
            }
            buf.episode_end[i + l - 1] = true;
            buf.terminated[i + l - 1] = t.terminated;
            if !t.terminated {
                final_obs.extend_from_slice(&t.final_obs);
                final_t.push(l as u32);
                final_idx.push(i + l - 1);
            }
            i += l;
        }
        self.env_steps += total as u64;
        let mut vals = vec![0.0f32; total];
        let (o, ts) = (buf.obs.clone(), buf.timestep.clone());
        self.baseline_values(&o, &ts, &mut vals)?;
        buf.values.copy_from_slice(&vals);
        for i in 0..total {
            buf.next_values[i] = if buf.episode_end[i] { 0.0 } else { vals[i + 1] };
        }
        if !final_idx.is_empty() {
            let mut fv = vec![0.0f32; final_idx.len()];
            self.baseline_values(&final_obs, &final_t, &mut fv)?;
            for (k, &i) in final_idx.iter().enumerate() {
                buf.next_values[i] = fv[k];
            }
        }
        self.buf = buf;
        Ok(())
    }

    /// One NPG iteration on the collected batch (policy step, then baseline fit).
    pub fn update(&mut self) -> Result<UpdateStats> {
        let cfg = self.cfg.clone();
        let n_total = self.buf.len();
        let od = self.spec.obs_dim;
        self.buf.compute_gae(cfg.gamma, cfg.gae_lambda)?;
        let mut adv = self.buf.advantages.clone();
        let mean = adv.iter().map(|x| *x as f64).sum::<f64>() / n_total as f64;
        let sd =
            (adv.iter().map(|x| (*x as f64 - mean).powi(2)).sum::<f64>() / n_total as f64).sqrt();
        for a in adv.iter_mut() {
            *a = ((*a as f64 - mean) / (sd + 1e-6)) as f32;
        }
        // Vanilla gradient of mean(A · log π).
        let obs = self.buf.obs.clone();
        let acts = self.buf.actions.clone();
        let mut logp = vec![0.0f32; n_total];
        self.policy
            .log_prob_train(&obs, &acts, n_total, &mut logp)?;
        let dlogp: Vec<f32> = adv.iter().map(|a| a / n_total as f32).collect();
        let mut g = vec![0.0f32; self.policy.num_params()];
        self.policy.log_prob_backward(&acts, &dlogp, &mut g)?;
        // DAPG: the demonstrations at the constant advantage λ0·λ1^k (the natural step below
        // uses the on-policy Fisher, as mjrl).
        if let Some(d) = &self.demos {
            let w = cfg.dapg.weight(self.iterations);
            add_demo_gradient(&mut self.policy, d, w, n_total, &mut g)?;
        }
        // Natural direction.
        let damping = cfg.cg_damping;
        let policy = &self.policy;
        let x = cg_solve(
            |v, out| {
                policy.fisher_vector_product(&obs, n_total, v, out)?;
                for (o, vi) in out.iter_mut().zip(v) {
                    *o += damping * vi;
                }
                Ok(())
            },
            &g,
            &g.clone(),
            cfg.cg_iters,
        )?;
        let gx = dot(&g, &x);
        let alpha = (cfg.normalized_step_size as f64 / (gx + 1e-20))
            .abs()
            .sqrt();
        if !alpha.is_finite() || !x.iter().all(|v| v.is_finite()) {
            return Err(MarlError::NonFinite {
                algo: "npg",
                what: "natural gradient",
                update: self.iterations,
            });
        }
        let mut theta = self.policy.params().as_slice().to_vec();
        for (t, xi) in theta.iter_mut().zip(&x) {
            *t += (alpha * *xi as f64) as f32;
        }
        self.policy.params_mut().set(&theta)?;
        self.policy.clamp_log_std();
        // Baseline fit on discounted returns (λ = 1), bootstrapped on truncation.
        let mut adv1 = vec![0.0f32; n_total];
        let mut rets = vec![0.0f32; n_total];
        gae(
            self.buf.n_envs,
            &self.buf.rewards,
            &self.buf.values,
            &self.buf.next_values,
            &self.buf.terminated,
            &self.buf.episode_end,
            cfg.gamma,
            1.0,
            &mut adv1,
            &mut rets,
        )?;
        let fd = od + 4;
        let mut feats = vec![0.0f32; n_total * fd];
        for i in 0..n_total {
            Self::features(
                &obs[i * od..(i + 1) * od],
                self.buf.timestep[i],
                &mut feats[i * fd..(i + 1) * fd],
            );
        }
        let bsz = cfg.baseline_batch;
        let mut perm: Vec<usize> = (0..n_total).collect();
        let (mut xb, mut yb, mut pred, mut gout) = (
            vec![0.0f32; bsz * fd],
            vec![0.0f32; bsz],
            vec![0.0f32; bsz],
            vec![0.0f32; bsz],
        );
        let mut bl_loss = 0.0f64;
        for _ in 0..cfg.baseline_epochs {
            for i in (1..n_total).rev() {
                let j = self.rng.gen_range(0..=i);
                perm.swap(i, j);
            }
            // mjrl: `for mb in range(int(num_samples / batch_size) - 1)`.
            let nb = (n_total / bsz).saturating_sub(1);
            for mb in 0..nb {
                for r in 0..bsz {
                    let i = perm[mb * bsz + r];
                    xb[r * fd..(r + 1) * fd].copy_from_slice(&feats[i * fd..(i + 1) * fd]);
                    yb[r] = rets[i];
                }
                self.baseline.forward_train(&xb, bsz, &mut pred)?;
                let mut l = 0.0f64;
                for r in 0..bsz {
                    let e = pred[r] - yb[r];
                    l += (e * e) as f64;
                    gout[r] = 2.0 * e / bsz as f32;
                }
                bl_loss = l / bsz as f64;
                self.baseline
                    .backward(&gout, Some(&mut self.baseline_grad), None)?;
                self.baseline_opt
                    .step(self.baseline.params_mut(), &self.baseline_grad)?;
                self.baseline_grad.fill(0.0);
            }
        }
        self.iterations += 1;
        Ok(UpdateStats {
            updates: self.iterations,
            values: vec![
                ("alpha", alpha as f32),
                ("g_dot_x", gx as f32),
                ("baseline_mse", bl_loss as f32),
                ("std", self.policy.log_std()[0].exp()),
            ],
        })
    }
}

impl Agent for Npg {
    fn obs_dim(&self) -> usize {
        self.spec.obs_dim
    }
    fn action_space(&self) -> &BoxSpace {
        &self.spec.action_space
    }
    fn act(&mut self, obs: &[f32], mode: Mode, action: &mut [f32]) -> Result<()> {
        vt_nets::check_len("obs", obs.len(), 1, self.spec.obs_dim)?;
        vt_nets::check_len("action", action.len(), 1, self.spec.action_space.dim())?;
        if mode == Mode::Explore {
            self.policy.sample(obs, &mut self.rng, action)?;
        } else {
            self.policy.act(obs, action)?;
        }
        for (k, a) in action.iter_mut().enumerate() {
            *a = a.clamp(
                self.spec.action_space.low[k],
                self.spec.action_space.high[k],
            );
        }
        Ok(())
    }
}

impl Learner for Npg {
    fn algo(&self) -> &'static str {
        "npg"
    }
    fn env_steps(&self) -> u64 {
        self.env_steps
    }
    fn save(&self, path: &Path, _include_replay: bool) -> Result<()> {
        let mut c = Checkpoint::new("npg");
        c.put_config(&self.cfg)?;
        let (theta, off) = (
            self.policy.params().as_slice(),
            self.policy.log_std_offset(),
        );
        c.put("policy.mean", &theta[..off]);
        c.put("policy.log_std", &theta[off..]);
        c.put("baseline", self.baseline.params().as_slice());
        c.put_adam("baseline_adam", &self.baseline_opt);
        c.put_rng("rng", &self.rng);
        c.put_meta("env_steps", self.env_steps);
        c.put_meta("iterations", self.iterations);
        c.save(path)
    }
    fn load(&mut self, path: &Path) -> Result<()> {
        let c = Checkpoint::load(path, "npg")?;
        let off = self.policy.log_std_offset();
        let ad = self.policy.num_params() - off;
        let mut theta = c.get("policy.mean", off)?.to_vec();
        theta.extend_from_slice(c.get("policy.log_std", ad)?);
        c.get("baseline", self.baseline.num_params())?;
        c.get("baseline_adam.m", self.baseline.num_params())?;
        self.policy.params_mut().set(&theta)?;
        c.get_params("baseline", self.baseline.as_mut())?;
        c.get_adam("baseline_adam", &mut self.baseline_opt)?;
        self.baseline_grad.fill(0.0);
        self.rng = c.get_rng("rng")?;
        self.env_steps = c.meta_parse("env_steps")?;
        self.iterations = c.meta_parse("iterations")?;
        Ok(())
    }
}

pub(crate) fn pendulum_run(
    seed: u64,
    budget: u64,
    eval_every: u64,
    on_point: &mut dyn FnMut(&crate::runner::CurvePoint, Option<&UpdateStats>),
) -> Result<(f64, f64, u64)> {
    let make = || crate::pendulum::PendulumConfig::default().build();
    let mut eval_env = make()?;
    let mut npg = Npg::new(
        NpgConfig {
            seed,
            ..NpgConfig::default()
        },
        eval_env.spec(),
    )?;
    let mut envs = vec![make()?];
    let batch = (npg.cfg.num_traj * 200) as u64;
    let mut next_eval = eval_every;
    while npg.env_steps + batch <= budget {
        npg.collect(&mut envs)?;
        let train =
            npg.buf.rewards.iter().map(|r| *r as f64).sum::<f64>() / npg.cfg.num_traj as f64;
        let stats = npg.update()?;
        if eval_every > 0 && npg.env_steps >= next_eval {
            next_eval += eval_every;
            let e = crate::runner::evaluate(&mut eval_env, &mut npg, 10)?;
            on_point(
                &crate::runner::CurvePoint {
                    env_steps: npg.env_steps,
                    eval_return: e.mean_return,
                    train_return: train,
                },
                Some(&stats),
            );
        }
    }
    let e = crate::runner::evaluate(&mut eval_env, &mut npg, 100)?;
    let ten = e.returns[..10].iter().sum::<f64>() / 10.0;
    Ok((ten, e.mean_return, npg.env_steps))
}
