//! API conformance checkers (the counterpart of Gymnasium's `check_env` and PettingZoo's
//! `parallel_api_test`), shipped as library code so every environment — including the hand tasks in
//! vt-tasks — is run through the same checks in its tests.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::{action_buffers, obs_buffers, BoxSpace, Env, ParallelEnv};
use crate::error::{MarlError, Result};

/// What a checker exercised.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CheckReport {
    /// Episodes run to completion.
    pub episodes: usize,
    /// Steps taken in total.
    pub steps: usize,
}

/// (action, obs, reward, terminated, truncated) of one recorded step.
type Recorded = (Vec<f32>, Vec<f32>, f32, bool, bool);
/// (actions, obs, rewards, state, terminated, truncated) of one recorded parallel step.
type RecordedParallel = (Vec<Vec<f32>>, Vec<Vec<f32>>, Vec<f32>, Vec<f32>, bool, bool);

fn fail(env: &str, problem: impl Into<String>) -> MarlError {
    MarlError::Conformance {
        env: env.to_string(),
        problem: problem.into(),
    }
}

fn check_space(env: &str, what: &str, s: &BoxSpace) -> Result<()> {
    if s.low.len() != s.high.len() || s.low.is_empty() {
        return Err(fail(
            env,
            format!(
                "{what}: low/high lengths {} / {}",
                s.low.len(),
                s.high.len()
            ),
        ));
    }
    for (i, (l, h)) in s.low.iter().zip(&s.high).enumerate() {
        if !(l.is_finite() && h.is_finite() && l <= h) {
            return Err(fail(env, format!("{what}: bounds [{l}, {h}] at index {i}")));
        }
    }
    Ok(())
}

fn sample(space: &BoxSpace, rng: &mut ChaCha8Rng, out: &mut [f32]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = if space.low[i] < space.high[i] {
            rng.gen_range(space.low[i]..=space.high[i])
        } else {
            space.low[i]
        };
    }
}

