//! `aeps-cli run`: paired normal vs AEPS missions in parallel, the summary in the
//! paper's terms, and one MCAP per mission.

use crate::columns::{self, RowContext, mcap_name, summary_metrics};
use crate::mcap_log::{McapLogOptions, McapLogger};
use crate::stats::{Estimate, Rate, RelativeChange, estimate, paired_relative_change, wilson};
use aeps_sim::mission::{Ablation, Mission, MissionResult, MissionSpec, Outcome};
use aeps_sim::plan::Case;
use aeps_sim::scenario::{Scenario, ScenarioFile};
use aeps_sim::telemetry::NullObserver;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use sha2::Digest;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Set by SIGINT / SIGTERM: no new mission starts once it is set.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Version of the summary.json layout.
pub const SUMMARY_SCHEMA_VERSION: u32 = 1;

/// Version of the `config` object in run.json that `run --resume` reads.
pub const RUN_CONFIG_VERSION: u32 = 1;

/// Everything that decides a run's results, written into run.json before the first
/// mission starts, so that `aeps-cli run --resume DIR` can finish the run exactly as
/// it began (threads and the progress bar may differ: they do not change a bit).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Layout version ([`RUN_CONFIG_VERSION`]).
    pub config_version: u32,
    /// Scenario file as given.
    pub scenario_path: PathBuf,
    /// The scenario as validated when the run started, master seed override applied
    /// (resume flies this, not the file, which may have changed since).
    pub scenario: ScenarioFile,
    /// Trials (pairs).
    pub trials: u64,
    /// Master seed override.
    pub seed: Option<u64>,
    /// Cases flown.
    pub cases: Vec<Case>,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// MCAP logs written.
    pub mcap: bool,
    /// Shard `(k, n)`.
    pub shard: (u64, u64),
    /// Learned predictor file, if any.
    pub model: Option<PathBuf>,
    /// SHA-256 of the model file when the run started.
    pub model_sha256: Option<String>,
}

/// Hex SHA-256 of bytes.
#[must_use]
pub fn sha256_hex(bytes: &[u8]) -> String {
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl RunConfig {
    /// The configuration of `opts` flying `sc`.
    pub fn new(sc: &Scenario, opts: &RunOptions) -> Result<Self> {
        let model_sha256 = match &opts.model {
            Some(p) => Some(sha256_hex(
                &std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?,
            )),
            None => None,
        };
        Ok(Self {
            config_version: RUN_CONFIG_VERSION,
            scenario_path: opts.scenario_path.clone(),
            scenario: sc.file().clone(),
            trials: opts.trials,
            seed: opts.seed,
            cases: opts.cases.clone(),
            ablation: opts.ablation,
            mcap: opts.mcap,
            shard: opts.shard,
            model: opts.model.clone(),
            model_sha256,
        })
    }
}

/// Validated options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Scenario file as given (for the summary; relative as the user wrote it).
    pub scenario_path: PathBuf,
    /// Trials (pairs).
    pub trials: u64,
    /// Master seed override.
    pub seed: Option<u64>,
    /// Worker threads.
    pub threads: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Cases to fly.
    pub cases: Vec<Case>,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// Write MCAP logs.
    pub mcap: bool,
    /// Shard `(k, n)`, 1-based k.
    pub shard: (u64, u64),
    /// Overwrite a non-empty output folder.
    pub force: bool,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
    /// Learned predictor file for the AEPS case (None: the physics predictor).
    pub model: Option<PathBuf>,
}

/// Per-case aggregate.
#[derive(Clone, Debug, Serialize)]
pub struct CaseSummary {
    /// Missions finished.
    pub missions: usize,
    /// Success rate.
    pub success: Rate,
    /// Outcome counts.
    pub outcomes: BTreeMap<String, usize>,
    /// Per metric.
    pub metrics: BTreeMap<String, Estimate>,
}

