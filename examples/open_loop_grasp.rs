//! Before spending a training run on an object: can the grasp phase's action space grasp and
//! lift it at all? Plays a hand-written open-loop policy in the grasp env of a run (its
//! config and its trained approach actor): every finger closes fully (a = +1: the reference
//! grasp plus the squeeze), arm and wrist hold the reference posture (a = 0), and after
//! `CLOSE` control steps the hand's lift slide rises (a = `LIFT`, 0.2 m at +1 with the default
//! arm map). Prints each episode's outcome the team's return and the object's highest rise.
//!
//! `cargo run --release --example open_loop_grasp -- RUN_DIR [EPISODES] [CLOSE] [LIFT]`
//! (defaults 5, 130, 0.75). `vt-magic train --steps 0 --object NAME --out DIR` makes a run
//! with only the approach trained. Episodes are seeded 10 000.. (not evaluation seeds).

use vt_marl::ParallelEnv;
use vt_tasks::train::load_run;
use vt_tasks::{GraspEnv, NetActor, Part};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or_else(|| {
        anyhow::anyhow!("usage: open_loop_grasp RUN_DIR [EPISODES] [CLOSE] [LIFT]")
    })?;
    let episodes: u64 = args.next().map(|t| t.parse()).transpose()?.unwrap_or(5);
    let close: usize = args.next().map(|t| t.parse()).transpose()?.unwrap_or(130);
    let lift: f32 = args.next().map(|t| t.parse()).transpose()?.unwrap_or(0.75);
    let (cfg, setup, actors) = load_run(std::path::Path::new(&dir))?;
    let hand = &setup.scene.hand;
    let mut env = GraspEnv::new(
        vt_sim::RapierSim::new(setup.scene.spec.clone())?,
        hand,
        &setup.grasp,
        setup.eval.probe(),
        cfg.approach.clone(),
        Box::new(NetActor(actors.approach)),
        cfg.grasp.clone(),
    )?;
    let spec = env.spec().clone();
    let lift_slot = hand
        .joints(Part::Arm)
        .iter()
        .position(|j| *j == hand.lift)
        .ok_or_else(|| anyhow::anyhow!("the lift joint is not one of the arm agent's"))?;
    let mut obs: Vec<Vec<f32>> = spec.agents.iter().map(|a| vec![0.0; a.obs_dim]).collect();
    let mut actions: Vec<Vec<f32>> = spec
        .agents
        .iter()
        .map(|a| vec![0.0; a.action_space.dim()])
        .collect();
    let mut rewards = vec![0.0f32; spec.agents.len()];
    for e in 0..episodes {
        env.reset(Some(10_000 + e), &mut obs)?;
        let (mut t, mut ret, mut rise) = (0usize, 0.0f64, 0.0f64);
        loop {
            for (i, a) in actions.iter_mut().enumerate() {
                let finger = i >= 2;
                a.fill(if finger { 1.0 } else { 0.0 });
            }
            if t >= close {
                actions[0][lift_slot] = lift;
            }
            let s = env.step(&actions, &mut obs, &mut rewards)?;
            ret += rewards.iter().map(|&r| r as f64).sum::<f64>();
            t += 1;
            rise = rise.max(env.episode().rise());
            if s.terminated || s.truncated {
                break;
            }
        }
        println!(
            "{} episode {e}: {:?} after {t} steps, approach {}, team return {ret:.1}, highest rise {:.3} m, touching at the end: {}",
            cfg.object,
            env.outcome(),
            if env.approach_succeeded() { "ok" } else { "failed" },
            rise,
            env.episode().touching(),
        );
    }
    Ok(())
}
