//! The package's integration tests as one test binary, each file a module: one link (thin
//! LTO) and one copy of the dependencies' generic code instead of one per file, which was
//! most of the test command's time. Run one file's tests with
//! `cargo test --release -p PACKAGE --test integration FILE::`.
//! (`urdf_environment.rs` stays its own binary: it changes process-wide state.)

mod common;
mod mesh_queries;
mod physics;
mod query_errors;
mod rapier_patch;
mod render;
mod urdf;
mod urdf_interop;
