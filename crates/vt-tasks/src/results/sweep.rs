//! A sweep on disk: one `vt-magic train` run directory per (method, object, seed) at
//! `ROOT/<method>/<object>/seed<S>`, each with the train command's JSON (`train.json`) and the
//! eval command's (`eval.json`) beside the run's own files. `vt-magic sweep` writes it,
//! `vt-magic report` reads it, and a batch scheduler's array tasks can write the same layout by
//! hand, so this module is the one place that knows it.
//!
//! A run's state is read from its files, never from a registry of the sweep: `eval.json` (written
//! atomically, last) means finished; `train.json` (written by `vt-magic train`, only when
//! training reached its budget) means trained; `config.toml` alone means started and
//! interrupted (resume it). So a sweep killed at any moment and started again redoes at most
//! the unsaved part of each run.

use crate::{Result, TaskError};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The train command's JSON of a run that reached its budget.
pub const TRAIN_JSON: &str = "train.json";
/// The eval command's JSON (its `--out`): the run is finished.
pub const EVAL_JSON: &str = "eval.json";
/// The training child's stderr (appended to by every attempt).
pub const TRAIN_LOG: &str = "train.log";
/// The evaluation child's stderr.
pub const EVAL_LOG: &str = "eval.log";
/// The approach phases shared by the sweep's runs, at the root
/// ([`crate::train::ApproachCache`]).
pub const APPROACH_CACHE: &str = "approach";
/// What `vt-magic sweep` records about its last invocation (command, machine), at the root.
pub const SWEEP_JSON: &str = "sweep.json";

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunKey {
    /// The method's CLI name (`vt_tasks::train::Method::name`).
    pub method: String,
    /// The object's name (a paper object, or a file's stem).
    pub object: String,
    /// The run's training seed.
    pub seed: u64,
}

impl std::fmt::Display for RunKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}/seed{}", self.method, self.object, self.seed)
    }
}

/// A sweep's root directory.
#[derive(Debug, Clone)]
pub struct SweepDir(pub PathBuf);

impl SweepDir {
    /// The run directory of `key`: `ROOT/<method>/<object>/seed<S>`.
    pub fn run(&self, key: &RunKey) -> PathBuf {
        self.0
            .join(&key.method)
            .join(&key.object)
            .join(format!("seed{}", key.seed))
    }

    /// Every run directory found on disk (sorted); a missing root is an empty sweep. Entries
    /// that do not fit the layout (files, `seedX` that is not a number) and the shared
    /// approach phases ([`APPROACH_CACHE`]) are passed over.
    pub fn scan(&self) -> Result<Vec<RunKey>> {
        let mut out = Vec::new();
        for method in subdirs(&self.0)? {
            if method == APPROACH_CACHE {
                continue;
            }
            for object in subdirs(&self.0.join(&method))? {
                for seed in subdirs(&self.0.join(&method).join(&object))? {
                    if let Some(s) = seed.strip_prefix("seed").and_then(|s| s.parse().ok()) {
                        out.push(RunKey {
                            method: method.clone(),
                            object: object.clone(),
                            seed: s,
                        });
                    }
                }
            }
        }
        out.sort();
        Ok(out)
    }
}

/// The names of the subdirectories of `dir` (none if it does not exist).
fn subdirs(dir: &Path) -> Result<Vec<String>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(TaskError::Io {
                path: dir.to_owned(),
                source,
            })
        }
    };
    Ok(entries
        .flatten()
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .filter(|n| !n.starts_with('.'))
        .collect())
}

/// Where a run stands, from its files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Nothing there yet: train from scratch.
    New,
    /// Started (`config.toml`) but not trained to its budget: resume.
    Interrupted,
    /// Trained (`train.json`) but not evaluated: evaluate.
    Trained,
    /// Evaluated (`eval.json`): nothing to do.
    Finished,
}

impl RunState {
    /// The state of the run in `dir`.
    pub fn of(dir: &Path) -> RunState {
        if dir.join(EVAL_JSON).exists() {
            RunState::Finished
        } else if dir.join(TRAIN_JSON).exists() {
            RunState::Trained
        } else if dir.join("config.toml").exists() {
            RunState::Interrupted
        } else {
            RunState::New
        }
    }
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| TaskError::Io {
        path: path.to_owned(),
        source,
    })
}

