//! The grasp phase's training loop, one for every method: it owns the schedule — rounds of
//! rollouts and updates, the periodic held-aside evaluation and policy selection, the metrics
//! rows, checkpoints, `stop_at`, Ctrl-C and resume — and drives any [`GraspLearner`].
//!
//! A learner plays and learns one *round* at a time ([`GraspLearner::round`]): an off-policy
//! team (MADDPG/MATD3, [`super::OffPolicyTeam`]) plays one episode per env copy and feeds the
//! transitions to its replay; an on-policy agent (NPG, PPO, [`super::OnPolicyAgent`])
//! collects its batch and updates. Every schedule point (evaluation, metrics row, checkpoint)
//! falls due at the first round boundary at or after a multiple of its interval, and is done
//! once however many multiples the round crossed; the next one is the next multiple after the
//! round's env steps.

use super::metrics::Window;
use super::networks::Actors;
use super::run::{Progress, TrainReport};
use super::run_dir::{checkpoint, plot_curve, select, selection_on_resume, truncate_metrics};
use super::{RunDir, Setup, TrainConfig};
use crate::eval::run_trial;
use crate::Result;
use std::sync::atomic::{AtomicBool, Ordering};
use vt_marl::Learner;
use vt_nets::Network;
use vt_sim::Simulator;

/// Wall time of one round, split into its two parts (s).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RoundTime {
    /// Rollouts: physics, observations, acting.
    pub rollout_s: f64,
    /// Updates: feeding the learner, its gradient steps.
    pub update_s: f64,
}

/// What the grasp loop needs of a learner. Implementations own their env copies (the grasp
/// env, or its single-agent view) and their learner; the loop owns everything else.
pub trait GraspLearner {
    /// Grasp-phase env steps consumed so far, the budget's measure (the single-agent methods
    /// count their demonstration episodes' steps too).
    fn env_steps(&self) -> u64;
    /// Training episodes played so far (the metrics' `episodes` column).
    fn episodes(&self) -> u64;
    /// Plays one round and learns from it (see the module doc), adding its episodes and update
    /// diagnostics to `window`.
    fn round(&mut self, cfg: &TrainConfig, window: &mut Window) -> Result<RoundTime>;
    /// The deterministic grasp actors: the 7 agents' in [`crate::Part::ALL`] order, or the
    /// single agent's policy mean.
    fn actors(&self) -> Vec<Box<dyn Network>>;
    /// The learner, for checkpoints ([`Learner::save`], [`Learner::load`]).
    fn learner(&self) -> &dyn Learner;
    /// The same, mutable.
    fn learner_mut(&mut self) -> &mut dyn Learner;
    /// A resumed run's training episodes so far (from its metrics), for a learner whose
    /// checkpoint does not count them (the default: it does).
    fn resumed_episodes(&mut self, _episodes: u64) {}
    /// Floating-point work of the updates since the learner was built or loaded (FLOPs, from
    /// the networks' architectures), where the learner counts it.
    fn update_flops(&self) -> Option<f64> {
        None
    }
}

/// What the progress says when `grasp_training.stop_at` ends the grasp phase.
fn stopped_note(best: f64, stop_at: f64, steps: u64) -> String {
    format!(
        "held-aside success {best:.2} reached stop_at {stop_at:.2} at {steps} env steps: \
         the grasp phase is done"
    )
}

/// The harness's success (no shake) of `actors` on the held-aside placements 2000.. .
pub(crate) fn held_aside_success<S: Simulator>(
    cfg: &TrainConfig,
    setup: &Setup,
    actors: &Actors,
    sim: &mut S,
) -> Result<f64> {
    let g = &cfg.grasp_training;
    let mut pol = actors.policy(cfg, setup)?;
    let mut ok = 0;
    for s in 0..g.eval_trials as u64 {
        let (r, _) = run_trial(
            sim,
            &setup.scene.hand,
            &mut pol,
            &setup.eval,
            2000 + s,
            None,
        )?;
        ok += r.success as usize;
    }
    Ok(ok as f64 / g.eval_trials.max(1) as f64)
}

/// The first multiple of `every` above `steps` (`u64::MAX` when `every` is 0: never).
fn next_multiple(steps: u64, every: u64) -> u64 {
    steps
        .checked_div(every)
        .map_or(u64::MAX, |k| (k + 1).saturating_mul(every))
}

