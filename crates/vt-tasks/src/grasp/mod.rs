//! Reference grasps: the file format ([`ReferenceGrasp`]), synthesis against the object's
//! geometry, the quality metrics ([`quality`]), the scripted executor ([`scripted`]) and the
//! physics check that picks among synthesised candidates ([`select_by_physics`]).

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
