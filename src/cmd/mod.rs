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

/// The objects an `--object` argument names: the paper's 8 for `all`, else a comma-separated
/// list of names or TOML paths.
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
