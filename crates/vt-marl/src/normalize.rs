//! Running statistics for observation and reward normalisation (Gymnasium's
//! `NormalizeObservation` / `NormalizeReward` wrappers, used by PPO as CleanRL does). An env-side
//! transform, not a network layer: the policy sees normalised observations, and the statistics
//! are part of the learner's checkpoint.

/// Running mean and variance over a stream of vectors (Gymnasium `RunningMeanStd`, parallel
/// update of Chan et al.; count starts at ε = 1e-4).
#[derive(Clone, Debug)]
pub struct RunningMeanStd {
    /// Mean per dimension.
    pub mean: Vec<f64>,
    /// Variance per dimension.
    pub var: Vec<f64>,
    /// Effective count.
    pub count: f64,
}

impl RunningMeanStd {
    /// Stats for vectors of width `dim`.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }
    /// Adds one sample.
    pub fn update(&mut self, x: &[f32]) {
        let batch_count = 1.0;
        let tot = self.count + batch_count;
        for i in 0..self.mean.len() {
            let delta = x[i] as f64 - self.mean[i];
            let new_mean = self.mean[i] + delta * batch_count / tot;
            let m_a = self.var[i] * self.count;
            let m2 = m_a + delta * delta * self.count * batch_count / tot;
            self.mean[i] = new_mean;
            self.var[i] = m2 / tot;
        }
        self.count = tot;
    }
    /// Writes `clip((x − mean)/√(var + 1e-8), ±clip)`.
    pub fn normalize(&self, x: &[f32], clip: f32, out: &mut [f32]) {
        for i in 0..x.len() {
            let v = (x[i] as f64 - self.mean[i]) / (self.var[i] + 1e-8).sqrt();
            out[i] = (v as f32).clamp(-clip, clip);
        }
    }
}
