//! The BNN's robust-training settings do what they say: no epoch before `min_epochs`
//! is kept, the predicted standard deviation never falls below the noise floor, and
//! KL annealing changes the training (so none of them is a no-op).

use crate::common;

use aeps_core::predictor::PowerEstimate;
use aeps_core::predictor::PowerPredictor;
use aeps_nn::{BnnTrainConfig, reconstruct_knots, train_bnn_with_validation};

fn cfg() -> BnnTrainConfig {
    BnnTrainConfig {
        max_epochs: 60,
        patience: 5,
        seed: 2,
        ..BnnTrainConfig::default()
    }
}

#[test]
fn no_epoch_before_min_epochs_is_kept() {
    let data = common::feature_sufficient(60, 11, 2.0);
    let s = common::split(&data, 1);
    for min_epochs in [0, 30] {
        let c = BnnTrainConfig {
            min_epochs,
            ..cfg()
        };
        let (_, rep) = train_bnn_with_validation(&s.train, &s.validation, &c).unwrap();
        assert!(
            rep.best_epoch >= min_epochs.max(1),
            "min {min_epochs}: {rep:?}"
        );
        assert!(rep.epochs >= (min_epochs + 1).min(c.max_epochs), "{rep:?}");
    }
}

#[test]
fn the_noise_floor_bounds_the_predicted_std_and_annealing_changes_training() {
    let data = common::feature_sufficient(60, 11, 0.2);
    let s = common::split(&data, 1);
    let floor = 4.0;
    let (bnn, _) = train_bnn_with_validation(
        &s.train,
        &s.validation,
        &BnnTrainConfig {
            min_noise_std_w: floor,
            ..cfg()
        },
    )
    .unwrap();
    let (bare, _) = train_bnn_with_validation(
        &s.train,
        &s.validation,
        &BnnTrainConfig {
            min_noise_std_w: 0.0,
            ..cfg()
        },
    )
    .unwrap();
    let mut smallest = (f64::INFINITY, f64::INFINITY);
    for traj in s.test.trajectories() {
        let knots = reconstruct_knots(traj);
        let mut out = vec![PowerEstimate::default(); knots.len()];
        bnn.predict(&knots, &mut out).unwrap();
        smallest.0 = out.iter().map(|e| e.std_w).fold(smallest.0, f64::min);
        bare.predict(&knots, &mut out).unwrap();
        smallest.1 = out.iter().map(|e| e.std_w).fold(smallest.1, f64::min);
    }
    // The predictive variance is the floored noise plus the epistemic spread.
    assert!(smallest.0 >= floor * (1.0 - 1e-6), "floored: {smallest:?}");
    assert!(
        smallest.1 < floor,
        "without the floor the 0.2 W noise is learned: {smallest:?}"
    );
    let (_, annealed) = train_bnn_with_validation(&s.train, &s.validation, &cfg()).unwrap();
    let (_, full) = train_bnn_with_validation(
        &s.train,
        &s.validation,
        &BnnTrainConfig {
            kl_anneal_epochs: 0,
            ..cfg()
        },
    )
    .unwrap();
    assert_ne!(
        annealed.train_loss, full.train_loss,
        "annealing must change the loss"
    );
}

#[test]
fn the_variance_split_adds_up_to_the_predicted_variance() {
    let data = common::default_data(30, 17);
    let bnn = common::quick_bnn(&data);
    let features: Vec<_> = data
        .samples()
        .iter()
        .take(200)
        .map(|s| s.features)
        .collect();
    let mut out = vec![PowerEstimate::default(); features.len()];
    bnn.predict_features(&features, &mut out).unwrap();
    let predicted = out.iter().map(|e| e.std_w * e.std_w).sum::<f64>() / out.len() as f64;
    let (epistemic, aleatoric) = bnn.variance_split(&features);
    assert!(
        epistemic > 0.0 && aleatoric > 0.0,
        "{epistemic} {aleatoric}"
    );
    assert!(
        ((epistemic + aleatoric) - predicted).abs() <= 1e-3 * predicted,
        "{epistemic} + {aleatoric} against {predicted}"
    );
    // The aleatoric part is floored like the prediction: at least the floor squared.
    let floor = bnn.config().min_noise_std_w;
    assert!(
        aleatoric >= floor * floor * (1.0 - 1e-6),
        "{aleatoric} < {floor}^2"
    );
    assert_eq!(bnn.variance_split(&[]), (0.0, 0.0));
}
