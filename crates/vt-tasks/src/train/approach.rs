//! The approach phase of a run (NPG, the paper's single agent; `train_approach`) and the
//! cache of finished approach phases that runs of one object and seed share
//! ([`ApproachCache`]).

use super::config::ApproachTraining;
use super::networks::approach_learner;
use super::run::Progress;
use super::setup::EVAL_SEEDS;
use super::{RunDir, Setup, TrainConfig};
use crate::csv_file::{self, Fixed};
use crate::envs::approach::{ApproachConfig, ApproachDriver, ApproachEnv, NetActor};
use crate::io::{copy_atomic, write_atomic};
use crate::task::grasp_scene::SceneConfig;
use crate::{evaluate_approach, Result, TaskError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use vt_marl::{Checkpoint, Learner};
use vt_nets::Network;

/// One row of `approach.csv`: an approach iteration that was evaluated on the held-aside
/// placements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ApproachRow {
    /// The NPG iteration (from 0).
    pub iteration: usize,
    /// Wall time of the phase so far (s).
    pub wall_s: Fixed<1>,
    /// Approach env steps so far.
    pub env_steps: u64,
    /// Held-aside success of the iteration's deterministic actor.
    pub held_aside_success: Fixed<3>,
    /// `best` when it became the selected actor, `done` when the phase ended there, else
    /// empty.
    pub selected: String,
}

/// Trains the approach phase (or reloads it when finished); returns the selected actor, its
/// held-aside success, the env steps and the wall time spent.
pub(crate) fn train_approach(
    run: &RunDir,
    cfg: &TrainConfig,
    setup: &Setup,
    resume: bool,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Box<dyn Network>, f64, u64, f64)> {
    let a = &cfg.approach_training;
    let t0 = std::time::Instant::now();
    let mut envs = Vec::new();
    for _ in 0..cfg.grasp_training.envs {
        envs.push(
            ApproachEnv::new(
                setup.sim()?,
                &setup.scene.hand,
                &setup.grasp,
                cfg.approach.clone(),
            )?
            .forbid_seeds(EVAL_SEEDS),
        );
    }
    let spec = vt_marl::Env::spec(&envs[0]).clone();
    let mut npg = approach_learner(cfg, &spec)?;
    let mut best: (f64, Box<dyn Network>) = (-1.0, npg.policy().box_clone());
    let mut it0 = 0;
    let mut wall0 = 0.0;
    if resume && run.approach_learner().exists() {
        npg.load(&run.approach_learner())?;
        // The selection history is in approach.csv: the best so far, and whether it is done.
        let mut done = false;
        for row in csv_file::read_rows::<ApproachRow>(&run.approach_csv())? {
            it0 = row.iteration + 1;
            wall0 = row.wall_s.0;
            best.0 = best.0.max(row.held_aside_success.0);
            done |= row.selected == "done";
        }
        if run.policy_approach().exists() {
            let c = Checkpoint::load(&run.policy_approach(), "approach-actor")?;
            let n = best.1.num_params();
            best.1.params_mut().set(c.get("mean", n)?)?;
        }
        if done {
            return Ok((best.1, best.0, Learner::env_steps(&npg), wall0));
        }
    }
    let mut eval_sim = setup.sim()?;
    for it in it0..a.iterations {
        npg.collect(&mut envs)?;
        npg.update()?;
        let last = it + 1 == a.iterations;
        if (it + 1) % a.select_every == 0 || last {
            let mut driver = ApproachDriver::new(
                &setup.scene.spec.robot,
                &setup.scene.hand,
                &setup.grasp,
                cfg.approach.clone(),
                Box::new(NetActor(npg.policy().box_clone())),
            )?;
            let r = evaluate_approach(
                &mut eval_sim,
                &setup.scene.hand,
                &mut driver,
                1000..1000 + a.select_seeds as u64,
            )?;
            let better = r.success_rate > best.0;
            if better {
                best = (r.success_rate, npg.policy().box_clone());
                let mut c = Checkpoint::new("approach-actor");
                c.put("mean", best.1.params().as_slice());
                c.save(&run.policy_approach())?;
            }
            let done = last || r.success_rate >= a.stop_at;
            npg.save(&run.approach_learner(), false)?;
            csv_file::append_row(
                &run.approach_csv(),
                &ApproachRow {
                    iteration: it,
                    wall_s: Fixed(wall0 + t0.elapsed().as_secs_f64()),
                    env_steps: Learner::env_steps(&npg),
                    held_aside_success: Fixed(r.success_rate),
                    selected: if done {
                        "done"
                    } else if better {
                        "best"
                    } else {
                        ""
                    }
                    .into(),
                },
            )?;
            progress(Progress::Approach(
                it + 1,
                a.iterations,
                Some(r.success_rate),
            ));
            if done {
                break;
            }
        } else {
            progress(Progress::Approach(it + 1, a.iterations, None));
        }
    }
    Ok((
        best.1,
        best.0,
        Learner::env_steps(&npg),
        wall0 + t0.elapsed().as_secs_f64(),
    ))
}

