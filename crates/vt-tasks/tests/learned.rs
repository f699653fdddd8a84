//! The learned pipeline (issue 10): the two environments pass vt-marl's API checkers, the
//! rewards equal hand-computed values, tactile activation happens exactly at the first
//! hand–object contact, training is deterministic and resumes bit for bit, and bad inputs are
//! typed errors. Every run here is tiny (seconds); real training is `vt-magic train`.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use vt_marl::{check_env, check_parallel_env, ParallelEnv};
use vt_sim::{Body, Contact, LinkId, ObjectId, RapierSim};
use vt_tasks::eval::EvalConfig;
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::task::observe::Tactile;
use vt_tasks::train::{train, FingerNet, Progress, TrainConfig};
use vt_tasks::*;

fn ball() -> (GraspScene, ReferenceGrasp, EvalConfig) {
    let scene = GraspScene::new(&SceneConfig::default(), "ball", None).unwrap();
    let grasp = ReferenceGrasp::load(grasp_path("ball")).unwrap();
    let eval = eval_config_for(&scene, &EvalConfig::default());
    (scene, grasp, eval)
}

/// An approach actor that writes a fixed action (0 = hold still).
struct Constant(f32);

impl Actor for Constant {
    fn act(&mut self, _obs: &[f32], action: &mut [f32]) -> vt_tasks::Result<()> {
        action.fill(self.0);
        Ok(())
    }
}

/// The ball's grasp env with a `max_steps` limit, its approach a 5-step hold-still.
fn ball_grasp_env(max_steps: usize) -> GraspEnv<RapierSim> {
    let (scene, grasp, eval) = ball();
    let cfg = GraspConfig {
        max_steps,
        ..Default::default()
    };
    let acfg = ApproachConfig {
        max_steps: 5,
        ..Default::default()
    };
    let sim = RapierSim::new(scene.spec.clone()).unwrap();
    GraspEnv::new(
        sim,
        &scene.hand,
        &grasp,
        eval.probe(),
        acfg,
        Box::new(Constant(0.0)),
        cfg,
    )
    .unwrap()
}

/// A tiny but complete run: 2 NPG iterations of 4 trajectories, ~600 grasp-phase steps.
pub(crate) fn tiny() -> TrainConfig {
    let mut c = TrainConfig::default();
    c.approach.max_steps = 40;
    c.approach_training.iterations = 2;
    c.approach_training.npg.num_traj = 4;
    c.approach_training.select_every = 1;
    c.approach_training.select_seeds = 2;
    c.grasp.max_steps = 60;
    let g = &mut c.grasp_training;
    g.env_steps = 600;
    g.checkpoint_every = 200;
    g.log_every = 100;
    g.eval_every = 0;
    g.demo_episodes = 1;
    g.maddpg.batch_size = 32;
    g.maddpg.learning_starts = 100;
    g.maddpg.update_every = 4;
    g.maddpg.buffer_capacity = 1000;
    g.critic_hidden = vec![32];
    g.actor_hidden = vec![16];
    if let FingerNet::Fusion(f) = &mut g.fingers {
        f.d_model = 8;
        f.ffn_hidden = 8;
    }
    c
}

#[test]
fn approach_env_passes_check_env() {
    let (scene, grasp, _) = ball();
    let cfg = ApproachConfig {
        max_steps: 20,
        ..Default::default()
    };
    let sim = RapierSim::new(scene.spec.clone()).unwrap();
    let mut env = ApproachEnv::new(sim, &scene.hand, &grasp, cfg).unwrap();
    let r = check_env(&mut env, 1234, 40).unwrap();
    assert!(r.episodes >= 2 && r.steps >= 40, "{r:?}");
}

#[test]
fn grasp_env_passes_check_parallel_env() {
    let mut env = ball_grasp_env(20);
    let spec = env.spec().clone();
    assert_eq!(spec.agents.len(), 7);
    let dims: Vec<usize> = spec.agents.iter().map(|a| a.action_space.dim()).collect();
    assert_eq!(dims, [6, 2, 5, 4, 4, 4, 5], "the paper's action counts");
    let r = check_parallel_env(&mut env, 99, 40).unwrap();
    assert!(r.episodes >= 2, "{r:?}");
}

