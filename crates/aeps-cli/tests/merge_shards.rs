//! `merge` of `run --shard K/N` folders gives summary.json and trials.csv byte-identical
//! to the unsharded run (and its MCAP logs), and refuses partial, missing, duplicate
//! and foreign shards, naming them.

use aeps_cli::merge::{MergeOptions, merge};
use aeps_cli::run::{RunOptions, run};
use aeps_cli::run_folder::read_run_folder;
use aeps_sim::plan::Case;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::common;
use common::low_short as short_scenario;

fn scratch(name: &str) -> PathBuf {
    common::scratch("merge-test", name)
}

fn opts(out: &Path, trials: u64, shard: (u64, u64), mcap: bool) -> RunOptions {
    RunOptions {
        trials,
        threads: 2,
        mcap,
        shard,
        force: true,
        ..RunOptions::new(&short_scenario(), "low-short.toml", out)
    }
}

/// Unsharded and 2-shard runs of 4 trials without MCAP, made once for every test here.
struct Fixture {
    whole: PathBuf,
    shards: [PathBuf; 2],
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let sc = short_scenario();
        let root = scratch("fixture");
        let whole = root.join("whole");
        run(&sc, &opts(&whole, 4, (1, 1), false)).unwrap();
        let shards = [root.join("s1"), root.join("s2")];
        for (k, d) in shards.iter().enumerate() {
            run(&sc, &opts(d, 4, (k as u64 + 1, 2), false)).unwrap();
        }
        Fixture { whole, shards }
    })
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

fn merge_err(out: &Path, shards: &[&Path]) -> String {
    let o = MergeOptions {
        out: out.to_path_buf(),
        shards: shards.iter().map(|p| p.to_path_buf()).collect(),
        force: true,
    };
    format!("{:#}", merge(&o).expect_err("merge should refuse"))
}

