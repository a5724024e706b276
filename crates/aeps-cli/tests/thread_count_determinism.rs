//! The same seed on 1 and 2 threads gives byte-identical summary.json, trials.csv and
//! MCAP files; the summary of a fixed seed is pinned by a snapshot.

use aeps_cli::run::{RunOptions, run};
use aeps_sim::scenario::{Scenario, load_scenario};
use std::path::{Path, PathBuf};

fn scenario() -> Scenario {
    let mut file =
        load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/high.toml"))
            .expect("scenario")
            .file()
            .clone();
    // A shorter patrol keeps the test quick; everything else is the shipped scenario.
    file.route.length_m = 120.0;
    aeps_sim::scenario::validate(file).expect("valid")
}

fn opts(sc: &Scenario, out: PathBuf, threads: usize, mcap: bool) -> RunOptions {
    RunOptions {
        trials: 3,
        threads,
        mcap,
        force: true,
        ..RunOptions::new(sc, "scenarios/high.toml", out)
    }
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for name in ["summary.json", "trials.csv"] {
        out.push((
            name.to_string(),
            std::fs::read(dir.join(name)).expect("output file"),
        ));
    }
    let mut mcaps: Vec<_> = std::fs::read_dir(dir.join("mcap"))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    mcaps.sort();
    for p in mcaps {
        out.push((
            p.file_name().unwrap().to_string_lossy().into_owned(),
            std::fs::read(&p).unwrap(),
        ));
    }
    out
}

#[test]
fn one_and_two_threads_give_the_same_bytes() {
    let sc = scenario();
    let base = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-threads-{}", std::process::id()));
    let (a, b) = (base.join("t1"), base.join("t2"));
    run(&sc, &opts(&sc, a.clone(), 1, true)).expect("run on 1 thread");
    run(&sc, &opts(&sc, b.clone(), 2, true)).expect("run on 2 threads");
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), 2 + 6, "summary, trials and 6 MCAPs");
    for ((na, da), (nb, db)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(da == db, "{na} differs between 1 and 2 threads");
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn summary_snapshot() {
    // `aeps-cli run scenarios/high.toml --trials 10` (physics predictor, no MCAP) for
    // the scenario's fixed master seed.
    let sc =
        load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/high.toml"))
            .expect("scenario");
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-snap-{}", std::process::id()));
    let mut o = opts(&sc, out.clone(), 2, false);
    o.trials = 10;
    let s = run(&sc, &o).expect("run");
    assert!(!s.partial);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    insta::assert_snapshot!("summary_high_10_trials", text);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn refuses_non_empty_output_without_force() {
    let sc = scenario();
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-nonempty-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "x").unwrap();
    let mut o = opts(&sc, out.clone(), 1, false);
    o.force = false;
    let e = run(&sc, &o).expect_err("must refuse");
    assert!(format!("{e:#}").contains("not empty"), "{e:#}");
    assert!(out.join("keep.txt").exists());
    let _ = std::fs::remove_dir_all(&out);
}
