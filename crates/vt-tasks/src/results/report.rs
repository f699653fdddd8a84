//! `vt-magic report`: a sweep's results ([`crate::results::sweep`]) in the layout of the paper's Tables
//! 1–4 with the paper's numbers beside ours, a learning curve per object (every method, mean
//! over seeds), the paper's Fig. 4 (final learned grasps, one column per method), and an
//! index. Runs or methods that are missing give "—" cells, never an error: a report of a sweep
//! still under way is the normal case.
//!
//! Statistics over seeds: a cell is the mean over the seeds whose run has the figure, ± the
//! sample standard deviation (n − 1; shown from 2 seeds on), and in parentheses the seeds
//! counted. The paper reports one number per cell (its seeds are not stated).

use crate::eval::pretty;
use crate::io::{copy_atomic, write_atomic};
use crate::results::plot::{csv_columns, image_grid, line_chart, Panel, Series, Tile};
use crate::results::sweep::{RunRecord, SweepDir, SWEEP_JSON};
use crate::train::Method;
use crate::{Part, Result, PAPER_OBJECTS};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The paper's Table 1: success averaged over the 8 objects, per method.
pub const PAPER_TABLE1: [(&str, f64); 5] = [
    ("vt-magic", 0.86),
    ("vt-sapg", 0.75),
    ("vt-sappo", 0.74),
    ("sapg", 0.70),
    ("sappo", 0.72),
];

/// The paper's Table 4 (ablations): success averaged over the 8 objects.
pub const PAPER_TABLE4: [(&str, f64); 3] = [
    ("vt-magic", 0.86),
    ("vt-magic-nf", 0.82),
    ("vt-magic-mlp", 0.77),
];

/// The methods of the paper's Table 2, in its row order.
pub const TABLE2_METHODS: [&str; 5] = ["sapg", "sappo", "vt-sapg", "vt-sappo", "vt-magic"];

/// The methods of the paper's Table 3, in its row order.
pub const TABLE3_METHODS: [&str; 3] = ["vt-magic-nf", "vt-magic-mlp", "vt-magic"];

/// The objects of the paper's Fig. 4, in its row order.
pub const FIG4_OBJECTS: [&str; 4] = ["ball", "rubber_duck", "water_bottle", "hammer"];

/// The paper's Tables 2 and 3 as printed: per method its x, y and z rows, the cells in the
/// order of [`PAPER_OBJECTS`] (the paper's column order): displacement in cm, `Fall`, and for
/// the water bottle the shakes survived.
const PAPER_SHAKE: [(&str, [&str; 3]); 7] = [
    (
        "sapg",
        [
            "0.548 Fall Fall 0.628 Fall Fall Fall 0",
            "Fall 1.933 Fall Fall Fall Fall Fall 0",
            "0.340 Fall Fall 0.858 Fall 0.608 Fall 0",
        ],
    ),
    (
        "sappo",
        [
            "Fall Fall Fall 1.205 6.707 Fall Fall 1",
            "1.591 6.657 Fall Fall 1.435 2.670 Fall 2",
            "0.415 1.495 Fall 1.118 1.390 7.723 Fall 2",
        ],
    ),
    (
        "vt-sapg",
        [
            "0.495 Fall Fall 1.216 1.632 Fall Fall 0",
            "0.698 2.619 4.840 1.795 1.615 Fall Fall 0",
            "0.265 0.867 Fall 1.497 1.756 Fall Fall 0",
        ],
    ),
    (
        "vt-sappo",
        [
            "Fall Fall Fall 1.974 4.201 10.907 Fall 0",
            "Fall 4.742 2.684 2.395 1.882 2.516 Fall 0",
            "Fall Fall Fall Fall 1.824 0.751 1.433 0",
        ],
    ),
    (
        "vt-magic",
        [
            "0.458 1.862 3.006 0.639 1.557 2.666 1.349 1",
            "0.826 2.228 2.986 1.551 1.468 2.618 1.598 3",
            "0.175 0.584 Fall 0.479 0.609 0.894 0.605 6",
        ],
    ),
    (
        "vt-magic-nf",
        [
            "2.380 3.018 Fall 1.549 1.568 3.629 0.903 1",
            "1.125 Fall 3.612 Fall 1.256 1.658 Fall 1",
            "1.311 0.852 0.550 0.601 0.618 Fall 0.621 1",
        ],
    ),
    (
        "vt-magic-mlp",
        [
            "1.194 Fall Fall 1.275 1.604 4.079 Fall 0",
            "1.029 1.885 Fall Fall 1.596 Fall Fall 0",
            "0.835 0.874 1.094 0.523 0.957 Fall Fall 0",
        ],
    ),
];

