//! The package's integration tests as one test binary, each file a module: one link (thin
//! LTO) and one copy of the dependencies' generic code instead of one per file, which was
//! most of the test command's time. Run one file's tests with
//! `cargo test --release -p PACKAGE --test integration FILE::`.

mod cli;
mod common;
mod kill_and_resume;
mod mutated_files;
mod registries;
mod sweep_and_report;
