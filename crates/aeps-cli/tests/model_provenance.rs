//! The shipped models were trained on this planner's plans (their provenance records
//! `aeps_sim::plan::PLANNER_VERSION`), and `run` warns of a model trained on another
//! planner's plans or one that records no provenance. The shipped models record their
//! reliability diagrams, and `report` draws them, for a model alone and in the report
//! of a run that flew it.

use aeps_cli::run::model_warning;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-model-provenance-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn the_shipped_models_record_this_planner_and_others_are_warned_of() {
    for m in ["bnn.json", "gnn.json"] {
        let path = root().join("models").join(m);
        let p = aeps_nn::read_provenance(&path).unwrap().unwrap_or_else(|| {
            panic!("models/{m} records no provenance: retrain it (aeps-cli train)")
        });
        assert_eq!(
            p.planner_version,
            aeps_sim::plan::PLANNER_VERSION,
            "models/{m} was trained on another planner's plans: retrain it with `{}`",
            p.command
        );
        assert!(p.command.starts_with("aeps-cli train "), "{}", p.command);
        assert!(!p.commit.is_empty());
        assert_eq!(model_warning(&path).unwrap(), None);
    }
    // The same model, recorded at another planner version: warned, with the fix.
    let text = std::fs::read_to_string(root().join("models/bnn.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["provenance"]["planner_version"] = (aeps_sim::plan::PLANNER_VERSION + 1).into();
    let other = scratch("other-planner.json");
    std::fs::write(&other, serde_json::to_string(&v).unwrap()).unwrap();
    let w = model_warning(&other).unwrap().expect("a warning");
    assert!(
        w.contains("other-planner.json")
            && w.contains(&format!(
                "planner version {}",
                aeps_sim::plan::PLANNER_VERSION + 1
            ))
            && w.contains("retrain it with `aeps-cli train "),
        "{w}"
    );
    // Without provenance (a model file of an older aeps-cli): warned too.
    v.as_object_mut().unwrap().remove("provenance");
    let none = scratch("no-provenance.json");
    std::fs::write(&none, serde_json::to_string(&v).unwrap()).unwrap();
    let w = model_warning(&none).unwrap().expect("a warning");
    assert!(w.contains("records no provenance"), "{w}");
    // Not a model file: an error, as loading it would be.
    let junk = scratch("junk.json");
    std::fs::write(&junk, "{}").unwrap();
    assert!(model_warning(&junk).is_err());
}

#[test]
fn the_shipped_models_record_reliability_and_report_draws_it() {
    use aeps_cli::report::{ReportOptions, report};
    for m in ["bnn.json", "gnn.json"] {
        let path = root().join("models").join(m);
        let rel = aeps_nn::read_reliability(&path)
            .unwrap()
            .unwrap_or_else(|| {
                panic!("models/{m} records no reliability diagram: retrain it (aeps-cli train)")
            });
        let splits: Vec<&str> = rel.curves.iter().map(|c| c.split.as_str()).collect();
        assert_eq!(splits, ["validation", "test"], "models/{m}");
        assert_eq!(rel.levels, aeps_nn::reliability::RELIABILITY_LEVELS);
        for c in &rel.curves {
            assert!(
                c.plans > 10 && c.knots > 100,
                "models/{m} {}: {c:?}",
                c.split
            );
        }
    }
    // The model alone: its diagram in --out.
    let out = scratch("model-report");
    let _ = std::fs::remove_dir_all(&out);
    let r = report(&ReportOptions {
        run_dir: root().join("models/bnn.json"),
        out: Some(out.clone()),
        ..ReportOptions::default()
    })
    .unwrap();
    assert_eq!(
        r.files,
        [
            "predictor-reliability.png",
            "predictor-reliability.svg",
            "report.html"
        ]
    );
    let png = std::fs::read(out.join("predictor-reliability.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 5000);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("AEPS model report: bnn") && html.contains("90 % interval holds"));
    // A file that is no model: a clear error naming it.
    let junk = scratch("junk-report.json");
    std::fs::write(&junk, "{}").unwrap();
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: junk.clone(),
            ..ReportOptions::default()
        })
        .unwrap_err()
    );
    assert!(
        e.contains("junk-report.json") && e.contains("model file"),
        "{e}"
    );
    // A run that flew the shipped BNN: its report draws the diagram too.
    let sc = aeps_sim::scenario::parse_scenario(
        &std::fs::read_to_string(root().join("scenarios/low.toml"))
            .unwrap()
            .replacen("length_m = 400.0", "length_m = 40.0", 1),
        "low-short.toml",
    )
    .unwrap();
    let run_dir = scratch("run-with-model");
    let _ = std::fs::remove_dir_all(&run_dir);
    let opts = aeps_cli::run::RunOptions {
        trials: 1,
        mcap: false,
        force: true,
        model: Some(root().join("models/bnn.json")),
        ..aeps_cli::run::RunOptions::new(&sc, "low-short.toml", &run_dir)
    };
    aeps_cli::run::run(&sc, &opts).unwrap();
    let r = report(&ReportOptions {
        run_dir: run_dir.clone(),
        ..ReportOptions::default()
    })
    .unwrap();
    assert!(
        r.files.iter().any(|f| f == "predictor-reliability.png"),
        "{:?} {:?}",
        r.files,
        r.notes
    );
}
