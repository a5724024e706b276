//! Scratch (temporary).
use aeps_nn::*;
use std::time::Instant;

fn run(label: &str, synth: SyntheticConfig) {
    let data = synth.generate().unwrap();
    let split = data.split(&SplitConfig { seed: 1, validation_fraction: 0.15, test_fraction: 0.15 }).unwrap();
    println!("== {label}: train {} val {} test {}", split.train.len(), split.validation.len(), split.test.len());
    let base = evaluate(&ConstantPredictor::fit(&split.train, Label::Simulated), &split.test).unwrap();
    let phys = evaluate(&aeps_core::predictor::PhysicsPredictor::new(aeps_core::propulsion::LiuModel::iris_plus(0.9)), &split.test).unwrap();
    let mut rows = vec![("mean".to_string(), base), ("physics".to_string(), phys)];
    for (name, cfg) in [("gnn", GnnTrainConfig::default()), ("gnn lr2e-3", GnnTrainConfig { learning_rate: 2e-3, ..Default::default() })] {
        let t = Instant::now();
        let (gnn, rep) = train_gnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
        let el = t.elapsed();
        let s: Vec<String> = (0..rep.epochs).step_by(50).map(|e| format!("{e}:{:.2}/{:.2}", rep.train_loss[e], rep.validation_loss[e])).collect();
        println!("{name}: epochs {} best {} {:?}: {}", rep.epochs, rep.best_epoch, el, s.join(" "));
        rows.push((format!("{name} train"), evaluate(&gnn, &split.train).unwrap()));
        rows.push((name.to_string(), evaluate(&gnn, &split.test).unwrap()));
    }
    for (name, cfg) in [("bnn", BnnTrainConfig::default()), ("bnn lr3e-3", BnnTrainConfig { learning_rate: 3e-3, ..Default::default() })] {
        let t = Instant::now();
        let (bnn, rep) = train_bnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
        let s: Vec<String> = (0..rep.epochs).step_by(100).map(|e| format!("{e}:{:.2}/{:.2}", rep.train_loss[e], rep.validation_loss[e])).collect();
        println!("{name}: epochs {} best {} {:?} {}", rep.epochs, rep.best_epoch, t.elapsed(), s.join(" "));
        rows.push((name.to_string(), evaluate(&bnn, &split.test).unwrap()));
    }
    let r: Vec<(&str, EvalMetrics)> = rows.iter().map(|(n, m)| (n.as_str(), *m)).collect();
    println!("{}", comparison_table(&r));
}

#[test]
fn curves() {
    run("fs 200", SyntheticConfig { num_trajectories: 200, max_along_track_acceleration_mps2: 0.0, max_vertical_acceleration_mps2: 0.0, ..Default::default() });
    run("fs 176 short", SyntheticConfig { num_trajectories: 176, min_knots: 8, max_knots: 12, max_along_track_acceleration_mps2: 0.0, max_vertical_acceleration_mps2: 0.0, ..Default::default() });
    run("default 176 short", SyntheticConfig { num_trajectories: 176, min_knots: 8, max_knots: 12, ..Default::default() });
}
