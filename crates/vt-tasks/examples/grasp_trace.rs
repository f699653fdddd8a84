//! Traces grasp-phase episodes with a constant action (experiment): ball displacement,
//! contacts, grasp-point error. `... --example grasp_trace -- OBJECT SEED ARM_Y FINGER`
use vt_marl::{Learner, Npg, NpgConfig, ParallelEnv};
use vt_sim::{Body, RapierSim, Simulator};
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
    let acfg = ApproachConfig::default();
    let env0 = ApproachEnv::new(RapierSim::new(scene.spec.clone())?, &scene.hand, &grasp, acfg.clone())?;
    let mut npg = Npg::new(NpgConfig { num_traj: 20, init_log_std: -0.5, seed: 7, ..Default::default() }, vt_marl::Env::spec(&env0))?;
    npg.load(std::path::Path::new(&format!("/tmp/approach_{obj}.safetensors")))?;
    let eval = eval_config_for(&scene, &EvalConfig::default());
    let mut env = GraspEnv::new(RapierSim::new(scene.spec.clone())?, &scene.hand, &grasp, eval.probe(), acfg, Box::new(NetActor(npg.policy().mean.clone())), GraspConfig::default())?;
    let spec = env.spec().clone();
    let mut obs = vt_marl::obs_buffers(&spec);
    let mut acts = vt_marl::action_buffers(&spec);
    let mut rew = vec![0.0; 7];
    env.reset(Some(seed), &mut obs)?;
    println!("approach ok {} steps {}", env.approach_succeeded(), Learner::env_steps(&npg));
    let model = scene.spec.robot.clone();
    for t in 0..300 {
        for (i, a) in acts.iter_mut().enumerate() {
            a.fill(if i >= 2 { finger } else { 0.0 });
        }
        acts[0][1] = arm_y; // ARTy: world z
        let s = env.step(&acts, &mut obs, &mut rew)?;
        let ep = env.episode();
        if t % 10 == 0 || s.done() {
            let o = ep.obs.object_pose.translation.vector;
            let mut c = Vec::new();
            env.sim().contacts(&mut c);
            let touch: Vec<String> = c.iter().filter(|c| c.other != Body::Table).map(|c| format!("{}:{:.1}", model.links[c.link.0].name, c.normal_force)).collect();
            let table: Vec<String> = c.iter().filter(|c| c.other == Body::Table).map(|c| format!("{}", model.links[c.link.0].name)).collect();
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
