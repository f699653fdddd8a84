//! MADDPG against independent DDPG on the three-agent cooperative navigation task ("spread"),
//! same budget and hyper-parameters (openai/maddpg's): prints both learning curves (evaluation
//! team return over 10 episodes every 10 000 env steps) as CSV.
//!
//! Run: `cargo run --release -p vt-marl --example spread_maddpg [SEED] [STEPS]`

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let seed = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let steps = args.next().map(|s| s.parse()).transpose()?;
    for algo in [vt_marl::Algo::Maddpg, vt_marl::Algo::Ddpg] {
        vt_marl::print_learning_curve(algo, vt_marl::Task::Spread, seed, steps, 10_000)?;
    }
    Ok(())
}
