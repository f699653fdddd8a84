//! MADDPG with one agent on Pendulum-v1, 20k env steps: prints the learning curve (evaluation mean return over 10 episodes every
//! 2000 env steps) as CSV.
//!
//! Run: `cargo run --release -p vt-marl --example pendulum_maddpg [SEED]`

fn main() -> anyhow::Result<()> {
    let seed = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    vt_marl::print_learning_curve(
        vt_marl::Algo::Maddpg,
        vt_marl::Task::Pendulum,
        seed,
        None,
        2000,
    )?;
    Ok(())
}
