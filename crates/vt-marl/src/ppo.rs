//! PPO with a clipped surrogate and clipped value loss, following CleanRL's
//! `ppo_continuous_action.py` (defaults below are its `Args`), including its Gymnasium wrappers:
//! `ClipAction`, `NormalizeObservation` + clip ±10, `NormalizeReward(γ)` + clip ±10. One deliberate
//! difference: on truncation the advantage bootstraps from V(final observation) (CleanRL treats a
//! time limit as terminal), which is what issue 5 asks of every learner.

use crate::demos::{add_demo_minibatch_gradient, behaviour_clone, DapgConfig, Demonstrations};
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, Learner, Mode, UpdateStats};
use crate::buffer::RolloutBuffer;
use crate::checkpoint::Checkpoint;
use crate::env::{BoxSpace, Env, EnvSpec};
use crate::error::{bad_config, MarlError, Result};
use crate::normalize::RunningMeanStd;
use crate::vec_env::VecEnv;
use vt_nets::{
    clip_grad_norm, Activation, Adam, AdamConfig, GaussianPolicy, GaussianPolicyConfig, Network,
    ValueConfig, WeightInit,
};

/// PPO hyper-parameters (defaults: CleanRL `ppo_continuous_action.py`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PpoConfig {
    /// Env copies stepped together (default: 1; CleanRL `num_envs`).
    pub num_envs: usize,
    /// Steps per env per rollout (default: 2048; CleanRL `num_steps`).
    pub num_steps: usize,
    /// Total env steps, used by the learning-rate schedule (default: 1e6; CleanRL `total_timesteps`).
    pub total_timesteps: u64,
    /// Adam learning rate (default: 3e-4; CleanRL).
    pub learning_rate: f32,
    /// Adam ε (default: 1e-5; CleanRL).
    pub adam_eps: f32,
    /// Linear learning-rate annealing to 0 (default: true; CleanRL `anneal_lr`).
    pub anneal_lr: bool,
    /// Discount γ (default: 0.99; CleanRL).
    pub gamma: f32,
    /// GAE λ (default: 0.95; CleanRL).
    pub gae_lambda: f32,
    /// Minibatches per epoch (default: 32; CleanRL).
    pub num_minibatches: usize,
    /// Epochs per rollout (default: 10; CleanRL `update_epochs`).
    pub update_epochs: usize,
    /// Normalise advantages per minibatch (default: true; CleanRL `norm_adv`).
    pub norm_adv: bool,
    /// Surrogate clip ε (default: 0.2; CleanRL `clip_coef`).
    pub clip_coef: f32,
    /// Clip the value loss too (default: true; CleanRL `clip_vloss`).
    pub clip_vloss: bool,
    /// Entropy coefficient (default: 0.0; CleanRL `ent_coef`).
    pub ent_coef: f32,
    /// Value-loss coefficient (default: 0.5; CleanRL `vf_coef`).
    pub vf_coef: f32,
    /// Global gradient-norm clip (default: 0.5; CleanRL `max_grad_norm`).
    pub max_grad_norm: f32,
    /// Stop the epochs early when the approximate KL exceeds this (default: None; CleanRL `target_kl`).
    pub target_kl: Option<f32>,
    /// Hidden widths of actor-mean and critic (default: [64, 64] tanh; CleanRL `Agent`).
    pub hidden: Vec<usize>,
    /// Initial log σ (default: 0.0; CleanRL `actor_logstd = zeros`).
    pub init_log_std: f32,
    /// Clamp range of log σ (default: [−20, 2]: CleanRL has none; vt-nets' Gaussian policy needs
    /// a finite range, and this one is wide enough never to bind on the validation tasks).
    pub log_std_range: [f32; 2],
    /// Observation normalisation (default: true; CleanRL `NormalizeObservation`).
    pub normalize_obs: bool,
    /// Reward scaling by the running std of the discounted return (default: true; CleanRL
    /// `NormalizeReward`).
    pub normalize_reward: bool,
    /// Clip of normalised observations and rewards (default: 10.0; CleanRL `TransformObservation`/
    /// `TransformReward`).
    pub clip_obs_reward: f32,
    /// Step the env copies on rayon's pool (default: false; cheap envs are faster sequentially).
    pub parallel_envs: bool,
    /// Seed (default: 1).
    pub seed: u64,
    /// DAPG's settings, used once demonstrations are given ([`Ppo::set_demonstrations`];
    /// default: [`DapgConfig::default`]).
    pub dapg: DapgConfig,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            num_envs: 1,
            num_steps: 2048,
            total_timesteps: 1_000_000,
            learning_rate: 3e-4,
            adam_eps: 1e-5,
            anneal_lr: true,
            gamma: 0.99,
            gae_lambda: 0.95,
            num_minibatches: 32,
            update_epochs: 10,
            norm_adv: true,
            clip_coef: 0.2,
            clip_vloss: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: None,
            hidden: vec![64, 64],
            init_log_std: 0.0,
            log_std_range: [-20.0, 2.0],
            normalize_obs: true,
            normalize_reward: true,
            clip_obs_reward: 10.0,
            parallel_envs: false,
            seed: 1,
            dapg: DapgConfig::default(),
        }
    }
}

