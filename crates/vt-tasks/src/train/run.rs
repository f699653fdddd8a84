//! Training and evaluating a run: [`train`] / [`train_with`] run both phases into a run
//! directory; [`load_run`], [`eval_run`] and [`eval_approach`] read one back.

use super::approach::{train_approach, ApproachCache};
use super::grasp_loop::{build_grasp_learner, train_grasp};
use super::networks::Actors;
use super::{RunDir, Setup, TrainConfig};
use crate::envs::approach::{ApproachDriver, NetActor};
use crate::eval::objects::eval_config_for;
use crate::eval::EvalConfig;
use crate::io::write_atomic;
use crate::{evaluate_approach, Result, TaskError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use vt_sim::Simulator;

/// What the progress callback is told.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// An approach iteration finished: (iteration, of, held-aside success if evaluated).
    Approach(usize, usize, Option<f64>),
    /// A grasp round finished.
    Grasp {
        /// Env steps so far.
        env_steps: u64,
        /// The budget.
        budget: u64,
        /// Mean team return of recent episodes.
        recent_return: f64,
        /// Fraction of recent training episodes ending in a stable grasp.
        recent_success: f64,
    },
    /// A line worth logging.
    Note(String),
}

/// What a finished (or interrupted) training run reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainReport {
    /// The run directory.
    pub run: PathBuf,
    /// Grasp-phase env steps.
    pub env_steps: u64,
    /// Approach-phase env steps.
    pub approach_env_steps: u64,
    /// Wall time of the whole run so far (s).
    pub wall_s: f64,
    /// Held-aside approach success of the selected approach actor.
    pub approach_success: f64,
    /// Success of the last periodic evaluation (held-aside seeds), if any.
    pub final_eval_success: Option<f64>,
    /// Whether it stopped before its budget (Ctrl-C).
    pub interrupted: bool,
    /// Seconds spent in rollouts (physics and acting) by this process: a resumed run counts
    /// from its resume (unlike `wall_s`, which continues the metrics' clock), so a `--resume` of
    /// a finished run reports 0.
    pub rollout_s: f64,
    /// Seconds spent feeding the learner (its updates), by this process (see `rollout_s`).
    pub update_s: f64,
    /// Floating-point work of this process's updates (GFLOP, counted from the networks'
    /// architectures: `vt_marl::Maddpg::update_flops`); `None` for the single-agent methods.
    pub update_gflop: Option<f64>,
}

