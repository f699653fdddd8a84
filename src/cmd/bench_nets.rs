//! `vt-magic bench-nets`: timings of the networks (single-sample inference; forward, backward
//! and Adam at batch 256) for the default finger fusion actor, its matched MLP and the default
//! grasp critic. `*_train_step_ms` is the learners' path (`forward_train` + `backward` + Adam);
//! `*_taped_train_step_ms` the same step through dfdx's tape (`forward_taped` + `backward()`).
//! Each key is the median over repetitions, `<key>_min` the fastest repetition (on a shared
//! machine the minimum is the best estimate of the uncontended cost). Beside them: both
//! networks' FLOPs per sample (counted from the configs), their ratio — the floor of the
//! timing ratio — the measured `train_step_ratio` and `infer_ratio`, and the GFLOP/s each
//! training step achieves (how far the fusion actor is from its arithmetic). And the machine's
//! own rate, measured in the same run (`machine_gemm_gflop_per_s`: large f32 products through
//! vt-nets' GEMM on every thread of the pool) with what it bounds: `*_ratio_at_peak` is the
//! fusion actor's time if all its arithmetic ran at that rate, over the matched MLP's measured
//! time — the lowest ratio any implementation of the same two networks on this machine reaches
//! without also making the MLP faster.

use anyhow::Context;
use std::time::Instant;
use vt_nets::dfdx::prelude::*;
use vt_nets::{
    batch_from_slice, matched_mlp_config, taped, ActorConfig, AdamConfig, CriticConfig,
    FusionActorConfig, Network,
};

/// Arguments of `bench-nets`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Training batch size.
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// Repetitions of each training-step measurement (median reported).
    #[arg(long, default_value_t = 40)]
    pub train_reps: usize,
    /// Repetitions of each inference measurement (median reported).
    #[arg(long, default_value_t = 2000)]
    pub infer_reps: usize,
    /// Threads of the rayon pool the benchmark runs in (dfdx's CPU device uses rayon; the
    /// networks' own kernels are single-threaded).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Which measurements: `all`, `fusion` (fusion and matched MLP: inference + training step,
    /// in one run so their ratio is measured side by side), `mlp` (the matched MLP alone) or
    /// `critic`.
    #[arg(long, default_value = "all")]
    pub only: String,
    /// Fusion-actor config overrides as JSON (e.g. `'{"d_model": 32}'`); defaults otherwise.
    #[arg(long)]
    pub fusion: Option<String>,
}

/// (median, minimum) of the timings. The minimum is the best estimate of the uncontended cost
/// on a shared machine; the median is what a run of typical load sees.
fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite timings"));
    (v[v.len() / 2], v[0])
}

fn seq(n: usize, k: f32) -> Vec<f32> {
    (0..n).map(|i| ((i as f32) * k + 0.3).sin()).collect()
}

/// Median single-observation `act` time, µs.
fn infer_us(net: &dyn Network, reps: usize) -> anyhow::Result<(f64, f64)> {
    let obs = seq(net.in_dim(), 0.37);
    let mut out = vec![0.0f32; net.out_dim()];
    for _ in 0..50 {
        net.act(&obs, &mut out)?;
    }
    let mut t = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        net.act(&obs, &mut out)?;
        t.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    Ok(stats(t))
}

