//! `aeps-cli sweep`: a parameter grid over one scenario, run locally or as a job array
//! on a batch scheduler.
//!
//! `--set FIELD=V1,V2,...` names a field exactly as the scenario TOML does (dotted:
//! `world.vehicle_count`, `power.battery.capacity_mah`); several `--set`s span their
//! cartesian product, the first varying slowest. Each variant is the base scenario's
//! text with only those values replaced ([`toml_edit`] keeps every comment), checked by
//! the scenario loader before anything runs, and written to
//! `DIR/variants/<label>/scenario.toml`. No variant may change `master_seed`, so all of
//! them fly the same trial seeds: the variants are paired, like the two cases of a run.
//!
//! A sweep folder holds:
//!
//! ```text
//! DIR/sweep.json                         the grid and the run options (the manifest)
//! DIR/variants/<label>/scenario.toml     one scenario per variant
//! DIR/<label>/                           each variant's run folder (as `aeps-cli run` writes it)
//! DIR/sweep.csv                          one row per variant: key metrics, AEPS vs normal
//! DIR/slurm/aeps-sweep.sbatch            with --emit slurm: the job-array script
//! DIR/shards/<label>/<k>/                with --emit slurm: shard k of each variant
//! ```
//!
//! Locally ([`run_local`]) every variant is run whole through [`crate::run::run`]. With
//! `--emit slurm` ([`emit_slurm`]) nothing runs: the script runs one `aeps-cli run
//! --shard k/N` per array task and a dependent job merges each variant's shards with
//! `aeps-cli merge` and writes the table with `aeps-cli sweep --collect DIR`
//! ([`collect`]). Merged shards equal the unsharded run byte for byte (see
//! [`crate::merge`]), so both ways give the same files, `run.json` (wall clock) aside.

use crate::csv;
use crate::run::{RunOptions, run};
use crate::run_folder::{read_run_folder, write_atomic};
use crate::summary::Summary;
use aeps_sim::mission::Ablation;
use aeps_sim::scenario::{Scenario, ScenarioError, load_scenario, parse_scenario};
use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use toml_edit::{DocumentMut, Item, Table, TableLike, Value};

/// Version of the sweep.json layout.
pub const SWEEP_VERSION: u32 = 1;

/// Most variants one sweep may expand to.
pub const MAX_VARIANTS: usize = 10_000;

/// The documented job-array script; [`slurm_script`] fills in its `#SBATCH` lines and
/// its configuration block.
pub const SLURM_TEMPLATE: &str = include_str!("../../../deploy/slurm/aeps-sweep.sbatch");

/// First line of the configuration block of [`SLURM_TEMPLATE`].
pub const CONFIG_BEGIN: &str = "# >>> configuration";
/// Last line of the configuration block of [`SLURM_TEMPLATE`].
pub const CONFIG_END: &str = "# <<< configuration";

/// Where a sweep is written for a scheduler instead of being run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// A Slurm job array (one task per variant and shard) and a dependent merge job.
    Slurm,
}

/// One `--set FIELD=V1,V2,...` argument.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SetArg {
    /// The argument as given.
    pub raw: String,
    /// Dotted field path, e.g. `world.vehicle_count`.
    pub field: String,
    /// Each value's text, trimmed (a TOML value; a bare word is a string).
    pub values: Vec<String>,
}

const VALUES_HELP: &str =
    "values are TOML: 10, 2.5, true, \"text\" (or a bare word), [2.0, 0.0, 0.0]";

impl SetArg {
    /// Parse `FIELD=V1,V2,...`. Commas inside `[...]`, `{...}` or quotes belong to
    /// the value (`wind.mean_mps=[2,0,0],[4,0,0]` is two values).
    pub fn parse(raw: &str) -> Result<SetArg> {
        let usage = "expected FIELD=V1,V2,... with FIELD as the scenario names it, e.g. --set world.vehicle_count=10,20";
        let Some((field, values)) = raw.split_once('=') else {
            bail!("--set {raw}: no `=`; {usage}");
        };
        let field = field.trim();
        if field.is_empty() {
            bail!("--set {raw}: no field before `=`; {usage}");
        }
        if let Some(bad) = field.split('.').find(|p| {
            p.is_empty()
                || !p
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        }) {
            bail!(
                "--set {raw}: {field:?} is not a dotted field path (part {bad:?}); {usage} (`aeps-cli schema` lists every field)"
            );
        }
        let values = split_values(values).map_err(|e| anyhow!("--set {raw}: {e}; {usage}"))?;
        if values.is_empty() {
            bail!("--set {raw}: no values after `=`; {usage}");
        }
        if let Some(i) = values.iter().position(String::is_empty) {
            bail!(
                "--set {raw}: value {} is empty (two commas in a row, or a trailing comma?); {usage}",
                i + 1
            );
        }
        for (i, v) in values.iter().enumerate() {
            if values[..i].contains(v) {
                bail!("--set {raw}: value {v} is given twice; each variant must differ");
            }
        }
        Ok(SetArg {
            raw: raw.to_string(),
            field: field.to_string(),
            values,
        })
    }
}

