//! Training and evaluation loops that drive the learners on any environment implementing this
//! crate's env traits — the entry points vt-tasks uses for the hand.
//!
//! Episode `k` of a run is reset with seed `episode_seed(run_seed, k)`, so a run resumed from a
//! checkpoint taken at an episode boundary continues bit for bit.

use crate::agent::{Learner, Mode, MultiAgent, UpdateStats};
use crate::env::{action_buffers, obs_buffers, ParallelEnv};
use crate::error::Result;
use crate::maddpg::{Maddpg, Transition};

/// Seed of training episode `k` of a run seeded with `seed` (SplitMix64 of the pair).
pub fn episode_seed(seed: u64, k: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(k)
        .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of evaluation episode `k`: fixed and shared by all algorithms so their evaluations are
/// on the same start states (default base 1 000 000, far from training seeds).
pub fn eval_seed(k: u64) -> u64 {
    1_000_000 + k
}

/// Result of an evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalResult {
    /// Mean over episodes of the team return (mean over agents of each agent's undiscounted
    /// episode return; for one agent simply its return).
    pub mean_return: f64,
    /// Each episode's team return.
    pub returns: Vec<f64>,
}

/// Runs `episodes` evaluation episodes (seeds [`eval_seed`]`(0..)`) with `Mode::Eval` actions.
pub fn evaluate_parallel<E: ParallelEnv + ?Sized, A: MultiAgent + ?Sized>(
    env: &mut E,
    agent: &mut A,
    episodes: usize,
) -> Result<EvalResult> {
    let spec = env.spec().clone();
    let n = spec.agents.len();
    let mut obs = obs_buffers(&spec);
    let mut acts = action_buffers(&spec);
    let mut rew = vec![0.0; n];
    let mut returns = Vec::with_capacity(episodes);
    for k in 0..episodes {
        env.reset(Some(eval_seed(k as u64)), &mut obs)?;
        let mut ret = 0.0f64;
        loop {
            agent.act_all(&obs, Mode::Eval, &mut acts)?;
            let s = env.step(&acts, &mut obs, &mut rew)?;
            ret += rew.iter().map(|r| *r as f64).sum::<f64>() / n as f64;
            if s.done() {
                break;
            }
        }
        returns.push(ret);
    }
    let mean_return = returns.iter().sum::<f64>() / episodes.max(1) as f64;
    Ok(EvalResult {
        mean_return,
        returns,
    })
}

/// A point of a learning curve.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePoint {
    /// Env steps consumed when it was taken.
    pub env_steps: u64,
    /// Evaluation mean return.
    pub eval_return: f64,
    /// Mean training-episode team return since the previous point.
    pub train_return: f64,
}

/// Off-policy training settings.
#[derive(Clone, Debug, PartialEq)]
pub struct OffPolicyRun {
    /// Stop once the learner has consumed this many env steps (checked at episode ends and every
    /// step; the run stops mid-episode if the budget is reached).
    pub total_env_steps: u64,
    /// Seed of the episode resets.
    pub seed: u64,
    /// Evaluate every this many env steps (0 = never).
    pub eval_every: u64,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
}