fn bad(path: &Path, element: &str, message: impl ToString) -> TaskError {
    TaskError::Config {
        path: path.to_owned(),
        element: element.into(),
        message: message.to_string(),
    }
}

/// The grasp-phase env-step budget in a run's `config.toml` (`grasp_training.env_steps`; the
/// default's when the file leaves it out), `None` without the file. Read as plain TOML rather
/// than as a `TrainConfig` so that runs written by other versions still report their budget.
pub fn budget(dir: &Path) -> Result<Option<u64>> {
    let path = dir.join("config.toml");
    if !path.exists() {
        return Ok(None);
    }
    let table: toml::Table =
        toml::from_str(&read(&path)?).map_err(|e| bad(&path, "document", e))?;
    let steps = table
        .get("grasp_training")
        .and_then(|g| g.get("env_steps"))
        .map(|v| {
            v.as_integer()
                .and_then(|i| u64::try_from(i).ok())
                .ok_or_else(|| bad(&path, "grasp_training.env_steps", "not a count"))
        })
        .transpose()?;
    Ok(Some(steps.unwrap_or_else(|| {
        crate::train::GraspTraining::default().env_steps
    })))
}

/// Grasp-phase env steps done: the `env_steps` of the last row of the run's `metrics.csv`
/// (0 without one).
pub fn env_steps_done(dir: &Path) -> u64 {
    crate::csv_file::column::<u64>(&dir.join("metrics.csv"), "env_steps")
        .and_then(|c| c.last().copied())
        .unwrap_or(0)
}

/// The parsable values of column `name` of the run's `metrics.csv`, in row order; `None`
/// without the file or the column.
fn metrics_column<T: std::str::FromStr>(dir: &Path, name: &str) -> Option<Vec<T>> {
    crate::csv_file::column(&dir.join("metrics.csv"), name)
}

/// Training episodes that followed the exploration prior ([`crate::train::off_policy::Prior`]): the sum of
/// the `prior_episodes` column of the run's `metrics.csv`, `None` without the file or the
/// column (runs of versions before the prior).
pub fn prior_episodes_done(dir: &Path) -> Option<u64> {
    Some(
        metrics_column::<u64>(dir, "prior_episodes")?
            .into_iter()
            .sum(),
    )
}

/// The best held-aside evaluation of the run (the largest `eval_success` of its
/// `metrics.csv`): the score of the actors `train` selected as `policy.safetensors`. `None`
/// without the file, the column, or an evaluation yet.
pub fn best_held_aside(dir: &Path) -> Option<f64> {
    metrics_column::<f64>(dir, "eval_success")?
        .into_iter()
        .filter(|v| v.is_finite())
        .reduce(f64::max)
}

/// Episodes of the exploration prior a single-agent run played for DAPG's demonstrations
/// (`grasp_training.demo_episodes` of its `config.toml`; 0 when the field is absent: runs of
/// versions before DAPG), `None` without the file or for an unreadable one.
pub fn demo_episodes_played(dir: &Path) -> Option<u64> {
    let table: toml::Table = toml::from_str(&read(&dir.join("config.toml")).ok()?).ok()?;
    match table
        .get("grasp_training")
        .and_then(|g| g.get("demo_episodes"))
    {
        None => Some(0),
        Some(v) => v.as_integer().and_then(|i| u64::try_from(i).ok()),
    }
}

/// What `train.json` says.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TrainSummary {
    /// Grasp-phase env steps.
    pub env_steps: u64,
    /// Approach-phase env steps (default: 0 if absent).
    #[serde(default)]
    pub approach_env_steps: u64,
    /// Wall time of the whole run, over all its sessions (s).
    pub wall_s: f64,
}

/// One axis of a run's shake test (`eval.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct ShakeSummary {
    /// 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// Whether the object fell.
    pub fell: bool,
    /// Maximum displacement of the object in the palm frame (cm), if it did not fall.
    pub max_displacement_cm: Option<f64>,
    /// Half-periods of the square wave survived.
    pub half_periods_survived: u64,
}

/// What `eval.json` says about the run's object.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSummary {
    /// Fraction of the trials that succeeded.
    pub success_rate: f64,
    /// Trials run.
    pub trials: u64,
    /// Wall time of the evaluation (s).
    pub wall_s: f64,
    /// The shake test, per axis that ran (none without a successful trial).
    pub shake: Vec<ShakeSummary>,
    /// The failed trials.
    pub failures: Vec<FailureSummary>,
}

