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
    /// The simulator backend, a name of vt-tasks' backend registry: rapier (the project's
    /// physics) or scripted (vt-sim's physics-free dummy, for tests).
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
/// shake results; the average; the paper's Markdown tables if asked (docs/design.md §6).
#[derive(serde::Serialize)]
pub struct ReportJson<'a> {
    method: &'a str,
    /// The simulator backend the trials ran on.
    backend: &'a str,
    objects: std::collections::BTreeMap<&'a str, ObjectJson<'a>>,
    average_success_rate: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    table1_markdown: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    table2_markdown: Option<&'a str>,
}

/// One object of a [`ReportJson`].
#[derive(serde::Serialize)]
struct ObjectJson<'a> {
    success_rate: f64,
    trials: usize,
    successes: usize,
    wall_s: f64,
    failures: Vec<FailureJson<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    approach_success_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    shake: Option<Vec<ShakeJson>>,
}

/// A failed trial of an [`ObjectJson`].
#[derive(serde::Serialize)]
struct FailureJson<'a> {
    seed: u64,
    why: vt_tasks::Failure,
    detail: &'a Option<String>,
    max_rise_m: f64,
    held_s: f64,
}

/// One shake of an [`ObjectJson`] (displacement in cm, `null` when the object fell).
#[derive(serde::Serialize)]
struct ShakeJson {
    axis: &'static str,
    seed: u64,
    fell: bool,
    max_displacement_cm: Option<f64>,
    half_periods_survived: usize,
}

/// [`ReportJson`] of `report`, with the shake results if `shake_on` and the Markdown tables if
/// `with_tables`.
pub fn report_json(
    report: &vt_tasks::EvalReport,
    shake_on: bool,
    with_tables: bool,
) -> ReportJson<'_> {
    let objects = report
        .objects
        .iter()
        .map(|(name, r)| {
            let o = ObjectJson {
                success_rate: r.success_rate,
                trials: r.trials,
                successes: r.successes,
                wall_s: r.wall_s,
                failures: r
                    .results
                    .iter()
                    .filter_map(|t| {
                        t.failure.map(|why| FailureJson {
                            seed: t.seed,
                            why,
                            detail: &t.detail,
                            max_rise_m: t.max_rise_m,
                            held_s: t.held_s,
                        })
                    })
                    .collect(),
                approach_success_rate: r.approach_success_rate,
                shake: shake_on.then(|| {
                    r.shake
                        .iter()
                        .map(|s| ShakeJson {
                            axis: ["x", "y", "z"][s.axis.min(2)],
                            seed: s.seed,
                            fell: s.fell,
                            max_displacement_cm: (!s.fell).then_some(s.max_displacement_m * 100.0),
                            half_periods_survived: s.half_periods_survived,
                        })
                        .collect()
                }),
            };
            (name.as_str(), o)
        })
        .collect();
    ReportJson {
        method: &report.method,
        backend: &report.backend,
        objects,
        average_success_rate: report.average_success_rate,
        table1_markdown: with_tables.then_some(report.table1_markdown.as_str()),
        table2_markdown: with_tables.then_some(report.table2_markdown.as_str()),
    }
}
