//! The task library: what vt-tasks knows about the hand and its world.
//!
//! * [`hand`] — which joints form which agent, which links sense touch ([`HandLayout`]);
//! * [`grasp_scene`] — the hand on its arm, a table and one object ([`GraspScene`],
//!   [`SceneConfig`]);
//! * [`backend`] — the simulator backends, by name ([`BACKENDS`]);
//! * [`assets`] — finding the project's data files and objects;
//! * [`control`] — the control step, observations, the lift/hold/drop checks;
//! * [`observe`] — what the learned policies observe;
//! * [`action`] — from a policy's normalised action to joint commands ([`ActionMap`]);
//! * [`policy`] — the learned pipeline as a harness policy ([`LearnedPolicy`]);
//! * [`conformance`] — the dummy and the check of [`crate::eval::GraspPolicy`].

pub mod action;
pub mod assets;
pub mod backend;
pub mod conformance;
pub mod control;
pub mod grasp_scene;
pub mod hand;
pub mod observe;
pub mod policy;

pub use action::ActionMap;
pub use backend::BACKENDS;
pub use grasp_scene::{GraspScene, SceneConfig};
pub use hand::HandLayout;
pub use policy::LearnedPolicy;
