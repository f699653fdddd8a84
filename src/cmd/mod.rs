//! One module per subcommand; each has an `Args` (clap) and a `run(Args) -> anyhow::Result<()>`.

pub mod bench_nets;
pub mod bench_sim;
pub mod grasps;
pub mod learn_check;
pub mod model;
pub mod render;
pub mod scripted;
