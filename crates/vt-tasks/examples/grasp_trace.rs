//! Traces grasp-phase episodes with a constant action (experiment): ball displacement,
//! contacts, grasp-point error. `... --example grasp_trace -- OBJECT SEED ARM_Y FINGER`
use vt_marl::ParallelEnv;
use vt_sim::{Body, Simulator};
use vt_tasks::eval::EvalConfig;
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::*;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let obj = a.get(1).cloned().unwrap_or("ball".into());
    let seed: u64 = a.get(2).map_or(5000, |s| s.parse().unwrap());
    let arm_y: f32 = a.get(3).map_or(0.0, |s| s.parse().unwrap());
    let finger: f32 = a.get(4).map_or(0.0, |s| s.parse().unwrap());
    let scene = GraspScene::new(&SceneConfig::default(), &obj, None)?;
    let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
    // The approach actor of a trained run (RUN=dir), else the approach is skipped (the hand
    // starts at the scene's initial pose).
    let acfg = ApproachConfig::default();
    let eval = eval_config_for(&scene, &EvalConfig::default());
    // POLICY=1 (with RUN) plays the run's grasp actors (deterministic, plus NOISE) instead of
    // the constant actions.
    let mut grasp_actors: Vec<Box<dyn vt_nets::Network>> = Vec::new();
    let approach: Box<dyn Actor> = match std::env::var("RUN") {
        Ok(dir) => {
            let (_, _, actors) = vt_tasks::train::load_run(std::path::Path::new(&dir))?;
            if std::env::var("POLICY").is_ok() {
                grasp_actors = actors.grasp;
            }
            Box::new(NetActor(actors.approach))
        }
        Err(_) => Box::new(Still),
    };
    let mut env = GraspEnv::new(
        scene.sim()?,
        &scene.hand,
        &grasp,
        eval.probe(),
        acfg,
        approach,
        GraspConfig::default(),
    )?;
    let spec = env.spec().clone();
    let mut obs = vt_marl::obs_buffers(&spec);
    let mut acts = vt_marl::action_buffers(&spec);
    let mut rew = vec![0.0; 7];
    env.reset(Some(seed), &mut obs)?;
    println!("approach ok {}", env.approach_succeeded());
    let model = scene.spec.robot.clone();
    // NOISE=σ adds the training rollouts' AR(1) noise (ρ = 0.9) to every action.
    let sigma: f32 = std::env::var("NOISE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.0);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let mut noise = vec![vec![0.0f32; 6]; 7];
    // CLOSE_AT=t / LIFT_AT=t: the fingers' action is −1 (open) and the lift's 0 before step t
    // (FINGER = 1 closes fully, 0.6 to the reference grasp).
    let at = |k: &str| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .unwrap_or(0)
    };
    let (close_at, lift_at) = (at("CLOSE_AT"), at("LIFT_AT"));
    for t in 0..300 {
        for (i, a) in acts.iter_mut().enumerate() {
            for (k, v) in a.iter_mut().enumerate() {
                let z: f32 =
                    rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut rng);
                // As the rollouts: i.i.d. for the arm and wrist, AR(1) ρ = 0.9 for the fingers.
                noise[i][k] = if i < 2 {
                    sigma * z
                } else {
                    0.9 * noise[i][k] + 0.436 * sigma * z
                };
                let f = if t >= close_at { finger } else { -1.0 };
                *v = (if i >= 2 { f } else { 0.0 }) + noise[i][k];
            }
        }
        if !grasp_actors.is_empty() {
            for i in 0..7 {
                grasp_actors[i].act(&obs[i], &mut acts[i])?;
                for (v, x) in acts[i].iter_mut().zip(&noise[i]) {
                    *v = (*v + x).clamp(-1.0, 1.0);
                }
            }
        }
        if t % 10 == 0 {
            println!(
                "   acts arm {:?} thumb {:?} index {:?}",
                acts[0]
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                acts[2]
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                acts[3]
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
        }
        acts[0][1] = if t >= lift_at { arm_y } else { 0.0 }; // ARTy: world z
        let s = env.step(&acts, &mut obs, &mut rew)?;
        let ep = env.episode();
        if t % 10 == 0 || s.done() {
            let o = ep.obs.object_pose.translation.vector;
            let mut c = Vec::new();
            env.sim().contacts(&mut c);
            let touch: Vec<String> = c
                .iter()
                .filter(|c| c.other != Body::Table)
                .map(|c| format!("{}:{:.1}", model.links[c.link.0].name, c.normal_force))
                .collect();
            let table: Vec<String> = c
                .iter()
                .filter(|c| c.other == Body::Table)
                .map(|c| model.links[c.link.0].name.to_string())
                .collect();
            let e = env.observer().grasp_point_error(&ep.obs);
            println!("t {t} obj ({:.3},{:.3},{:.3}) gp_err ({:.3},{:.3},{:.3}) rew {:?} q_arm {:?} obj:{:?} table:{:?}", o.x, o.y, o.z, e.x, e.y, e.z, rew.iter().map(|r| (r*100.0).round()/100.0).collect::<Vec<_>>(), ep.obs.q[..6].iter().map(|v| (v*1000.0).round()/1000.0).collect::<Vec<_>>(), touch, table);
        }
        if s.done() {
            println!("done {:?}", env.outcome());
            break;
        }
    }
    Ok(())
}

/// An approach actor that holds still.
struct Still;

impl Actor for Still {
    fn act(&mut self, _obs: &[f32], action: &mut [f32]) -> vt_tasks::Result<()> {
        action.fill(0.0);
        Ok(())
    }
}
