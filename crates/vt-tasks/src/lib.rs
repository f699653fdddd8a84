//! vt-tasks: the hand tasks. It composes the simulator, sensors, networks and learners into the
//! paper's approach and grasp phases, baselines, ablations and evaluation. It is the only crate
//! that knows there is a hand (see [`hand`]).
#![warn(missing_docs)]

mod action;
mod approach;
mod assets;
mod backend;
mod bench;
mod conformance;
mod control;
mod error;
pub mod eval;
pub mod grasp;
mod grasp_env;
pub mod hand;
mod io;
pub mod observe;
pub mod picture;
pub mod plot;
mod policy;
pub mod quality;
pub mod report;
mod runner;
mod scene;
pub mod scripted;
pub mod sweep;
pub mod train;

pub use action::{ActionMap, Commander, CLOSURE_AT_REFERENCE};
pub use approach::{
    approach_commander, approach_reward, evaluate_approach, Actor, ApproachConfig, ApproachDriver,
    ApproachEnv, ApproachReport, NetActor, PregraspCounter,
};
pub use assets::{
    asset_path, default_urdf, object_path, resolve_asset, resolve_object, write_generated_object,
    MeshObjectOptions, DEFAULT_DENSITY, DEFAULT_FRICTION, DEFAULT_URDF, MAX_OBJECT_SIZE,
    PAPER_OBJECTS,
};
pub use backend::{backend, build_sim, BackendEntry, BACKENDS, DEFAULT_BACKEND};
pub use bench::{bench_sim, grasp_ball, BenchSimReport, HeldBall, StabilityReport};
pub use conformance::{check_grasp_policy, DummyGraspPolicy};
pub use control::{Failure, HandEpisode, HoldLimits, HoldTracker, ObjectProbe, Observation};
pub use error::{Result, TaskError};
pub use grasp_env::{
    aim_commander, grasp_commander, reference_posture, GraspConfig, GraspEnv, GraspOutcome,
};
pub use hand::{Finger, HandLayout, Part};
pub use io::{write_atomic, RunLock};
pub use policy::{LearnedPolicy, Phase};
pub use runner::{
    eval_config_for, eval_scripted, grasp_path, object_com, object_points, select_by_physics,
    EvalReport, PhysicsCheck,
};
pub use scene::{GraspScene, SceneConfig};

/// The grasp phase's off-policy rounds, exploration and prior (moved to [`train::off_policy`]).
pub use train::off_policy as learn;
