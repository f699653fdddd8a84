//! Learners: checkpoint round trips and bit-for-bit resume, heterogeneous agents with different
//! network types in one MADDPG learner, agent conformance, and short seeded smoke runs.

#![allow(clippy::needless_range_loop)]

use vt_marl::{
    check_agent, evaluate, evaluate_parallel, train_off_policy, Agent, CriticInput, DummyEnv,
    DummyParallelEnv, Env, Learner, Maddpg, MaddpgConfig, MarlError, Mode, MultiAgent, Npg,
    NpgConfig, OffPolicyRun, ParallelEnv, PendulumConfig, Ppo, PpoConfig, RandomAgent, SingleAgent,
    SpreadConfig,
};
use vt_nets::{Activation, Mlp, MlpConfig, Network, Params, TapedBatch};

/// A vt-nets MLP `in → hidden → out` with the given activations.
fn mlp(i: usize, hidden: &[usize], o: usize, act: Activation, out: Activation, seed: u64) -> Mlp {
    MlpConfig {
        in_dim: i,
        out_dim: o,
        hidden: hidden.to_vec(),
        activation: act,
        output_activation: out,
        ..Default::default()
    }
    .build::<f32>(seed)
    .unwrap()
}

fn small_ddpg(seed: u64) -> MaddpgConfig {
    MaddpgConfig {
        hidden: vec![32, 32],
        batch_size: 64,
        learning_starts: 200,
        buffer_capacity: 5_000,
        seed,
        ..MaddpgConfig::ddpg()
    }
}

fn run(total: u64) -> OffPolicyRun {
    OffPolicyRun {
        total_env_steps: total,
        seed: 11,
        eval_every: 0,
        eval_episodes: 0,
    }
}

fn all_params(l: &Maddpg, n: usize) -> Vec<f32> {
    let mut v = Vec::new();
    for i in 0..n {
        v.extend_from_slice(l.actor(i).params().as_slice());
        let (c, t) = l.critic_and_target(i, 0);
        v.extend_from_slice(c.params().as_slice());
        v.extend_from_slice(t.params().as_slice());
    }
    v
}

#[test]
fn ddpg_resume_continues_bit_for_bit() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("ddpg.safetensors");
    for cfg in [
        small_ddpg(3),
        MaddpgConfig {
            noise: vt_marl::NoiseConfig {
                kind: vt_marl::NoiseKind::OrnsteinUhlenbeck,
                ..Default::default()
            },
            ..MaddpgConfig {
                twin_critics: true,
                target_noise: 0.2,
                ..small_ddpg(4)
            }
        },
    ] {
        let mk = || SingleAgent::new(PendulumConfig::default().build().unwrap());
        let (mut env, mut ev) = (mk(), mk());
        // Straight run of 1 000 steps (5 episodes).
        let mut a = Maddpg::new(cfg.clone(), env.spec())?;
        train_off_policy(&mut env, &mut ev, &mut a, &run(1000), &mut |_, _| {})?;
        // 600 steps, checkpoint (with replay), fresh learner, load, 400 more.
        let mut b = Maddpg::new(cfg.clone(), env.spec())?;
        train_off_policy(&mut env, &mut ev, &mut b, &run(600), &mut |_, _| {})?;
        b.save(&path, true)?;
        let mut c = Maddpg::new(
            MaddpgConfig {
                seed: 99,
                ..cfg.clone()
            },
            env.spec(),
        )?;
        c.load(&path)?;
        assert_eq!(c.env_steps(), 600);
        assert_eq!(all_params(&b, 1), all_params(&c, 1));
        train_off_policy(&mut env, &mut ev, &mut c, &run(1000), &mut |_, _| {})?;
        assert_eq!(a.env_steps(), c.env_steps());
        assert_eq!(a.updates(), c.updates());
        let (pa, pc) = (all_params(&a, 1), all_params(&c, 1));
        assert!(
            pa.iter().zip(&pc).all(|(x, y)| x.to_bits() == y.to_bits()),
            "resumed run diverged"
        );
        // Without the replay buffer the learner state still loads (replay starts empty).
        b.save(&path, false)?;
        let mut d = Maddpg::new(cfg, env.spec())?;
        d.load(&path)?;
        assert_eq!(d.replay().len(), 0);
        assert_eq!(all_params(&b, 1), all_params(&d, 1));
    }
    Ok(())
}