/// The PPO learner (CleanRL `Agent` + training loop).
pub struct Ppo {
    cfg: PpoConfig,
    spec: EnvSpec,
    policy: GaussianPolicy,
    value: Box<dyn Network>,
    /// One Adam over the policy's θ = [mean | log σ] (Adam is elementwise: the same as
    /// CleanRL's one optimiser over all parameters) and one over the value network.
    opt_policy: Adam,
    opt_value: Adam,
    policy_grad: Vec<f32>,
    value_grad: Vec<f32>,
    obs_rms: RunningMeanStd,
    ret_rms: RunningMeanStd,
    returns: Vec<f64>,
    rng: ChaCha8Rng,
    env_steps: u64,
    iterations: u64,
    buf: RolloutBuffer,
    cur_obs: Vec<f32>,
    started: bool,
    tmp: Vec<f32>,
    demos: Option<Demonstrations>,
    /// Scratch of the demonstrations' minibatch: observations, actions, log-probabilities.
    demo_mb: (Vec<f32>, Vec<f32>, Vec<f32>),
}

fn validate(cfg: &PpoConfig) -> Result<()> {
    let c = "PpoConfig";
    if cfg.num_envs == 0 || cfg.num_steps == 0 {
        return Err(bad_config(
            c,
            "num_envs/num_steps",
            cfg.num_envs,
            "must be > 0",
        ));
    }
    let batch = cfg.num_envs * cfg.num_steps;
    if cfg.num_minibatches == 0 || batch % cfg.num_minibatches != 0 {
        return Err(bad_config(
            c,
            "num_minibatches",
            cfg.num_minibatches,
            "must divide num_envs*num_steps",
        ));
    }
    if !(0.0..=1.0).contains(&cfg.gamma) || !(0.0..=1.0).contains(&cfg.gae_lambda) {
        return Err(bad_config(
            c,
            "gamma/gae_lambda",
            cfg.gamma,
            "must be in [0, 1]",
        ));
    }
    if !(cfg.clip_coef > 0.0) {
        return Err(bad_config(c, "clip_coef", cfg.clip_coef, "must be > 0"));
    }
    Ok(())
}

impl Ppo {
    /// The policy config [`Ppo::new`] builds: CleanRL's `actor_mean` (tanh MLP, orthogonal init,
    /// gain √2, output gain 0.01) and `actor_logstd` (`init_log_std`).
    pub fn policy_config(cfg: &PpoConfig, spec: &EnvSpec) -> GaussianPolicyConfig {
        GaussianPolicyConfig {
            obs_dim: spec.obs_dim,
            act_dim: spec.action_space.dim(),
            hidden: cfg.hidden.clone(),
            activation: Activation::Tanh,
            mean_activation: Activation::Identity,
            init_log_std: cfg.init_log_std as f64,
            log_std_min: cfg.log_std_range[0] as f64,
            log_std_max: cfg.log_std_range[1] as f64,
            init: WeightInit::Orthogonal {
                gain: std::f64::consts::SQRT_2,
                output_gain: 0.01,
            },
            ..GaussianPolicyConfig::default()
        }
    }

