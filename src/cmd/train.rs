//! `vt-magic train`: trains both phases of a method on one object into a run directory
//! (config.toml, metrics.csv, curve.png, checkpoints, policy.safetensors), resumable with
//! `--resume`; Ctrl-C checkpoints and exits cleanly.

use anyhow::Context;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use vt_tasks::train::{train_with, Method, Progress, TrainConfig};

/// Arguments of `vt-magic train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The method, a name of the registry (`vt_tasks::train::METHODS`): vt-magic, vt-magic-nf,
    /// vt-magic-mlp, sapg, sappo, vt-sapg, vt-sappo, vt-matd3
    /// [default: the `--config` file's, else vt-magic].
    #[arg(long)]
    pub method: Option<String>,
    /// Object name (assets/objects/<name>.toml), or a path to an object TOML, a mesh or an
    /// object URDF (its generated object file is written into the run directory) [default: the
    /// `--config` file's, else ball].
    #[arg(long)]
    pub object: Option<String>,
    /// How a mesh or URDF object is made (give the same as to `grasps synth`).
    #[command(flatten)]
    pub mesh: super::MeshArgs,
    /// The run's seed (network initialisation, exploration, training placements) [default: the
    /// `--config` file's, else 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// The run directory.
    #[arg(long)]
    pub out: PathBuf,
    /// A TOML file of `TrainConfig` fields (unset fields keep their defaults; see the run
    /// directory's config.toml for every field).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Grasp-phase env-step budget (overrides the config's `grasp_training.env_steps`).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Continue the run in `--out` from its last checkpoint (with its own config.toml).
    #[arg(long)]
    pub resume: bool,
    /// A folder of finished approach phases shared between runs
    /// (`<object>/seed<S>-<hash of the settings>/` in it): the run copies its approach from
    /// there when one with the same settings is there, and puts its own there otherwise
    /// (`vt-magic sweep` passes `ROOT/approach`).
    #[arg(long)]
    pub approach_cache: Option<PathBuf>,
    /// Print one JSON object at the end.
    #[arg(long)]
    pub json: bool,
}

/// What `train --json` prints and a finished run keeps as `train.json` (docs/design.md §6): the
/// run's [`vt_tasks::train::TrainReport`] and what identifies the run.
#[derive(serde::Serialize)]
struct TrainJson<'a> {
    method: &'a str,
    object: &'a str,
    seed: u64,
    /// Wall time of this process (a resumed run's `wall_s` continues the run's clock).
    session_wall_s: f64,
    #[serde(flatten)]
    report: &'a vt_tasks::train::TrainReport,
}