#[test]
fn bad_checkpoints_are_errors() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("x.safetensors");
    let env = SingleAgent::new(PendulumConfig::default().build()?);
    let l = Maddpg::new(small_ddpg(1), env.spec())?;
    l.save(&path, false)?;
    // Another shape.
    let mut other = Maddpg::new(
        MaddpgConfig {
            hidden: vec![16],
            ..small_ddpg(1)
        },
        env.spec(),
    )?;
    assert!(matches!(
        other.load(&path),
        Err(MarlError::Checkpoint { .. })
    ));
    // Another learner kind.
    let mut ppo = Ppo::new(
        PpoConfig::default(),
        &PendulumConfig::default().build()?.spec().clone(),
    )?;
    assert!(matches!(ppo.load(&path), Err(MarlError::Checkpoint { .. })));
    // A truncated file and a missing file.
    let bytes = std::fs::read(&path)?;
    std::fs::write(&path, &bytes[..bytes.len() / 2])?;
    let mut l2 = Maddpg::new(small_ddpg(1), env.spec())?;
    assert!(l2.load(&path).is_err());
    assert!(matches!(
        l2.load(&dir.path().join("missing")),
        Err(MarlError::Io { .. })
    ));
    // No temp file is left behind by saves.
    l.save(&path, true)?;
    let names: Vec<_> = std::fs::read_dir(dir.path())?
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    Ok(())
}

#[test]
fn ddpg_learns_the_dummy_task() -> anyhow::Result<()> {
    // DummyEnv: reward −x², the action moves x. Zero action scores ≈ −Σ x0²; a learned policy
    // should drive x towards 0.
    let mk = || SingleAgent::new(DummyEnv::new(20));
    let (mut env, mut ev) = (mk(), mk());
    let mut l = Maddpg::new(
        MaddpgConfig {
            gamma: 0.9,
            ..small_ddpg(5)
        },
        env.spec(),
    )?;
    struct Zero;
    impl MultiAgent for Zero {
        fn n_agents(&self) -> usize {
            1
        }
        fn act_all(
            &mut self,
            _o: &[Vec<f32>],
            _m: Mode,
            a: &mut [Vec<f32>],
        ) -> vt_marl::Result<()> {
            a[0][0] = 0.0;
            Ok(())
        }
    }
    let zero = evaluate_parallel(&mut ev, &mut Zero, 20)?.mean_return;
    train_off_policy(&mut env, &mut ev, &mut l, &run(3000), &mut |_, _| {})?;
    let learned = evaluate_parallel(&mut ev, &mut l, 20)?.mean_return;
    assert!(
        learned > zero * 0.6,
        "learned {learned} vs zero-action {zero}"
    );
    Ok(())
}

/// A network type of the test's own (any `vt_nets::Network` plugs in): an MLP whose output is
/// halved, on every path (taped, inference, training).
#[derive(Clone, Debug)]
struct Halved(Mlp, Vec<f32>);
impl Network for Halved {
    fn kind(&self) -> &'static str {
        "halved"
    }
    fn in_dim(&self) -> usize {
        self.0.in_dim()
    }
    fn out_dim(&self) -> usize {
        self.0.out_dim()
    }
    fn params(&self) -> &Params<f32> {
        self.0.params()
    }
    fn params_mut(&mut self) -> &mut Params<f32> {
        self.0.params_mut()
    }
    fn forward_taped(&self, x: TapedBatch) -> vt_nets::Result<TapedBatch> {
        Ok(self.0.forward_taped(x)? * 0.5f32)
    }
    fn forward_into(&self, x: &[f32], b: usize, out: &mut [f32]) -> vt_nets::Result<()> {
        self.0.forward_into(x, b, out)?;
        out.iter_mut().for_each(|v| *v *= 0.5);
        Ok(())
    }
    fn box_clone(&self) -> Box<dyn Network> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[f32], b: usize, out: &mut [f32]) -> vt_nets::Result<()> {
        self.0.forward_train(x, b, out)?;
        out.iter_mut().for_each(|v| *v *= 0.5);
        Ok(())
    }
    fn backward(
        &mut self,
        g: &[f32],
        grad: Option<&mut [f32]>,
        dx: Option<&mut [f32]>,
    ) -> vt_nets::Result<()> {
        self.1.clear();
        self.1.extend(g.iter().map(|v| v * 0.5));
        let h = std::mem::take(&mut self.1);
        let r = self.0.backward(&h, grad, dx);
        self.1 = h;
        r
    }
}

#[test]
fn a_custom_network_type_passes_the_network_check() {
    let mut h = Halved(
        mlp(3, &[5], 2, Activation::Tanh, Activation::Tanh, 1),
        Vec::new(),
    );
    vt_nets::check_network(&mut h, 3, 6, 2, None).unwrap();
}

