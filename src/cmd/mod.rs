//! One module per subcommand; each has an `Args` (clap) and a `run(Args) -> anyhow::Result<()>`.

pub mod bench_nets;
pub mod bench_sim;
pub mod grasps;
pub mod learn_check;
pub mod model;
pub mod render;
pub mod scripted;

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
