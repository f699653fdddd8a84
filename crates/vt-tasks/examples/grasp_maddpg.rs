//! Experiment driver for the grasp phase: NPG approach (cached in /tmp), then MADDPG with
//! fusion finger actors on parallel rollouts; prints outcomes, returns and where time goes.
//! `cargo run --release -p vt-tasks --example grasp_maddpg -- OBJECT STEPS`
//! Env vars: UPD (update_every), BATCH, LR, STD, GAMMA, ENVS, MLP=1 (MLP finger actors).
use vt_marl::{DiffNet, Learner, Maddpg, MaddpgConfig, MlpConfig, NetsNet, Npg, NpgConfig};
use vt_nets::{FusionActorConfig, TactileGate};
use vt_sim::RapierSim;
use vt_tasks::eval::{run_trial, EvalConfig};
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::learn::{play_round, EpisodeLog, Exploration, Feeder};
use vt_tasks::*;

fn var<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d)
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let obj = a.get(1).cloned().unwrap_or("ball".into());
    let budget: u64 = a.get(2).map_or(100_000, |s| s.parse().unwrap());
    let scene = GraspScene::new(&SceneConfig::default(), &obj, None)?;
    let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
    let acfg = ApproachConfig::default();
    // 1. Approach (cached).
    let mut aenvs = Vec::new();
    for _ in 0..2 {
        let sim = RapierSim::new(scene.spec.clone())?;
        aenvs.push(ApproachEnv::new(sim, &scene.hand, &grasp, acfg.clone())?.forbid_seeds(0..50));
    }
    let aspec = vt_marl::Env::spec(&aenvs[0]).clone();
    let mut npg = Npg::new(NpgConfig { num_traj: 20, init_log_std: -0.5, seed: 7, ..Default::default() }, &aspec)?;
    let cache = std::path::PathBuf::from(format!("/tmp/approach_{obj}.safetensors"));
    if cache.exists() {
        npg.load(&cache)?;
    } else {
        for _ in 0..20 {
            npg.collect(&mut aenvs)?;
            npg.update()?;
        }
        npg.save(&cache, false)?;
    }
    let approach_actor = || -> Box<dyn Actor> { Box::new(NetActor(npg.policy().mean.clone())) };
    // 2. Grasp envs.
    let gcfg = GraspConfig::default();
    let eval_base = eval_config_for(&scene, &EvalConfig::default());
    let n_envs = var("ENVS", 2usize);
    let mut envs = Vec::new();
    for _ in 0..n_envs {
        let sim = RapierSim::new(scene.spec.clone())?;
        envs.push(
            GraspEnv::new(sim, &scene.hand, &grasp, eval_base.probe(), acfg.clone(), approach_actor(), gcfg.clone())?
                .forbid_seeds(0..50),
        );
    }
    let spec = vt_marl::ParallelEnv::spec(&envs[0]).clone();
    println!("agents: {:?} state {}", spec.agents.iter().map(|a| (a.name.clone(), a.obs_dim, a.action_space.dim())).collect::<Vec<_>>(), spec.state_dim);
    let mcfg = MaddpgConfig {
        gamma: var("GAMMA", 0.98),
        tau: 0.01,
        actor_lr: var("LR", 1e-3),
        critic_lr: var("LR", 1e-3),
        batch_size: var("BATCH", 256),
        buffer_capacity: budget as usize,
        learning_starts: var("START", 5000),
        update_every: var("UPD", 4),
        gradient_steps: 1,
        max_grad_norm: 1.0,
        seed: 3,
        ..MaddpgConfig::default()
    };
    let mut actors: Vec<Box<dyn DiffNet>> = Vec::new();
    let mut critics: Vec<Vec<Box<dyn DiffNet>>> = Vec::new();
    let cin = spec.state_dim + spec.agents.iter().map(|a| a.action_space.dim()).sum::<usize>();
    for (i, ag) in spec.agents.iter().enumerate() {
        let ad = ag.action_space.dim();
        if i >= 2 && var("MLP", 0) == 0 {
            let fc = FusionActorConfig {
                visual_dim: ag.obs_dim - 5,
                tactile_dim: 4,
                act_dim: ad,
                tactile_gate: TactileGate::InputColumn,
                ..Default::default()
            };
            actors.push(NetsNet::boxed(fc.build::<f32>(100 + i as u64)?));
        } else {
            actors.push(Box::new(
                MlpConfig::new(ag.obs_dim, &[64, 64], ad, vt_marl::Activation::Relu)
                    .with_output(vt_marl::Activation::Tanh)
                    .with_last_layer_scale(0.01)
                    .build(100 + i as u64)?,
            ));
        }
        critics.push(vec![Box::new(
            MlpConfig::new(cin, &[256, 256], 1, vt_marl::Activation::Relu).build(200 + i as u64)?,
        )]);
    }
    let mut learner = Maddpg::with_networks(mcfg, &spec, actors, critics)?;
    let explore = Exploration { std_start: var("STD", 0.3), std_end: 0.05, decay_steps: 0, correlation: var("RHO", 0.9) };
    let mut logs = vec![EpisodeLog::default(); n_envs];
    let mut feeder = Feeder::default();
    let t0 = std::time::Instant::now();
    let (mut t_play, mut t_feed) = (0.0, 0.0);
    let mut episode = 0u64;
    let mut outcomes: std::collections::BTreeMap<String, usize> = Default::default();
    let mut rets = vec![0.0f64; 7];
    let mut neps = 0;
    let mut round = 0;
    let mut eval_sim = RapierSim::new(scene.spec.clone())?;
    while learner.env_steps() < budget {
        let seeds: Vec<u64> = (0..n_envs as u64).map(|k| 1_000_000 + vt_marl::episode_seed(3, episode + k) % 1_000_000_000).collect();
        episode += n_envs as u64;
        let std = explore.std(learner.env_steps(), budget);
        let t = std::time::Instant::now();
        play_round(&mut envs, &learner, &seeds, std, explore.correlation, &mut logs)?;
        t_play += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        for l in &logs {
            feeder.feed(&mut learner, l)?;
            *outcomes.entry(format!("{:?}", l.outcome.unwrap())).or_default() += 1;
            for i in 0..7 { rets[i] += l.returns[i]; }
            neps += 1;
        }
        t_feed += t.elapsed().as_secs_f64();
        round += 1;
        if round % 25 == 0 {
            println!(
                "steps {} eps {} t {:.0}s (play {:.0} feed {:.0}) std {:.2} upd {} outcomes {:?} ret {:?}",
                learner.env_steps(), episode, t0.elapsed().as_secs_f64(), t_play, t_feed, std, learner.updates(),
                outcomes, rets.iter().map(|r| (r / neps as f64 * 10.0).round() / 10.0).collect::<Vec<_>>()
            );
            outcomes.clear();
            rets.fill(0.0);
            neps = 0;
        }
        if round % 100 == 0 {
            let grasp_actors: Vec<Box<dyn Actor>> = (0..7).map(|i| Box::new(NetActor(learner.actor(i).clone_box())) as Box<dyn Actor>).collect();
            let mut pol = LearnedPolicy::new("vt-magic", &scene.spec.robot, &scene.hand, &grasp, eval_base.probe(), acfg.clone(), approach_actor(), &gcfg, grasp_actors)?;
            let mut ok = 0;
            let mut why = Vec::new();
            for s in 2000..2010 {
                let (r, _) = run_trial(&mut eval_sim, &scene.hand, &mut pol, &eval_base, s, None)?;
                ok += r.success as usize;
                why.push(r.failure.map_or("ok".to_string(), |f| f.name().to_string()));
            }
            println!("EVAL held-out 10: {ok}/10 {:?}", why);
        }
    }
    Ok(())
}
