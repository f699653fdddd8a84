//! The report's tables: success (Tables 1 and 4), shake (Tables 2 and 3), failures, in the paper's layout.

use super::*;
use crate::csv_file;

/// A table as Markdown (the paper's layout) and as CSV (one row per cell, for scripts).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Markdown, with a caption line.
    pub markdown: String,
    /// CSV with a header row; empty fields where there is no figure.
    pub csv: String,
}

pub(super) fn opt(v: Option<f64>) -> String {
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
    let mut rows: Vec<Vec<String>> = Vec::new();
    for m in methods {
        let _ = write!(md, " {} |", Method::label_of(m));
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
            rows.push(vec![
                o.clone(),
                m.clone(),
                s.map_or(0, |s| s.n).to_string(),
                opt(s.map(|s| s.mean)),
                opt(s.and_then(|s| s.sd)),
                String::new(),
            ]);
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
        rows.push(vec![
            "average".into(),
            m.clone(),
            String::new(),
            opt(avg),
            String::new(),
            opt(paper_success(paper, m)),
        ]);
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
    let csv = csv_file::records_to_string(
        &[
            "object",
            "method",
            "seeds",
            "success_mean",
            "success_sd",
            "paper_success",
        ],
        &rows,
    );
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
    let mut rows: Vec<Vec<String>> = Vec::new();
    for m in methods {
        for (axis, label) in ["x", "y", "z"].iter().enumerate() {
            let name = if axis == 0 {
                Method::label_of(m)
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
                rows.push(vec![
                    m.clone(),
                    o.clone(),
                    label.to_string(),
                    n.to_string(),
                    fell.to_string(),
                    opt(d.map(|s| s.mean)),
                    opt(d.and_then(|s| s.sd)),
                    opt(h.map(|s| s.mean)),
                    opt(h.and_then(|s| s.sd)),
                    paper.map(|p| p.to_string()).unwrap_or_default(),
                ]);
            }
            md += "\n";
        }
    }
    let csv = csv_file::records_to_string(
        &[
            "method",
            "object",
            "axis",
            "seeds",
            "fell",
            "displacement_cm_mean",
            "displacement_cm_sd",
            "half_periods_mean",
            "half_periods_sd",
            "paper",
        ],
        &rows,
    );
    Table { markdown: md, csv }
}

/// A failed trial whose object rose at least this far (m), but not to the lift height, hovered
/// (it was lifted, not high enough: the lift reward's flat top, not a failed grip).
pub const HOVER_FROM_M: f64 = 0.05;

/// The failure kinds of [`failure_table`], in its column order: (column, CSV name).
pub(super) const FAILURE_KINDS: [(&str, &str); 6] = [
    ("not lifted (< 5 cm)", "not_lifted"),
    ("hovered (5 cm to the lift height)", "hovered"),
    ("dropped", "dropped"),
    ("still on the table (one end)", "on_table"),
    ("lost contact", "lost_contact"),
    ("other (policy error, fault)", "other"),
];

/// Which [`FAILURE_KINDS`] column a failed trial counts in.
pub(super) fn failure_kind(f: &crate::results::sweep::FailureSummary) -> usize {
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
    let mut header = vec!["method", "object", "runs", "trials", "successes"];
    header.extend(FAILURE_KINDS.iter().map(|(_, name)| *name));
    let mut rows: Vec<Vec<String>> = Vec::new();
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
            let mut cells = vec![
                m.clone(),
                o.clone(),
                evals.len().to_string(),
                row.0.to_string(),
                row.1.to_string(),
            ];
            for (k, n) in row.2.iter().enumerate() {
                cells.push(n.to_string());
                total.2[k] += n;
            }
            rows.push(cells);
            total.0 += row.0;
            total.1 += row.1;
        }
        if total.0 == 0 {
            continue;
        }
        let _ = write!(
            md,
            "| {} | {} | {} |",
            Method::label_of(m),
            total.0,
            total.1
        );
        for n in total.2 {
            let _ = write!(md, " {n} |");
        }
        md += "\n";
    }
    let csv = csv_file::records_to_string(&header, &rows);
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
pub(super) type Points = Vec<(f64, f64)>;
