//! `aeps-cli`: run, check and describe AEPS scenarios.

use aeps_cli::run::{RunOptions, run};
use aeps_cli::summary::table;
use aeps_sim::mission::Ablation;
use aeps_sim::plan::Case;
use aeps_sim::scenario::{ScenarioFile, load_scenario};
use clap::{Parser, Subcommand, ValueEnum};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "aeps-cli",
    version,
    about = "AEPS: power-aware UAV agility, paired normal vs AEPS Monte-Carlo missions"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum CaseArg {
    Both,
    Normal,
    Aeps,
}

#[derive(Clone, Copy, ValueEnum)]
enum AblationArg {
    None,
    NoPrecharge,
    Oracle,
    PhysicsPredictor,
    NoReserve,
}

#[derive(Clone, Copy, ValueEnum)]
enum PredictorArg {
    /// The Bayesian MLP (default model: models/bnn.json).
    Bnn,
    /// The GNN (default model: models/gnn.json).
    Gnn,
    /// The physics model with a stated model error.
    Physics,
}

impl From<AblationArg> for Ablation {
    fn from(a: AblationArg) -> Self {
        match a {
            AblationArg::None => Self::None,
            AblationArg::NoPrecharge => Self::NoPrecharge,
            AblationArg::Oracle => Self::Oracle,
            AblationArg::PhysicsPredictor => Self::PhysicsPredictor,
            AblationArg::NoReserve => Self::NoReserve,
        }
    }
}

impl PredictorArg {
    /// The model file of a learned predictor (`--model`, else the shipped one);
    /// None for the physics predictor.
    fn model_file(self, model: Option<PathBuf>) -> Option<PathBuf> {
        match self {
            Self::Physics => None,
            Self::Bnn => Some(model.unwrap_or_else(|| PathBuf::from("models/bnn.json"))),
            Self::Gnn => Some(model.unwrap_or_else(|| PathBuf::from("models/gnn.json"))),
        }
    }
}

/// The predictor, ablation and logging options that `run` and `sweep` share.
#[derive(clap::Args)]
struct FlightArgs {
    /// Predictor of the AEPS case.
    #[arg(long, value_enum, default_value_t = PredictorArg::Bnn)]
    predictor: PredictorArg,
    /// Model file for --predictor bnn|gnn (default: the shipped models/bnn.json or models/gnn.json).
    #[arg(long)]
    model: Option<PathBuf>,
    /// AEPS ablation.
    #[arg(long, value_enum, default_value_t = AblationArg::None)]
    ablation: AblationArg,
    /// Do not write MCAP logs.
    #[arg(long)]
    no_mcap: bool,
}

impl FlightArgs {
    /// The model file of the chosen predictor (None for physics).
    fn model_file(&self) -> Option<PathBuf> {
        self.predictor.model_file(self.model.clone())
    }
}

