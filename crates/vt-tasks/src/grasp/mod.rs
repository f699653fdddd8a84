//! Reference grasps: the file format, synthesis against the object's geometry, and the
//! geometry they need.

mod geometry;
mod reference;
mod synth;

pub use geometry::{hand_primitives, ObjectField};
pub use reference::{GraspContact, GraspQuality, ReferenceGrasp};
pub use synth::{synthesize, synthesize_candidates, SynthConfig};
