//! `aeps-cli merge`: join the folders of `run --shard K/N` into the folder an unsharded
//! run with the same seed and options would have written.
//!
//! A run folder is read back through [`read_run_folder`]: the header fields of its
//! `summary.json` ([`RunHeader`]) and every row of its `trials.csv`, parsed into the
//! [`MissionResult`] it was written from ([`parse_trials_csv`]). Floats in trials.csv
//! are written by `serde_json` in their shortest round-trip form, so parsing them gives
//! back the very same bits, and [`crate::run::summarize`] over the parsed rows gives the
//! same bytes as over the original results. [`read_run_folder`] proves it for every
//! folder it reads: it writes the rows back with [`crate::run::trials_csv`] and the
//! summary with [`crate::run::summarize`] and refuses the folder unless both equal the
//! files on disk.
//!
//! [`merge`] then checks that the shards belong together (same scenario, master seed,
//! trials, cases, ablation, predictor and N; every shard 1..=N exactly once; none
//! partial), writes `summary.json` and `trials.csv` of shard `1/1`, and hard-links (or,
//! across file systems, copies) the MCAP logs.

use crate::columns::{TrialRow, mcap_name, parse_trials_csv};
use crate::run::{
    RunOptions, SUMMARY_SCHEMA_VERSION, Summary, summarize, trials_csv, write_atomic,
};
use aeps_sim::mission::{Ablation, MissionResult};
use aeps_sim::plan::Case;
use aeps_sim::scenario::{Scenario, parse_scenario};
use aeps_sim::seeds::Seeds;
use anyhow::{Context, Result, anyhow, bail};
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The fields of a run folder's `summary.json` that say what was run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunHeader {
    /// Layout version of summary.json.
    pub schema_version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Master seed.
    pub master_seed: u64,
    /// Trials asked for (of the whole run, not of the shard).
    pub trials_requested: u64,
    /// Shard `(k, n)`, 1-based k.
    pub shard: (u64, u64),
    /// Missions finished.
    pub missions_done: usize,
    /// Missions planned in this folder.
    pub missions_planned: usize,
    /// True while missions are missing.
    pub partial: bool,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// Predictor of the AEPS case.
    pub predictor: String,
    /// Cases flown, in [`Case`] order.
    pub cases: Vec<Case>,
}

/// summary.json as far as [`RunHeader`] needs it (serde ignores the other fields).
#[derive(Deserialize)]
struct RawHeader {
    schema_version: u32,
    scenario: String,
    master_seed: u64,
    trials_requested: u64,
    shard: String,
    missions_done: usize,
    missions_planned: usize,
    partial: bool,
    ablation: Ablation,
    predictor: String,
    cases: BTreeMap<String, serde::de::IgnoredAny>,
}

/// A run folder read back: header, rows keyed like the run's own results.
#[derive(Clone, Debug)]
pub struct RunFolder {
    /// The folder.
    pub dir: PathBuf,
    /// What was run.
    pub header: RunHeader,
    /// Rows of trials.csv by `(trial, case)`.
    pub rows: BTreeMap<(u64, Case), TrialRow>,
}

impl RunFolder {
    /// The results, keyed as [`summarize`] takes them.
    #[must_use]
    pub fn results(&self) -> BTreeMap<(u64, Case), MissionResult> {
        self.rows
            .iter()
            .map(|(k, r)| (*k, r.result.clone()))
            .collect()
    }

    /// True when the rows name MCAP logs (the run was not `--no-mcap`). A folder
    /// without rows has none.
    #[must_use]
    pub fn has_mcap(&self) -> bool {
        self.rows.values().any(|r| !r.mcap.is_empty())
    }

    /// The folder's summary rebuilt from its rows (equal to its summary.json: see
    /// [`read_run_folder`]).
    ///
    /// # Errors
    /// Only if the built-in stand-in scenario fails to parse (a bug).
    pub fn summary(&self) -> Result<Summary> {
        let (sc, opts) = stand_in(&self.header, self.has_mcap())?;
        Ok(summarize(
            &sc,
            &opts,
            &self.results(),
            self.header.missions_planned,
            &self.header.predictor,
        ))
    }
}