#[derive(Subcommand)]
enum Command {
    /// Fly paired normal vs AEPS missions and print the comparison.
    #[command(group(clap::ArgGroup::new("fresh").multiple(true).args(["trials", "seed", "out", "case", "predictor", "model", "ablation", "no_mcap", "shard", "force"]).conflicts_with("resume")))]
    Run {
        /// Scenario file (TOML).
        #[arg(required_unless_present = "resume", conflicts_with = "resume")]
        scenario: Option<PathBuf>,
        /// Finish an interrupted or killed run in DIR: fly only its missing missions,
        /// with the settings stored in DIR/run.json (only --threads and --json may be
        /// given); the folder then equals an uninterrupted run's, byte for byte.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
        /// Number of paired trials.
        #[arg(long, default_value_t = 10)]
        trials: u64,
        /// Override the scenario's master seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output folder (default runs/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Which cases to fly.
        #[arg(long, value_enum, default_value_t = CaseArg::Both)]
        case: CaseArg,
        #[command(flatten)]
        flight: FlightArgs,
        /// Run only shard K of N (trial i belongs to shard i mod N + 1), e.g. 2/4.
        #[arg(long)]
        shard: Option<String>,
        /// Overwrite a non-empty output folder.
        #[arg(long)]
        force: bool,
        /// Print summary.json instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Generate a dataset from simulated missions, train the BNN and GNN, print the evaluation.
    Train {
        /// Scenario whose missions give the planned trajectories.
        #[arg(long, default_value = "scenarios/high.toml")]
        scenario: PathBuf,
        /// Missions to label.
        #[arg(long, default_value_t = 6)]
        trials: u64,
        /// Keep every n-th plan of a mission.
        #[arg(long, default_value_t = 6)]
        plan_stride: usize,
        /// Training seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// BNN model file to write.
        #[arg(long, default_value = "models/bnn.json")]
        out: PathBuf,
        /// GNN model file to write.
        #[arg(long, default_value = "models/gnn.json")]
        gnn_out: PathBuf,
        /// Dataset CSV to write.
        #[arg(long, default_value = "models/dataset.csv")]
        dataset: PathBuf,
    },
    /// Validate a scenario (syntax, fields, ranges, physical feasibility) and print what it would run.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Plot a run folder (power by source and SOC over time, predictor error, metric
    /// distributions) as PNG and SVG files and one self-contained report.html in RUN_DIR/report/.
    Report {
        /// Run folder (written by `run` or `merge`).
        run_dir: PathBuf,
        /// Missions to plot over time, comma-separated, e.g. trial-00000-aeps,trial-00001-normal (default: the lowest trial of each case).
        #[arg(long, value_delimiter = ',')]
        missions: Vec<String>,
    },
    /// Merge the folders of `run --shard K/N` into one folder, as an unsharded run writes it.
    Merge {
        /// Output folder.
        out_dir: PathBuf,
        /// Shard folders, all N of them, in any order.
        #[arg(required = true)]
        shard_dirs: Vec<PathBuf>,
        /// Write into a non-empty output folder.
        #[arg(long)]
        force: bool,
    },
    /// Sweep a parameter grid: one scenario variant per combination of --set values
    /// (all with the scenario's master seed, so variants are paired), run locally, or
    /// written as a Slurm job array with --emit slurm; prints one row per variant.
    #[command(group(clap::ArgGroup::new("grid").multiple(true).args(["scenario", "set", "trials", "out", "predictor", "model", "ablation", "no_mcap", "shards", "emit", "force"]).conflicts_with("collect")))]
    Sweep {
        /// Base scenario file (TOML).
        #[arg(required_unless_present = "collect")]
        scenario: Option<PathBuf>,
        /// FIELD=V1,V2,...: a field as the scenario file names it (dotted, e.g.
        /// world.vehicle_count=10,20) and its values (TOML: 10, 2.5, true, "text",
        /// [2.0, 0.0, 0.0]). Repeat for a grid (cartesian product, first --set slowest).
        #[arg(
            long = "set",
            value_name = "FIELD=V1,V2,...",
            required_unless_present = "collect"
        )]
        set: Vec<String>,
        /// Paired trials per variant.
        #[arg(long, default_value_t = 10)]
        trials: u64,
        /// Sweep folder (default runs/sweep-<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        flight: FlightArgs,
        /// Worker threads of each run (default: all cores; with --emit: CPUs per array task, default 1).
        #[arg(long)]
        threads: Option<usize>,
        /// Shards per variant: with --emit, one array task per variant and shard (a local
        /// sweep runs each variant whole, which is what its merged shards equal).
        #[arg(long, default_value_t = 1)]
        shards: u64,
        /// Write the variants and a job script for this scheduler instead of running.
        #[arg(long, value_enum)]
        emit: Option<aeps_cli::sweep::Emit>,
        /// Write into a non-empty sweep folder.
        #[arg(long)]
        force: bool,
        /// Write DIR/sweep.csv and print the table of a sweep whose variants have run
        /// (locally, or merged after --emit): what the merge job runs last.
        #[arg(long, value_name = "DIR")]
        collect: Option<PathBuf>,
    },
    /// Print a JSON Schema (draft 2020-12) of the scenario format, for editor completion.
    Schema,
}

fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("--shard {s}: expected K/N, e.g. 1/4"))?;
    let k: u64 = k
        .trim()
        .parse()
        .map_err(|_| format!("--shard {s}: K must be a whole number"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| format!("--shard {s}: N must be a whole number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("--shard {s}: need 1 <= K <= N"));
    }
    Ok((k, n))
}

fn thread_count(threads: Option<usize>) -> usize {
    threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, 1024)
}

/// SIGINT / SIGTERM: finish the missions in flight, start no new ones, leave a partial
/// summary and exit with 3. A second signal exits at once (finished missions are safe
/// on disk; `run --resume` removes the half-written logs of the abandoned ones).
fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        if aeps_cli::run::INTERRUPTED.swap(true, std::sync::atomic::Ordering::SeqCst) {
            eprintln!("interrupted again: abandoning the missions in flight");
            std::process::exit(3);
        }
        eprintln!(
            "interrupted: finishing the missions in flight (interrupt again to abandon them); the summary will say it is partial"
        );
    });
}

