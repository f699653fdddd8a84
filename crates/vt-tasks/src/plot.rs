//! Line charts as PNG (plotters, bitmap backend, a font embedded in the binary so that a fresh
//! machine without fonts draws its labels): learning curves of runs and of sweeps.

use crate::io::write_atomic;
use crate::{Result, TaskError};
use plotters::prelude::*;
use std::path::Path;

/// DejaVu Sans Mono (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSansMono.ttf");

fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Registration only fails on a malformed font, which is compiled in.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a chart: a label and its (x, y) points.
pub type Series = (String, Vec<(f64, f64)>);

/// One panel of a chart.
pub struct Panel<'a> {
    /// The y axis' label.
    pub y_label: &'a str,
    /// The lines.
    pub series: &'a [Series],
    /// Fixed y range, else fitted to the data.
    pub y_range: Option<(f64, f64)>,
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> TaskError {
    TaskError::Invalid {
        what: format!("chart {}", path.display()),
        message: e.to_string(),
    }
}

/// Draws panels stacked vertically with a shared x axis into `out` (PNG, written atomically).
pub fn line_chart(out: &Path, title: &str, x_label: &str, panels: &[Panel<'_>]) -> Result<()> {
    register();
    let (w, h) = (900u32, 320 * panels.len().max(1) as u32 + 40);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(out, e))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|e| plot_err(out, e))?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        let xs = panels
            .iter()
            .flat_map(|p| p.series.iter())
            .flat_map(|s| s.1.iter().map(|p| p.0));
        let (x0, x1) = min_max(xs).unwrap_or((0.0, 1.0));
        for (area, p) in areas.iter().zip(panels) {
            let (y0, y1) = p.y_range.unwrap_or_else(|| {
                min_max(p.series.iter().flat_map(|s| s.1.iter().map(|q| q.1))).unwrap_or((0.0, 1.0))
            });
            let pad = ((y1 - y0) * 0.05).max(1e-6);
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad))
                .map_err(|e| plot_err(out, e))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(p.y_label)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| plot_err(out, e))?;
            for (k, (label, pts)) in p.series.iter().enumerate() {
                let color = Palette99::pick(k).to_rgba();
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                    .map_err(|e| plot_err(out, e))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            if !p.series.is_empty() {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(|e| plot_err(out, e))?;
            }
        }
        root.present().map_err(|e| plot_err(out, e))?;
    }
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| plot_err(out, e))?;
        wr.write_image_data(&buf).map_err(|e| plot_err(out, e))?;
    }
    write_atomic(out, &png)
}

fn min_max(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.filter(|x| x.is_finite()).fold(None, |acc, x| match acc {
        None => Some((x, x)),
        Some((a, b)) => Some((a.min(x), b.max(x))),
    })
}

/// Reads a CSV's columns `x` and each of `ys` (rows with an empty or unparsable cell are
/// skipped for that column).
pub fn csv_columns(path: &Path, x: &str, ys: &[&str]) -> Result<Vec<Series>> {
    let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let xi = col(x).ok_or_else(|| TaskError::Config {
        path: path.to_owned(),
        element: format!("column `{x}`"),
        message: "missing".into(),
    })?;
    let mut out: Vec<Series> = ys.iter().map(|y| (y.to_string(), Vec::new())).collect();
    let idx: Vec<Option<usize>> = ys.iter().map(|y| col(y)).collect();
    for line in lines {
        let c: Vec<&str> = line.split(',').collect();
        let Some(xv) = c.get(xi).and_then(|v| v.parse::<f64>().ok()) else {
            continue;
        };
        for (k, i) in idx.iter().enumerate() {
            if let Some(v) = i.and_then(|i| c.get(i)).and_then(|v| v.parse::<f64>().ok()) {
                out[k].1.push((xv, v));
            }
        }
    }
    Ok(out)
}

/// The learning curve of a run (`metrics.csv` → `curve.png`): the agents' mean returns per
/// episode, and the training episodes' stable-grasp rate with the held-aside evaluation's
/// success.
pub fn learning_curve(metrics: &Path, out: &Path, title: &str) -> Result<()> {
    let agents: Vec<String> = crate::Part::ALL
        .iter()
        .map(|p| format!("return_{}", p.name()))
        .collect();
    let names: Vec<&str> = agents.iter().map(String::as_str).collect();
    let mut returns = csv_columns(metrics, "env_steps", &names)?;
    for s in &mut returns {
        s.0 = s.0.trim_start_matches("return_").to_string();
    }
    let mut rates = csv_columns(metrics, "env_steps", &["success", "eval_success"])?;
    rates[0].0 = "training episodes: stable grasp".into();
    rates[1].0 = "held-aside evaluation: success".into();
    line_chart(
        out,
        title,
        "env steps (grasp phase)",
        &[
            Panel {
                y_label: "mean episode return",
                series: &returns,
                y_range: None,
            },
            Panel {
                y_label: "rate",
                series: &rates,
                y_range: Some((0.0, 1.0)),
            },
        ],
    )
}
