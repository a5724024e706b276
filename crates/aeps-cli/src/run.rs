//! `aeps-cli run`: paired normal vs AEPS missions in parallel, the summary in the
//! paper's terms, and one MCAP per mission.

use crate::columns::{self, mcap_name};
use crate::mcap_log::{McapLogOptions, McapLogger};
use crate::run_folder::{self, RUN_CONFIG_VERSION, RunConfig, write_atomic};
use crate::summary::{RunHeader, Summary};
use aeps_sim::mission::{Ablation, Mission, MissionResult, MissionSpec};
use aeps_sim::plan::Case;
use aeps_sim::scenario::Scenario;
use aeps_sim::seeds::Seeds;
use aeps_sim::telemetry::NullObserver;
use anyhow::{Context, Result, bail};
use sha2::Digest;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Set by SIGINT / SIGTERM: no new mission starts once it is set.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Hex SHA-256 of bytes.
#[must_use]
pub fn sha256_hex(bytes: &[u8]) -> String {
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl RunOptions {
    /// Options that fly `sc`, read from `scenario_path`, into `out`: 10 paired trials
    /// under the scenario's master seed, both cases, no ablation, the physics
    /// predictor, MCAP logs, shard 1/1, one thread, no `--force`, no progress bar.
    #[must_use]
    pub fn new(sc: &Scenario, scenario_path: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Self {
        RunOptions {
            scenario_path: scenario_path.into(),
            trials: 10,
            master_seed: sc.master_seed,
            threads: 1,
            out: out.into(),
            cases: vec![Case::Normal, Case::Aeps],
            ablation: Ablation::None,
            mcap: true,
            shard: (1, 1),
            force: false,
            progress: false,
            model: None,
        }
    }

    /// The run.json configuration of `self` flying `sc`. It stores the scenario with
    /// the run's master seed (the layout `run --resume` has always read).
    pub fn config(&self, sc: &Scenario) -> Result<RunConfig> {
        let opts = self;
        let mut scenario = sc.file().clone();
        scenario.master_seed = opts.master_seed;
        let model_sha256 = match &opts.model {
            Some(p) => Some(sha256_hex(
                &std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?,
            )),
            None => None,
        };
        Ok(RunConfig {
            config_version: RUN_CONFIG_VERSION,
            scenario_path: opts.scenario_path.clone(),
            scenario,
            trials: opts.trials,
            seed: (opts.master_seed != sc.master_seed).then_some(opts.master_seed),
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
    /// The run's master seed (`--seed`, else the scenario's): missions fly
    /// `Seeds::new(master_seed)`.
    pub master_seed: u64,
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
        .seeds(Seeds::new(opts.master_seed))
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
    run_folder::prepare(&opts.out, opts.force, " with --out")?;
    let config = opts.config(sc)?;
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
    let config = run_folder::read_config(dir)?;
    let run_json = dir.join(run_folder::RUN_JSON);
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
        master_seed: config.seed.unwrap_or(config.scenario.master_seed),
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
    let removed_partials = run_folder::remove_temporaries(dir)?;
    let header = options.header(&scenario, String::new());
    let mut done = BTreeMap::new();
    let csv_path = dir.join(run_folder::TRIALS_CSV);
    if csv_path.exists() {
        let csv_name = csv_path.display().to_string();
        let csv_text = std::fs::read_to_string(&csv_path)
            .with_context(|| format!("cannot read {csv_name}"))?;
        for row in columns::parse_trials_csv(&csv_text, &csv_name)? {
            let r = row.result;
            let key = (r.trial, r.case);
            run_folder::check_row(
                &r,
                &header,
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

impl RunOptions {
    /// The predictor of the AEPS case as the summary names it: `oracle`, `physics`,
    /// or the model's kind and file, `bnn (models/bnn.json)`.
    #[must_use]
    pub fn predictor_name(&self) -> String {
        match (&self.model, self.ablation) {
            (_, Ablation::Oracle) => "oracle".to_string(),
            (_, Ablation::PhysicsPredictor) | (None, _) => "physics".to_string(),
            (Some(p), _) => format!(
                "{} ({})",
                aeps_nn::model_kind(p)
                    .map(|k| format!("{k:?}").to_lowercase())
                    .unwrap_or_else(|_| "model".into()),
                p.display()
            ),
        }
    }

    /// What the run is, as its summary says it, with `predictor` named.
    #[must_use]
    pub fn header(&self, sc: &Scenario, predictor: String) -> RunHeader {
        RunHeader {
            scenario: sc.name.clone(),
            master_seed: self.master_seed,
            trials_requested: self.trials,
            shard: self.shard,
            cases: self.cases.clone(),
            ablation: self.ablation,
            predictor,
        }
    }
}

/// run.json: the facts of the run that are not results (version, state, wall time,
/// threads, host) and its [`RunConfig`].
fn run_json(
    opts: &RunOptions,
    config: &RunConfig,
    started: std::time::Instant,
    (state, missions, resumed_with): (&str, usize, usize),
) -> Result<()> {
    let wall = started.elapsed().as_secs_f64();
    let json = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "state": state,
        "wall_time_s": wall,
        "threads": opts.threads,
        "host": std::env::var("HOSTNAME").unwrap_or_default(),
        "missions": missions,
        "resumed_with": resumed_with,
        "missions_per_s": (missions - resumed_with.min(missions)) as f64 / wall.max(1e-9),
        "config": config,
    });
    write_atomic(
        &opts.out.join(run_folder::RUN_JSON),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )
}

fn progress_bar(opts: &RunOptions, planned: usize, done: usize) -> indicatif::ProgressBar {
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
    bar.set_position(done as u64);
    bar
}

fn execute(
    sc: &Scenario,
    opts: &RunOptions,
    config: &RunConfig,
    mut results: BTreeMap<(u64, Case), MissionResult>,
) -> Result<Summary> {
    if let Some(p) = &opts.model {
        aeps_nn::load_predictor(p)
            .with_context(|| format!("loading the predictor model {}", p.display()))?;
    }
    let header = opts.header(sc, opts.predictor_name());
    let all_jobs = header.missions();
    let planned = all_jobs.len();
    let resumed_with = results.len();
    let jobs: Vec<(u64, Case)> = all_jobs
        .into_iter()
        .filter(|j| !results.contains_key(j))
        .collect();
    let started = std::time::Instant::now();
    run_json(
        opts,
        config,
        started,
        ("running", results.len(), resumed_with),
    )?;
    if opts.mcap {
        std::fs::create_dir_all(opts.out.join("mcap"))
            .with_context(|| format!("cannot create {}/mcap", opts.out.display()))?;
    }
    let write = |results: &BTreeMap<(u64, Case), MissionResult>| {
        run_folder::write_results(&opts.out, &header, opts.mcap, results, planned)
    };
    write(&results)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .context("cannot start worker threads")?;
    let bar = progress_bar(opts, planned, resumed_with);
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
                    if let Err(e) = write(&results) {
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
    let summary = write(&results)?;
    let state = if results.len() < planned {
        "partial"
    } else {
        "complete"
    };
    run_json(opts, config, started, (state, results.len(), resumed_with))?;
    match first_error {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}