/// A cell of the paper's Tables 2 and 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PaperShake {
    /// Maximum displacement (cm).
    Cm(f64),
    /// The object fell.
    Fall,
    /// Water bottle: shakes survived.
    Times(u32),
}

impl std::fmt::Display for PaperShake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PaperShake::Cm(x) => write!(f, "{x:.3}"),
            PaperShake::Fall => f.write_str("Fall"),
            PaperShake::Times(n) => write!(f, "{n} Times"),
        }
    }
}

/// The paper's shake figure for `method` on `object` along `axis` (0 = x), if it has one.
pub fn paper_shake(method: &str, object: &str, axis: usize) -> Option<PaperShake> {
    let col = PAPER_OBJECTS.iter().position(|o| *o == object)?;
    let (_, rows) = PAPER_SHAKE.iter().find(|(m, _)| *m == method)?;
    let cell = rows.get(axis)?.split_whitespace().nth(col)?;
    if cell == "Fall" {
        Some(PaperShake::Fall)
    } else if object == "water_bottle" {
        cell.parse().ok().map(PaperShake::Times)
    } else {
        cell.parse().ok().map(PaperShake::Cm)
    }
}

/// The paper's average success of `method` in `table` ([`PAPER_TABLE1`] or [`PAPER_TABLE4`]).
fn paper_success(table: &[(&str, f64)], method: &str) -> Option<f64> {
    table.iter().find(|(m, _)| *m == method).map(|(_, s)| *s)
}

/// Mean, spread and count of a figure over seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// The mean.
    pub mean: f64,
    /// The sample standard deviation (n − 1), from 2 values on.
    pub sd: Option<f64>,
    /// How many values (seeds).
    pub n: usize,
}

impl Stat {
    /// The statistics of `values`, `None` if there are none.
    pub fn of(values: &[f64]) -> Option<Stat> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n >= 2).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        Some(Stat { mean, sd, n })
    }

    /// `mean ± sd (n)` with `decimals`, the values scaled by `scale` (100 for percent).
    pub fn show(&self, scale: f64, decimals: usize) -> String {
        let mut s = format!("{:.*}", decimals, self.mean * scale);
        if let Some(sd) = self.sd {
            let _ = write!(s, " ± {:.*}", decimals, sd * scale);
        }
        let _ = write!(s, " ({})", self.n);
        s
    }
}

/// The shake figure of a (method, object, axis) over the seeds whose run has it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShakeCell {
    /// No run with a shake result on this axis.
    Missing,
    /// Displacement (cm) over the seeds where the object stayed, and how many seeds it fell in.
    Displacement {
        /// Over the seeds where it held.
        held: Option<Stat>,
        /// Seeds where it fell.
        fell: usize,
    },
    /// Water bottle: half-periods survived (every seed counts, fallen or not).
    HalfPeriods(Stat),
}

impl std::fmt::Display for ShakeCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShakeCell::Missing => f.write_str("—"),
            ShakeCell::Displacement { held: None, fell } => write!(f, "Fall ({fell})"),
            ShakeCell::Displacement {
                held: Some(s),
                fell,
            } => {
                f.write_str(&s.show(1.0, 3))?;
                if *fell > 0 {
                    write!(f, " + Fall ({fell})")?;
                }
                Ok(())
            }
            ShakeCell::HalfPeriods(s) => write!(f, "{} Times", s.show(1.0, 1)),
        }
    }
}

/// Every run of a sweep that could be read, and what could not.
#[derive(Debug, Clone, Default)]
pub struct SweepResults {
    /// The runs found (in [`SweepDir::scan`]'s order).
    pub runs: Vec<RunRecord>,
    /// One line per run directory that could not be read (file and reason): left out of the
    /// tables, listed in the index.
    pub problems: Vec<String>,
}

