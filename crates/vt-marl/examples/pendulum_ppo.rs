//! PPO (CleanRL continuous defaults) on Pendulum-v1, 200k env steps: prints the learning curve (evaluation mean return over 10 episodes every
//! 20000 env steps) as CSV.
//!
//! Run: `cargo run --release -p vt-marl --example pendulum_ppo [SEED]`

fn main() -> anyhow::Result<()> {
    let seed = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    vt_marl::print_learning_curve(
        vt_marl::Algo::Ppo,
        vt_marl::Task::Pendulum,
        seed,
        None,
        20000,
    )?;
    Ok(())
}