/// The run's config: the run's own with `--resume`, else `--config`'s (or the defaults) with
/// what the command line gives on top.
fn config_of(args: &Args) -> anyhow::Result<TrainConfig> {
    Ok(if args.resume {
        anyhow::ensure!(
            args.config.is_none(),
            "--resume continues with the run's own config.toml; drop --config"
        );
        let mut c = TrainConfig::load(&args.out.join("config.toml"))?;
        if let Some(s) = args.steps {
            // A longer budget for a resumed run is the one change allowed. The run is no
            // longer trained to its budget: its train.json (if any) would say it is.
            c.grasp_training.env_steps = s;
            vt_tasks::write_atomic(&args.out.join("config.toml"), c.to_toml().as_bytes())?;
            let stale = args.out.join(vt_tasks::results::sweep::TRAIN_JSON);
            if stale.exists() {
                std::fs::remove_file(&stale)
                    .with_context(|| format!("cannot remove {}", stale.display()))?;
            }
        }
        c
    } else {
        let mut c = match &args.config {
            Some(p) => TrainConfig::load(p)?,
            None => TrainConfig::default(),
        };
        // What the command line gives overrides the file; what it leaves out keeps the file's
        // value (a config written for the watch trains the watch).
        if let Some(m) = &args.method {
            c.method = Method::parse(m)?;
        }
        if let Some(o) = &args.object {
            c.object = o.clone();
        }
        let mesh = args.mesh.options();
        if mesh != vt_tasks::MeshObjectOptions::default() {
            c.object_options = mesh;
        }
        if let Some(s) = args.seed {
            c.seed = s;
        }
        if let Some(s) = args.steps {
            c.grasp_training.env_steps = s;
        }
        c
    })
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = config_of(&args)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                // A second Ctrl-C: give up at once (the last checkpoint stays).
                std::process::exit(130);
            }
            eprintln!("\nCtrl-C: checkpointing at the end of this round (again to quit now)");
        })?;
    }
    super::sweep::watch_parent(Some(stop.clone()));
    let bar = super::progress_bar(
        cfg.grasp_training.env_steps,
        "{prefix:>9} [{bar:30}] {pos}/{len} {msg} {elapsed} (eta {eta})",
    );
    bar.set_prefix("approach");
    let t0 = std::time::Instant::now();
    let mut first_grasp: Option<(std::time::Instant, u64)> = None;
    let cache = args.approach_cache.as_deref();
    let report = train_with(
        &args.out,
        &cfg,
        args.resume,
        cache,
        &stop,
        &mut |p| match p {
            Progress::Approach(it, of, s) => {
                bar.set_length(of as u64);
                bar.set_position(it as u64);
                if let Some(s) = s {
                    bar.set_message(format!("held-aside success {:.0}%", s * 100.0));
                }
            }
            Progress::Grasp {
                env_steps,
                budget,
                recent_return,
                recent_success,
            } => {
                let (t, s0) = *first_grasp.get_or_insert((std::time::Instant::now(), env_steps));
                bar.set_prefix("grasp");
                bar.set_length(budget);
                bar.set_position(env_steps);
                let rate = (env_steps - s0) as f64 / t.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!(
                    "{rate:.0} steps/s, return {recent_return:.1}, stable grasps {:.0}%",
                    recent_success * 100.0
                ));
            }
            // (println alone draws nothing when stderr is not a terminal, e.g. a sweep's log.)
            Progress::Note(n) => bar.suspend(|| eprintln!("{n}")),
        },
    )?;
    bar.finish();
    let out = TrainJson {
        method: cfg.method.name(),
        object: &cfg.object,
        seed: cfg.seed,
        session_wall_s: t0.elapsed().as_secs_f64(),
        report: &report,
    };
    // A run trained to its budget says so in its own directory (what `sweep` and `report`
    // read), whether or not a sweep started it.
    if !report.interrupted {
        vt_tasks::write_atomic(
            &report.run.join(vt_tasks::results::sweep::TRAIN_JSON),
            serde_json::to_string_pretty(&out)?.as_bytes(),
        )?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        eprintln!(
            "{} {} steps in {:.0} s -> {} (approach held-aside success {:.0}%){}",
            if report.interrupted {
                "interrupted at"
            } else {
                "trained"
            },
            report.env_steps,
            report.wall_s,
            report.run.display(),
            report.approach_success * 100.0,
            if report.interrupted {
                "; continue with --resume"
            } else {
                ""
            }
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn config(argv: &[&str]) -> TrainConfig {
        let cli =
            Cli::try_parse_from(std::iter::once("train").chain(argv.iter().copied())).unwrap();
        config_of(&cli.args).unwrap()
    }

    #[test]
    fn the_config_files_method_object_and_seed_stand_unless_the_command_line_gives_them() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("watch.toml");
        std::fs::write(
            &file,
            "method = \"vt-magic-nf\"\nobject = \"watch\"\nseed = 7\n[grasp]\nfinger_lift_share = 0.5\n",
        )
        .unwrap();
        let (f, out) = (file.to_str().unwrap(), dir.path().join("run"));
        let out = out.to_str().unwrap();
        let c = config(&["--out", out, "--config", f]);
        assert_eq!(
            (
                c.method,
                c.object.as_str(),
                c.seed,
                c.grasp.finger_lift_share
            ),
            (Method::parse("vt-magic-nf").unwrap(), "watch", 7, 0.5)
        );
        let c = config(&[
            "--out", out, "--config", f, "--object", "hammer", "--seed", "2",
        ]);
        assert_eq!(
            (c.method, c.object.as_str(), c.seed),
            (Method::parse("vt-magic-nf").unwrap(), "hammer", 2)
        );
        let c = config(&["--out", out, "--method", "sappo"]);
        assert_eq!(
            (c.method, c.object.as_str(), c.seed),
            (Method::parse("sappo").unwrap(), "ball", 0),
            "without a file: the defaults"
        );
    }
}
