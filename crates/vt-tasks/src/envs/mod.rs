//! The paper's two phases as RL environments (vt-marl's [`vt_marl::Env`] and
//! [`vt_marl::ParallelEnv`]), on any backend.
//!
//! * [`approach`] — the approach phase, one agent ([`ApproachEnv`]), and its driver for the
//!   harness;
//! * [`grasp`] — the grasp phase, seven agents ([`GraspEnv`]).

pub mod approach;
pub mod grasp;

pub use approach::ApproachEnv;
pub use grasp::GraspEnv;