impl SweepResults {
    /// Reads every run of `sweep`; a missing sweep directory is an empty one.
    pub fn read(sweep: &SweepDir) -> Result<Self> {
        let mut out = SweepResults::default();
        for key in sweep.scan()? {
            match RunRecord::read(sweep, &key) {
                Ok(r) => out.runs.push(r),
                Err(e) => out.problems.push(format!("{key}: {e}")),
            }
        }
        Ok(out)
    }

    fn evaluated<'a>(
        &'a self,
        method: &'a str,
        object: &'a str,
    ) -> impl Iterator<Item = &'a crate::results::sweep::EvalSummary> + 'a {
        self.runs
            .iter()
            .filter(move |r| r.key.method == method && r.key.object == object)
            .filter_map(|r| r.eval.as_ref())
    }

    /// Success rate of `method` on `object` over the evaluated seeds.
    pub fn success(&self, method: &str, object: &str) -> Option<Stat> {
        let v: Vec<f64> = self
            .evaluated(method, object)
            .map(|e| e.success_rate)
            .collect();
        Stat::of(&v)
    }

    /// The success of `method` and of `other` averaged over the objects both have evaluated runs
    /// of (each object's figure the mean over its seeds, or seed `seed`'s alone), and how many
    /// objects that is; `None` without a shared object.
    pub fn paired_average(
        &self,
        method: &str,
        other: &str,
        seed: Option<u64>,
    ) -> Option<(f64, f64, usize)> {
        let of = |m: &str, o: &str| -> Option<f64> {
            let v: Vec<f64> = self
                .runs
                .iter()
                .filter(|r| r.key.method == m && r.key.object == o)
                .filter(|r| seed.is_none_or(|s| r.key.seed == s))
                .filter_map(|r| r.eval.as_ref().map(|e| e.success_rate))
                .collect();
            Stat::of(&v).map(|s| s.mean)
        };
        let pairs: Vec<(f64, f64)> = self
            .objects()
            .iter()
            .filter_map(|o| Some((of(method, o)?, of(other, o)?)))
            .collect();
        let n = pairs.len();
        (n > 0).then(|| {
            let (a, b) = pairs
                .iter()
                .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
            (a / n as f64, b / n as f64, n)
        })
    }

    /// The shake figure of `method` on `object` along `axis` over the evaluated seeds.
    pub fn shake(&self, method: &str, object: &str, axis: usize) -> ShakeCell {
        let shakes: Vec<_> = self
            .evaluated(method, object)
            .filter_map(|e| e.shake.iter().find(|s| s.axis == axis))
            .collect();
        if shakes.is_empty() {
            return ShakeCell::Missing;
        }
        if object == "water_bottle" {
            let v: Vec<f64> = shakes
                .iter()
                .map(|s| s.half_periods_survived as f64)
                .collect();
            return Stat::of(&v).map_or(ShakeCell::Missing, ShakeCell::HalfPeriods);
        }
        let held: Vec<f64> = shakes
            .iter()
            .filter(|s| !s.fell)
            .filter_map(|s| s.max_displacement_cm)
            .collect();
        ShakeCell::Displacement {
            held: Stat::of(&held),
            fell: shakes.iter().filter(|s| s.fell).count(),
        }
    }

    /// The methods found, in the paper's order (Table 1, then the ablations), then the others
    /// by name.
    pub fn methods(&self) -> Vec<String> {
        let known: Vec<&str> = PAPER_TABLE1
            .iter()
            .chain(&PAPER_TABLE4)
            .map(|(m, _)| *m)
            .collect();
        let mut found: Vec<String> = self.runs.iter().map(|r| r.key.method.clone()).collect();
        found.sort();
        found.dedup();
        found.sort_by_key(|m| known.iter().position(|k| k == m).unwrap_or(usize::MAX));
        found
    }

    /// The paper's 8 objects, then any other object found (by name).
    pub fn objects(&self) -> Vec<String> {
        let mut v: Vec<String> = PAPER_OBJECTS.iter().map(|s| s.to_string()).collect();
        let mut extra: Vec<String> = self
            .runs
            .iter()
            .map(|r| r.key.object.clone())
            .filter(|o| !v.contains(o))
            .collect();
        extra.sort();
        extra.dedup();
        v.extend(extra);
        v
    }

    /// `wanted` (the paper's methods of a table), then the methods found that appear in no
    /// paper table (each new method shows up in Tables 1 and 2).
    fn with_unknown(&self, wanted: &[&str]) -> Vec<String> {
        let known: Vec<&str> = PAPER_TABLE1
            .iter()
            .chain(&PAPER_TABLE4)
            .map(|(m, _)| *m)
            .collect();
        let mut v: Vec<String> = wanted.iter().map(|s| s.to_string()).collect();
        v.extend(
            self.methods()
                .into_iter()
                .filter(|m| !known.contains(&m.as_str())),
        );
        v
    }
}