/// Trains the grasp phase with `learner` (built fresh for `cfg`; with `resume` it is loaded
/// from the run's last checkpoint here) until the budget, `stop_at` or `stop` (Ctrl-C, checked
/// at round boundaries); checkpoints at the end. `approach` is the run's approach actor (saved
/// with the grasp actors).
#[allow(clippy::too_many_arguments)]
pub fn train_grasp(
    run: &RunDir,
    cfg: &TrainConfig,
    setup: &Setup,
    approach: Box<dyn Network>,
    learner: &mut dyn GraspLearner,
    resume: bool,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport> {
    let g = &cfg.grasp_training;
    let t0 = std::time::Instant::now();
    let mut wall0 = 0.0;
    let mut last_eval: Option<f64> = None;
    if resume && run.grasp_learner().exists() {
        learner.learner_mut().load(&run.grasp_learner())?;
        let tail = truncate_metrics(&run.metrics(), learner.env_steps())?;
        wall0 = tail.wall_s;
        last_eval = tail.eval_success;
        learner.resumed_episodes(tail.episodes);
        progress(Progress::Note(format!(
            "resumed the grasp phase at {} env steps",
            learner.env_steps()
        )));
    } else if resume {
        truncate_metrics(&run.metrics(), 0)?;
    }
    let mut window = Window::default();
    let (mut rollout_s, mut update_s) = (0.0, 0.0);
    let flops0 = learner.update_flops();
    let mut next_log = next_multiple(learner.env_steps(), g.log_every);
    let mut next_ckpt = next_multiple(learner.env_steps(), g.checkpoint_every);
    let mut next_eval = next_multiple(learner.env_steps(), g.eval_every);
    // Policy selection (as in the approach phase): the iterates' success swings — measured on
    // the ball with MADDPG, held-aside success 0.8 at 70 k steps, 0.3 at 90 k — so the run
    // keeps the best.
    let mut best_eval = selection_on_resume(run, resume)?;
    let mut interrupted = false;
    let mut eval_sim = setup.sim()?;
    let actors_now = |l: &dyn GraspLearner| Actors {
        approach: approach.clone(),
        grasp: l.actors(),
    };
    // A checkpoint: the learner, the latest actors, and those as the run's policy while no
    // evaluation has selected one.
    let save = |l: &dyn GraspLearner, best: f64| {
        checkpoint(run, cfg, l.learner(), &actors_now(l), best < 0.0)
    };
    while learner.env_steps() < g.env_steps {
        if best_eval >= g.stop_at {
            progress(Progress::Note(stopped_note(
                best_eval,
                g.stop_at,
                learner.env_steps(),
            )));
            break;
        }
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let t = learner.round(cfg, &mut window)?;
        rollout_s += t.rollout_s;
        update_s += t.update_s;
        let steps = learner.env_steps();
        progress(Progress::Grasp {
            env_steps: steps,
            budget: g.env_steps,
            recent_return: window.team_return(),
            recent_success: window.success(),
        });
        if steps >= next_eval {
            next_eval = next_multiple(steps, g.eval_every);
            let actors = actors_now(learner);
            let x = held_aside_success(cfg, setup, &actors, &mut eval_sim)?;
            last_eval = Some(x);
            if x >= best_eval {
                best_eval = x;
                select(run, cfg, &actors, steps, x)?;
            }
        }
        if steps >= next_log {
            next_log = next_multiple(steps, g.log_every);
            let row = window.row(
                steps,
                wall0 + t0.elapsed().as_secs_f64(),
                learner.episodes(),
                last_eval,
            );
            crate::csv_file::append_row(&run.metrics(), &row)?;
            window = Window::default();
            plot_curve(run, cfg)?;
        }
        if steps >= next_ckpt {
            next_ckpt = next_multiple(steps, g.checkpoint_every);
            save(learner, best_eval)?;
        }
    }
    save(learner, best_eval)?;
    plot_curve(run, cfg)?;
    Ok(TrainReport {
        run: run.0.clone(),
        env_steps: learner.env_steps(),
        approach_env_steps: 0,
        wall_s: wall0 + t0.elapsed().as_secs_f64(),
        approach_success: 0.0,
        final_eval_success: last_eval,
        interrupted,
        rollout_s,
        update_s,
        update_gflop: learner
            .update_flops()
            .map(|f| (f - flops0.unwrap_or(0.0)) / 1e9),
    })
}

/// The grasp learner of `cfg`'s method (its [`super::LearnerKind`]) over fresh env copies that
/// start from the `approach` actor. `resuming`: the run continues from a checkpoint (a
/// single-agent method then skips its behaviour cloning, which the checkpoint holds).
pub fn build_grasp_learner(
    cfg: &TrainConfig,
    setup: &Setup,
    approach: &dyn Network,
    resuming: bool,
    progress: &mut dyn FnMut(Progress),
) -> Result<Box<dyn GraspLearner>> {
    use super::on_policy::OnPolicyAgent;
    use super::LearnerKind;
    Ok(match cfg.method.learner() {
        LearnerKind::Maddpg { .. } => Box::new(super::OffPolicyTeam::new(cfg, setup, approach)?),
        LearnerKind::Npg => Box::new(OnPolicyAgent::<vt_marl::Npg>::new(
            cfg, setup, approach, resuming, progress,
        )?),
        LearnerKind::Ppo => Box::new(OnPolicyAgent::<vt_marl::Ppo>::new(
            cfg, setup, approach, resuming, progress,
        )?),
    })
}
