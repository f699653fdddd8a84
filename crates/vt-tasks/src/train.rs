//! `vt-magic train`: both phases of a method on one object into a run directory, resumable.
//!
//! Run directory (every file written atomically):
//! * `config.toml` — every setting used ([`TrainConfig`]);
//! * `approach.safetensors` — the NPG learner (latest selection point), `approach.csv` — its
//!   iterations (env steps, wall time, held-aside success), `approach_policy.safetensors` —
//!   the selected approach actor;
//! * `grasp.safetensors` — the grasp learner with its replay buffer and every generator, at
//!   the last checkpoint (a round boundary: see [`crate::learn`]);
//! * `metrics.csv` — per log point: env steps, wall time, episodes, per-agent mean returns,
//!   outcome counts, the latest periodic held-aside evaluation's success (`eval_success`: it
//!   repeats on every row until the next evaluation, so the rows just after each multiple of
//!   `eval_every` are the evaluations), critic/actor losses, the team return and the prior's
//!   episodes; `curve.png`;
//! * `policy.safetensors` — the actors only (approach + the 7 grasp actors), what `eval`,
//!   `render` and `demo` load.
//!
//! Seeds: training episodes of the grasp phase are seeded with [`train_seed`] (≥ 2³², never an
//! evaluation seed); the approach's NPG episodes come from vt-marl's `episode_seed` and the
//! envs refuse the evaluation seeds 0..49; the held-aside selection and periodic evaluation use
//! 1000.. and 2000.. .

use crate::approach::{ApproachConfig, ApproachDriver, ApproachEnv, NetActor};
use crate::eval::{run_trial, EvalConfig};
use crate::grasp::ReferenceGrasp;
use crate::grasp_env::{GraspConfig, GraspEnv, GraspOutcome};
use crate::io::{copy_atomic, write_atomic};
use crate::learn::{play_round, EpisodeLog, Exploration, Feeder};
use crate::runner::{eval_config_for, grasp_path};
use crate::scene::{GraspScene, SceneConfig};
use crate::{evaluate_approach, Actor, LearnedPolicy, Result, TaskError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use vt_marl::{
    Checkpoint, Env, Learner, Maddpg, MaddpgConfig, Npg, NpgConfig, Ppo, TeamEnv, VecEnv,
};
use vt_nets::{Activation, ActorConfig, FusionActorConfig, MlpConfig, Network, TactileGate};
use vt_sim::RapierSim;

/// The evaluation's placement seeds (DESIGN.md §5): training never uses them.
pub const EVAL_SEEDS: std::ops::Range<u64> = 0..50;

/// Seed of training episode `k` of a run seeded `seed`: ≥ 2³², so never an evaluation seed.
pub fn train_seed(seed: u64, k: u64) -> u64 {
    (1u64 << 32) + (vt_marl::episode_seed(seed, k) >> 32)
}

/// The learning method (paper, "Compared Methods"; DESIGN.md §4). Every method shares the
/// approach phase, the rewards, the reference grasps, the action maps and the env-step budget;
/// what differs is [`Method::family`] — the registry: adding a method is one variant, its
/// name, and its entry there (plus a learner config if it brings a new learner).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// MADDPG, fusion actors for the fingers, MLP actors for arm and wrist (the paper's).
    #[default]
    VtMagic,
    /// VT-MAGIC with the tactile inputs zeroed (paper: VT-MAGIC-NF, Table 4).
    VtMagicNf,
    /// VT-MAGIC with matched-parameter MLP finger actors (paper: VT-MAGIC-MLP, Table 4).
    VtMagicMlp,
    /// One NPG agent over all 30 joints, visual state only (paper: SAPG).
    Sapg,
    /// One PPO agent over all 30 joints, visual state only (paper: SAPPO).
    Sappo,
    /// SAPG plus the tactile state (paper: VT-SAPG).
    VtSapg,
    /// SAPPO plus the tactile state (paper: VT-SAPPO).
    VtSappo,
}

/// The finger actors of a multi-agent method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FingerKind {
    /// The visuo-tactile fusion actor.
    Fusion,
    /// An MLP with the fusion actor's parameter count ([`vt_nets::matched_mlp_config`]).
    MatchedMlp,
}

/// The single agent's learner of a single-agent method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SingleLearner {
    /// Natural policy gradient ([`GraspTraining::npg`]).
    Npg,
    /// PPO ([`GraspTraining::ppo`]).
    Ppo,
}

/// How a method learns the grasp phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Seven agents, MADDPG (centralised critics), MLP arm and wrist actors.
    Multi {
        /// The finger actors.
        fingers: FingerKind,
        /// Whether the tactile inputs are given (false: zeroed).
        tactile: bool,
    },
    /// One agent over the concatenated (global) state and all 30 joints, rewarded with the sum
    /// of the seven agents' rewards ([`vt_marl::TeamEnv`]).
    Single {
        /// Its learner.
        learner: SingleLearner,
        /// Whether the tactile state is given (false: zeroed — "visual state only").
        tactile: bool,
    },
}

impl Method {
    /// Every method, for `--method` parsing and sweeps (the paper's Table 1 order, then the
    /// ablations).
    pub const ALL: [Method; 7] = [
        Method::VtMagic,
        Method::Sapg,
        Method::Sappo,
        Method::VtSapg,
        Method::VtSappo,
        Method::VtMagicNf,
        Method::VtMagicMlp,
    ];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Method::VtMagic => "vt-magic",
            Method::VtMagicNf => "vt-magic-nf",
            Method::VtMagicMlp => "vt-magic-mlp",
            Method::Sapg => "sapg",
            Method::Sappo => "sappo",
            Method::VtSapg => "vt-sapg",
            Method::VtSappo => "vt-sappo",
        }
    }

    /// The registry: how each method learns the grasp phase.
    pub fn family(self) -> Family {
        use Family::*;
        match self {
            Method::VtMagic => Multi {
                fingers: FingerKind::Fusion,
                tactile: true,
            },
            Method::VtMagicNf => Multi {
                fingers: FingerKind::Fusion,
                tactile: false,
            },
            Method::VtMagicMlp => Multi {
                fingers: FingerKind::MatchedMlp,
                tactile: true,
            },
            Method::Sapg => Single {
                learner: SingleLearner::Npg,
                tactile: false,
            },
            Method::Sappo => Single {
                learner: SingleLearner::Ppo,
                tactile: false,
            },
            Method::VtSapg => Single {
                learner: SingleLearner::Npg,
                tactile: true,
            },
            Method::VtSappo => Single {
                learner: SingleLearner::Ppo,
                tactile: true,
            },
        }
    }

    /// The method named `s` (one-line error listing the known ones).
    pub fn parse(s: &str) -> Result<Method> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| TaskError::Invalid {
                what: format!("method `{s}`"),
                message: format!(
                    "unknown; known: {}",
                    Method::ALL.map(|m| m.name()).join(", ")
                ),
            })
    }
}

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
    /// [`crate::observe::ObsScales`], and the deployed actor then needs no statistics), the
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
            method: Method::VtMagic,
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
    /// kept (an experiment of theirs). Idempotent; `train` writes the resolved config.
    pub fn resolved(&self) -> TrainConfig {
        let mut c = self.clone();
        match c.method.family() {
            Family::Multi { fingers, tactile } => {
                c.grasp.tactile = tactile;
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
            }
            Family::Single { tactile, .. } => c.grasp.tactile = tactile,
        }
        c
    }

    /// Checks every value (one-line errors naming the field).
    pub fn validate(&self) -> Result<()> {
        self.approach.validate()?;
        self.grasp.validate()?;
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
        let user: toml::Table = toml::from_str(&text).map_err(|e| {
            bad(
                e.span()
                    .map(|s| format!("bytes {}..{}", s.start, s.end))
                    .unwrap_or_else(|| "document".into()),
                e.message().to_string(),
            )
        })?;
        let mut merged = toml::Table::try_from(TrainConfig::default())
            .map_err(|e| bad("defaults".into(), e.to_string()))?;
        merge_toml(&mut merged, user);
        let cfg: TrainConfig = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| bad("field".into(), e.message().to_string()))?;
        cfg.validate()?;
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

