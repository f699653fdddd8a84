//! Every setting of a training run ([`TrainConfig`], written as the run's `config.toml`), with
//! each default's reason and evidence in its doc.

use super::method::{FingerKind, LearnerKind, Method};
use crate::envs::approach::ApproachConfig;
use crate::envs::grasp::GraspConfig;
use crate::task::grasp_scene::SceneConfig;
use crate::train::off_policy::Exploration;
use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use std::path::Path;
use vt_marl::{MaddpgConfig, NpgConfig};
use vt_nets::FusionActorConfig;

/// Approach-phase training (NPG; defaults: mjrl's NPG except where measured better).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ApproachTraining {
    /// NPG [mjrl defaults; `num_traj` 40 (a 20-trajectory batch plateaued at 70–90 % on the
    /// ball, 40 reached 100 %), initial log σ −0.5 (σ ≈ 0.6 of the Delta step)].
    pub npg: NpgConfig,
    /// Most NPG iterations [60].
    pub iterations: usize,
    /// Evaluate (deterministic mean) every this many iterations on the held-aside placements
    /// and keep the best actor [5: the success of NPG's iterates swings by ±20 % between
    /// neighbouring iterations].
    pub select_every: usize,
    /// Held-aside placements per selection (seeds 1000..) [20].
    pub select_seeds: usize,
    /// Stop once the held-aside success reaches this [1.0].
    pub stop_at: f64,
}

impl Default for ApproachTraining {
    fn default() -> Self {
        ApproachTraining {
            npg: NpgConfig {
                num_traj: 40,
                init_log_std: -0.5,
                ..NpgConfig::default()
            },
            iterations: 60,
            select_every: 5,
            select_seeds: 20,
            stop_at: 1.0,
        }
    }
}

/// The finger actors' network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FingerNet {
    /// vt-nets' visuo-tactile fusion actor (the paper's); `visual_dim`, `tactile_dim`,
    /// `act_dim` and the gate are set per finger from the observation layout.
    Fusion(FusionActorConfig),
    /// An MLP (tanh output) with these hidden widths.
    Mlp {
        /// Hidden widths.
        hidden: Vec<usize>,
    },
    /// The MLP whose parameter count matches this fusion actor's (per finger,
    /// [`vt_nets::matched_mlp_config`]): the VT-MAGIC-MLP ablation.
    MatchedMlp(FusionActorConfig),
}