/// The paper's published comparison.
#[derive(Clone, Debug, Serialize)]
pub struct PaperFigures {
    /// Safety, average increase.
    pub safety_change: f64,
    /// Trajectory complexity, average increase.
    pub complexity_change: f64,
    /// Agility, average increase.
    pub agility_change: f64,
    /// Mission duration change for this scenario (low: -10.45 %, high: -9.05 %), if known.
    pub duration_change: Option<f64>,
}

/// summary.json.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Layout version.
    pub schema_version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Master seed.
    pub master_seed: u64,
    /// Trials asked for.
    pub trials_requested: u64,
    /// Shard `k/n`.
    pub shard: String,
    /// Missions finished.
    pub missions_done: usize,
    /// Missions planned.
    pub missions_planned: usize,
    /// True while missions are missing.
    pub partial: bool,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// Predictor of the AEPS case.
    pub predictor: String,
    /// Per case.
    pub cases: BTreeMap<String, CaseSummary>,
    /// AEPS vs normal, `mean(aeps) / mean(normal) - 1`, paired bootstrap 95 % interval.
    pub relative_change: BTreeMap<String, RelativeChange>,
    /// The paper's figures.
    pub paper: PaperFigures,
}

fn paper_figures(name: &str) -> PaperFigures {
    let duration_change = if name.contains("low") {
        Some(-0.1045)
    } else if name.contains("high") {
        Some(-0.0905)
    } else {
        None
    };
    PaperFigures {
        safety_change: 0.5816,
        complexity_change: 0.8486,
        agility_change: 0.4025,
        duration_change,
    }
}

/// Build the summary from the results finished so far.
#[must_use]
pub fn summarize(
    sc: &Scenario,
    opts: &RunOptions,
    results: &BTreeMap<(u64, Case), MissionResult>,
    planned: usize,
    predictor: &str,
) -> Summary {
    let mut cases = BTreeMap::new();
    for case in &opts.cases {
        let rs: Vec<&MissionResult> = results.values().filter(|r| r.case == *case).collect();
        let k = rs.iter().filter(|r| r.outcome == Outcome::Success).count();
        let mut outcomes = BTreeMap::new();
        for r in &rs {
            *outcomes.entry(r.outcome.name().to_string()).or_insert(0) += 1;
        }
        let metrics = summary_metrics()
            .iter()
            .map(|m| {
                (
                    m.name.to_string(),
                    estimate(&rs.iter().map(|r| m.value(r)).collect::<Vec<_>>()),
                )
            })
            .collect();
        cases.insert(
            case.name().to_string(),
            CaseSummary {
                missions: rs.len(),
                success: wilson(k, rs.len()),
                outcomes,
                metrics,
            },
        );
    }
    let mut relative_change = BTreeMap::new();
    if opts.cases.contains(&Case::Normal) && opts.cases.contains(&Case::Aeps) {
        let trials: Vec<u64> = results
            .keys()
            .map(|(t, _)| *t)
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        for (mi, m) in summary_metrics().iter().enumerate() {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for t in &trials {
                if let (Some(n), Some(x)) = (
                    results.get(&(*t, Case::Normal)),
                    results.get(&(*t, Case::Aeps)),
                ) {
                    a.push(m.value(n));
                    b.push(m.value(x));
                }
            }
            let seed = sc.master_seed ^ (0xb007 + mi as u64);
            relative_change.insert(
                m.name.to_string(),
                paired_relative_change(&a, &b, 2000, seed),
            );
        }
    }
    Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        scenario: sc.name.clone(),
        master_seed: sc.master_seed,
        trials_requested: opts.trials,
        shard: format!("{}/{}", opts.shard.0, opts.shard.1),
        missions_done: results.len(),
        missions_planned: planned,
        partial: results.len() < planned,
        ablation: opts.ablation,
        predictor: predictor.to_string(),
        cases,
        relative_change,
        paper: paper_figures(&sc.name),
    }
}