#[test]
fn heterogeneous_agents_and_network_types_share_one_learner() -> anyhow::Result<()> {
    let mut env = DummyParallelEnv::new(3, 10);
    let mut ev = DummyParallelEnv::new(3, 10);
    let spec = env.spec().clone();
    for critic in [CriticInput::Centralised, CriticInput::Local] {
        let cfg = MaddpgConfig {
            hidden: vec![16],
            batch_size: 32,
            learning_starts: 100,
            update_every: 5,
            critic,
            twin_critics: true,
            target_noise: 0.1,
            policy_delay: 2,
            ..MaddpgConfig::default()
        };
        let probe = Maddpg::new(cfg.clone(), &spec)?;
        let mut actors: Vec<Box<dyn Network>> = Vec::new();
        let mut critics: Vec<Vec<Box<dyn Network>>> = Vec::new();
        for (i, a) in spec.agents.iter().enumerate() {
            let m = mlp(
                a.obs_dim,
                &[8 + i],
                a.action_space.dim(),
                Activation::Tanh,
                Activation::Tanh,
                i as u64,
            );
            // Agent 1: a network type of its own; agent 2: vt-nets' visuo-tactile fusion actor.
            actors.push(match i {
                1 => Box::new(Halved(m, Vec::new())),
                2 => Box::new(
                    vt_nets::FusionActorConfig {
                        visual_dim: 3,
                        tactile_dim: 1,
                        act_dim: 3,
                        d_model: 8,
                        heads: 2,
                        ffn_hidden: 8,
                        head_hidden: vec![8],
                        ..Default::default()
                    }
                    .build::<f32>(7)?,
                ),
                _ => Box::new(m),
            });
            critics.push(
                (0..2)
                    .map(|k| -> Box<dyn Network> {
                        Box::new(mlp(
                            probe.critic_input_dim(i),
                            &[12],
                            1,
                            Activation::Relu,
                            Activation::Identity,
                            10 + k,
                        ))
                    })
                    .collect(),
            );
        }
        // The same networks under another seed: the checkpoint check's second learner.
        let mut other = Maddpg::with_networks(
            MaddpgConfig {
                seed: cfg.seed + 1,
                ..cfg.clone()
            },
            &spec,
            actors.clone(),
            critics.clone(),
        )?;
        let mut l = Maddpg::with_networks(cfg.clone(), &spec, actors, critics)?;
        let before: Vec<Vec<f32>> = (0..3)
            .map(|i| l.actor(i).params().as_slice().to_vec())
            .collect();
        train_off_policy(&mut env, &mut ev, &mut l, &run(400), &mut |_, _| {})?;
        assert!(l.updates() > 0);
        for (i, b) in before.iter().enumerate() {
            assert_ne!(
                &l.actor(i).params().as_slice().to_vec(),
                b,
                "agent {i}'s actor never moved"
            );
        }
        assert_eq!(l.actor(1).kind(), "halved");
        assert_eq!(l.actor(2).kind(), "fusion_actor");
        vt_marl::check_multi_agent(&mut l, &spec, 1, 20)?;
        let dir = tempfile::tempdir()?;
        vt_marl::check_learner_checkpoint(&l, &mut other, dir.path())?;
        let mut randoms: Vec<RandomAgent> = spec
            .agents
            .iter()
            .enumerate()
            .map(|(i, a)| RandomAgent::new(a.obs_dim, a.action_space.clone(), i as u64))
            .collect();
        vt_marl::check_multi_agent(&mut randoms, &spec, 2, 20)?;
        // A wrongly shaped actor is refused.
        let bad: Vec<Box<dyn Network>> = (0..3)
            .map(|_| {
                Box::new(mlp(5, &[4], 1, Activation::Tanh, Activation::Tanh, 0)) as Box<dyn Network>
            })
            .collect();
        let crit = (0..3)
            .map(|i| {
                (0..2)
                    .map(|_| {
                        Box::new(mlp(
                            probe.critic_input_dim(i),
                            &[4],
                            1,
                            Activation::Relu,
                            Activation::Identity,
                            0,
                        )) as Box<dyn Network>
                    })
                    .collect()
            })
            .collect();
        assert!(Maddpg::with_networks(cfg, &spec, bad, crit).is_err());
    }
    Ok(())
}

