//! Scratch timing (temporary).
use aeps_core::predictor::{PowerEstimate, PowerPredictor};
use aeps_nn::*;
use std::time::Instant;

#[test]
fn scratch() {
    let data = SyntheticConfig { num_trajectories: 44, ..Default::default() }.generate().unwrap();
    let split = data.split(&SplitConfig { seed: 1, validation_fraction: 0.15, test_fraction: 0.15 }).unwrap();
    println!("train {} val {} test {}", split.train.len(), split.validation.len(), split.test.len());
    let cfg = BnnTrainConfig { max_epochs: 300, patience: 2000, ..Default::default() };
    let t = Instant::now();
    let (bnn, rep) = train_bnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
    let el = t.elapsed();
    println!("epochs {} best {} in {:?} = {:?}/epoch; best val {}", rep.epochs, rep.best_epoch, el, el / rep.epochs as u32, rep.best_validation_loss);
    for e in [0, 10, 50, 100, 200, 299] { if e < rep.train_loss.len() { println!("ep {e}: train {:.4} val {:.4}", rep.train_loss[e], rep.validation_loss[e]); } }
    let m = evaluate(&bnn, &split.test).unwrap();
    let base = evaluate(&ConstantPredictor::fit(&split.train, Label::Simulated), &split.test).unwrap();
    let phys = evaluate(&aeps_core::predictor::PhysicsPredictor::new(aeps_core::propulsion::LiuModel::iris_plus(0.9)), &split.test).unwrap();
    let sphys = evaluate_stored_physics(&split.test, 0.08, 3.0).unwrap();
    println!("{}", comparison_table(&[("bnn", m), ("mean", base), ("physics", phys), ("stored physics", sphys)]));
    let plans = SyntheticConfig { num_trajectories: 20, min_knots: 40, max_knots: 40, seed: 5, ..Default::default() }.plans().unwrap();
    let mut out = vec![PowerEstimate::default(); 40];
    let n = 2000;
    let t = Instant::now();
    for i in 0..n { bnn.predict(&plans[i % 20], &mut out).unwrap(); }
    println!("predict 40 knots: {:?}", t.elapsed() / n as u32);
}

#[test]
fn scratch_gnn() {
    let data = SyntheticConfig { num_trajectories: 44, ..Default::default() }.generate().unwrap();
    let split = data.split(&SplitConfig { seed: 1, validation_fraction: 0.15, test_fraction: 0.15 }).unwrap();
    let cfg = GnnTrainConfig { max_epochs: 300, patience: 2000, ..Default::default() };
    let t = Instant::now();
    let (gnn, rep) = train_gnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
    let el = t.elapsed();
    println!("GNN epochs {} best {} in {:?} = {:?}/epoch; best val {}", rep.epochs, rep.best_epoch, el, el / rep.epochs as u32, rep.best_validation_loss);
    for e in [0, 10, 50, 100, 200, 299] { if e < rep.train_loss.len() { println!("ep {e}: train {:.4} val {:.4}", rep.train_loss[e], rep.validation_loss[e]); } }
    let m = evaluate(&gnn, &split.test).unwrap();
    println!("{}", comparison_table(&[("gnn", m)]));
    let plans = SyntheticConfig { num_trajectories: 20, min_knots: 40, max_knots: 40, seed: 5, ..Default::default() }.plans().unwrap();
    let a = gnn.network_outputs(&plans[0]).unwrap();
    let b = gnn.network_outputs_burn(&plans[0]).unwrap();
    let d = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    println!("gnn kernel vs burn max diff {d}");
    let mut out = vec![PowerEstimate::default(); 40];
    let n = 2000;
    let t = Instant::now();
    for i in 0..n { gnn.predict(&plans[i % 20], &mut out).unwrap(); }
    println!("gnn predict 40 knots: {:?}", t.elapsed() / n as u32);
}