/// What the progress callback is told.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// An approach iteration finished: (iteration, of, held-aside success if evaluated).
    Approach(usize, usize, Option<f64>),
    /// A grasp round finished.
    Grasp {
        /// Env steps so far.
        env_steps: u64,
        /// The budget.
        budget: u64,
        /// Mean team return of recent episodes.
        recent_return: f64,
        /// Fraction of recent training episodes ending in a stable grasp.
        recent_success: f64,
    },
    /// A line worth logging.
    Note(String),
}

/// What a finished (or interrupted) training run reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainReport {
    /// The run directory.
    pub run: PathBuf,
    /// Grasp-phase env steps.
    pub env_steps: u64,
    /// Approach-phase env steps.
    pub approach_env_steps: u64,
    /// Wall time of the whole run so far (s).
    pub wall_s: f64,
    /// Held-aside approach success of the selected approach actor.
    pub approach_success: f64,
    /// Success of the last periodic evaluation (held-aside seeds), if any.
    pub final_eval_success: Option<f64>,
    /// Whether it stopped before its budget (Ctrl-C).
    pub interrupted: bool,
    /// Seconds spent in rollouts (physics and acting) by this process: a resumed run counts
    /// from its resume (unlike `wall_s`, which continues the metrics' clock), so a `--resume` of
    /// a finished run reports 0.
    pub rollout_s: f64,
    /// Seconds spent feeding the learner (its updates), by this process (see `rollout_s`).
    pub update_s: f64,
    /// Floating-point work of this process's updates (GFLOP, counted from the networks'
    /// architectures: `vt_marl::Maddpg::update_flops`); `None` for the single-agent methods.
    pub update_gflop: Option<f64>,
}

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

/// Everything built from a config for one object: the scene, its reference grasp, the
/// evaluation protocol for it.
pub struct Setup {
    /// The scene.
    pub scene: GraspScene,
    /// The reference grasp.
    pub grasp: ReferenceGrasp,
    /// The evaluation protocol (centre of mass, surface points filled in).
    pub eval: EvalConfig,
}

impl Setup {
    /// Loads the scene and the reference grasp of `cfg.object` (a missing grasp file is a
    /// one-line error naming it and the command that makes it).
    pub fn new(cfg: &TrainConfig) -> Result<Self> {
        let object = crate::resolve_object(&cfg.object, &cfg.object_options)?;
        let scene = GraspScene::for_object(&cfg.scene, object, None)?;
        let path = grasp_path(&scene.object.name);
        if !path.exists() {
            return Err(TaskError::Config {
                path,
                element: format!("reference grasp of `{}`", scene.object.name),
                message: format!(
                    "missing; make it with `vt-magic grasps synth --object {}`",
                    cfg.object
                ),
            });
        }
        let grasp = ReferenceGrasp::load(&path)?;
        let eval = eval_config_for(&scene, &EvalConfig::default());
        Ok(Setup { scene, grasp, eval })
    }

    fn sim(&self) -> Result<RapierSim> {
        Ok(RapierSim::new(self.scene.spec.clone())?)
    }
}

/// The approach phase's NPG learner for `cfg` (mjrl's networks).
fn approach_learner(cfg: &TrainConfig, spec: &vt_marl::EnvSpec) -> Result<Npg> {
    let npg = NpgConfig {
        seed: cfg.seed.wrapping_mul(7919).wrapping_add(1),
        ..cfg.approach_training.npg.clone()
    };
    Ok(Npg::new(npg, spec)?)
}

/// Per agent: its actor, and its critics (one for MADDPG, two for MATD3).
type AgentNetworks = (Vec<Box<dyn Network>>, Vec<Vec<Box<dyn Network>>>);

/// Observation/action layout of the grasp phase, from a built env.
fn grasp_networks(cfg: &TrainConfig, spec: &vt_marl::ParallelEnvSpec) -> Result<AgentNetworks> {
    let g = &cfg.grasp_training;
    let cin = spec.state_dim
        + spec
            .agents
            .iter()
            .map(|a| a.action_space.dim())
            .sum::<usize>();
    let base = cfg.seed.wrapping_mul(1_000_003);
    let mut actors = Vec::new();
    let mut critics = Vec::new();
    for (i, ag) in spec.agents.iter().enumerate() {
        actors.push(actor_network(
            cfg,
            i,
            ag.obs_dim,
            ag.action_space.dim(),
            base + i as u64,
        )?);
        let n_critics = if g.maddpg.twin_critics { 2 } else { 1 };
        let mut cs: Vec<Box<dyn Network>> = Vec::new();
        for k in 0..n_critics {
            cs.push(Box::new(
                MlpConfig {
                    in_dim: cin,
                    out_dim: 1,
                    hidden: g.critic_hidden.clone(),
                    activation: Activation::Relu,
                    output_activation: Activation::Identity,
                    output_init_bound: None,
                    ..MlpConfig::default()
                }
                .build::<f32>(base + 100 + 10 * i as u64 + k)?,
            ));
        }
        critics.push(cs);
    }
    Ok((actors, critics))
}