/// One failed trial of `eval.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct FailureSummary {
    /// The reason's snake-case name ([`crate::Failure::name`], e.g. `not_lifted`).
    pub why: String,
    /// The object's highest rise above rest (m), if known: `max_rise_m`, or for `eval.json`
    /// files written before it was recorded (2026-12-22), a not-lifted trial's detail "lifted
    /// only X m".
    pub max_rise_m: Option<f64>,
}

/// Everything a report needs of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Which run.
    pub key: RunKey,
    /// Its directory.
    pub dir: PathBuf,
    /// Its grasp-phase budget (`config.toml`), if started.
    pub budget: Option<u64>,
    /// `train.json`, if trained.
    pub train: Option<TrainSummary>,
    /// `eval.json`, if evaluated.
    pub eval: Option<EvalSummary>,
    /// Training episodes that followed the exploration prior ([`prior_episodes_done`]).
    pub prior_episodes: Option<u64>,
    /// The prior's episodes played for DAPG ([`demo_episodes_played`]; single-agent methods).
    pub demo_episodes: Option<u64>,
    /// The best held-aside evaluation ([`best_held_aside`]).
    pub best_held_aside: Option<f64>,
}

impl RunRecord {
    /// Reads the run `key` of `sweep`; each missing file is a `None`, an unreadable one an error
    /// naming it.
    pub fn read(sweep: &SweepDir, key: &RunKey) -> Result<RunRecord> {
        let dir = sweep.run(key);
        let train = dir.join(TRAIN_JSON);
        let train = if train.exists() {
            Some(serde_json::from_str(&read(&train)?).map_err(|e| bad(&train, "(file)", e))?)
        } else {
            None
        };
        let eval = dir.join(EVAL_JSON);
        let eval = if eval.exists() {
            Some(eval_summary(&eval, &key.object)?)
        } else {
            None
        };
        Ok(RunRecord {
            key: key.clone(),
            budget: budget(&dir)?,
            prior_episodes: prior_episodes_done(&dir),
            demo_episodes: demo_episodes_played(&dir),
            best_held_aside: best_held_aside(&dir),
            dir,
            train,
            eval,
        })
    }
}

/// The object `object` of an eval JSON (`vt-magic eval --json`; the only object if the name
/// differs).
fn eval_summary(path: &Path, object: &str) -> Result<EvalSummary> {
    let v: serde_json::Value =
        serde_json::from_str(&read(path)?).map_err(|e| bad(path, "(file)", e))?;
    let objects = v["objects"]
        .as_object()
        .ok_or_else(|| bad(path, "objects", "missing"))?;
    let o = objects
        .get(object)
        .or_else(|| {
            (objects.len() == 1)
                .then(|| objects.values().next())
                .flatten()
        })
        .ok_or_else(|| bad(path, &format!("objects.{object}"), "missing"))?;
    let num = |k: &str| {
        o[k].as_f64()
            .ok_or_else(|| bad(path, &format!("objects.{object}.{k}"), "missing"))
    };
    let mut shake = Vec::new();
    for s in o["shake"].as_array().into_iter().flatten() {
        let axis = match s["axis"].as_str() {
            Some("x") => 0,
            Some("y") => 1,
            Some("z") => 2,
            _ => return Err(bad(path, "shake.axis", "not x, y or z")),
        };
        shake.push(ShakeSummary {
            axis,
            fell: s["fell"].as_bool().unwrap_or(true),
            max_displacement_cm: s["max_displacement_cm"].as_f64(),
            half_periods_survived: s["half_periods_survived"].as_u64().unwrap_or(0),
        });
    }
    let failures = o["failures"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|f| FailureSummary {
            why: f["why"].as_str().unwrap_or("unknown").to_string(),
            max_rise_m: f["max_rise_m"].as_f64().or_else(|| {
                f["detail"]
                    .as_str()?
                    .strip_prefix("lifted only ")?
                    .strip_suffix(" m")?
                    .parse()
                    .ok()
            }),
        })
        .collect();
    Ok(EvalSummary {
        success_rate: num("success_rate")?,
        trials: num("trials")? as u64,
        wall_s: o["wall_s"].as_f64().unwrap_or(0.0),
        shake,
        failures,
    })
}