/// Split at the commas outside brackets, braces and quotes.
fn split_values(s: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in s.chars() {
        if let Some(q) = quote {
            cur.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' && q == '"' {
                escaped = true;
            } else if c == q {
                quote = None;
            }
            continue;
        }
        match c {
            '"' | '\'' => quote = Some(c),
            '[' | '{' => depth += 1,
            ']' | '}' => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("unbalanced `{c}`"));
                }
            }
            ',' if depth == 0 => {
                out.push(cur.trim().to_string());
                cur.clear();
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    if quote.is_some() {
        return Err("a quoted value is not closed".into());
    }
    if depth != 0 {
        return Err("a `[` or `{` is not closed".into());
    }
    if !(out.is_empty() && cur.trim().is_empty()) {
        out.push(cur.trim().to_string());
    }
    Ok(out)
}

/// The TOML value of a `--set` value's text: a TOML literal, or else a bare string.
fn toml_value(text: &str) -> Value {
    text.parse::<Value>().unwrap_or_else(|_| Value::from(text))
}

/// One variant of a grid.
#[derive(Clone, Debug)]
pub struct Variant {
    /// 0-based position in the grid.
    pub index: usize,
    /// Folder name: `<index>-<field>=<value>+...`.
    pub label: String,
    /// `(field, value)` in `--set` order, values as TOML writes them.
    pub assignments: Vec<(String, String)>,
    /// The scenario file's text.
    pub text: String,
    /// The validated scenario.
    pub scenario: Scenario,
}

/// A base scenario and the variants of its grid, all validated.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The base scenario file as given.
    pub base_path: PathBuf,
    /// The base scenario.
    pub base: Scenario,
    /// The `--set` arguments.
    pub sets: Vec<SetArg>,
    /// Every variant, in grid order (the first `--set` varies slowest).
    pub variants: Vec<Variant>,
}

/// Put `value` at the dotted `path` of `doc`, keeping the old value's comment.
fn set_path(doc: &mut DocumentMut, path: &str, value: Value) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    let Some((last, parents)) = parts.split_last() else {
        return Err("empty field path".into());
    };
    let mut cur: &mut dyn TableLike = doc.as_table_mut();
    for (i, part) in parents.iter().enumerate() {
        if !cur.contains_key(part) {
            let mut t = Table::new();
            t.set_implicit(true);
            cur.insert(part, Item::Table(t));
        }
        let here = parts[..=i].join(".");
        cur = match cur.get_mut(part) {
            Some(item) => item.as_table_like_mut().ok_or_else(|| {
                format!("{here} is a value, not a section: it has no field {last}")
            })?,
            None => return Err(format!("cannot create section {here}")),
        };
    }
    match cur.get_mut(last) {
        Some(item) if item.is_table_like() => Err(format!(
            "{path} is a section, not a value: set one of its fields (e.g. {path}.<field>=...)"
        )),
        Some(item) => {
            let decor = item.as_value().map(|v| v.decor().clone());
            let mut value = value;
            if let Some(d) = decor {
                *value.decor_mut() = d;
            }
            *item = Item::Value(value);
            Ok(())
        }
        None => {
            cur.insert(last, Item::Value(value));
            Ok(())
        }
    }
}