/// The exploration prior: drawn for the fraction of episodes its schedule says (none after
/// `until`, the same draw for the same seed), and a prior episode closes every finger fully,
/// holds arm and wrist at the reference and lifts only after its closing steps.
#[test]
fn prior_episodes_close_every_finger_and_lift_after_the_closing() {
    use vt_tasks::train::off_policy::{play_episode, EpisodeLog, Exploration, Prior, PriorEpisode};
    let prior = Prior::default();
    let drawn = (0..2000u64)
        .filter(|&s| prior.draw(s, 0, 100_000).is_some())
        .count();
    assert!(
        (500..700).contains(&drawn),
        "{drawn} of 2000 at fraction 0.3"
    );
    assert!((0..200u64).all(|s| prior.draw(s, 100_000, 100_000).is_none()));
    let half = Prior {
        until: 0.5,
        ..Prior::default()
    };
    assert!((0..200u64).all(|s| half.draw(s, 50_000, 100_000).is_none()));
    assert!((0..200u64).any(|s| half.draw(s, 20_000, 100_000).is_some()));
    assert_eq!(prior.draw(7, 0, 10), prior.draw(7, 0, 10));
    let p = Prior {
        fraction: 1.0,
        ..Prior::default()
    };
    for s in 0..50 {
        let e = p.draw(s, 0, 10).unwrap();
        assert!((100..=160).contains(&e.close_steps) && (0.6..=0.9).contains(&e.lift));
    }
    let mut env = ball_grasp_env(25);
    let spec = env.spec().clone();
    let lift = env.lift_slot().expect("the arm agent has the lift");
    // Randomly initialised actors: the prior must replace them.
    let mut actors: Vec<Box<dyn vt_nets::Network>> = spec
        .agents
        .iter()
        .map(|a| {
            let net = vt_nets::ActorConfig {
                obs_dim: a.obs_dim,
                act_dim: a.action_space.dim(),
                hidden: vec![8],
                ..Default::default()
            }
            .build::<f32>(5)
            .unwrap();
            Box::new(net) as Box<dyn vt_nets::Network>
        })
        .collect();
    let mut log = EpisodeLog::default();
    let e = PriorEpisode {
        close_steps: 10,
        lift: 0.7,
    };
    play_episode(
        &mut env,
        &mut actors,
        3,
        0.0,
        &Exploration::default(),
        Some(e),
        &mut log,
    )
    .unwrap();
    assert!(log.prior && log.len == 25, "{}", log.len);
    // Demonstrations: every prior episode by default; with `successes_only` only the stable
    // grasps (25 steps lift nothing).
    let only = Prior {
        successes_only: true,
        ..Prior::default()
    };
    assert_ne!(log.outcome, Some(vt_tasks::GraspOutcome::Success));
    assert!(prior.is_demo(&log) && !only.is_demo(&log));
    let mut lifted = log.clone();
    lifted.outcome = Some(vt_tasks::GraspOutcome::Success);
    assert!(prior.is_demo(&lifted) && only.is_demo(&lifted));
    lifted.prior = false;
    assert!(!prior.is_demo(&lifted) && !only.is_demo(&lifted));
    for t in 0..log.len {
        for f in 2..7 {
            assert!(
                log.action(f, t).unwrap().iter().all(|&a| a == 1.0),
                "finger {f} at {t}"
            );
        }
        assert!(log.action(1, t).unwrap().iter().all(|&a| a == 0.0));
        let arm = log.action(0, t).unwrap();
        let want = if t >= 10 { 0.7 } else { 0.0 };
        assert_eq!(arm[lift], want, "lift at {t}");
        assert!(arm.iter().enumerate().all(|(k, &a)| k == lift || a == 0.0));
    }
    // Without the prior the actors act.
    play_episode(
        &mut env,
        &mut actors,
        3,
        0.0,
        &Exploration::default(),
        None,
        &mut log,
    )
    .unwrap();
    assert!(!log.prior);
    assert!(log.action(2, 0).unwrap().iter().all(|&a| a.abs() < 1.0));
}

