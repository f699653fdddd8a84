//! `vt-magic eval`: the success rate and shake test of a trained run's policies, with the
//! harness, seeds and success definition of `eval-scripted`; the JSON shape of
//! `scripted --json` plus the paper's Markdown tables.

use std::path::PathBuf;
use vt_tasks::eval::{EvalConfig, ShakeConfig};

/// Arguments of `vt-magic eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The run directory (of `vt-magic train`).
    #[arg(long)]
    pub run: PathBuf,
    /// Trials (trial k is seeded `first_seed + k`).
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    pub first_seed: u64,
    /// Skip the shake test.
    #[arg(long)]
    pub no_shake: bool,
    /// Only the approach phase: its success (T_t > 30) on the trials' placements, no grasp.
    #[arg(long)]
    pub approach_only: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What `eval --approach-only --json` prints.
#[derive(serde::Serialize)]
struct ApproachJson<'a> {
    run: &'a std::path::Path,
    approach_success_rate: f64,
    trials: usize,
    /// Mean control steps to a success (`null` without one).
    mean_steps_to_success: Option<f64>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.trials > 0, "--trials must be at least 1");
    super::sweep::watch_parent(None);
    let eval = EvalConfig {
        trials: args.trials,
        first_seed: args.first_seed,
        ..Default::default()
    };
    if args.approach_only {
        let r = vt_tasks::train::eval_approach(&args.run, &eval)?;
        let out = ApproachJson {
            run: &args.run,
            approach_success_rate: r.success_rate,
            trials: r.trials,
            mean_steps_to_success: r
                .mean_steps_to_success
                .is_finite()
                .then_some(r.mean_steps_to_success),
        };
        if let Some(path) = &args.out {
            vt_tasks::write_atomic(path, serde_json::to_string_pretty(&out)?.as_bytes())?;
        }
        if args.json {
            println!("{}", serde_json::to_string(&out)?);
        } else {
            println!(
                "approach: {:.0}% of {} placements",
                r.success_rate * 100.0,
                r.trials
            );
        }
        return Ok(());
    }
    let shake = ShakeConfig::default();
    let bar = super::progress_bar(
        args.trials as u64,
        "eval [{bar:30}] {pos}/{len} trials {elapsed}",
    );
    let report = vt_tasks::train::eval_run(
        &args.run,
        &eval,
        (!args.no_shake).then_some(&shake),
        &mut |k| bar.set_position(k as u64),
    )?;
    bar.finish_and_clear();
    let out = super::report_json(&report, !args.no_shake, true);
    if let Some(path) = &args.out {
        vt_tasks::write_atomic(path, serde_json::to_string_pretty(&out)?.as_bytes())?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        for (name, r) in &report.objects {
            println!(
                "{name}: {:.0}% ({}/{}) in {:.0} s{}",
                r.success_rate * 100.0,
                r.successes,
                r.trials,
                r.wall_s,
                r.approach_success_rate
                    .map(|a| format!("; approach alone {:.0}%", a * 100.0))
                    .unwrap_or_default()
            );
        }
        println!("\n{}\n{}", report.table1_markdown, report.table2_markdown);
    }
    Ok(())
}