/// trials.csv text of `results` flown by `opts` in `sc`.
#[must_use]
pub fn trials_csv(
    sc: &Scenario,
    opts: &RunOptions,
    results: &BTreeMap<(u64, Case), MissionResult>,
) -> String {
    let ctx = RowContext {
        scenario: &sc.name,
        ablation: opts.ablation,
        mcap: opts.mcap,
    };
    columns::trials_csv(&ctx, results)
}

/// Write a file atomically: a temporary name in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{name}.tmp"));
    {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_all().ok();
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// Fly one mission, with its MCAP log if asked.
fn fly(sc: &Scenario, opts: &RunOptions, trial: u64, case: Case) -> Result<MissionResult> {
    // Each mission loads its own copy of the model (a small file): predictors are
    // `Send`, not shared between threads, and loading is deterministic.
    let learned = match (&opts.model, case) {
        (Some(path), Case::Aeps) => Some(
            aeps_nn::load_predictor(path).with_context(|| format!("loading {}", path.display()))?,
        ),
        _ => None,
    };
    let spec = MissionSpec::new(sc, case, trial)
        .ablation(opts.ablation)
        .predictor(learned.as_deref());
    if opts.mcap {
        let path = opts.out.join(mcap_name(trial, case));
        let options = McapLogOptions {
            uav_size_m: sc.airframe.size_m,
            ..McapLogOptions::default()
        };
        let mut log = McapLogger::create_with_options(&path, options)
            .with_context(|| format!("cannot create {}", path.display()))?;
        let r = Mission::run(&spec, &mut log)
            .with_context(|| format!("trial {trial} ({})", case.name()))?;
        log.finish()
            .with_context(|| format!("cannot finish {}", path.display()))?;
        Ok(r)
    } else {
        Ok(Mission::run(&spec, &mut NullObserver)
            .with_context(|| format!("trial {trial} ({})", case.name()))?)
    }
}

/// Run the missions and write the outputs. Returns the final summary.
///
/// run.json (with the [`RunConfig`]), an empty summary.json and trials.csv are written
/// before the first mission starts; summary.json and trials.csv are rewritten
/// atomically after every finished mission, so a killed run leaves a folder that
/// [`resume`] completes.
pub fn run(sc: &Scenario, opts: &RunOptions) -> Result<Summary> {
    prepare_out(&opts.out, opts.force)?;
    let config = RunConfig::new(sc, opts)?;
    execute(sc, opts, &config, BTreeMap::new())
}

/// A run folder read back for `run --resume`.
#[derive(Clone, Debug)]
pub struct ResumeState {
    /// The scenario as the run began it.
    pub scenario: Scenario,
    /// The run's options (`threads` and `progress` as given to [`load_resume`]).
    pub options: RunOptions,
    /// The configuration stored in run.json.
    pub config: RunConfig,
    /// Missions already finished (rows of trials.csv whose MCAP, if any, is complete).
    pub done: BTreeMap<(u64, Case), MissionResult>,
    /// Leftover temporary files removed (half-written MCAPs and outputs).
    pub removed_partials: Vec<PathBuf>,
}

/// Read a run folder written by [`run`] (possibly interrupted or killed) and work out
/// what is left: its configuration from run.json, the finished missions from
/// trials.csv. Removes the temporary files a killed run leaves behind.
pub fn load_resume(dir: &Path, threads: usize, progress: bool) -> Result<ResumeState> {
    let run_json = dir.join("run.json");
    let text = std::fs::read_to_string(&run_json).with_context(|| {
        format!(
            "cannot read {}: is {} the output folder of `aeps-cli run`? (a run killed before it wrote anything has nothing to resume: start it again with --force)",
            run_json.display(),
            dir.display()
        )
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", run_json.display()))?;
    let Some(cfg) = value.get("config") else {
        bail!(
            "{}: has no `config` (written by `aeps-cli merge` or an older aeps-cli): nothing to resume",
            run_json.display()
        );
    };
    let config: RunConfig = serde_path_to_error::deserialize(cfg).map_err(|e| {
        anyhow::anyhow!(
            "{}: config.{}: {} (written by another aeps-cli version?)",
            run_json.display(),
            e.path(),
            e.inner()
        )
    })?;
    if config.config_version != RUN_CONFIG_VERSION {
        bail!(
            "{}: config_version {} but this aeps-cli resumes version {RUN_CONFIG_VERSION}: finish it with the aeps-cli that started it",
            run_json.display(),
            config.config_version
        );
    }
    let scenario = aeps_sim::scenario::validate(config.scenario.clone()).map_err(|e| {
        anyhow::anyhow!(
            "{}: config.scenario.{}: {} (the stored scenario no longer validates)",
            run_json.display(),
            e.path,
            e.reason
        )
    })?;
    if let (Some(model), Some(want)) = (&config.model, &config.model_sha256) {
        let bytes = std::fs::read(model).with_context(|| {
            format!(
                "the run used the predictor model {}, which cannot be read now: restore it to resume",
                model.display()
            )
        })?;
        let got = sha256_hex(&bytes);
        if &got != want {
            bail!(
                "the predictor model {} changed since the run started (sha256 {want} then, {got} now): restore it to resume, or start a new run",
                model.display()
            );
        }
    }
    let options = RunOptions {
        scenario_path: config.scenario_path.clone(),
        trials: config.trials,
        seed: config.seed,
        threads,
        out: dir.to_path_buf(),
        cases: config.cases.clone(),
        ablation: config.ablation,
        mcap: config.mcap,
        shard: config.shard,
        force: false,
        progress,
        model: config.model.clone(),
    };
    // Temporary files of a killed run: outputs being written, MCAPs of missions in flight.
    let mut removed_partials = Vec::new();
    for folder in [dir.to_path_buf(), dir.join("mcap")] {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".partial")) {
                std::fs::remove_file(e.path())
                    .with_context(|| format!("cannot remove {}", e.path().display()))?;
                removed_partials.push(e.path());
            }
        }
    }
    let mut done = BTreeMap::new();
    let csv_path = dir.join("trials.csv");
    if csv_path.exists() {
        let csv_name = csv_path.display().to_string();
        let csv_text = std::fs::read_to_string(&csv_path)
            .with_context(|| format!("cannot read {csv_name}"))?;
        for row in columns::parse_trials_csv(&csv_text, &csv_name)? {
            let r = row.result;
            let key = (r.trial, r.case);
            crate::merge::check_row(
                &r,
                options.trials,
                options.shard,
                &options.cases,
                scenario.master_seed,
                &format!("{csv_name}: trial {} ({})", r.trial, r.case.name()),
            )?;
            // A finished row always has its complete MCAP (the log is renamed into
            // place before the row is written); fly it again if it went missing.
            if options.mcap && !dir.join(mcap_name(r.trial, r.case)).is_file() {
                continue;
            }
            if done.insert(key, r).is_some() {
                bail!(
                    "{csv_name}: trial {} ({}) appears twice (edited by hand?)",
                    key.0,
                    key.1.name()
                );
            }
        }
    }
    Ok(ResumeState {
        scenario,
        options,
        config,
        done,
        removed_partials,
    })
}