/// Grasp-phase training (MADDPG; every value with its reason).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspTraining {
    /// Env-step budget of the grasp phase [100 000; on the ball (seed 1, 120 k steps) the
    /// held-aside success was 0 up to 80 k, 1.0 at 90 k and 100 k, 0.15 at 120 k, and the run
    /// keeps the best evaluated actors; 120 k took 31.9 min on 2 cores, over the 30 min goal;
    /// `stop_at` ends most runs sooner].
    pub env_steps: u64,
    /// Env copies played in parallel per round (one world per thread) [2: the machine's
    /// cores].
    pub envs: usize,
    /// MADDPG [γ 0.98 (a ~0.5 s horizon: close, then lift), τ 0.01 (openai/maddpg),
    /// critic lr 1e-3 and actor lr 3e-4 with actor updates every 2 critic updates (TD3's
    /// delay: with both at 1e-3 and no delay the actors followed untrained critics and
    /// knocked the ball away in 35 of the first 40 episodes after learning began), batch 256,
    /// replay = the budget, learning after 5 000 steps, an update round every 4 env steps
    /// (what the update cost allows: `bench-nets` puts a round at ~80 ms on 2 threads, ~20 ms per
    /// env step, of the 27–40 ms per env step measured in training), gradient-norm clip
    /// 1, openai/maddpg's pre-activation regulariser at 1e-2 (at 0 every actor saturated at
    /// ±1 within 100 k steps: the thumb closed fully above the ball; 1e-2 with updates every
    /// 4 steps: 64 % on the ball after 60 k steps), and a behaviour-cloning term on the
    /// exploration prior's transitions with Nair et al.'s Q filter, `demo_bc` 1 (rubber duck,
    /// seed 0, prior fading over the whole budget: 68 % of 50 without it, 96 % with it; the
    /// actors kept lifting after the prior's episodes thinned out)].
    pub maddpg: MaddpgConfig,
    /// Exploration noise [`Exploration::default`].
    pub exploration: Exploration,
    /// Finger actors [the fusion actor; the method sets it, [`TrainConfig::resolved`]].
    pub fingers: FingerNet,
    /// The single-agent NPG methods' learner (`sapg`, `vt-sapg`) [mjrl's NPG with 10
    /// trajectories per iteration: at ~300 steps per grasp episode mjrl's batch would make 8
    /// iterations of the 100 k-step budget, 10 make ~33 (not tuned further: the budget is the
    /// paper's constraint, equal for all methods); γ 0.98 as MADDPG's].
    pub npg: NpgConfig,
    /// The single-agent PPO methods' learner (`sappo`, `vt-sappo`) [CleanRL's defaults except
    /// γ 0.98 as MADDPG's, no observation normalisation (the observations are already scaled,
    /// [`crate::task::observe::ObsScales`], and the deployed actor then needs no statistics), the
    /// learning-rate schedule over the grasp budget].
    pub ppo: vt_marl::PpoConfig,
    /// Hidden widths of the arm and wrist actors (ReLU, tanh output) [64, 64; openai/maddpg].
    pub actor_hidden: Vec<usize>,
    /// Hidden widths of the critics (ReLU) [256, 256].
    pub critic_hidden: Vec<usize>,
    /// Checkpoint every this many env steps (at the next round boundary) [10 000: at ~25 env
    /// steps/s, a kill loses at most ~7 minutes].
    pub checkpoint_every: u64,
    /// Evaluate (harness, no shake) on held-aside placements every this many env steps and keep
    /// the best actors as the run's policy (0 = never: the latest) [10 000].
    pub eval_every: u64,
    /// Held-aside placements per periodic evaluation (seeds 2000..) [20: with 10, the 60 k
    /// actors' 0.5 held-aside became 0.64 on the 50 evaluation placements].
    pub eval_trials: usize,
    /// Stop the grasp phase once a periodic held-aside evaluation reaches this success, as the
    /// approach phase does (above 1: never; the budget runs out) [1.0: 20 of 20 held-aside
    /// placements bound the success rate below by 0.86 at 95 % confidence (0.05^(1/20)), the
    /// paper's average. Measured on the ball, seed 0 (2026-12-18, alone on 2 cores): without it the
    /// run went on to 100 k steps in 2 035 s and its best actors (80 k, 20/20) scored 50 of 50;
    /// stopped at its first 20/20 (10.6 k steps) it took 133 s and scored 50 of 50 as well,
    /// shake test passed. The held-aside success swings (1.0 at 10 k, 0 at 20 k on that run),
    /// so training on past a perfect score mostly finds it again].
    pub stop_at: f64,
    /// A metrics row every this many env steps [2 000].
    pub log_every: u64,
    /// Single-agent methods (`sapg`, `sappo`, `vt-sapg`, `vt-sappo`): episodes of the
    /// exploration prior played before training, whose successful ones become DAPG's
    /// demonstrations (behaviour cloning, then the augmented gradient: `npg.dapg`,
    /// `ppo.dapg`; Rajeswaran et al. 2018). Their env steps count against the budget [60:
    /// VT-MAGIC's prior plays ~15 % of its episodes, ~60 of a 100 k-step run; 0: the
    /// baselines learn from their own episodes only, as the paper's].
    pub demo_episodes: usize,
}

impl Default for GraspTraining {
    fn default() -> Self {
        GraspTraining {
            env_steps: 100_000,
            envs: 2,
            maddpg: MaddpgConfig {
                gamma: 0.98,
                tau: 0.01,
                actor_lr: 3e-4,
                critic_lr: 1e-3,
                policy_delay: 2,
                batch_size: 256,
                buffer_capacity: 100_000,
                learning_starts: 5_000,
                update_every: 4,
                gradient_steps: 1,
                max_grad_norm: 1.0,
                actor_reg: 1e-2,
                demo_bc: 1.0,
                ..MaddpgConfig::default()
            },
            exploration: Exploration::default(),
            fingers: FingerNet::Fusion(FusionActorConfig::default()),
            npg: NpgConfig {
                num_traj: 10,
                gamma: 0.98,
                ..NpgConfig::default()
            },
            ppo: vt_marl::PpoConfig {
                gamma: 0.98,
                normalize_obs: false,
                ..vt_marl::PpoConfig::default()
            },
            actor_hidden: vec![64, 64],
            critic_hidden: vec![256, 256],
            checkpoint_every: 10_000,
            eval_every: 10_000,
            eval_trials: 20,
            stop_at: 1.0,
            log_every: 2_000,
            demo_episodes: 60,
        }
    }
}

