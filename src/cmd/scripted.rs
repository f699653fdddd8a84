//! `vt-magic scripted` and `vt-magic eval-scripted`: the scripted grasp executor on the
//! reference grasps, with the paper's success rate and (optionally) shake test.

use indicatif::{MultiProgress, ProgressBar};
use std::path::PathBuf;
use vt_tasks::eval::{EvalConfig, ShakeConfig};
use vt_tasks::grasp::scripted::ScriptConfig;

/// Arguments shared by both commands.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Object name, a path to an object TOML, a mesh (.obj, .stl) or an object URDF, a
    /// comma-separated list of them, or `all` (the paper's 8). The grasp is
    /// `assets/grasps/<name>.toml` (a mesh's or URDF's name is its file stem); a generated
    /// object's file is written beside `--out`.
    #[arg(long, default_value = "all")]
    pub object: String,
    /// How a mesh or URDF object is made (give the same as to `grasps synth`).
    #[command(flatten)]
    pub mesh: super::MeshArgs,
    /// The simulator backend.
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// Trials per object (trial k is seeded k).
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
    /// Also run the shake test (x, y, z) on successful grasps (`eval-scripted` always does,
    /// unless `--no-shake`).
    #[arg(long)]
    pub shake: bool,
    /// `eval-scripted` only: skip the shake test.
    #[arg(long)]
    pub no_shake: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    pub first_seed: u64,
    /// The executor's script (a TOML file of `ScriptConfig` fields: timing, squeeze, grip
    /// force control); unset fields keep their defaults.
    #[arg(long)]
    pub script: Option<PathBuf>,
}

/// Reads a `ScriptConfig` TOML file (one-line error naming the file and the field).
pub fn load_script(path: Option<&std::path::Path>) -> anyhow::Result<ScriptConfig> {
    let Some(path) = path else {
        return Ok(ScriptConfig::default());
    };
    super::load_toml(path, "script")
}

/// Runs `scripted` (`with_tables = false`) or `eval-scripted` (`true`).
pub fn run(args: Args, with_tables: bool) -> anyhow::Result<()> {
    anyhow::ensure!(args.trials > 0, "--trials must be at least 1");
    let script = load_script(args.script.as_deref())?;
    let shake_on = if with_tables {
        !args.no_shake
    } else {
        args.shake
    };
    let objects = super::resolve_objects(&args.object, &args.mesh)?;
    if let Some(dir) = args.out.as_deref().and_then(|o| o.parent()) {
        super::write_generated_objects(&objects, dir)?;
    }
    let eval = EvalConfig {
        trials: args.trials,
        first_seed: args.first_seed,
        ..Default::default()
    };
    let shake = ShakeConfig::default();
    let mp = MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::stderr());
    let style = super::bar_style("{prefix:>14} [{bar:30}] {pos}/{len} trials {elapsed}");
    let bars: Vec<ProgressBar> = objects
        .iter()
        .map(|o| {
            let b = mp.add(ProgressBar::new(args.trials as u64));
            b.set_style(style.clone());
            b.set_prefix(o.name.clone());
            b
        })
        .collect();
    let report = vt_tasks::eval_scripted(
        &objects,
        &args.backend.scene_config()?,
        &eval,
        &script,
        shake_on.then_some(&shake),
        &|i, k| bars[i].set_position(k as u64),
    )?;
    for b in &bars {
        b.finish();
    }
    let out = super::report_json(&report, shake_on, with_tables);
    if let Some(path) = &args.out {
        vt_tasks::write_atomic(path, serde_json::to_string_pretty(&out)?.as_bytes())?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        for (name, r) in &report.objects {
            println!(
                "{name:>14}: {:.0}% ({}/{}) in {:.0} s",
                r.success_rate * 100.0,
                r.successes,
                r.trials,
                r.wall_s
            );
        }
        if with_tables {
            println!("\n{}\n{}", report.table1_markdown, report.table2_markdown);
        }
    }
    Ok(())
}
