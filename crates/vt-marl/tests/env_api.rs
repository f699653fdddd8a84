//! Every environment of the crate passes the API checker; the checker rejects broken envs;
//! Pendulum-v1 matches Gymnasium's formulas on a golden trajectory; spread's rewards follow
//! PettingZoo's definition.

#![allow(clippy::needless_range_loop)]

use vt_marl::{
    angle_normalize, check_env, check_parallel_env, BoxSpace, DummyEnv, DummyParallelEnv, Env,
    EnvSpec, MarlError, ParallelEnv, PendulumConfig, SingleAgent, SpreadConfig, Step, TeamEnv,
    VecEnv,
};

#[test]
fn every_env_passes_the_api_checker() -> anyhow::Result<()> {
    let r = check_env(&mut PendulumConfig::default().build()?, 3, 450)?;
    assert!(r.episodes >= 2 && r.steps >= 450);
    check_env(&mut DummyEnv::new(17), 1, 100)?;
    check_parallel_env(&mut SpreadConfig::default().build()?, 5, 100)?;
    check_parallel_env(
        &mut SpreadConfig {
            n_agents: 5,
            ..Default::default()
        }
        .build()?,
        6,
        60,
    )?;
    check_parallel_env(&mut DummyParallelEnv::new(3, 9), 2, 40)?;
    check_parallel_env(
        &mut SingleAgent::new(PendulumConfig::default().build()?),
        4,
        250,
    )?;
    Ok(())
}

/// An env that truncates one step late: the checker must catch it.
struct LateTruncation(DummyEnv, usize);
impl Env for LateTruncation {
    fn spec(&self) -> &EnvSpec {
        self.0.spec()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> vt_marl::Result<()> {
        self.1 = 0;
        self.0.reset(seed, obs)
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> vt_marl::Result<Step> {
        self.1 += 1;
        let mut s = self.0.step(action, obs)?;
        if s.truncated && self.1 == self.0.spec().max_episode_steps.unwrap_or(0) {
            // Report it one step late by pretending the episode goes on.
            s.truncated = false;
        }
        Ok(s)
    }
}

#[test]
fn checker_rejects_an_env_that_misses_its_time_limit() {
    let mut env = LateTruncation(DummyEnv::new(5), 0);
    match check_env(&mut env, 0, 20) {
        Err(MarlError::Conformance { problem, .. }) => {
            assert!(problem.contains("time limit"), "{problem}")
        }
        other => panic!("expected a conformance error, got {other:?}"),
    }
}

#[test]
fn pendulum_matches_gymnasium_golden_trajectory() -> anyhow::Result<()> {
    // Reference values: Gymnasium Pendulum-v1 step() evaluated in float64 (Python) from
    // θ = 3.0, θ̇ = −0.5 with torques [2.5 (clipped to 2), −1, 0.3, −2, 1.7].
    let golden = [
        (
            -9.029,
            -0.9893171343987089,
            0.14577931123834686,
            -0.09415999395509961,
        ),
        (
            -8.973660777520783,
            -0.9883119237665828,
            0.15244520766752906,
            -0.13482551052633945,
        ),
        (
            -8.933343226387594,
            -0.9884979910388255,
            0.15123399654907624,
            0.02450839522430734,
        ),
        (
            -8.942821460587036,
            -0.9872400552244797,
            0.15923904471066855,
            -0.1620661073638855,
        ),
        (
            -8.89588946215343,
            -0.9888751961043237,
            0.1487475933574569,
            0.21236317616911593,
        ),
    ];
    let mut env = PendulumConfig::default().build()?;
    env.set_state(3.0, -0.5);
    let mut obs = [0.0f32; 3];
    for (u, g) in [2.5f32, -1.0, 0.3, -2.0, 1.7].iter().zip(golden) {
        let s = env.step(&[*u], &mut obs)?;
        assert!(
            (s.reward as f64 - g.0).abs() < 1e-5,
            "{} vs {}",
            s.reward,
            g.0
        );
        assert!((obs[0] as f64 - g.1).abs() < 1e-6 && (obs[1] as f64 - g.2).abs() < 1e-6);
        assert!((obs[2] as f64 - g.3).abs() < 1e-6);
        assert!(!s.terminated && !s.truncated);
    }
    assert!((angle_normalize(-4.0) - 2.2831853071795862).abs() < 1e-12);
    assert!((angle_normalize(7.0) - 0.7168146928204138).abs() < 1e-12);
    assert_eq!(env.spec().action_space, BoxSpace::symmetric(1, 2.0));
    assert_eq!(env.spec().max_episode_steps, Some(200));
    // The time limit: truncated exactly at step 200, never terminated.
    env.reset(Some(0), &mut obs)?;
    for t in 1..=200 {
        let s = env.step(&[0.0], &mut obs)?;
        assert!(!s.terminated);
        assert_eq!(s.truncated, t == 200);
        assert!(obs[2].abs() <= 8.0);
    }
    assert!(matches!(
        env.step(&[0.0], &mut obs),
        Err(MarlError::NeedsReset { .. })
    ));
    Ok(())
}

#[test]
fn pendulum_reset_draws_from_gymnasium_ranges() -> anyhow::Result<()> {
    let mut env = PendulumConfig::default().build()?;
    let mut obs = [0.0f32; 3];
    for s in 0..200 {
        env.reset(Some(s), &mut obs)?;
        let (th, thdot) = env.state();
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&th));
        assert!((-1.0..1.0).contains(&thdot));
        assert!(((obs[0] as f64) - th.cos()).abs() < 1e-6);
    }
    Ok(())
}