#[test]
fn maddpg_smoke_on_spread_is_deterministic() -> anyhow::Result<()> {
    let go = || -> anyhow::Result<(Vec<f32>, f64)> {
        let mut env = SpreadConfig::default().build()?;
        let mut ev = SpreadConfig::default().build()?;
        let cfg = MaddpgConfig {
            batch_size: 128,
            learning_starts: 500,
            hidden: vec![32, 32],
            seed: 2,
            ..MaddpgConfig::default()
        };
        let mut l = Maddpg::new(cfg, env.spec())?;
        train_off_policy(
            &mut env,
            &mut ev,
            &mut l,
            &OffPolicyRun {
                total_env_steps: 2000,
                seed: 1,
                eval_every: 1000,
                eval_episodes: 2,
            },
            &mut |_, _| {},
        )?;
        assert_eq!(l.env_steps(), 2000);
        assert_eq!(l.episodes(), 80);
        let r = evaluate_parallel(&mut ev, &mut l, 3)?.mean_return;
        Ok((all_params(&l, 3), r))
    };
    let (a, ra) = go()?;
    let (b, rb) = go()?;
    assert_eq!(a, b);
    assert_eq!(ra.to_bits(), rb.to_bits());
    assert!(ra.is_finite());
    Ok(())
}

#[test]
fn on_policy_learners_round_trip_and_pass_the_agent_check() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let make = || PendulumConfig::default().build();
    let spec = make()?.spec().clone();
    // PPO: two short iterations, deterministic, checkpoint round trip.
    let ppo_run = || -> anyhow::Result<Ppo> {
        let mut p = Ppo::new(
            PpoConfig {
                num_steps: 256,
                num_envs: 2,
                num_minibatches: 4,
                update_epochs: 2,
                seed: 3,
                ..Default::default()
            },
            &spec,
        )?;
        let mut v = p.make_vec_env(make)?;
        for _ in 0..2 {
            p.collect(&mut v)?;
            p.update()?;
        }
        Ok(p)
    };
    let mut p1 = ppo_run()?;
    let p2 = ppo_run()?;
    assert_eq!(
        p1.policy().params().as_slice(),
        p2.policy().params().as_slice()
    );
    assert_eq!(p1.env_steps(), 1024);
    let path = dir.path().join("ppo.safetensors");
    p1.save(&path, false)?;
    let mut p3 = Ppo::new(
        PpoConfig {
            num_steps: 256,
            num_envs: 2,
            num_minibatches: 4,
            seed: 9,
            ..Default::default()
        },
        &spec,
    )?;
    p3.load(&path)?;
    let obs = [0.3f32, -0.9, 1.5];
    let (mut a1, mut a3) = ([0.0f32], [0.0f32]);
    p1.act(&obs, Mode::Eval, &mut a1)?;
    p3.act(&obs, Mode::Eval, &mut a3)?;
    assert_eq!(a1, a3);
    check_agent(&mut p1, 1, 50)?;
    // NPG likewise.
    let mut n1 = Npg::new(
        NpgConfig {
            num_traj: 2,
            seed: 4,
            ..Default::default()
        },
        &spec,
    )?;
    let mut v = vec![make()?];
    for _ in 0..2 {
        n1.collect(&mut v)?;
        let st = n1.update()?;
        assert!(st.values.iter().all(|(_, x)| x.is_finite()));
    }
    let path = dir.path().join("npg.safetensors");
    n1.save(&path, false)?;
    let mut n2 = Npg::new(
        NpgConfig {
            num_traj: 2,
            seed: 5,
            ..Default::default()
        },
        &spec,
    )?;
    n2.load(&path)?;
    n1.act(&obs, Mode::Eval, &mut a1)?;
    n2.act(&obs, Mode::Eval, &mut a3)?;
    assert_eq!(a1, a3);
    check_agent(&mut n1, 2, 50)?;
    check_agent(
        &mut RandomAgent::new(3, spec.action_space.clone(), 0),
        3,
        50,
    )?;
    let e = evaluate(&mut make()?, &mut n1, 2)?;
    assert!(e.mean_return.is_finite() && e.returns.len() == 2);
    Ok(())
}

#[test]
fn npg_improves_on_the_dummy_task() -> anyhow::Result<()> {
    let make = || Ok::<_, MarlError>(DummyEnv::new(20));
    let spec = DummyEnv::new(20).spec().clone();
    let mut npg = Npg::new(
        NpgConfig {
            num_traj: 40,
            gamma: 0.9,
            seed: 1,
            ..Default::default()
        },
        &spec,
    )?;
    let mut v = vec![make()?, make()?];
    let mut ev = DummyEnv::new(20);
    let mut sampled = |npg: &mut Npg| -> anyhow::Result<f64> {
        // Mean return of the stochastic policy over 20 episodes.
        let mut obs = [0.0f32; 2];
        let mut act = [0.0f32];
        let mut total = 0.0;
        for k in 0..20 {
            ev.reset(Some(500 + k), &mut obs)?;
            loop {
                npg.act(&obs, Mode::Explore, &mut act)?;
                let s = ev.step(&act, &mut obs)?;
                total += s.reward as f64;
                if s.done() {
                    break;
                }
            }
        }
        Ok(total / 20.0)
    };
    let before = sampled(&mut npg)?;
    // 30 updates: seeds 2–6 get within ~0.3 of the optimum in 15, seed 1 is the slow one
    // (after acting's small products changed rounding on 2026-12-24: −2.44 → −2.12 in 15, −0.86
    // in 30).
    for _ in 0..30 {
        npg.collect(&mut v)?;
        npg.update()?;
    }
    let after = sampled(&mut npg)?;
    assert!(after > before * 0.7, "before {before}, after {after}");
    Ok(())
}