/// Keep a value's text to letters, digits, `.` and `-` for a folder name.
fn label_part(value: &str) -> String {
    let v = value.trim_matches(|c| c == '"' || c == '\'');
    v.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The fix for a loader error on `--set`, and whether it was a misspelled field.
/// `valid` tells whether a corrected field path, with the first value, is accepted.
fn fix_for(set: &SetArg, e: &ScenarioError, valid: &dyn Fn(&str) -> bool) -> (bool, String) {
    if let Some(rest) = e.reason.strip_prefix("unknown field `") {
        let bad = rest.split('`').next().unwrap_or("");
        let parts: Vec<&str> = set.field.split('.').collect();
        if let Some(pos) = parts.iter().position(|p| *p == bad) {
            let suggestion = e
                .reason
                .split("did you mean `")
                .nth(1)
                .and_then(|s| s.split('`').next());
            let fixed = suggestion.map(|good| {
                let mut fixed = parts.clone();
                fixed[pos] = good;
                fixed.join(".")
            });
            let fix = match fixed {
                Some(f) if valid(&f) => {
                    let values = set.raw.split_once('=').map_or("", |(_, v)| v);
                    format!("--set {f}={values} (`aeps-cli schema` lists every field)")
                }
                _ => "name a field of the scenario format (`aeps-cli schema` lists every field)"
                    .to_string(),
            };
            return (true, fix);
        }
    }
    (
        false,
        format!(
            "give {} values the scenario accepts (the message says which); {VALUES_HELP}",
            set.field
        ),
    )
}

fn at(e: &ScenarioError) -> String {
    let mut s = e.file.clone();
    if e.line > 0 {
        s.push_str(&format!(":{}:{}", e.line, e.column));
    }
    if e.path.is_empty() {
        format!("{s}: {}", e.reason)
    } else {
        format!("{s}: {}: {}", e.path, e.reason)
    }
}

/// Expand the grid of `sets` over the scenario at `base_path` and validate every
/// variant with the scenario loader. `variants_dir` is where the variants will be
/// written (named in errors). Nothing is written.
pub fn expand(base_path: &Path, sets: &[SetArg], variants_dir: &Path) -> Result<Grid> {
    let base = load_scenario(base_path).map_err(|e| anyhow!("{e}"))?;
    let src = std::fs::read_to_string(base_path)
        .with_context(|| format!("cannot read {}", base_path.display()))?;
    let doc: DocumentMut = src
        .parse()
        .map_err(|e| anyhow!("{}: {e}", base_path.display()))?;
    if sets.is_empty() {
        bail!("no --set given: a sweep needs at least one, e.g. --set world.vehicle_count=10,20");
    }
    for (i, s) in sets.iter().enumerate() {
        if s.field == "master_seed" {
            bail!(
                "--set {}: a sweep keeps the master seed, so that its variants are paired; fix: sweep the other fields, and run a separate sweep (or `run --seed`) per seed",
                s.raw
            );
        }
        if let Some(prev) = sets[..i].iter().find(|p| {
            p.field == s.field
                || p.field.starts_with(&format!("{}.", s.field))
                || s.field.starts_with(&format!("{}.", p.field))
        }) {
            bail!(
                "--set {} and --set {} set the same field; fix: give all of its values in one --set",
                prev.raw,
                s.raw
            );
        }
    }
    let mut count: usize = 1;
    for s in sets {
        count = count
            .checked_mul(s.values.len())
            .filter(|c| *c <= MAX_VARIANTS)
            .ok_or_else(|| {
                anyhow!(
                    "the grid has more than {MAX_VARIANTS} variants; fix: fewer --set values, or split the sweep"
                )
            })?;
    }
    let base_name = base_path.display().to_string();
    // Each value alone first, so that an error names the --set that caused it.
    for s in sets {
        for v in &s.values {
            let mut d = doc.clone();
            let value = toml_value(v);
            let shown = value.to_string();
            set_path(&mut d, &s.field, value).map_err(|e| {
                anyhow!(
                    "--set {}: {e}; fix: name a value field of the scenario (`aeps-cli schema` lists them)",
                    s.raw
                )
            })?;
            let file = format!("{base_name} (with {} = {shown})", s.field);
            if let Err(e) = parse_scenario(&d.to_string(), &file) {
                let valid = |field: &str| {
                    let mut d = doc.clone();
                    set_path(&mut d, field, toml_value(v)).is_ok()
                        && parse_scenario(&d.to_string(), &file).is_ok()
                };
                let (typo, fix) = fix_for(s, &e, &valid);
                let what = if typo {
                    format!("field {} is not in the scenario format", s.field)
                } else {
                    format!("{} = {shown} is refused", s.field)
                };
                bail!("--set {}: {what}\n  {}\n  fix: {fix}", s.raw, at(&e));
            }
        }
    }
    let width = (count.saturating_sub(1)).to_string().len().max(3);
    let mut variants = Vec::with_capacity(count);
    let mut idx = vec![0usize; sets.len()];
    for index in 0..count {
        let mut d = doc.clone();
        let mut assignments = Vec::new();
        for (s, &i) in sets.iter().zip(&idx) {
            let text = s.values.get(i).map_or("", String::as_str);
            let value = toml_value(text);
            assignments.push((s.field.clone(), value.to_string()));
            set_path(&mut d, &s.field, value).map_err(|e| anyhow!("--set {}: {e}", s.raw))?;
        }
        let mut label = format!(
            "{index:0width$}-{}",
            sets.iter()
                .zip(&idx)
                .map(|(s, &i)| format!(
                    "{}={}",
                    s.field,
                    label_part(s.values.get(i).map_or("", String::as_str))
                ))
                .collect::<Vec<_>>()
                .join("+")
        );
        label.truncate(120);
        let mut text = format!(
            "# Sweep variant {index} of {count}, written by `aeps-cli sweep`: {base_name} with\n"
        );
        for (f, v) in &assignments {
            text.push_str(&format!("#   {f} = {v}\n"));
        }
        text.push_str(
            "# Every variant keeps the base scenario's master seed: the variants are paired.\n\n",
        );
        text.push_str(&d.to_string());
        let file = variants_dir.join(&label).join("scenario.toml");
        let scenario = parse_scenario(&text, &file.display().to_string()).map_err(|e| {
            anyhow!(
                "variant {index} ({}) is refused\n  {}\n  fix: leave this combination out (sweep the fields separately, or change the value lists)",
                assignments
                    .iter()
                    .map(|(f, v)| format!("{f} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                at(&e)
            )
        })?;
        if scenario.master_seed != base.master_seed {
            bail!("variant {index}: master seed changed (a bug)");
        }
        variants.push(Variant {
            index,
            label,
            assignments,
            text,
            scenario,
        });
        for i in (0..sets.len()).rev() {
            idx[i] += 1;
            if idx[i] < sets[i].values.len() {
                break;
            }
            idx[i] = 0;
        }
    }
    Ok(Grid {
        base_path: base_path.to_path_buf(),
        base,
        sets: sets.to_vec(),
        variants,
    })
}

/// One `--set` as sweep.json records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestSet {
    /// Dotted field.
    pub field: String,
    /// Values as given.
    pub values: Vec<String>,
}

/// One variant as sweep.json records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestVariant {
    /// 0-based grid position.
    pub index: usize,
    /// Folder name of the variant (its run folder is `DIR/<label>`).
    pub label: String,
    /// Its scenario file, relative to the sweep folder.
    pub scenario: String,
    /// `[field, value]` pairs in `--set` order.
    pub set: Vec<(String, String)>,
}

/// sweep.json: what was swept and how each variant is run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Layout version ([`SWEEP_VERSION`]).
    pub sweep_version: u32,
    /// The base scenario file as given.
    pub base_scenario: String,
    /// The scenario's name (every variant keeps it).
    pub scenario: String,
    /// The master seed every variant keeps.
    pub master_seed: u64,
    /// Paired trials per variant.
    pub trials: u64,
    /// The arguments of `aeps-cli run` besides the scenario, trials, shard, output
    /// folder and threads (predictor, ablation, MCAP).
    pub run_args: Vec<String>,
    /// The grid.
    pub sets: Vec<ManifestSet>,
    /// Every variant.
    pub variants: Vec<ManifestVariant>,
}

