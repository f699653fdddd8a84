//! `vt-magic report`: a sweep's results ([`crate::results::sweep`]) in the layout of the paper's Tables
//! 1–4 with the paper's numbers beside ours, a learning curve per object (every method, mean
//! over seeds), the paper's Fig. 4 (final learned grasps, one column per method), and an
//! index. Runs or methods that are missing give "—" cells, never an error: a report of a sweep
//! still under way is the normal case.
//!
//! Statistics over seeds: a cell is the mean over the seeds whose run has the figure, ± the
//! sample standard deviation (n − 1; shown from 2 seeds on), and in parentheses the seeds
//! counted. The paper reports one number per cell (its seeds are not stated).

mod figures;
mod paper;
mod stats;
mod tables;

pub use figures::*;
pub use paper::*;
pub use stats::*;
pub use tables::*;

use crate::eval::pretty;
use crate::io::{copy_atomic, write_atomic};
use crate::results::plot::{csv_columns, image_grid, line_chart, Panel, Series, Tile};
use crate::results::sweep::{RunRecord, SweepDir, SWEEP_JSON};
use crate::train::Method;
use crate::{Part, Result, PAPER_OBJECTS};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the index states besides the results: how the report was made.
#[derive(Debug, Clone, Default)]
pub struct ReportContext {
    /// The report's command line.
    pub command: String,
    /// The machine the report ran on (cores, `uname`).
    pub machine: String,
    /// Skip the Fig. 4 grid (it simulates one trial per tile).
    pub no_figure: bool,
    /// Skip the archive of the runs' small files ([`archive_runs`]).
    pub no_archive: bool,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, Default)]
pub struct ReportSummary {
    /// Run directories found.
    pub runs: usize,
    /// Of those, evaluated.
    pub evaluated: usize,
    /// Every file written (index first).
    pub files: Vec<PathBuf>,
    /// Runs or pictures left out, with the reason.
    pub problems: Vec<String>,
}

/// The files of a run (besides the sweep root's `sweep.json`) that [`archive_runs`] keeps: all
/// the tables, curves and index need, a few kB per run — not the checkpoints (replay buffers,
/// MBs) nor the policies.
pub const ARCHIVED_RUN_FILES: [&str; 4] = [
    "config.toml",
    "metrics.csv",
    crate::results::sweep::TRAIN_JSON,
    crate::results::sweep::EVAL_JSON,
];

/// The archive's directory inside a report's `out`: a sweep root of its own.
pub const ARCHIVE_DIR: &str = "runs";

/// Copies the [`ARCHIVED_RUN_FILES`] of every run of `res`, and the sweep's `sweep.json`, into
/// `archive` in the sweep layout (`archive/<method>/<object>/seed<S>/`), atomically; returns
/// the files written. Why: a sweep's directory holds gigabytes of checkpoints and lives on one
/// machine; the archive is small enough to commit beside the report, `report --sweep
/// ARCHIVE --no-figure` rebuilds the tables, curves and index from it alone, and copied as a
/// sweep root it lets `sweep` count those runs as finished and add others (a machine that went
/// away with its sweep directory took 59 runs' results with it, 2026-12-21).
pub fn archive_runs(sweep: &SweepDir, res: &SweepResults, archive: &Path) -> Result<Vec<PathBuf>> {
    let into = SweepDir(archive.to_path_buf());
    let mut written = Vec::new();
    let mut copy = |from: &Path, to: PathBuf| -> Result<()> {
        if from != to && from.exists() {
            copy_atomic(from, &to)?;
            written.push(to);
        }
        Ok(())
    };
    copy(&sweep.0.join(SWEEP_JSON), archive.join(SWEEP_JSON))?;
    for r in &res.runs {
        for f in ARCHIVED_RUN_FILES {
            copy(&r.dir.join(f), into.run(&r.key).join(f))?;
        }
    }
    Ok(written)
}