/// A folder of finished approach phases shared by runs (`vt-magic sweep` keeps one at
/// `ROOT/approach`): `DIR/<object>/seed<S>-<K>/` holds a run's approach files (its NPG learner,
/// `approach.csv`, the selected actor) and `key.toml`, the settings the approach depends on
/// ([`ApproachCache::key`]); `<K>` is the key's 64-bit FNV-1a hash in hex, so two objects whose
/// files share a stem, or one object under other approach settings, get entries of their own
/// instead of retraining every time. An entry is used only when its key equals the run's, and
/// only once its `approach.csv` says the phase is done; it is written into a temporary folder
/// and renamed into place, so a reader never sees half of one, and when two runs race the first
/// rename wins (they trained the same approach: it is deterministic in its key).
pub struct ApproachCache {
    /// The entry's folder.
    pub dir: PathBuf,
    key: String,
}

impl ApproachCache {
    /// The entry of `cfg`'s object and seed in the cache at `root` (`setup`: the run's loaded
    /// object and reference grasp).
    pub fn new(root: &Path, cfg: &TrainConfig, setup: &Setup) -> Self {
        let object = Path::new(&cfg.object)
            .file_stem()
            .map_or_else(|| cfg.object.clone(), |s| s.to_string_lossy().into_owned());
        let key = Self::key(cfg, setup);
        let hash = vt_nets::tensor_checksum([("approach key", &[][..], key.as_bytes())]);
        ApproachCache {
            dir: root
                .join(object)
                .join(format!("seed{}-{hash:016x}", cfg.seed)),
            key,
        }
    }

    /// What the approach phase of `cfg` depends on, as text: the object's name and options, the
    /// seed, the scene, the approach env and its training, and the number of env copies (they
    /// collect the approach's trajectories too), as TOML; then the object and the reference
    /// grasp as loaded, so that an edited object or grasp file makes another key (but not the
    /// path the object was found at: a name or the file's path are the same object). Only these: a
    /// grasp-phase setting (or a new one, with its default) leaves the entries valid.
    pub fn key(cfg: &TrainConfig, setup: &Setup) -> String {
        #[derive(Serialize)]
        struct Key<'a> {
            object: &'a str,
            object_options: &'a crate::MeshObjectOptions,
            seed: u64,
            envs: usize,
            scene: &'a SceneConfig,
            approach: &'a ApproachConfig,
            approach_training: &'a ApproachTraining,
        }
        // The object as loaded, without the path it was read from: `watch`, resolved against
        // the working directory or the compiled-in assets, or the file's full path are one
        // object (keyed by the path, sweeps started from two folders trained the approach twice).
        let mut object = setup.scene.object.clone();
        object.source = PathBuf::new();
        let key = Key {
            object: &object.name,
            object_options: &cfg.object_options,
            seed: cfg.seed,
            envs: cfg.grasp_training.envs,
            scene: &cfg.scene,
            approach: &cfg.approach,
            approach_training: &cfg.approach_training,
        };
        let config = toml::to_string_pretty(&key).unwrap_or_else(|e| format!("# {e}"));
        format!(
            "{config}\n# object: {object:?}\n# reference grasp: {:?}\n",
            setup.grasp
        )
    }

    const FILES: [&'static str; 3] = [
        "approach.safetensors",
        "approach.csv",
        "approach_policy.safetensors",
    ];

    /// Copies a matching, finished entry into `run`; false when there is none.
    pub(crate) fn fetch(&self, run: &RunDir) -> Result<bool> {
        let key = std::fs::read_to_string(self.dir.join("key.toml")).unwrap_or_default();
        if key != self.key {
            return Ok(false);
        }
        for f in Self::FILES {
            copy_atomic(&self.dir.join(f), &run.0.join(f))?;
        }
        Ok(true)
    }

    /// Puts `run`'s finished approach into the cache unless an entry is there already.
    pub(crate) fn publish(&self, run: &RunDir) -> Result<()> {
        if self.dir.exists() {
            return Ok(());
        }
        let done = csv_file::read_rows::<ApproachRow>(&run.approach_csv())
            .is_ok_and(|rows| rows.last().is_some_and(|r| r.selected == "done"));
        if !done {
            return Ok(());
        }
        let parent = self.dir.parent().unwrap_or(Path::new("."));
        let tmp = parent.join(format!(
            ".{}.tmp{}",
            self.dir
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            std::process::id()
        ));
        std::fs::create_dir_all(&tmp).map_err(|source| TaskError::Io {
            path: tmp.clone(),
            source,
        })?;
        for f in Self::FILES {
            copy_atomic(&run.0.join(f), &tmp.join(f))?;
        }
        write_atomic(&tmp.join("key.toml"), self.key.as_bytes())?;
        if std::fs::rename(&tmp, &self.dir).is_err() {
            // Another run published first (the same approach), or the folder is not writable.
            let _ = std::fs::remove_dir_all(&tmp);
        }
        Ok(())
    }
}
