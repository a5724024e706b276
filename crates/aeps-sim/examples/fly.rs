//! Fly one trial of a scenario in both cases and print the results.
//!
//! Run: `cargo run --release -p aeps-sim --example fly -- scenarios/high.toml 0`

use aeps_sim::mission::{Mission, MissionSpec};
use aeps_sim::plan::Case;
use aeps_sim::scenario::load_scenario;
use aeps_sim::telemetry::NullObserver;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).map_or("scenarios/high.toml", String::as_str);
    let trial: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let sc = match load_scenario(std::path::Path::new(path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    for case in [Case::Normal, Case::AEPS] {
        let spec = MissionSpec::new(&sc, case, trial);
        match Mission::run(&spec, &mut NullObserver) {
            Ok(r) => println!("{r:#?}"),
            Err(e) => eprintln!("error: {e}"),
        }
    }
}