/// Options of a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Base scenario file.
    pub scenario: PathBuf,
    /// The `--set` arguments.
    pub sets: Vec<SetArg>,
    /// Paired trials per variant.
    pub trials: u64,
    /// Sweep folder (default `runs/sweep-<scenario name>`).
    pub out: Option<PathBuf>,
    /// Worker threads of each run.
    pub threads: usize,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// Write MCAP logs.
    pub mcap: bool,
    /// Learned predictor (None: physics), as `run` takes it.
    pub model: Option<PathBuf>,
    /// Write into a non-empty sweep folder.
    pub force: bool,
    /// Progress bars (on a terminal).
    pub progress: bool,
}

/// A sweep whose variants and manifest are written.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The sweep folder.
    pub dir: PathBuf,
    /// The grid.
    pub grid: Grid,
    /// What sweep.json holds.
    pub manifest: Manifest,
}

fn path_str(p: &Path, what: &str) -> Result<String> {
    p.to_str()
        .map(str::to_string)
        .ok_or_else(|| anyhow!("{what} {} is not valid UTF-8", p.display()))
}

/// The `aeps-cli run` arguments for these options, besides scenario, trials, shard,
/// output folder and threads.
pub fn run_args(opts: &SweepOptions) -> Result<Vec<String>> {
    let mut a = Vec::new();
    match &opts.model {
        None => a.extend(["--predictor".to_string(), "physics".to_string()]),
        Some(m) => a.extend(["--model".to_string(), path_str(m, "model path")?]),
    }
    if opts.ablation != Ablation::None {
        let name = opts.ablation.name().to_string();
        a.extend(["--ablation".to_string(), name]);
    }
    if !opts.mcap {
        a.push("--no-mcap".to_string());
    }
    Ok(a)
}

