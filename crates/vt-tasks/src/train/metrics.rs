//! The metrics rows of the grasp phase (`metrics.csv`): training episodes and update
//! diagnostics since the last row ([`Window`]).

use super::off_policy::EpisodeLog;
use crate::csv_file::Fixed;
use crate::envs::grasp::GraspOutcome;
use serde::{Deserialize, Serialize};

/// One row of `metrics.csv`: the training episodes and updates since the previous row (its
/// columns, in order, are the field names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Grasp-phase env steps at the row.
    pub env_steps: u64,
    /// Wall time of the run so far (s).
    pub wall_s: Fixed<1>,
    /// Training episodes so far.
    pub episodes: u64,
    /// Mean return per episode of each agent ([`crate::Part::ALL`] order; empty for a
    /// single-agent method).
    pub return_arm: Option<Fixed<3>>,
    /// See `return_arm`.
    pub return_wrist: Option<Fixed<3>>,
    /// See `return_arm`.
    pub return_thumb: Option<Fixed<3>>,
    /// See `return_arm`.
    pub return_index: Option<Fixed<3>>,
    /// See `return_arm`.
    pub return_middle: Option<Fixed<3>>,
    /// See `return_arm`.
    pub return_ring: Option<Fixed<3>>,
    /// See `return_arm`.
    pub return_little: Option<Fixed<3>>,
    /// Fraction of the actors' episodes that ended in a stable grasp.
    pub success: Fixed<3>,
    /// Episodes that knocked the object away.
    pub knocked_away: usize,
    /// Episodes that ran into the step limit.
    pub time_limit: usize,
    /// Episodes that ended in a fault.
    pub faults: usize,
    /// Episodes whose approach succeeded.
    pub approach_ok: usize,
    /// The latest periodic held-aside evaluation's success (repeated until the next one;
    /// empty before the first).
    pub eval_success: Option<Fixed<3>>,
    /// Mean critic loss of the updates (0 without).
    pub critic_loss: Fixed<4>,
    /// Mean actor loss of the updates (0 without).
    pub actor_loss: Fixed<4>,
    /// Mean team return (the 7 agents' rewards summed) per episode.
    pub team_return: Fixed<3>,
    /// Episodes that followed the exploration prior (not in the columns above).
    pub prior_episodes: usize,
    /// Of which stable grasps.
    pub prior_success: usize,
}

/// Training episodes since the last metrics row.
#[derive(Default)]
pub struct Window {
    episodes: usize,
    returns: [f64; 7],
    /// Sum of the team returns (the 7 agents' summed rewards).
    team: f64,
    /// Episodes of a single agent (no per-agent returns: their columns stay empty).
    team_only: bool,
    success: usize,
    knocked: usize,
    time_limit: usize,
    faults: usize,
    approach_ok: usize,
    /// Sums of the update diagnostics since the last row, and their count.
    critic_loss: f64,
    actor_loss: f64,
    updates: usize,
    /// Episodes that followed the exploration prior (not in the other columns), and how many
    /// of them were stable grasps.
    prior: usize,
    prior_success: usize,
}

impl Window {
    /// An episode of the actors; one of the prior is only counted (it says nothing of them).
    pub fn add(&mut self, l: &EpisodeLog) {
        if l.prior {
            self.prior += 1;
            self.prior_success += matches!(l.outcome, Some(GraspOutcome::Success)) as usize;
            return;
        }
        self.episodes += 1;
        for (r, x) in self.returns.iter_mut().zip(&l.returns) {
            *r += x;
        }
        self.team += l.returns.iter().sum::<f64>();
        self.outcome(l.outcome.as_ref(), l.approach_ok);
    }
    /// A single agent's episode: its outcome, team return and whether its approach succeeded.
    pub fn add_team(&mut self, outcome: GraspOutcome, ret: f64, approach_ok: bool) {
        self.episodes += 1;
        self.team += ret;
        self.team_only = true;
        self.outcome(Some(&outcome), approach_ok);
    }
    fn outcome(&mut self, outcome: Option<&GraspOutcome>, approach_ok: bool) {
        match outcome {
            Some(GraspOutcome::Success) => self.success += 1,
            Some(GraspOutcome::KnockedAway) => self.knocked += 1,
            Some(GraspOutcome::TimeLimit) => self.time_limit += 1,
            Some(GraspOutcome::Fault(_)) => self.faults += 1,
            _ => {}
        }
        self.approach_ok += approach_ok as usize;
    }
    /// An update's diagnostics (`critic_loss` and `actor_loss`, where the learner reports them).
    pub fn stats(&mut self, st: &vt_marl::UpdateStats) {
        for (k, v) in &st.values {
            match *k {
                "critic_loss" => self.critic_loss += *v as f64,
                "actor_loss" => self.actor_loss += *v as f64,
                _ => {}
            }
        }
        self.updates += 1;
    }
    /// Mean team return per agent (the team return / 7) of the window's episodes.
    pub fn team_return(&self) -> f64 {
        self.team / 7.0 / self.episodes.max(1) as f64
    }
    /// Fraction of the window's episodes that ended in a stable grasp.
    pub fn success(&self) -> f64 {
        self.success as f64 / self.episodes.max(1) as f64
    }
    /// The metrics row of the window at `steps` env steps, `wall` s, `episodes` so far, with the
    /// latest held-aside success `eval`.
    pub fn row(&self, steps: u64, wall: f64, episodes: u64, eval: Option<f64>) -> MetricsRow {
        let e = self.episodes.max(1) as f64;
        let r = |i: usize| (!self.team_only).then(|| Fixed(self.returns[i] / e));
        let u = self.updates.max(1) as f64;
        MetricsRow {
            env_steps: steps,
            wall_s: Fixed(wall),
            episodes,
            return_arm: r(0),
            return_wrist: r(1),
            return_thumb: r(2),
            return_index: r(3),
            return_middle: r(4),
            return_ring: r(5),
            return_little: r(6),
            success: Fixed(self.success()),
            knocked_away: self.knocked,
            time_limit: self.time_limit,
            faults: self.faults,
            approach_ok: self.approach_ok,
            eval_success: eval.map(Fixed),
            critic_loss: Fixed(self.critic_loss / u),
            actor_loss: Fixed(self.actor_loss / u),
            // The team return (the 7 agents' rewards summed) per episode: every method has it.
            team_return: Fixed(self.team / e),
            prior_episodes: self.prior,
            prior_success: self.prior_success,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_per_agent_columns_are_named_after_the_agents() {
        let text = crate::csv_file::to_string(&[Window::default().row(1, 0.0, 0, None)]).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let returns: Vec<String> = crate::Part::ALL
            .iter()
            .map(|p| format!("return_{}", p.name()))
            .collect();
        assert_eq!(header[3..10], returns[..], "{header:?}");
    }
}