    /// Builds PPO with CleanRL's networks (orthogonal init, gains √2 / 0.01 actor / 1.0 critic).
    pub fn new(cfg: PpoConfig, spec: &EnvSpec) -> Result<Self> {
        validate(&cfg)?;
        let policy = Self::policy_config(&cfg, spec).build::<f32>(cfg.seed.wrapping_mul(7919))?;
        let value = ValueConfig {
            obs_dim: spec.obs_dim,
            hidden: cfg.hidden.clone(),
            activation: Activation::Tanh,
            init: WeightInit::Orthogonal {
                gain: std::f64::consts::SQRT_2,
                output_gain: 1.0,
            },
        }
        .build::<f32>(cfg.seed.wrapping_mul(7919).wrapping_add(1))?;
        Self::with_networks(cfg, spec, policy, Box::new(value))
    }

    /// Builds PPO around caller-supplied networks: a vt-nets Gaussian `policy` (obs → mean,
    /// state-independent log σ) and a `value` network (obs → V).
    pub fn with_networks(
        cfg: PpoConfig,
        spec: &EnvSpec,
        policy: GaussianPolicy,
        value: Box<dyn Network>,
    ) -> Result<Self> {
        validate(&cfg)?;
        let (od, ad) = (spec.obs_dim, spec.action_space.dim());
        vt_nets::check_len("policy input", policy.in_dim(), 1, od)?;
        vt_nets::check_len("policy output", policy.out_dim(), 1, ad)?;
        vt_nets::check_len("value input", value.in_dim(), 1, od)?;
        vt_nets::check_len("value output", value.out_dim(), 1, 1)?;
        let adam = AdamConfig {
            lr: cfg.learning_rate as f64,
            eps: cfg.adam_eps as f64,
            ..AdamConfig::default()
        };
        Ok(Self {
            opt_policy: adam.build(policy.num_params())?,
            opt_value: adam.build(value.num_params())?,
            policy_grad: vec![0.0; policy.num_params()],
            value_grad: vec![0.0; value.num_params()],
            policy,
            value,
            obs_rms: RunningMeanStd::new(od),
            ret_rms: RunningMeanStd::new(1),
            returns: vec![0.0; cfg.num_envs],
            rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x70706f),
            env_steps: 0,
            iterations: 0,
            buf: RolloutBuffer::new(cfg.num_steps, cfg.num_envs, od, ad),
            cur_obs: vec![0.0; cfg.num_envs * od],
            started: false,
            tmp: Vec::new(),
            demos: None,
            demo_mb: Default::default(),
            spec: spec.clone(),
            cfg,
        })
    }

    /// Gives the learner demonstrations (DAPG, [`crate::demos`]): every later minibatch of
    /// [`Ppo::update`] adds `w · mean(−log π(a|s))` over as many demonstrations, `w` =
    /// `cfg.dapg.weight(iteration)` × demonstrations / batch. Needs `normalize_obs` off (the
    /// demonstrations are raw observations). Not part of checkpoints: give them again after
    /// [`Learner::load`](crate::Learner::load).
    pub fn set_demonstrations(&mut self, demos: Demonstrations) -> Result<()> {
        self.cfg.dapg.validate()?;
        if self.cfg.normalize_obs {
            return Err(bad_config(
                "PpoConfig",
                "normalize_obs",
                true,
                "must be false for demonstrations (they are raw observations)",
            ));
        }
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

    /// The config.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }
    /// The policy.
    pub fn policy(&self) -> &GaussianPolicy {
        &self.policy
    }
    /// Builds the VecEnv of `num_envs` copies this learner expects.
    pub fn make_vec_env<E: Env>(&self, make: impl Fn() -> Result<E>) -> Result<VecEnv<E>> {
        let envs = (0..self.cfg.num_envs)
            .map(|_| make())
            .collect::<Result<Vec<_>>>()?;
        VecEnv::new(envs, self.cfg.parallel_envs)
    }

    /// Updates the observation statistics with `raw` (if `update`) and writes the normalised
    /// observation into `cur_obs[off..]` (Gymnasium `NormalizeObservation` + clip).
    fn push_obs(&mut self, raw: &[f32], update: bool, off: usize) {
        if update && self.cfg.normalize_obs {
            self.obs_rms.update(raw);
        }
        let out = &mut self.cur_obs[off..off + raw.len()];
        if self.cfg.normalize_obs {
            self.obs_rms.normalize(raw, self.cfg.clip_obs_reward, out);
        } else {
            out.copy_from_slice(raw);
        }
    }

    /// Collects one rollout of `num_steps` steps from every env copy.
    pub fn collect<E: Env>(&mut self, venv: &mut VecEnv<E>) -> Result<()> {
        let n = self.cfg.num_envs;
        vt_nets::check_len("vec env copies", venv.len(), 1, n)?;
        let (od, ad) = (self.spec.obs_dim, self.spec.action_space.dim());
        if !self.started {
            venv.reset(self.cfg.seed.wrapping_mul(1_000_003))?;
            for e in 0..n {
                self.push_obs(venv.obs(e), true, e * od);
            }
            self.started = true;
        }
        let mut vals = vec![0.0f32; n];
        let mut mu = vec![0.0f32; n * ad];
        let mut env_act = vec![0.0f32; n * ad];
        let mut v1 = [0.0f32];
        let mut lp1 = [0.0f32];
        let mut std = vec![0.0f32; ad];
        self.policy.log_std_into(&mut std)?;
        std.iter_mut().for_each(|l| *l = l.exp());
        for t in 0..self.cfg.num_steps {
            let base = t * n;
            self.buf.obs[base * od..(base + n) * od].copy_from_slice(&self.cur_obs);
            self.value.forward_into(&self.cur_obs, n, &mut vals)?;
            self.policy.forward_into(&self.cur_obs, n, &mut mu)?;
            for e in 0..n {
                let i = base + e;
                for k in 0..ad {
                    let z: f32 = self.rng.sample(StandardNormal);
                    let a = mu[e * ad + k] + std[k] * z;
                    self.buf.actions[i * ad + k] = a;
                    env_act[e * ad + k] = a.clamp(
                        self.spec.action_space.low[k],
                        self.spec.action_space.high[k],
                    );
                }
                self.policy.log_prob_of_mean(
                    &mu[e * ad..(e + 1) * ad],
                    &self.buf.actions[i * ad..(i + 1) * ad],
                    1,
                    &mut lp1,
                )?;
                self.buf.log_probs[i] = lp1[0];
                self.buf.values[i] = vals[e];
                self.buf.timestep[i] = venv.episode_len(e) as u32;
                if t > 0 && !self.buf.episode_end[i - n] {
                    self.buf.next_values[i - n] = vals[e];
                }
            }
            venv.step(&env_act)?;
            self.env_steps += n as u64;
            for e in 0..n {
                let i = base + e;
                let (r, te, tr) = (venv.reward(e), venv.terminated(e), venv.truncated(e));
                let mut rs = r;
                if self.cfg.normalize_reward {
                    self.returns[e] =
                        self.returns[e] * self.cfg.gamma as f64 * if te { 0.0 } else { 1.0 }
                            + r as f64;
                    self.ret_rms.update(&[self.returns[e] as f32]);
                    rs = ((r as f64 / (self.ret_rms.var[0] + 1e-8).sqrt()) as f32)
                        .clamp(-self.cfg.clip_obs_reward, self.cfg.clip_obs_reward);
                }
                self.buf.rewards[i] = rs;
                self.buf.terminated[i] = te;
                self.buf.episode_end[i] = te || tr;
                self.buf.next_values[i] = 0.0;
                if tr && !te {
                    let mut o = std::mem::take(&mut self.tmp);
                    o.resize(od, 0.0);
                    if self.cfg.normalize_obs {
                        self.obs_rms
                            .normalize(venv.final_obs(e), self.cfg.clip_obs_reward, &mut o);
                    } else {
                        o.copy_from_slice(venv.final_obs(e));
                    }
                    let r = self.value.act(&o, &mut v1);
                    self.tmp = o;
                    r?;
                    self.buf.next_values[i] = v1[0];
                }
                self.push_obs(venv.obs(e), true, e * od);
            }
        }
        self.value.forward_into(&self.cur_obs, n, &mut vals)?;
        let last = (self.cfg.num_steps - 1) * n;
        for e in 0..n {
            if !self.buf.episode_end[last + e] {
                self.buf.next_values[last + e] = vals[e];
            }
        }
        Ok(())
    }

    /// The PPO update on the collected rollout.
    pub fn update(&mut self) -> Result<UpdateStats> {
        let cfg = self.cfg.clone();
        self.buf.compute_gae(cfg.gamma, cfg.gae_lambda)?;
        let batch = self.buf.len();
        let iters_total = (cfg.total_timesteps / batch as u64).max(1);
        if cfg.anneal_lr {
            let frac = (1.0 - self.iterations as f64 / iters_total as f64).max(0.0) as f32;
            let lr = frac * cfg.learning_rate;
            self.opt_policy.set_lr(lr as f64);
            self.opt_value.set_lr(lr as f64);
        }
        self.iterations += 1;
        let (od, ad) = (self.spec.obs_dim, self.spec.action_space.dim());
        let m = batch / cfg.num_minibatches;
        let mut perm: Vec<usize> = (0..batch).collect();
        let (mut obs, mut act) = (vec![0.0f32; m * od], vec![0.0f32; m * ad]);
        let (mut logp, mut dlogp) = (vec![0.0f32; m], vec![0.0f32; m]);
        let (mut v, mut dv) = (vec![0.0f32; m], vec![0.0f32; m]);
        let mut adv = vec![0.0f32; m];
        // The demonstrations' minibatches, seeded per update (resume-safe without a checkpoint
        // field).
        let mut demo_rng = ChaCha8Rng::seed_from_u64(
            cfg.seed ^ 0x64656d6f ^ self.iterations.wrapping_mul(0x9e37_79b9_7f4a_7c15),
        );
        let (mut pg_sum, mut v_sum, mut kl_sum, mut clipfrac, mut count) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
        'epochs: for _ in 0..cfg.update_epochs {
            for i in (1..batch).rev() {
                let j = self.rng.gen_range(0..=i);
                perm.swap(i, j);
            }
            for mb in perm.chunks(m) {
                for (r, &i) in mb.iter().enumerate() {
                    obs[r * od..(r + 1) * od].copy_from_slice(&self.buf.obs[i * od..(i + 1) * od]);
                    act[r * ad..(r + 1) * ad]
                        .copy_from_slice(&self.buf.actions[i * ad..(i + 1) * ad]);
                    adv[r] = self.buf.advantages[i];
                }
                if cfg.norm_adv && m > 1 {
                    let mean = adv.iter().map(|x| *x as f64).sum::<f64>() / m as f64;
                    let var = adv.iter().map(|x| (*x as f64 - mean).powi(2)).sum::<f64>()
                        / (m - 1) as f64;
                    let sd = var.sqrt();
                    for a in adv.iter_mut() {
                        *a = ((*a as f64 - mean) / (sd + 1e-8)) as f32;
                    }
                }
                self.policy.log_prob_train(&obs, &act, m, &mut logp)?;
                let mut kl = 0.0f64;
                for (r, &i) in mb.iter().enumerate() {
                    let logratio = logp[r] - self.buf.log_probs[i];
                    let ratio = logratio.exp();
                    kl += ((ratio - 1.0) - logratio) as f64;
                    let lo = 1.0 - cfg.clip_coef;
                    let hi = 1.0 + cfg.clip_coef;
                    let l1 = -adv[r] * ratio;
                    let l2 = -adv[r] * ratio.clamp(lo, hi);
                    pg_sum += l1.max(l2) as f64 / m as f64;
                    let in_range = ratio > lo && ratio < hi;
                    if !in_range {
                        clipfrac += 1.0;
                    }
                    dlogp[r] = if l1 >= l2 || in_range {
                        -adv[r] * ratio / m as f32
                    } else {
                        0.0
                    };
                }
                kl /= m as f64;
                kl_sum += kl;
                self.policy
                    .log_prob_backward(&act, &dlogp, &mut self.policy_grad)?;
                if let Some(d) = &self.demos {
                    // DAPG: weight · mean(−log π) over m demonstrations, scaled by their share
                    // of the samples as mjrl's `sample_coef`.
                    let w = cfg.dapg.weight(self.iterations - 1) * d.len() as f32 / batch as f32;
                    let (x, a, lp) = &mut self.demo_mb;
                    add_demo_minibatch_gradient(
                        &mut self.policy,
                        d,
                        w,
                        m,
                        &mut demo_rng,
                        x,
                        a,
                        lp,
                        &mut self.policy_grad,
                    )?;
                }
                if cfg.ent_coef != 0.0 {
                    self.policy
                        .entropy_grad(-cfg.ent_coef, &mut self.policy_grad)?;
                }
                self.value.forward_train(&obs, m, &mut v)?;
                let mut vl = 0.0f64;
                for (r, &i) in mb.iter().enumerate() {
                    let ret = self.buf.returns[i];
                    let unc = (v[r] - ret).powi(2);
                    let scale = 0.5 * cfg.vf_coef / m as f32;
                    if cfg.clip_vloss {
                        let old = self.buf.values[i];
                        let dvc = (v[r] - old).clamp(-cfg.clip_coef, cfg.clip_coef);
                        let vc = old + dvc;
                        let clipped = (vc - ret).powi(2);
                        vl += unc.max(clipped) as f64;
                        let inside = (v[r] - old).abs() < cfg.clip_coef;
                        dv[r] = if unc >= clipped || inside {
                            scale * 2.0 * (v[r] - ret)
                        } else {
                            0.0
                        };
                    } else {
                        vl += unc as f64;
                        dv[r] = scale * 2.0 * (v[r] - ret);
                    }
                }
                v_sum += 0.5 * vl / m as f64;
                self.value.backward(&dv, Some(&mut self.value_grad), None)?;
                // Joint clip over all parameters (CleanRL clips agent.parameters() together).
                let max = if cfg.max_grad_norm > 0.0 {
                    cfg.max_grad_norm as f64
                } else {
                    f64::INFINITY
                };
                let norm = clip_grad_norm(&mut [&mut self.policy_grad, &mut self.value_grad], max);
                if !norm.is_finite() {
                    return Err(MarlError::NonFinite {
                        algo: "ppo",
                        what: "gradient",
                        update: self.iterations,
                    });
                }
                self.opt_policy
                    .step(self.policy.params_mut(), &self.policy_grad)?;
                self.opt_value
                    .step(self.value.params_mut(), &self.value_grad)?;
                self.policy_grad.fill(0.0);
                self.value_grad.fill(0.0);
                count += 1;
                if let Some(tk) = cfg.target_kl {
                    if kl > tk as f64 {
                        break 'epochs;
                    }
                }
            }
        }
        let c = count.max(1) as f64;
        Ok(UpdateStats {
            updates: self.iterations,
            values: vec![
                ("pg_loss", (pg_sum / c) as f32),
                ("v_loss", (v_sum / c) as f32),
                ("approx_kl", (kl_sum / c) as f32),
                ("clipfrac", (clipfrac / (c * m as f64)) as f32),
                ("std", self.policy.log_std()[0].exp()),
            ],
        })
    }
}

