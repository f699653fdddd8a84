//! Running the scripted executor over objects (the `scripted` and `eval-scripted` commands).

use crate::eval::{evaluate_object, markdown_tables, EvalConfig, ObjectReport, ShakeConfig};
use crate::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use crate::grasp::ReferenceGrasp;
use crate::task::assets::asset_path;
use crate::task::grasp_scene::{GraspScene, SceneConfig};
use crate::Result;
use rayon::prelude::*;
use serde::Serialize;

/// The reference grasp file of an object (`assets/grasps/<name>.toml`).
pub fn grasp_path(object: &str) -> std::path::PathBuf {
    asset_path(format!("grasps/{object}.toml"))
}

/// The object's centre of mass in its frame (what the harness measures the lift at).
pub fn object_com(scene: &GraspScene) -> [f32; 3] {
    let c = scene.object.center_of_mass();
    [c.x as f32, c.y as f32, c.z as f32]
}

/// Points of the object's surface, object frame, ~1 cm apart (what the harness checks is off
/// the table during the hold).
pub fn object_points(scene: &GraspScene) -> Vec<[f32; 3]> {
    scene
        .object
        .surface_points(0.01)
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect()
}

/// The evaluation protocol for the scene's object: `base` with the object's centre of mass
/// and surface points filled in.
pub fn eval_config_for(scene: &GraspScene, base: &EvalConfig) -> EvalConfig {
    EvalConfig {
        object_com: object_com(scene),
        object_points: object_points(scene),
        ..base.clone()
    }
}

/// A full evaluation of one method over objects.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    /// The method.
    pub method: String,
    /// The simulator backend the trials ran on (its [`vt_sim::Simulator::name`]).
    pub backend: String,
    /// Per object, in the order given.
    pub objects: Vec<(String, ObjectReport)>,
    /// Mean success rate over the objects.
    pub average_success_rate: f64,
    /// Table 1 layout (Markdown).
    pub table1_markdown: String,
    /// Table 2 layout (Markdown), if the shake test ran.
    pub table2_markdown: String,
}

/// Evaluates the scripted executor on each object (objects in parallel on rayon's pool; each
/// resolved by [`crate::resolve_object`]). `progress(object_index, trials_done)` is called as
/// trials finish.
pub fn eval_scripted(
    objects: &[vt_sim::ObjectSpec],
    scene_cfg: &SceneConfig,
    eval_cfg: &EvalConfig,
    script: &ScriptConfig,
    shake: Option<&ShakeConfig>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<EvalReport> {
    let reports: Vec<Result<(String, ObjectReport)>> = objects
        .par_iter()
        .enumerate()
        .map(|(i, object)| {
            let scene = GraspScene::for_object(scene_cfg, object.clone(), None)?;
            let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
            let mut policy = ScriptedGrasp::new(
                scene.spec.robot.clone(),
                scene.hand.clone(),
                grasp,
                script.clone(),
            )?;
            let mut sim = scene.sim()?;
            let eval_cfg = eval_config_for(&scene, eval_cfg);
            let shake = shake.map(|s| s.for_object(&scene.object.name));
            let r = evaluate_object(
                &mut sim,
                &scene.hand,
                &mut policy,
                &eval_cfg,
                shake.as_ref(),
                |k| progress(i, k),
            )?;
            Ok((scene.object.name.clone(), r))
        })
        .collect();
    let objects = reports.into_iter().collect::<Result<Vec<_>>>()?;
    let avg =
        objects.iter().map(|(_, r)| r.success_rate).sum::<f64>() / objects.len().max(1) as f64;
    let (t1, t2) = markdown_tables("Scripted", &objects);
    Ok(EvalReport {
        backend: scene_cfg.backend.clone(),
        method: "scripted".into(),
        average_success_rate: avg,
        table1_markdown: t1,
        table2_markdown: if shake.is_some() { t2 } else { String::new() },
        objects,
    })
}