/// Median training step on the learners' path: `forward_train`, `backward(c)` (the gradient
/// of `Σ c·y`) and Adam at `batch`, ms.
fn actor_step_ms(net: &mut dyn Network, batch: usize, reps: usize) -> anyhow::Result<(f64, f64)> {
    let x = seq(batch * net.in_dim(), 0.013);
    let c = seq(batch * net.out_dim(), 0.7);
    let mut y = vec![0.0f32; batch * net.out_dim()];
    let mut grad = vec![0.0f32; net.num_params()];
    let mut adam = AdamConfig::default().build::<f32>(net.num_params())?;
    let mut t = Vec::with_capacity(reps);
    for i in 0..reps + 3 {
        let t0 = Instant::now();
        net.forward_train(&x, batch, &mut y)?;
        net.backward(&c, Some(&mut grad), None)?;
        adam.step(net.params_mut(), &grad)?;
        grad.fill(0.0);
        if i >= 3 {
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(stats(t))
}

/// Median `forward_taped + Σ c·y + backward + Adam` at `batch` (the dfdx tape), ms.
fn taped_step_ms(net: &mut dyn Network, batch: usize, reps: usize) -> anyhow::Result<(f64, f64)> {
    let dev = Cpu::default();
    let x = batch_from_slice(&dev, &seq(batch * net.in_dim(), 0.013), batch, net.in_dim())?;
    let c = seq(batch * net.out_dim(), 0.7);
    let mut adam = AdamConfig::default().build::<f32>(net.num_params())?;
    let mut t = Vec::with_capacity(reps);
    for i in 0..reps + 3 {
        let t0 = Instant::now();
        let y = net.forward_taped(taped(&x))?;
        let loss = vt_nets::weighted_sum(y, &c)?;
        let mut grads = loss.backward();
        adam.step_from(net.params_mut(), &mut grads)?;
        if i >= 3 {
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(stats(t))
}

/// Median critic step: Q(s, a) + MSE to fixed targets + backward + Adam at `batch`, ms.
fn critic_step_ms(cfg: &CriticConfig, batch: usize, reps: usize) -> anyhow::Result<(f64, f64)> {
    let dev = Cpu::default();
    let mut critic = cfg.build::<f32>(1)?;
    let s = batch_from_slice(&dev, &seq(batch * cfg.obs_dim, 0.011), batch, cfg.obs_dim)?;
    let a = batch_from_slice(&dev, &seq(batch * cfg.act_dim, 0.17), batch, cfg.act_dim)?;
    let target = batch_from_slice(&dev, &seq(batch, 0.5), batch, 1)?;
    let mut adam = AdamConfig::default().build::<f32>(critic.num_params())?;
    let mut t = Vec::with_capacity(reps);
    for i in 0..reps + 3 {
        let t0 = Instant::now();
        let q = critic.q_taped(taped(&s), taped(&a))?;
        let loss = (q - target.clone()).square().mean();
        let mut grads = loss.backward();
        adam.step_from(critic.params_mut(), &mut grads)?;
        if i >= 3 {
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(stats(t))
}

/// Median MADDPG actor update on the learners' path: μ(o) by `forward_train`, the critic
/// input `[s | a]`, Q by `forward_train`, dQ/da by the critic's `backward` (no critic parameter
/// gradient), the actor's `backward` and Adam, ms.
fn maddpg_actor_step_ms(
    actor: &mut dyn Network,
    ccfg: &CriticConfig,
    batch: usize,
    reps: usize,
) -> anyhow::Result<(f64, f64)> {
    let mut critic = CriticConfig {
        act_dim: actor.out_dim(),
        ..ccfg.clone()
    }
    .build::<f32>(2)?;
    let (od, ad, sd) = (actor.in_dim(), actor.out_dim(), ccfg.obs_dim);
    let obs = seq(batch * od, 0.013);
    let s = seq(batch * sd, 0.011);
    let mut mu = vec![0.0f32; batch * ad];
    let mut x = vec![0.0f32; batch * (sd + ad)];
    let mut q = vec![0.0f32; batch];
    let dq = vec![-1.0 / batch as f32; batch];
    let mut dx = vec![0.0f32; batch * (sd + ad)];
    let mut dmu = vec![0.0f32; batch * ad];
    let mut grad = vec![0.0f32; actor.num_params()];
    let mut adam = AdamConfig::default().build::<f32>(actor.num_params())?;
    let mut t = Vec::with_capacity(reps);
    for i in 0..reps + 3 {
        let t0 = Instant::now();
        actor.forward_train(&obs, batch, &mut mu)?;
        for r in 0..batch {
            x[r * (sd + ad)..r * (sd + ad) + sd].copy_from_slice(&s[r * sd..(r + 1) * sd]);
            x[r * (sd + ad) + sd..(r + 1) * (sd + ad)].copy_from_slice(&mu[r * ad..(r + 1) * ad]);
        }
        critic.forward_train(&x, batch, &mut q)?;
        critic.backward(&dq, None, Some(&mut dx))?;
        for r in 0..batch {
            dmu[r * ad..(r + 1) * ad].copy_from_slice(&dx[r * (sd + ad) + sd..(r + 1) * (sd + ad)]);
        }
        actor.backward(&dmu, Some(&mut grad), None)?;
        adam.step(actor.params_mut(), &grad)?;
        grad.fill(0.0);
        if i >= 3 {
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(stats(t))
}

/// Median critic step on the learners' path: `forward_train`, MSE gradient, `backward`, Adam, ms.
fn critic_direct_step_ms(
    cfg: &CriticConfig,
    batch: usize,
    reps: usize,
) -> anyhow::Result<(f64, f64)> {
    let mut critic = cfg.build::<f32>(1)?;
    let x = seq(batch * critic.in_dim(), 0.011);
    let target = seq(batch, 0.5);
    let mut q = vec![0.0f32; batch];
    let mut g = vec![0.0f32; batch];
    let mut grad = vec![0.0f32; critic.num_params()];
    let mut adam = AdamConfig::default().build::<f32>(critic.num_params())?;
    let mut t = Vec::with_capacity(reps);
    for i in 0..reps + 3 {
        let t0 = Instant::now();
        critic.forward_train(&x, batch, &mut q)?;
        for r in 0..batch {
            g[r] = 2.0 * (q[r] - target[r]) / batch as f32;
        }
        critic.backward(&g, Some(&mut grad), None)?;
        adam.step(critic.params_mut(), &grad)?;
        grad.fill(0.0);
        if i >= 3 {
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(stats(t))
}

/// Median wall time of one MADDPG update round of the grasp phase's learner at `batch`: 7
/// agents (5 fusion-actor fingers, MLP actors for arm and wrist), one centralised critic each
/// (the default grasp critic), target actions, 7 critic regressions, 7 actor updates and soft
/// updates, the agents' updates on a pool of `threads` threads. ms.
fn maddpg_round_ms(
    fcfg: &FusionActorConfig,
    ccfg: &CriticConfig,
    batch: usize,
    reps: usize,
    threads: usize,
) -> anyhow::Result<(f64, f64)> {
    use vt_marl::{AgentSpec, BoxSpace, Maddpg, MaddpgConfig, ParallelEnvSpec, Transition};
    // (visual, action) per finger: thumb, index, middle, ring, little (the critic's doc counts).
    let fingers = [(13, 5), (17, 4), (16, 4), (17, 4), (13, 5)];
    let mut agents = vec![
        AgentSpec {
            name: "arm".into(),
            obs_dim: 10,
            action_space: BoxSpace::symmetric(6, 1.0),
        },
        AgentSpec {
            name: "wrist".into(),
            obs_dim: 6,
            action_space: BoxSpace::symmetric(2, 1.0),
        },
    ];
    let mut actors: Vec<Box<dyn Network>> = vec![
        Box::new(
            ActorConfig {
                obs_dim: 10,
                act_dim: 6,
                ..Default::default()
            }
            .build::<f32>(1)?,
        ),
        Box::new(
            ActorConfig {
                obs_dim: 6,
                act_dim: 2,
                ..Default::default()
            }
            .build::<f32>(2)?,
        ),
    ];
    for (k, (v, a)) in fingers.iter().enumerate() {
        let cfg = FusionActorConfig {
            visual_dim: *v,
            act_dim: *a,
            ..fcfg.clone()
        };
        agents.push(AgentSpec {
            name: format!("finger{k}"),
            obs_dim: cfg.in_dim(),
            action_space: BoxSpace::symmetric(*a, 1.0),
        });
        actors.push(Box::new(cfg.build::<f32>(3 + k as u64)?));
    }
    let act_total: usize = agents.iter().map(|a| a.action_space.dim()).sum();
    let spec = ParallelEnvSpec {
        name: "bench".into(),
        agents,
        state_dim: ccfg.obs_dim,
        max_episode_steps: None,
    };
    let critics = (0..spec.agents.len())
        .map(|i| -> anyhow::Result<Vec<Box<dyn Network>>> {
            let c = CriticConfig {
                act_dim: act_total,
                ..ccfg.clone()
            }
            .build::<f32>(20 + i as u64)?;
            Ok(vec![Box::new(c) as Box<dyn Network>])
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let cfg = MaddpgConfig {
        batch_size: batch,
        buffer_capacity: 4 * batch,
        learning_starts: batch as u64,
        update_every: 1,
        parallel_updates: true,
        ..MaddpgConfig::default()
    };
    let mut l = Maddpg::with_networks(cfg, &spec, actors, critics)?;
    let obs: Vec<Vec<f32>> = spec.agents.iter().map(|a| seq(a.obs_dim, 0.3)).collect();
    let acts: Vec<Vec<f32>> = spec
        .agents
        .iter()
        .map(|a| seq(a.action_space.dim(), 0.7))
        .collect();
    let rewards = vec![0.1f32; spec.agents.len()];
    let state = seq(spec.state_dim, 0.11);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the rayon pool")?;
    let mut t = Vec::with_capacity(reps);
    pool.install(|| -> anyhow::Result<()> {
        let mut k = 0usize;
        while t.len() < reps {
            let tr = Transition {
                obs: &obs,
                actions: &acts,
                rewards: &rewards,
                next_obs: &obs,
                state: &state,
                next_state: &state,
                terminated: false,
                episode_end: k % 50 == 49,
                demo: false,
            };
            let t0 = Instant::now();
            let up = l.observe(&tr)?;
            let dt = t0.elapsed().as_secs_f64() * 1e3;
            // The first two rounds warm the buffers up.
            if up.is_some() && l.updates() > 2 {
                t.push(dt);
            }
            k += 1;
        }
        Ok(())
    })?;
    Ok(stats(t))
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.batch > 0 && args.train_reps > 0 && args.infer_reps > 0,
        "--batch, --train-reps and --infer-reps must be > 0"
    );
    anyhow::ensure!(args.threads > 0, "--threads must be > 0");
    anyhow::ensure!(
        ["all", "fusion", "mlp", "critic"].contains(&args.only.as_str()),
        "--only `{}`: expected all, fusion, mlp or critic",
        args.only
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .context("building the rayon pool")?;
    let report = pool.install(|| -> anyhow::Result<serde_json::Value> {
        let fcfg: FusionActorConfig = match &args.fusion {
            Some(j) => serde_json::from_str(j).with_context(|| format!("--fusion `{j}`"))?,
            None => FusionActorConfig::default(),
        };
        let ccfg = CriticConfig::default();
        let mut fusion = fcfg.build::<f32>(1)?;
        let mcfg = matched_mlp_config(&fcfg);
        let mut matched = mcfg.build::<f32>(1)?;
        let arm = ActorConfig::default().build::<f32>(1)?;
        tracing::info!(
            "fusion actor: {} params; matched MLP {:?}: {} params",
            fusion.num_params(),
            mcfg.hidden,
            matched.num_params()
        );
        let mut out = serde_json::Map::new();
        let mut put = |k: &str, (med, min): (f64, f64)| {
            out.insert(k.to_string(), serde_json::json!(med));
            out.insert(format!("{k}_min"), serde_json::json!(min));
        };
        let all = args.only == "all";
        if all || args.only == "fusion" {
            put("fusion_infer_us", infer_us(&fusion, args.infer_reps)?);
            put(
                "fusion_train_step_ms",
                actor_step_ms(&mut fusion, args.batch, args.train_reps)?,
            );
        }
        if all || args.only == "mlp" || args.only == "fusion" {
            put("matched_mlp_infer_us", infer_us(&matched, args.infer_reps)?);
            put(
                "matched_mlp_train_step_ms",
                actor_step_ms(&mut matched, args.batch, args.train_reps)?,
            );
        }
        if all || args.only == "critic" {
            put(
                "critic_train_step_ms",
                critic_direct_step_ms(&ccfg, args.batch, args.train_reps)?,
            );
        }
        if all {
            put(
                "fusion_taped_train_step_ms",
                taped_step_ms(&mut fusion, args.batch, args.train_reps)?,
            );
            put(
                "matched_mlp_taped_train_step_ms",
                taped_step_ms(&mut matched, args.batch, args.train_reps)?,
            );
            put(
                "critic_taped_train_step_ms",
                critic_step_ms(&ccfg, args.batch, args.train_reps)?,
            );
        }
        if all {
            put(
                "fusion_maddpg_actor_step_ms",
                maddpg_actor_step_ms(&mut fusion, &ccfg, args.batch, args.train_reps)?,
            );
            put("arm_actor_infer_us", infer_us(&arm, args.infer_reps)?);
            let reps = args.train_reps.min(10);
            put(
                "maddpg_round_ms",
                maddpg_round_ms(&fcfg, &ccfg, args.batch, reps, 1)?,
            );
            put(
                "maddpg_round_2threads_ms",
                maddpg_round_ms(&fcfg, &ccfg, args.batch, reps, 2)?,
            );
        }
        // The arithmetic floor of the timing ratios (issue 12 item 3): FLOPs per sample,
        // counted from the configs, and what each network's measured step makes of them.
        let (ff, fm) = (fcfg.flops_per_sample(), mcfg.flops_per_sample());
        let ratio = |a: &str, b: &str| match (out.get(a), out.get(b)) {
            (Some(x), Some(y)) => {
                serde_json::json!(x.as_f64().unwrap_or(f64::NAN) / y.as_f64().unwrap_or(f64::NAN))
            }
            _ => serde_json::Value::Null,
        };
        let gflops = |flops: usize, key: &str| match out.get(key).and_then(|v| v.as_f64()) {
            Some(ms) => serde_json::json!(flops as f64 * args.batch as f64 / (ms * 1e-3) / 1e9),
            None => serde_json::Value::Null,
        };
        // What the same machine does at its best, in this run: the fusion actor's step if all
        // its arithmetic ran at that rate, against the MLP's as measured, is the lowest ratio
        // any implementation of the same network could reach.
        let peak = vt_nets::machine_gemm_gflop_per_s(0.5);
        let at_peak = |flops: f64, key: &str, unit: f64| match out.get(key).and_then(|v| v.as_f64()) {
            Some(t) => serde_json::json!(flops / (peak * 1e9) / (t * unit)),
            None => serde_json::Value::Null,
        };
        let batch = args.batch as f64;
        let derived = serde_json::json!({
            "machine_gemm_gflop_per_s": peak,
            "train_step_ratio_at_peak": at_peak(ff.training() as f64 * batch, "matched_mlp_train_step_ms", 1e-3),
            "infer_ratio_at_peak": at_peak(ff.forward as f64, "matched_mlp_infer_us", 1e-6),
            "fusion_flops_per_sample": ff,
            "matched_mlp_flops_per_sample": fm,
            "flop_ratio_training": ff.training() as f64 / fm.training() as f64,
            "flop_ratio_forward": ff.forward as f64 / fm.forward as f64,
            "train_step_ratio": ratio("fusion_train_step_ms", "matched_mlp_train_step_ms"),
            "infer_ratio": ratio("fusion_infer_us", "matched_mlp_infer_us"),
            "fusion_train_gflop_per_s": gflops(ff.training(), "fusion_train_step_ms"),
            "matched_mlp_train_gflop_per_s": gflops(fm.training(), "matched_mlp_train_step_ms"),
        });
        let extra = serde_json::json!({
            "fusion_params": fusion.num_params(),
            "matched_mlp_params": matched.num_params(),
            "matched_mlp_hidden": mcfg.hidden,
            "critic_params": ccfg.build::<f32>(0)?.num_params(),
            "batch": args.batch,
            "threads": args.threads,
            "fusion_config": fcfg,
            "critic_config": ccfg,
        });
        for v in [derived, extra] {
            if let serde_json::Value::Object(m) = v {
                out.extend(m);
            }
        }
        Ok(serde_json::Value::Object(out))
    })?;
    if args.json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