/// Agent `i`'s actor network (initialised from `seed`).
pub fn actor_network(
    cfg: &TrainConfig,
    i: usize,
    obs_dim: usize,
    act_dim: usize,
    seed: u64,
) -> Result<Box<dyn Network>> {
    let g = &cfg.grasp_training;
    let finger = i >= 2;
    // A finger's fusion config from its observation layout `[visual | tactile | gate]`.
    let fusion = |fc: &FusionActorConfig| {
        let gate = crate::observe::Tactile::PER_FINGER + 1;
        FusionActorConfig {
            visual_dim: obs_dim - gate,
            tactile_dim: crate::observe::Tactile::PER_FINGER,
            act_dim,
            tactile_gate: TactileGate::InputColumn,
            ..fc.clone()
        }
    };
    Ok(match (&g.fingers, finger) {
        (FingerNet::Fusion(fc), true) => Box::new(fusion(fc).build::<f32>(seed)?),
        (FingerNet::MatchedMlp(fc), true) => {
            Box::new(vt_nets::matched_mlp_config(&fusion(fc)).build::<f32>(seed)?)
        }
        (FingerNet::Mlp { hidden }, true) => mlp_actor(obs_dim, hidden, act_dim, seed)?,
        (_, false) => mlp_actor(obs_dim, &g.actor_hidden, act_dim, seed)?,
    })
}

fn mlp_actor(obs: usize, hidden: &[usize], act: usize, seed: u64) -> Result<Box<dyn Network>> {
    Ok(Box::new(
        ActorConfig {
            obs_dim: obs,
            act_dim: act,
            hidden: hidden.to_vec(),
            ..ActorConfig::default()
        }
        .build::<f32>(seed)?,
    ))
}

/// The actors of a run: approach mean + 7 grasp actors, as networks.
pub struct Actors {
    /// The approach actor (NPG mean).
    pub approach: Box<dyn Network>,
    /// The grasp actors, [`crate::Part::ALL`] order; for a single-agent method one actor over
    /// the global state and all 30 joints.
    pub grasp: Vec<Box<dyn Network>>,
}

impl Actors {
    /// Saves the actors only (what `eval` and the shipped policies need), atomically.
    pub fn save(&self, path: &Path, cfg: &TrainConfig) -> Result<()> {
        let mut c = Checkpoint::new("vt-magic-policy");
        c.put_meta("method", cfg.method.name());
        c.put_meta("object", &cfg.object);
        c.put("approach", self.approach.params().as_slice());
        for (i, a) in self.grasp.iter().enumerate() {
            c.put(format!("agent{i}"), a.params().as_slice());
        }
        Ok(c.save(path)?)
    }

    /// Builds the networks `cfg` describes for `setup` and loads their parameters from
    /// `path` (a file of another method or shape is a typed error naming the tensor).
    pub fn load(path: &Path, cfg: &TrainConfig, setup: &Setup) -> Result<Self> {
        let mut a = Self::build(cfg, setup)?;
        let c = Checkpoint::load(path, "vt-magic-policy")?;
        let n = a.approach.num_params();
        a.approach.params_mut().set(c.get("approach", n)?)?;
        for (i, net) in a.grasp.iter_mut().enumerate() {
            let n = net.num_params();
            net.params_mut().set(c.get(&format!("agent{i}"), n)?)?;
        }
        Ok(a)
    }

    /// Fresh networks of the shapes `cfg` gives for `setup`.
    pub fn build(cfg: &TrainConfig, setup: &Setup) -> Result<Self> {
        let env = ApproachEnv::new(
            setup.sim()?,
            &setup.scene.hand,
            &setup.grasp,
            cfg.approach.clone(),
        )?;
        let npg = approach_learner(cfg, vt_marl::Env::spec(&env))?;
        let genv = grasp_env(cfg, setup, Box::new(NetActor(npg.policy().box_clone())))?;
        let grasp = match cfg.method.family() {
            Family::Multi { .. } => {
                let spec = vt_marl::ParallelEnv::spec(&genv).clone();
                grasp_networks(cfg, &spec)?.0
            }
            Family::Single { learner, .. } => {
                let team = TeamEnv::new(genv);
                let spec = vt_marl::Env::spec(&team).clone();
                vec![SingleAgent::new(cfg, learner, &spec)?.policy()]
            }
        };
        Ok(Actors {
            approach: npg.policy().box_clone(),
            grasp,
        })
    }

    /// The learned pipeline as a harness policy.
    pub fn policy(&self, cfg: &TrainConfig, setup: &Setup) -> Result<LearnedPolicy> {
        LearnedPolicy::new(
            cfg.method.name(),
            &setup.scene.spec.robot,
            &setup.scene.hand,
            &setup.grasp,
            setup.eval.probe(),
            cfg.approach.clone(),
            Box::new(NetActor(self.approach.clone())),
            &cfg.grasp,
            self.grasp
                .iter()
                .map(|a| Box::new(NetActor(a.clone())) as Box<dyn Actor>)
                .collect(),
        )
    }
}

fn grasp_env(
    cfg: &TrainConfig,
    setup: &Setup,
    approach: Box<dyn Actor>,
) -> Result<GraspEnv<RapierSim>> {
    Ok(GraspEnv::new(
        setup.sim()?,
        &setup.scene.hand,
        &setup.grasp,
        setup.eval.probe(),
        cfg.approach.clone(),
        approach,
        cfg.grasp.clone(),
    )?
    .forbid_seeds(EVAL_SEEDS))
}

fn csv_append(path: &Path, header: &str, row: &str) -> Result<()> {
    let mut text = std::fs::read_to_string(path).unwrap_or_default();
    if text.is_empty() {
        text.push_str(header);
        text.push('\n');
    }
    text.push_str(row);
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Keeps the header and the rows whose first column (env steps) is ≤ `upto`; returns the
/// last kept row's wall time (second column) if any.
fn csv_truncate(path: &Path, upto: u64) -> Result<f64> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(0.0);
    };
    let mut out = String::new();
    let mut wall = 0.0;
    for (k, line) in text.lines().enumerate() {
        let mut cols = line.split(',');
        let steps = cols.next().and_then(|c| c.parse::<u64>().ok());
        match steps {
            None if k == 0 => {}
            Some(s) if s <= upto => {
                wall = cols.next().and_then(|c| c.parse().ok()).unwrap_or(wall);
            }
            _ => continue,
        }
        out.push_str(line);
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())?;
    Ok(wall)
}