#[test]
fn rewards_match_hand_computed_values() {
    let a = ApproachConfig::default();
    // Eq. 1-4: −α1·d + α2·T_t − β·Σd_i with α1 10, α2 0.05, β 1.
    let r = approach_reward(&a, 0.1, 4, &[0.01, 0.02, 0.0, 0.0, 0.03]);
    assert!((r - (-1.0 + 0.2 - 0.06)).abs() < 1e-6, "{r}");
    let mut c = PregraspCounter::default();
    assert_eq!(c.count(&a, 0.03), 0, "outside 2 cm: T_t unchanged (Eq. 2)");
    assert_eq!(c.count(&a, 0.02), 1);
    assert_eq!(c.count(&a, 0.5), 1);
    assert!(!c.succeeded(&a));
    let g = GraspConfig::default();
    // Eq. 5: β_f (1 − min(d, d0)/d0)², d0 = 4 cm.
    assert!((g.finger_reward(0.0) - 1.0).abs() < 1e-12);
    assert!((g.finger_reward(0.02) - 0.25).abs() < 1e-12);
    assert_eq!(g.finger_reward(0.04), 0.0);
    assert_eq!(g.finger_reward(0.5), 0.0);
    assert!(
        g.finger_reward(0.01) > g.finger_reward(0.011),
        "closer is better"
    );
    // Eq. 7: −α5 h² + α6 h + α7 = −50·0.01 + 12·0.1 + 0.1 at h = 0.1.
    assert!((g.lift_reward(0.1) - 0.8).abs() < 1e-12);
    assert!(g.lift_reward(0.12) > g.lift_reward(0.1) && g.lift_reward(0.12) > g.lift_reward(0.14));
    // The fingers' share of the lift: all of R_l(h) − R_l(0) by default (0.7 at 10 cm), zero at
    // rest; none with share 0 (the paper's Eq. 5 alone); a share in between scales it.
    assert_eq!(g.finger_team_reward(0.02, 0.0), g.finger_reward(0.02));
    assert!((g.finger_team_reward(0.02, 0.1) - (0.25 + 0.7)).abs() < 1e-12);
    let paper = GraspConfig {
        finger_lift_share: 0.0,
        ..GraspConfig::default()
    };
    assert_eq!(
        paper.finger_team_reward(0.02, 0.1),
        paper.finger_reward(0.02)
    );
    let shared = GraspConfig {
        finger_lift_share: 0.5,
        ..GraspConfig::default()
    };
    assert_eq!(shared.finger_team_reward(0.02, 0.0), 0.25);
    assert!((shared.finger_team_reward(0.02, 0.1) - (0.25 + 0.5 * 0.7)).abs() < 1e-12);
    assert!(GraspConfig {
        finger_lift_share: -1.0,
        ..GraspConfig::default()
    }
    .validate()
    .is_err());
    // Eq. 6: −α3 (d + w·rot) + R_l.
    let r = g.arm_reward(0.02, 0.2, 0.0);
    assert!(
        (r - (-10.0 * (0.02 + 0.05 * 0.2) + 0.1)).abs() < 1e-12,
        "{r}"
    );
}

fn contact(link: LinkId, other: Body, f: f32) -> Contact {
    Contact {
        link,
        other,
        normal_force: f,
        point: nalgebra::Point3::origin(),
        normal: nalgebra::Vector3::z(),
        penetration: 0.0,
    }
}

#[test]
fn tactile_activates_exactly_at_the_first_object_contact() {
    let (scene, _, _) = ball();
    let model = &scene.spec.robot;
    let hand = &scene.hand;
    let mut t = Tactile::new(model, hand).unwrap();
    let n = model.num_dofs();
    let mut ep = HandEpisode::new(hand, n, 5, ObjectProbe::default());
    t.reset(0);
    let index = hand.fingers[1].links[0];
    // The table is felt by the sensor but does not activate the tactile stream.
    ep.obs.contacts = vec![contact(index, Body::Table, 3.0)];
    ep.obs.q.fill(0.1);
    t.update(&ep.obs).unwrap();
    assert!(!t.active);
    assert_eq!(t.finger(1), [0.0; 4], "zero until activation");
    // First object contact: activated, the hand's configuration recorded.
    ep.obs.contacts = vec![contact(index, Body::Object(ObjectId(0)), 2.0)];
    ep.obs.q.fill(0.2);
    ep.obs.time = 1.25;
    t.update(&ep.obs).unwrap();
    assert!(t.active);
    assert_eq!(t.activation_time, 1.25);
    assert!(t.activation_q.iter().all(|&q| q == 0.2));
    assert_eq!(
        t.finger(1),
        [2.0, 0.0, 0.0, 2.0],
        "distal, middle, proximal, sum"
    );
    // Losing contact keeps it active; the readings follow the contacts.
    ep.obs.contacts.clear();
    ep.obs.q.fill(0.3);
    t.update(&ep.obs).unwrap();
    assert!(t.active && t.activation_q[0] == 0.2);
    assert_eq!(t.finger(1), [0.0; 4]);
    t.reset(1);
    assert!(!t.active && t.activation_q.is_empty());
}

