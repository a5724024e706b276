//! Training is reproducible: the same data and config give bit-identical weights and
//! predictions, and another seed gives other weights.

use crate::common;

use aeps_core::predictor::{PowerEstimate, PowerPredictor};
use aeps_nn::{BnnTrainConfig, GnnTrainConfig, reconstruct_knots, train_bnn, train_gnn};

fn profile_bits(p: &dyn PowerPredictor, data: &aeps_nn::Dataset) -> Vec<u64> {
    let mut bits = Vec::new();
    for traj in data.trajectories().take(5) {
        let knots = reconstruct_knots(traj);
        let mut out = vec![PowerEstimate::default(); knots.len()];
        p.predict(&knots, &mut out).unwrap();
        bits.extend(
            out.iter()
                .flat_map(|e| [e.mean_w.to_bits(), e.std_w.to_bits()]),
        );
    }
    bits
}

#[test]
fn bnn_training_twice_gives_identical_weights() {
    let data = common::default_data(40, 11);
    let cfg = BnnTrainConfig {
        max_epochs: 40,
        mc_samples: 4,
        seed: 5,
        ..BnnTrainConfig::default()
    };
    let (a, ra) = train_bnn(&data, &cfg).unwrap();
    let (b, rb) = train_bnn(&data, &cfg).unwrap();
    assert_eq!(a.weights_sha256(), b.weights_sha256());
    assert_eq!(ra, rb, "reports (losses per epoch) differ");
    assert_eq!(profile_bits(&a, &data), profile_bits(&b, &data));
    let (c, _) = train_bnn(&data, &BnnTrainConfig { seed: 6, ..cfg }).unwrap();
    assert_ne!(a.weights_sha256(), c.weights_sha256());
}

#[test]
fn gnn_training_twice_gives_identical_weights() {
    let data = common::default_data(40, 12);
    let cfg = GnnTrainConfig {
        hidden: 16,
        max_epochs: 25,
        seed: 5,
        ..GnnTrainConfig::default()
    };
    let (a, ra) = train_gnn(&data, &cfg).unwrap();
    let (b, rb) = train_gnn(&data, &cfg).unwrap();
    assert_eq!(a.weights_sha256(), b.weights_sha256());
    assert_eq!(ra, rb);
    assert_eq!(profile_bits(&a, &data), profile_bits(&b, &data));
    let (c, _) = train_gnn(&data, &GnnTrainConfig { seed: 6, ..cfg }).unwrap();
    assert_ne!(a.weights_sha256(), c.weights_sha256());
}

#[test]
fn training_inside_a_busy_rayon_pool_changes_nothing() {
    // Training installs its own one-thread pool: running it from a 2-thread pool of
    // the caller (as a CLI running missions in parallel would) gives the same bits.
    let data = common::default_data(30, 13);
    let cfg = BnnTrainConfig {
        max_epochs: 15,
        mc_samples: 4,
        ..BnnTrainConfig::default()
    };
    let alone = train_bnn(&data, &cfg).unwrap().0.weights_sha256();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (x, y) = pool.install(|| {
        rayon::join(
            || train_bnn(&data, &cfg).unwrap().0.weights_sha256(),
            || train_bnn(&data, &cfg).unwrap().0.weights_sha256(),
        )
    });
    assert_eq!(alone, x);
    assert_eq!(alone, y);
}
