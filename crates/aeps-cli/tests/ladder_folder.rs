//! Every rung of the ladder and every AEPS variant goes through a run folder like the
//! default cases do: the same bytes on 1 and 2 threads, sharded and merged, and
//! resumed after a mission's outputs were lost; decisions.csv and candidates.csv
//! included.

use crate::common;

use aeps_cli::merge::{MergeOptions, merge};
use aeps_cli::run::{RunOptions, load_resume, resume, run, sha256_hex};
use aeps_sim::plan::Case;
use std::collections::BTreeMap;
use std::path::Path;

fn opts(out: &Path, threads: usize, shard: (u64, u64)) -> RunOptions {
    let sc = common::low_short();
    let mut cases = Case::ALL.to_vec();
    cases.sort();
    RunOptions {
        trials: 2,
        threads,
        cases,
        mcap: false,
        shard,
        ..RunOptions::new(&sc, "low-short.toml", out)
    }
}

/// sha256 of every file but run.json, by path relative to `dir`.
fn digests(dir: &Path) -> BTreeMap<String, String> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if p.file_name().is_some_and(|n| n != "run.json") {
                let rel = p.strip_prefix(root).unwrap().display().to_string();
                out.insert(rel, sha256_hex(&std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn fly(dir: &Path, threads: usize, shard: (u64, u64)) {
    run(&common::low_short(), &opts(dir, threads, shard)).unwrap();
}

#[test]
fn every_case_runs_merges_and_resumes_to_the_same_bytes() {
    let one = common::scratch("ladder", "one-thread");
    fly(&one, 1, (1, 1));
    let want = digests(&one);
    // Every case x 2 trials: a decision, a candidate and an encounter file each, the
    // three concatenations, summary.json and trials.csv.
    assert_eq!(want.len(), 3 * 2 * Case::ALL.len() + 5, "{:?}", want.keys());
    let decisions = std::fs::read_to_string(one.join("decisions.csv")).unwrap();
    let of = |case: Case| {
        decisions
            .lines()
            .filter(|l| l.split(',').nth(1) == Some(case.name()))
            .count()
    };
    assert_eq!(of(Case::Passive), 0, "the floor decides nothing");
    assert!(of(Case::AEPS) > 0, "aeps meets the short route's threats");
    // Every case meets the same world, passive included: each has encounters.
    let encounters = std::fs::read_to_string(one.join("encounters.csv")).unwrap();
    for case in Case::ALL {
        assert!(
            encounters
                .lines()
                .any(|l| l.split(',').nth(1) == Some(case.name())),
            "{} has no encounter",
            case.name()
        );
    }

    let two = common::scratch("ladder", "two-threads");
    fly(&two, 2, (1, 1));
    assert_eq!(digests(&two), want, "thread count changes no byte");

    let (s1, s2) = (
        common::scratch("ladder", "shard-1"),
        common::scratch("ladder", "shard-2"),
    );
    fly(&s1, 1, (1, 2));
    fly(&s2, 2, (2, 2));
    let merged = common::scratch("ladder", "merged");
    merge(&MergeOptions {
        out: merged.clone(),
        shards: vec![s2, s1],
        force: false,
    })
    .unwrap();
    assert_eq!(
        digests(&merged),
        want,
        "merged shards equal the unsharded run"
    );

    // Lose the last mission's row and its records, and the concatenations: resume flies
    // it again and the folder ends as before.
    let csv = std::fs::read_to_string(one.join("trials.csv")).unwrap();
    let mut lines: Vec<&str> = csv.lines().collect();
    lines.pop();
    std::fs::write(one.join("trials.csv"), lines.join("\n") + "\n").unwrap();
    for f in [
        "decisions.csv",
        "candidates.csv",
        "encounters.csv",
        "encounters/trial-00001-oracle.csv",
    ] {
        std::fs::remove_file(one.join(f)).unwrap();
    }
    let state = load_resume(&one, 1, aeps_cli::progress::ProgressMode::Off).unwrap();
    assert_eq!(state.done.len(), 2 * Case::ALL.len() - 1);
    resume(&state).unwrap();
    assert_eq!(digests(&one), want, "resumed equals uninterrupted");
}
