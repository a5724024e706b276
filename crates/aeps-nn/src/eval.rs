//! Evaluation of power predictors against the simulated (actual) power
//! (DESIGN.md section 6): MAE, RMSE, max error, Gaussian NLL, coverage of the 95 %
//! interval; a comparison table and the paper's BNN-vs-GNN comparison.

use std::fmt::Write as _;

use aeps_core::CoreError;
use aeps_core::predictor::{Knot, PowerEstimate, PowerPredictor};
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::dataset::{Dataset, Label, for_each_prediction};
use crate::study::{KnotSums, StudyMetrics};

/// Two-sided 95 % quantile of the standard normal.
pub const Z_95: f64 = 1.959_963_984_540_054;
/// Standard deviations below this (W) are raised to it in the NLL.
pub const MIN_NLL_STD_W: f64 = 1e-6;
/// The paper's BNN max error as a share of the GNN's (Liu, Chen, Du & Liu): 58.34 %.
pub const PAPER_BNN_MAX_ERROR_SHARE_OF_GNN: f64 = 0.5834;

/// Error statistics of a predictor over a dataset, against `simulated_w`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalMetrics {
    /// Mean absolute error (W).
    pub mae_w: f64,
    /// Root mean square error (W).
    pub rmse_w: f64,
    /// Largest absolute error (W).
    pub max_error_w: f64,
    /// Mean Gaussian negative log-likelihood per knot (nats, W units, with the
    /// `ln(2 pi) / 2` constant).
    pub nll: f64,
    /// Share of knots whose actual power lies within mean +- 1.96 std.
    pub coverage_95: f64,
    /// Number of knots.
    pub n: usize,
}

impl From<StudyMetrics> for EvalMetrics {
    fn from(m: StudyMetrics) -> Self {
        EvalMetrics {
            mae_w: m.mae_w,
            rmse_w: m.rmse_w,
            max_error_w: m.max_error_w,
            nll: m.nll,
            coverage_95: m.coverage[2],
            n: m.n,
        }
    }
}

/// Evaluate `predictor` on every trajectory of `data` against `simulated_w`. The
/// knots handed to the predictor are rebuilt from the samples by
/// [`reconstruct_knots`] (feature-exact; velocity and acceleration directions
/// estimated from the positions).
pub fn evaluate(predictor: &dyn PowerPredictor, data: &Dataset) -> Result<EvalMetrics, NnError> {
    let mut acc = KnotSums::default();
    for_each_prediction(predictor, data, |traj, out| {
        for (e, s) in out.iter().zip(traj) {
            acc.add(e, s.simulated_w);
        }
    })?;
    if acc.is_empty() {
        return Err(NnError::Dataset(
            "cannot evaluate on an empty dataset".into(),
        ));
    }
    Ok(acc.metrics().into())
}

/// The metrics of the stored physics power `physics_w` (the plan in still air, exactly
/// what `aeps_core::predictor::PhysicsPredictor` computes on the original knots), with
/// the standard deviation `sqrt((relative_error * P)^2 + absolute_error_w^2)`.
pub fn evaluate_stored_physics(
    data: &Dataset,
    relative_error: f64,
    absolute_error_w: f64,
) -> Result<EvalMetrics, NnError> {
    let mut acc = KnotSums::default();
    for s in data.samples() {
        let r = relative_error * s.physics_w;
        let e = PowerEstimate {
            mean_w: s.physics_w,
            std_w: (r * r + absolute_error_w * absolute_error_w).sqrt(),
        };
        acc.add(&e, s.simulated_w);
    }
    if acc.is_empty() {
        return Err(NnError::Dataset(
            "cannot evaluate on an empty dataset".into(),
        ));
    }
    Ok(acc.metrics().into())
}

/// A baseline that predicts a constant mean and standard deviation (e.g. those of the
/// training labels) at every knot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantPredictor {
    /// Predicted mean (W).
    pub mean_w: f64,
    /// Predicted standard deviation (W).
    pub std_w: f64,
}