#[test]
fn grasp_env_gate_flips_on_the_step_the_hand_first_touches_the_ball() {
    let (scene, grasp, eval) = ball();
    let sim = RapierSim::new(scene.spec.clone()).unwrap();
    // No approach: the hand starts above the ball; descending with open fingers, the palm
    // and thumb reach it.
    let mut env = GraspEnv::new(
        sim,
        &scene.hand,
        &grasp,
        eval.probe(),
        ApproachConfig {
            max_steps: 1,
            ..Default::default()
        },
        Box::new(Constant(0.0)),
        GraspConfig::default(),
    )
    .unwrap();
    let spec = env.spec().clone();
    let mut obs = vt_marl::obs_buffers(&spec);
    let mut acts = vt_marl::action_buffers(&spec);
    let mut rew = vec![0.0; 7];
    env.reset(Some(1 << 33), &mut obs).unwrap();
    let mut touched_at = None;
    for t in 0..200 {
        for a in acts.iter_mut() {
            a.fill(0.0);
        }
        acts[0][1] = -1.0; // the lift slide down
        let s = env.step(&acts, &mut obs, &mut rew).unwrap();
        let touching = env.episode().obs.touching_object();
        let gate = obs[3][obs[3].len() - 1];
        match touched_at {
            None if touching => {
                touched_at = Some(t);
                assert_eq!(gate, 1.0, "activated on the first contact's step");
            }
            None => assert_eq!(gate, 0.0, "step {t}: no contact yet"),
            Some(_) => assert_eq!(gate, 1.0, "stays activated"),
        }
        if s.done() {
            break;
        }
    }
    assert!(touched_at.is_some(), "the descending hand touches the ball");
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// metrics.csv without its wall-time column.
fn metrics_without_wall(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(1);
            c.join(",")
        })
        .collect()
}

#[test]
fn training_is_deterministic_and_resumes_bit_for_bit() {
    let cfg = tiny();
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    let never = AtomicBool::new(false);
    let ra = train(&a, &cfg, false, &never, &mut |_| {}).unwrap();
    assert!(ra.env_steps >= 600 && !ra.interrupted);
    let rb = train(&b, &cfg, false, &never, &mut |_| {}).unwrap();
    assert_eq!(ra.env_steps, rb.env_steps);
    assert_eq!(
        read(&a.join("policy.safetensors")),
        read(&b.join("policy.safetensors"))
    );
    assert_eq!(metrics_without_wall(&a), metrics_without_wall(&b));
    // Interrupted after ~300 steps (Ctrl-C is seen at the next round), then resumed.
    let stop = AtomicBool::new(false);
    let rc = train(&c, &cfg, false, &stop, &mut |p| {
        if let Progress::Grasp { env_steps, .. } = p {
            if env_steps >= 300 {
                stop.store(true, Ordering::SeqCst);
            }
        }
    })
    .unwrap();
    assert!(rc.interrupted && rc.env_steps < 600, "{rc:?}");
    let never = AtomicBool::new(false);
    let rc2 = train(&c, &cfg, true, &never, &mut |_| {}).unwrap();
    assert_eq!(rc2.env_steps, ra.env_steps);
    assert_eq!(
        read(&a.join("policy.safetensors")),
        read(&c.join("policy.safetensors")),
        "the resumed run's actors equal the uninterrupted run's"
    );
    assert_eq!(
        read(&a.join("grasp.safetensors")),
        read(&c.join("grasp.safetensors")),
        "and so do the learner, its replay and its generators"
    );
}

