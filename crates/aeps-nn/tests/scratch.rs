//! Scratch timing (temporary).
use aeps_nn::*;
use std::time::Instant;

fn data() -> DatasetSplit {
    let data = SyntheticConfig { num_trajectories: 44, ..Default::default() }.generate().unwrap();
    data.split(&SplitConfig { seed: 1, validation_fraction: 0.15, test_fraction: 0.15 }).unwrap()
}

#[test]
fn scratch_bnn() {
    let split = data();
    let base = evaluate(&ConstantPredictor::fit(&split.train, Label::Simulated), &split.test).unwrap();
    let phys = evaluate(&aeps_core::predictor::PhysicsPredictor::new(aeps_core::propulsion::LiuModel::iris_plus(0.9)), &split.test).unwrap();
    let mut rows = vec![("mean".to_string(), base), ("physics".to_string(), phys)];
    let variants: Vec<(&str, BnnTrainConfig)> = vec![
        ("default", BnnTrainConfig::default()),
        ("lr3e-3", BnnTrainConfig { learning_rate: 3e-3, ..Default::default() }),
        ("kl0.1", BnnTrainConfig { kl_weight: 0.1, ..Default::default() }),
        ("prior0.3", BnnTrainConfig { prior_std: 0.3, ..Default::default() }),
        ("pat300", BnnTrainConfig { patience: 300, ..Default::default() }),
    ];
    for (name, cfg) in variants {
        let t = Instant::now();
        let (bnn, rep) = train_bnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
        let el = t.elapsed();
        println!("{name}: epochs {} best {} in {:?} ({:?}/epoch); best val {:.4}", rep.epochs, rep.best_epoch, el, el / rep.epochs as u32, rep.best_validation_loss);
        rows.push((format!("bnn {name}"), evaluate(&bnn, &split.test).unwrap()));
    }
    let r: Vec<(&str, EvalMetrics)> = rows.iter().map(|(n, m)| (n.as_str(), *m)).collect();
    println!("{}", comparison_table(&r));
}

#[test]
fn scratch_gnn() {
    let split = data();
    let mut rows = vec![];
    let variants: Vec<(&str, GnnTrainConfig)> = vec![
        ("default", GnnTrainConfig::default()),
        ("lr2e-3", GnnTrainConfig { learning_rate: 2e-3, ..Default::default() }),
        ("r1", GnnTrainConfig { rounds: 1, ..Default::default() }),
        ("h16", GnnTrainConfig { hidden: 16, ..Default::default() }),
    ];
    for (name, cfg) in variants {
        let t = Instant::now();
        let (gnn, rep) = train_gnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
        let el = t.elapsed();
        println!("{name}: epochs {} best {} in {:?} ({:?}/epoch); best val {:.4}", rep.epochs, rep.best_epoch, el, el / rep.epochs as u32, rep.best_validation_loss);
        rows.push((format!("gnn {name}"), evaluate(&gnn, &split.test).unwrap()));
    }
    let r: Vec<(&str, EvalMetrics)> = rows.iter().map(|(n, m)| (n.as_str(), *m)).collect();
    println!("{}", comparison_table(&r));
}
