//! The learned pipeline as a [`GraspPolicy`]: the trained approach actor until the approach
//! ends (`T_t > 30` or its step limit), then the seven grasp actors — with the same
//! observation builders, action maps and control step as the training environments, so the
//! harness judges exactly what was trained. After the grasp phase's step limit the grasp
//! actors keep acting (the harness's hold and shake).

use crate::envs::approach::{Actor, ApproachConfig, ApproachDriver};
use crate::envs::grasp::{aim_commander, grasp_commander, GraspConfig};
use crate::eval::{GraspPolicy, Observation, Step};
use crate::grasp::ReferenceGrasp;
use crate::task::action::Commander;
use crate::task::hand::{HandLayout, Part};
use crate::task::observe::{GraspObserver, GraspTargets};
use crate::{Result, TaskError};
use vt_sim::{CommandMode, RobotModel};

/// Which phase the policy is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The approach actor acts.
    Approach,
    /// The grasp actors act.
    Grasp,
}

/// Approach actor, then grasp actors (see the module docs).
pub struct LearnedPolicy {
    name: String,
    approach: ApproachDriver,
    actors: Vec<Box<dyn Actor>>,
    observer: GraspObserver,
    commander: Commander,
    phase: Phase,
    started: bool,
    obs: Vec<Vec<f32>>,
    acts: Vec<Vec<f32>>,
    flat: Vec<f32>,
    /// Grasp-phase control steps taken.
    pub grasp_steps: usize,
    /// Rise of the object above its rest height, measured like the env (m).
    probe: crate::ObjectProbe,
    com_rest_z: f32,
    model: RobotModel,
    hand: HandLayout,
    grasp: ReferenceGrasp,
}

impl LearnedPolicy {
    /// A policy for `grasp` on `model`: `approach` is the trained approach actor, `actors` the
    /// seven grasp actors in [`Part::ALL`] order, or one actor over the global state
    /// ([`GraspObserver::state`]) acting for all 30 joints (single-agent methods); `probe` measures the rise (as the env does).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: &str,
        model: &RobotModel,
        hand: &HandLayout,
        grasp: &ReferenceGrasp,
        probe: crate::ObjectProbe,
        approach_cfg: ApproachConfig,
        approach: Box<dyn Actor>,
        grasp_cfg: &GraspConfig,
        actors: Vec<Box<dyn Actor>>,
    ) -> Result<Self> {
        if actors.len() != Part::ALL.len() && actors.len() != 1 {
            return Err(TaskError::Invalid {
                what: "grasp actors".into(),
                message: format!(
                    "expected {} (one per agent) or 1 (over the global state), got {}",
                    Part::ALL.len(),
                    actors.len()
                ),
            });
        }
        let targets = GraspTargets::new(model, hand, grasp, approach_cfg.pregrasp_height_m)?;
        let observer =
            GraspObserver::new(model, hand, targets, grasp_cfg.scales, grasp_cfg.tactile)?;
        let obs = if actors.len() == 1 {
            vec![vec![0.0; observer.state_dim()]]
        } else {
            (0..7).map(|i| vec![0.0; observer.obs_dim(i)]).collect()
        };
        let acts: Vec<Vec<f32>> = Part::ALL
            .iter()
            .map(|p| vec![0.0; hand.joints(*p).len()])
            .collect();
        let flat = vec![0.0; acts.iter().map(Vec::len).sum()];
        Ok(LearnedPolicy {
            name: name.into(),
            approach: ApproachDriver::new(model, hand, grasp, approach_cfg, approach)?,
            commander: grasp_commander(model, hand, grasp, grasp_cfg)?,
            actors,
            observer,
            phase: Phase::Approach,
            started: false,
            obs,
            acts,
            flat,
            grasp_steps: 0,
            probe,
            com_rest_z: 0.0,
            model: model.clone(),
            hand: hand.clone(),
            grasp: grasp.clone(),
        })
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Whether the approach succeeded (valid once in the grasp phase).
    pub fn approach_succeeded(&self) -> bool {
        self.approach.succeeded()
    }

    /// The observer (tactile activation, targets).
    pub fn observer(&self) -> &GraspObserver {
        &self.observer
    }

    fn rise(&self, obs: &Observation) -> f32 {
        (obs.object_pose * self.probe.com).z - self.com_rest_z
    }
}

impl GraspPolicy for LearnedPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, obs: &Observation, _seed: u64) -> Result<()> {
        // The harness has just reset the world; its commands are the joint positions.
        self.approach.reset(obs, &obs.q);
        self.phase = Phase::Approach;
        self.started = false;
        self.grasp_steps = 0;
        self.com_rest_z = (obs.object_pose * self.probe.com).z;
        Ok(())
    }

    fn act(&mut self, obs: &Observation, commands: &mut [f32]) -> Result<Step> {
        if self.phase == Phase::Approach {
            if self.started {
                self.approach.observe(obs);
            }
            self.started = true;
            if !self.approach.done() {
                self.approach.act(obs, commands)?;
                return Ok(Step::Continue(CommandMode::Position));
            }
            // The grasp phase starts where the approach ended (as `GraspEnv::reset`).
            self.phase = Phase::Grasp;
            self.observer.reset(obs, 0);
            self.commander.reset(&obs.q, commands);
            aim_commander(
                &mut self.commander,
                &self.model,
                &self.hand,
                &self.grasp,
                obs,
            );
        } else {
            self.observer.update(obs)?;
        }
        let rise = self.rise(obs);
        if let [actor] = self.actors.as_mut_slice() {
            // A single agent: the global state in, all 30 actions out (as `vt_marl::TeamEnv`).
            self.observer.state(obs, rise, &mut self.obs[0]);
            actor.act(&self.obs[0], &mut self.flat)?;
            self.commander.apply(&self.flat, &obs.q, commands);
            self.grasp_steps += 1;
            return Ok(Step::Continue(CommandMode::Position));
        }
        let mut off = 0;
        for i in 0..7 {
            self.observer.agent_obs(i, obs, rise, &mut self.obs[i]);
            self.actors[i].act(&self.obs[i], &mut self.acts[i])?;
            let k = self.acts[i].len();
            self.flat[off..off + k].copy_from_slice(&self.acts[i]);
            off += k;
        }
        self.commander.apply(&self.flat, &obs.q, commands);
        self.grasp_steps += 1;
        Ok(Step::Continue(CommandMode::Position))
    }
}
