//! The one grasp-phase loop: its schedule and resume (driven by the dummy learner, no physics),
//! and every learner the method registry builds against the conformance check of
//! `GraspLearner`.

use crate::learned::tiny;
use std::sync::atomic::AtomicBool;
use vt_tasks::train::{
    build_grasp_learner, check_grasp_learner, train_grasp, Actors, GraspLearner, Method,
    NullGraspLearner, RunDir, Setup,
};

#[test]
fn the_dummy_learner_passes_the_check_and_one_that_never_advances_fails_it() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny();
    let mut ok = NullGraspLearner::new(&[(5, 2), (3, 1)], 100, 7).unwrap();
    check_grasp_learner(&mut ok, &cfg, tmp.path()).unwrap();
    let mut stuck = NullGraspLearner::new(&[(5, 2)], 0, 7).unwrap();
    let e = check_grasp_learner(&mut stuck, &cfg, tmp.path())
        .unwrap_err()
        .to_string();
    assert!(e.contains("round consumes env steps"), "{e}");
}

#[test]
fn every_registered_learner_passes_the_grasp_learner_check() {
    let tmp = tempfile::tempdir().unwrap();
    for m in Method::all() {
        let mut cfg = tiny();
        cfg.method = m;
        cfg.grasp_training.ppo.num_steps = 64;
        cfg.grasp_training.ppo.num_minibatches = 2;
        cfg.grasp_training.npg.num_traj = 2;
        let cfg = cfg.resolved();
        let setup = Setup::new(&cfg).unwrap();
        let approach = Actors::build(&cfg, &setup).unwrap().approach;
        let mut l =
            build_grasp_learner(&cfg, &setup, approach.as_ref(), false, &mut |_| {}).unwrap();
        let dir = tmp.path().join(m.name());
        std::fs::create_dir_all(&dir).unwrap();
        check_grasp_learner(l.as_mut(), &cfg, &dir).unwrap_or_else(|e| panic!("{m}: {e}"));
        assert_eq!(
            l.actors().len(),
            if m.single_agent() { 1 } else { 7 },
            "{m}"
        );
    }
}

/// env_steps column of a run's metrics.csv.
fn logged_steps(run: &RunDir) -> Vec<u64> {
    let text = std::fs::read_to_string(run.metrics()).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn the_loop_logs_at_the_first_round_past_each_multiple_and_resumes_where_it_stopped() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = tiny();
    cfg.grasp_training.env_steps = 3500;
    cfg.grasp_training.log_every = 1000;
    cfg.grasp_training.checkpoint_every = 1000;
    let cfg = cfg.resolved();
    let setup = Setup::new(&cfg).unwrap();
    let approach = Actors::build(&cfg, &setup).unwrap().approach;
    let run = RunDir(tmp.path().to_path_buf());
    let never = AtomicBool::new(false);
    let dummy = || NullGraspLearner::new(&[(5, 2); 7], 700, 3).unwrap();
    let mut l = dummy();
    let r = train_grasp(
        &run,
        &cfg,
        &setup,
        approach.clone(),
        &mut l,
        false,
        &never,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(r.env_steps, 3500);
    // Rounds end at 700, 1400, …: a row at the first boundary past 1000, 2000 and 3000 only
    // (2800 crosses no multiple).
    assert_eq!(logged_steps(&run), [1400, 2100, 3500]);
    assert!(run.grasp_learner().exists() && run.policy().exists());
    // A longer budget, resumed: the dummy is loaded from the last checkpoint (3500 steps).
    let mut cfg2 = cfg.clone();
    cfg2.grasp_training.env_steps = 4900;
    let mut l = dummy();
    let r = train_grasp(
        &run,
        &cfg2,
        &setup,
        approach,
        &mut l,
        true,
        &never,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(r.env_steps, 4900);
    assert_eq!(l.env_steps(), 4900);
    // 4200 crosses 4000; 4900 crosses no multiple (the last rows since 4200 stay unlogged).
    assert_eq!(logged_steps(&run), [1400, 2100, 3500, 4200]);
}
