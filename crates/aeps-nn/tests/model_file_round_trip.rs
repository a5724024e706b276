//! Saving a trained model and loading it back gives bit-identical predictions, the
//! same training-dataset hash, and `load_predictor` picks the right kind.

use crate::common;

use aeps_core::predictor::{Knot, PowerEstimate, PowerPredictor};
use aeps_nn::{BnnPredictor, GnnPredictor, ModelKind, load_predictor, model_kind};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-nn-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn predict_bits(p: &dyn PowerPredictor, plans: &[Vec<Knot>]) -> Vec<u64> {
    let mut bits = Vec::new();
    for plan in plans {
        let mut out = vec![PowerEstimate::default(); plan.len()];
        let s = p.predict(plan, &mut out).unwrap();
        bits.extend(
            out.iter()
                .flat_map(|e| [e.mean_w.to_bits(), e.std_w.to_bits()]),
        );
        bits.extend([s.mean_w.to_bits(), s.peak_w.to_bits(), s.energy_j.to_bits()]);
    }
    bits
}

fn plans() -> Vec<Vec<Knot>> {
    aeps_nn::SyntheticConfig {
        seed: 99,
        num_trajectories: 5,
        min_knots: 30,
        max_knots: 50,
        ..Default::default()
    }
    .plans()
    .unwrap()
}

#[test]
fn bnn_round_trip_is_exact() {
    let data = common::default_data(40, 51);
    let bnn = common::quick_bnn(&data);
    let path = tmp("bnn.json");
    bnn.save(&path).unwrap();
    let back = BnnPredictor::load(&path).unwrap();
    assert_eq!(back.dataset_hash(), data.hash());
    assert_eq!(back.weights_sha256(), bnn.weights_sha256());
    assert_eq!(back.config(), bnn.config());
    let p = plans();
    assert_eq!(predict_bits(&bnn, &p), predict_bits(&back, &p));
    assert_eq!(model_kind(&path).unwrap(), ModelKind::Bnn);
    let boxed = load_predictor(&path).unwrap();
    assert_eq!(boxed.name(), "bnn");
    assert_eq!(predict_bits(&bnn, &p), predict_bits(boxed.as_ref(), &p));
}

#[test]
fn gnn_round_trip_is_exact() {
    let data = common::default_data(40, 52);
    let gnn = common::quick_gnn(&data);
    let path = tmp("gnn.json");
    gnn.save(&path).unwrap();
    let back = GnnPredictor::load(&path).unwrap();
    assert_eq!(back.dataset_hash(), data.hash());
    assert_eq!(back.weights_sha256(), gnn.weights_sha256());
    let p = plans();
    assert_eq!(predict_bits(&gnn, &p), predict_bits(&back, &p));
    let boxed = load_predictor(&path).unwrap();
    assert_eq!(boxed.name(), "gnn");
    assert_eq!(predict_bits(&gnn, &p), predict_bits(boxed.as_ref(), &p));
}
