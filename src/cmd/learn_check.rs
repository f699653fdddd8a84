//! `vt-magic learn-check`: trains one learner on a physics-free validation task (vt-marl) and
//! reports its final mean return over 10 evaluation episodes. Learning-curve points go to stderr.

use anyhow::Context;

/// Arguments of `learn-check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Algorithm: ddpg | td3 | ppo | npg | maddpg | matd3.
    #[arg(long)]
    pub algo: String,
    /// Task: pendulum (Gymnasium Pendulum-v1) | spread (3-agent cooperative navigation).
    /// On spread, ddpg/td3 are independent learners with local critics.
    #[arg(long, default_value = "pendulum")]
    pub env: String,
    /// Seed of the whole run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Env-step budget (default: the budget for the algorithm).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Print a learning-curve point to stderr every this many env steps (0 = none).
    #[arg(long, default_value_t = 0)]
    pub eval_every: u64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let algo = vt_marl::Algo::parse(&args.algo).with_context(|| {
        format!(
            "--algo `{}`: expected ddpg|td3|ppo|npg|maddpg|matd3",
            args.algo
        )
    })?;
    let task = vt_marl::Task::parse(&args.env)
        .with_context(|| format!("--env `{}`: expected pendulum|spread", args.env))?;
    let report = vt_marl::learn_check(
        algo,
        task,
        args.seed,
        args.steps,
        args.eval_every,
        &mut |p, st| {
            let extra = st
                .map(|s| {
                    s.values
                        .iter()
                        .map(|(k, v)| format!(" {k}={v:.4}"))
                        .collect::<String>()
                })
                .unwrap_or_default();
            eprintln!(
                "steps={} eval_return={:.2} train_return={:.2}{extra}",
                p.env_steps, p.eval_return, p.train_return
            );
        },
    )
    .with_context(|| format!("learn-check --algo {} --env {}", args.algo, args.env))?;
    eprintln!(
        "final: mean return {:.2} over 10 evaluation episodes, {:.2} over 100",
        report.final_mean_return, report.mean_return_100
    );
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{} on {}: final mean return {:.2} after {} env steps ({:.1} s)",
            report.algo, report.env, report.final_mean_return, report.env_steps, report.wall_s
        );
    }
    Ok(())
}