#[test]
fn bad_learner_configs_are_errors() {
    let spec = SingleAgent::new(DummyEnv::new(5)).spec().clone();
    assert!(Maddpg::new(
        MaddpgConfig {
            tau: 0.0,
            ..Default::default()
        },
        &spec
    )
    .is_err());
    assert!(Maddpg::new(
        MaddpgConfig {
            batch_size: 0,
            ..Default::default()
        },
        &spec
    )
    .is_err());
    assert!(Maddpg::new(
        MaddpgConfig {
            gamma: 1.5,
            ..Default::default()
        },
        &spec
    )
    .is_err());
    let es = DummyEnv::new(5).spec().clone();
    assert!(Ppo::new(
        PpoConfig {
            num_minibatches: 3,
            ..Default::default()
        },
        &es
    )
    .is_err());
    assert!(Npg::new(
        NpgConfig {
            normalized_step_size: 0.0,
            ..Default::default()
        },
        &es
    )
    .is_err());
}

#[test]
fn maddpg_with_one_agent_is_ddpg() -> anyhow::Result<()> {
    // With one agent the centralised critic sees (state = observation, action): MADDPG reduces
    // to DDPG exactly, and local critics are the same thing.
    let mk = || SingleAgent::new(PendulumConfig::default().build().unwrap());
    let mut out = Vec::new();
    for critic in [CriticInput::Centralised, CriticInput::Local] {
        let (mut env, mut ev) = (mk(), mk());
        let mut l = Maddpg::new(
            MaddpgConfig {
                critic,
                ..small_ddpg(8)
            },
            env.spec(),
        )?;
        train_off_policy(&mut env, &mut ev, &mut l, &run(600), &mut |_, _| {})?;
        out.push(all_params(&l, 1));
    }
    assert_eq!(out[0], out[1]);
    Ok(())
}

#[test]
fn npg_resume_continues_bit_for_bit_and_ignores_the_number_of_copies() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("npg.safetensors");
    let make = || PendulumConfig::default().build();
    let spec = make()?.spec().clone();
    let cfg = NpgConfig {
        num_traj: 3,
        hidden: vec![16],
        baseline_hidden: vec![16],
        seed: 6,
        ..Default::default()
    };
    let params = |n: &Npg| n.policy().params().as_slice().to_vec();
    // Four iterations straight, on one env copy.
    let mut a = Npg::new(cfg.clone(), &spec)?;
    let mut one = vec![make()?];
    for _ in 0..4 {
        a.collect(&mut one)?;
        a.update()?;
    }
    // Two iterations on three copies, checkpoint, fresh learner, two more.
    let mut b = Npg::new(cfg.clone(), &spec)?;
    let mut three = vec![make()?, make()?, make()?];
    for _ in 0..2 {
        b.collect(&mut three)?;
        b.update()?;
    }
    b.save(&path, false)?;
    let mut c = Npg::new(NpgConfig { seed: 6, ..cfg }, &spec)?;
    c.load(&path)?;
    for _ in 0..2 {
        c.collect(&mut three)?;
        c.update()?;
    }
    assert_eq!(a.env_steps(), c.env_steps());
    let (pa, pc) = (params(&a), params(&c));
    assert!(
        pa.iter().zip(&pc).all(|(x, y)| x.to_bits() == y.to_bits()),
        "resumed NPG diverged"
    );
    Ok(())
}

