//! A run folder holds only what its run wrote: `run --force` over an earlier run
//! removes that run's files (its MCAP logs, report and outputs), keeps files it did not
//! write, and refuses a non-empty folder that holds no run; a scenario whose name would
//! lead out of `runs/` is refused before anything is written.

use aeps_cli::report::{ReportOptions, report};
use aeps_cli::run::{RunOptions, run};
use std::path::{Path, PathBuf};

use crate::common;
use common::low_short;

fn scratch(name: &str) -> PathBuf {
    common::scratch("safe", name)
}

/// Every file under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.push(format!("{}/", p.strip_prefix(base).unwrap().display()));
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

#[test]
fn force_leaves_only_the_new_runs_files() {
    let sc = low_short();
    let dir = scratch("force");
    let opts = |trials, mcap, force| RunOptions {
        trials,
        threads: 2,
        mcap,
        force,
        ..RunOptions::new(&sc, "low-short.toml", &dir)
    };
    // An earlier run with MCAP logs and a report, and a file of the user's.
    run(&sc, &opts(3, true, false)).unwrap();
    report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
        ..ReportOptions::default()
    })
    .unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    assert!(
        files(&dir)
            .iter()
            .any(|f| f == "mcap/trial-00002-aeps.mcap")
    );
    assert!(files(&dir).iter().any(|f| f == "report/report.html"));

    // Again with fewer trials and no MCAP.
    run(&sc, &opts(1, false, true)).unwrap();
    assert_eq!(
        files(&dir),
        [
            "candidates.csv",
            "candidates/",
            "candidates/trial-00000-aeps.csv",
            "candidates/trial-00000-normal.csv",
            "decisions.csv",
            "decisions/",
            "decisions/trial-00000-aeps.csv",
            "decisions/trial-00000-normal.csv",
            "encounters.csv",
            "encounters/",
            "encounters/trial-00000-aeps.csv",
            "encounters/trial-00000-normal.csv",
            "notes.txt",
            "run.json",
            "summary.json",
            "trials.csv"
        ],
        "only the new run's files (and the user's) are left"
    );
    let csv = std::fs::read_to_string(dir.join("trials.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 2,
        "header and the new run's 2 rows"
    );

    // With MCAP again, over a smaller run: one log per row, no more.
    run(&sc, &opts(2, true, true)).unwrap();
    run(&sc, &opts(1, true, true)).unwrap();
    let logs: Vec<String> = files(&dir)
        .into_iter()
        .filter(|f| f.starts_with("mcap/") && f.ends_with(".mcap"))
        .collect();
    assert_eq!(
        logs,
        ["mcap/trial-00000-aeps.mcap", "mcap/trial-00000-normal.mcap"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn force_refuses_a_folder_that_holds_no_run() {
    let sc = low_short();
    let dir = scratch("not-a-run");
    std::fs::create_dir_all(dir.join("photos")).unwrap();
    std::fs::write(dir.join("keep.txt"), "x").unwrap();
    let o = RunOptions {
        trials: 1,
        mcap: false,
        force: true,
        ..RunOptions::new(&sc, "low-short.toml", &dir)
    };
    let e = format!("{:#}", run(&sc, &o).expect_err("must refuse"));
    assert!(e.contains("holds no run"), "{e}");
    assert_eq!(files(&dir), ["keep.txt", "photos/"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenario_name_that_leaves_runs_is_refused_and_nothing_is_written() {
    let root = scratch("name");
    let cwd = root.join("a").join("b");
    std::fs::create_dir_all(&cwd).unwrap();
    let low = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/low.toml");
    let src = std::fs::read_to_string(low).unwrap();
    let bad = src.replacen("name = \"low\"", "name = \"../../etc\"", 1);
    assert_ne!(src, bad, "low.toml no longer says name = \"low\"");
    std::fs::write(cwd.join("bad.toml"), bad).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_aeps-cli"))
        .current_dir(&cwd)
        .args(["run", "bad.toml", "--trials", "1", "--predictor", "physics"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("error: bad.toml:"), "{err}");
    assert!(
        err.contains(": name: must be 1..=64 ASCII letters"),
        "{err}"
    );
    assert!(err.contains("\"../../etc\""), "{err}");
    assert_eq!(
        files(&root),
        ["a/", "a/b/", "a/b/bad.toml"],
        "nothing written"
    );
    let _ = std::fs::remove_dir_all(&root);
}