fn all_finite(x: &[f32]) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// Runs a single-agent env through the API contract with seeded uniform random actions:
/// spaces well formed; `reset(Some(seed))` reproducible; observations and rewards finite and of the
/// declared size; `truncated` set exactly at the time limit (unless terminated first) and never
/// together with `terminated`; stepping a finished episode, a wrong-length or a non-finite action
/// is an error, not a panic; the same seed and actions replay the same trajectory bit for bit.
/// Runs at least one full episode and at least `min_steps` steps.
pub fn check_env<E: Env + ?Sized>(env: &mut E, seed: u64, min_steps: usize) -> Result<CheckReport> {
    let spec = env.spec().clone();
    let name = spec.name.clone();
    if spec.obs_dim == 0 {
        return Err(fail(&name, "obs_dim is 0"));
    }
    check_space(&name, "action_space", &spec.action_space)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut obs = vec![0.0; spec.obs_dim];
    let mut obs2 = vec![0.0; spec.obs_dim];
    let mut act = vec![0.0; spec.action_space.dim()];
    // Reset reproducibility.
    env.reset(Some(seed), &mut obs)?;
    env.reset(Some(seed), &mut obs2)?;
    if obs
        .iter()
        .zip(&obs2)
        .any(|(a, b)| a.to_bits() != b.to_bits())
    {
        return Err(fail(
            &name,
            "reset(Some(seed)) twice gave different observations",
        ));
    }
    if !all_finite(&obs) {
        return Err(fail(&name, format!("non-finite reset observation {obs:?}")));
    }
    // Bad actions are errors.
    let wrong = vec![0.0; spec.action_space.dim() + 1];
    if env.step(&wrong, &mut obs2).is_ok() {
        return Err(fail(&name, "a wrong-length action was accepted"));
    }
    let mut nan = act.clone();
    nan[0] = f32::NAN;
    if env.step(&nan, &mut obs2).is_ok() {
        return Err(fail(&name, "a NaN action was accepted"));
    }
    // Random episodes, recorded for replay.
    let (mut steps, mut episodes) = (0usize, 0usize);
    let mut record: Vec<Recorded> = Vec::new();
    env.reset(Some(seed), &mut obs)?;
    let mut t = 0usize;
    let max_steps = min_steps.max(spec.max_episode_steps.unwrap_or(min_steps)) * 4 + 10;
    while steps < min_steps || episodes == 0 {
        if steps > max_steps {
            return Err(fail(
                &name,
                format!("no episode ended within {steps} steps"),
            ));
        }
        sample(&spec.action_space, &mut rng, &mut act);
        let s = env.step(&act, &mut obs)?;
        steps += 1;
        t += 1;
        if !all_finite(&obs) || !s.reward.is_finite() {
            return Err(fail(
                &name,
                format!("non-finite obs {obs:?} or reward {} at step {t}", s.reward),
            ));
        }
        if s.terminated && s.truncated {
            return Err(fail(
                &name,
                format!("terminated and truncated both set at step {t}"),
            ));
        }
        if let Some(limit) = spec.max_episode_steps {
            if s.truncated && t != limit {
                return Err(fail(
                    &name,
                    format!("truncated at step {t}, time limit is {limit}"),
                ));
            }
            if t == limit && !s.done() {
                return Err(fail(
                    &name,
                    format!("episode not over at the time limit {limit}"),
                ));
            }
        }
        if episodes == 0 {
            record.push((
                act.clone(),
                obs.clone(),
                s.reward,
                s.terminated,
                s.truncated,
            ));
        }
        if s.done() {
            episodes += 1;
            if env.step(&act, &mut obs2).is_ok() {
                return Err(fail(&name, "step() after the episode ended was accepted"));
            }
            env.reset(None, &mut obs)?;
            t = 0;
        }
    }
    // Replay the first episode.
    env.reset(Some(seed), &mut obs)?;
    for (k, (a, o, r, te, tr)) in record.iter().enumerate() {
        let s = env.step(a, &mut obs)?;
        let same = obs.iter().zip(o).all(|(x, y)| x.to_bits() == y.to_bits())
            && s.reward.to_bits() == r.to_bits()
            && s.terminated == *te
            && s.truncated == *tr;
        if !same {
            return Err(fail(
                &name,
                format!(
                    "replay with the same seed and actions diverged at step {}",
                    k + 1
                ),
            ));
        }
    }
    Ok(CheckReport { episodes, steps })
}