/// A table as Markdown (the paper's layout) and as CSV (one row per cell, for scripts).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Markdown, with a caption line.
    pub markdown: String,
    /// CSV with a header row; empty fields where there is no figure.
    pub csv: String,
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

/// Success per object (rows) and method (columns), the average over the objects with results,
/// and the paper's average (Tables 1 and 4; the paper gives no per-object success).
pub fn success_table(
    res: &SweepResults,
    caption: &str,
    methods: &[String],
    paper: &[(&str, f64)],
) -> Table {
    let objects = res.objects();
    let mut md = format!(
        "{caption}\n\nSuccess (%) over each run's evaluation trials: mean ± s.d. over seeds \
         (seeds counted); \"—\": no evaluated run.\n\n| Object |"
    );
    let mut csv = String::from("object,method,seeds,success_mean,success_sd,paper_success\n");
    for m in methods {
        let _ = write!(md, " {} |", m.to_uppercase());
    }
    md += "\n|---|";
    md += &"---|".repeat(methods.len());
    md += "\n";
    let mut means: Vec<Vec<f64>> = vec![Vec::new(); methods.len()];
    for o in &objects {
        let _ = write!(md, "| {} |", pretty(o));
        for (k, m) in methods.iter().enumerate() {
            let s = res.success(m, o);
            let _ = write!(md, " {} |", s.map_or("—".into(), |s| s.show(100.0, 1)));
            let _ = writeln!(
                csv,
                "{o},{m},{},{},{},",
                s.map_or(0, |s| s.n),
                opt(s.map(|s| s.mean)),
                opt(s.and_then(|s| s.sd))
            );
            if let Some(s) = s {
                means[k].push(s.mean);
            }
        }
        md += "\n";
    }
    md += "| **Average (ours)** |";
    for (m, v) in methods.iter().zip(&means) {
        let avg = Stat::of(v).map(|s| s.mean);
        let cell = match avg {
            None => "—".to_string(),
            Some(a) if v.len() == objects.len() => format!("{:.1}", a * 100.0),
            Some(a) => format!(
                "{:.1} ({} of {} objects)",
                a * 100.0,
                v.len(),
                objects.len()
            ),
        };
        let _ = write!(md, " {cell} |");
        let _ = writeln!(
            csv,
            "average,{m},,{},,{}",
            opt(avg),
            opt(paper_success(paper, m))
        );
    }
    md += "\n| **Average (paper)** |";
    for m in methods {
        let p = paper_success(paper, m);
        let _ = write!(
            md,
            " {} |",
            p.map_or("—".into(), |p| format!("{:.0}", p * 100.0))
        );
    }
    md += "\n";
    Table { markdown: md, csv }
}

