//! A sweep's results as the report reads them ([`SweepResults`]) and the statistics of a cell over seeds ([`Stat`], [`ShakeCell`]).

use super::*;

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

    pub(super) fn evaluated<'a>(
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
    pub(super) fn with_unknown(&self, wanted: &[&str]) -> Vec<String> {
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
