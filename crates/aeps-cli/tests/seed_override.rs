//! `run --seed S` flies the scenario as validated under master seed S: summary.json
//! and trials.csv equal, byte for byte, those of the same scenario whose file says
//! `master_seed = S`, and run.json stores what `run --resume` needs to fly it again.

use aeps_cli::run::{RunOptions, run};
use aeps_cli::run_folder::read_config;
use aeps_sim::scenario::{Scenario, parse_scenario};
use std::path::{Path, PathBuf};

use crate::common;

/// scenarios/low.toml with a 60 m route and, if given, another master seed in the file.
fn low_short(seed: Option<u64>) -> Scenario {
    let mut short = common::low_short_text();
    if let Some(s) = seed {
        let old = format!("master_seed = {}", common::low_short().master_seed);
        assert!(short.contains(&old), "low.toml no longer says {old}");
        short = short.replacen(&old, &format!("master_seed = {s}"), 1);
    }
    parse_scenario(&short, "low-short.toml").unwrap()
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("seed", name)
}

#[test]
fn seed_option_equals_a_scenario_file_with_that_seed() {
    let (given, file) = (scratch("given"), scratch("file"));
    let sc = low_short(None);
    let seed = sc.master_seed + 17;
    let opts = |sc: &Scenario, out: &Path| RunOptions {
        trials: 2,
        threads: 2,
        mcap: false,
        ..RunOptions::new(sc, "low-short.toml", out)
    };
    let o = RunOptions {
        master_seed: seed,
        ..opts(&sc, &given)
    };
    run(&sc, &o).unwrap();
    let sc_file = low_short(Some(seed));
    run(&sc_file, &opts(&sc_file, &file)).unwrap();
    for f in ["summary.json", "trials.csv"] {
        let (a, b) = (given.join(f), file.join(f));
        assert!(
            std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
            "{f} of --seed {seed} differs from master_seed = {seed} in the file"
        );
    }
    // run.json keeps the layout `run --resume` reads: the scenario under the run's
    // master seed, and the seed given.
    let c = read_config(&given).unwrap();
    assert_eq!((c.scenario.master_seed, c.seed), (seed, Some(seed)));
    let c = read_config(&file).unwrap();
    assert_eq!((c.scenario.master_seed, c.seed), (seed, None));
    for d in [given, file] {
        let _ = std::fs::remove_dir_all(d);
    }
}