#[test]
fn vectorised_off_policy_runner_is_deterministic() -> anyhow::Result<()> {
    // One copy: the same run as the single-env runner, bit for bit.
    let mk = || SingleAgent::new(PendulumConfig::default().build().unwrap());
    let (mut env, mut ev) = (mk(), mk());
    let mut a = Maddpg::new(small_ddpg(12), env.spec())?;
    train_off_policy(&mut env, &mut ev, &mut a, &run(700), &mut |_, _| {})?;
    let mut b = Maddpg::new(small_ddpg(12), env.spec())?;
    vt_marl::train_off_policy_vec(&mut [mk()], &mut ev, &mut b, &run(700), &mut |_, _| {})?;
    assert_eq!(all_params(&a, 1), all_params(&b, 1));
    // Three spread copies on the thread pool: two runs agree.
    let go = || -> anyhow::Result<Vec<f32>> {
        let mut envs: Vec<_> = (0..3)
            .map(|_| SpreadConfig::default().build())
            .collect::<Result<_, _>>()?;
        let mut ev = SpreadConfig::default().build()?;
        let cfg = MaddpgConfig {
            batch_size: 64,
            learning_starts: 300,
            hidden: vec![16],
            update_every: 10,
            seed: 3,
            ..MaddpgConfig::default()
        };
        let mut l = Maddpg::new(cfg, envs[0].spec())?;
        vt_marl::train_off_policy_vec(&mut envs, &mut ev, &mut l, &run(1500), &mut |_, _| {})?;
        assert_eq!(l.env_steps(), 1500);
        assert_eq!(l.episodes(), 60);
        Ok(all_params(&l, 3))
    };
    assert_eq!(go()?, go()?);
    Ok(())
}

#[test]
fn parallel_agent_updates_match_sequential_bit_for_bit() -> anyhow::Result<()> {
    // MATD3 on spread (three agents, twin critics, smoothing, delayed actors): the per-agent
    // updates on rayon's pool give bitwise the same networks as the sequential loop, on one
    // thread and on three.
    let go = |parallel: bool, threads: usize| -> anyhow::Result<Vec<f32>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        pool.install(|| {
            let mut env = SpreadConfig::default().build()?;
            let mut ev = SpreadConfig::default().build()?;
            let cfg = MaddpgConfig {
                batch_size: 64,
                learning_starts: 300,
                hidden: vec![16],
                update_every: 10,
                twin_critics: true,
                target_noise: 0.2,
                policy_delay: 2,
                parallel_updates: parallel,
                seed: 4,
                ..MaddpgConfig::default()
            };
            let mut l = Maddpg::new(cfg, env.spec())?;
            train_off_policy(&mut env, &mut ev, &mut l, &run(900), &mut |_, _| {})?;
            assert!(l.updates() > 0);
            Ok(all_params(&l, 3))
        })
    };
    let seq = go(false, 1)?;
    for threads in [1, 3] {
        let par = go(true, threads)?;
        assert!(
            seq.iter()
                .zip(&par)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{threads} threads"
        );
    }
    Ok(())
}

/// `demo_bc`: a one-step task whose critic is fixed (learning rate 1e-12) and flat where the actor
/// starts, Q(s, a) = 1 + 5·relu(a − 0.6), with every other transition a demonstration of
/// a = 0.9. Without the term the actor gets no gradient and stays near its start (−0.04); with
/// it the demonstrations pull it into the rising part, and the Q filter lets the critic take
/// it past the demonstration to 0.99 (without the filter, `demo_q_filter = false`, it stays
/// near the demonstration, 0.94).
#[test]
fn demonstrations_pull_the_actor_out_of_a_flat_critic_and_the_q_filter_lets_it_pass_them(
) -> anyhow::Result<()> {
    use vt_marl::{AgentSpec, BoxSpace, ParallelEnvSpec, Transition};
    let spec = ParallelEnvSpec {
        name: "demo-bandit".into(),
        agents: vec![AgentSpec {
            name: "a".into(),
            obs_dim: 1,
            action_space: BoxSpace::symmetric(1, 1.0),
        }],
        state_dim: 1,
        max_episode_steps: Some(1),
    };
    let final_action = |demo_bc: f32, demo_q_filter: bool| -> anyhow::Result<f32> {
        let cfg = MaddpgConfig {
            critic_lr: 1e-12, // (Adam needs lr > 0: a step of 1e-12 keeps Q fixed)
            actor_lr: 1e-3,
            random_warmup: false,
            learning_starts: 64,
            demo_bc,
            demo_q_filter,
            ..small_ddpg(3)
        };
        let actor = mlp(1, &[16], 1, Activation::Relu, Activation::Tanh, 5);
        let mut critic = mlp(2, &[1], 1, Activation::Relu, Activation::Identity, 6);
        // [state, action] → relu(a − 0.6) → 5·h + 1.
        critic
            .params_mut()
            .as_mut_slice()
            .copy_from_slice(&[0.0, 1.0, -0.6, 5.0, 1.0]);
        let mut l = Maddpg::with_networks(
            cfg,
            &spec,
            vec![Box::new(actor)],
            vec![vec![Box::new(critic)]],
        )?;
        let obs = vec![vec![0.5f32]];
        let mut acts = vec![vec![0.0f32]];
        for t in 0..3000 {
            let demo = t % 2 == 0;
            if demo {
                acts[0][0] = 0.9;
            } else {
                l.act_all(&obs, Mode::Explore, &mut acts)?;
            }
            l.observe(&Transition {
                obs: &obs,
                actions: &acts,
                rewards: &[0.0],
                next_obs: &obs,
                state: &[0.5],
                next_state: &[0.5],
                terminated: true,
                episode_end: true,
                demo,
            })?;
        }
        l.act_all(&obs, Mode::Eval, &mut acts)?;
        Ok(acts[0][0])
    };
    let (without, again) = (final_action(0.0, true)?, final_action(0.0, true)?);
    let (with, unfiltered) = (final_action(100.0, true)?, final_action(100.0, false)?);
    assert_eq!(without, again, "deterministic");
    assert!(without < 0.5, "no gradient in the flat part: {without}");
    assert!(
        with > 0.97,
        "pulled to the demonstration, then past it by the critic: {with}"
    );
    assert!(
        (0.85..0.97).contains(&unfiltered),
        "without the filter the cloning holds it near the demonstration: {unfiltered}"
    );
    Ok(())
}

