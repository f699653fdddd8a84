//! Choosing a reference grasp by physics: the synthesised candidate the scripted executor
//! lifts and holds ([`select_by_physics`]), the physics check `grasps synth` runs.

use crate::eval::eval_config_for;
use crate::eval::{EvalConfig, ShakeConfig};
use crate::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use crate::grasp::ReferenceGrasp;
use crate::task::grasp_scene::{GraspScene, SceneConfig};
use crate::Result;
use serde::Serialize;

/// What [`select_by_physics`] measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhysicsCheck {
    /// Successes (of the seeds) of each candidate tried, best geometric first.
    pub successes: Vec<usize>,
    /// Index of the chosen candidate.
    pub chosen: usize,
    /// The chosen candidate's shake test along x, y, z (empty if not shaken).
    pub shake: Vec<crate::eval::ShakeResult>,
}

/// Picks, among synthesised candidates (best geometric quality first), the first that the
/// scripted executor lifts and holds on every one of `seeds` (placements drawn as in the
/// evaluation, from seeds the evaluation does not use) and, if `shake` is given, that holds on
/// through the shake test along x, y and z (one seed each); else the one with the most
/// successes, then the most half-periods of shaking survived. This is the physics sanity check
/// of issue 3 folded into synthesis: a grasp that is force closure on paper but that the
/// simulator cannot hold is not a reference grasp. (Without the shake, the ball's best grasp
/// lifts on every placement and drops under the vertical shake in 5 of 5 tries.)
pub fn select_by_physics(
    scene_cfg: &SceneConfig,
    object: &vt_sim::ObjectSpec,
    mut candidates: Vec<ReferenceGrasp>,
    seeds: &[u64],
    script: &ScriptConfig,
    shake: Option<&ShakeConfig>,
) -> Result<(ReferenceGrasp, PhysicsCheck)> {
    if candidates.is_empty() || seeds.is_empty() {
        return Err(crate::TaskError::Invalid {
            what: format!("physics check of `{}`", object.name),
            message: format!(
                "needs at least one candidate and one seed (got {} and {})",
                candidates.len(),
                seeds.len()
            ),
        });
    }
    let scene = GraspScene::for_object(scene_cfg, object.clone(), None)?;
    let eval = eval_config_for(&scene, &EvalConfig::default());
    let mut sim = scene.sim()?;
    let mut successes = Vec::new();
    // (index, successes, half-periods survived, shakes) of the best so far.
    let mut best: Option<(usize, usize, usize, Vec<crate::eval::ShakeResult>)> = None;
    for (i, g) in candidates.iter().enumerate() {
        let mut policy = ScriptedGrasp::new(
            scene.spec.robot.clone(),
            scene.hand.clone(),
            g.clone(),
            script.clone(),
        )?;
        let mut ok = 0;
        for &s in seeds {
            let (r, _) =
                crate::eval::run_trial(&mut sim, &scene.hand, &mut policy, &eval, s, None)?;
            ok += r.success as usize;
        }
        successes.push(ok);
        let mut shakes = Vec::new();
        if let (Some(sc), true) = (shake, ok == seeds.len() && ok > 0) {
            for axis in 0..3 {
                let seed = seeds[axis % seeds.len()];
                let (_, s) = crate::eval::run_trial(
                    &mut sim,
                    &scene.hand,
                    &mut policy,
                    &eval,
                    seed,
                    Some((sc, axis)),
                )?;
                shakes.extend(s);
            }
        }
        let survived = shakes.iter().map(|s| s.half_periods_survived).sum();
        if best.as_ref().is_none_or(|b| (ok, survived) > (b.1, b.2)) {
            best = Some((i, ok, survived, shakes.clone()));
        }
        let fell = shakes.len() < 3 || shakes.iter().any(|s| s.fell);
        if ok == seeds.len() && (shake.is_none() || !fell) {
            break;
        }
    }
    // `candidates` is not empty, so the loop set `best` at its first iteration.
    let (chosen, _, _, shake) = best.unwrap_or_default();
    Ok((
        candidates.swap_remove(chosen),
        PhysicsCheck {
            successes,
            chosen,
            shake,
        },
    ))
}
