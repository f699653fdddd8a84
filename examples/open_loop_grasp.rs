//! Before spending a training run on an object: can the grasp phase's action space grasp and
//! lift it at all? Plays the training's hand-written exploration prior
//! ([`vt_tasks::train::off_policy::Prior`]) in the grasp env of a run (its config and its trained approach
//! actor): every finger closes fully (a = +1: the reference grasp plus the squeeze), arm and
//! wrist hold the reference posture (a = 0), and after `CLOSE` control steps the lift action is
//! `LIFT` (with the default IK lift, 0.75 raises the palm 15 cm). `STD` is the exploration
//! noise added as in training (0: none). Prints each episode's outcome, the team's return and
//! the object's highest rise, then the count of stable grasps.
//!
//! `cargo run --release --example open_loop_grasp -- RUN_DIR [EPISODES] [CLOSE] [LIFT] [STD]
//! [ARM_RHO]` (defaults 5, 130, 0.75, 0, the run's arm noise correlation). `vt-magic train --steps 0 --object NAME --out DIR` makes a run
//! with only the approach trained. Episodes are seeded 10 000.. (not evaluation seeds).

use vt_tasks::train::load_run;
use vt_tasks::train::off_policy::{play_episode, EpisodeLog, Exploration, PriorEpisode};
use vt_tasks::{GraspEnv, GraspOutcome, NetActor};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or_else(|| {
        anyhow::anyhow!("usage: open_loop_grasp RUN_DIR [EPISODES] [CLOSE] [LIFT] [STD] [ARM_RHO]")
    })?;
    let episodes: u64 = args.next().map(|t| t.parse()).transpose()?.unwrap_or(5);
    let close: usize = args.next().map(|t| t.parse()).transpose()?.unwrap_or(130);
    let lift: f32 = args.next().map(|t| t.parse()).transpose()?.unwrap_or(0.75);
    let std: f32 = args.next().map(|t| t.parse()).transpose()?.unwrap_or(0.0);
    let arm_rho: Option<f32> = args.next().map(|t| t.parse()).transpose()?;
    let (cfg, setup, actors) = load_run(std::path::Path::new(&dir))?;
    let mut env = GraspEnv::new(
        setup.sim()?,
        &setup.scene.hand,
        &setup.grasp,
        setup.eval.probe(),
        cfg.approach.clone(),
        Box::new(NetActor(actors.approach)),
        cfg.grasp.clone(),
    )?;
    anyhow::ensure!(
        env.lift_slot().is_some(),
        "the lift joint is not one of the arm agent's"
    );
    // The prior replaces the actors; they are only there to fill the slots.
    let mut grasp_actors = actors.grasp;
    let explore = Exploration {
        correlation: cfg.grasp_training.exploration.correlation,
        arm_correlation: arm_rho.unwrap_or(cfg.grasp_training.exploration.arm_correlation),
        ..Exploration::default()
    };
    let prior = PriorEpisode {
        close_steps: close,
        lift,
    };
    let mut log = EpisodeLog::default();
    let mut stable = 0;
    for e in 0..episodes {
        play_episode(
            &mut env,
            &mut grasp_actors,
            10_000 + e,
            std,
            &explore,
            Some(prior),
            &mut log,
        )?;
        stable += (env.outcome() == GraspOutcome::Success) as usize;
        println!(
            "{} episode {e}: {:?} after {} steps, approach {}, team return {:.1}, touching at the end: {}",
            cfg.object,
            env.outcome(),
            log.len,
            if env.approach_succeeded() { "ok" } else { "failed" },
            log.returns.iter().sum::<f64>(),
            env.episode().touching(),
        );
    }
    println!(
        "{} of {episodes} stable grasps (close {close}, lift {lift}, std {std})",
        stable
    );
    Ok(())
}