/// `grasp_training.stop_at`: the grasp phase ends at the first held-aside evaluation that
/// reaches it (0: the first evaluation), a resumed finished run trains no further, and above 1
/// the budget runs out.
#[test]
fn the_grasp_phase_stops_once_the_held_aside_success_reaches_stop_at() {
    let mut cfg = tiny();
    cfg.grasp_training.eval_every = 200;
    cfg.grasp_training.eval_trials = 1;
    cfg.grasp_training.stop_at = 0.0;
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let never = AtomicBool::new(false);
    let ra = train(&a, &cfg, false, &never, &mut |_| {}).unwrap();
    let sel: vt_tasks::train::Selected =
        serde_json::from_str(&std::fs::read_to_string(a.join("selected.json")).unwrap()).unwrap();
    assert!(
        (200..600).contains(&ra.env_steps) && sel.env_steps == ra.env_steps,
        "stopped at {} env steps, selected at {}",
        ra.env_steps,
        sel.env_steps
    );
    let ra2 = train(&a, &cfg, true, &never, &mut |_| {}).unwrap();
    assert_eq!(
        ra2.env_steps, ra.env_steps,
        "a resumed finished run trains no further"
    );
    cfg.grasp_training.stop_at = 1.5;
    let rb = train(&b, &cfg, false, &never, &mut |_| {}).unwrap();
    assert!(rb.env_steps >= 600, "{rb:?}");
}

#[test]
fn bad_inputs_are_typed_errors_naming_the_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("bad.toml");
    std::fs::write(&p, "[grasp_training]\nenvz = 2\n").unwrap();
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("envz"), "{e}");
    std::fs::write(&p, "[grasp_training]\nenvs = 0\n").unwrap();
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("grasp_training.envs"), "{e}");
    std::fs::write(&p, "[grasp]\nfinger_d0_m = -1.0\n").unwrap();
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("grasp.finger_d0_m"), "{e}");
    // A partial nested table keeps the task's defaults for the fields it does not set.
    std::fs::write(&p, "[grasp_training.maddpg]\nbatch_size = 64\n").unwrap();
    let c = TrainConfig::load(&p).unwrap();
    assert_eq!(c.grasp_training.maddpg.batch_size, 64);
    assert_eq!(
        c.grasp_training.maddpg.buffer_capacity,
        TrainConfig::default().grasp_training.maddpg.buffer_capacity
    );
    // An object without a reference grasp.
    let obj = tmp.path().join("cube.toml");
    std::fs::write(
        &obj,
        "name = \"cube_without_grasp\"\nmass = 0.1\nfriction = 1.0\n[[parts]]\nshape = \"box\"\nsize = [0.05, 0.05, 0.05]\n",
    )
    .unwrap();
    let cfg = TrainConfig {
        object: obj.display().to_string(),
        ..tiny()
    };
    let never = AtomicBool::new(false);
    let e = train(&tmp.path().join("run"), &cfg, false, &never, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cube_without_grasp") && e.contains("grasps synth"),
        "{e}"
    );
    // A run directory is not overwritten, and --resume needs the same config.
    let dir = tmp.path().join("run2");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("config.toml"), tiny().to_toml()).unwrap();
    let e = train(&dir, &tiny(), false, &never, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("already holds a run"), "{e}");
    let other = TrainConfig { seed: 9, ..tiny() };
    let e = train(&dir, &other, true, &never, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("config.toml") && e.contains("differs"), "{e}");
}

#[test]
fn a_policy_file_of_another_shape_is_a_typed_error_naming_the_tensor() {
    let cfg = tiny();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let never = AtomicBool::new(false);
    train(&dir, &cfg, false, &never, &mut |_| {}).unwrap();
    // Same run, but the config now asks for wider arm actors: the file no longer fits.
    let mut other = cfg.clone();
    other.grasp_training.actor_hidden = vec![24];
    std::fs::write(dir.join("config.toml"), other.to_toml()).unwrap();
    let e = match vt_tasks::train::load_run(&dir) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("loaded a policy of another shape"),
    };
    assert!(
        e.contains("policy.safetensors") && e.contains("agent0"),
        "{e}"
    );
    // A truncated file.
    let p = dir.join("policy.safetensors");
    let bytes = read(&p);
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(dir.join("config.toml"), cfg.to_toml()).unwrap();
    let e = match vt_tasks::train::load_run(&dir) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("loaded a truncated policy"),
    };
    assert!(e.contains("policy.safetensors"), "{e}");
}