/// Complete the missing missions of a run folder ([`load_resume`]); the folder then
/// equals an uninterrupted run's, byte for byte (run.json aside).
pub fn resume(state: &ResumeState) -> Result<Summary> {
    execute(
        &state.scenario,
        &state.options,
        &state.config,
        state.done.clone(),
    )
}

/// The `(trial, case)` missions of a run's shard, in order.
fn jobs_of(opts: &RunOptions) -> Vec<(u64, Case)> {
    let (k, n) = opts.shard;
    (0..opts.trials)
        .filter(|t| t % n == k - 1)
        .flat_map(|t| opts.cases.iter().map(move |c| (t, *c)))
        .collect()
}

fn execute(
    sc: &Scenario,
    opts: &RunOptions,
    config: &RunConfig,
    mut results: BTreeMap<(u64, Case), MissionResult>,
) -> Result<Summary> {
    if opts.mcap {
        std::fs::create_dir_all(opts.out.join("mcap"))
            .with_context(|| format!("cannot create {}/mcap", opts.out.display()))?;
    }
    let all_jobs = jobs_of(opts);
    let planned = all_jobs.len();
    let resumed_with = results.len();
    let jobs: Vec<(u64, Case)> = all_jobs
        .into_iter()
        .filter(|j| !results.contains_key(j))
        .collect();
    let predictor_name = match (&opts.model, opts.ablation) {
        (_, Ablation::Oracle) => "oracle".to_string(),
        (_, Ablation::PhysicsPredictor) | (None, _) => "physics".to_string(),
        (Some(p), _) => format!(
            "{} ({})",
            aeps_nn::model_kind(p)
                .map(|k| format!("{k:?}").to_lowercase())
                .unwrap_or_else(|_| "model".into()),
            p.display()
        ),
    };
    let predictor = predictor_name.as_str();
    if let Some(p) = &opts.model {
        aeps_nn::load_predictor(p)
            .with_context(|| format!("loading the predictor model {}", p.display()))?;
    }
    let started = std::time::Instant::now();
    let run_json = |state: &str, missions: usize| {
        let wall = started.elapsed().as_secs_f64();
        serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"),
            "state": state,
            "wall_time_s": wall,
            "threads": opts.threads,
            "host": std::env::var("HOSTNAME").unwrap_or_default(),
            "missions": missions,
            "resumed_with": resumed_with,
            "missions_per_s": (missions - resumed_with.min(missions)) as f64 / wall.max(1e-9),
            "config": config,
        })
    };
    write_atomic(
        &opts.out.join("run.json"),
        serde_json::to_string_pretty(&run_json("running", results.len()))?.as_bytes(),
    )?;
    write_outputs(sc, opts, &results, planned, predictor)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .context("cannot start worker threads")?;
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(planned as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} missions  {elapsed} elapsed, ~{eta} left  {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_position(resumed_with as u64);
    let (tx, rx) = std::sync::mpsc::channel::<(u64, Case, Result<MissionResult>)>();
    let mut first_error: Option<anyhow::Error> = None;
    pool.in_place_scope(|s| {
        for (trial, case) in jobs.iter().copied() {
            let tx = tx.clone();
            s.spawn(move |_| {
                if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
                    return;
                }
                let r = fly(sc, opts, trial, case);
                let _ = tx.send((trial, case, r));
            });
        }
        drop(tx);
        for (trial, case, r) in rx.iter() {
            match r {
                Ok(res) => {
                    bar.set_message(format!(
                        "last: trial {trial} {} {}",
                        case.name(),
                        res.outcome.name()
                    ));
                    results.insert((trial, case), res);
                    if let Err(e) = write_outputs(sc, opts, &results, planned, predictor) {
                        first_error.get_or_insert(e);
                    }
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    write_outputs(sc, opts, &results, planned, predictor)?;
    let state = if results.len() < planned {
        "partial"
    } else {
        "complete"
    };
    write_atomic(
        &opts.out.join("run.json"),
        serde_json::to_string_pretty(&run_json(state, results.len()))?.as_bytes(),
    )?;
    if let Some(e) = first_error {
        return Err(e);
    }
    Ok(summarize(sc, opts, &results, planned, predictor))
}

fn write_outputs(
    sc: &Scenario,
    opts: &RunOptions,
    results: &BTreeMap<(u64, Case), MissionResult>,
    planned: usize,
    predictor: &str,
) -> Result<()> {
    // trials.csv first: a kill between the two renames then leaves a summary that
    // lags the rows by one mission, never one that counts a row not written.
    write_atomic(
        &opts.out.join("trials.csv"),
        trials_csv(sc, opts, results).as_bytes(),
    )?;
    let s = summarize(sc, opts, results, planned, predictor);
    let mut json = serde_json::to_string_pretty(&s)?;
    json.push('\n');
    write_atomic(&opts.out.join("summary.json"), json.as_bytes())
}

fn prepare_out(out: &Path, force: bool) -> Result<()> {
    if out.exists() {
        let non_empty = std::fs::read_dir(out)
            .with_context(|| format!("cannot read {}", out.display()))?
            .next()
            .is_some();
        if non_empty && !force {
            bail!(
                "output folder {} is not empty: pass --force to overwrite it, or choose another with --out",
                out.display()
            );
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1} %", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// The printed table.
#[must_use]
pub fn table(s: &Summary) -> String {
    let mut o = String::new();
    let note = if s.partial { "  (PARTIAL)" } else { "" };
    o.push_str(&format!(
        "scenario {}  seed {}  missions {}/{}  ablation {}  predictor {}{note}\n\n",
        s.scenario, s.master_seed, s.missions_done, s.missions_planned, s.ablation, s.predictor
    ));
    let rows: [(&str, &str, Option<f64>); 9] = [
        (
            "safety S_min (m)",
            "safety_min_m",
            Some(s.paper.safety_change),
        ),
        (
            "curvature mean (1/m)",
            "curvature_mean_per_m",
            Some(s.paper.complexity_change),
        ),
        ("curvature var (1/m^2)", "curvature_var", None),
        ("power mean (W)", "power_mean_w", None),
        ("power peak (W)", "power_peak_w", None),
        ("agility A", "agility", Some(s.paper.agility_change)),
        ("duration (s)", "duration_s", None),
        (
            "duration, successes (s)",
            "duration_success_s",
            s.paper.duration_change,
        ),
        ("cap SOC at manoeuvre", "cap_soc_at_manoeuvre", None),
    ];
    o.push_str(&format!(
        "{:<24} {:>26} {:>26} {:>28} {:>9}\n",
        "metric", "normal mean [95% CI]", "aeps mean [95% CI]", "AEPS vs normal [95% CI]", "paper"
    ));
    let cell = |case: &str, m: &str| {
        s.cases
            .get(case)
            .and_then(|c| c.metrics.get(m))
            .map_or("-".to_string(), |e| {
                if e.n == 0 {
                    "n/a".into()
                } else {
                    format!("{:.3} [{:.3}, {:.3}]", e.mean, e.ci_low, e.ci_high)
                }
            })
    };
    for (label, m, paper) in rows {
        let rc = s.relative_change.get(m).map_or("-".to_string(), |r| {
            format!("{} [{}, {}]", pct(r.change), pct(r.ci_low), pct(r.ci_high))
        });
        o.push_str(&format!(
            "{label:<24} {:>26} {:>26} {:>28} {:>9}\n",
            cell("normal", m),
            cell("aeps", m),
            rc,
            paper.map_or("-".into(), pct)
        ));
    }
    let med = |c: &str| {
        s.cases
            .get(c)
            .and_then(|x| x.metrics.get("duration_s"))
            .map_or("-".into(), |e| format!("{:.2}", e.median))
    };
    o.push_str(&format!(
        "{:<24} {:>26} {:>26}\n",
        "duration median (s)",
        med("normal"),
        med("aeps")
    ));
    let succ = |c: &str| {
        s.cases.get(c).map_or("-".into(), |x| {
            format!(
                "{}/{} [{:.2}, {:.2}]",
                x.success.k, x.success.n, x.success.ci_low, x.success.ci_high
            )
        })
    };
    o.push_str(&format!(
        "{:<24} {:>26} {:>26}\n",
        "success (Wilson 95%)",
        succ("normal"),
        succ("aeps")
    ));
    let outc = |c: &str| {
        s.cases.get(c).map_or("-".into(), |x| {
            x.outcomes
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
    };
    o.push_str(&format!(
        "{:<24} {:>26} {:>26}\n",
        "outcomes",
        outc("normal"),
        outc("aeps")
    ));
    o.push_str("\nRelative change is mean(AEPS) / mean(normal) - 1 over paired trials, 95 % paired bootstrap (2000 resamples).\n");
    o.push_str("The paper's own percentages do not all follow from its printed means (3.18 vs 2.95 safety is +7.8 %, printed +9.84 %).\n");
    o
}