/// Writes the report of `sweep` into `out`: `index.md`, `tables.md`, `table1..4.csv`,
/// `curves/<object>.png`, `fig4.png`, and the runs' small files under `runs/`
/// ([`archive_runs`]) — each file atomically.
pub fn write_report(sweep: &SweepDir, out: &Path, ctx: &ReportContext) -> Result<ReportSummary> {
    let res = SweepResults::read(sweep)?;
    let mut summary = ReportSummary {
        runs: res.runs.len(),
        evaluated: res.runs.iter().filter(|r| r.eval.is_some()).count(),
        problems: res.problems.clone(),
        ..Default::default()
    };
    let mut files = Vec::new();
    let mut tables_md = String::from("# Tables 1–4: the sweep beside the paper\n\n");
    let mut csv_links = Vec::new();
    for (stem, t) in tables(&res) {
        tables_md += &t.markdown;
        tables_md += "\n";
        let path = out.join(format!("{stem}.csv"));
        write_atomic(&path, t.csv.as_bytes())?;
        csv_links.push(format!("[{stem}.csv]({stem}.csv)"));
        files.push(path);
    }
    let failures = failure_table(&res, &res.methods());
    tables_md += &failures.markdown;
    let path = out.join("failures.csv");
    write_atomic(&path, failures.csv.as_bytes())?;
    csv_links.push("[failures.csv](failures.csv)".into());
    files.push(path);
    let path = out.join("tables.md");
    write_atomic(&path, tables_md.as_bytes())?;
    files.push(path);
    let mut curves = Vec::new();
    for o in res.objects() {
        let path = out.join("curves").join(format!("{o}.png"));
        if learning_curves(&res, &o, &path)? {
            curves.push(format!("[{}](curves/{o}.png)", pretty(&o)));
            files.push(path);
        }
    }
    let fig = out.join("fig4.png");
    // With `--no-figure` an existing Fig. 4 (of an earlier report into `out`, e.g. before a
    // rebuild from the archive, which holds no policies) stays linked, marked as not redrawn.
    let fig4_kept = ctx.no_figure && fig.exists();
    if !ctx.no_figure {
        summary.problems.extend(fig4(&res, &fig)?);
        files.push(fig);
    }
    if !ctx.no_archive {
        files.extend(archive_runs(sweep, &res, &out.join(ARCHIVE_DIR))?);
    }
    let index = index_markdown(
        sweep,
        &res,
        ctx,
        fig4_kept,
        &csv_links,
        &curves,
        &summary.problems,
    );
    let path = out.join("index.md");
    write_atomic(&path, index.as_bytes())?;
    files.insert(0, path);
    summary.files = files;
    Ok(summary)
}

/// Which methods' runs learnt from the exploration prior, and a warning when some did and
/// others did not: the multi-agent (off-policy) methods play its episodes among their own and
/// replay them; the single-agent (on-policy) baselines play them first as DAPG's
/// demonstrations (`grasp_training.demo_episodes`; runs before DAPG did not).
fn prior_row(res: &SweepResults) -> String {
    let mut with: Vec<String> = Vec::new();
    let mut without: Vec<String> = Vec::new();
    for m in res.methods() {
        let runs: Vec<_> = res.runs.iter().filter(|r| r.key.method == m).collect();
        let single = Method::parse(&m).is_ok_and(|m| m.single_agent());
        let used: Vec<u64> = runs
            .iter()
            .filter_map(|r| {
                if single {
                    r.demo_episodes
                } else {
                    r.prior_episodes
                }
            })
            .filter(|&n| n > 0)
            .collect();
        if used.is_empty() {
            without.push(m.to_string());
        } else {
            with.push(format!(
                "{m} ({} of {} runs, {} episodes{})",
                used.len(),
                runs.len(),
                used.iter().sum::<u64>(),
                if single { " played first, DAPG" } else { "" }
            ));
        }
    }
    match (with.is_empty(), without.is_empty()) {
        (true, _) => "no run used it".to_string(),
        (false, true) => format!("used by {}", with.join(", ")),
        (false, false) => format!(
            "used by {}; not by {} — **not a like-for-like comparison**: the prior's \
             close-then-lift episodes taught the first, not the second",
            with.join(", "),
            without.join(", ")
        ),
    }
}

/// The paper's success orderings here: VT-MAGIC against each other method over the objects
/// both have, with the seeds' means and with seed 0 alone (the like-for-like figure when the
/// methods ran different numbers of seeds). `None` without VT-MAGIC or another method.
fn orderings_row(res: &SweepResults) -> Option<String> {
    let word = |a: f64, b: f64| {
        if (a - b).abs() < 5e-4 {
            "equal to"
        } else if a > b {
            "**above**"
        } else {
            "**below**"
        }
    };
    let objects = |n: usize| format!("{n} object{}", if n == 1 { "" } else { "s" });
    let rows: Vec<String> = res
        .methods()
        .iter()
        .filter(|m| m.as_str() != Method::vt_magic().name())
        .filter_map(|m| {
            let (a, b, n) = res.paired_average(Method::vt_magic().name(), m, None)?;
            let mut cell = format!(
                "{} {} ({:.1} vs {:.1} %, {}",
                word(a, b),
                Method::label_of(m),
                a * 100.0,
                b * 100.0,
                objects(n)
            );
            if let Some((a0, b0, n0)) = res.paired_average(Method::vt_magic().name(), m, Some(0)) {
                let _ = write!(
                    cell,
                    "; seed 0: {} {:.1} vs {:.1} %, {}",
                    word(a0, b0).trim_matches('*'),
                    a0 * 100.0,
                    b0 * 100.0,
                    objects(n0)
                );
            }
            Some(cell + ")")
        })
        .collect();
    (!rows.is_empty()).then(|| format!("VT-MAGIC is {}", rows.join("; ")))
}

