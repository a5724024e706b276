//! Every mission of every flyable shipped scenario, for its first 20 seeds, meets at
//! least one dynamic obstacle within lidar range (counted by the mission, not assumed).

use aeps_sim::mission::{Mission, MissionSpec};
use aeps_sim::plan::Case;
use aeps_sim::scenario::load_scenario;
use aeps_sim::telemetry::NullObserver;
use std::path::Path;

#[test]
fn first_20_seeds_of_shipped_scenarios_have_encounters() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut flyable = 0;
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    for path in names {
        let Ok(sc) = load_scenario(&path) else {
            continue;
        };
        flyable += 1;
        let mut counts = Vec::new();
        for trial in 0..20 {
            let spec = MissionSpec::new(&sc, Case::Normal, trial);
            let r = Mission::run(&spec, &mut NullObserver).unwrap();
            assert!(
                r.encounters >= 1,
                "{} trial {trial}: no encounter ({r:?})",
                path.display()
            );
            counts.push(r.encounters);
        }
        println!("{}: encounters per mission {counts:?}", path.display());
    }
    assert!(flyable >= 2, "low.toml and high.toml must be flyable");
}
