//! One module per subcommand; each has an `Args` (clap) and a `run(Args) -> anyhow::Result<()>`.

pub mod bench_nets;
pub mod bench_sim;
pub mod bench_train;
pub mod demo;
pub mod eval;
pub mod grasps;
pub mod learn_check;
pub mod model;
pub mod render;
pub mod report;
pub mod scripted;
pub mod sweep;
pub mod train;

/// A long command stopped by the user (Ctrl-C) after saving its work: `main` exits with status
/// 130 (128 + SIGINT, the shell's convention) instead of an error's 2, so a batch scheduler can
/// tell "stopped, continue it" from "failed".
#[derive(Debug)]
pub struct Stopped(pub String);

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Stopped {}

/// The progress-bar look every long command shares: `template` in indicatif's syntax, drawn
/// with `=> ` (falls back to indicatif's default bar if the template does not parse).
pub fn bar_style(template: &str) -> indicatif::ProgressStyle {
    indicatif::ProgressStyle::with_template(template)
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> ")
}

/// A progress bar of `len` steps on standard error in [`bar_style`]'s look.
pub fn progress_bar(len: u64, template: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(bar_style(template));
    bar
}

/// This process's command line, the binary named `vt-magic` (for the records of sweeps and
/// reports).
pub fn command_line() -> String {
    std::iter::once("vt-magic".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The machine in one line: its cores and `uname -srvm` (figures are only comparable on one
/// machine).
pub fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let uname = std::process::Command::new("uname")
        .arg("-srvm")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| std::env::consts::OS.to_string());
    format!("{cores} cores; {uname}")
}

/// Reads a TOML settings file into `T` (unset fields keep their defaults when `T` is
/// `#[serde(default)]`); errors are one line naming the file and the field at fault.
pub fn load_toml<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    what: &str,
) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("{}: cannot read the {what}: {e}", path.display()))?;
    toml::from_str(&text).map_err(|e| {
        let msg = e.to_string();
        let last = msg
            .lines()
            .last()
            .unwrap_or("not valid TOML")
            .trim()
            .to_string();
        anyhow::anyhow!("{}: {last}", path.display())
    })
}

/// The simulator backend of a command that builds its own scene (`bench-sim`, `scripted`,
/// `render --object`); `train`, `eval` and `sweep` take it from the run's config
/// (`[scene] backend`).
#[derive(clap::Args, Debug, Clone)]
pub struct BackendArgs {
    /// The simulator backend: rapier (the project's physics) or scripted (vt-sim's
    /// physics-free dummy, for tests) [`vt_tasks::BACKENDS`].
    #[arg(long, default_value = vt_tasks::DEFAULT_BACKEND)]
    pub backend: String,
}

impl BackendArgs {
    /// The default scene on this backend (an unknown name is a one-line error listing the
    /// known ones).
    pub fn scene_config(&self) -> anyhow::Result<vt_tasks::SceneConfig> {
        vt_tasks::backend(&self.backend)?;
        Ok(vt_tasks::SceneConfig {
            backend: self.backend.clone(),
            ..vt_tasks::SceneConfig::default()
        })
    }
}

/// How a mesh or URDF `--object` becomes an object (`vt_tasks::MeshObjectOptions`); an error
/// with a shipped name or an object TOML, which state their own.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct MeshArgs {
    /// Mesh/URDF objects: total mass in kg [default: the URDF's <inertial>, else the volume ×
    /// 500 kg/m³].
    #[arg(long)]
    pub mass: Option<f64>,
    /// Mesh/URDF objects: uniform scale of the file's coordinates [default: 1, metres; 0.001
    /// for a file in millimetres].
    #[arg(long)]
    pub scale: Option<f64>,
    /// Mesh/URDF objects: Coulomb friction [default: the URDF's <lateral_friction>, else 1.0].
    #[arg(long)]
    pub friction: Option<f64>,
    /// Mesh/URDF objects: convex pieces for physics, `hull` (one convex hull) or `vhacd`
    /// (convex decomposition, for concave meshes) [default: hull].
    #[arg(long, value_parser = ["hull", "vhacd"])]
    pub decomposition: Option<String>,
}

