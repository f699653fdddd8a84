//! [`DummySensor`]: fixed or scripted readings, for testing code that consumes a sensor.

use crate::sensor::{check_len, check_unique_labels};
use crate::{Result, SensorError, TactileSensor};
use vt_sim::Contact;

/// A sensor that ignores the contacts and plays back a script of reading frames, one frame per
/// [`read`](TactileSensor::read), cycling; [`reset`](TactileSensor::reset) rewinds it to the
/// first frame. Why: tests of observation builders, policies and evaluation harnesses need
/// exact, known readings without a physics engine.
#[derive(Debug, Clone)]
pub struct DummySensor {
    name: String,
    labels: Vec<String>,
    /// The frames, flattened: frame `k` is `values[k·n .. (k+1)·n]`.
    values: Vec<f32>,
    next: usize,
}

impl DummySensor {
    /// A sensor that always reads `values` (N), one per label.
    pub fn fixed(labels: Vec<String>, values: Vec<f32>) -> Result<Self> {
        Self::scripted(labels, vec![values])
    }

    /// A sensor that reads `frames[0]`, `frames[1]`, ... and then starts over. Errors: no
    /// labels or no frames, a frame whose length differs from the number of labels, a value
    /// that is negative or not finite (no real sensor reads it), two equal labels.
    pub fn scripted(labels: Vec<String>, frames: Vec<Vec<f32>>) -> Result<Self> {
        let name = "dummy".to_owned();
        if labels.is_empty() {
            return Err(SensorError::NoReadings { sensor: name });
        }
        check_unique_labels(&name, &labels)?;
        if frames.is_empty() {
            return Err(SensorError::BadFrame {
                sensor: name,
                frame: 0,
                message: "the script has no frames".into(),
            });
        }
        let n = labels.len();
        let mut values = Vec::with_capacity(n * frames.len());
        for (k, f) in frames.iter().enumerate() {
            if f.len() != n {
                return Err(SensorError::BadFrame {
                    sensor: name,
                    frame: k,
                    message: format!("{} values for {} labels", f.len(), n),
                });
            }
            if let Some(v) = f.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(SensorError::BadFrame {
                    sensor: name,
                    frame: k,
                    message: format!("reading {v} N is not finite and >= 0"),
                });
            }
            values.extend_from_slice(f);
        }
        Ok(DummySensor {
            name,
            labels,
            values,
            next: 0,
        })
    }

    /// Renames the sensor (default: "dummy").
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// Number of frames in the script.
    pub fn num_frames(&self) -> usize {
        self.values.len() / self.labels.len()
    }
}

impl TactileSensor for DummySensor {
    fn name(&self) -> &str {
        &self.name
    }
    fn len(&self) -> usize {
        self.labels.len()
    }
    fn labels(&self) -> Vec<String> {
        self.labels.clone()
    }
    fn read(&mut self, _contacts: &[Contact], out: &mut [f32]) -> Result<()> {
        let n = self.labels.len();
        check_len(&self.name, n, out)?;
        out.copy_from_slice(&self.values[self.next * n..(self.next + 1) * n]);
        self.next = (self.next + 1) % self.num_frames();
        Ok(())
    }
    fn reset(&mut self, _seed: u64) {
        self.next = 0;
    }
}