impl ConstantPredictor {
    /// Mean and standard deviation of the labels of `data`.
    #[must_use]
    pub fn fit(data: &Dataset, label: Label) -> Self {
        let n = data.len().max(1) as f64;
        let mean = data.samples().iter().map(|s| label.value(s)).sum::<f64>() / n;
        let var = data
            .samples()
            .iter()
            .map(|s| (label.value(s) - mean).powi(2))
            .sum::<f64>()
            / n;
        ConstantPredictor {
            mean_w: mean,
            std_w: var.sqrt(),
        }
    }
}

impl PowerPredictor for ConstantPredictor {
    fn name(&self) -> &str {
        "mean"
    }
    fn estimate(&self, _knots: &[Knot], out: &mut [PowerEstimate]) -> Result<(), CoreError> {
        for o in out.iter_mut() {
            *o = PowerEstimate {
                mean_w: self.mean_w,
                std_w: self.std_w,
            };
        }
        Ok(())
    }
}

/// A text table of metrics, one row per `(name, metrics)`.
#[must_use]
pub fn comparison_table(rows: &[(&str, EvalMetrics)]) -> String {
    let w = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(5).max(5);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<w$}  {:>6}  {:>8}  {:>8}  {:>11}  {:>7}  {:>7}",
        "model", "knots", "MAE (W)", "RMSE (W)", "max err (W)", "NLL", "cov 95%"
    );
    for (name, m) in rows {
        let _ = writeln!(
            s,
            "{:<w$}  {:>6}  {:>8.3}  {:>8.3}  {:>11.3}  {:>7.3}  {:>6.1}%",
            name,
            m.n,
            m.mae_w,
            m.rmse_w,
            m.max_error_w,
            m.nll,
            100.0 * m.coverage_95
        );
    }
    s
}

/// The paper's comparison: the BNN's max error as a share of the GNN's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperComparison {
    /// BNN max error / GNN max error.
    pub bnn_max_error_share_of_gnn: f64,
    /// The paper's value, [`PAPER_BNN_MAX_ERROR_SHARE_OF_GNN`].
    pub paper_share: f64,
}

/// Compare the BNN's and the GNN's max errors as the paper does.
#[must_use]
pub fn paper_comparison(bnn: &EvalMetrics, gnn: &EvalMetrics) -> PaperComparison {
    PaperComparison {
        bnn_max_error_share_of_gnn: bnn.max_error_w / gnn.max_error_w,
        paper_share: PAPER_BNN_MAX_ERROR_SHARE_OF_GNN,
    }
}

impl std::fmt::Display for PaperComparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "BNN max error is {:.2} % of the GNN's (paper: {:.2} %)",
            100.0 * self.bnn_max_error_share_of_gnn,
            100.0 * self.paper_share
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_known_errors() {
        let mut a = KnotSums::default();
        a.add(
            &PowerEstimate {
                mean_w: 10.0,
                std_w: 1.0,
            },
            11.0,
        );
        a.add(
            &PowerEstimate {
                mean_w: 10.0,
                std_w: 1.0,
            },
            7.0,
        );
        let m: EvalMetrics = a.metrics().into();
        assert_eq!(m.n, 2);
        assert!((m.mae_w - 2.0).abs() < 1e-12);
        assert!((m.rmse_w - 5.0f64.sqrt()).abs() < 1e-12);
        assert_eq!(m.max_error_w, 3.0);
        assert_eq!(m.coverage_95, 0.5);
        let c = 0.5 * std::f64::consts::TAU.ln();
        assert!((m.nll - (c + 0.5 * (1.0 + 9.0) / 2.0)).abs() < 1e-12);
    }

    #[test]
    fn table_and_paper_share() {
        let b = EvalMetrics {
            max_error_w: 5.834,
            n: 3,
            ..Default::default()
        };
        let g = EvalMetrics {
            max_error_w: 10.0,
            n: 3,
            ..Default::default()
        };
        let t = comparison_table(&[("bnn", b), ("gnn", g)]);
        assert_eq!(t.lines().count(), 3);
        assert!(t.lines().nth(1).unwrap().starts_with("bnn "));
        let p = paper_comparison(&b, &g);
        assert!((p.bnn_max_error_share_of_gnn - 0.5834).abs() < 1e-12);
        assert_eq!(
            p.to_string(),
            "BNN max error is 58.34 % of the GNN's (paper: 58.34 %)"
        );
    }
}