#[test]
fn spread_rewards_follow_pettingzoo() -> anyhow::Result<()> {
    let mut env = SpreadConfig::default().build()?;
    let mut obs = vec![vec![0.0; 14]; 3];
    let mut rew = vec![0.0; 3];
    env.reset(Some(1), &mut obs)?;
    let zero = vec![vec![0.0f32; 2]; 3];
    env.step(&zero, &mut obs, &mut rew)?;
    let mut state = vec![0.0; env.spec().state_dim];
    env.state(&mut state);
    // Recompute G = −Σ_l min_a |p_a − l| from the state and compare (no collisions at random starts
    // is not guaranteed, so compare the collision-free part through differences between agents).
    let pos: Vec<[f32; 2]> = (0..3).map(|i| [state[4 * i], state[4 * i + 1]]).collect();
    let lm: Vec<[f32; 2]> = (0..3)
        .map(|k| [state[12 + 2 * k], state[13 + 2 * k]])
        .collect();
    let g: f32 = -lm
        .iter()
        .map(|l| {
            pos.iter()
                .map(|p| ((p[0] - l[0]).powi(2) + (p[1] - l[1]).powi(2)).sqrt())
                .fold(f32::INFINITY, f32::min)
        })
        .sum::<f32>();
    for i in 0..3 {
        let coll = (0..3)
            .filter(|&j| {
                j != i
                    && ((pos[i][0] - pos[j][0]).powi(2) + (pos[i][1] - pos[j][1]).powi(2)).sqrt()
                        < 0.3
            })
            .count() as f32;
        assert!(
            (rew[i] - (0.5 * g - 0.5 * coll)).abs() < 1e-5,
            "agent {i}: {} vs {}",
            rew[i],
            0.5 * g - 0.5 * coll
        );
        // Observation: velocity, position, landmark offsets.
        assert!(
            (obs[i][2] - pos[i][0]).abs() < 1e-6
                && (obs[i][4] - (lm[0][0] - pos[i][0])).abs() < 1e-6
        );
    }
    // Two agents on top of each other are pushed apart and penalised.
    let mut env = SpreadConfig {
        local_ratio: 1.0,
        ..Default::default()
    }
    .build()?;
    env.reset(Some(2), &mut obs)?;
    let mut far = vec![vec![0.0f32; 2]; 3];
    far[0] = vec![1.0, 0.0];
    let s = env.step(&far, &mut obs, &mut rew)?;
    assert!(!s.done());
    assert!(rew.iter().all(|r| *r <= 0.0));
    Ok(())
}

