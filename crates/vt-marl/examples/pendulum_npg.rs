//! NPG (mjrl, normalised step 0.05) on Pendulum-v1, 500k env steps: prints the learning curve (evaluation mean return over 10 episodes every
//! 25000 env steps) as CSV.
//!
//! Run: `cargo run --release -p vt-marl --example pendulum_npg [SEED]`

fn main() -> anyhow::Result<()> {
    let seed = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    vt_marl::print_learning_curve(
        vt_marl::Algo::Npg,
        vt_marl::Task::Pendulum,
        seed,
        None,
        25000,
    )?;
    Ok(())
}
