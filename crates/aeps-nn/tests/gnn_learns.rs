//! The GNN learns: on held-out trajectories its MAE is well below (under a quarter of)
//! that of predicting the training mean, on known-noise and on default synthetic data.

use crate::common;

use aeps_nn::{ConstantPredictor, GnnTrainConfig, Label, evaluate, train_gnn_with_validation};

fn check(data: &aeps_nn::Dataset, what: &str) {
    let s = common::split(data, 4);
    let cfg = GnnTrainConfig {
        max_epochs: 400,
        ..GnnTrainConfig::default()
    };
    let (gnn, report) = train_gnn_with_validation(&s.train, &s.validation, &cfg).unwrap();
    let m = evaluate(&gnn, &s.test).unwrap();
    let mean = evaluate(&ConstantPredictor::fit(&s.train, Label::Simulated), &s.test).unwrap();
    println!(
        "{what}: GNN MAE {:.3} W, coverage {:.3}, epochs {}; mean predictor MAE {:.3} W",
        m.mae_w, m.coverage_95, report.epochs, mean.mae_w
    );
    assert!(
        m.mae_w < 0.25 * mean.mae_w,
        "{what}: GNN MAE {:.2} W vs mean predictor {:.2} W after {} epochs",
        m.mae_w,
        mean.mae_w,
        report.epochs
    );
    assert!(m.coverage_95 > 0.7, "{what}: coverage {:.3}", m.coverage_95);
}

#[test]
fn gnn_beats_the_mean_predictor_on_known_noise() {
    check(&common::feature_sufficient(160, 31, 2.0), "known noise");
}

#[test]
fn gnn_beats_the_mean_predictor_on_default_data() {
    check(&common::default_data(160, 32), "default");
}