#[test]
fn merged_shards_equal_the_unsharded_run_byte_for_byte() {
    let f = fixture();
    // The shards really are different from the whole.
    assert_ne!(
        bytes(&f.shards[0].join("trials.csv")),
        bytes(&f.whole.join("trials.csv"))
    );
    let out = scratch("merged");
    // Order of the shard arguments does not matter.
    let m = merge(&MergeOptions {
        out: out.clone(),
        shards: vec![f.shards[1].clone(), f.shards[0].clone()],
        force: false,
    })
    .unwrap();
    assert_eq!(m.summary.missions_done, 8);
    assert_eq!((m.mcap_linked, m.mcap_copied), (0, 0));
    for file in ["summary.json", "trials.csv"] {
        assert!(
            bytes(&out.join(file)) == bytes(&f.whole.join(file)),
            "{file} of the merge differs from the unsharded run"
        );
    }
    assert!(out.join("run.json").is_file());
    // A second merge into the same, now non-empty, folder needs --force.
    let again = MergeOptions {
        out: out.clone(),
        shards: f.shards.to_vec(),
        force: false,
    };
    assert!(format!("{:#}", merge(&again).unwrap_err()).contains("not empty"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn parsed_rows_give_back_the_files() {
    // read_run_folder rebuilds trials.csv and summary.json from the parsed rows and
    // refuses a folder unless both match; so reading is the round-trip check.
    let f = fixture();
    let folder = read_run_folder(&f.whole).unwrap();
    assert_eq!(folder.rows.len(), 8);
    assert!(!folder.has_mcap());
    let aeps0 = &folder.rows[&(0, Case::AEPS)].result;
    assert!(aeps0.predictor_mae_w.is_finite());
    assert!(
        folder.rows[&(0, Case::Normal)]
            .result
            .predictor_mae_w
            .is_nan(),
        "NaN is written as an empty cell and read back as NaN"
    );

    // One changed digit in trials.csv is caught (the summary no longer matches).
    let d = scratch("edited");
    copy_dir(&f.whole, &d);
    let csv = std::fs::read_to_string(d.join("trials.csv")).unwrap();
    let dur = format!(",{},", aeps0.duration_s);
    assert!(csv.contains(&dur));
    std::fs::write(
        d.join("trials.csv"),
        csv.replacen(&dur, &format!(",{},", aeps0.duration_s + 1.0), 1),
    )
    .unwrap();
    let e = format!("{:#}", read_run_folder(&d).unwrap_err());
    assert!(
        e.contains("summary.json") && e.contains("does not match"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn refuses_partial_missing_duplicate_and_foreign_shards() {
    let f = fixture();
    let [s1, s2] = &f.shards;
    let out = scratch("refused");

    let e = merge_err(&out, &[s1]);
    assert!(e.contains("missing shard 2/2"), "{e}");

    let e = merge_err(&out, &[s1, s2, s1]);
    assert!(e.contains("shard 1/2 given twice"), "{e}");

    // A partial shard: drop its last row, as if the run was killed after that mission.
    let partial = scratch("partial");
    copy_dir(s2, &partial);
    let summary = std::fs::read_to_string(partial.join("summary.json")).unwrap();
    assert!(summary.contains("\"partial\": false"));
    let csv = std::fs::read_to_string(partial.join("trials.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    std::fs::write(
        partial.join("trials.csv"),
        lines[..lines.len() - 1].join("\n") + "\n",
    )
    .unwrap();
    let e = merge_err(&out, &[s1, &partial]);
    assert!(
        e.contains(&partial.display().to_string()),
        "the error names the shard: {e}"
    );
    assert!(e.contains("missions_done"), "{e}");
    // ... and a consistent partial shard, as a killed run leaves it: one row fewer and
    // a summary.json rebuilt from the rows left (so `partial: true`).
    let mut folder = read_run_folder(s2).unwrap();
    folder.rows.pop_last();
    folder.header.missions_done = folder.rows.len();
    let mut json = serde_json::to_string_pretty(&folder.summary()).unwrap();
    json.push('\n');
    assert!(json.contains("\"partial\": true"));
    std::fs::write(partial.join("summary.json"), json).unwrap();
    let e = merge_err(&out, &[s1, &partial]);
    assert!(
        e.contains(&format!(
            "shard {} (2/2) is partial: 3 of 4 missions",
            partial.display()
        )),
        "{e}"
    );

    // Another master seed.
    let other = scratch("other-seed");
    let sc = short_scenario();
    let seed = RunOptions {
        master_seed: sc.master_seed + 1,
        ..opts(&other, 4, (2, 2), false)
    };
    run(&sc, &seed).unwrap();
    let e = merge_err(&out, &[s1, &other]);
    assert!(e.contains("master seed"), "{e}");

    // Another N.
    let third = scratch("n3");
    run(&sc, &opts(&third, 4, (3, 3), false)).unwrap();
    let e = merge_err(&out, &[s1, s2, &third]);
    assert!(e.contains("shard count N"), "{e}");

    // Not a run folder at all.
    let e = merge_err(&out, &[s1, Path::new("/nonexistent/shard")]);
    assert!(e.contains("does not exist"), "{e}");
    assert!(
        !out.join("summary.json").exists(),
        "nothing written when refused"
    );
    for d in [&out, &partial, &other, &third] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn mcap_logs_are_linked_and_identical() {
    let sc = short_scenario();
    let root = scratch("mcap");
    let whole = root.join("whole");
    run(&sc, &opts(&whole, 2, (1, 1), true)).unwrap();
    let shards: Vec<PathBuf> = (1..=2).map(|k| root.join(format!("s{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        run(&sc, &opts(d, 2, (k as u64 + 1, 2), true)).unwrap();
    }
    let out = root.join("merged");
    let m = merge(&MergeOptions {
        out: out.clone(),
        shards,
        force: false,
    })
    .unwrap();
    assert_eq!(m.mcap_linked + m.mcap_copied, 4);
    for file in ["summary.json", "trials.csv"] {
        assert!(
            bytes(&out.join(file)) == bytes(&whole.join(file)),
            "{file} differs"
        );
    }
    for t in 0..2 {
        for c in ["normal", "aeps"] {
            let rel = format!("mcap/trial-{t:05}-{c}.mcap");
            assert!(
                bytes(&out.join(&rel)) == bytes(&whole.join(&rel)),
                "{rel} differs"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
