//! The scripted executor's closing path: a grasp with a via posture closes through it (the
//! water bottle's thumb, which a straight line in joint space would drive into the bottle), a
//! grasp without one closes along the straight line.

use vt_sim::RapierSim;
use vt_tasks::eval::*;
use vt_tasks::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::*;

/// Wraps a policy and records the range of one joint's commands.
struct Recorder<P> {
    inner: P,
    joint: usize,
    range: (f32, f32),
}

impl<P: GraspPolicy> GraspPolicy for Recorder<P> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self, obs: &Observation, seed: u64) -> vt_tasks::Result<()> {
        self.range = (f32::INFINITY, f32::NEG_INFINITY);
        self.inner.reset(obs, seed)
    }
    fn act(&mut self, obs: &Observation, cmd: &mut [f32]) -> vt_tasks::Result<Step> {
        let step = self.inner.act(obs, cmd)?;
        let v = cmd[self.joint];
        self.range = (self.range.0.min(v), self.range.1.max(v));
        Ok(step)
    }
}

/// One seeded trial of the bottle's grasp `grasp`: (success, range of THJ4's commands).
fn bottle_trial(grasp: ReferenceGrasp) -> (bool, (f32, f32)) {
    let scene = GraspScene::new(&SceneConfig::default(), "water_bottle", None).unwrap();
    let joint = scene.spec.robot.joint_id("THJ4").unwrap().0;
    let inner = ScriptedGrasp::new(
        scene.spec.robot.clone(),
        scene.hand.clone(),
        grasp,
        ScriptConfig::default(),
    )
    .unwrap();
    let mut policy = Recorder {
        inner,
        joint,
        range: (0.0, 0.0),
    };
    let mut sim = RapierSim::new(scene.spec.clone()).unwrap();
    let cfg = eval_config_for(&scene, &EvalConfig::default());
    let (r, _) = run_trial(&mut sim, &scene.hand, &mut policy, &cfg, 0, None).unwrap();
    (r.success, policy.range)
}

#[test]
fn the_water_bottle_closes_through_its_via_and_is_held() {
    let g = ReferenceGrasp::load(grasp_path("water_bottle")).unwrap();
    let via = g
        .via
        .iter()
        .find(|(n, _)| n == "THJ4")
        .expect("a thumb via")
        .1;
    let reference = g.joint("THJ4").unwrap();
    // The via turns the thumb further than its reference: a straight path would not go there.
    assert!(via < reference - 0.3, "via {via}, reference {reference}");
    let (success, (lo, hi)) = bottle_trial(g);
    assert!(success, "the bottle was not held");
    assert!(
        (lo as f64 - via).abs() < 0.02,
        "THJ4 went down to {lo}, via {via}"
    );
    assert!(hi <= 1e-6, "THJ4 went up to {hi}");
}

#[test]
fn without_its_via_the_thumb_closes_straight_and_the_bottle_is_not_held() {
    let mut g = ReferenceGrasp::load(grasp_path("water_bottle")).unwrap();
    let reference = g.joint("THJ4").unwrap() as f32;
    g.via.clear();
    let (success, (lo, hi)) = bottle_trial(g);
    // Straight from open (0) to the reference: never beyond either.
    assert!(lo >= reference - 1e-4 && hi <= 1e-6, "THJ4 in [{lo}, {hi}]");
    assert!(!success, "held without the via: the via is not needed");
}

#[test]
fn the_physics_check_passes_over_a_grasp_that_the_shake_test_drops() {
    // A ball grasp that lifts on every placement but drops under the vertical shake (kept by
    // the physics check before it shook), then the shipped one.
    let dropped = ReferenceGrasp::load(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/ball_dropped_by_the_vertical_shake.toml"),
    )
    .unwrap();
    let shipped = ReferenceGrasp::load(grasp_path("ball")).unwrap();
    let candidates = vec![dropped.clone(), shipped.clone()];
    let cfg = SceneConfig::default();
    // The fixture was found under a 11.5 cm lift (the default until 2026-12-24); at the
    // default 13 cm it survives the shake, so the test keeps the script it was found with.
    let script = ScriptConfig {
        lift_m: 0.115,
        ..Default::default()
    };
    let shake = ShakeConfig::default();
    let ball = vt_tasks::resolve_object("ball", &Default::default()).unwrap();
    let (g, check) = select_by_physics(
        &cfg,
        &ball,
        candidates.clone(),
        &[1000],
        &script,
        Some(&shake),
    )
    .unwrap();
    assert_eq!(check.successes, vec![1, 1]);
    assert_eq!(check.chosen, 1);
    assert_eq!(g, shipped);
    assert_eq!(check.shake.len(), 3);
    assert!(check.shake.iter().all(|s| !s.fell), "{:?}", check.shake);
    // Without the shake, the first that lifts is kept.
    let (g, check) = select_by_physics(&cfg, &ball, candidates, &[1000], &script, None).unwrap();
    assert_eq!((check.chosen, check.successes), (0, vec![1]));
    assert!(check.shake.is_empty());
    assert_eq!(g, dropped);
}
