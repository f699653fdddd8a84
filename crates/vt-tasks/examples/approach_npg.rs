//! Trains the approach phase with NPG on one object and evaluates it on the evaluation
//! placements (experiment driver; the `vt-magic train` command is the product).
//! `cargo run --release -p vt-tasks --example approach_npg -- OBJECT ITERS [NUM_TRAJ] [LOGSTD]`
use vt_marl::{Npg, NpgConfig};
use vt_sim::RapierSim;
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::observe::GraspTargets;
use vt_tasks::*;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let obj = a.get(1).cloned().unwrap_or("ball".into());
    let iters: usize = a.get(2).map_or(30, |s| s.parse().unwrap());
    let ntraj: usize = a.get(3).map_or(20, |s| s.parse().unwrap());
    let logstd: f32 = a.get(4).map_or(-0.5, |s| s.parse().unwrap());
    let scene = GraspScene::new(&SceneConfig::default(), &obj, None)?;
    let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
    let cfg = ApproachConfig::default();
    let mut envs = Vec::new();
    for _ in 0..2 {
        let sim = RapierSim::new(scene.spec.clone())?;
        envs.push(ApproachEnv::new(sim, &scene.hand, &grasp, cfg.clone())?.forbid_seeds(0..50));
    }
    let spec = vt_marl::Env::spec(&envs[0]).clone();
    let mut npg = Npg::new(
        NpgConfig {
            num_traj: ntraj,
            init_log_std: logstd,
            seed: 7,
            ..Default::default()
        },
        &spec,
    )?;
    let t0 = std::time::Instant::now();
    let mut eval_sim = RapierSim::new(scene.spec.clone())?;
    for it in 0..iters {
        npg.collect(&mut envs)?;
        let st = npg.update()?;
        if it % 5 == 4 || it + 1 == iters {
            let mut driver = ApproachDriver::new(
                &scene.spec.robot,
                &scene.hand,
                &grasp,
                cfg.clone(),
                Box::new(NetActor(npg.policy().mean.clone())),
            )?;
            let r = evaluate_approach(&mut eval_sim, &scene.hand, &mut driver, 1000..1010)?;
            println!(
                "it {it} steps {} t {:.0}s {:?} held-out success {:.2} mean steps {:.0} dists {:?}",
                vt_marl::Learner::env_steps(&npg),
                t0.elapsed().as_secs_f64(),
                st.values,
                r.success_rate,
                r.mean_steps_to_success,
                r.results.iter().map(|x| (x.3 * 1000.0).round()).collect::<Vec<_>>()
            );
        }
    }
    let mut driver = ApproachDriver::new(
        &scene.spec.robot,
        &scene.hand,
        &grasp,
        cfg.clone(),
        Box::new(NetActor(npg.policy().mean.clone())),
    )?;
    let r = evaluate_approach(&mut eval_sim, &scene.hand, &mut driver, 0..50)?;
    // Trace the failures: grasp-point error every 10 steps.
    for &(seed, ok, _, _) in r.results.iter().filter(|x| !x.1).take(4) {
        let mut ep = HandEpisode::new(&scene.hand, scene.spec.robot.num_dofs(), 5, ObjectProbe::default());
        ep.reset(&mut eval_sim, seed)?;
        driver.reset(&ep.obs, &ep.commands);
        let pre = GraspTargets::new(&scene.spec.robot, &scene.hand, &grasp, 0.05)?;
        let mut line = String::new();
        for k in 0..150 {
            driver.act(&ep.obs, &mut ep.commands)?;
            let _ = ep.advance(&mut eval_sim);
            driver.observe(&ep.obs);
            if k % 10 == 0 {
                let e = pre.pregrasp_point(&ep.obs.object_pose) - ep.obs.grasp_point;
                line += &format!(" [{:.0} {:.0} {:.0}]", e.x * 1e3, e.y * 1e3, e.z * 1e3);
            }
        }
        println!("seed {seed} ok {ok} q_arm {:?} err(mm):{line}", &ep.obs.q[..6]);
    }
    println!(
        "EVAL 0..49: success {:.2} mean steps {:.1} wall {:.0}s",
        r.success_rate,
        r.mean_steps_to_success,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
