//! [`NullGraspLearner`] and [`check_grasp_learner`]: the dummy and the conformance check of
//! [`GraspLearner`], the interface the grasp loop drives.

use super::grasp_loop::{GraspLearner, RoundTime};
use super::metrics::Window;
use super::TrainConfig;
use crate::{Result, TaskError};
use std::path::Path;
use vt_marl::{Learner, NullLearner};
use vt_nets::{ActorConfig, Network};

/// A learner that learns nothing: every round "plays" `steps_per_round` env steps and one
/// episode and leaves its actors (fixed, seeded MLPs) as they are. For testing code that drives
/// any [`GraspLearner`] (the loop's schedule, checkpoints, resume) without physics.
#[derive(Debug)]
pub struct NullGraspLearner {
    /// Env steps each round counts.
    pub steps_per_round: u64,
    inner: NullLearner,
    episodes: u64,
    actors: Vec<Box<dyn Network>>,
}

impl NullGraspLearner {
    /// A dummy with one actor per `(obs_dim, act_dim)`, initialised from `seed`.
    pub fn new(agents: &[(usize, usize)], steps_per_round: u64, seed: u64) -> Result<Self> {
        let mut actors: Vec<Box<dyn Network>> = Vec::new();
        for (i, &(obs_dim, act_dim)) in agents.iter().enumerate() {
            actors.push(Box::new(
                ActorConfig {
                    obs_dim,
                    act_dim,
                    hidden: vec![8],
                    ..ActorConfig::default()
                }
                .build::<f32>(seed + i as u64)?,
            ));
        }
        Ok(NullGraspLearner {
            steps_per_round,
            inner: NullLearner::default(),
            episodes: 0,
            actors,
        })
    }
}

impl GraspLearner for NullGraspLearner {
    fn env_steps(&self) -> u64 {
        self.inner.steps
    }
    fn episodes(&self) -> u64 {
        self.episodes
    }
    fn round(&mut self, _cfg: &TrainConfig, _window: &mut Window) -> Result<RoundTime> {
        self.inner.steps += self.steps_per_round;
        self.episodes += 1;
        Ok(RoundTime::default())
    }
    fn actors(&self) -> Vec<Box<dyn Network>> {
        self.actors.iter().map(|a| a.box_clone()).collect()
    }
    fn learner(&self) -> &dyn Learner {
        &self.inner
    }
    fn learner_mut(&mut self) -> &mut dyn Learner {
        &mut self.inner
    }
}

/// Checks what the grasp loop relies on, on `learner` as built for `cfg` (fresh): a round
/// consumes env steps (else the loop would never end) and never loses episodes; the actors are
/// there, and act finitely inside [−1, 1] on a zero observation; a checkpoint written to `dir`
/// and loaded after two more rounds brings the env steps back. Plays three rounds.
pub fn check_grasp_learner(
    learner: &mut dyn GraspLearner,
    cfg: &TrainConfig,
    dir: &Path,
) -> Result<()> {
    let name = format!("{} (grasp learner)", learner.learner().algo());
    let fail = |check: &'static str, message: String| TaskError::Conformance {
        policy: name.clone(),
        check,
        message,
    };
    let mut window = Window::default();
    let (s0, e0) = (learner.env_steps(), learner.episodes());
    learner.round(cfg, &mut window)?;
    let (s1, e1) = (learner.env_steps(), learner.episodes());
    if s1 <= s0 {
        return Err(fail(
            "round consumes env steps",
            format!("env steps {s0} before a round, {s1} after"),
        ));
    }
    if e1 < e0 {
        return Err(fail(
            "episodes never decrease",
            format!("{e0} before a round, {e1} after"),
        ));
    }
    let actors = learner.actors();
    if actors.is_empty() {
        return Err(fail("has actors", "none".into()));
    }
    for (i, a) in actors.iter().enumerate() {
        let obs = vec![0.0f32; a.in_dim()];
        let mut out = vec![0.0f32; a.out_dim()];
        a.forward_into(&obs, 1, &mut out)?;
        if let Some(bad) = out.iter().find(|v| !(v.is_finite() && v.abs() <= 1.0)) {
            return Err(fail(
                "actions in [-1, 1]",
                format!("actor {i} gives {bad} on a zero observation"),
            ));
        }
    }
    let path = dir.join("check_grasp_learner.safetensors");
    learner.learner().save(&path, true)?;
    learner.round(cfg, &mut window)?;
    learner.round(cfg, &mut window)?;
    learner.learner_mut().load(&path)?;
    if learner.env_steps() != s1 {
        return Err(fail(
            "save/load restores the env steps",
            format!("saved at {s1}, loaded {}", learner.env_steps()),
        ));
    }
    Ok(())
}
