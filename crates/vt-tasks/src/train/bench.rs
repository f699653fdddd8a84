//! `vt-magic bench-train`: the grasp phase's training throughput, updates included, through the
//! same loop as `train`.

use super::grasp_loop::{build_grasp_learner, train_grasp};
use super::networks::Actors;
use super::run::Progress;
use super::{RunDir, Setup, TrainConfig};
use crate::{Result, TaskError};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// What `vt-magic bench-train` measures: grasp-phase training throughput including the
/// network updates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchTrainReport {
    /// The method.
    pub method: &'static str,
    /// The object.
    pub object: String,
    /// Grasp-phase env steps per wall second, updates included.
    pub env_steps_per_s: f64,
    /// Learner updates (gradient rounds: a MADDPG round over every agent, an NPG iteration, a
    /// PPO epoch set) per wall second.
    pub updates_per_s: f64,
    /// Env steps measured.
    pub env_steps: u64,
    /// Wall time measured (s).
    pub wall_s: f64,
    /// Of which in rollouts (physics, observations, acting) and in updates (s).
    pub rollout_s: f64,
    /// See `rollout_s`.
    pub update_s: f64,
    /// Floating-point work of the updates per grasp-phase env step (FLOPs, counted from the
    /// networks' architectures; `None` for the single-agent methods), averaged over the measured
    /// steps (the first batch's steps have no update): the arithmetic floor of a training step
    /// at the method's update schedule.
    pub update_flops_per_env_step: Option<f64>,
    /// The updates' arithmetic rate, `update_gflop / update_s` (GFLOP/s): against
    /// [`BenchTrainReport::machine_gemm_gflop_per_s`], measured in the same run, how far the
    /// updates are from their floor.
    pub update_gflop_per_s: Option<f64>,
    /// The machine's arithmetic rate on the same threads, measured before the training
    /// (GFLOP/s, [`vt_nets::machine_gemm_gflop_per_s`]: large f32 products on every thread).
    pub machine_gemm_gflop_per_s: f64,
    /// The most env steps per second the method's update schedule allows on this machine:
    /// `machine_gemm_gflop_per_s / update_flops_per_env_step`, i.e. with every update FLOP at the
    /// machine's rate and the rollouts free. A throughput goal above it needs less update
    /// arithmetic per env step (batch, schedule, network sizes), not faster code.
    pub update_bound_env_steps_per_s: Option<f64>,
}

/// Trains the grasp phase of `cfg`'s method for about `seconds` of wall time from an
/// untrained approach actor (its quality does not change the cost of a step) in a scratch
/// directory, learning from the first batch on, without evaluations or checkpoints, and reports
/// the throughput. The threads are rayon's global pool (the caller sets it).
pub fn bench_train(cfg: &TrainConfig, seconds: f64) -> Result<BenchTrainReport> {
    let mut cfg = cfg.resolved();
    let g = &mut cfg.grasp_training;
    g.env_steps = u64::MAX / 4;
    g.eval_every = 0;
    g.checkpoint_every = u64::MAX / 4;
    g.log_every = u64::MAX / 4;
    g.maddpg.learning_starts = g.maddpg.batch_size as u64;
    cfg.validate()?;
    let setup = Setup::new(&cfg)?;
    let dir = std::env::temp_dir().join(format!("vt-magic-bench-train-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|source| TaskError::Io {
        path: dir.clone(),
        source,
    })?;
    let run = RunDir(dir.clone());
    let approach = Actors::build(&cfg, &setup)?.approach;
    let machine_gflop_per_s = vt_nets::machine_gemm_gflop_per_s(0.5);
    let stop = AtomicBool::new(false);
    let t0 = std::time::Instant::now();
    let mut rounds = 0u64;
    let mut progress = |p: Progress| {
        if let Progress::Grasp { .. } = p {
            rounds += 1;
            if t0.elapsed().as_secs_f64() >= seconds {
                stop.store(true, Ordering::Relaxed);
            }
        }
    };
    let mut learner = build_grasp_learner(&cfg, &setup, approach.as_ref(), false, &mut progress)?;
    let r = train_grasp(
        &run,
        &cfg,
        &setup,
        approach,
        learner.as_mut(),
        false,
        &stop,
        &mut progress,
    )?;
    let wall = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let g = &cfg.grasp_training;
    let updates = if cfg.method.single_agent() {
        rounds
    } else {
        r.env_steps.saturating_sub(g.maddpg.learning_starts) / g.maddpg.update_every.max(1)
            * g.maddpg.gradient_steps as u64
    };
    let update_flops = r.update_gflop.map(|g| g * 1e9 / r.env_steps.max(1) as f64);
    Ok(BenchTrainReport {
        method: cfg.method.name(),
        object: cfg.object.clone(),
        env_steps_per_s: r.env_steps as f64 / wall,
        updates_per_s: updates as f64 / wall,
        env_steps: r.env_steps,
        wall_s: wall,
        rollout_s: r.rollout_s,
        update_s: r.update_s,
        update_flops_per_env_step: update_flops,
        update_gflop_per_s: r.update_gflop.map(|g| g / r.update_s.max(1e-9)),
        machine_gemm_gflop_per_s: machine_gflop_per_s,
        update_bound_env_steps_per_s: update_flops.map(|f| machine_gflop_per_s * 1e9 / f.max(1.0)),
    })
}