impl Agent for Ppo {
    fn obs_dim(&self) -> usize {
        self.spec.obs_dim
    }
    fn action_space(&self) -> &BoxSpace {
        &self.spec.action_space
    }
    fn act(&mut self, obs: &[f32], mode: Mode, action: &mut [f32]) -> Result<()> {
        vt_nets::check_len("obs", obs.len(), 1, self.spec.obs_dim)?;
        vt_nets::check_len("action", action.len(), 1, self.spec.action_space.dim())?;
        let mut o = std::mem::take(&mut self.tmp);
        o.resize(obs.len(), 0.0);
        if self.cfg.normalize_obs {
            self.obs_rms
                .normalize(obs, self.cfg.clip_obs_reward, &mut o);
        } else {
            o.copy_from_slice(obs);
        }
        let r = if mode == Mode::Explore {
            self.policy.sample(&o, &mut self.rng, action)
        } else {
            self.policy.act(&o, action)
        };
        self.tmp = o;
        r?;
        for (k, a) in action.iter_mut().enumerate() {
            *a = a.clamp(
                self.spec.action_space.low[k],
                self.spec.action_space.high[k],
            );
        }
        Ok(())
    }
}

impl Learner for Ppo {
    fn algo(&self) -> &'static str {
        "ppo"
    }
    fn env_steps(&self) -> u64 {
        self.env_steps
    }
    fn save(&self, path: &Path, _include_replay: bool) -> Result<()> {
        let mut c = Checkpoint::new("ppo");
        c.put_config(&self.cfg)?;
        let (theta, off) = (
            self.policy.params().as_slice(),
            self.policy.log_std_offset(),
        );
        c.put("policy.mean", &theta[..off]);
        c.put("policy.log_std", &theta[off..]);
        c.put("value", self.value.params().as_slice());
        c.put_adam("adam.policy", &self.opt_policy);
        c.put_adam("adam.value", &self.opt_value);
        // f64 statistics as exact decimal text (`Display` round-trips): an f32 tensor would
        // round them, and a resumed run would normalise observations differently.
        let f = |v: &[f64]| {
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(",")
        };
        c.put_meta("obs_rms.mean", f(&self.obs_rms.mean));
        c.put_meta("obs_rms.var", f(&self.obs_rms.var));
        c.put_meta("obs_rms.count", self.obs_rms.count);
        c.put_meta(
            "ret_rms",
            format!(
                "{}:{}:{}",
                self.ret_rms.mean[0], self.ret_rms.var[0], self.ret_rms.count
            ),
        );
        c.put_rng("rng", &self.rng);
        c.put_meta("env_steps", self.env_steps);
        c.put_meta("iterations", self.iterations);
        c.save(path)
    }
    fn load(&mut self, path: &Path) -> Result<()> {
        let c = Checkpoint::load(path, "ppo")?;
        let off = self.policy.log_std_offset();
        let ad = self.policy.num_params() - off;
        let mut theta = c.get("policy.mean", off)?.to_vec();
        theta.extend_from_slice(c.get("policy.log_std", ad)?);
        c.get("value", self.value.num_params())?;
        c.get("adam.policy.m", theta.len())?;
        c.get("adam.value.m", self.value.num_params())?;
        self.policy.params_mut().set(&theta)?;
        c.get_params("value", self.value.as_mut())?;
        c.get_adam("adam.policy", &mut self.opt_policy)?;
        c.get_adam("adam.value", &mut self.opt_value)?;
        self.policy_grad.fill(0.0);
        self.value_grad.fill(0.0);
        let od = self.spec.obs_dim;
        let f64s = |key: &str| -> Result<Vec<f64>> {
            let text = c.meta(key)?;
            let v: Vec<f64> = text.split(',').filter_map(|p| p.parse().ok()).collect();
            if v.len() != od {
                return Err(MarlError::Checkpoint {
                    path: path.to_path_buf(),
                    element: key.into(),
                    problem: format!("{} values, the learner needs {od}", v.len()),
                });
            }
            Ok(v)
        };
        self.obs_rms.mean = f64s("obs_rms.mean")?;
        self.obs_rms.var = f64s("obs_rms.var")?;
        self.obs_rms.count = c.meta_parse("obs_rms.count")?;
        let rr = c.meta("ret_rms")?.to_string();
        let parts: Vec<f64> = rr.split(':').filter_map(|p| p.parse().ok()).collect();
        if parts.len() != 3 {
            return Err(MarlError::Checkpoint {
                path: path.to_path_buf(),
                element: "ret_rms".into(),
                problem: format!("bad value `{rr}`"),
            });
        }
        self.ret_rms.mean[0] = parts[0];
        self.ret_rms.var[0] = parts[1];
        self.ret_rms.count = parts[2];
        self.rng = c.get_rng("rng")?;
        self.env_steps = c.meta_parse("env_steps")?;
        self.iterations = c.meta_parse("iterations")?;
        Ok(())
    }
}

