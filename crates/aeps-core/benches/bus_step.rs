//! One bus + strategy step, the power-motion relation, and a 40-knot physics prediction.

#![allow(
    missing_docs,
    reason = "criterion_main! generates an undocumented main"
)]

use aeps_core::ems::ProfileView;
use aeps_core::prelude::*;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
    let mut rule = RuleBasedStrategy::new(RuleBasedConfig::default());
    let mut k = 0u32;
    c.bench_function("bus_step_rule_based", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let load = 80.0 + f64::from(k % 300);
            black_box(bus.step(black_box(load), 0.01, &mut rule))
        })
    });
    let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
    let mut aeps = PredictiveStrategy::new(PredictiveConfig::default());
    let times: [f64; 40] = core::array::from_fn(|i| i as f64 * 0.1);
    let est = [PowerEstimate {
        mean_w: 300.0,
        std_w: 10.0,
    }; 40];
    aeps.set_prediction(
        &bus.state(0.01),
        &ProfileView {
            t_s: &times,
            estimates: &est,
        },
    );
    c.bench_function("bus_step_predictive", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let load = 80.0 + f64::from(k % 300);
            black_box(bus.step(black_box(load), 0.01, &mut aeps))
        })
    });
    let model = LiuModel::iris_plus(0.9);
    let pm = PowerMotion::new(&model);
    let s = FlightState::level(5.0);
    c.bench_function("power_motion_max_acceleration", |b| {
        b.iter(|| black_box(pm.max_acceleration(black_box(160.0), &s, Vec3::new(0.0, 1.0, 0.2))))
    });
    let p = PhysicsPredictor::new(model);
    let knots = [Knot {
        velocity: Vec3::new(5.0, 0.0, 0.0),
        ..Knot::default()
    }; 40];
    let mut out = [PowerEstimate::default(); 40];
    c.bench_function("physics_predictor_40_knots", |b| {
        b.iter(|| black_box(p.predict(black_box(&knots), &mut out)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