/// Trains (or, with `resume`, continues) the run in `dir` with `cfg`. `stop` is checked at
/// round boundaries (Ctrl-C): the run then checkpoints and returns with `interrupted`.
pub fn train(
    dir: &Path,
    cfg: &TrainConfig,
    resume: bool,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport> {
    train_with(dir, cfg, resume, None, stop, progress)
}

/// [`train`], sharing the approach phase through `approach_cache` ([`ApproachCache`]): a run
/// whose approach (object, seed, scene, approach settings) is in the cache copies it instead of
/// training it, and a run that trains one puts it there. Why: every method of one object and
/// seed starts from the same approach policy (the paper's comparison), and training it again
/// for each method cost 29–114 s a run.
pub fn train_with(
    dir: &Path,
    cfg: &TrainConfig,
    resume: bool,
    approach_cache: Option<&Path>,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport> {
    let cfg = &cfg.resolved();
    cfg.validate()?;
    let run = RunDir(dir.to_path_buf());
    // Held to the end: a second trainer of this directory stops here, having written nothing.
    let _lock = crate::RunLock::acquire(dir)?;
    let t0 = std::time::Instant::now();
    if resume {
        let on_disk = TrainConfig::load(&run.config())?;
        if on_disk != *cfg {
            return Err(TaskError::Config {
                path: run.config(),
                element: "config".into(),
                message: "differs from the settings given for --resume (resume with the run's own config)".into(),
            });
        }
    } else {
        if run.config().exists() {
            return Err(TaskError::Config {
                path: run.config(),
                element: "run directory".into(),
                message: "already holds a run; use --resume to continue it or another --out".into(),
            });
        }
        write_atomic(&run.config(), cfg.to_toml().as_bytes())?;
    }
    let setup = Setup::new(cfg)?;
    // A mesh or URDF object: its generated object file beside the run, to see and edit.
    crate::write_generated_object(&setup.scene.object, dir)?;
    // 1. Approach.
    let cache = approach_cache.map(|c| ApproachCache::new(c, cfg, &setup));
    let mut approach_resume = resume;
    if let Some(c) = &cache {
        if !(resume && run.approach_learner().exists()) && c.fetch(&run)? {
            progress(Progress::Note(format!(
                "the approach phase comes from {}",
                c.dir.display()
            )));
            approach_resume = true;
        }
    }
    let (approach, approach_success, approach_steps, approach_wall) =
        train_approach(&run, cfg, &setup, approach_resume, progress)?;
    if let Some(c) = &cache {
        c.publish(&run)?;
    }
    // 2. Grasp.
    let mut report = match cfg.method.family() {
        Family::Multi { .. } => train_grasp(&run, cfg, &setup, approach, resume, stop, progress)?.0,
        Family::Single { learner, .. } => {
            train_grasp_single(&run, cfg, &setup, approach, learner, resume, stop, progress)?
        }
    };
    report.approach_success = approach_success;
    report.approach_env_steps = approach_steps;
    report.wall_s += approach_wall;
    let _ = t0;
    Ok(report)
}

/// Trains the approach phase (or reloads it when finished); returns the selected actor, its
/// held-aside success, the env steps and the wall time spent.
fn train_approach(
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
    let header = "iteration,wall_s,env_steps,held_aside_success,selected";
    if resume && run.approach_learner().exists() {
        npg.load(&run.approach_learner())?;
        // The selection history is in approach.csv: the best so far, and whether it is done.
        let text = std::fs::read_to_string(run.approach_csv()).unwrap_or_default();
        let mut done = false;
        for line in text.lines().skip(1) {
            let c: Vec<&str> = line.split(',').collect();
            if c.len() < 5 {
                continue;
            }
            it0 = c[0].parse::<usize>().unwrap_or(0) + 1;
            wall0 = c[1].parse().unwrap_or(0.0);
            let s: f64 = c[3].parse().unwrap_or(-1.0);
            if s > best.0 {
                best.0 = s;
            }
            done |= c[4] == "done";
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
            csv_append(
                &run.approach_csv(),
                header,
                &format!(
                    "{it},{:.1},{},{:.3},{}",
                    wall0 + t0.elapsed().as_secs_f64(),
                    Learner::env_steps(&npg),
                    r.success_rate,
                    if done {
                        "done"
                    } else if better {
                        "best"
                    } else {
                        ""
                    }
                ),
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
    fn fetch(&self, run: &RunDir) -> Result<bool> {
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
    fn publish(&self, run: &RunDir) -> Result<()> {
        if self.dir.exists() {
            return Ok(());
        }
        let done = std::fs::read_to_string(run.approach_csv())
            .is_ok_and(|t| t.lines().last().is_some_and(|l| l.ends_with(",done")));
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

impl RunDir {
    /// The selected approach actor.
    pub fn policy_approach(&self) -> PathBuf {
        self.0.join("approach_policy.safetensors")
    }
}

/// Trains the grasp phase; returns the report and the final actors.
fn train_grasp(
    run: &RunDir,
    cfg: &TrainConfig,
    setup: &Setup,
    approach: Box<dyn Network>,
    resume: bool,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<(TrainReport, Actors)> {
    let g = &cfg.grasp_training;
    let t0 = std::time::Instant::now();
    let mut envs = Vec::new();
    for _ in 0..g.envs {
        envs.push(grasp_env(cfg, setup, Box::new(NetActor(approach.clone())))?);
    }
    let spec = vt_marl::ParallelEnv::spec(&envs[0]).clone();
    let (actors, critics) = grasp_networks(cfg, &spec)?;
    let mcfg = MaddpgConfig {
        seed: cfg.seed.wrapping_mul(31).wrapping_add(5),
        ..g.maddpg.clone()
    };
    let mut learner = Maddpg::with_networks(mcfg, &spec, actors, critics)?;
    let mut wall0 = 0.0;
    if resume && run.grasp_learner().exists() {
        learner.load(&run.grasp_learner())?;
        wall0 = csv_truncate(&run.metrics(), learner.env_steps())?;
        progress(Progress::Note(format!(
            "resumed the grasp phase at {} env steps",
            learner.env_steps()
        )));
    } else if resume {
        csv_truncate(&run.metrics(), 0)?;
    }
    let n = g.envs;
    let mut logs = vec![EpisodeLog::default(); n];
    let mut feeder = Feeder::default();
    let header = metrics_header();
    let mut window = Window::default();
    let (mut rollout_s, mut update_s) = (0.0, 0.0);
    let updates0 = learner.updates();
    let mut next_log = (learner.env_steps() / g.log_every + 1) * g.log_every;
    let mut next_ckpt = (learner.env_steps() / g.checkpoint_every + 1) * g.checkpoint_every;
    let mut next_eval = learner
        .env_steps()
        .checked_div(g.eval_every)
        .map_or(u64::MAX, |k| (k + 1) * g.eval_every);
    let mut last_eval: Option<f64> = None;
    // Policy selection (as in the approach phase): DDPG's iterates swing — measured on the
    // ball, held-aside success 0.8 at 70 k steps, 0.3 at 90 k — so the run keeps the best.
    let mut best_eval = selection_on_resume(run, resume)?;
    let mut interrupted = false;
    let mut eval_sim = setup.sim()?;
    while learner.env_steps() < g.env_steps {
        if best_eval >= g.stop_at {
            progress(Progress::Note(stopped_note(
                best_eval,
                g.stop_at,
                learner.env_steps(),
            )));
            break;
        }
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let k0 = learner.episodes();
        let seeds: Vec<u64> = (0..n as u64)
            .map(|k| train_seed(cfg.seed, k0 + k))
            .collect();
        let std = g.exploration.std(learner.env_steps(), g.env_steps);
        let t = std::time::Instant::now();
        play_round(
            &mut envs,
            &learner,
            &seeds,
            std,
            &g.exploration,
            g.env_steps,
            &mut logs,
        )?;
        rollout_s += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        for l in &logs {
            let demo = g.exploration.prior.is_demo(l);
            if let Some(st) = feeder.feed(&mut learner, l, demo)? {
                window.stats(&st);
            }
            window.add(l);
        }
        update_s += t.elapsed().as_secs_f64();
        let steps = learner.env_steps();
        progress(Progress::Grasp {
            env_steps: steps,
            budget: g.env_steps,
            recent_return: window.team_return(),
            recent_success: window.success(),
        });
        if steps >= next_eval {
            next_eval += g.eval_every;
            let actors = Actors {
                approach: approach.clone(),
                grasp: (0..7).map(|i| learner.actor(i).box_clone()).collect(),
            };
            let x = held_aside_success(cfg, setup, &actors, &mut eval_sim)?;
            last_eval = Some(x);
            if x >= best_eval {
                best_eval = x;
                select(run, cfg, &actors, steps, x)?;
            }
        }
        if steps >= next_log {
            next_log += g.log_every;
            csv_append(
                &run.metrics(),
                &header,
                &window.row(
                    steps,
                    wall0 + t0.elapsed().as_secs_f64(),
                    learner.episodes(),
                    last_eval,
                ),
            )?;
            window = Window::default();
            plot_curve(run, cfg)?;
        }
        if steps >= next_ckpt {
            next_ckpt += g.checkpoint_every;
            let actors = Actors {
                approach: approach.clone(),
                grasp: (0..7).map(|i| learner.actor(i).box_clone()).collect(),
            };
            checkpoint(run, cfg, &learner, &actors, best_eval < 0.0)?;
        }
    }
    let actors = Actors {
        approach,
        grasp: (0..7).map(|i| learner.actor(i).box_clone()).collect(),
    };
    checkpoint(run, cfg, &learner, &actors, best_eval < 0.0)?;
    plot_curve(run, cfg)?;
    Ok((
        TrainReport {
            run: run.0.clone(),
            env_steps: learner.env_steps(),
            approach_env_steps: 0,
            wall_s: wall0 + t0.elapsed().as_secs_f64(),
            approach_success: 0.0,
            final_eval_success: last_eval,
            interrupted,
            rollout_s,
            update_s,
            update_gflop: learner
                .update_flops()
                .map(|f| f * (learner.updates() - updates0) as f64 / 1e9),
        },
        actors,
    ))
}

/// The grasp env seen by one agent ([`TeamEnv`]), recording how its episodes end (for the
/// metrics; a single-agent learner collects whole trajectories out of sight).
struct TeamGrasp {
    team: TeamEnv<GraspEnv<RapierSim>>,
    ret: f64,
    /// Finished episodes since the last [`TeamGrasp::take`]: outcome, team return, approach ok.
    ended: Vec<(GraspOutcome, f64, bool)>,
}

impl Env for TeamGrasp {
    fn spec(&self) -> &vt_marl::EnvSpec {
        self.team.spec()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> vt_marl::Result<()> {
        self.ret = 0.0;
        self.team.reset(seed, obs)
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> vt_marl::Result<vt_marl::Step> {
        let s = self.team.step(action, obs)?;
        self.ret += s.reward as f64;
        if s.done() {
            let e = self.team.inner();
            self.ended
                .push((e.outcome(), self.ret, e.approach_succeeded()));
        }
        Ok(s)
    }
}

/// A single-agent method's learner, with the env copies it collects from.
enum SingleAgent {
    Npg(Box<Npg>),
    Ppo(Box<Ppo>),
}

impl SingleAgent {
    /// The learner of `kind` for the team env `spec`, seeded from the run's seed.
    fn new(cfg: &TrainConfig, kind: SingleLearner, spec: &vt_marl::EnvSpec) -> Result<Self> {
        let g = &cfg.grasp_training;
        Ok(match kind {
            SingleLearner::Npg => SingleAgent::Npg(Box::new(Npg::new(
                NpgConfig {
                    seed: cfg.seed.wrapping_mul(7919).wrapping_add(3),
                    ..g.npg.clone()
                },
                spec,
            )?)),
            SingleLearner::Ppo => SingleAgent::Ppo(Box::new(Ppo::new(
                vt_marl::PpoConfig {
                    // ≥ 1, so that the env copies' reset seeds (seed · 1 000 003 + k) are never
                    // the evaluation's 0..49.
                    seed: 1000 + cfg.seed,
                    total_timesteps: g.env_steps,
                    num_envs: g.envs,
                    ..g.ppo.clone()
                },
                spec,
            )?)),
        })
    }
    fn learner(&self) -> &dyn Learner {
        match self {
            SingleAgent::Npg(l) => l.as_ref(),
            SingleAgent::Ppo(l) => l.as_ref(),
        }
    }
    fn learner_mut(&mut self) -> &mut dyn Learner {
        match self {
            SingleAgent::Npg(l) => l.as_mut(),
            SingleAgent::Ppo(l) => l.as_mut(),
        }
    }
    /// Gives the learner DAPG's demonstrations, and with `clone` behaviour-clones onto them
    /// first (a resumed run's checkpoint already holds the cloned start); returns the cloning
    /// loss (0 without it).
    fn learn_from(&mut self, demos: vt_marl::Demonstrations, clone: bool) -> Result<f32> {
        match self {
            SingleAgent::Npg(l) => l.set_demonstrations(demos)?,
            SingleAgent::Ppo(l) => l.set_demonstrations(demos)?,
        }
        if !clone {
            return Ok(0.0);
        }
        Ok(match self {
            SingleAgent::Npg(l) => l.behaviour_clone()?,
            SingleAgent::Ppo(l) => l.behaviour_clone()?,
        })
    }
    /// The deterministic actor (the Gaussian policy's mean).
    fn policy(&self) -> Box<dyn Network> {
        match self {
            SingleAgent::Npg(l) => l.policy().box_clone(),
            SingleAgent::Ppo(l) => l.policy().box_clone(),
        }
    }
}

/// Trains the grasp phase of a single-agent method (SAPG/SAPPO and their tactile variants):
/// NPG iterations or PPO rollouts over [`TeamEnv`] copies until the budget, with the same
/// periodic held-aside evaluation, policy selection, metrics and checkpoints as MADDPG's
/// [`train_grasp`]. Resume continues from the last checkpoint (NPG bit for bit, as its
/// trajectories are seeded per iteration; PPO restarts its env copies' episodes).
#[allow(clippy::too_many_arguments)]
fn train_grasp_single(
    run: &RunDir,
    cfg: &TrainConfig,
    setup: &Setup,
    approach: Box<dyn Network>,
    kind: SingleLearner,
    resume: bool,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(Progress),
) -> Result<TrainReport> {
    let g = &cfg.grasp_training;
    let t0 = std::time::Instant::now();
    let mut envs = Vec::new();
    for _ in 0..g.envs {
        envs.push(TeamGrasp {
            team: TeamEnv::new(grasp_env(cfg, setup, Box::new(NetActor(approach.clone())))?),
            ret: 0.0,
            ended: Vec::new(),
        });
    }
    let spec = envs[0].spec().clone();
    let mut agent = SingleAgent::new(cfg, kind, &spec)?;
    let resuming = resume && run.grasp_learner().exists();
    let (demos, demo_steps, demo_episodes) =
        single_agent_demos(cfg, setup, approach.as_ref(), &spec)?;
    if demos.is_none() && g.demo_episodes > 0 {
        progress(Progress::Note(format!(
            "DAPG: none of {} prior episodes succeeded ({demo_steps} env steps of the budget): \
             no demonstrations",
            g.demo_episodes
        )));
    }
    if let Some(d) = demos {
        let n = d.len();
        let loss = agent.learn_from(d, !resuming)?;
        progress(Progress::Note(format!(
            "DAPG: {demo_episodes} of {} prior episodes succeeded, {n} demonstrated steps \
             ({demo_steps} env steps of the budget); behaviour-cloning loss {loss:.4}",
            g.demo_episodes
        )));
    }
    let mut wall0 = 0.0;
    if resuming {
        agent.learner_mut().load(&run.grasp_learner())?;
        wall0 = csv_truncate(&run.metrics(), agent.learner().env_steps())?;
        progress(Progress::Note(format!(
            "resumed the grasp phase at {} env steps",
            agent.learner().env_steps()
        )));
    } else if resume {
        csv_truncate(&run.metrics(), 0)?;
    }
    let mut venv: Option<VecEnv<TeamGrasp>> = None;
    if let SingleAgent::Ppo(_) = agent {
        venv = Some(VecEnv::new(std::mem::take(&mut envs), false)?);
    }
    let header = metrics_header();
    let mut window = Window::default();
    let (mut rollout_s, mut update_s) = (0.0, 0.0);
    // The demonstrations' env steps count against the budget.
    let steps_now = |a: &SingleAgent| a.learner().env_steps() + demo_steps;
    let mut next_log = (steps_now(&agent) / g.log_every + 1) * g.log_every;
    let mut next_ckpt = (steps_now(&agent) / g.checkpoint_every + 1) * g.checkpoint_every;
    let mut next_eval = steps_now(&agent)
        .checked_div(g.eval_every)
        .map_or(u64::MAX, |k| (k + 1) * g.eval_every);
    let mut last_eval: Option<f64> = None;
    let mut best_eval = selection_on_resume(run, resume)?;
    let mut interrupted = false;
    let mut eval_sim = setup.sim()?;
    let mut episodes = 0u64;
    while steps_now(&agent) < g.env_steps {
        if best_eval >= g.stop_at {
            progress(Progress::Note(stopped_note(
                best_eval,
                g.stop_at,
                steps_now(&agent),
            )));
            break;
        }
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let t = std::time::Instant::now();
        let stats = match (&mut agent, venv.as_mut()) {
            (SingleAgent::Npg(l), _) => {
                l.collect(&mut envs)?;
                rollout_s += t.elapsed().as_secs_f64();
                let t = std::time::Instant::now();
                let st = l.update()?;
                update_s += t.elapsed().as_secs_f64();
                st
            }
            (SingleAgent::Ppo(l), Some(v)) => {
                l.collect(v)?;
                rollout_s += t.elapsed().as_secs_f64();
                let t = std::time::Instant::now();
                let st = l.update()?;
                update_s += t.elapsed().as_secs_f64();
                st
            }
            (SingleAgent::Ppo(_), None) => unreachable!("PPO's env copies are in its VecEnv"),
        };
        let ended: Vec<_> = match venv.as_mut() {
            Some(v) => v
                .envs_mut()
                .flat_map(|e| std::mem::take(&mut e.ended))
                .collect(),
            None => envs
                .iter_mut()
                .flat_map(|e| std::mem::take(&mut e.ended))
                .collect(),
        };
        for (outcome, ret, ok) in ended {
            episodes += 1;
            window.add_team(outcome, ret, ok);
        }
        window.stats(&stats);
        let steps = steps_now(&agent);
        progress(Progress::Grasp {
            env_steps: steps,
            budget: g.env_steps,
            recent_return: window.team_return(),
            recent_success: window.success(),
        });
        if steps >= next_eval {
            while next_eval <= steps {
                next_eval += g.eval_every;
            }
            let actors = Actors {
                approach: approach.clone(),
                grasp: vec![agent.policy()],
            };
            let x = held_aside_success(cfg, setup, &actors, &mut eval_sim)?;
            last_eval = Some(x);
            if x >= best_eval {
                best_eval = x;
                select(run, cfg, &actors, steps, x)?;
            }
        }
        if steps >= next_log {
            while next_log <= steps {
                next_log += g.log_every;
            }
            let row = window.row(
                steps,
                wall0 + t0.elapsed().as_secs_f64(),
                episodes,
                last_eval,
            );
            csv_append(&run.metrics(), &header, &row)?;
            window = Window::default();
            plot_curve(run, cfg)?;
        }
        if steps >= next_ckpt {
            while next_ckpt <= steps {
                next_ckpt += g.checkpoint_every;
            }
            let actors = Actors {
                approach: approach.clone(),
                grasp: vec![agent.policy()],
            };
            checkpoint(run, cfg, agent.learner(), &actors, best_eval < 0.0)?;
        }
    }
    let actors = Actors {
        approach,
        grasp: vec![agent.policy()],
    };
    checkpoint(run, cfg, agent.learner(), &actors, best_eval < 0.0)?;
    plot_curve(run, cfg)?;
    Ok(TrainReport {
        run: run.0.clone(),
        env_steps: steps_now(&agent),
        approach_env_steps: 0,
        wall_s: wall0 + t0.elapsed().as_secs_f64(),
        approach_success: 0.0,
        final_eval_success: last_eval,
        interrupted,
        rollout_s,
        update_s,
        update_gflop: None,
    })
}

/// DAPG's demonstrations for a single-agent method: `grasp_training.demo_episodes` episodes
/// of the exploration prior (noise as in VT-MAGIC's prior episodes at the start), the global
/// state and the 30 concatenated actions of every step of the successful ones. Returns them
/// (none when no episode is asked for or none succeeded), the env steps played and the
/// successful episodes. Deterministic in the run's seed (resume plays them again).
fn single_agent_demos(
    cfg: &TrainConfig,
    setup: &Setup,
    approach: &dyn Network,
    spec: &vt_marl::EnvSpec,
) -> Result<(Option<vt_marl::Demonstrations>, u64, usize)> {
    let g = &cfg.grasp_training;
    if g.demo_episodes == 0 {
        return Ok((None, 0, 0));
    }
    let mut env = grasp_env(cfg, setup, Box::new(NetActor(approach.box_clone())))?;
    let explore = &g.exploration;
    let std = explore.std(0, g.env_steps) * explore.prior.noise_scale;
    let mut demos = vt_marl::Demonstrations::new(spec.obs_dim, spec.action_space.dim());
    let mut log = EpisodeLog::default();
    let (mut steps, mut ok) = (0u64, 0usize);
    let agents = vt_marl::ParallelEnv::spec(&env).agents.len();
    let mut action = Vec::with_capacity(spec.action_space.dim());
    for k in 0..g.demo_episodes as u64 {
        // Episode indices from 2⁴⁰ on: never a training episode's.
        let seed = train_seed(cfg.seed, (1 << 40) + k);
        let prior = explore.prior.sample(seed);
        crate::learn::play_episode(&mut env, &mut [], seed, std, explore, Some(prior), &mut log)?;
        steps += log.len as u64;
        if log.outcome != Some(GraspOutcome::Success) {
            continue;
        }
        ok += 1;
        for t in 0..log.len {
            action.clear();
            for i in 0..agents {
                action.extend_from_slice(log.action(i, t).unwrap_or_default());
            }
            demos.push(log.state(t).unwrap_or_default(), &action)?;
        }
    }
    Ok(((!demos.is_empty()).then_some(demos), steps, ok))
}

/// What the progress says when `grasp_training.stop_at` ends the grasp phase.
fn stopped_note(best: f64, stop_at: f64, steps: u64) -> String {
    format!(
        "held-aside success {best:.2} reached stop_at {stop_at:.2} at {steps} env steps: \
         the grasp phase is done"
    )
}

/// The best held-aside success so far (from `selected.json` on resume; −1 before any), and a
/// fresh run's stale `selected.json` removed.
fn selection_on_resume(run: &RunDir, resume: bool) -> Result<f64> {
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

/// The harness's success (no shake) of `actors` on the held-aside placements 2000.. .
fn held_aside_success(
    cfg: &TrainConfig,
    setup: &Setup,
    actors: &Actors,
    sim: &mut RapierSim,
) -> Result<f64> {
    let g = &cfg.grasp_training;
    let mut pol = actors.policy(cfg, setup)?;
    let mut ok = 0;
    for s in 0..g.eval_trials as u64 {
        let (r, _) = run_trial(
            sim,
            &setup.scene.hand,
            &mut pol,
            &setup.eval,
            2000 + s,
            None,
        )?;
        ok += r.success as usize;
    }
    Ok(ok as f64 / g.eval_trials.max(1) as f64)
}

/// Makes `actors` the run's policy, selected at `env_steps` with held-aside success `x`.
fn select(run: &RunDir, cfg: &TrainConfig, actors: &Actors, env_steps: u64, x: f64) -> Result<()> {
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
fn checkpoint(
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
fn plot_curve(run: &RunDir, cfg: &TrainConfig) -> Result<()> {
    if !run.metrics().exists() {
        return Ok(());
    }
    crate::plot::learning_curve(
        &run.metrics(),
        &run.curve(),
        &format!("{} on {}", cfg.method.name(), cfg.object),
    )
}

fn metrics_header() -> String {
    let mut h = String::from("env_steps,wall_s,episodes");
    for p in crate::Part::ALL {
        h += &format!(",return_{}", p.name());
    }
    h += ",success,knocked_away,time_limit,faults,approach_ok,eval_success,critic_loss,actor_loss,team_return,prior_episodes,prior_success";
    h
}

/// Training episodes since the last metrics row.
#[derive(Default)]
struct Window {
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
    fn add(&mut self, l: &EpisodeLog) {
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
    fn add_team(&mut self, outcome: GraspOutcome, ret: f64, approach_ok: bool) {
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
    fn stats(&mut self, st: &vt_marl::UpdateStats) {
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
    fn team_return(&self) -> f64 {
        self.team / 7.0 / self.episodes.max(1) as f64
    }
    fn success(&self) -> f64 {
        self.success as f64 / self.episodes.max(1) as f64
    }
    fn row(&self, steps: u64, wall: f64, episodes: u64, eval: Option<f64>) -> String {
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

/// Loads a run's config and actors and builds its harness policy.
pub fn load_run(dir: &Path) -> Result<(TrainConfig, Setup, Actors)> {
    let run = RunDir(dir.to_path_buf());
    let cfg = TrainConfig::load(&run.config())?;
    let setup = Setup::new(&cfg)?;
    if !run.policy().exists() {
        return Err(TaskError::Config {
            path: run.policy(),
            element: "policy".into(),
            message: "missing: the run has not reached its first checkpoint".into(),
        });
    }
    let actors = Actors::load(&run.policy(), &cfg, &setup)?;
    Ok((cfg, setup, actors))
}

/// What `vt-magic bench-train` measures: grasp-phase training throughput including the
/// network updates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchTrainReport {
    /// The method.
    pub method: &'static str,
    /// The object.
    pub object: String,
    /// Grasp-phase env steps per wall second, updates included.
    pub env_steps_per_s: f64,
    /// Learner updates (gradient rounds: a MADDPG round over every agent, an NPG iteration, a
    /// PPO epoch set) per wall second.
    pub updates_per_s: f64,
    /// Env steps measured.
    pub env_steps: u64,
    /// Wall time measured (s).
    pub wall_s: f64,
    /// Of which in rollouts (physics, observations, acting) and in updates (s).
    pub rollout_s: f64,
    /// See `rollout_s`.
    pub update_s: f64,
    /// Floating-point work of the updates per grasp-phase env step (FLOPs, counted from the
    /// networks' architectures; `None` for the single-agent methods), averaged over the measured
    /// steps (the first batch's steps have no update): the arithmetic floor of a training step
    /// at the method's update schedule.
    pub update_flops_per_env_step: Option<f64>,
    /// The updates' arithmetic rate, `update_gflop / update_s` (GFLOP/s): against
    /// [`BenchTrainReport::machine_gemm_gflop_per_s`], measured in the same run, how far the
    /// updates are from their floor.
    pub update_gflop_per_s: Option<f64>,
    /// The machine's arithmetic rate on the same threads, measured before the training
    /// (GFLOP/s, [`vt_nets::machine_gemm_gflop_per_s`]: large f32 products on every thread).
    pub machine_gemm_gflop_per_s: f64,
    /// The most env steps per second the method's update schedule allows on this machine:
    /// `machine_gemm_gflop_per_s / update_flops_per_env_step`, i.e. with every update FLOP at the
    /// machine's rate and the rollouts free. A throughput goal above it needs less update
    /// arithmetic per env step (batch, schedule, network sizes), not faster code.
    pub update_bound_env_steps_per_s: Option<f64>,
}

/// Trains the grasp phase of `cfg`'s method for about `seconds` of wall time from an
/// untrained approach actor (its quality does not change the cost of a step) in a scratch
/// directory, learning from the first batch on, without evaluations or checkpoints, and reports
/// the throughput. The threads are rayon's global pool (the caller sets it).
pub fn bench_train(cfg: &TrainConfig, seconds: f64) -> Result<BenchTrainReport> {
    let mut cfg = cfg.resolved();
    let g = &mut cfg.grasp_training;
    g.env_steps = u64::MAX / 4;
    g.eval_every = 0;
    g.checkpoint_every = u64::MAX / 4;
    g.log_every = u64::MAX / 4;
    g.maddpg.learning_starts = g.maddpg.batch_size as u64;
    cfg.validate()?;
    let setup = Setup::new(&cfg)?;
    let dir = std::env::temp_dir().join(format!("vt-magic-bench-train-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|source| TaskError::Io {
        path: dir.clone(),
        source,
    })?;
    let run = RunDir(dir.clone());
    let approach = Actors::build(&cfg, &setup)?.approach;
    let machine_gflop_per_s = vt_nets::machine_gemm_gflop_per_s(0.5);
    let stop = AtomicBool::new(false);
    let t0 = std::time::Instant::now();
    let mut rounds = 0u64;
    let mut progress = |p: Progress| {
        if let Progress::Grasp { .. } = p {
            rounds += 1;
            if t0.elapsed().as_secs_f64() >= seconds {
                stop.store(true, Ordering::Relaxed);
            }
        }
    };
    let r = match cfg.method.family() {
        Family::Multi { .. } => {
            train_grasp(&run, &cfg, &setup, approach, false, &stop, &mut progress)?.0
        }
        Family::Single { learner, .. } => train_grasp_single(
            &run,
            &cfg,
            &setup,
            approach,
            learner,
            false,
            &stop,
            &mut progress,
        )?,
    };
    let wall = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let g = &cfg.grasp_training;
    let updates = match cfg.method.family() {
        Family::Multi { .. } => {
            r.env_steps.saturating_sub(g.maddpg.learning_starts) / g.maddpg.update_every.max(1)
                * g.maddpg.gradient_steps as u64
        }
        Family::Single { .. } => rounds,
    };
    let update_flops = r.update_gflop.map(|g| g * 1e9 / r.env_steps.max(1) as f64);
    Ok(BenchTrainReport {
        method: cfg.method.name(),
        object: cfg.object.clone(),
        env_steps_per_s: r.env_steps as f64 / wall,
        updates_per_s: updates as f64 / wall,
        env_steps: r.env_steps,
        wall_s: wall,
        rollout_s: r.rollout_s,
        update_s: r.update_s,
        update_flops_per_env_step: update_flops,
        update_gflop_per_s: r.update_gflop.map(|g| g / r.update_s.max(1e-9)),
        machine_gemm_gflop_per_s: machine_gflop_per_s,
        update_bound_env_steps_per_s: update_flops.map(|f| machine_gflop_per_s * 1e9 / f.max(1.0)),
    })
}

/// The run's approach actor alone on the placements of `eval` (DESIGN.md §4: success is
/// T_t > 30): what `eval --approach-only` reports, without the grasp trials.
pub fn eval_approach(dir: &Path, eval: &EvalConfig) -> Result<crate::ApproachReport> {
    let (cfg, setup, actors) = load_run(dir)?;
    let mut sim = setup.sim()?;
    approach_on(&cfg, &setup, &actors, &mut sim, eval)
}

fn approach_on(
    cfg: &TrainConfig,
    setup: &Setup,
    actors: &Actors,
    sim: &mut RapierSim,
    eval: &EvalConfig,
) -> Result<crate::ApproachReport> {
    let mut driver = ApproachDriver::new(
        &setup.scene.spec.robot,
        &setup.scene.hand,
        &setup.grasp,
        cfg.approach.clone(),
        Box::new(NetActor(actors.approach.clone())),
    )?;
    evaluate_approach(
        sim,
        &setup.scene.hand,
        &mut driver,
        eval.first_seed..eval.first_seed + eval.trials as u64,
    )
}

/// Evaluates a trained run with the harness (the scripted executor's success definition,
/// seeds and shake test): `eval.trials` trials from `eval.first_seed` (the object's centre of
/// mass and surface points are filled in here), then the shake test if `shake` is given.
pub fn eval_run(
    dir: &Path,
    eval: &EvalConfig,
    shake: Option<&crate::eval::ShakeConfig>,
    progress: &mut dyn FnMut(usize),
) -> Result<crate::EvalReport> {
    let (cfg, setup, actors) = load_run(dir)?;
    let mut policy = actors.policy(&cfg, &setup)?;
    let mut sim = setup.sim()?;
    let eval_cfg = eval_config_for(&setup.scene, eval);
    let shake = shake.map(|s| s.for_object(&setup.scene.object.name));
    let r = crate::eval::evaluate_object(
        &mut sim,
        &setup.scene.hand,
        &mut policy,
        &eval_cfg,
        shake.as_ref(),
        progress,
    )?;
    // The approach phase alone on the same placements (cheap: no grasp, no hold).
    let approach = approach_on(&cfg, &setup, &actors, &mut sim, eval)?;
    let r = crate::eval::ObjectReport {
        approach_success_rate: Some(approach.success_rate),
        ..r
    };
    let objects = vec![(setup.scene.object.name.clone(), r)];
    let (t1, t2) = crate::eval::markdown_tables(cfg.method.name(), &objects);
    Ok(crate::EvalReport {
        method: cfg.method.name().into(),
        average_success_rate: objects[0].1.success_rate,
        table1_markdown: t1,
        table2_markdown: if shake.is_some() { t2 } else { String::new() },
        objects,
    })
}
