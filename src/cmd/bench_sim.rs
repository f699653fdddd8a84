//! Not yet implemented (placeholder so the CLI skeleton compiles).

/// Arguments (none yet).
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
