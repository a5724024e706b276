//! Scratch timing (temporary).
use aeps_core::predictor::{PowerEstimate, PowerPredictor};
use aeps_nn::*;
use std::time::Instant;

#[test]
fn kernel_speed() {
    let data = SyntheticConfig { num_trajectories: 44, ..Default::default() }.generate().unwrap();
    let split = data.split(&SplitConfig { seed: 1, validation_fraction: 0.15, test_fraction: 0.15 }).unwrap();
    for hidden in [vec![32, 32], vec![32, 16], vec![16, 16]] {
        for s in [8, 16] {
            let cfg = BnnTrainConfig { max_epochs: 3, hidden: hidden.clone(), mc_samples: s, ..Default::default() };
            let (bnn, _) = train_bnn_with_validation(&split.train, &split.validation, &cfg).unwrap();
            let plans = SyntheticConfig { num_trajectories: 20, min_knots: 40, max_knots: 40, seed: 5, ..Default::default() }.plans().unwrap();
            let mut out = vec![PowerEstimate::default(); 40];
            let n = 5000;
            let mut res = vec![];
            for pass in 0..4 {
                
                let t = Instant::now();
                for i in 0..n { bnn.predict(&plans[i % 20], &mut out).unwrap(); }
                res.push(t.elapsed() / n as u32);
            }
            println!("hidden {hidden:?} S {s}: no-pulp {:?} {:?}  pulp {:?} {:?}", res[0], res[2], res[1], res[3]);
        }
    }
}
