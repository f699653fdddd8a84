//! `vt-magic report`: a sweep's results as the paper's Tables 1–4 (Markdown and CSV, the
//! paper's numbers beside ours), learning curves per object, the Fig. 4 grid of final grasps
//! and an index (`vt_tasks::results::report` does the work).

use std::path::PathBuf;
use vt_tasks::results::report::{write_report, ReportContext};
use vt_tasks::results::sweep::SweepDir;

/// Arguments of `vt-magic report`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The sweep's root directory (of `vt-magic sweep`, or the same layout made by hand).
    #[arg(long)]
    pub sweep: PathBuf,
    /// Where the report goes (index.md, tables.md, table1..4.csv, curves/, fig4.png, runs/).
    #[arg(long, default_value = "docs/results")]
    pub out: PathBuf,
    /// Skip the Fig. 4 grid (it simulates one trial per picture).
    #[arg(long)]
    pub no_figure: bool,
    /// Skip the archive of the runs' small files (config.toml, metrics.csv, train.json,
    /// eval.json) under `OUT/runs/`, a sweep layout from which the report can be rebuilt.
    #[arg(long)]
    pub no_archive: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// What `report --json` prints.
#[derive(serde::Serialize)]
struct ReportOutJson<'a, F: serde::Serialize, P: serde::Serialize> {
    sweep: &'a std::path::Path,
    out: &'a std::path::Path,
    runs: usize,
    evaluated: usize,
    /// The files written.
    files: &'a F,
    /// What was left out, and why.
    left_out: &'a P,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let ctx = ReportContext {
        command: super::command_line(),
        machine: super::machine(),
        no_figure: args.no_figure,
        no_archive: args.no_archive,
    };
    let s = write_report(&SweepDir(args.sweep.clone()), &args.out, &ctx)?;
    for p in &s.problems {
        tracing::warn!("left out: {p}");
    }
    if args.json {
        let out = ReportOutJson {
            sweep: &args.sweep,
            out: &args.out,
            runs: s.runs,
            evaluated: s.evaluated,
            files: &s.files,
            left_out: &s.problems,
        };
        println!("{}", serde_json::to_string(&out)?);
    } else {
        eprintln!(
            "report of {} runs ({} evaluated) -> {}",
            s.runs,
            s.evaluated,
            args.out.join("index.md").display()
        );
    }
    Ok(())
}