/// Trains a [`Maddpg`] learner (DDPG/TD3/MADDPG/MATD3) on `env`, evaluating on `eval_env`.
/// Resumable: a learner loaded from a checkpoint saved at an episode boundary continues with the
/// next episode's seed. `on_point` receives each curve point (learning-curve printing).
pub fn train_off_policy<E: ParallelEnv + ?Sized, V: ParallelEnv + ?Sized>(
    env: &mut E,
    eval_env: &mut V,
    learner: &mut Maddpg,
    run: &OffPolicyRun,
    on_point: &mut dyn FnMut(&CurvePoint, Option<&UpdateStats>),
) -> Result<Vec<CurvePoint>> {
    let spec = env.spec().clone();
    let n = spec.agents.len();
    let mut obs = obs_buffers(&spec);
    let mut next_obs = obs_buffers(&spec);
    let mut acts = action_buffers(&spec);
    let mut rew = vec![0.0; n];
    let mut state = vec![0.0; spec.state_dim];
    let mut next_state = vec![0.0; spec.state_dim];
    let mut curve = Vec::new();
    let mut last_stats = None;
    let (mut ep_sum, mut ep_count, mut ep_ret) = (0.0f64, 0usize, 0.0f64);
    let mut next_eval = match learner.env_steps().checked_div(run.eval_every) {
        Some(k) => (k + 1) * run.eval_every,
        None => u64::MAX,
    };
    'outer: while learner.env_steps() < run.total_env_steps {
        env.reset(Some(episode_seed(run.seed, learner.episodes())), &mut obs)?;
        env.state(&mut state);
        learner.episode_start();
        ep_ret = 0.0;
        loop {
            learner.act_all(&obs, Mode::Explore, &mut acts)?;
            let s = env.step(&acts, &mut next_obs, &mut rew)?;
            env.state(&mut next_state);
            ep_ret += rew.iter().map(|r| *r as f64).sum::<f64>() / n as f64;
            let stats = learner.observe(&Transition {
                obs: &obs,
                actions: &acts,
                rewards: &rew,
                next_obs: &next_obs,
                state: &state,
                next_state: &next_state,
                terminated: s.terminated,
                episode_end: s.done(),
                demo: false,
            })?;
            if stats.is_some() {
                last_stats = stats;
            }
            std::mem::swap(&mut obs, &mut next_obs);
            std::mem::swap(&mut state, &mut next_state);
            if s.done() {
                ep_sum += ep_ret;
                ep_count += 1;
            }
            if learner.env_steps() >= next_eval {
                next_eval += run.eval_every;
                let e = evaluate_parallel(eval_env, learner, run.eval_episodes)?;
                let p = CurvePoint {
                    env_steps: learner.env_steps(),
                    eval_return: e.mean_return,
                    train_return: if ep_count > 0 {
                        ep_sum / ep_count as f64
                    } else {
                        f64::NAN
                    },
                };
                on_point(&p, last_stats.as_ref());
                curve.push(p);
                ep_sum = 0.0;
                ep_count = 0;
            }
            if learner.env_steps() >= run.total_env_steps {
                break 'outer;
            }
            if s.done() {
                break;
            }
        }
    }
    let _ = ep_ret;
    Ok(curve)
}

/// Single-agent evaluation: `episodes` episodes (seeds [`eval_seed`]`(0..)`) in `Mode::Eval`.
pub fn evaluate<E: crate::env::Env + ?Sized, A: crate::agent::Agent + ?Sized>(
    env: &mut E,
    agent: &mut A,
    episodes: usize,
) -> Result<EvalResult> {
    let spec = env.spec().clone();
    let mut obs = vec![0.0; spec.obs_dim];
    let mut act = vec![0.0; spec.action_space.dim()];
    let mut returns = Vec::with_capacity(episodes);
    for k in 0..episodes {
        env.reset(Some(eval_seed(k as u64)), &mut obs)?;
        let mut ret = 0.0f64;
        loop {
            agent.act(&obs, Mode::Eval, &mut act)?;
            let s = env.step(&act, &mut obs)?;
            ret += s.reward as f64;
            if s.done() {
                break;
            }
        }
        returns.push(ret);
    }
    Ok(EvalResult {
        mean_return: returns.iter().sum::<f64>() / episodes.max(1) as f64,
        returns,
    })
}

struct VecSlot {
    obs: Vec<Vec<f32>>,
    next_obs: Vec<Vec<f32>>,
    acts: Vec<Vec<f32>>,
    rew: Vec<f32>,
    state: Vec<f32>,
    next_state: Vec<f32>,
    live: bool,
    ep_ret: f64,
    last: Option<crate::env::ParallelStep>,
}

