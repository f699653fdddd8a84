//! Using the crates as a library: run the scripted executor on one object's reference grasp in
//! the rapier backend and print each trial (what `vt-magic scripted` does, without the CLI).
//!
//! `cargo run --release --example scripted_grasp -- [OBJECT] [TRIALS]` (default: ball, 5).

use vt_tasks::eval::{run_trial, EvalConfig};
use vt_tasks::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::{eval_config_for, grasp_path, GraspScene, SceneConfig};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let object = args.next().unwrap_or_else(|| "ball".into());
    let trials: u64 = args.next().map(|t| t.parse()).transpose()?.unwrap_or(5);
    let scene = GraspScene::new(&SceneConfig::default(), &object, None)?;
    let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
    let mut policy = ScriptedGrasp::new(
        scene.spec.robot.clone(),
        scene.hand.clone(),
        grasp,
        ScriptConfig::default(),
    )?;
    let mut sim = scene.sim()?;
    // The protocol of the paper, measured at the object's centre of mass.
    let cfg = eval_config_for(&scene, &EvalConfig::default());
    for seed in 0..trials {
        let (r, _) = run_trial(&mut sim, &scene.hand, &mut policy, &cfg, seed, None)?;
        println!(
            "{object} trial {seed}: {} (rise {:.3} m, held {:.1} s){}",
            if r.success { "success" } else { "failure" },
            r.max_rise_m,
            r.held_s,
            r.failure.map(|f| format!(": {f}")).unwrap_or_default()
        );
    }
    Ok(())
}
