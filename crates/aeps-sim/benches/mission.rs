//! One mission of scenarios/high.toml (normal and AEPS case) with telemetry off:
//! simulated seconds per wall-clock second on one core (the real-time factor).
//! The lidar runs at the scenario's resolution (16 x 180 rays at 10 Hz).
//!
//! Run: `cargo bench -p aeps-sim --bench mission`

#![allow(
    missing_docs,
    reason = "criterion_main! generates an undocumented main"
)]

use aeps_sim::mission::{Mission, MissionSpec};
use aeps_sim::plan::Case;
use aeps_sim::scenario::load_scenario;
use aeps_sim::telemetry::NullObserver;
use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let sc =
        load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/high.toml"))
            .expect("scenario");
    let mut g = c.benchmark_group("mission_high");
    g.sample_size(10);
    for case in [Case::Normal, Case::AEPS] {
        let spec = MissionSpec::new(&sc, case, 0);
        let r = Mission::run(&spec, &mut NullObserver).expect("runs");
        let t0 = std::time::Instant::now();
        let n = 3;
        for _ in 0..n {
            let _ = Mission::run(&spec, &mut NullObserver);
        }
        let wall = t0.elapsed().as_secs_f64() / f64::from(n);
        println!(
            "{}: {:.1} simulated s in {:.3} s wall: real-time factor {:.0}x",
            case.name(),
            r.duration_s,
            wall,
            r.duration_s / wall
        );
        g.bench_function(case.name(), |b| {
            b.iter(|| Mission::run(&spec, &mut NullObserver).expect("runs"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