/// Per method, the trained runs' grasp-phase env steps and wall time: median (min–max) — the
/// budget a run actually took (`None` without a trained run).
fn per_run_row(res: &SweepResults) -> Option<String> {
    // (min, median, max) of a non-empty list.
    fn spread(mut v: Vec<f64>) -> (f64, f64, f64) {
        v.sort_by(f64::total_cmp);
        let mid = if v.len() % 2 == 1 {
            v[v.len() / 2]
        } else {
            (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
        };
        (v[0], mid, v[v.len() - 1])
    }
    let k = |x: f64| grouped(x.round() as u64);
    let rows: Vec<String> = res
        .methods()
        .iter()
        .filter_map(|m| {
            let t: Vec<_> = res
                .runs
                .iter()
                .filter(|r| &r.key.method == m)
                .filter_map(|r| r.train.as_ref())
                .collect();
            if t.is_empty() {
                return None;
            }
            let (s0, s, s1) = spread(t.iter().map(|t| t.env_steps as f64).collect());
            let (w0, w, w1) = spread(t.iter().map(|t| t.wall_s).collect());
            Some(format!(
                "{m} ({} run{}): {} ({}–{}) env steps, {w:.0} s ({w0:.0}–{w1:.0} s)",
                t.len(),
                if t.len() == 1 { "" } else { "s" },
                k(s),
                k(s0),
                k(s1)
            ))
        })
        .collect();
    (!rows.is_empty()).then(|| rows.join("; "))
}

/// How the evaluated runs whose selected actors scored a perfect held-aside evaluation did
/// against the others: a cell's result is mostly whether its run found such a peak within
/// the budget (`None` without an evaluated run with metrics).
fn selection_row(res: &SweepResults) -> Option<String> {
    let runs: Vec<(f64, f64)> = res
        .runs
        .iter()
        .filter_map(|r| Some((r.best_held_aside?, r.eval.as_ref()?.success_rate)))
        .collect();
    if runs.is_empty() {
        return None;
    }
    let n = runs.len();
    let (perfect, other): (Vec<_>, Vec<_>) = runs.into_iter().partition(|&(h, _)| h >= 1.0);
    let mean =
        |v: &[(f64, f64)], f: fn(&(f64, f64)) -> f64| v.iter().map(f).sum::<f64>() / v.len() as f64;
    let mut row = format!(
        "{} of {} evaluated runs reached a perfect held-aside evaluation",
        perfect.len(),
        n
    );
    if !perfect.is_empty() {
        let lowest = perfect.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        let _ = write!(
            row,
            ": evaluation mean {:.1} % (lowest {:.1} %)",
            100.0 * mean(&perfect, |r| r.1),
            100.0 * lowest
        );
    }
    if !other.is_empty() {
        let _ = write!(
            row,
            "; the other {}: best held-aside mean {:.2}, evaluation mean {:.1} %",
            other.len(),
            mean(&other, |r| r.0),
            100.0 * mean(&other, |r| r.1)
        );
    }
    Some(row)
}

/// A number with thin thousands separators (100 000).
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

fn index_markdown(
    sweep: &SweepDir,
    res: &SweepResults,
    ctx: &ReportContext,
    fig4_kept: bool,
    csv_links: &[String],
    curves: &[String],
    problems: &[String],
) -> String {
    let runs = &res.runs;
    let count = |f: &dyn Fn(&RunRecord) -> bool| runs.iter().filter(|r| f(r)).count();
    let evaluated = count(&|r| r.eval.is_some());
    let trained = count(&|r| r.eval.is_none() && r.train.is_some());
    let started = count(&|r| r.eval.is_none() && r.train.is_none() && r.budget.is_some());
    let mut seeds: Vec<u64> = runs.iter().map(|r| r.key.seed).collect();
    seeds.sort();
    seeds.dedup();
    let mut budgets: BTreeMap<u64, usize> = BTreeMap::new();
    for b in runs.iter().filter_map(|r| r.budget) {
        *budgets.entry(b).or_default() += 1;
    }
    let budget = if budgets.is_empty() {
        "— (no config.toml)".to_string()
    } else {
        budgets
            .iter()
            .map(|(b, n)| format!("{} env steps ({n} runs)", grouped(*b)))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let trains: Vec<_> = runs.iter().filter_map(|r| r.train.as_ref()).collect();
    // (fold, not sum: an empty f64 sum is −0.)
    let train_wall = trains.iter().fold(0.0, |a, t| a + t.wall_s);
    let approach = Stat::of(
        &trains
            .iter()
            .map(|t| t.approach_env_steps as f64)
            .collect::<Vec<_>>(),
    );
    let eval_wall = runs
        .iter()
        .filter_map(|r| r.eval.as_ref())
        .fold(0.0, |a, e| a + e.wall_s);
    let sweep_json: Option<serde_json::Value> = std::fs::read_to_string(sweep.0.join(SWEEP_JSON))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    // The sweep folder's name, not its path: the index is committed and read on other machines.
    let name = sweep.0.file_name().map_or_else(
        || sweep.0.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut md = format!("# Results of the sweep `{name}`\n\n");
    md += "| | |\n|---|---|\n";
    let _ = writeln!(
        md,
        "| runs found | {} (methods ({}): {}; seeds {}): {evaluated} evaluated, {trained} \
         trained but not evaluated, {started} started |",
        runs.len(),
        res.methods().len(),
        res.methods().join(", "),
        seeds
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "| budget per run (grasp phase, config.toml) | {budget} |"
    );
    let _ = writeln!(
        md,
        "| exploration prior (multi-agent: metrics.csv `prior_episodes`; single-agent: config.toml \
         `grasp_training.demo_episodes`) | {} |",
        prior_row(res)
    );
    if let Some(row) = selection_row(res) {
        let _ = writeln!(
            md,
            "| checkpoint selection (the selected actors' held-aside evaluation: the largest \
             metrics.csv `eval_success`; against the evaluation's trials) | {row} |"
        );
    }
    if let Some(a) = approach {
        let _ = writeln!(
            md,
            "| approach phase (train.json) | mean {} env steps ({} runs) |",
            grouped(a.mean.round() as u64),
            a.n
        );
    }
    if let Some(row) = orderings_row(res) {
        let _ = writeln!(
            md,
            "| the paper's orderings (success averaged over the objects both methods have; the \
             seeds' means, then seed 0 alone) | {row} |"
        );
    }
    if let Some(row) = per_run_row(res) {
        let _ = writeln!(
            md,
            "| training per run (train.json: grasp-phase env steps and wall time, median (min–max); \
             fewer steps than the budget: stopped at `stop_at`) | {row} |"
        );
    }
    let _ = writeln!(
        md,
        "| training wall time (train.json `wall_s`, summed) | {:.0} s = {:.1} h over {} runs |",
        train_wall,
        train_wall / 3600.0,
        trains.len()
    );
    let _ = writeln!(
        md,
        "| evaluation wall time (eval.json, summed) | {eval_wall:.0} s = {:.1} h |",
        eval_wall / 3600.0
    );
    if let Some(v) = &sweep_json {
        let _ = writeln!(
            md,
            "| sweep command (sweep.json, its last start) | `{}` |",
            v["command"].as_str().unwrap_or("?")
        );
        let _ = writeln!(
            md,
            "| sweep machine | {} |",
            v["machine"].as_str().unwrap_or("?")
        );
    }
    let _ = writeln!(md, "| report command | `{}` |", ctx.command);
    let _ = writeln!(md, "| report machine | {} |", ctx.machine);
    md += "\n## Files\n\n";
    md += "- [tables.md](tables.md): Tables 1–4 in the paper's layout, the paper's numbers beside \
           ours, and the failed trials by kind\n";
    let _ = writeln!(
        md,
        "- CSV, one row per cell: {} (Table 1, 2, 3, 4, failures)",
        csv_links.join(", ")
    );
    if curves.is_empty() {
        md += "- learning curves: — (no run has a metrics.csv)\n";
    } else {
        let _ = writeln!(
            md,
            "- learning curves (held-aside evaluation success and team return against \
             grasp-phase env steps, every method, mean over seeds): {}",
            curves.join(", ")
        );
    }
    if !ctx.no_figure || fig4_kept {
        md += "- [fig4.png](fig4.png): Fig. 4, the final learned grasps of the ball, the \
               rubber duck, the water bottle and the hammer per method";
        if fig4_kept {
            md += " — drawn by an earlier report into this directory, not redrawn by this one \
                   (`--no-figure`)";
        }
        md += "\n";
    }
    if !ctx.no_archive {
        let _ = writeln!(
            md,
            "- [{ARCHIVE_DIR}/]({ARCHIVE_DIR}/): every run's {} (the sweep layout, a few kB \
             per run): `vt-magic report --sweep OUT/{ARCHIVE_DIR} --out OUT --no-figure` \
             (OUT: this directory) rebuilds the tables, curves and this index from them; \
             copied as a sweep root, `vt-magic sweep` counts them as finished",
            ARCHIVED_RUN_FILES.join(", ")
        );
    }
    if !problems.is_empty() {
        md += "\n## Left out\n\n";
        for p in problems {
            let _ = writeln!(md, "- {}", p.replace('\n', " "));
        }
    }
    md
}
