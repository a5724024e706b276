//! The hand-written inference forward passes (BNN Monte Carlo sets, GNN) agree with
//! burn's forward pass on the same weights to 1e-5, and predictions are built from
//! them.

use crate::common;

use aeps_core::predictor::{KnotFeatures, PowerEstimate, PowerPredictor, knot_features};
use aeps_nn::SyntheticConfig;

fn plans() -> Vec<Vec<aeps_core::predictor::Knot>> {
    let mut plans = SyntheticConfig {
        seed: 77,
        num_trajectories: 6,
        min_knots: 2,
        max_knots: 45,
        ..SyntheticConfig::default()
    }
    .plans()
    .unwrap();
    let one = plans[0][..1].to_vec();
    plans.push(one);
    plans
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn bnn_kernel_matches_burn() {
    let bnn = common::quick_bnn(&common::default_data(40, 41));
    for plan in plans() {
        let mut f = vec![KnotFeatures::default(); plan.len()];
        knot_features(&plan, &mut f).unwrap();
        let hand = bnn.network_outputs(&f);
        let reference = bnn.network_outputs_burn(&f).unwrap();
        assert_eq!(hand.len(), 8 * plan.len() * 2);
        let d = max_abs_diff(&hand, &reference);
        assert!(d <= 1e-5, "{} knots: max |kernel - burn| = {d}", plan.len());
        // The prediction's mean is the sets' mean output, de-standardized.
        let mut out = vec![PowerEstimate::default(); plan.len()];
        bnn.predict(&plan, &mut out).unwrap();
        let mut direct = vec![PowerEstimate::default(); plan.len()];
        bnn.predict_features(&f, &mut direct).unwrap();
        assert_eq!(out, direct);
        assert!(out.iter().all(|e| e.mean_w.is_finite() && e.std_w > 0.0));
    }
}

#[test]
fn gnn_kernel_matches_burn() {
    let gnn = common::quick_gnn(&common::default_data(40, 42));
    for plan in plans() {
        let hand = gnn.network_outputs(&plan).unwrap();
        let reference = gnn.network_outputs_burn(&plan).unwrap();
        assert_eq!(hand.len(), plan.len() * 2);
        let d = max_abs_diff(&hand, &reference);
        assert!(d <= 1e-5, "{} knots: max |kernel - burn| = {d}", plan.len());
    }
}
