//! MADDPG against independent DDPG on the three-agent cooperative navigation task ("spread"),
//! same budget and hyper-parameters (openai/maddpg's), printing both learning curves (evaluation
//! team return over 10 episodes every 10 000 env steps).
//!
//! Run: `cargo run --release -p vt-marl --example spread_maddpg [SEED] [STEPS]`

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let steps: Option<u64> = args.next().map(|s| s.parse()).transpose()?;
    println!("algo,env_steps,eval_return,train_return");
    for algo in [vt_marl::Algo::Maddpg, vt_marl::Algo::Ddpg] {
        let r = vt_marl::learn_check(
            algo,
            vt_marl::Task::Spread,
            seed,
            steps,
            10_000,
            &mut |p, _| {
                println!(
                    "{},{},{:.2},{:.2}",
                    algo.name(),
                    p.env_steps,
                    p.eval_return,
                    p.train_return
                );
            },
        )?;
        println!(
            "# {}: final mean return {:.2} after {} env steps ({:.1} s)",
            r.algo, r.final_mean_return, r.env_steps, r.wall_s
        );
    }
    Ok(())
}