/// The grasp phase's lift (issue 10, the duck): with `lift_ik` a full lift action moves every
/// arm and wrist joint to the lifted posture, not only the lift slide (which saturates at its
/// 0.2 m limit); without it only the slide moves.
#[test]
fn the_ik_lift_moves_the_whole_arm_to_the_lifted_posture() {
    let (scene, grasp, _) = ball();
    let model = &scene.spec.robot;
    let hand = &scene.hand;
    let n = model.num_dofs();
    let run = |lift_ik: bool| {
        let mut cfg = GraspConfig::default();
        if let ActionMap::Reference { lift_ik: l, .. } = &mut cfg.arm {
            *l = lift_ik;
        }
        if let ActionMap::Reference { lift_ik: l, .. } = &mut cfg.wrist {
            *l = lift_ik;
        }
        let mut c = grasp_commander(model, hand, &grasp, &cfg).unwrap();
        let q = vec![0.0f32; n];
        let mut cmd = vec![0.0f32; n];
        c.reset(&q, &cmd);
        let mut reference = vec![0.0f32; n];
        reference[hand.lift.0] = 0.15;
        c.set_reference(&reference);
        // The lifted posture: the slide at its limit, one arm hinge and one wrist hinge turned.
        let mut lifted = reference.clone();
        lifted[hand.lift.0] = 0.2;
        let hinge = hand.joints(Part::Arm)[4];
        let wrist = hand.joints(Part::Wrist)[1];
        lifted[hinge.0] = 0.3;
        lifted[wrist.0] = -0.2;
        assert_eq!(c.ik_lift_height(), lift_ik.then_some(0.2));
        c.set_lift_posture(&lifted);
        let k = hand
            .joints(Part::Arm)
            .iter()
            .position(|j| *j == hand.lift)
            .unwrap();
        let mut actions = vec![0.0f32; c.len()];
        actions[k] = 1.0;
        for _ in 0..200 {
            c.apply(&actions, &q, &mut cmd);
        }
        (cmd[hand.lift.0], cmd[hinge.0], cmd[wrist.0])
    };
    let (slide, hinge, wrist) = run(true);
    assert!((slide - 0.2).abs() < 1e-5, "{slide}");
    assert!((hinge - 0.3).abs() < 1e-5, "{hinge}");
    assert!((wrist + 0.2).abs() < 1e-5, "{wrist}");
    let (slide, hinge, wrist) = run(false);
    assert!(
        (slide - 0.2).abs() < 1e-5,
        "the slide alone: 0.15 + 0.2 clamped at 0.2"
    );
    assert_eq!((hinge, wrist), (0.0, 0.0), "the slide alone lifts");
}

/// Issue 11: runs of one object and seed share one approach phase through the cache, whatever
/// their method; a run whose approach settings or seed differ trains its own.
#[test]
fn runs_share_the_approach_phase_through_the_cache() {
    use vt_tasks::train::{train_with, Method};
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("approach");
    let never = AtomicBool::new(false);
    let run = |name: &str, cfg: &TrainConfig| {
        let mut notes = Vec::new();
        let dir = tmp.path().join(name);
        let r = train_with(&dir, cfg, false, Some(&cache), &never, &mut |p| {
            if let Progress::Note(n) = p {
                notes.push(n);
            }
        })
        .unwrap();
        let copied = notes
            .iter()
            .any(|n| n.contains("approach phase comes from"));
        (dir, r, copied)
    };
    let mut a = tiny();
    a.grasp_training.env_steps = 100;
    let (da, ra, copied) = run("a", &a);
    assert!(!copied, "an empty cache has nothing to give");
    // The entries of one object and seed: `seed<S>-<hash of the key>`.
    let entries = |seed: u64| -> Vec<std::path::PathBuf> {
        let mut v: Vec<_> = std::fs::read_dir(cache.join("ball"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                name.starts_with(&format!("seed{seed}-")) && p.join("key.toml").exists()
            })
            .collect();
        v.sort();
        v
    };
    let first = entries(0);
    assert_eq!(first.len(), 1, "{first:?}");
    let entry = first[0].clone();
    let mut b = a.clone();
    b.method = Method::parse("vt-magic-mlp").unwrap();
    b.grasp.max_steps = 40;
    b.grasp_training.stop_at = 0.5;
    b.grasp_training.maddpg.demo_bc = 0.0;
    let (db, rb, copied) = run("b", &b);
    assert!(copied, "same object, seed and approach settings");
    for f in [
        "approach_policy.safetensors",
        "approach.csv",
        "approach.safetensors",
    ] {
        assert_eq!(read(&da.join(f)), read(&db.join(f)), "{f}");
    }
    assert_eq!(ra.approach_env_steps, rb.approach_env_steps);
    // The same object named by its file's path is the same object.
    let mut by_path = a.clone();
    by_path.object = vt_tasks::asset_path("objects/ball.toml")
        .to_string_lossy()
        .into_owned();
    let (_, _, copied) = run("by_path", &by_path);
    assert!(copied, "the object's path is not part of the key");
    let mut c = a.clone();
    c.seed = 1;
    let (_, _, copied) = run("c", &c);
    assert!(!copied, "another seed trains its own approach");
    assert_eq!(entries(1).len(), 1);
    let mut d = a.clone();
    d.approach.max_steps = 30;
    let (dd, _, copied) = run("d", &d);
    assert!(!copied, "other approach settings train their own approach");
    assert_ne!(
        read(&dd.join("approach.csv")),
        read(&da.join("approach.csv"))
    );
    // Other settings publish an entry of their own; the first entry stays the first run's.
    assert_eq!(entries(0).len(), 2, "{:?}", entries(0));
    assert!(entries(0).contains(&entry));
    assert_eq!(
        read(&entry.join("approach_policy.safetensors")),
        read(&da.join("approach_policy.safetensors"))
    );
}

