//! The report's figures: learning curves per object and the paper's Fig. 4.

use super::*;

/// The mean over runs of per-run series, the curve of a method over its seeds. Runs log at the
/// first round boundary past each logging interval, so their env-step values differ by a few
/// steps: each point goes to the nearest multiple of the median spacing of the rows, and a
/// bin's mean is over the runs with a point there.
pub(super) fn mean_over_runs(runs: &[Points]) -> Points {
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
pub(super) fn run_curves(metrics: &Path) -> Result<(Points, Points)> {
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
        let label = format!("{} ({} seeds)", Method::label_of(&m), s.len());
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
        methods.push(Method::vt_magic().name().into());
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
    let columns: Vec<String> = methods.iter().map(|m| Method::label_of(m)).collect();
    image_grid(
        out,
        "Fig. 4: final learned grasps (placement 0)",
        &columns,
        &rows,
        &tiles,
    )?;
    Ok(problems)
}