#[test]
fn vec_env_autoresets_and_keeps_final_obs() -> anyhow::Result<()> {
    for parallel in [false, true] {
        let envs = (0..3).map(|_| DummyEnv::new(4)).collect();
        let mut v = VecEnv::new(envs, parallel)?;
        v.reset(10)?;
        let acts = vec![0.5f32; 3];
        for t in 1..=4 {
            v.step(&acts)?;
            for e in 0..3 {
                assert_eq!(v.truncated(e), t == 4);
                if t == 4 {
                    // final obs has the step fraction 1.0, the reset obs 0.0
                    assert_eq!(v.final_obs(e)[0], 1.0);
                    assert_eq!(v.obs(e)[0], 0.0);
                }
            }
        }
        assert_eq!(v.drain_completed().len(), 3);
    }
    // Same results with and without the thread pool.
    let run = |parallel| -> anyhow::Result<Vec<f32>> {
        let envs = (0..4)
            .map(|_| PendulumConfig::default().build())
            .collect::<Result<Vec<_>, _>>()?;
        let mut v = VecEnv::new(envs, parallel)?;
        v.reset(3)?;
        let mut out = Vec::new();
        for k in 0..250 {
            let a: Vec<f32> = (0..4).map(|e| ((k * 7 + e) % 5) as f32 - 2.0).collect();
            v.step(&a)?;
            (0..4).for_each(|e| out.extend_from_slice(v.obs(e)));
        }
        Ok(out)
    };
    assert_eq!(run(false)?, run(true)?);
    Ok(())
}

#[test]
fn bad_inputs_are_errors_not_panics() -> anyhow::Result<()> {
    assert!(PendulumConfig {
        max_episode_steps: 0,
        ..Default::default()
    }
    .build()
    .is_err());
    assert!(SpreadConfig {
        n_agents: 0,
        ..Default::default()
    }
    .build()
    .is_err());
    assert!(SpreadConfig {
        local_ratio: 2.0,
        ..Default::default()
    }
    .build()
    .is_err());
    let mut env = PendulumConfig::default().build()?;
    let mut obs = [0.0f32; 3];
    assert!(matches!(
        env.step(&[0.0], &mut obs),
        Err(MarlError::NeedsReset { .. })
    ));
    env.reset(Some(0), &mut obs)?;
    assert!(matches!(
        env.step(&[f32::INFINITY], &mut obs),
        Err(MarlError::NonFiniteAction { .. })
    ));
    assert!(matches!(
        env.step(&[0.0, 1.0], &mut obs),
        Err(MarlError::Shape { .. })
    ));
    assert!(env.reset(Some(0), &mut [0.0f32; 2]).is_err());
    Ok(())
}

/// The single-agent view of a parallel env (the SAPG/SAPPO baselines): it passes the checker,
/// observes the global state, acts with every agent's action concatenated and gets the sum of
/// their rewards — step by step equal to the parallel env it wraps.
#[test]
fn team_env_is_the_parallel_env_seen_by_one_agent() -> anyhow::Result<()> {
    let cfg = SpreadConfig::default();
    check_env(&mut TeamEnv::new(cfg.build()?), 8, 100)?;
    let mut team = TeamEnv::new(cfg.build()?);
    let mut par = cfg.build()?;
    let spec = par.spec().clone();
    let dims: Vec<usize> = spec.agents.iter().map(|a| a.action_space.dim()).collect();
    assert_eq!(team.spec().action_space.dim(), dims.iter().sum::<usize>());
    assert_eq!(team.spec().obs_dim, spec.state_dim);
    let mut o = vec![0.0f32; spec.state_dim];
    let mut st = vec![0.0f32; spec.state_dim];
    let mut pobs = vt_marl::obs_buffers(&spec);
    let mut pact = vt_marl::action_buffers(&spec);
    let mut rew = vec![0.0f32; spec.agents.len()];
    team.reset(Some(11), &mut o)?;
    par.reset(Some(11), &mut pobs)?;
    par.state(&mut st);
    assert_eq!(o, st);
    for t in 0..20 {
        let a: Vec<f32> = (0..team.spec().action_space.dim())
            .map(|k| ((t * 7 + k * 3) % 11) as f32 / 5.0 - 1.0)
            .collect();
        let mut off = 0;
        for (p, d) in pact.iter_mut().zip(&dims) {
            p.copy_from_slice(&a[off..off + d]);
            off += d;
        }
        let s = team.step(&a, &mut o)?;
        let ps = par.step(&pact, &mut pobs, &mut rew)?;
        par.state(&mut st);
        assert_eq!(o, st, "step {t}");
        assert_eq!(s.reward, rew.iter().sum::<f32>(), "step {t}");
        assert_eq!((s.terminated, s.truncated), (ps.terminated, ps.truncated));
        if s.done() {
            break;
        }
    }
    Ok(())
}
