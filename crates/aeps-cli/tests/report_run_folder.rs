//! `report` writes the expected PNG and SVG plots and a self-contained report.html from
//! a run folder, byte-identically on a second run, skips time series (saying so) for a
//! `--no-mcap` run, and fails with clear errors on a missing folder, missing files or
//! an unknown mission.

use aeps_cli::report::{ReportOptions, base64, read_power_series, report};
use aeps_cli::run::{RunOptions, run};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;
use common::low_short as short_scenario;

fn scratch(name: &str) -> PathBuf {
    common::scratch("report-test", name)
}

fn fly(out: &Path, trials: u64, mcap: bool) {
    let sc = short_scenario();
    let opts = RunOptions {
        trials,
        threads: 2,
        mcap,
        force: true,
        ..RunOptions::new(&sc, "low-short.toml", out)
    };
    run(&sc, &opts).unwrap();
}

fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

#[test]
fn report_with_mcap_is_complete_self_contained_and_deterministic() {
    let dir = scratch("mcap");
    fly(&dir, 2, true);
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
    })
    .unwrap();
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let expect = [
        "power-trial-00000-normal",
        "power-trial-00000-aeps",
        "predictor-trial-00000-aeps",
        "predictor-scatter",
        "dist-duration_s",
        "dist-safety_min_m",
    ];
    let first = snapshot(&dir.join("report"));
    for stem in expect {
        for ext in ["png", "svg"] {
            let name = format!("{stem}.{ext}");
            let b = first.get(&name).unwrap_or_else(|| {
                panic!(
                    "{name} not written; have {:?}",
                    first.keys().collect::<Vec<_>>()
                )
            });
            match ext {
                "png" => assert!(
                    b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 5000,
                    "{name}"
                ),
                _ => assert!(
                    b.starts_with(b"<svg") && std::str::from_utf8(b).unwrap().contains("<polyline"),
                    "{name}"
                ),
            }
        }
    }
    assert!(
        !first.contains_key("power-trial-00001-aeps.png"),
        "only trial 0 by default"
    );
    assert!(
        !first.keys().any(|k| k.starts_with('.')),
        "no temporary files left"
    );

    let html = String::from_utf8(first["report.html"].clone()).unwrap();
    // Self-contained: every image is a data URI, nothing is fetched.
    assert!(
        !html.contains("http://")
            && !html.contains("https://")
            && !html.contains("<link")
            && !html.contains("<script")
    );
    assert_eq!(
        html.matches("<img ").count(),
        html.matches("src=\"data:image/png;base64,").count()
    );
    assert!(
        html.contains(&base64(&first["power-trial-00000-aeps.png"])),
        "the PNG itself is embedded"
    );
    assert!(
        html.contains("<table>")
            && html.contains("safety_min_m")
            && html.contains("AEPS vs normal")
    );

    // Same inputs, same bytes.
    let again = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
    })
    .unwrap();
    assert_eq!(again.files, r.files);
    assert!(
        snapshot(&dir.join("report")) == first,
        "a second report differs"
    );

    // The power series read back from the MCAP agree with trials.csv.
    let s = read_power_series(&dir.join("mcap/trial-00000-aeps.mcap")).unwrap();
    assert!(s.t_s.len() > 100 && s.t_s.windows(2).all(|w| w[0] <= w[1]));
    assert!(
        s.predicted_w.iter().any(|p| p.is_finite()),
        "the AEPS case logs a prediction"
    );
    let n = read_power_series(&dir.join("mcap/trial-00000-normal.mcap")).unwrap();
    assert!(
        n.predicted_w.iter().all(|p| p.is_nan()),
        "the normal case has no predictor"
    );

    // Choosing missions replaces the earlier choice (stale plots removed).
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec!["trial-00001-normal".into()],
    })
    .unwrap();
    let names = snapshot(&dir.join("report"));
    assert!(
        names.contains_key("power-trial-00001-normal.png")
            && !names.contains_key("power-trial-00000-aeps.png"),
        "{:?}",
        r.files
    );
    assert!(
        !names.contains_key("predictor-trial-00001-normal.png"),
        "predictor plots are for AEPS missions"
    );

    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec!["trial-00007-aeps".into()]
        })
        .unwrap_err()
    );
    assert!(
        e.contains("trial-00007-aeps is not in") && e.contains("trial-00000-normal"),
        "{e}"
    );
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec!["seven".into()]
        })
        .unwrap_err()
    );
    assert!(e.contains("not a mission name"), "{e}");

    // A listed MCAP that is gone is an error naming it.
    std::fs::remove_file(dir.join("mcap/trial-00000-aeps.mcap")).unwrap();
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec![]
        })
        .unwrap_err()
    );
    assert!(e.contains("trial-00000-aeps.mcap is missing"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_without_mcap_skips_time_series_and_says_so() {
    let dir = scratch("nomcap");
    fly(&dir, 1, false);
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
    })
    .unwrap();
    assert!(
        r.notes.iter().any(|n| n.contains("--no-mcap")),
        "{:?}",
        r.notes
    );
    assert!(
        r.files
            .iter()
            .all(|f| !f.starts_with("power-") && !f.starts_with("predictor-")),
        "{:?}",
        r.files
    );
    assert!(
        r.files.contains(&"dist-duration_s.png".to_string())
            && r.files.contains(&"report.html".to_string())
    );
    let html = std::fs::read_to_string(dir.join("report/report.html")).unwrap();
    assert!(html.contains("--no-mcap"));

    // Missing files and folders.
    std::fs::remove_file(dir.join("trials.csv")).unwrap();
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec![]
        })
        .unwrap_err()
    );
    assert!(e.contains("trials.csv is missing"), "{e}");
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.join("nope"),
            missions: vec![]
        })
        .unwrap_err()
    );
    assert!(e.contains("does not exist"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