/// Issue 11: every method of the registry trains a tiny run end to end and its policy is
/// judged by the harness; the config the run writes says what the method decided (tactile
/// inputs, finger actors), and a single-agent method's policy file holds one grasp actor.
#[test]
fn every_method_trains_a_tiny_run_and_its_policy_evaluates() {
    use vt_tasks::train::{eval_run, load_run, Method};
    let tmp = tempfile::tempdir().unwrap();
    let never = AtomicBool::new(false);
    for m in Method::all() {
        let mut cfg = tiny();
        cfg.method = m;
        cfg.grasp_training.env_steps = 300;
        cfg.grasp_training.npg.num_traj = 2;
        cfg.grasp_training.npg.hidden = vec![16];
        cfg.grasp_training.npg.baseline_hidden = vec![16];
        cfg.grasp_training.ppo.num_steps = 64;
        cfg.grasp_training.ppo.num_minibatches = 2;
        cfg.grasp_training.ppo.update_epochs = 1;
        cfg.grasp_training.ppo.hidden = vec![16];
        let dir = tmp.path().join(m.name());
        let mut notes = Vec::new();
        let r = train(&dir, &cfg, false, &never, &mut |p| {
            if let Progress::Note(n) = p {
                notes.push(n);
            }
        })
        .unwrap();
        assert!(r.env_steps >= 300, "{}: {r:?}", m.name());
        // The single-agent methods play the prior's episodes for DAPG first (the tiny run's
        // 60-step episodes never reach the lift: no demonstrations), the others do not.
        let dapg = notes
            .iter()
            .any(|n| n.starts_with("DAPG: none of 1 prior episodes"));
        assert_eq!(dapg, m.single_agent(), "{}: {notes:?}", m.name());
        let (on_disk, _, actors) = load_run(&dir).unwrap();
        assert_eq!(on_disk.method, m);
        // Every method's metrics end in the team return (the report's learning curves).
        let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        assert!(metrics
            .lines()
            .next()
            .unwrap()
            .ends_with(",team_return,prior_episodes,prior_success"));
        let last = metrics.lines().last().unwrap();
        let team: f64 = last.rsplit(',').nth(2).unwrap().parse().unwrap();
        assert!(team.is_finite(), "{}: {last}", m.name());
        assert_eq!(on_disk.grasp.tactile, m.tactile(), "{}", m.name());
        let single = m.single_agent();
        assert_eq!(
            actors.grasp.len(),
            if single { 1 } else { 7 },
            "{}",
            m.name()
        );
        if m.name() == "vt-magic-mlp" {
            assert!(matches!(
                on_disk.grasp_training.fingers,
                FingerNet::MatchedMlp(_)
            ));
            let fusion = tiny();
            let (_, setup, _) = load_run(&dir).unwrap();
            let fused = vt_tasks::train::Actors::build(&fusion, &setup).unwrap();
            for i in 2..7 {
                let (a, b) = (actors.grasp[i].num_params(), fused.grasp[i].num_params());
                assert!(
                    (a as f64 - b as f64).abs() <= 0.1 * b as f64,
                    "finger {i}: MLP {a} vs fusion {b} parameters"
                );
            }
        }
        let eval = EvalConfig {
            trials: 1,
            first_seed: 0,
            ..Default::default()
        };
        let rep = eval_run(&dir, &eval, None, &mut |_| {}).unwrap();
        assert_eq!(rep.method, m.name());
        assert_eq!(rep.objects[0].1.trials, 1);
    }
}