fn prepare_dir(dir: &Path, force: bool) -> Result<()> {
    if dir.exists() {
        let non_empty = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read {}", dir.display()))?
            .next()
            .is_some();
        if non_empty && !force {
            bail!(
                "sweep folder {} is not empty: pass --force to overwrite it, or choose another with --out",
                dir.display()
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

/// Expand and validate the grid, then write every variant's scenario and sweep.json.
/// Nothing is written unless every variant is valid.
pub fn prepare(opts: &SweepOptions) -> Result<Prepared> {
    let base = load_scenario(&opts.scenario).map_err(|e| anyhow!("{e}"))?;
    let dir = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", base.name)));
    let grid = expand(&opts.scenario, &opts.sets, &dir.join("variants"))?;
    let manifest = Manifest {
        sweep_version: SWEEP_VERSION,
        base_scenario: path_str(&opts.scenario, "scenario path")?,
        scenario: grid.base.name.clone(),
        master_seed: grid.base.master_seed,
        trials: opts.trials,
        run_args: run_args(opts)?,
        sets: grid
            .sets
            .iter()
            .map(|s| ManifestSet {
                field: s.field.clone(),
                values: s.values.clone(),
            })
            .collect(),
        variants: grid
            .variants
            .iter()
            .map(|v| ManifestVariant {
                index: v.index,
                label: v.label.clone(),
                scenario: format!("variants/{}/scenario.toml", v.label),
                set: v.assignments.clone(),
            })
            .collect(),
    };
    prepare_dir(&dir, opts.force)?;
    for v in &grid.variants {
        let d = dir.join("variants").join(&v.label);
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        write_atomic(&d.join("scenario.toml"), v.text.as_bytes())?;
    }
    let mut json = serde_json::to_string_pretty(&manifest)?;
    json.push('\n');
    write_atomic(&dir.join("sweep.json"), json.as_bytes())?;
    Ok(Prepared {
        dir,
        grid,
        manifest,
    })
}

/// How a local sweep ended.
#[derive(Clone, Debug)]
pub enum LocalOutcome {
    /// Every variant ran; the table is written.
    Done(SweepTable),
    /// SIGINT / SIGTERM: the variant that was running is partial, later ones did not start.
    Interrupted {
        /// The partial variant's label.
        label: String,
        /// Its partial summary.
        summary: Box<Summary>,
    },
}

/// Run every variant whole, one after another (each on `opts.threads` threads), into
/// `DIR/<label>/`, then write and return the sweep table ([`collect`]).
pub fn run_local(p: &Prepared, opts: &SweepOptions) -> Result<LocalOutcome> {
    let n = p.grid.variants.len();
    for v in &p.grid.variants {
        let path = p.dir.join("variants").join(&v.label).join("scenario.toml");
        // Load back what was written, as `aeps-cli run` on the file does.
        let sc = load_scenario(&path).map_err(|e| anyhow!("{e}"))?;
        let ro = RunOptions {
            trials: opts.trials,
            threads: opts.threads,
            ablation: opts.ablation,
            mcap: opts.mcap,
            force: opts.force,
            progress: opts.progress,
            model: opts.model.clone(),
            ..RunOptions::new(&sc, &path, p.dir.join(&v.label))
        };
        eprintln!(
            "variant {}/{n} {}: {} paired trials",
            v.index + 1,
            v.label,
            opts.trials
        );
        let summary = run(&sc, &ro).with_context(|| format!("variant {}", v.label))?;
        if summary.partial {
            return Ok(LocalOutcome::Interrupted {
                label: v.label.clone(),
                summary: Box::new(summary),
            });
        }
    }
    Ok(LocalOutcome::Done(collect(&p.dir)?))
}

/// Read a sweep folder's sweep.json.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {}: is {} a folder written by `aeps-cli sweep`?",
            path.display(),
            dir.display()
        )
    })?;
    let m: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a sweep.json of this aeps-cli", path.display()))?;
    if m.sweep_version != SWEEP_VERSION {
        bail!(
            "{}: sweep_version {} is not the version this aeps-cli reads ({SWEEP_VERSION})",
            path.display(),
            m.sweep_version
        );
    }
    Ok(m)
}

