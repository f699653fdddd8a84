//! [`DummyGraspPolicy`] and [`check_grasp_policy`]: the dummy and the conformance check that
//! every trait of the workspace ships (ARCHITECTURE.md), here for [`GraspPolicy`].

use crate::eval::{GraspPolicy, Step};
use crate::task::control::{HandEpisode, ObjectProbe, Observation};
use crate::task::hand::HandLayout;
use crate::{Result, TaskError};
use std::panic::{catch_unwind, AssertUnwindSafe};
use vt_sim::{CommandMode, Simulator};

/// A policy that holds the joints where they are and hands over after `handover_after`
/// control steps: for testing code that drives any [`GraspPolicy`] (the harness, recorders).
#[derive(Debug, Clone, PartialEq)]
pub struct DummyGraspPolicy {
    /// Control steps before [`Step::Handover`] (default: 10).
    pub handover_after: usize,
    /// The robot's DoF count: observations and command buffers of another length are errors.
    pub num_dofs: usize,
    steps: usize,
}

impl DummyGraspPolicy {
    /// A dummy for a robot of `num_dofs` joints, handing over after 10 control steps.
    pub fn new(num_dofs: usize) -> Self {
        DummyGraspPolicy {
            handover_after: 10,
            num_dofs,
            steps: 0,
        }
    }
}

impl GraspPolicy for DummyGraspPolicy {
    fn name(&self) -> &str {
        "dummy"
    }
    fn reset(&mut self, obs: &Observation, _seed: u64) -> Result<()> {
        vt_nets::check_len(
            "dummy policy: observed joints",
            obs.q.len(),
            1,
            self.num_dofs,
        )?;
        self.steps = 0;
        Ok(())
    }
    fn act(&mut self, obs: &Observation, commands: &mut [f32]) -> Result<Step> {
        vt_nets::check_len(
            "dummy policy: observed joints",
            obs.q.len(),
            1,
            self.num_dofs,
        )?;
        vt_nets::check_len("dummy policy: commands", commands.len(), 1, self.num_dofs)?;
        commands.copy_from_slice(&obs.q);
        self.steps += 1;
        Ok(if self.steps > self.handover_after {
            Step::Handover
        } else {
            Step::Continue(CommandMode::Position)
        })
    }
}

/// Runs the conformance checks on a grasping policy, on `sim` (reset with `seed`) for `steps`
/// control steps of `control_steps` physics steps:
///
/// 1. `reset` on the world's first observation succeeds, and `act` writes finite commands of
///    one value per DoF at every step (until it hands over);
/// 2. determinism: the same seed gives bitwise the same commands;
/// 3. caller mistakes are errors, never panics: a command buffer one value too long or too
///    short, and an observation with the wrong number of joints, given to `act` (and the
///    latter to `reset`).
pub fn check_grasp_policy<P: GraspPolicy + ?Sized, S: Simulator + ?Sized>(
    policy: &mut P,
    sim: &mut S,
    hand: &HandLayout,
    seed: u64,
    steps: usize,
) -> Result<()> {
    let name = policy.name().to_owned();
    let fail = |check: &'static str, message: String| TaskError::Conformance {
        policy: name.clone(),
        check,
        message,
    };
    let n = sim.model().num_dofs();
    let run = |policy: &mut P, sim: &mut S| -> Result<Vec<u32>> {
        let mut ep = HandEpisode::new(hand, n, 5, ObjectProbe::default());
        ep.reset(sim, seed)?;
        policy.reset(&ep.obs, seed)?;
        let mut trace = Vec::new();
        for k in 0..steps {
            let mode = match policy.act(&ep.obs, &mut ep.commands)? {
                Step::Continue(mode) => mode,
                Step::Handover => break,
            };
            if let Some(i) = ep.commands.iter().position(|v| !v.is_finite()) {
                return Err(fail(
                    "finite commands",
                    format!("command {i} is {} at step {k}", ep.commands[i]),
                ));
            }
            trace.extend(ep.commands.iter().map(|v| v.to_bits()));
            ep.mode = mode;
            ep.advance(sim).map_err(|f| {
                fail(
                    "control step",
                    format!("the episode failed at step {k}: {f}"),
                )
            })?;
        }
        Ok(trace)
    };
    let a = run(policy, sim)?;
    let b = run(policy, sim)?;
    if a != b {
        return Err(fail(
            "determinism",
            "the same seed gave different commands".into(),
        ));
    }
    // Caller mistakes, on a valid reset first.
    let mut ep = HandEpisode::new(hand, n, 5, ObjectProbe::default());
    ep.reset(sim, seed)?;
    policy.reset(&ep.obs, seed)?;
    let mut calls: Vec<(String, Observation, usize)> = vec![
        (
            format!("a buffer of {} commands", n + 1),
            ep.obs.clone(),
            n + 1,
        ),
        (
            format!("a buffer of {} commands", n.saturating_sub(1)),
            ep.obs.clone(),
            n.saturating_sub(1),
        ),
    ];
    let mut short = ep.obs.clone();
    short.q.pop();
    short.qd.pop();
    calls.push((
        format!("an observation of {} joints", short.q.len()),
        short,
        n,
    ));
    for (what, obs, len) in &calls {
        let mut cmd = vec![0.0; *len];
        match catch_unwind(AssertUnwindSafe(|| policy.act(obs, &mut cmd))) {
            Err(_) => return Err(fail("caller mistakes", format!("act panicked on {what}"))),
            Ok(Ok(_)) => return Err(fail("caller mistakes", format!("act accepted {what}"))),
            Ok(Err(_)) => {}
        }
    }
    let (what, obs, _) = &calls[2];
    match catch_unwind(AssertUnwindSafe(|| policy.reset(obs, seed))) {
        Err(_) => Err(fail("caller mistakes", format!("reset panicked on {what}"))),
        Ok(Ok(())) => Err(fail("caller mistakes", format!("reset accepted {what}"))),
        Ok(Err(_)) => Ok(()),
    }
}