/// Print a run's outcome and choose the exit code.
fn finish_run(
    result: anyhow::Result<aeps_cli::summary::Summary>,
    opts: &RunOptions,
    json: bool,
) -> ExitCode {
    match result {
        Ok(summary) if summary.partial => {
            print!("{}", table(&summary));
            eprintln!(
                "interrupted: {} of {} missions finished; partial results in {}; finish them with `aeps-cli run --resume {}`",
                summary.missions_done,
                summary.missions_planned,
                opts.out.display(),
                opts.out.display()
            );
            ExitCode::from(3)
        }
        Ok(summary) => {
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&summary).unwrap_or_default()
                );
            } else {
                print!("{}", table(&summary));
                println!("\noutputs in {}", opts.out.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Most trials one run may ask for.
const MAX_TRIALS: u64 = 1_000_000;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { scenario } => match load_scenario(&scenario) {
            Ok(sc) => {
                let hover = aeps_core::feasibility::check_hover_feasible(sc.model(), &sc.power);
                println!("{}: ok", scenario.display());
                println!(
                    "  scenario {} (master seed {}): {}",
                    sc.name, sc.master_seed, sc.description
                );
                if let Ok(h) = hover {
                    println!(
                        "  hover {:.1} W, P_max {:.1} W (x{:.2}), bus peak {:.1} W",
                        h.hover_w,
                        h.p_max_w,
                        h.ratio,
                        sc.budget().bus_peak_w
                    );
                }
                println!(
                    "  world {} m, {} vehicles, {} falling objects, {} other UAVs; route {} m at {} m",
                    sc.world.size_m,
                    sc.world.vehicle_count,
                    sc.world.falling_object_count,
                    sc.world.uav_count,
                    sc.route.length_m,
                    sc.route.altitude_m
                );
                println!(
                    "  lidar {} x {} rays at {} Hz, dt {} s, time limit {} s",
                    sc.lidar.channels,
                    sc.lidar.azimuth_steps,
                    sc.lidar.rate_hz,
                    sc.simulation.dt_s,
                    sc.simulation.time_limit_s
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Command::Train {
            scenario,
            trials,
            plan_stride,
            seed,
            out,
            gnn_out,
            dataset,
        } => {
            let sc = match load_scenario(&scenario) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            for p in [&out, &gnn_out, &dataset] {
                if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty())
                    && let Err(e) = std::fs::create_dir_all(d)
                {
                    eprintln!("error: cannot create {}: {e}", d.display());
                    return ExitCode::from(2);
                }
            }
            let opts = aeps_cli::train::TrainOptions {
                trials,
                plan_stride,
                seed,
                label: aeps_nn::Label::Simulated,
            };
            match aeps_cli::train::train(&sc, &opts, &out, &gnn_out, &dataset) {
                Ok(report) => {
                    print!("{report}");
                    println!(
                        "regenerate with: aeps-cli train --scenario {} --trials {trials} --plan-stride {plan_stride} --seed {seed}",
                        scenario.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Run {
            resume: Some(dir),
            threads,
            json,
            ..
        } => {
            install_interrupt_handler();
            let threads = thread_count(threads);
            let state =
                match aeps_cli::run::load_resume(&dir, threads, std::io::stderr().is_terminal()) {
                    Ok(s) => s,
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        return ExitCode::from(2);
                    }
                };
            eprintln!(
                "resuming {}: {} missions already finished, {} temporary files of the interrupted run removed",
                dir.display(),
                state.done.len(),
                state.removed_partials.len()
            );
            finish_run(aeps_cli::run::resume(&state), &state.options, json)
        }
        Command::Run {
            scenario: Some(scenario),
            trials,
            seed,
            threads,
            out,
            case,
            flight,
            shard,
            force,
            json,
            resume: None,
        } => {
            let mut sc = match load_scenario(&scenario) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            if trials == 0 || trials > MAX_TRIALS {
                eprintln!("error: --trials must be within 1..{MAX_TRIALS}, got {trials}");
                return ExitCode::from(2);
            }
            let shard = match shard.as_deref().map(parse_shard).transpose() {
                Ok(s) => s.unwrap_or((1, 1)),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            if let Some(s) = seed {
                let mut f: ScenarioFile = sc.file().clone();
                f.master_seed = s;
                sc = match aeps_sim::scenario::validate(f) {
                    Ok(sc) => sc,
                    Err(e) => {
                        eprintln!("error: {}: {e}", scenario.display());
                        return ExitCode::from(2);
                    }
                };
            }
            let threads = thread_count(threads);
            let opts = RunOptions {
                scenario_path: scenario.clone(),
                trials,
                seed,
                threads,
                out: out.unwrap_or_else(|| PathBuf::from("runs").join(&sc.name)),
                cases: match case {
                    CaseArg::Both => vec![Case::Normal, Case::Aeps],
                    CaseArg::Normal => vec![Case::Normal],
                    CaseArg::Aeps => vec![Case::Aeps],
                },
                ablation: flight.ablation.into(),
                mcap: !flight.no_mcap,
                shard,
                force,
                progress: std::io::stderr().is_terminal(),
                model: flight.model_file(),
            };
            if let Some(m) = &opts.model
                && !m.exists()
            {
                eprintln!(
                    "error: predictor model {} not found: build it with `aeps-cli train --out {}`, or run with --predictor physics",
                    m.display(),
                    m.display()
                );
                return ExitCode::from(2);
            }
            install_interrupt_handler();
            finish_run(run(&sc, &opts), &opts, json)
        }
        Command::Run { scenario: None, .. } => {
            eprintln!("error: `run` needs a SCENARIO file or --resume DIR");
            ExitCode::from(2)
        }
        Command::Report { run_dir, missions } => {
            match aeps_cli::report::report(&aeps_cli::report::ReportOptions { run_dir, missions }) {
                Ok(r) => {
                    for n in &r.notes {
                        println!("note: {n}");
                    }
                    for f in &r.files {
                        println!("{}", r.dir.join(f).display());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Merge {
            out_dir,
            shard_dirs,
            force,
        } => {
            let opts = aeps_cli::merge::MergeOptions {
                out: out_dir,
                shards: shard_dirs,
                force,
            };
            match aeps_cli::merge::merge(&opts) {
                Ok(m) => {
                    print!("{}", table(&m.summary));
                    println!(
                        "\nmerged {} shards into {} ({} MCAP logs linked, {} copied)",
                        opts.shards.len(),
                        opts.out.display(),
                        m.mcap_linked,
                        m.mcap_copied
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Sweep {
            scenario,
            set,
            trials,
            out,
            flight,
            threads,
            shards,
            emit,
            force,
            collect,
        } => {
            if let Some(dir) = collect {
                return match aeps_cli::sweep::collect(&dir) {
                    Ok(t) => {
                        print!("{}", t.text);
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        ExitCode::from(2)
                    }
                };
            }
            let Some(scenario) = scenario else {
                eprintln!("error: sweep needs a SCENARIO (or --collect DIR)");
                return ExitCode::from(2);
            };
            let opts = aeps_cli::sweep::SweepOptions {
                scenario,
                sets: set,
                trials,
                out,
                threads: match emit {
                    Some(_) => threads.unwrap_or(1).clamp(1, 1024),
                    None => thread_count(threads),
                },
                ablation: flight.ablation.into(),
                mcap: !flight.no_mcap,
                model: flight.model_file(),
                force,
                progress: std::io::stderr().is_terminal(),
            };
            if emit.is_none() && shards != 1 {
                eprintln!(
                    "note: --shards {shards} applies to --emit; a local sweep runs each variant whole"
                );
            }
            let prepared = match aeps_cli::sweep::prepare(&opts) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("error: {e:#}");
                    return ExitCode::from(2);
                }
            };
            if let Some(aeps_cli::sweep::Emit::Slurm) = emit {
                let slurm = std::env::current_exe()
                    .and_then(|cli| Ok((cli, std::env::current_dir()?)))
                    .map(|(cli, workdir)| aeps_cli::sweep::SlurmOptions {
                        cli,
                        workdir,
                        shards,
                        threads: opts.threads,
                    });
                let result = slurm
                    .map_err(anyhow::Error::from)
                    .and_then(|s| aeps_cli::sweep::emit_slurm(&prepared, &s));
                return match result {
                    Ok(script) => {
                        print!("{script}");
                        let path = prepared.dir.join("slurm").join("aeps-sweep.sbatch");
                        eprintln!(
                            "wrote {} variants and {}; submit with: bash {} submit",
                            prepared.manifest.variants.len(),
                            path.display(),
                            path.display()
                        );
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        ExitCode::from(2)
                    }
                };
            }
            install_interrupt_handler();
            match aeps_cli::sweep::run_local(&prepared, &opts) {
                Ok(aeps_cli::sweep::LocalOutcome::Done(t)) => {
                    print!("{}", t.text);
                    println!("\noutputs in {}", prepared.dir.display());
                    ExitCode::SUCCESS
                }
                Ok(aeps_cli::sweep::LocalOutcome::Interrupted { label, summary }) => {
                    eprintln!(
                        "interrupted: variant {label} is partial ({} of {} missions), later variants did not start; its folder: {}",
                        summary.missions_done,
                        summary.missions_planned,
                        prepared.dir.join(&label).display()
                    );
                    ExitCode::from(3)
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Schema => match aeps_cli::schema::schema_text() {
            Ok(t) => {
                print!("{t}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
    }
}
