//! vt-tasks: the hand tasks. It composes the simulator, sensors, networks and learners into the
//! paper's approach and grasp phases, baselines, ablations and evaluation. It is the only crate
//! that knows there is a hand ([`task::hand`]). README.md beside this crate's Cargo.toml says
//! how to use it.
//!
//! The task library:
//! * [`task`] — the hand, the scene, the simulator backends, observations and actions, the
//!   learned policy, assets;
//! * [`envs`] — the approach and grasp phases as RL environments;
//! * [`grasp`] — reference grasps: the file, synthesis, quality metrics, the scripted executor,
//!   the physics check;
//! * [`eval`] — the paper's evaluation harness: success, hold, shake test, tables;
//! * [`bench`](mod@bench) — `bench-sim`: physics throughput and the grasp's stability.
//!
//! The application (what the `vt-magic` CLI runs):
//! * [`train`] — the method registry, configs, run directories, the one grasp-phase loop,
//!   the learners in it, `bench-train`;
//! * [`results`] — sweeps, the report, plots, pictures.
//!
//! [`error`]'s [`TaskError`] is the crate's one error type; [`io`] writes files atomically;
//! [`csv_file`] reads and writes its CSV files.
#![warn(missing_docs)]

pub mod bench;
pub mod csv_file;
pub mod envs;
pub mod error;
pub mod eval;
pub mod grasp;
pub mod io;
pub mod results;
pub mod task;
pub mod train;

// The flat API the CLI and most users need.
pub use bench::{bench_sim, grasp_ball, BenchSimReport, HeldBall, StabilityReport};
pub use envs::approach::{
    approach_commander, approach_reward, evaluate_approach, Actor, ApproachConfig, ApproachDriver,
    ApproachEnv, ApproachReport, NetActor, PregraspCounter,
};
pub use envs::grasp::{
    aim_commander, grasp_commander, reference_posture, GraspConfig, GraspEnv, GraspOutcome,
};
pub use error::{Result, TaskError};
pub use eval::{eval_config_for, eval_scripted, grasp_path, object_com, object_points, EvalReport};
pub use grasp::{select_by_physics, PhysicsCheck};
pub use io::{write_atomic, RunLock};
pub use task::action::{ActionMap, Commander, CLOSURE_AT_REFERENCE};
pub use task::assets::{
    asset_path, default_urdf, object_path, resolve_asset, resolve_object, write_generated_object,
    MeshObjectOptions, DEFAULT_DENSITY, DEFAULT_FRICTION, DEFAULT_URDF, MAX_OBJECT_SIZE,
    PAPER_OBJECTS,
};
pub use task::backend::{backend, build_sim, BackendEntry, BACKENDS, DEFAULT_BACKEND};
pub use task::conformance::{check_grasp_policy, DummyGraspPolicy};
pub use task::control::{Failure, HandEpisode, HoldLimits, HoldTracker, ObjectProbe, Observation};
pub use task::grasp_scene::{GraspScene, SceneConfig};
pub use task::hand::{Finger, HandLayout, Part};
pub use task::policy::{LearnedPolicy, Phase};