fn parse_case(s: &str) -> Option<Case> {
    serde_json::from_value(serde_json::Value::String(s.to_string())).ok()
}

/// Parse `K/N` as summary.json writes it.
fn parse_shard_field(s: &str) -> Option<(u64, u64)> {
    let (k, n) = s.split_once('/')?;
    let (k, n): (u64, u64) = (k.parse().ok()?, n.parse().ok()?);
    (k >= 1 && k <= n).then_some((k, n))
}

/// Read the header fields of a `summary.json` text. `file` names it in errors.
pub fn parse_header(text: &str, file: &str) -> Result<RunHeader> {
    let raw: RawHeader = serde_json::from_str(text)
        .with_context(|| format!("{file}: not a summary.json written by `aeps-cli run`"))?;
    if raw.schema_version != SUMMARY_SCHEMA_VERSION {
        bail!(
            "{file}: schema_version {} is not the version this aeps-cli reads ({SUMMARY_SCHEMA_VERSION})",
            raw.schema_version
        );
    }
    let shard = parse_shard_field(&raw.shard)
        .ok_or_else(|| anyhow!("{file}: shard {:?} is not K/N with 1 <= K <= N", raw.shard))?;
    let mut cases = Vec::new();
    for name in raw.cases.keys() {
        cases.push(
            parse_case(name).ok_or_else(|| {
                anyhow!("{file}: unknown case {name:?} (expected normal or aeps)")
            })?,
        );
    }
    cases.sort();
    Ok(RunHeader {
        schema_version: raw.schema_version,
        scenario: raw.scenario,
        master_seed: raw.master_seed,
        trials_requested: raw.trials_requested,
        shard,
        missions_done: raw.missions_done,
        missions_planned: raw.missions_planned,
        partial: raw.partial,
        ablation: raw.ablation,
        predictor: raw.predictor,
        cases,
    })
}

/// A scenario and options that make [`summarize`] and [`trials_csv`] write what the
/// run described by `h` wrote. Both read only the scenario's name and master seed, and
/// the options' trials, cases, ablation, shard and MCAP flag.
fn stand_in(h: &RunHeader, mcap: bool) -> Result<(Scenario, RunOptions)> {
    let mut file = parse_scenario("name = \"merge\"\n", "<merge>")
        .context("the built-in minimal scenario")?
        .file()
        .clone();
    file.name = h.scenario.clone();
    file.master_seed = h.master_seed;
    let sc = aeps_sim::scenario::validate(file)
        .map_err(|e| anyhow::anyhow!("the run header's scenario name: {e}"))?;
    let opts = RunOptions {
        scenario_path: PathBuf::new(),
        trials: h.trials_requested,
        seed: None,
        threads: 1,
        out: PathBuf::new(),
        cases: h.cases.clone(),
        ablation: h.ablation,
        mcap,
        shard: h.shard,
        force: false,
        progress: false,
        model: None,
    };
    Ok((sc, opts))
}

fn summary_text(s: &Summary) -> Result<String> {
    let mut json = serde_json::to_string_pretty(s)?;
    json.push('\n');
    Ok(json)
}