/// Every setting of a training run (`config.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// The method [vt-magic].
    pub method: Method,
    /// The object: a name under `assets/objects/`, an object TOML, a mesh (`.obj`, `.stl`) or
    /// a single-body URDF [ball].
    pub object: String,
    /// How a mesh or URDF object is made (mass, scale, friction, decomposition) [none: the
    /// file's own values or the documented defaults; must be empty for names and TOMLs].
    pub object_options: crate::MeshObjectOptions,
    /// The run's seed [0].
    pub seed: u64,
    /// The scene [`SceneConfig::default`].
    pub scene: SceneConfig,
    /// The approach phase [`ApproachConfig::default`].
    pub approach: ApproachConfig,
    /// Its training [`ApproachTraining::default`].
    pub approach_training: ApproachTraining,
    /// The grasp phase [`GraspConfig::default`].
    pub grasp: GraspConfig,
    /// Its training [`GraspTraining::default`].
    pub grasp_training: GraspTraining,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            method: Method::vt_magic(),
            object: "ball".into(),
            object_options: crate::MeshObjectOptions::default(),
            seed: 0,
            scene: SceneConfig::default(),
            approach: ApproachConfig::default(),
            approach_training: ApproachTraining::default(),
            grasp: GraspConfig::default(),
            grasp_training: GraspTraining::default(),
        }
    }
}

impl TrainConfig {
    /// The config with what the method decides filled in: the tactile inputs
    /// ([`GraspConfig::tactile`]) and, for multi-agent methods, the finger actors (fusion, or
    /// the MLP matched to the fusion actor's parameter count). A user's own `Mlp` fingers are
    /// kept (an experiment of theirs); the entry sets the twin critics (on for MATD3, off for
    /// MADDPG) and MATD3's target smoothing (0.2 where the config has 0: MATD3 always smooths).
    /// Idempotent; `train` writes the resolved config.
    pub fn resolved(&self) -> TrainConfig {
        let mut c = self.clone();
        c.grasp.tactile = c.method.tactile();
        if let LearnerKind::Maddpg { fingers, twin } = c.method.learner() {
            let g = &mut c.grasp_training;
            g.fingers = match (&g.fingers, fingers) {
                (FingerNet::Mlp { .. }, _) => g.fingers.clone(),
                (FingerNet::Fusion(f) | FingerNet::MatchedMlp(f), FingerKind::Fusion) => {
                    FingerNet::Fusion(f.clone())
                }
                (FingerNet::Fusion(f) | FingerNet::MatchedMlp(f), FingerKind::MatchedMlp) => {
                    FingerNet::MatchedMlp(f.clone())
                }
            };
            // The entry decides the critics: MATD3's two (the minimum in the target) with TD3's
            // target smoothing (σ 0.2, Fujimoto et al., when the config leaves it at 0), or
            // MADDPG's one, whatever the config says (a vt-matd3 run's config given with
            // `--method vt-magic` trains VT-MAGIC).
            g.maddpg.twin_critics = twin;
            if twin && g.maddpg.target_noise == 0.0 {
                g.maddpg.target_noise = 0.2;
            }
        }
        c
    }

    /// Checks every value (one-line errors naming the field).
    pub fn validate(&self) -> Result<()> {
        self.approach.validate()?;
        self.grasp.validate()?;
        crate::backend(&self.scene.backend)?;
        let g = &self.grasp_training;
        let bad = |f: &str, m: String| TaskError::Invalid {
            what: format!("grasp_training.{f}"),
            message: m,
        };
        if g.envs == 0 {
            return Err(bad("envs", "0 must be > 0".into()));
        }
        if g.checkpoint_every == 0 || g.log_every == 0 {
            return Err(bad("checkpoint_every/log_every", "must be > 0".into()));
        }
        if g.stop_at.is_nan() || g.stop_at < 0.0 {
            return Err(bad(
                "stop_at",
                format!("{} must be ≥ 0 (above 1: never)", g.stop_at),
            ));
        }
        let a = &self.approach_training;
        if a.select_every == 0 || a.select_seeds == 0 {
            return Err(TaskError::Invalid {
                what: "approach_training.select_every/select_seeds".into(),
                message: "must be > 0".into(),
            });
        }
        Ok(())
    }

