//! The Gaussian normaliser of the report (section 2.2):
//! `mu = mean(x)`, `sigma = sqrt(max(eps², mean(x²) - mu²))`, `x_norm = clip((x - mu) / sigma, -z, z)`,
//! with `eps = 1e-2` and `z = 5`, estimated over every observation (and goal, relabelled ones included)
//! collected so far.

use serde::{Deserialize, Serialize};

/// Running per-component statistics and the normalisation they define.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Sum of samples per component (f64: millions of f32 samples would lose precision).
    sum: Vec<f64>,
    /// Sum of squared samples per component.
    sum_sq: Vec<f64>,
    /// Number of samples.
    count: f64,
    /// Floor of sigma.
    eps: f32,
    /// Clip range z of normalised values.
    clip: f32,
    /// Current mean, refreshed by [`Normalizer::recompute`].
    mean: Vec<f32>,
    /// Current standard deviation, refreshed by [`Normalizer::recompute`].
    std: Vec<f32>,
}

impl Normalizer {
    /// A normaliser of `dim` components with the report's `eps` and clip `z`; before any data it is the
    /// identity with sigma = 1.
    pub fn new(dim: usize, eps: f32, clip: f32) -> Self {
        Normalizer {
            sum: vec![0.0; dim],
            sum_sq: vec![0.0; dim],
            count: 0.0,
            eps,
            clip,
            mean: vec![0.0; dim],
            std: vec![1.0; dim],
        }
    }

    /// Number of components.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Samples seen.
    pub fn count(&self) -> f64 {
        self.count
    }

    /// Adds samples (`data` holds whole rows of `dim` components). Call [`Normalizer::recompute`] to
    /// make them count.
    pub fn update(&mut self, data: &[f32]) {
        let dim = self.dim();
        debug_assert_eq!(data.len() % dim, 0);
        for row in data.chunks_exact(dim) {
            for (i, &x) in row.iter().enumerate() {
                self.sum[i] += x as f64;
                self.sum_sq[i] += (x as f64) * (x as f64);
            }
        }
        self.count += (data.len() / dim) as f64;
    }

    /// Refreshes mean and sigma from the sums.
    pub fn recompute(&mut self) {
        if self.count == 0.0 {
            return;
        }
        let eps_sq = (self.eps as f64) * (self.eps as f64);
        for i in 0..self.dim() {
            let mean = self.sum[i] / self.count;
            let var = self.sum_sq[i] / self.count - mean * mean;
            self.mean[i] = mean as f32;
            self.std[i] = var.max(eps_sq).sqrt() as f32;
        }
    }

    /// Normalises rows of `dim` components from `input` into `out`.
    pub fn normalize_into(&self, input: &[f32], out: &mut [f32]) {
        let dim = self.dim();
        for (row_in, row_out) in input.chunks_exact(dim).zip(out.chunks_exact_mut(dim)) {
            for i in 0..dim {
                row_out[i] = ((row_in[i] - self.mean[i]) / self.std[i]).clamp(-self.clip, self.clip);
            }
        }
    }

    /// The current mean.
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// The current sigma.
    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// The raw statistics `(sum, sum_sq, count)`, for checkpoints.
    pub fn sums(&self) -> (&[f64], &[f64], f64) {
        (&self.sum, &self.sum_sq, self.count)
    }

    /// Restores raw statistics saved by [`Normalizer::sums`]; `false` if the lengths do not match.
    pub fn set_sums(&mut self, sum: &[f64], sum_sq: &[f64], count: f64) -> bool {
        if sum.len() != self.dim() || sum_sq.len() != self.dim() || !(count >= 0.0) {
            return false;
        }
        self.sum.copy_from_slice(sum);
        self.sum_sq.copy_from_slice(sum_sq);
        self.count = count;
        self.recompute();
        true
    }
}

#[cfg(test)]
mod tests {
    use super::Normalizer;

    #[test]
    fn statistics_match_the_report_formula() {
        let mut n = Normalizer::new(2, 1e-2, 5.0);
        n.update(&[1.0, 5.0, 3.0, 5.0, 5.0, 5.0]);
        n.recompute();
        assert_eq!(n.mean(), &[3.0, 5.0]);
        // Population variance of (1, 3, 5) is 8/3; a constant component gets sigma = eps.
        assert!((n.std()[0] - (8.0f32 / 3.0).sqrt()).abs() < 1e-6);
        assert!((n.std()[1] - 1e-2).abs() < 1e-9);
        let mut out = [0.0; 2];
        n.normalize_into(&[3.0 + (8.0f32 / 3.0).sqrt(), 5.2], &mut out);
        assert!((out[0] - 1.0).abs() < 1e-5);
        // (5.2 - 5) / 0.01 = 20, clipped to z = 5.
        assert_eq!(out[1], 5.0);
    }

    #[test]
    fn sums_round_trip() {
        let mut a = Normalizer::new(3, 1e-2, 5.0);
        a.update(&[0.5, -1.0, 2.0, 1.5, 0.0, 4.0]);
        a.recompute();
        let (sum, sum_sq, count) = a.sums();
        let mut b = Normalizer::new(3, 1e-2, 5.0);
        assert!(b.set_sums(sum, sum_sq, count));
        assert_eq!(a, b);
        assert!(!b.set_sums(&[0.0], &[0.0], 1.0));
    }
}