/// The shake test per method (rows: x, y, z) and object (columns): ours / the paper's
/// (Tables 2 and 3).
pub fn shake_table(res: &SweepResults, caption: &str, methods: &[String]) -> Table {
    let objects = res.objects();
    let mut md = format!(
        "{caption}\n\nEach cell: ours / the paper's. Ours: maximum displacement of the object \
         in the palm frame (cm), mean ± s.d. over the seeds where it held (seeds counted), \
         \"+ Fall (k)\" for k seeds where it fell; water bottle: half-periods of the shake \
         survived; \"—\": no run with a successful grasp to shake.\n\n\
         | Method | Displacement ↓ |"
    );
    for o in &objects {
        let arrow = if o == "water_bottle" { "↑" } else { "↓" };
        let _ = write!(md, " {} {arrow} |", pretty(o));
    }
    md += "\n|---|---|";
    md += &"---|".repeat(objects.len());
    md += "\n";
    let mut csv = String::from(
        "method,object,axis,seeds,fell,displacement_cm_mean,displacement_cm_sd,\
         half_periods_mean,half_periods_sd,paper\n",
    );
    for m in methods {
        for (axis, label) in ["x", "y", "z"].iter().enumerate() {
            let name = if axis == 0 {
                m.to_uppercase()
            } else {
                String::new()
            };
            let _ = write!(md, "| {name} | {label} (cm) |");
            for o in &objects {
                let ours = res.shake(m, o, axis);
                let paper = paper_shake(m, o, axis);
                let p = paper.map_or("—".to_string(), |p| p.to_string());
                let _ = write!(md, " {ours} / {p} |");
                let (n, fell, d, h) = match ours {
                    ShakeCell::Missing => (0, 0, None, None),
                    ShakeCell::Displacement { held, fell } => {
                        (held.map_or(0, |s| s.n) + fell, fell, held, None)
                    }
                    ShakeCell::HalfPeriods(s) => (s.n, 0, None, Some(s)),
                };
                let _ = writeln!(
                    csv,
                    "{m},{o},{label},{n},{fell},{},{},{},{},{}",
                    opt(d.map(|s| s.mean)),
                    opt(d.and_then(|s| s.sd)),
                    opt(h.map(|s| s.mean)),
                    opt(h.and_then(|s| s.sd)),
                    paper.map(|p| p.to_string()).unwrap_or_default()
                );
            }
            md += "\n";
        }
    }
    Table { markdown: md, csv }
}

/// A failed trial whose object rose at least this far (m), but not to the lift height, hovered
/// (it was lifted, not high enough: the lift reward's flat top, not a failed grip).
pub const HOVER_FROM_M: f64 = 0.05;

/// The failure kinds of [`failure_table`], in its column order: (column, CSV name).
const FAILURE_KINDS: [(&str, &str); 6] = [
    ("not lifted (< 5 cm)", "not_lifted"),
    ("hovered (5 cm to the lift height)", "hovered"),
    ("dropped", "dropped"),
    ("still on the table (one end)", "on_table"),
    ("lost contact", "lost_contact"),
    ("other (policy error, fault)", "other"),
];

/// Which [`FAILURE_KINDS`] column a failed trial counts in.
fn failure_kind(f: &crate::results::sweep::FailureSummary) -> usize {
    match f.why.as_str() {
        "not_lifted" if f.max_rise_m.is_some_and(|h| h >= HOVER_FROM_M) => 1,
        "not_lifted" => 0,
        "dropped" => 2,
        "on_table" => 3,
        "lost_contact" => 4,
        _ => 5,
    }
}

/// How the evaluation trials failed, per method (all its objects and seeds; the CSV per method
/// and object): what a success rate alone does not say — a policy that does not lift, one that
/// hovers below the success height, or one whose grip slips during the hold.
pub fn failure_table(res: &SweepResults, methods: &[String]) -> Table {
    let mut md = String::from(
        "**Failures.** The evaluation trials that failed, by kind (all objects and seeds of a \
         method; eval.json).\n\n| Method | trials | successes |",
    );
    for (col, _) in FAILURE_KINDS {
        let _ = write!(md, " {col} |");
    }
    md += "\n|---|---|---|";
    md += &"---|".repeat(FAILURE_KINDS.len());
    md += "\n";
    let mut csv = String::from("method,object,runs,trials,successes");
    for (_, name) in FAILURE_KINDS {
        let _ = write!(csv, ",{name}");
    }
    csv += "\n";
    for m in methods {
        let mut total = (0u64, 0u64, [0u64; FAILURE_KINDS.len()]);
        for o in res.objects() {
            let evals: Vec<_> = res.evaluated(m, &o).collect();
            if evals.is_empty() {
                continue;
            }
            let mut row = (0u64, 0u64, [0u64; FAILURE_KINDS.len()]);
            for e in &evals {
                row.0 += e.trials;
                row.1 += (e.success_rate * e.trials as f64).round() as u64;
                for f in &e.failures {
                    row.2[failure_kind(f)] += 1;
                }
            }
            let _ = write!(csv, "{m},{o},{},{},{}", evals.len(), row.0, row.1);
            for (k, n) in row.2.iter().enumerate() {
                let _ = write!(csv, ",{n}");
                total.2[k] += n;
            }
            csv += "\n";
            total.0 += row.0;
            total.1 += row.1;
        }
        if total.0 == 0 {
            continue;
        }
        let _ = write!(md, "| {} | {} | {} |", m.to_uppercase(), total.0, total.1);
        for n in total.2 {
            let _ = write!(md, " {n} |");
        }
        md += "\n";
    }
    Table { markdown: md, csv }
}

