//! `vt-magic demo`: the learned pipeline on its defaults. Without `--train` it evaluates the
//! shipped VT-MAGIC policies (`assets/policies/<object>/`: the actors and the config they were
//! trained with) on the evaluation's 50 placements with the shake test and prints the paper's
//! tables; with `--train` it first trains them from scratch into `--out` (resuming a run
//! found there). It prints what it did and where the results are.

use anyhow::Context;
use indicatif::{MultiProgress, ProgressBar};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use vt_tasks::eval::{EvalConfig, ShakeConfig};
use vt_tasks::train::{eval_run, train, Progress, TrainConfig};

/// Arguments of `vt-magic demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Train from scratch (VT-MAGIC on its defaults) instead of evaluating the shipped policy.
    #[arg(long)]
    pub train: bool,
    /// Objects (names, comma-separated); the shipped policies' by default.
    #[arg(long)]
    pub object: Option<String>,
    /// Where runs, reports and pictures go.
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// Trials per object.
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
}

/// The objects that have a shipped policy.
fn shipped() -> Vec<String> {
    let dir = vt_tasks::asset_path("policies");
    let mut v: Vec<String> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().join("policy.safetensors").exists())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .collect();
    v.sort_by_key(|n| {
        vt_tasks::PAPER_OBJECTS
            .iter()
            .position(|p| p == n)
            .unwrap_or(usize::MAX)
    });
    v
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let objects: Vec<String> = match &args.object {
        Some(o) => super::object_names(o),
        None if args.train => vec!["ball".into()],
        None => shipped(),
    };
    anyhow::ensure!(
        !objects.is_empty(),
        "no shipped policy under {}; run `vt-magic demo --train`",
        vt_tasks::asset_path("policies").display()
    );
    std::fs::create_dir_all(&args.out)?;
    let eval = EvalConfig {
        trials: args.trials,
        ..Default::default()
    };
    let shake = ShakeConfig::default();
    // Training (with `--train`) one object after another: it uses every core itself.
    let mut dirs = Vec::new();
    for name in &objects {
        let dir = if args.train {
            let dir = args.out.join(name);
            let cfg = TrainConfig {
                object: name.clone(),
                ..TrainConfig::default()
            };
            let resume = dir.join("config.toml").exists();
            eprintln!(
                "training VT-MAGIC on `{name}` into {} ({})",
                dir.display(),
                if resume { "resuming" } else { "from scratch" }
            );
            let never = AtomicBool::new(false);
            let r = train(&dir, &cfg, resume, &never, &mut |p| {
                if let Progress::Grasp {
                    env_steps, budget, ..
                } = p
                {
                    if env_steps % 10_000 < 600 {
                        eprintln!("  {env_steps}/{budget} env steps");
                    }
                }
            })?;
            eprintln!(
                "  trained {} grasp-phase env steps in {:.0} s",
                r.env_steps, r.wall_s
            );
            dir
        } else {
            vt_tasks::asset_path(format!("policies/{name}"))
        };
        dirs.push((name.clone(), dir));
    }
    // Evaluating the objects side by side, one simulator each: the evaluation of one object is
    // sequential (one world), and the objects are independent, so the cores share them. The
    // results are the same as one after another (each trial is seeded by its index).
    eprintln!(
        "evaluating {} object(s): {} trials each and the shake test",
        dirs.len(),
        args.trials
    );
    let mp = MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::stderr());
    let style = super::bar_style("{prefix:>14} [{bar:30}] {pos}/{len} trials {elapsed}");
    let t0 = std::time::Instant::now();
    let done: Vec<anyhow::Result<vt_tasks::EvalReport>> = dirs
        .par_iter()
        .map(|(name, dir)| {
            let bar = mp.add(ProgressBar::new(args.trials as u64));
            bar.set_style(style.clone());
            bar.set_prefix(name.clone());
            let r = eval_run(dir, &eval, Some(&shake), &mut |k| {
                bar.set_position(k as u64)
            })
            .with_context(|| format!("evaluating {}", dir.display()))?;
            bar.finish();
            let path = args.out.join(format!("{name}.json"));
            vt_tasks::write_atomic(
                &path,
                serde_json::to_string_pretty(&super::report_json(&r, true, true))?.as_bytes(),
            )?;
            Ok(r)
        })
        .collect();
    let mut reports = Vec::new();
    for r in done {
        reports.extend(r?.objects);
    }
    eprintln!("evaluated in {:.0} s", t0.elapsed().as_secs_f64());
    let (t1, t2) = vt_tasks::eval::markdown_tables("VT-MAGIC", &reports);
    println!("{t1}\n{t2}");
    for (name, r) in &reports {
        println!(
            "{name}: {:.0}% of {} trials (reports: {})",
            r.success_rate * 100.0,
            r.trials,
            args.out.join(format!("{name}.json")).display()
        );
    }
    println!(
        "Next: `vt-magic render --run <run dir> --out grasp.png` draws a learned grasp; \
         `vt-magic train --object NAME --out runs/NAME` trains one."
    );
    Ok(())
}