impl MeshArgs {
    /// The library's options.
    pub fn options(&self) -> vt_tasks::MeshObjectOptions {
        vt_tasks::MeshObjectOptions {
            mass: self.mass,
            scale: self.scale,
            friction: self.friction,
            decomposition: self.decomposition.as_deref().map(|d| match d {
                "vhacd" => vt_sim::Decomposition::Vhacd,
                _ => vt_sim::Decomposition::Hull,
            }),
        }
    }
}

/// Every object an `--object` argument names (see [`object_names`]), resolved by
/// `vt_tasks::resolve_object`, all before any work starts so that a bad one fails fast.
pub fn resolve_objects(arg: &str, mesh: &MeshArgs) -> anyhow::Result<Vec<vt_sim::ObjectSpec>> {
    let options = mesh.options();
    object_names(arg)
        .iter()
        .map(|name| Ok(vt_tasks::resolve_object(name, &options)?))
        .collect()
}

/// Writes the object files of generated (mesh or URDF) objects into `dir` and says where.
pub fn write_generated_objects(
    objects: &[vt_sim::ObjectSpec],
    dir: &std::path::Path,
) -> anyhow::Result<()> {
    for o in objects {
        if let Some(path) = vt_tasks::write_generated_object(o, dir)? {
            tracing::info!("object `{}`: wrote {}", o.name, path.display());
        }
    }
    Ok(())
}

/// The objects an `--object` argument names: the paper's 8 for `all`, else a comma-separated
/// list of names or paths (object TOMLs, meshes, URDFs).
pub fn object_names(arg: &str) -> Vec<String> {
    if arg == "all" {
        vt_tasks::PAPER_OBJECTS
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        arg.split(',').map(|s| s.trim().to_string()).collect()
    }
}

/// The JSON report of an evaluation (`scripted --json`, `eval-scripted --json`, `eval --json`
/// share it): per object the success rate, trials, failures with their typed reasons, the
/// shake results; the average; the paper's Markdown tables if asked.
pub fn report_json(
    report: &vt_tasks::EvalReport,
    shake_on: bool,
    with_tables: bool,
) -> serde_json::Value {
    let mut objects = serde_json::Map::new();
    for (name, r) in &report.objects {
        let mut o = serde_json::json!({
            "success_rate": r.success_rate,
            "trials": r.trials,
            "successes": r.successes,
            "wall_s": r.wall_s,
            "failures": r.results.iter().filter_map(|t| t.failure.map(|f| serde_json::json!({
                "seed": t.seed,
                "why": f,
                "detail": t.detail,
                "max_rise_m": t.max_rise_m,
                "held_s": t.held_s,
            }))).collect::<Vec<_>>(),
        });
        if let Some(a) = r.approach_success_rate {
            o["approach_success_rate"] = a.into();
        }
        if shake_on {
            o["shake"] = serde_json::json!(r.shake.iter().map(|s| serde_json::json!({
                "axis": (["x", "y", "z"])[s.axis],
                "seed": s.seed,
                "fell": s.fell,
                "max_displacement_cm": if s.fell { None } else { Some(s.max_displacement_m * 100.0) },
                "half_periods_survived": s.half_periods_survived,
            })).collect::<Vec<_>>());
        }
        objects.insert(name.clone(), o);
    }
    let mut out = serde_json::json!({
        "method": report.method,
        "backend": report.backend,
        "objects": objects,
        "average_success_rate": report.average_success_rate,
    });
    if with_tables {
        out["table1_markdown"] = report.table1_markdown.clone().into();
        out["table2_markdown"] = report.table2_markdown.clone().into();
    }
    out
}
