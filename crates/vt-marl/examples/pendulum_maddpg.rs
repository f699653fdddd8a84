//! MADDPG with one agent on Pendulum-v1, 20k env steps, printing the learning curve
//! (evaluation mean return over 10 episodes every 2000 env steps).
//!
//! Run: `cargo run --release -p vt-marl --example pendulum_maddpg [SEED]`

fn main() -> anyhow::Result<()> {
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    println!("env_steps,eval_return,train_return");
    let r = vt_marl::learn_check(
        vt_marl::Algo::Maddpg,
        vt_marl::Task::Pendulum,
        seed,
        None,
        2000,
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
