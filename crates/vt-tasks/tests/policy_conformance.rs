//! Issue 13, item 2 (vt-tasks): `GraspPolicy` has a library dummy and a conformance check that
//! can fail; caller mistakes reach no panic (`HandLayout::finger`, `select_by_physics`, the
//! scripted executor's buffers).

use vt_sim::{CommandMode, RapierSim};
use vt_tasks::eval::*;
use vt_tasks::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::*;

fn ball() -> GraspScene {
    GraspScene::new(&SceneConfig::default(), "ball", None).unwrap()
}

#[test]
fn the_dummy_and_the_scripted_executor_pass_check_grasp_policy() {
    let scene = ball();
    let mut sim = RapierSim::new(scene.spec.clone()).unwrap();
    let n = scene.spec.robot.num_dofs();
    check_grasp_policy(&mut DummyGraspPolicy::new(n), &mut sim, &scene.hand, 3, 20).unwrap();
    let mut scripted = ScriptedGrasp::new(
        scene.spec.robot.clone(),
        scene.hand.clone(),
        ReferenceGrasp::load(grasp_path("ball")).unwrap(),
        ScriptConfig::default(),
    )
    .unwrap();
    check_grasp_policy(&mut scripted, &mut sim, &scene.hand, 3, 20).unwrap();
}

/// What a policy may get wrong, one defect at a time.
#[derive(Clone, Copy, Debug)]
enum Defect {
    /// Indexes the command buffer without checking its length (panics on a short one).
    Panics,
    /// Writes what fits and says nothing (silent truncation).
    Truncates,
    /// A NaN command.
    NaN,
    /// Different commands on every episode with the same seed.
    Random,
}

struct Broken {
    defect: Defect,
    calls: u32,
}

impl GraspPolicy for Broken {
    fn name(&self) -> &str {
        "broken"
    }
    fn reset(&mut self, obs: &Observation, _seed: u64) -> vt_tasks::Result<()> {
        if obs.q.len() != 30 {
            return Err(TaskError::Invalid {
                what: "observation".into(),
                message: "not 30 joints".into(),
            });
        }
        Ok(())
    }
    fn act(&mut self, obs: &Observation, cmd: &mut [f32]) -> vt_tasks::Result<Step> {
        self.calls += 1;
        match self.defect {
            Defect::Panics => {
                // Slicing without a length check: panics on a short buffer.
                cmd[..obs.q.len()].copy_from_slice(&obs.q);
            }
            Defect::Truncates => {
                let n = cmd.len().min(obs.q.len());
                cmd[..n].copy_from_slice(&obs.q[..n]);
            }
            Defect::NaN => {
                cmd.copy_from_slice(&obs.q);
                cmd[3] = f32::NAN;
            }
            Defect::Random => {
                cmd.copy_from_slice(&obs.q);
                cmd[0] += self.calls as f32 * 1e-4;
            }
        }
        Ok(Step::Continue(CommandMode::Position))
    }
}

#[test]
fn check_grasp_policy_catches_each_defect() {
    let scene = ball();
    let mut sim = RapierSim::new(scene.spec.clone()).unwrap();
    for (defect, check) in [
        (Defect::Panics, "caller mistakes"),
        (Defect::Truncates, "caller mistakes"),
        (Defect::NaN, "finite commands"),
        (Defect::Random, "determinism"),
    ] {
        let mut p = Broken { defect, calls: 0 };
        match check_grasp_policy(&mut p, &mut sim, &scene.hand, 3, 10) {
            Err(TaskError::Conformance { check: c, .. }) => assert_eq!(c, check, "{defect:?}"),
            other => panic!("{defect:?} passed: {other:?}"),
        }
    }
}

#[test]
fn caller_mistakes_are_errors_not_panics() {
    let scene = ball();
    // The arm is not a finger.
    assert!(scene.hand.finger(Part::Arm).is_none());
    assert!(scene.hand.finger(Part::Index).is_some());
    // No candidates, no seeds.
    let object = scene.object.clone();
    for (cands, seeds) in [
        (vec![], vec![1u64]),
        (
            vec![ReferenceGrasp::load(grasp_path("ball")).unwrap()],
            vec![],
        ),
    ] {
        let r = select_by_physics(
            &SceneConfig::default(),
            &object,
            cands,
            &seeds,
            &ScriptConfig::default(),
            None,
        );
        assert!(matches!(r, Err(TaskError::Invalid { .. })), "{:?}", r.err());
    }
    // The scripted executor before a reset, and with a wrong buffer.
    let mut scripted = ScriptedGrasp::new(
        scene.spec.robot.clone(),
        scene.hand.clone(),
        ReferenceGrasp::load(grasp_path("ball")).unwrap(),
        ScriptConfig::default(),
    )
    .unwrap();
    let mut sim = RapierSim::new(scene.spec.clone()).unwrap();
    let mut ep = HandEpisode::new(&scene.hand, 30, 5, ObjectProbe::default());
    ep.reset(&mut sim, 0).unwrap();
    assert!(
        scripted.act(&ep.obs, &mut [0.0; 30]).is_err(),
        "act before reset"
    );
    scripted.reset(&ep.obs, 0).unwrap();
    assert!(scripted.act(&ep.obs, &mut [0.0; 29]).is_err());
    assert!(scripted.act(&ep.obs, &mut [0.0; 30]).is_ok());
}
