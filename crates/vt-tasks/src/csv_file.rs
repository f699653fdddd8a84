//! The CSV files the project writes and reads (`metrics.csv`, `approach.csv`, the report's
//! tables), through the `csv` crate: rows are serde types whose field names are the columns,
//! cells are quoted where they need it, and readers find columns by name, never by position.

use crate::io::write_atomic;
use crate::{Result, TaskError};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::Path;

/// A number written with `N` decimals (why: the files are read by people and diffed between
/// runs; a shortest-round-trip float such as `0.30000000000000004` says nothing more). Reads
/// back as the number.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fixed<const N: usize>(pub f64);

impl<const N: usize> Serialize for Fixed<N> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{:.*}", N, self.0))
    }
}

impl<'de, const N: usize> Deserialize<'de> for Fixed<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        f64::deserialize(d).map(Fixed)
    }
}

fn bad(path: &Path, e: csv::Error) -> TaskError {
    let element = match e.position() {
        Some(p) => format!("line {}", p.line()),
        None => "(file)".into(),
    };
    TaskError::Config {
        path: path.to_owned(),
        element,
        message: e.to_string(),
    }
}

/// The rows as CSV text, the header from `T`'s field names (no header when `rows` is empty).
pub fn to_string<T: Serialize>(rows: &[T]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| bad(Path::new("(csv)"), e))?;
    }
    text(w)
}

/// CSV text of a table whose columns are only known at run time: `header`, then `rows`
/// (cells quoted where they need it). Written to memory, which cannot fail.
pub fn records_to_string(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut w = csv::WriterBuilder::new()
        .flexible(true)
        .from_writer(Vec::new());
    let _ = w.write_record(header);
    for r in rows {
        let _ = w.write_record(r);
    }
    String::from_utf8_lossy(&w.into_inner().unwrap_or_default()).into_owned()
}

fn text(w: csv::Writer<Vec<u8>>) -> Result<String> {
    let bytes = w.into_inner().map_err(|e| TaskError::Invalid {
        what: "csv".into(),
        message: e.to_string(),
    })?;
    String::from_utf8(bytes).map_err(|e| TaskError::Invalid {
        what: "csv".into(),
        message: e.to_string(),
    })
}

/// Appends `row` to the file at `path`, with the header first if the file is new or empty;
/// the file is rewritten atomically (a reader never sees half a row).
pub fn append_row<T: Serialize>(path: &Path, row: &T) -> Result<()> {
    let mut text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        // Unreadable is not empty: rewriting it would lose the rows already there.
        Err(source) => {
            return Err(TaskError::Io {
                path: path.to_owned(),
                source,
            })
        }
    };
    let mut w = csv::WriterBuilder::new()
        .has_headers(text.is_empty())
        .from_writer(Vec::new());
    w.serialize(row).map_err(|e| bad(path, e))?;
    text.push_str(&self::text(w)?);
    write_atomic(path, text.as_bytes())
}

/// Every row of the file at `path`, its columns matched to `T`'s fields by name (columns `T`
/// does not name are ignored; an empty cell is `None` for an `Option` field). A missing file
/// has no rows; a malformed one is an error naming the file and the line.
pub fn read_rows<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(Vec::new());
    };
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    r.deserialize()
        .map(|x| x.map_err(|e| bad(path, e)))
        .collect()
}

/// Column `name` of the file at `path` parsed as `T`, in row order; rows whose cell is empty
/// or does not parse are left out. `None` without the file or the column.
pub fn column<T: std::str::FromStr>(path: &Path, name: &str) -> Option<Vec<T>> {
    let bytes = std::fs::read(path).ok()?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let i = r.headers().ok()?.iter().position(|h| h == name)?;
    Some(
        r.records()
            .filter_map(|rec| rec.ok()?.get(i)?.parse::<T>().ok())
            .collect(),
    )
}

/// A named column of (x, y) points.
pub type Series = (String, Vec<(f64, f64)>);

/// Columns `x` and each of `ys` of the file at `path` as (x, y) pairs; a row whose `x` or `y`
/// cell is empty or not a number is left out of that column. A missing `x` column is an error
/// naming it; a missing `y` column gives an empty series.
pub fn xy_columns(path: &Path, x: &str, ys: &[&str]) -> Result<Vec<Series>> {
    let bytes = std::fs::read(path).map_err(|source| TaskError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let header = r.headers().map_err(|e| bad(path, e))?.clone();
    let col = |name: &str| header.iter().position(|h| h == name);
    let xi = col(x).ok_or_else(|| TaskError::Config {
        path: path.to_owned(),
        element: format!("column `{x}`"),
        message: "missing".into(),
    })?;
    let idx: Vec<Option<usize>> = ys.iter().map(|y| col(y)).collect();
    let mut out: Vec<Series> = ys.iter().map(|y| (y.to_string(), Vec::new())).collect();
    for rec in r.records() {
        let rec = rec.map_err(|e| bad(path, e))?;
        let Some(xv) = rec.get(xi).and_then(|v| v.parse::<f64>().ok()) else {
            continue;
        };
        for (k, i) in idx.iter().enumerate() {
            if let Some(v) = i
                .and_then(|i| rec.get(i))
                .and_then(|v| v.parse::<f64>().ok())
            {
                out[k].1.push((xv, v));
            }
        }
    }
    Ok(out)
}

/// Keeps the header and the rows for which `keep(row)` holds (`row` deserialised by column
/// name), rewriting the file atomically with the kept rows as they were; returns the last kept
/// row. A missing file stays missing.
pub fn retain_rows<T: DeserializeOwned>(
    path: &Path,
    keep: impl Fn(&T) -> bool,
) -> Result<Option<T>> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(None);
    };
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let header = r.headers().map_err(|e| bad(path, e))?.clone();
    if header.is_empty() {
        return Ok(None);
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header).map_err(|e| bad(path, e))?;
    let mut last = None;
    for rec in r.records() {
        let rec = rec.map_err(|e| bad(path, e))?;
        let row: T = rec.deserialize(Some(&header)).map_err(|e| bad(path, e))?;
        if keep(&row) {
            w.write_record(&rec).map_err(|e| bad(path, e))?;
            last = Some(row);
        }
    }
    write_atomic(path, text(w)?.as_bytes())?;
    Ok(last)
}
