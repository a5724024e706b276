//! What a user of the binary sees without a terminal (a Slurm job, a pipe): progress
//! lines on stderr; `check` warnings with exit 0; `--threads` refused above its limit
//! with the limit named; shell completions.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[allow(dead_code, reason = "this test needs only some of the shared helpers")]
use crate::common;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_aeps-cli")
}

fn cli(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."))
        .output()
        .expect("start aeps-cli")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn scenario_file(dir: &Path, name: &str, src: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, src).unwrap();
    p
}

#[test]
fn a_run_without_a_terminal_prints_progress_lines_on_stderr() {
    let dir = common::scratch("cli-outputs", "progress");
    let sc = scenario_file(&dir, "low-short.toml", &common::low_short_text());
    let out = dir.join("run");
    let o = cli(&[
        "run",
        sc.to_str().unwrap(),
        "--trials",
        "2",
        "--case",
        "normal",
        "--no-mcap",
        "--predictor",
        "physics",
        "--threads",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = text(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("progress: 0/2 missions (0 %)"), "{err}");
    assert!(
        err.contains("progress: 2/2 missions (100 %), ") && err.contains("missions/s, done"),
        "{err}"
    );
    // Results stay on stdout, progress stays off it.
    assert!(!text(&o.stdout).contains("progress:"));
}

#[test]
fn too_many_threads_are_refused_with_the_limit() {
    let o = cli(&["run", "scenarios/low.toml", "--threads", "100000"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("--threads 100000") && err.contains("1024"),
        "{err}"
    );
}

#[test]
fn check_warns_about_doubtful_scenarios_and_exits_0() {
    let dir = common::scratch("cli-outputs", "check");
    let src = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/low.toml"),
    )
    .unwrap();
    let doubtful = src
        .replacen("length_m = 400.0", "length_m = 5000.0", 1)
        .replacen("lidar_log_hz = 2.0", "lidar_log_hz = 50.0", 1)
        .replacen(
            "part = \"aeps-paper-lic-1000f\"",
            "part = \"custom\"\ncapacitance_f = 0.01",
            1,
        );
    let p = scenario_file(&dir, "doubtful.toml", &doubtful);
    let o = cli(&["check", p.to_str().unwrap()]);
    let out = text(&o.stdout);
    assert!(o.status.success(), "{out}{}", text(&o.stderr));
    for field in [
        "route.length_m",
        "simulation.lidar_log_hz",
        "power.ultracapacitor.capacitance_f",
    ] {
        assert!(
            out.contains(&format!("warning: {}: {field}: ", p.display())),
            "{out}"
        );
    }
    assert!(out.contains("3 warning(s)"), "{out}");
    assert!(!out.contains("bus peak 460.0 W,"), "{out}");
    assert!(out.contains("(rated 460.0 W)"), "{out}");

    let long = src.replacen("length_m = 400.0", "length_m = 5000.0", 1);
    let p = scenario_file(&dir, "long.toml", &long);
    let o = cli(&["check", p.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(
        text(&o.stdout).contains("route.length_m: a 5000 m route"),
        "{}",
        text(&o.stdout)
    );

    // A huge value is refused, and echoed short.
    let huge = src.replacen("time_limit_s = 240.0", "time_limit_s = 1e300", 1);
    let p = scenario_file(&dir, "huge.toml", &huge);
    let o = cli(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("got 1e300") && err.len() < 400, "{err}");

    let o = cli(&["check", "scenarios/low.toml"]);
    assert!(o.status.success());
    assert!(!text(&o.stdout).contains("warning"), "{}", text(&o.stdout));
}

#[test]
fn completions_are_printed_for_bash_zsh_and_fish() {
    for (shell, mark) in [
        ("bash", "complete -F"),
        ("zsh", "#compdef aeps-cli"),
        ("fish", "complete -c aeps-cli"),
    ] {
        let o = cli(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", text(&o.stderr));
        let out = text(&o.stdout);
        assert!(out.contains(mark), "{shell}: {out}");
        for sub in ["run", "sweep", "report", "check", "completions"] {
            assert!(out.contains(sub), "{shell} lacks {sub}");
        }
    }
    assert_eq!(cli(&["completions", "tcsh"]).status.code(), Some(2));
}

#[test]
fn a_one_trial_table_shows_no_nan_and_no_rust_debug_names() {
    let dir = common::scratch("cli-outputs", "one-trial");
    let sc = scenario_file(&dir, "low-short.toml", &common::low_short_text());
    let out = dir.join("run");
    let o = cli(&[
        "run",
        sc.to_str().unwrap(),
        "--trials",
        "1",
        "--predictor",
        "physics",
        "--ablation",
        "none",
        "--no-mcap",
        "--out",
        out.to_str().unwrap(),
    ]);
    let table = text(&o.stdout);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for bad in ["NaN", "None", "[inf", "-inf"] {
        assert!(!table.contains(bad), "{bad} in the table:\n{table}");
    }
    let json = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(!json.contains("NaN") && !json.contains("None"), "{json}");
}

#[test]
fn the_shipped_model_is_found_beside_the_scenario_from_another_folder() {
    // A project laid out as this one (scenarios/, models/) and an installed aeps-cli
    // run from a folder without models/: the model beside the scenario's folder is
    // used; without it the error names both places looked in and the fixes.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let root = common::scratch("cli-outputs", "elsewhere");
    let sc = scenario_file(
        &root.join("proj/scenarios"),
        "low-short.toml",
        &common::low_short_text(),
    );
    let cwd = root.join("cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    let run = |name: &str| {
        let out = cwd.join(name);
        Command::new(bin())
            .args([
                "run",
                sc.to_str().unwrap(),
                "--trials",
                "1",
                "--case",
                "aeps",
                "--no-mcap",
                "--out",
                out.to_str().unwrap(),
            ])
            .current_dir(&cwd)
            .output()
            .expect("start aeps-cli")
    };
    let o = run("missing");
    let err = text(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("models/bnn.json or ")
            && err.contains("proj/scenarios/../models/bnn.json")
            && err.contains("--model FILE"),
        "{err}"
    );
    std::fs::create_dir_all(root.join("proj/models")).unwrap();
    std::fs::copy(
        repo.join("models/bnn.json"),
        root.join("proj/models/bnn.json"),
    )
    .unwrap();
    let o = run("beside");
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run_json = std::fs::read_to_string(cwd.join("beside/run.json")).unwrap();
    assert!(
        run_json.contains("proj/scenarios/../models/bnn.json"),
        "{run_json}"
    );
}

#[test]
fn the_predictor_study_prints_its_table_and_writes_nothing() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let before: Vec<Vec<u8>> = ["bnn.json", "gnn.json", "dataset.csv"]
        .iter()
        .map(|f| std::fs::read(models.join(f)).unwrap_or_default())
        .collect();
    let o = cli(&[
        "train",
        "--study",
        "--trials",
        "4",
        "--plan-stride",
        "12",
        "--study-seeds",
        "2",
        "--study-splits",
        "1",
    ]);
    let out = text(&o.stdout);
    assert!(o.status.success(), "{out}{}", text(&o.stderr));
    assert!(out.contains("1 split seeds x 2 seeds"), "{out}");
    assert!(out.contains("0,0: ") && out.contains("0,1: "), "{out}");
    for row in [
        "test MAE (W)",
        "test coverage 50 % (%)",
        "above P_max: knots",
        "deficit energy MAE (J)",
        "other scenario: NLL",
        "epistemic share of variance (%)",
        "95 % plan-level bootstrap",
    ] {
        assert!(out.contains(row), "{row} missing:\n{out}");
    }
    let after: Vec<Vec<u8>> = ["bnn.json", "gnn.json", "dataset.csv"]
        .iter()
        .map(|f| std::fs::read(models.join(f)).unwrap_or_default())
        .collect();
    assert!(before == after, "the study wrote into models/");
    // The study's own options need --study.
    let o = cli(&["train", "--study-seeds", "2"]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("--study"), "{}", text(&o.stderr));
}
