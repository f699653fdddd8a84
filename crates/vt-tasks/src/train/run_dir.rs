//! The files of a run directory ([`RunDir`]) and what writes them: the metrics CSV, the policy
//! selection, checkpoints and the learning curve. Every file is written atomically.

use super::networks::Actors;
use super::TrainConfig;
use crate::io::write_atomic;
use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use vt_marl::Learner;

/// The files of a run directory.
#[derive(Debug, Clone)]
pub struct RunDir(pub PathBuf);

impl RunDir {
    /// `config.toml`.
    pub fn config(&self) -> PathBuf {
        self.0.join("config.toml")
    }
    /// The NPG learner.
    pub fn approach_learner(&self) -> PathBuf {
        self.0.join("approach.safetensors")
    }
    /// The approach iterations.
    pub fn approach_csv(&self) -> PathBuf {
        self.0.join("approach.csv")
    }
    /// The grasp learner (with replay).
    pub fn grasp_learner(&self) -> PathBuf {
        self.0.join("grasp.safetensors")
    }
    /// The learning curve's rows.
    pub fn metrics(&self) -> PathBuf {
        self.0.join("metrics.csv")
    }
    /// The learning curve's picture.
    pub fn curve(&self) -> PathBuf {
        self.0.join("curve.png")
    }
    /// The selected actors: those of the best periodic held-aside evaluation (ties: the
    /// later), or the latest until the first evaluation. What `eval`, `render` and `demo` load.
    pub fn policy(&self) -> PathBuf {
        self.0.join("policy.safetensors")
    }
    /// The latest actors (every checkpoint).
    pub fn policy_last(&self) -> PathBuf {
        self.0.join("policy_last.safetensors")
    }
    /// Which evaluation selected `policy.safetensors` ([`Selected`]).
    pub fn selected(&self) -> PathBuf {
        self.0.join("selected.json")
    }
}

/// The record of the grasp phase's policy selection (`selected.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Selected {
    /// Env steps at the selecting evaluation.
    pub env_steps: u64,
    /// Its held-aside success.
    pub eval_success: f64,
}

impl RunDir {
    /// The selected approach actor.
    pub fn policy_approach(&self) -> PathBuf {
        self.0.join("approach_policy.safetensors")
    }
}

/// Where a resumed run's metrics continue from: the last kept row's wall time (its clock), its
/// training episodes and its latest held-aside success.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct MetricsTail {
    /// Wall time (s).
    pub wall_s: f64,
    /// Training episodes so far.
    pub episodes: u64,
    /// The latest periodic held-aside evaluation's success.
    pub eval_success: Option<f64>,
}

/// Keeps the header and the rows of `metrics.csv` at `path` up to `upto` env steps; returns
/// the last kept row's [`MetricsTail`] (zeros without one).
pub(crate) fn truncate_metrics(path: &Path, upto: u64) -> Result<MetricsTail> {
    // (Fields by name: the csv crate does not deserialise `#[serde(flatten)]`.)
    #[derive(Deserialize)]
    struct Row {
        env_steps: u64,
        wall_s: f64,
        episodes: u64,
        eval_success: Option<f64>,
    }
    let last = crate::csv_file::retain_rows(path, |r: &Row| r.env_steps <= upto)?;
    Ok(last.map_or_else(MetricsTail::default, |r| MetricsTail {
        wall_s: r.wall_s,
        episodes: r.episodes,
        eval_success: r.eval_success,
    }))
}

/// The best held-aside success so far (from `selected.json` on resume; −1 before any), and a
/// fresh run's stale `selected.json` removed.
pub(crate) fn selection_on_resume(run: &RunDir, resume: bool) -> Result<f64> {
    if resume {
        if let Ok(text) = std::fs::read_to_string(run.selected()) {
            let sel: Selected = serde_json::from_str(&text).map_err(|e| TaskError::Config {
                path: run.selected(),
                element: "(file)".into(),
                message: e.to_string(),
            })?;
            return Ok(sel.eval_success);
        }
    } else if run.selected().exists() {
        std::fs::remove_file(run.selected()).map_err(|source| TaskError::Io {
            path: run.selected(),
            source,
        })?;
    }
    Ok(-1.0)
}

pub(crate) fn select(
    run: &RunDir,
    cfg: &TrainConfig,
    actors: &Actors,
    env_steps: u64,
    x: f64,
) -> Result<()> {
    actors.save(&run.policy(), cfg)?;
    let sel = Selected {
        env_steps,
        eval_success: x,
    };
    let json = serde_json::to_string(&sel).map_err(|e| TaskError::Invalid {
        what: "selected.json".into(),
        message: e.to_string(),
    })?;
    write_atomic(&run.selected(), json.as_bytes())
}

/// Saves the learner and the latest actors; also as the run's policy while no evaluation has
/// selected one (`unselected`).
pub(crate) fn checkpoint(
    run: &RunDir,
    cfg: &TrainConfig,
    learner: &dyn Learner,
    actors: &Actors,
    unselected: bool,
) -> Result<()> {
    learner.save(&run.grasp_learner(), true)?;
    actors.save(&run.policy_last(), cfg)?;
    if unselected {
        actors.save(&run.policy(), cfg)?;
    }
    Ok(())
}

/// Redraws the run's learning curve (`curve.png`) from its metrics, if it has any rows (a run
/// of no grasp steps, `--steps 0`, has none).
pub(crate) fn plot_curve(run: &RunDir, cfg: &TrainConfig) -> Result<()> {
    if !run.metrics().exists() {
        return Ok(());
    }
    crate::results::plot::learning_curve(
        &run.metrics(),
        &run.curve(),
        &format!("{} on {}", cfg.method.name(), cfg.object),
    )
}
