//! Line charts as PNG (plotters, bitmap backend, a font embedded in the binary so that a fresh
//! machine without fonts draws its labels): learning curves of runs and of sweeps, and grids of
//! labelled pictures (the report's Fig. 4).

use crate::io::write_atomic;
use crate::{Result, TaskError};
use plotters::prelude::*;
use std::path::Path;
use vt_sim::render::Image;

/// DejaVu Sans Mono (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSansMono.ttf");

fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Registration only fails on a malformed font, which is compiled in.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a chart: a label and its (x, y) points.
pub use crate::csv_file::Series;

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
    write_rgb_png(out, w, h, &buf)
}

/// Encodes RGB8 pixels (row-major, top row first) as PNG into `out`, atomically.
fn write_rgb_png(out: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<()> {
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| plot_err(out, e))?;
        wr.write_image_data(rgb).map_err(|e| plot_err(out, e))?;
    }
    write_atomic(out, &png)
}

/// One cell of an [`image_grid`]: a picture, or a note standing in for a missing one.
#[derive(Debug, Clone)]
pub enum Tile {
    /// A picture.
    Image(Image),
    /// What is missing (drawn on grey).
    Missing(String),
}

/// Pictures in a grid with a title, a label above each column and left of each row (labels
/// may hold `\n`), written to `out` as PNG atomically: the paper's Fig. 4 layout. Every cell
/// is the size of the largest picture (smaller ones sit at its top left).
pub fn image_grid(
    out: &Path,
    title: &str,
    columns: &[String],
    rows: &[String],
    tiles: &[Vec<Tile>],
) -> Result<()> {
    register();
    let images = tiles.iter().flatten().filter_map(|t| match t {
        Tile::Image(i) => Some((i.width(), i.height())),
        Tile::Missing(_) => None,
    });
    let (tw, th) = images
        .reduce(|a, b| (a.0.max(b.0), a.1.max(b.1)))
        .unwrap_or((400, 150));
    let (left, top, gap) = (150u32, 70u32, 8u32);
    let ncol = columns.len().max(1) as u32;
    let nrow = rows.len().max(1) as u32;
    // DejaVu Sans Mono's advance is 0.6 em: 12 px a character of the 20 px title.
    let title_w = 20 + 12 * title.chars().count() as u32;
    let (w, h) = (
        (left + ncol * (tw + gap)).max(title_w),
        top + nrow * (th + gap),
    );
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let origin = |r: usize, c: usize| (left + c as u32 * (tw + gap), top + r as u32 * (th + gap));
    for (r, row) in tiles.iter().enumerate() {
        for (c, tile) in row.iter().enumerate() {
            let (x0, y0) = origin(r, c);
            let fill = |buf: &mut [u8], x: u32, y: u32, rgb: &[u8]| {
                if x < w && y < h {
                    let i = 3 * (y * w + x) as usize;
                    buf[i..i + rgb.len()].copy_from_slice(rgb);
                }
            };
            match tile {
                Tile::Image(img) => {
                    let row_bytes = 3 * img.width() as usize;
                    for y in 0..img.height() {
                        let src = &img.data()[y as usize * row_bytes..(y as usize + 1) * row_bytes];
                        fill(&mut buf, x0, y0 + y, src);
                    }
                }
                Tile::Missing(_) => {
                    for y in 0..th {
                        for x in 0..tw {
                            fill(&mut buf, x0 + x, y0 + y, &[225, 225, 225]);
                        }
                    }
                }
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let text = |s: &str, x: u32, y: u32, size: u32| -> Result<()> {
            for (k, line) in s.lines().enumerate() {
                let at = (x as i32, (y + k as u32 * (size + 4)) as i32);
                root.draw(&Text::new(line, at, ("sans-serif", size).into_font()))
                    .map_err(|e| plot_err(out, e))?;
            }
            Ok(())
        };
        text(title, 10, 8, 20)?;
        for (c, label) in columns.iter().enumerate() {
            text(label, origin(0, c).0, top - 30, 15)?;
        }
        for (r, label) in rows.iter().enumerate() {
            text(label, 10, origin(r, 0).1 + th / 2 - 8, 15)?;
        }
        for (r, row) in tiles.iter().enumerate() {
            for (c, tile) in row.iter().enumerate() {
                if let Tile::Missing(note) = tile {
                    let (x0, y0) = origin(r, c);
                    text(note, x0 + 10, y0 + th / 2 - 8, 14)?;
                }
            }
        }
        root.present().map_err(|e| plot_err(out, e))?;
    }
    write_rgb_png(out, w, h, &buf)
}

fn min_max(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.filter(|x| x.is_finite()).fold(None, |acc, x| match acc {
        None => Some((x, x)),
        Some((a, b)) => Some((a.min(x), b.max(x))),
    })
}

/// Reads a CSV's columns `x` and each of `ys` (rows with an empty or unparsable cell are
/// skipped for that column; [`crate::csv_file::xy_columns`]).
pub fn csv_columns(path: &Path, x: &str, ys: &[&str]) -> Result<Vec<Series>> {
    crate::csv_file::xy_columns(path, x, ys)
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
