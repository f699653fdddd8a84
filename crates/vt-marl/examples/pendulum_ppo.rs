//! PPO (CleanRL continuous defaults) on Pendulum-v1, 200k env steps, printing the learning curve
//! (evaluation mean return over 10 episodes every 20000 env steps).
//!
//! Run: `cargo run --release -p vt-marl --example pendulum_ppo [SEED]`

fn main() -> anyhow::Result<()> {
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    println!("env_steps,eval_return,train_return");
    let r = vt_marl::learn_check(
        vt_marl::Algo::Ppo,
        vt_marl::Task::Pendulum,
        seed,
        None,
        20000,
        &mut |p, _| {
            println!("{},{:.2},{:.2}", p.env_steps, p.eval_return, p.train_return);
        },
    )?;
    println!(
        "# final mean return {:.2} after {} env steps ({:.1} s)",
        r.final_mean_return, r.env_steps, r.wall_s
    );
    Ok(())
}