/// The metrics of the sweep table and CSV, with their short names.
pub const TABLE_METRICS: [(&str, &str); 7] = [
    ("safety", "safety_min_m"),
    ("dynamic safety", "safety_dynamic_m"),
    ("complexity", "curvature_mean_per_m"),
    ("agility", "agility"),
    ("power peak", "power_peak_w"),
    ("duration", "duration_s"),
    ("duration ok", "duration_success_s"),
];

/// The sweep-level table.
#[derive(Clone, Debug)]
pub struct SweepTable {
    /// sweep.json.
    pub manifest: Manifest,
    /// Each variant's summary, in grid order.
    pub summaries: Vec<Summary>,
    /// sweep.csv.
    pub csv: String,
    /// The printed table.
    pub text: String,
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1}%", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// sweep.csv of the summaries: one row per variant.
#[must_use]
pub fn sweep_csv(m: &Manifest, summaries: &[Summary]) -> String {
    let mut head: Vec<String> = vec!["variant".into(), "dir".into()];
    head.extend(m.sets.iter().map(|s| s.field.clone()));
    head.extend(["trials".into(), "missions".into()]);
    for c in ["normal", "aeps"] {
        head.push(format!("{c}_success_rate"));
    }
    for (_, metric) in TABLE_METRICS {
        head.push(format!("normal_{metric}"));
        head.push(format!("aeps_{metric}"));
        head.push(format!("change_{metric}"));
        head.push(format!("change_{metric}_ci_low"));
        head.push(format!("change_{metric}_ci_high"));
    }
    let mut out = head
        .iter()
        .map(|h| csv::field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for (v, s) in m.variants.iter().zip(summaries) {
        let mut row = vec![v.index.to_string(), csv::field(&v.label)];
        row.extend(v.set.iter().map(|(_, val)| csv::field(val)));
        row.push(s.trials_requested.to_string());
        row.push(s.missions_done.to_string());
        for c in ["normal", "aeps"] {
            row.push(
                s.cases
                    .get(c)
                    .map_or(String::new(), |x| num(x.success.rate)),
            );
        }
        for (_, metric) in TABLE_METRICS {
            for c in ["normal", "aeps"] {
                row.push(
                    s.cases
                        .get(c)
                        .and_then(|x| x.metrics.get(metric))
                        .map_or(String::new(), |e| num(e.mean)),
                );
            }
            match s.relative_change.get(metric) {
                Some(r) => row.extend([num(r.change), num(r.ci_low), num(r.ci_high)]),
                None => row.extend([String::new(), String::new(), String::new()]),
            }
        }
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// The printed sweep table.
#[must_use]
pub fn sweep_text(m: &Manifest, summaries: &[Summary], dir: &Path) -> String {
    let shown = [
        "safety_min_m",
        "curvature_mean_per_m",
        "agility",
        "duration_s",
    ];
    let mut head: Vec<String> = vec!["#".into()];
    head.extend(m.sets.iter().map(|s| s.field.clone()));
    head.extend(["success N".into(), "success A".into()]);
    for metric in shown {
        let short = TABLE_METRICS
            .iter()
            .find(|(_, x)| *x == metric)
            .map_or(metric, |(s, _)| s);
        head.push(format!("{short} A vs N [95% CI]"));
    }
    let mut rows = vec![head];
    for (v, s) in m.variants.iter().zip(summaries) {
        let mut row = vec![v.index.to_string()];
        row.extend(v.set.iter().map(|(_, val)| val.clone()));
        for c in ["normal", "aeps"] {
            row.push(
                s.cases
                    .get(c)
                    .map_or("-".into(), |x| format!("{}/{}", x.success.k, x.success.n)),
            );
        }
        for metric in shown {
            row.push(s.relative_change.get(metric).map_or("-".into(), |r| {
                format!("{} [{}, {}]", pct(r.change), pct(r.ci_low), pct(r.ci_high))
            }));
        }
        rows.push(row);
    }
    let cols = rows.first().map_or(0, Vec::len);
    let widths: Vec<usize> = (0..cols)
        .map(|i| {
            rows.iter()
                .map(|r| r.get(i).map_or(0, |c| c.chars().count()))
                .max()
                .unwrap_or(0)
        })
        .collect();
    let predictor = summaries.first().map_or("-", |s| s.predictor.as_str());
    let mut o = format!(
        "sweep of {} ({}): {} variants x {} paired trials, master seed {}, predictor {}\n\n",
        m.base_scenario,
        m.scenario,
        m.variants.len(),
        m.trials,
        m.master_seed,
        predictor
    );
    for r in &rows {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (c, w))| {
                if i == 0 {
                    format!("{c:>w$}")
                } else {
                    format!("{c:<w$}")
                }
            })
            .collect();
        o.push_str(line.join("  ").trim_end());
        o.push('\n');
    }
    o.push_str(&format!(
        "\nA vs N: mean(AEPS) / mean(normal) - 1 over each variant's paired trials, 95 % paired bootstrap.\nPer-case means and more metrics: {}; each variant's own table: aeps-cli report {}/<variant>.\n",
        dir.join("sweep.csv").display(),
        dir.display()
    ));
    o
}

/// Build the sweep table from the variants' run folders (written by [`run_local`], or
/// by `aeps-cli merge` of their shards), write `DIR/sweep.csv` and return it.
/// Every run folder is read back and checked by [`read_run_folder`].
pub fn collect(dir: &Path) -> Result<SweepTable> {
    let manifest = read_manifest(dir)?;
    let mut summaries = Vec::new();
    for v in &manifest.variants {
        let run_dir = dir.join(&v.label);
        if !run_dir.join("summary.json").is_file() {
            bail!(
                "variant {} has no results in {}: run the sweep (or, after --emit slurm, `aeps-cli merge {} {}/shards/{}/*`) first",
                v.label,
                run_dir.display(),
                run_dir.display(),
                dir.display(),
                v.label
            );
        }
        let f = read_run_folder(&run_dir).with_context(|| format!("variant {}", v.label))?;
        let h = &f.header;
        if h.partial {
            bail!(
                "variant {}: {} is partial ({} of {} missions)",
                v.label,
                run_dir.display(),
                h.missions_done,
                h.missions_planned
            );
        }
        if h.run.shard != (1, 1) {
            bail!(
                "variant {}: {} holds shard {}/{} only: merge the shards of {}/shards/{} into it first",
                v.label,
                run_dir.display(),
                h.run.shard.0,
                h.run.shard.1,
                dir.display(),
                v.label
            );
        }
        if h.run.trials_requested != manifest.trials || h.run.master_seed != manifest.master_seed {
            bail!(
                "variant {}: {} ran {} trials with master seed {}, but sweep.json says {} and {}",
                v.label,
                run_dir.display(),
                h.run.trials_requested,
                h.run.master_seed,
                manifest.trials,
                manifest.master_seed
            );
        }
        summaries.push(f.summary());
    }
    let csv = sweep_csv(&manifest, &summaries);
    write_atomic(&dir.join("sweep.csv"), csv.as_bytes())?;
    let text = sweep_text(&manifest, &summaries, dir);
    Ok(SweepTable {
        manifest,
        summaries,
        csv,
        text,
    })
}

/// Scheduler settings of `--emit slurm`.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// The aeps-cli binary the jobs run (absolute; `AEPS_CLI` overrides it at submit time).
    pub cli: PathBuf,
    /// The folder the jobs run in (absolute): relative paths of the sweep are relative to it.
    pub workdir: PathBuf,
    /// Shards per variant.
    pub shards: u64,
    /// CPUs (worker threads) per array task.
    pub threads: usize,
}