/// [`train_off_policy`] over several copies of a parallel env, stepped together on rayon's pool
/// (physics-heavy envs such as the hand: one world per thread). Each round, every copy acts
/// (decentralised actors, in copy order), all copies step in parallel, and their transitions are
/// fed to the learner in copy order, so the run is deterministic whatever the thread count.
/// Episode `k` started by the run (counted across copies in start order) resets with
/// `episode_seed(run.seed, k)`. Unlike the single-copy runner, a checkpoint does not capture the
/// copies' unfinished episodes, so resuming is not bit-for-bit; and Ornstein–Uhlenbeck noise state
/// is shared by the copies (prefer Gaussian noise here).
pub fn train_off_policy_vec<E: ParallelEnv, V: ParallelEnv + ?Sized>(
    envs: &mut [E],
    eval_env: &mut V,
    learner: &mut Maddpg,
    run: &OffPolicyRun,
    on_point: &mut dyn FnMut(&CurvePoint, Option<&UpdateStats>),
) -> Result<Vec<CurvePoint>> {
    use rayon::prelude::*;
    let Some(first) = envs.first() else {
        return Err(crate::error::bad_config(
            "train_off_policy_vec",
            "envs",
            0,
            "needs at least one env",
        ));
    };
    let spec = first.spec().clone();
    if envs.iter().any(|e| e.spec() != &spec) {
        return Err(crate::error::bad_config(
            "train_off_policy_vec",
            "envs",
            spec.name,
            "all copies must share one spec",
        ));
    }
    let n = spec.agents.len();
    let mut slots: Vec<VecSlot> = envs
        .iter()
        .map(|_| VecSlot {
            obs: obs_buffers(&spec),
            next_obs: obs_buffers(&spec),
            acts: action_buffers(&spec),
            rew: vec![0.0; n],
            state: vec![0.0; spec.state_dim],
            next_state: vec![0.0; spec.state_dim],
            live: false,
            ep_ret: 0.0,
            last: None,
        })
        .collect();
    let mut episode = learner.episodes();
    let mut curve = Vec::new();
    let mut last_stats = None;
    let (mut ep_sum, mut ep_count) = (0.0f64, 0usize);
    let mut next_eval = match learner.env_steps().checked_div(run.eval_every) {
        Some(k) => (k + 1) * run.eval_every,
        None => u64::MAX,
    };
    while learner.env_steps() < run.total_env_steps {
        for (env, s) in envs.iter_mut().zip(slots.iter_mut()) {
            if !s.live {
                env.reset(Some(episode_seed(run.seed, episode)), &mut s.obs)?;
                env.state(&mut s.state);
                episode += 1;
                s.live = true;
                s.ep_ret = 0.0;
            }
            learner.act_all(&s.obs, Mode::Explore, &mut s.acts)?;
        }
        envs.par_iter_mut()
            .zip(slots.par_iter_mut())
            .try_for_each(|(env, s)| -> Result<()> {
                let st = env.step(&s.acts, &mut s.next_obs, &mut s.rew)?;
                env.state(&mut s.next_state);
                s.last = Some(st);
                Ok(())
            })?;
        for s in slots.iter_mut() {
            let st = s.last.take().expect("stepped above");
            s.ep_ret += s.rew.iter().map(|r| *r as f64).sum::<f64>() / n as f64;
            let stats = learner.observe(&Transition {
                obs: &s.obs,
                actions: &s.acts,
                rewards: &s.rew,
                next_obs: &s.next_obs,
                state: &s.state,
                next_state: &s.next_state,
                terminated: st.terminated,
                episode_end: st.done(),
                demo: false,
            })?;
            if stats.is_some() {
                last_stats = stats;
            }
            std::mem::swap(&mut s.obs, &mut s.next_obs);
            std::mem::swap(&mut s.state, &mut s.next_state);
            if st.done() {
                s.live = false;
                ep_sum += s.ep_ret;
                ep_count += 1;
            }
            if learner.env_steps() >= next_eval {
                next_eval += run.eval_every;
                let e = evaluate_parallel(eval_env, learner, run.eval_episodes)?;
                let p = CurvePoint {
                    env_steps: learner.env_steps(),
                    eval_return: e.mean_return,
                    train_return: if ep_count > 0 {
                        ep_sum / ep_count as f64
                    } else {
                        f64::NAN
                    },
                };
                on_point(&p, last_stats.as_ref());
                curve.push(p);
                ep_sum = 0.0;
                ep_count = 0;
            }
            if learner.env_steps() >= run.total_env_steps {
                break;
            }
        }
    }
    Ok(curve)
}
