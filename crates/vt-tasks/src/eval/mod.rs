//! The paper's evaluation (Section "Evaluation Metrics"), generic over the grasping policy and
//! the simulator backend.
//!
//! * [`harness`] — trials, success, the hold and the shake test, the report's tables (its
//!   items are re-exported here: `vt_tasks::eval::run_trial`, …);
//! * [`objects`] — the scripted executor over objects, and each object's evaluation protocol.

pub mod harness;
pub mod objects;

pub use harness::*;
pub use objects::{
    eval_config_for, eval_scripted, grasp_path, object_com, object_points, EvalReport,
};