/// Quote for bash: as is when plain, else in single quotes.
#[must_use]
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./=+,:@%-".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The job-array script for a prepared sweep: [`SLURM_TEMPLATE`] with its `#SBATCH`
/// lines and configuration block filled in.
pub fn slurm_script(m: &Manifest, dir: &Path, s: &SlurmOptions) -> Result<String> {
    let tasks = (m.variants.len() as u64)
        .checked_mul(s.shards)
        .ok_or_else(|| anyhow!("too many tasks"))?;
    if tasks == 0 {
        bail!("a sweep without variants");
    }
    let abs_dir = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        s.workdir.join(dir)
    };
    let workdir = path_str(&s.workdir, "working folder")?;
    let abs = path_str(&abs_dir, "sweep folder")?;
    for (what, p) in [("working folder", &workdir), ("sweep folder", &abs)] {
        if p.chars()
            .any(|c| c.is_whitespace() || c == '%' || c == '\'' || c == '"')
        {
            bail!(
                "{what} {p} holds a space, quote or %: #SBATCH lines cannot name it; fix: use a folder without them"
            );
        }
    }
    let sbatch = [
        "#SBATCH --job-name=aeps-sweep".to_string(),
        format!("#SBATCH --array=0-{}", tasks - 1),
        format!("#SBATCH --cpus-per-task={}", s.threads),
        format!("#SBATCH --chdir={workdir}"),
        format!("#SBATCH --output={abs}/slurm/logs/%x-%A_%a.out"),
    ];
    let mut config = vec![
        CONFIG_BEGIN.to_string(),
        "# Written by `aeps-cli sweep --emit slurm`; see the comments above.".to_string(),
        format!(
            "AEPS_CLI=${{AEPS_CLI:-{}}}",
            sh_quote(&path_str(&s.cli, "aeps-cli path")?)
        ),
        format!("SWEEP_WORKDIR={}", sh_quote(&workdir)),
        format!("SWEEP_DIR={}", sh_quote(&path_str(dir, "sweep folder")?)),
        format!("TRIALS={}", m.trials),
        format!("SHARDS={}", s.shards),
        format!("THREADS={}", s.threads),
        format!(
            "RUN_ARGS=({})",
            m.run_args
                .iter()
                .map(|a| sh_quote(a))
                .collect::<Vec<_>>()
                .join(" ")
        ),
        "VARIANTS=(".to_string(),
    ];
    for v in &m.variants {
        config.push(format!("  {}", sh_quote(&v.label)));
    }
    config.push(")".to_string());
    config.push(CONFIG_END.to_string());
    let mut out = String::new();
    let (mut in_config, mut sbatch_done, mut config_done) = (false, false, false);
    for line in SLURM_TEMPLATE.lines() {
        if in_config {
            if line.trim_end() == CONFIG_END {
                in_config = false;
            }
            continue;
        }
        if line.starts_with("#SBATCH ") {
            if !sbatch_done {
                for l in &sbatch {
                    out.push_str(l);
                    out.push('\n');
                }
                sbatch_done = true;
            }
            continue;
        }
        if line.trim_end() == CONFIG_BEGIN {
            for l in &config {
                out.push_str(l);
                out.push('\n');
            }
            in_config = true;
            config_done = true;
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    if !(sbatch_done && config_done) || in_config {
        bail!(
            "deploy/slurm/aeps-sweep.sbatch lost its #SBATCH lines or configuration markers (a bug)"
        );
    }
    Ok(out)
}

/// Write `DIR/slurm/aeps-sweep.sbatch` (executable) and `DIR/slurm/logs/` for a
/// prepared sweep and return the script. Nothing runs.
pub fn emit_slurm(p: &Prepared, s: &SlurmOptions) -> Result<String> {
    if s.shards == 0 || s.shards > p.manifest.trials {
        bail!(
            "--shards {} must be within 1..={} (the trials): every shard needs a trial",
            s.shards,
            p.manifest.trials
        );
    }
    let script = slurm_script(&p.manifest, &p.dir, s)?;
    let logs = p.dir.join("slurm").join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let path = p.dir.join("slurm").join("aeps-sweep.sbatch");
    write_atomic(&path, script.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", path.display()))?;
    }
    Ok(script)
}