    /// Reads `config.toml`-style TOML over the defaults: a field the file does not set keeps
    /// [`TrainConfig::default`]'s value, also inside a table it sets in part (plain serde
    /// defaults would reset a partly given `[grasp_training.maddpg]` to vt-marl's openai/maddpg
    /// defaults instead of this task's). Errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            path: path.to_owned(),
            source,
        })?;
        let bad = |element: String, message: String| TaskError::Config {
            path: path.to_owned(),
            element,
            message,
        };
        let mut user: toml::Table = toml::from_str(&text).map_err(|e| {
            bad(
                e.span()
                    .map(|s| format!("bytes {}..{}", s.start, s.end))
                    .unwrap_or_else(|| "document".into()),
                e.message().to_string(),
            )
        })?;
        let mut merged = toml::Table::try_from(TrainConfig::default())
            .map_err(|e| bad("defaults".into(), e.to_string()))?;
        migrate_physics(&mut user);
        merge_toml(&mut merged, user);
        let cfg: TrainConfig = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| bad("field".into(), e.message().to_string()))?;
        // A value the file gave (or left at a default the file's other values rule out): the
        // error names the file too.
        cfg.validate().map_err(|e| match e {
            TaskError::Invalid { what, message } => bad(what, message),
            e => e,
        })?;
        Ok(cfg)
    }

    /// As TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# not serialisable: {e}\n"))
    }
}

/// Deep-merges `over` into `base`: tables merge key by key, anything else replaces; a table
/// whose `kind` (the tag of an enum such as [`FingerNet`]) differs replaces the default's.
fn merge_toml(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o))
                if o.get("kind").is_none_or(|kind| b.get("kind") == Some(kind)) =>
            {
                merge_toml(b, o)
            }
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Moves the rapier-only settings a config written before the backend split names under
/// `[scene.physics]` into `[scene.rapier]` (runs and shipped policies keep loading; a value
/// already under `[scene.rapier]` wins).
fn migrate_physics(user: &mut toml::Table) {
    let Some(toml::Value::Table(scene)) = user.get_mut("scene") else {
        return;
    };
    let Some(toml::Value::Table(physics)) = scene.get_mut("physics") else {
        return;
    };
    let moved: Vec<(String, toml::Value)> = vt_sim::RAPIER_ONLY_PHYSICS_KEYS
        .iter()
        .filter_map(|k| physics.remove(*k).map(|v| (k.to_string(), v)))
        .collect();
    if moved.is_empty() {
        return;
    }
    let rapier = scene
        .entry("rapier")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(r) = rapier {
        for (k, v) in moved {
            r.entry(k).or_insert(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_text(text: &str) -> Result<TrainConfig> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, text).unwrap();
        TrainConfig::load(&path)
    }

    #[test]
    fn a_config_from_before_the_backend_split_loads_with_its_rapier_settings_moved() {
        let c = load_text("[scene.physics]\ndt = 0.001\npgs_iterations = 7\nccd_substeps = 0\n")
            .unwrap();
        assert_eq!(c.scene.physics.dt, 0.001);
        assert_eq!(c.scene.rapier.pgs_iterations, 7);
        assert_eq!(c.scene.rapier.ccd_substeps, 0);
        // A value under [scene.rapier] wins over the old place.
        let c =
            load_text("[scene.physics]\npgs_iterations = 7\n[scene.rapier]\npgs_iterations = 3\n")
                .unwrap();
        assert_eq!(c.scene.rapier.pgs_iterations, 3);
    }

    #[test]
    fn a_bad_value_is_an_error_naming_the_file_and_the_field() {
        let e = load_text("[scene]\nbackend = \"mujoko\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.toml") && e.contains("mujoko"), "{e}");
        let e = load_text("[grasp_training]\nenvs = 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.toml") && e.contains("envs"), "{e}");
    }

    #[test]
    fn the_method_entry_decides_the_critics() {
        let mut c = TrainConfig {
            method: Method::parse("vt-matd3").unwrap(),
            ..TrainConfig::default()
        };
        let r = c.resolved();
        assert!(r.grasp_training.maddpg.twin_critics);
        assert_eq!(r.grasp_training.maddpg.target_noise, 0.2);
        assert_eq!(r.resolved(), r, "idempotent");
        // A MATD3 run's config given for VT-MAGIC trains VT-MAGIC's single critics.
        c = r;
        c.method = Method::vt_magic();
        assert!(!c.resolved().grasp_training.maddpg.twin_critics);
    }
}
