//! The package's integration tests as one test binary, each file a module: one link (thin
//! LTO) and one copy of the dependencies' generic code instead of one per file, which was
//! most of the test command's time. Run one file's tests with
//! `cargo test --release -p PACKAGE --test integration FILE::`.

mod grasp_file;
mod grasp_loop;
mod harness;
mod learned;
mod policy_conformance;
mod scripted;
mod stability;
mod synthesis;