fn read_text(path: &Path, what: &str) -> Result<String> {
    if !path.is_file() {
        bail!("{} is missing: {what}", path.display());
    }
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

/// Check that a trials.csv row belongs to a run of `trials` trials, shard `(k, n)`,
/// flying `cases` under `master_seed`; `at` names the row in the error.
pub(crate) fn check_row(
    r: &MissionResult,
    trials: u64,
    (k, n): (u64, u64),
    cases: &[Case],
    master_seed: u64,
    at: &str,
) -> Result<()> {
    if r.trial >= trials || r.trial % n != k - 1 {
        bail!("{at} does not belong to shard {k}/{n} of {trials} trials");
    }
    if !cases.contains(&r.case) {
        bail!("{at}: case {} was not flown in this run", r.case.name());
    }
    if r.seed != Seeds::new(master_seed).trial(r.trial).seed() {
        bail!(
            "{at}: seed {} is not the seed of this trial under master seed {master_seed}",
            r.seed
        );
    }
    Ok(())
}

/// Read a run folder (summary.json and trials.csv) and check it: every row belongs to
/// the folder's shard, trial and seed agree with the master seed, no `(trial, case)`
/// twice, as many rows as `missions_done`, and the rows written back give trials.csv
/// and summary.json byte for byte.
pub fn read_run_folder(dir: &Path) -> Result<RunFolder> {
    if !dir.is_dir() {
        bail!(
            "run folder {} does not exist (or is not a folder)",
            dir.display()
        );
    }
    let what = "is this the output folder of `aeps-cli run`?";
    let sum_path = dir.join("summary.json");
    let csv_path = dir.join("trials.csv");
    let sum_text = read_text(&sum_path, what)?;
    let csv_text = read_text(&csv_path, what)?;
    let header = parse_header(&sum_text, &sum_path.display().to_string())?;
    let csv_name = csv_path.display().to_string();
    let mut rows = BTreeMap::new();
    for row in parse_trials_csv(&csv_text, &csv_name)? {
        let r = &row.result;
        let at = format!("{csv_name}: trial {} ({})", r.trial, r.case.name());
        check_row(
            r,
            header.trials_requested,
            header.shard,
            &header.cases,
            header.master_seed,
            &at,
        )?;
        if !row.mcap.is_empty() && row.mcap != mcap_name(r.trial, r.case) {
            bail!(
                "{at}: mcap {:?}, expected {:?}",
                row.mcap,
                mcap_name(r.trial, r.case)
            );
        }
        if rows.insert((r.trial, r.case), row).is_some() {
            bail!("{at} appears twice");
        }
    }
    if rows.len() != header.missions_done {
        bail!(
            "{}: missions_done is {} but {} holds {} rows (was the run killed between writing the two?)",
            sum_path.display(),
            header.missions_done,
            csv_name,
            rows.len()
        );
    }
    let folder = RunFolder {
        dir: dir.to_path_buf(),
        header,
        rows,
    };
    let with_mcap: BTreeSet<bool> = folder.rows.values().map(|r| !r.mcap.is_empty()).collect();
    if with_mcap.len() > 1 {
        bail!("{csv_name}: some rows name an MCAP log and some do not");
    }
    let (sc, opts) = stand_in(&folder.header, folder.has_mcap())?;
    if trials_csv(&sc, &opts, &folder.results()) != csv_text {
        bail!(
            "{csv_name}: written back, the rows differ from the file (edited by hand, or from another aeps-cli version?)"
        );
    }
    if summary_text(&folder.summary()?)? != sum_text {
        bail!(
            "{}: does not match the rows of {csv_name} (edited by hand, or from another aeps-cli version?)",
            sum_path.display()
        );
    }
    Ok(folder)
}

/// Options of [`merge`].
#[derive(Clone, Debug)]
pub struct MergeOptions {
    /// Folder to write.
    pub out: PathBuf,
    /// Shard folders, in any order.
    pub shards: Vec<PathBuf>,
    /// Write into a non-empty output folder.
    pub force: bool,
}

/// How [`merge`] went.
#[derive(Clone, Debug)]
pub struct MergeOutcome {
    /// The merged summary (as written to summary.json).
    pub summary: Summary,
    /// MCAP logs hard-linked.
    pub mcap_linked: usize,
    /// MCAP logs copied (hard links failed, e.g. across file systems).
    pub mcap_copied: usize,
}

/// Check that the shards belong together and are complete, and return them by k.
fn check_shards(folders: Vec<RunFolder>) -> Result<BTreeMap<u64, RunFolder>> {
    let Some(first) = folders.first() else {
        bail!("no shard folders given");
    };
    let f0 = first.dir.display().to_string();
    let h0 = first.header.clone();
    for f in &folders {
        let h = &f.header;
        let d = f.dir.display();
        if h.partial {
            bail!(
                "shard {d} ({}/{}) is partial: {} of {} missions finished; finish it (rerun that shard) before merging",
                h.shard.0,
                h.shard.1,
                h.missions_done,
                h.missions_planned
            );
        }
        let differ = |what: &str, a: String, b: String| {
            anyhow!("shards of different runs: {f0} has {what} {a}, {d} has {b}")
        };
        if h.scenario != h0.scenario {
            return Err(differ(
                "scenario",
                format!("{:?}", h0.scenario),
                format!("{:?}", h.scenario),
            ));
        }
        if h.master_seed != h0.master_seed {
            return Err(differ(
                "master seed",
                h0.master_seed.to_string(),
                h.master_seed.to_string(),
            ));
        }
        if h.shard.1 != h0.shard.1 {
            return Err(differ(
                "shard count N",
                h0.shard.1.to_string(),
                h.shard.1.to_string(),
            ));
        }
        if h.trials_requested != h0.trials_requested {
            return Err(differ(
                "trials",
                h0.trials_requested.to_string(),
                h.trials_requested.to_string(),
            ));
        }
        if h.cases != h0.cases {
            let names = |c: &[Case]| c.iter().map(|c| c.name()).collect::<Vec<_>>().join("+");
            return Err(differ("cases", names(&h0.cases), names(&h.cases)));
        }
        if h.ablation != h0.ablation {
            return Err(differ(
                "ablation",
                h0.ablation.to_string(),
                h.ablation.to_string(),
            ));
        }
        if h.predictor != h0.predictor {
            return Err(differ(
                "predictor",
                h0.predictor.clone(),
                h.predictor.clone(),
            ));
        }
        if f.has_mcap() != first.has_mcap() && !f.rows.is_empty() && !first.rows.is_empty() {
            return Err(differ(
                "MCAP logs",
                if first.has_mcap() {
                    "on"
                } else {
                    "off (--no-mcap)"
                }
                .into(),
                if f.has_mcap() {
                    "on"
                } else {
                    "off (--no-mcap)"
                }
                .into(),
            ));
        }
    }
    let n = h0.shard.1;
    let mut by_k: BTreeMap<u64, RunFolder> = BTreeMap::new();
    for f in folders {
        let k = f.header.shard.0;
        if let Some(prev) = by_k.get(&k) {
            bail!(
                "shard {k}/{n} given twice: {} and {}",
                prev.dir.display(),
                f.dir.display()
            );
        }
        by_k.insert(k, f);
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| !by_k.contains_key(k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "missing shard{} {} of {} (have {})",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            h0.scenario,
            by_k.keys()
                .map(|k| format!("{k}/{n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(by_k)
}

fn link_or_copy(from: &Path, to: &Path) -> Result<bool> {
    if to.exists() {
        std::fs::remove_file(to).with_context(|| format!("cannot replace {}", to.display()))?;
    }
    if std::fs::hard_link(from, to).is_ok() {
        return Ok(true);
    }
    std::fs::copy(from, to)
        .with_context(|| format!("cannot copy {} to {}", from.display(), to.display()))?;
    Ok(false)
}

/// Merge complete shards into `opts.out`: summary.json and trials.csv as the unsharded
/// run writes them, the MCAP logs hard-linked or copied, and a run.json naming the
/// shards (not reproducible, like any run.json).
pub fn merge(opts: &MergeOptions) -> Result<MergeOutcome> {
    let folders = opts
        .shards
        .iter()
        .map(|d| read_run_folder(d).with_context(|| format!("shard {}", d.display())))
        .collect::<Result<Vec<_>>>()?;
    let by_k = check_shards(folders)?;
    let Some(first) = by_k.values().next() else {
        bail!("no shard folders given")
    };
    let mut header = first.header.clone();
    let mcap = by_k.values().any(RunFolder::has_mcap);

    let mut rows: BTreeMap<(u64, Case), TrialRow> = BTreeMap::new();
    for f in by_k.values() {
        rows.extend(f.rows.iter().map(|(k, r)| (*k, r.clone())));
    }
    let planned = usize::try_from(header.trials_requested)
        .unwrap_or(usize::MAX)
        .saturating_mul(header.cases.len());
    if rows.len() != planned {
        bail!(
            "the shards hold {} missions, an unsharded run of {} trials x {} cases holds {planned}",
            rows.len(),
            header.trials_requested,
            header.cases.len()
        );
    }
    let mut sources = Vec::new();
    for f in by_k.values() {
        for r in f.rows.values().filter(|r| !r.mcap.is_empty()) {
            let src = f.dir.join(&r.mcap);
            if !src.is_file() {
                bail!(
                    "shard {}: {} (listed in its trials.csv) is missing",
                    f.dir.display(),
                    src.display()
                );
            }
            sources.push((src, r.mcap.clone()));
        }
    }

    prepare_out(&opts.out, opts.force, &opts.shards)?;
    let (mut mcap_linked, mut mcap_copied) = (0, 0);
    if mcap {
        std::fs::create_dir_all(opts.out.join("mcap"))
            .with_context(|| format!("cannot create {}/mcap", opts.out.display()))?;
        for (src, rel) in &sources {
            if link_or_copy(src, &opts.out.join(rel))? {
                mcap_linked += 1;
            } else {
                mcap_copied += 1;
            }
        }
    }

    header.shard = (1, 1);
    header.missions_done = rows.len();
    header.missions_planned = planned;
    header.partial = false;
    let merged = RunFolder {
        dir: opts.out.clone(),
        header,
        rows,
    };
    let (sc, run_opts) = stand_in(&merged.header, mcap)?;
    let summary = merged.summary()?;
    write_atomic(
        &opts.out.join("summary.json"),
        summary_text(&summary)?.as_bytes(),
    )?;
    write_atomic(
        &opts.out.join("trials.csv"),
        trials_csv(&sc, &run_opts, &merged.results()).as_bytes(),
    )?;
    let run_json = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "merged_from": by_k.values().map(|f| serde_json::json!({
            "shard": format!("{}/{}", f.header.shard.0, f.header.shard.1),
            "folder": f.dir.display().to_string(),
            "run": std::fs::read_to_string(f.dir.join("run.json")).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok()),
        })).collect::<Vec<_>>(),
        "missions": merged.rows.len(),
        "mcap_linked": mcap_linked,
        "mcap_copied": mcap_copied,
    });
    write_atomic(
        &opts.out.join("run.json"),
        serde_json::to_string_pretty(&run_json)?.as_bytes(),
    )?;
    Ok(MergeOutcome {
        summary,
        mcap_linked,
        mcap_copied,
    })
}

fn prepare_out(out: &Path, force: bool, shards: &[PathBuf]) -> Result<()> {
    if out.exists() {
        let canon = out
            .canonicalize()
            .with_context(|| format!("cannot read {}", out.display()))?;
        for s in shards {
            if s.canonicalize().is_ok_and(|c| c == canon) {
                bail!(
                    "output folder {} is one of the shards; choose another folder",
                    out.display()
                );
            }
        }
        let non_empty = std::fs::read_dir(out)
            .with_context(|| format!("cannot read {}", out.display()))?
            .next()
            .is_some();
        if non_empty && !force {
            bail!(
                "output folder {} is not empty: pass --force to overwrite it, or choose another",
                out.display()
            );
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_field() {
        assert_eq!(parse_shard_field("2/4"), Some((2, 4)));
        assert_eq!(parse_shard_field("0/4"), None);
        assert_eq!(parse_shard_field("5/4"), None);
    }
}
