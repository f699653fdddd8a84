//! Reference grasps: the file format, synthesis against the object's geometry, and the
//! geometry they need.

mod geometry;
pub mod quality;
mod reference;
pub mod scripted;
mod select;
mod synth;

pub use geometry::{hand_primitives, ObjectField};
pub use reference::{ReferenceContact, ReferenceGrasp, ReferenceQuality};
pub use select::{select_by_physics, PhysicsCheck};
pub use synth::{synthesize, synthesize_candidates, SynthConfig};