/// The paper's four tables for `res`: (file stem, table).
pub fn tables(res: &SweepResults) -> Vec<(&'static str, Table)> {
    let t1 = res.with_unknown(&PAPER_TABLE1.map(|(m, _)| m));
    let t2 = res.with_unknown(&TABLE2_METHODS);
    let t3: Vec<String> = TABLE3_METHODS.iter().map(|s| s.to_string()).collect();
    let t4: Vec<String> = PAPER_TABLE4.iter().map(|(m, _)| m.to_string()).collect();
    vec![
        (
            "table1",
            success_table(
                res,
                "**Table 1.** Success rates (paper: the average over the 8 objects).",
                &t1,
                &PAPER_TABLE1,
            ),
        ),
        (
            "table2",
            shake_table(
                res,
                "**Table 2.** The maximum relative displacement between the object and the hand.",
                &t2,
            ),
        ),
        (
            "table3",
            shake_table(
                res,
                "**Table 3.** The maximum relative displacement in the ablations.",
                &t3,
            ),
        ),
        (
            "table4",
            success_table(
                res,
                "**Table 4.** Success rates of the ablations.",
                &t4,
                &PAPER_TABLE4,
            ),
        ),
    ]
}

/// (x, y) points of a curve.
type Points = Vec<(f64, f64)>;

/// The mean over runs of per-run series, the curve of a method over its seeds. Runs log at the
/// first round boundary past each logging interval, so their env-step values differ by a few
/// steps: each point goes to the nearest multiple of the median spacing of the rows, and a
/// bin's mean is over the runs with a point there.
fn mean_over_runs(runs: &[Points]) -> Points {
    let mut gaps: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.windows(2).map(|w| w[1].0 - w[0].0))
        .filter(|g| *g > 0.0)
        .collect();
    gaps.sort_by(f64::total_cmp);
    let bin = gaps.get(gaps.len() / 2).copied().unwrap_or(1.0).max(1.0);
    let mut at: BTreeMap<i64, (f64, usize)> = BTreeMap::new();
    for r in runs {
        for &(x, y) in r {
            let e = at.entry((x / bin).round() as i64).or_default();
            e.0 += y;
            e.1 += 1;
        }
    }
    at.into_iter()
        .map(|(k, (s, n))| (k as f64 * bin, s / n as f64))
        .collect()
}

/// A run's held-aside evaluation success and team return (the 7 agents' mean returns summed)
/// against grasp-phase env steps, from its metrics.csv.
fn run_curves(metrics: &Path) -> Result<(Points, Points)> {
    let mut cols: Vec<String> = vec!["eval_success".into(), "team_return".into()];
    cols.extend(Part::ALL.iter().map(|p| format!("return_{}", p.name())));
    let names: Vec<&str> = cols.iter().map(String::as_str).collect();
    let mut series = csv_columns(metrics, "env_steps", &names)?;
    // `team_return` where the run wrote it (every method since 2026-12-17; single-agent
    // methods have no per-agent returns), else the per-agent returns summed.
    if !series[1].1.is_empty() {
        let team = std::mem::take(&mut series[1].1);
        return Ok((std::mem::take(&mut series[0].1), team));
    }
    let series: Vec<_> = std::iter::once(series[0].clone())
        .chain(series.into_iter().skip(2))
        .collect();
    let mut team: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for s in &series[1..] {
        for &(x, y) in &s.1 {
            let e = team.entry(x.round() as u64).or_default();
            e.0 += y;
            e.1 += 1;
        }
    }
    let team = team
        .into_iter()
        .filter(|(_, (_, n))| *n == Part::ALL.len())
        .map(|(x, (s, _))| (x as f64, s))
        .collect();
    Ok((series[0].1.clone(), team))
}