/// The PPO preset used on Pendulum by `learn-check`, see [`pendulum_preset`].
pub fn pendulum_preset(seed: u64, budget: u64) -> PpoConfig {
    PpoConfig {
        total_timesteps: budget,
        seed,
        ..PpoConfig::default()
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
    let mut ppo = Ppo::new(pendulum_preset(seed, budget), eval_env.spec())?;
    let mut venv = ppo.make_vec_env(make)?;
    let mut next_eval = eval_every;
    let mut stats = None;
    let batch = (ppo.cfg.num_envs * ppo.cfg.num_steps) as u64;
    while ppo.env_steps + batch <= budget {
        ppo.collect(&mut venv)?;
        stats = Some(ppo.update()?);
        let done: Vec<(f64, usize)> = venv.drain_completed();
        if eval_every > 0 && ppo.env_steps >= next_eval {
            next_eval += eval_every;
            let e = crate::runner::evaluate(&mut eval_env, &mut ppo, 10)?;
            let train = done.iter().map(|d| d.0).sum::<f64>() / done.len().max(1) as f64;
            on_point(
                &crate::runner::CurvePoint {
                    env_steps: ppo.env_steps,
                    eval_return: e.mean_return,
                    train_return: train,
                },
                stats.as_ref(),
            );
        }
    }
    let _ = stats;
    let e = crate::runner::evaluate(&mut eval_env, &mut ppo, 100)?;
    let ten = e.returns[..10].iter().sum::<f64>() / 10.0;
    Ok((ten, e.mean_return, ppo.env_steps))
}
