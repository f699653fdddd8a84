//! `vt-magic train`: both phases of a method on one object into a run directory, resumable.
//!
//! Run directory (every file written atomically):
//! * `config.toml` — every setting used ([`TrainConfig`]);
//! * `approach.safetensors` — the NPG learner (latest selection point), `approach.csv` — its
//!   iterations (env steps, wall time, held-aside success), `approach_policy.safetensors` —
//!   the selected approach actor;
//! * `grasp.safetensors` — the grasp learner with its replay buffer and every generator, at
//!   the last checkpoint (a round boundary: see [`off_policy`]);
//! * `metrics.csv` — per log point: env steps, wall time, episodes, per-agent mean returns,
//!   outcome counts, the latest periodic held-aside evaluation's success (`eval_success`: it
//!   repeats on every row until the next evaluation, so the rows just after each multiple of
//!   `eval_every` are the evaluations), critic/actor losses, the team return and the prior's
//!   episodes; `curve.png`;
//! * `policy.safetensors` — the actors only (approach + the 7 grasp actors, or the single
//!   agent's one) of the best held-aside evaluation, what `eval`, `render` and `demo` load;
//!   `policy_last.safetensors` — the latest actors; `selected.json` — which evaluation selected;
//! * `train.json` — what `train --json` prints, once training reached its budget;
//!   `.train.lock` — held while a trainer runs ([`crate::RunLock`]).
//!
//! Seeds: training episodes of the grasp phase are seeded with [`train_seed`] (≥ 2³², never an
//! evaluation seed); the approach's NPG episodes come from vt-marl's `episode_seed` and the
//! envs refuse the evaluation seeds 0..49; the held-aside selection and periodic evaluation use
//! 1000.. and 2000.. .
//!
//! # Layout
//! * [`method`] — the method registry ([`METHODS`]): one entry per method;
//! * [`config`] — every setting of a run ([`TrainConfig`]) and its TOML;
//! * [`setup`] — what a run builds for one object (scene, reference grasp, worlds, envs);
//! * [`networks`] — actors and critics, the run's actors as a policy ([`Actors`]);
//! * [`run_dir`] — the run directory's files ([`RunDir`]);
//! * [`approach`] — the approach phase and the cache runs share ([`ApproachCache`]);
//! * [`grasp_loop`] — the one grasp-phase loop and the [`GraspLearner`] interface it drives;
//! * [`conformance`] — its dummy ([`NullGraspLearner`]) and check ([`check_grasp_learner`]);
//! * [`off_policy`] — the multi-agent learner ([`OffPolicyTeam`]: MADDPG, MATD3), the
//!   exploration and its prior;
//! * [`on_policy`] — the single-agent learners ([`OnPolicyAgent`]: NPG, PPO, with DAPG);
//! * [`metrics`] — `metrics.csv`'s rows;
//! * [`run`] — [`train`], [`eval_run`] and friends: what the CLI calls;
//! * [`bench`](mod@bench) — `bench-train`.

pub mod approach;
pub mod bench;
pub mod config;
pub mod conformance;
pub mod grasp_loop;
pub mod method;
pub mod metrics;
pub mod networks;
pub mod off_policy;
pub mod on_policy;
pub mod run;
pub mod run_dir;
pub mod setup;

pub use approach::ApproachCache;
pub use bench::{bench_train, BenchTrainReport};
pub use config::{ApproachTraining, FingerNet, GraspTraining, TrainConfig};
pub use conformance::{check_grasp_learner, NullGraspLearner};
pub use grasp_loop::{build_grasp_learner, train_grasp, GraspLearner, RoundTime};
pub use method::{FingerKind, LearnerKind, Method, MethodEntry, METHODS};
pub use networks::{actor_network, Actors};
pub use off_policy::OffPolicyTeam;
pub use on_policy::{OnPolicy, OnPolicyAgent, TeamGrasp};
pub use run::{eval_approach, eval_run, load_run, train, train_with, Progress, TrainReport};
pub use run_dir::{RunDir, Selected};
pub use setup::{train_seed, Setup, Sim, EVAL_SEEDS};