/// The learning curve of `object`: every method's mean over seeds into `out`; `false` when no
/// run of the object has a metrics.csv (nothing is written).
pub fn learning_curves(res: &SweepResults, object: &str, out: &Path) -> Result<bool> {
    let (mut success, mut team): (Vec<Series>, Vec<Series>) = (Vec::new(), Vec::new());
    for m in res.methods() {
        let (mut s, mut t) = (Vec::new(), Vec::new());
        for r in res
            .runs
            .iter()
            .filter(|r| r.key.method == m && r.key.object == object)
        {
            let metrics = r.dir.join("metrics.csv");
            if metrics.exists() {
                let (a, b) = run_curves(&metrics)?;
                s.push(a);
                t.push(b);
            }
        }
        if s.is_empty() {
            continue;
        }
        let label = format!("{} ({} seeds)", m.to_uppercase(), s.len());
        success.push((label.clone(), mean_over_runs(&s)));
        team.push((label, mean_over_runs(&t)));
    }
    if success.is_empty() {
        return Ok(false);
    }
    line_chart(
        out,
        &format!("{}: mean over seeds", pretty(object)),
        "env steps (grasp phase)",
        &[
            Panel {
                y_label: "held-aside eval success",
                series: &success,
                y_range: Some((0.0, 1.0)),
            },
            Panel {
                y_label: "team return (sum of 7 agents)",
                series: &team,
                y_range: None,
            },
        ],
    )?;
    Ok(true)
}

/// The paper's Fig. 4: the final learned grasp (evaluation placement 0) of [`FIG4_OBJECTS`]
/// (rows) for each method found (columns, VT-MAGIC first), drawn from each method's
/// lowest-seed run that has a policy; a missing run or a failed drawing is a grey "—" tile
/// (failures are returned as problems).
pub fn fig4(res: &SweepResults, out: &Path) -> Result<Vec<String>> {
    let mut methods = res.methods();
    if methods.is_empty() {
        methods.push("vt-magic".into());
    }
    let mut problems = Vec::new();
    let mut tiles = Vec::new();
    let mut rows = Vec::new();
    for o in FIG4_OBJECTS {
        let mut row = Vec::new();
        for m in &methods {
            let run = res
                .runs
                .iter()
                .filter(|r| r.key.method == *m && r.key.object == o)
                .find(|r| crate::train::RunDir(r.dir.clone()).policy().exists());
            let tile = match run {
                None => Tile::Missing("— (no trained run)".into()),
                Some(r) => {
                    match crate::results::picture::learned_grasp_picture(&r.dir, 0, (240, 180)) {
                        Ok((img, _)) => Tile::Image(img),
                        Err(e) => {
                            problems.push(format!("{}: Fig. 4 tile: {e}", r.key));
                            Tile::Missing("— (could not draw)".into())
                        }
                    }
                }
            };
            row.push(tile);
        }
        rows.push(pretty(o));
        tiles.push(row);
    }
    let columns: Vec<String> = methods.iter().map(|m| m.to_uppercase()).collect();
    image_grid(
        out,
        "Fig. 4: final learned grasps (placement 0)",
        &columns,
        &rows,
        &tiles,
    )?;
    Ok(problems)
}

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
        .filter(|m| m.as_str() != "vt-magic")
        .filter_map(|m| {
            let (a, b, n) = res.paired_average("vt-magic", m, None)?;
            let mut cell = format!(
                "{} {} ({:.1} vs {:.1} %, {}",
                word(a, b),
                m.to_uppercase(),
                a * 100.0,
                b * 100.0,
                objects(n)
            );
            if let Some((a0, b0, n0)) = res.paired_average("vt-magic", m, Some(0)) {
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
    let mut md = format!("# Results of the sweep `{}`\n\n", sweep.0.display());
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
