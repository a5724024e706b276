//! Standardization of model inputs and targets, fitted on the training set and stored
//! in the model file.

use serde::{Deserialize, Serialize};

/// Smallest standard deviation used for scaling (a constant column is left unscaled).
const MIN_STD: f64 = 1e-9;

/// Mean and standard deviation of each input column and of the target:
/// `x_n = (x - mean) / std`, `y = target_mean + target_std * y_n`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalization {
    /// Mean of each input column.
    pub input_mean: Vec<f64>,
    /// Standard deviation of each input column (1 for a constant column).
    pub input_std: Vec<f64>,
    /// Mean of the target (W).
    pub target_mean: f64,
    /// Standard deviation of the target (W).
    pub target_std: f64,
}

fn mean_std(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (mut n, mut sum) = (0usize, 0.0);
    for v in values.clone() {
        n += 1;
        sum += v;
    }
    let mean = sum / n.max(1) as f64;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n.max(1) as f64;
    let std = var.sqrt();
    (mean, if std > MIN_STD { std } else { 1.0 })
}

impl Normalization {
    /// Fit on `rows` (row-major, `dim` columns) and `targets`.
    pub(crate) fn fit(rows: &[f64], dim: usize, targets: &[f64]) -> Self {
        let n = targets.len();
        let (mut input_mean, mut input_std) = (Vec::with_capacity(dim), Vec::with_capacity(dim));
        for c in 0..dim {
            let (m, s) = mean_std((0..n).map(|r| rows[r * dim + c]));
            input_mean.push(m);
            input_std.push(s);
        }
        let (target_mean, target_std) = mean_std(targets.iter().copied());
        Normalization {
            input_mean,
            input_std,
            target_mean,
            target_std,
        }
    }

    /// Normalize one input column value.
    #[inline]
    pub(crate) fn input(&self, c: usize, x: f64) -> f32 {
        ((x - self.input_mean[c]) / self.input_std[c]) as f32
    }

    /// Normalize a target.
    #[inline]
    pub(crate) fn target(&self, y: f64) -> f32 {
        ((y - self.target_mean) / self.target_std) as f32
    }

    /// Normalize input rows (row-major, one column per input of the fit).
    pub(crate) fn inputs(&self, rows: &[f64]) -> Vec<f32> {
        let dim = self.input_mean.len();
        rows.iter()
            .enumerate()
            .map(|(k, &v)| self.input(k % dim, v))
            .collect()
    }

    /// Normalize targets.
    pub(crate) fn targets(&self, ys: &[f64]) -> Vec<f32> {
        ys.iter().map(|&y| self.target(y)).collect()
    }

    /// Check sizes and values (for loading).
    pub(crate) fn check(&self, dim: usize) -> Result<(), String> {
        if self.input_mean.len() != dim || self.input_std.len() != dim {
            return Err(format!(
                "normalization has {} means and {} stds, expected {dim} of each",
                self.input_mean.len(),
                self.input_std.len()
            ));
        }
        let ok = |v: f64| v.is_finite();
        if !(self.input_mean.iter().all(|&v| ok(v))
            && self.input_std.iter().all(|&v| ok(v) && v > 0.0)
            && ok(self.target_mean)
            && ok(self.target_std)
            && self.target_std > 0.0)
        {
            return Err("normalization holds a non-finite mean or a std <= 0".into());
        }
        Ok(())
    }
}