/// The parallel-env counterpart of [`check_env`]; additionally checks agent names are unique, every
/// agent's observation has its own declared size, `state()` has `state_dim` finite entries and the
/// per-agent rewards are finite, and that a wrong number of actions is an error.
pub fn check_parallel_env<E: ParallelEnv + ?Sized>(
    env: &mut E,
    seed: u64,
    min_steps: usize,
) -> Result<CheckReport> {
    let spec = env.spec().clone();
    let name = spec.name.clone();
    let n = spec.agents.len();
    if n == 0 {
        return Err(fail(&name, "no agents"));
    }
    for (i, a) in spec.agents.iter().enumerate() {
        if a.obs_dim == 0 {
            return Err(fail(&name, format!("agent `{}` has obs_dim 0", a.name)));
        }
        check_space(
            &name,
            &format!("agent `{}` action_space", a.name),
            &a.action_space,
        )?;
        if spec.agents[..i].iter().any(|b| b.name == a.name) {
            return Err(fail(&name, format!("duplicate agent name `{}`", a.name)));
        }
    }
    if spec.state_dim == 0 {
        return Err(fail(&name, "state_dim is 0"));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut obs = obs_buffers(&spec);
    let mut obs2 = obs_buffers(&spec);
    let mut acts = action_buffers(&spec);
    let mut rew = vec![0.0; n];
    let mut state = vec![0.0; spec.state_dim];
    let mut state2 = vec![0.0; spec.state_dim];
    env.reset(Some(seed), &mut obs)?;
    env.state(&mut state);
    env.reset(Some(seed), &mut obs2)?;
    env.state(&mut state2);
    let bits_eq = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    if !obs.iter().zip(&obs2).all(|(a, b)| bits_eq(a, b)) || !bits_eq(&state, &state2) {
        return Err(fail(
            &name,
            "reset(Some(seed)) twice gave different observations or state",
        ));
    }
    if acts.len() > 1 && env.step(&acts[..n - 1], &mut obs2, &mut rew).is_ok() {
        return Err(fail(&name, "a wrong number of actions was accepted"));
    }
    let mut nan = acts.clone();
    nan[n - 1][0] = f32::NAN;
    if env.step(&nan, &mut obs2, &mut rew).is_ok() {
        return Err(fail(&name, "a NaN action was accepted"));
    }
    let mut bad_len = acts.clone();
    bad_len[0].push(0.0);
    if env.step(&bad_len, &mut obs2, &mut rew).is_ok() {
        return Err(fail(&name, "a wrong-length agent action was accepted"));
    }
    let (mut steps, mut episodes) = (0usize, 0usize);
    let mut record: Vec<RecordedParallel> = Vec::new();
    env.reset(Some(seed), &mut obs)?;
    let mut t = 0;
    let max_steps = min_steps.max(spec.max_episode_steps.unwrap_or(min_steps)) * 4 + 10;
    while steps < min_steps || episodes == 0 {
        if steps > max_steps {
            return Err(fail(
                &name,
                format!("no episode ended within {steps} steps"),
            ));
        }
        for (a, s) in acts.iter_mut().zip(&spec.agents) {
            sample(&s.action_space, &mut rng, a);
        }
        let s = env.step(&acts, &mut obs, &mut rew)?;
        env.state(&mut state);
        steps += 1;
        t += 1;
        for (i, o) in obs.iter().enumerate() {
            if o.len() != spec.agents[i].obs_dim {
                return Err(fail(&name, format!("agent {i} obs resized to {}", o.len())));
            }
            if !all_finite(o) || !rew[i].is_finite() {
                return Err(fail(
                    &name,
                    format!("agent {i}: non-finite obs or reward at step {t}"),
                ));
            }
        }
        if !all_finite(&state) {
            return Err(fail(&name, format!("non-finite state at step {t}")));
        }
        if s.terminated && s.truncated {
            return Err(fail(
                &name,
                format!("terminated and truncated both set at step {t}"),
            ));
        }
        if let Some(limit) = spec.max_episode_steps {
            if s.truncated && t != limit {
                return Err(fail(
                    &name,
                    format!("truncated at step {t}, time limit is {limit}"),
                ));
            }
            if t == limit && !s.done() {
                return Err(fail(
                    &name,
                    format!("episode not over at the time limit {limit}"),
                ));
            }
        }
        if episodes == 0 {
            record.push((
                acts.clone(),
                obs.clone(),
                rew.clone(),
                state.clone(),
                s.terminated,
                s.truncated,
            ));
        }
        if s.done() {
            episodes += 1;
            if env.step(&acts, &mut obs2, &mut rew).is_ok() {
                return Err(fail(&name, "step() after the episode ended was accepted"));
            }
            env.reset(None, &mut obs)?;
            t = 0;
        }
    }
    env.reset(Some(seed), &mut obs)?;
    for (k, (a, o, r, st, te, tr)) in record.iter().enumerate() {
        let s = env.step(a, &mut obs, &mut rew)?;
        env.state(&mut state);
        let same = obs.iter().zip(o).all(|(x, y)| bits_eq(x, y))
            && bits_eq(&rew, r)
            && bits_eq(&state, st)
            && s.terminated == *te
            && s.truncated == *tr;
        if !same {
            return Err(fail(
                &name,
                format!(
                    "replay with the same seed and actions diverged at step {}",
                    k + 1
                ),
            ));
        }
    }
    Ok(CheckReport { episodes, steps })
}
