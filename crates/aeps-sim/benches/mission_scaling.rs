//! How the cost of a mission grows with the number of dynamic obstacles (50 to 800)
//! and with the lidar's ray count, on one core, MCAP off (issue 7).
//!
//! Each configuration is scenarios/high.toml with one thing changed: the dynamic
//! obstacles (vehicles, falling objects, other UAVs in the shipped 10 : 6 : 4 ratio),
//! or the lidar's azimuth steps at its 16 channels. Missions are cut at 30 simulated
//! seconds so that crowded worlds (where missions end early in collisions) are
//! compared on equal simulated time. The figure is wall-clock seconds per simulated
//! second (and its inverse, the real-time factor), the median over trials 0..3 of
//! the normal and the AEPS case (physics predictor). Timings live here, never in
//! tests; the machine is shared, so read the ratios between rows of one run.
//!
//! Run: `cargo bench -p aeps-sim --bench mission_scaling`

use aeps_sim::mission::{Mission, MissionSpec};
use aeps_sim::plan::Case;
use aeps_sim::scenario::{Scenario, ScenarioFile, load_scenario, validate};
use aeps_sim::telemetry::NullObserver;
use std::path::Path;
use std::time::Instant;

const TRIALS: u64 = 3;
const SIM_LIMIT_S: f64 = 30.0;

fn variant(base: &ScenarioFile, f: impl FnOnce(&mut ScenarioFile)) -> Scenario {
    let mut sf = base.clone();
    sf.simulation.time_limit_s = SIM_LIMIT_S;
    f(&mut sf);
    validate(sf).unwrap_or_else(|e| panic!("{e}"))
}

/// Median wall seconds per simulated second over the missions of `sc`, and the mean
/// simulated duration.
fn cost(sc: &Scenario) -> (f64, f64) {
    let mut per_sim_s = Vec::new();
    let mut sim = 0.0;
    for trial in 0..TRIALS {
        for case in [Case::Normal, Case::AEPS] {
            let spec = MissionSpec::new(sc, case, trial);
            let t0 = Instant::now();
            let r = Mission::run(&spec, &mut NullObserver).expect("mission runs");
            let wall = t0.elapsed().as_secs_f64();
            per_sim_s.push(wall / r.duration_s.max(1e-3));
            sim += r.duration_s;
        }
    }
    per_sim_s.sort_by(f64::total_cmp);
    (per_sim_s[per_sim_s.len() / 2], sim / per_sim_s.len() as f64)
}

fn main() {
    let base =
        load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/high.toml"))
            .expect("scenario")
            .file()
            .clone();
    let base_dyn =
        base.world.vehicle_count + base.world.falling_object_count + base.world.uav_count;
    println!(
        "dynamic obstacles (high.toml has {base_dyn}; 16 x {} rays at {} Hz)",
        base.lidar.azimuth_steps, base.lidar.rate_hz
    );
    println!(
        "{:>10} {:>14} {:>8} {:>10} {:>9}",
        "obstacles", "wall ms/sim s", "RTF", "vs 50", "sim s"
    );
    let mut first = None;
    for n in [50u32, 100, 200, 400, 800] {
        let sc = variant(&base, |sf| {
            sf.world.vehicle_count = n / 2;
            sf.world.falling_object_count = n * 3 / 10;
            sf.world.uav_count = n - n / 2 - n * 3 / 10;
        });
        let (c, sim) = cost(&sc);
        let r0 = *first.get_or_insert(c);
        println!(
            "{n:>10} {:>14.3} {:>7.0}x {:>9.2}x {sim:>9.1}",
            c * 1e3,
            1.0 / c,
            c / r0
        );
    }
    println!();
    println!("lidar rays (16 channels, azimuth steps varied; obstacles as in high.toml)");
    println!(
        "{:>10} {:>10} {:>14} {:>8} {:>10}",
        "azimuth", "rays/scan", "wall ms/sim s", "RTF", "vs 90"
    );
    let mut first = None;
    for az in [90u32, 180, 360, 720] {
        let sc = variant(&base, |sf| sf.lidar.azimuth_steps = az);
        let (c, _) = cost(&sc);
        let r0 = *first.get_or_insert(c);
        println!(
            "{az:>10} {:>10} {:>14.3} {:>7.0}x {:>9.2}x",
            az * sc.lidar.channels,
            c * 1e3,
            1.0 / c,
            c / r0
        );
    }
}
