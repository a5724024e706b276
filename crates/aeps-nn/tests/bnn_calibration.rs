//! On synthetic data with known Gaussian noise, the BNN's 95 % predictive interval
//! covers 90-99 % of held-out knots and its MAE is at most half that of predicting
//! the training mean.

use crate::common;

use aeps_nn::{BnnTrainConfig, ConstantPredictor, Label, evaluate, train_bnn_with_validation};

#[test]
fn bnn_is_calibrated_and_beats_the_mean_on_known_noise() {
    let noise_std_w = 2.0;
    let data = common::feature_sufficient(180, 21, noise_std_w);
    let s = common::split(&data, 3);
    // The default noise floor (3 W) is set for the simulator's data; here the known
    // noise is 2 W, so the floor is put below it.
    let cfg = BnnTrainConfig {
        seed: 1,
        min_noise_std_w: 1.0,
        ..BnnTrainConfig::default()
    };
    let (bnn, report) = train_bnn_with_validation(&s.train, &s.validation, &cfg).unwrap();
    let m = evaluate(&bnn, &s.test).unwrap();
    let mean = evaluate(&ConstantPredictor::fit(&s.train, Label::Simulated), &s.test).unwrap();
    println!(
        "BNN: MAE {:.3} W, coverage {:.3}, epochs {} (best {}); mean predictor MAE {:.3} W",
        m.mae_w, m.coverage_95, report.epochs, report.best_epoch, mean.mae_w
    );
    assert!(m.n > 300, "held-out knots: {}", m.n);
    assert!(
        (0.90..=0.99).contains(&m.coverage_95),
        "coverage {:.3} (MAE {:.2} W, epochs {})",
        m.coverage_95,
        m.mae_w,
        report.epochs
    );
    assert!(
        m.mae_w <= 0.5 * mean.mae_w,
        "BNN MAE {:.2} W, mean predictor {:.2} W",
        m.mae_w,
        mean.mae_w
    );
    // The noise sets a floor: a Gaussian's MAE is 0.8 std; no model can be far below.
    assert!(
        m.mae_w > 0.7 * noise_std_w,
        "MAE {:.2} W is below the noise floor",
        m.mae_w
    );
}
