//! Helpers shared by the end-to-end tests (declared once in tests/main.rs; each test file
//! `use crate::common` and uses some of it).
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs the `vt-magic` binary in the package's directory and waits for it.
pub fn vt_magic(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vt-magic"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

/// A `--config` TOML that makes a training run take seconds: `tiny()` of
/// crates/vt-tasks/tests/learned.rs with this grasp-phase budget, checkpoint and logging
/// intervals (env steps); a grasp round (2 envs × ≤ 60 steps) is shorter than 200 steps.
pub fn tiny_config(env_steps: u64, checkpoint_every: u64, log_every: u64) -> String {
    format!(
        r#"
[approach]
max_steps = 40

[approach_training]
iterations = 2
select_every = 1
select_seeds = 2

[approach_training.npg]
num_traj = 4

[grasp]
max_steps = 60

[grasp_training]
env_steps = {env_steps}
checkpoint_every = {checkpoint_every}
log_every = {log_every}
eval_every = 0
critic_hidden = [32]
actor_hidden = [16]

[grasp_training.maddpg]
batch_size = 32
learning_starts = 100
update_every = 4
buffer_capacity = 1000

[grasp_training.fingers]
kind = "fusion"
d_model = 8
ffn_hidden = 8
"#
    )
}