/// A 1-D env whose reward is always 0: the observation is `[1, t/10]`, 10 steps an episode. A
/// policy-gradient learner gets no signal from it, so whatever moves the policy comes from the
/// demonstrations.
struct Flat {
    spec: vt_marl::EnvSpec,
    t: usize,
}

impl Flat {
    fn new() -> Self {
        Flat {
            spec: vt_marl::EnvSpec {
                name: "Flat".into(),
                obs_dim: 2,
                action_space: vt_marl::BoxSpace {
                    low: vec![-1.0],
                    high: vec![1.0],
                },
                max_episode_steps: Some(10),
            },
            t: 0,
        }
    }
}

impl Env for Flat {
    fn spec(&self) -> &vt_marl::EnvSpec {
        &self.spec
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> vt_marl::Result<()> {
        self.t = 0;
        obs.copy_from_slice(&[1.0, 0.0]);
        Ok(())
    }
    fn step(&mut self, _action: &[f32], obs: &mut [f32]) -> vt_marl::Result<vt_marl::Step> {
        self.t += 1;
        obs.copy_from_slice(&[1.0, self.t as f32 / 10.0]);
        Ok(vt_marl::Step {
            reward: 0.0,
            terminated: false,
            truncated: self.t >= 10,
        })
    }
}

/// Demonstrations of the action 0.6 on every state of [`Flat`].
fn flat_demos() -> vt_marl::Demonstrations {
    let mut d = vt_marl::Demonstrations::new(2, 1);
    for t in 0..10 {
        d.push(&[1.0, t as f32 / 10.0], &[0.6]).unwrap();
    }
    d
}

/// The policy mean at the demonstrated states.
fn mean_at_demos(p: &vt_nets::GaussianPolicy) -> f32 {
    let d = flat_demos();
    let mut mu = vec![0.0f32; d.len()];
    p.forward_into(d.obs(), d.len(), &mut mu).unwrap();
    mu.iter().sum::<f32>() / mu.len() as f32
}

/// DAPG (issue 11: the single-agent baselines learn from the exploration prior): behaviour
/// cloning moves the mean onto the demonstrations, and with no reward signal the augmented
/// gradient alone pulls NPG's and PPO's policies towards them, while without demonstrations
/// they stay where they started. A wrong sign or a dropped term fails it.
#[test]
fn dapg_demonstrations_pull_npg_and_ppo_towards_the_demonstrated_actions() {
    let cfg = NpgConfig {
        num_traj: 4,
        // A weight at which the demonstrations outweigh the advantages' noise (the baseline's
        // untrained values make advantages of spread 1 even without reward).
        dapg: vt_marl::DapgConfig {
            lambda0: 100.0,
            lambda1: 1.0,
            bc_epochs: 0,
            ..Default::default()
        },
        ..Default::default()
    };
    let spec = Flat::new().spec.clone();
    let mut envs = vec![Flat::new()];
    // Behaviour cloning alone.
    let mut bc = Npg::new(cfg.clone(), &spec).unwrap();
    let before = mean_at_demos(bc.policy());
    bc.set_demonstrations(flat_demos()).unwrap();
    assert_eq!(bc.behaviour_clone().unwrap(), 0.0, "0 epochs: nothing");
    let mut bc = Npg::new(
        NpgConfig {
            dapg: vt_marl::DapgConfig {
                bc_epochs: 200,
                ..cfg.dapg.clone()
            },
            ..cfg.clone()
        },
        &spec,
    )
    .unwrap();
    bc.set_demonstrations(flat_demos()).unwrap();
    let loss = bc.behaviour_clone().unwrap();
    let after = mean_at_demos(bc.policy());
    assert!(
        before.abs() < 0.2 && (after - 0.6).abs() < 0.05 && loss < 1e-3,
        "BC: mean {before} -> {after}, loss {loss}"
    );
    // The demonstrated actions do not vary: σ goes to the policy's lower bound (mjrl's
    // `set_variance_with_data`); the NPG runs below keep σ = 1 (`bc_epochs` 0 leaves it).
    let ls = bc.policy().log_std()[0];
    assert_eq!(ls, NpgConfig::default().min_log_std, "log σ after cloning");
    // NPG with and without demonstrations, no reward.
    let mut npg_mean = |demos: bool| {
        let mut l = Npg::new(cfg.clone(), &spec).unwrap();
        if demos {
            l.set_demonstrations(flat_demos()).unwrap();
        }
        for _ in 0..10 {
            l.collect(&mut envs).unwrap();
            l.update().unwrap();
        }
        mean_at_demos(l.policy())
    };
    let (with, without) = (npg_mean(true), npg_mean(false));
    assert!(
        (with - 0.6).abs() < 0.3 && (without - 0.6).abs() > 0.5,
        "NPG: {with} with demonstrations, {without} without"
    );
    // PPO, the same.
    let ppo_mean = |demos: bool| {
        let pcfg = PpoConfig {
            num_envs: 1,
            num_steps: 20,
            num_minibatches: 2,
            normalize_obs: false,
            normalize_reward: false,
            learning_rate: 1e-2,
            dapg: cfg.dapg.clone(),
            ..Default::default()
        };
        let mut l = Ppo::new(pcfg, &spec).unwrap();
        if demos {
            l.set_demonstrations(flat_demos()).unwrap();
        }
        let mut venv = l.make_vec_env(|| Ok(Flat::new())).unwrap();
        for _ in 0..20 {
            l.collect(&mut venv).unwrap();
            l.update().unwrap();
        }
        mean_at_demos(l.policy())
    };
    let (with, without) = (ppo_mean(true), ppo_mean(false));
    assert!(
        (with - 0.6).abs() < 0.2 && (without - 0.6).abs() > 0.4,
        "PPO: {with} with demonstrations, {without} without"
    );
    // Observation normalisation and demonstrations do not mix: a typed error.
    let mut l = Ppo::new(PpoConfig::default(), &spec).unwrap();
    assert!(matches!(
        l.set_demonstrations(flat_demos()),
        Err(MarlError::BadConfig {
            field: "normalize_obs",
            ..
        })
    ));
}

/// `Maddpg::update_flops`, counted by hand for one agent (obs 3, action 2, state 4, one hidden
/// layer of 16): actor 3 → 16 → 2 forward 2·3·16 + 2·16 + 2·16·2 + 2·2 = 196 FLOPs, backward
/// 392; centralised critic 6 → 16 → 1 forward 258, backward 516. Per sample: target actor 196,
/// target critic 258, critic step 774, and every `policy_delay` rounds the actor step 588 +
/// critic forward 258 + half its backward 258.
#[test]
fn maddpg_counts_the_arithmetic_of_an_update_round() -> anyhow::Result<()> {
    use vt_marl::{AgentSpec, BoxSpace, ParallelEnvSpec};
    let spec = ParallelEnvSpec {
        name: "count".into(),
        agents: vec![AgentSpec {
            name: "a".into(),
            obs_dim: 3,
            action_space: BoxSpace::symmetric(2, 1.0),
        }],
        state_dim: 4,
        max_episode_steps: Some(1),
    };
    let flops = |policy_delay: u64, batch_size: usize| -> anyhow::Result<f64> {
        let cfg = MaddpgConfig {
            hidden: vec![16],
            policy_delay,
            batch_size,
            demo_bc: 0.0,
            twin_critics: false,
            ..MaddpgConfig::default()
        };
        Ok(Maddpg::new(cfg, &spec)?.update_flops().unwrap())
    };
    let per_round = 196.0 + 258.0 + 774.0;
    let actor_step = 588.0 + 258.0 + 258.0;
    assert_eq!(flops(1, 64)?, 64.0 * (per_round + actor_step));
    assert_eq!(flops(2, 64)?, 64.0 * (per_round + actor_step / 2.0));
    assert_eq!(flops(2, 128)?, 2.0 * flops(2, 64)?);
    Ok(())
}