/// Trains (or, with `resume`, continues) the run in `dir` with `cfg`. `stop` is checked at
/// round boundaries (Ctrl-C): the run then checkpoints and returns with `interrupted`.
pub fn train(
    dir: &Path,
    cfg: &TrainConfig,
    resume: bool,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport> {
    train_with(dir, cfg, resume, None, stop, progress)
}

/// [`train`], sharing the approach phase through `approach_cache` ([`ApproachCache`]): a run
/// whose approach (object, seed, scene, approach settings) is in the cache copies it instead of
/// training it, and a run that trains one puts it there. Why: every method of one object and
/// seed starts from the same approach policy (the paper's comparison), and training it again
/// for each method cost 29–114 s a run.
pub fn train_with(
    dir: &Path,
    cfg: &TrainConfig,
    resume: bool,
    approach_cache: Option<&Path>,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport> {
    let cfg = &cfg.resolved();
    cfg.validate()?;
    let run = RunDir(dir.to_path_buf());
    // Held to the end: a second trainer of this directory stops here, having written nothing.
    let _lock = crate::RunLock::acquire(dir)?;
    if resume {
        let on_disk = TrainConfig::load(&run.config())?;
        if on_disk != *cfg {
            return Err(TaskError::Config {
                path: run.config(),
                element: "config".into(),
                message: "differs from the settings given for --resume (resume with the run's own config)".into(),
            });
        }
    } else {
        if run.config().exists() {
            return Err(TaskError::Config {
                path: run.config(),
                element: "run directory".into(),
                message: "already holds a run; use --resume to continue it or another --out".into(),
            });
        }
        write_atomic(&run.config(), cfg.to_toml().as_bytes())?;
    }
    let setup = Setup::new(cfg)?;
    // A mesh or URDF object: its generated object file beside the run, to see and edit.
    crate::write_generated_object(&setup.scene.object, dir)?;
    // 1. Approach.
    let cache = approach_cache.map(|c| ApproachCache::new(c, cfg, &setup));
    let mut approach_resume = resume;
    if let Some(c) = &cache {
        if !(resume && run.approach_learner().exists()) && c.fetch(&run)? {
            progress(Progress::Note(format!(
                "the approach phase comes from {}",
                c.dir.display()
            )));
            approach_resume = true;
        }
    }
    let (approach, approach_success, approach_steps, approach_wall) =
        train_approach(&run, cfg, &setup, approach_resume, progress)?;
    if let Some(c) = &cache {
        c.publish(&run)?;
    }
    // 2. Grasp.
    let resuming = resume && run.grasp_learner().exists();
    let mut learner = build_grasp_learner(cfg, &setup, approach.as_ref(), resuming, progress)?;
    let mut report = train_grasp(
        &run,
        cfg,
        &setup,
        approach,
        learner.as_mut(),
        resume,
        stop,
        progress,
    )?;
    report.approach_success = approach_success;
    report.approach_env_steps = approach_steps;
    report.wall_s += approach_wall;
    Ok(report)
}

/// Loads a run's config and actors and builds its harness policy.
pub fn load_run(dir: &Path) -> Result<(TrainConfig, Setup, Actors)> {
    let run = RunDir(dir.to_path_buf());
    let cfg = TrainConfig::load(&run.config())?;
    let setup = Setup::new(&cfg)?;
    if !run.policy().exists() {
        return Err(TaskError::Config {
            path: run.policy(),
            element: "policy".into(),
            message: "missing: the run has not reached its first checkpoint".into(),
        });
    }
    let actors = Actors::load(&run.policy(), &cfg, &setup)?;
    Ok((cfg, setup, actors))
}

/// The run's approach actor alone on the placements of `eval` (docs/design.md §4: success is
/// T_t > 30): what `eval --approach-only` reports, without the grasp trials.
pub fn eval_approach(dir: &Path, eval: &EvalConfig) -> Result<crate::ApproachReport> {
    let (cfg, setup, actors) = load_run(dir)?;
    let mut sim = setup.sim()?;
    approach_on(&cfg, &setup, &actors, &mut sim, eval)
}

fn approach_on<S: Simulator>(
    cfg: &TrainConfig,
    setup: &Setup,
    actors: &Actors,
    sim: &mut S,
    eval: &EvalConfig,
) -> Result<crate::ApproachReport> {
    let mut driver = ApproachDriver::new(
        &setup.scene.spec.robot,
        &setup.scene.hand,
        &setup.grasp,
        cfg.approach.clone(),
        Box::new(NetActor(actors.approach.clone())),
    )?;
    evaluate_approach(
        sim,
        &setup.scene.hand,
        &mut driver,
        eval.first_seed..eval.first_seed + eval.trials as u64,
    )
}

/// Evaluates a trained run with the harness (the scripted executor's success definition,
/// seeds and shake test): `eval.trials` trials from `eval.first_seed` (the object's centre of
/// mass and surface points are filled in here), then the shake test if `shake` is given.
pub fn eval_run(
    dir: &Path,
    eval: &EvalConfig,
    shake: Option<&crate::eval::ShakeConfig>,
    progress: &mut dyn FnMut(usize),
) -> Result<crate::EvalReport> {
    let (cfg, setup, actors) = load_run(dir)?;
    let mut policy = actors.policy(&cfg, &setup)?;
    let mut sim = setup.sim()?;
    let eval_cfg = eval_config_for(&setup.scene, eval);
    let shake = shake.map(|s| s.for_object(&setup.scene.object.name));
    let r = crate::eval::evaluate_object(
        &mut sim,
        &setup.scene.hand,
        &mut policy,
        &eval_cfg,
        shake.as_ref(),
        progress,
    )?;
    // The approach phase alone on the same placements (cheap: no grasp, no hold).
    let approach = approach_on(&cfg, &setup, &actors, &mut sim, eval)?;
    let r = crate::eval::ObjectReport {
        approach_success_rate: Some(approach.success_rate),
        ..r
    };
    let objects = vec![(setup.scene.object.name.clone(), r)];
    let (t1, t2) = crate::eval::markdown_tables(cfg.method.name(), &objects);
    Ok(crate::EvalReport {
        method: cfg.method.name().into(),
        backend: sim.name().into(),
        average_success_rate: objects[0].1.success_rate,
        table1_markdown: t1,
        table2_markdown: if shake.is_some() { t2 } else { String::new() },
        objects,
    })
}
