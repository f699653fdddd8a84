//! The metrics rows of the grasp phase (`metrics.csv`): training episodes and update
//! diagnostics since the last row ([`Window`]).

use super::off_policy::EpisodeLog;
use crate::envs::grasp::GraspOutcome;

/// The header of `metrics.csv`.
pub(crate) fn metrics_header() -> String {
    let mut h = String::from("env_steps,wall_s,episodes");
    for p in crate::Part::ALL {
        h += &format!(",return_{}", p.name());
    }
    h += ",success,knocked_away,time_limit,faults,approach_ok,eval_success,critic_loss,actor_loss,team_return,prior_episodes,prior_success";
    h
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
    pub(crate) fn add(&mut self, l: &EpisodeLog) {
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
    pub(crate) fn add_team(&mut self, outcome: GraspOutcome, ret: f64, approach_ok: bool) {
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
    pub(crate) fn stats(&mut self, st: &vt_marl::UpdateStats) {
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
    pub(crate) fn team_return(&self) -> f64 {
        self.team / 7.0 / self.episodes.max(1) as f64
    }
    pub(crate) fn success(&self) -> f64 {
        self.success as f64 / self.episodes.max(1) as f64
    }
    pub(crate) fn row(&self, steps: u64, wall: f64, episodes: u64, eval: Option<f64>) -> String {
        let e = self.episodes.max(1) as f64;
        let mut r = format!("{steps},{wall:.1},{episodes}");
        for x in self.returns {
            if self.team_only {
                r.push(',');
            } else {
                r += &format!(",{:.3}", x / e);
            }
        }
        r += &format!(
            ",{:.3},{},{},{},{},{}",
            self.success(),
            self.knocked,
            self.time_limit,
            self.faults,
            self.approach_ok,
            eval.map_or(String::new(), |v| format!("{v:.3}"))
        );
        let u = self.updates.max(1) as f64;
        r += &format!(",{:.4},{:.4}", self.critic_loss / u, self.actor_loss / u);
        // The team return (the 7 agents' rewards summed) per episode: every method has it.
        r += &format!(",{:.3}", self.team / e);
        r += &format!(",{},{}", self.prior, self.prior_success);
        r
    }
}
