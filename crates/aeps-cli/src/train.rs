//! `aeps-cli train`: generate a dataset from simulated missions, train the BNN and
//! the GNN, and print the evaluation table against the flown (simulated) power.

use aeps_core::predictor::{PhysicsPredictor, PowerPredictor};
use aeps_nn::{
    BnnTrainConfig, Dataset, GnnTrainConfig, Label, SplitConfig, comparison_table, evaluate,
    paper_comparison, train_bnn_with_validation, train_gnn_with_validation,
};
use aeps_nn::{Reliability, reliability::reliability};
use aeps_sim::scenario::Scenario;
use anyhow::{Context, Result};
use std::path::Path;

/// Options of a training run.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Missions whose plans are labelled.
    pub trials: u64,
    /// Keep every n-th plan of a mission.
    pub plan_stride: usize,
    /// Seed of initialisation, batches and weight draws.
    pub seed: u64,
    /// Seed of the split by mission.
    pub split_seed: u64,
    /// Label to train on.
    pub label: Label,
    /// The command that regenerates the dataset and the models (recorded in them).
    pub command: String,
}

/// The source commit this binary was built from (`unknown` outside a git checkout).
pub const SOURCE_COMMIT: &str = env!("AEPS_SOURCE_COMMIT");

/// Generate, train, evaluate, save. Returns the printed report.
pub fn train(
    sc: &Scenario,
    opts: &TrainOptions,
    out: &Path,
    gnn_out: &Path,
    dataset_out: &Path,
) -> Result<String> {
    let samples = aeps_sim::dataset::generate(sc, 0..opts.trials, opts.plan_stride)
        .context("generating the dataset")?;
    let data = Dataset::new(samples).context("building the dataset")?;
    data.write_csv(dataset_out)
        .with_context(|| format!("writing {}", dataset_out.display()))?;
    let split = data
        .split(&SplitConfig {
            seed: opts.split_seed,
            ..SplitConfig::default()
        })
        .context("splitting the dataset")?;
    let bcfg = BnnTrainConfig {
        seed: opts.seed,
        label: opts.label,
        ..BnnTrainConfig::default()
    };
    let (bnn, brep) = train_bnn_with_validation(&split.train, &split.validation, &bcfg)
        .context("training the BNN")?;
    let gcfg = GnnTrainConfig {
        seed: opts.seed,
        label: opts.label,
        ..GnnTrainConfig::default()
    };
    let (gnn, grep) = train_gnn_with_validation(&split.train, &split.validation, &gcfg)
        .context("training the GNN")?;
    let provenance = aeps_nn::Provenance {
        planner_version: aeps_sim::plan::PLANNER_VERSION,
        command: opts.command.clone(),
        commit: SOURCE_COMMIT.to_string(),
    };
    // The diagrams measure the intervals on validation and held-out test data; nothing
    // is fitted to them.
    let rel_seed = opts.seed ^ RELIABILITY_SEED;
    let brel = reliability(&bnn, &split.validation, &split.test, rel_seed)?;
    let grel = reliability(&gnn, &split.validation, &split.test, rel_seed)?;
    let rel_lines = reliability_lines(&[("bnn", &brel), ("gnn", &grel)]);
    let bnn = bnn
        .with_provenance(provenance.clone())
        .with_reliability(brel);
    let gnn = gnn.with_provenance(provenance).with_reliability(grel);
    bnn.save(out)
        .with_context(|| format!("saving {}", out.display()))?;
    gnn.save(gnn_out)
        .with_context(|| format!("saving {}", gnn_out.display()))?;
    let physics = PhysicsPredictor::new(*sc.model());
    let eb = evaluate(&bnn, &split.test)?;
    let eg = evaluate(&gnn, &split.test)?;
    let ep = evaluate(&physics, &split.test)?;
    let mut r = String::new();
    r.push_str(&format!(
        "dataset: {} knots in {} trajectories from {} missions of {} (hash {}), written to {}\n",
        data.len(),
        data.num_trajectories(),
        opts.trials,
        sc.name,
        &data.hash()[..16],
        dataset_out.display()
    ));
    r.push_str(&format!(
        "split by mission (split seed {}): train {} / validation {} / test {} knots; BNN {} epochs (best {}), GNN {} epochs (best {})\n\n",
        opts.split_seed,
        split.train.len(),
        split.validation.len(),
        split.test.len(),
        brep.epochs,
        brep.best_epoch,
        grep.epochs,
        grep.best_epoch
    ));
    r.push_str("held-out test set, errors against the flown (simulated) power:\n");
    r.push_str(&comparison_table(&[
        ("bnn", eb),
        ("gnn", eg),
        ("physics", ep),
    ]));
    r.push_str(&format!("\n{}\n", paper_comparison(&eb, &eg)));
    r.push_str(&rel_lines);
    r.push_str(&format!(
        "models: {} (bnn), {} (gnn)\n",
        out.display(),
        gnn_out.display()
    ));
    Ok(r)
}

/// Mixed into `--seed` for the reliability diagrams' bootstrap.
const RELIABILITY_SEED: u64 = 0x7265_6c69_6162_6c65;

/// The reliability lines of `train`'s report: per model and split, the observed share
/// at the 50, 90 and 95 % levels and the mean gap to the diagonal.
fn reliability_lines(models: &[(&str, &Reliability)]) -> String {
    let mut r = String::from(
        "reliability (share of flown power inside the predicted 50 / 90 / 95 % intervals; mean |observed - nominal| over 11 levels):\n",
    );
    for (name, rel) in models {
        for c in &rel.curves {
            let at = |l: f64| c.at(&rel.levels, l).map_or(f64::NAN, |x| 100.0 * x);
            r.push_str(&format!(
                "  {name} {:<10} {:>5.1} / {:>5.1} / {:>5.1} %, gap {:.1} pp ({} knots, {} plans)\n",
                c.split,
                at(0.5),
                at(0.9),
                at(0.95),
                100.0 * c.mean_gap(&rel.levels),
                c.knots,
                c.plans
            ));
        }
    }
    r
}

/// Options of the predictor study (`aeps-cli train --study`).
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// Missions of the scenario whose plans are trained and tested on.
    pub trials: u64,
    /// Keep every n-th plan of a mission.
    pub plan_stride: usize,
    /// Initialisation seeds `0..seeds`.
    pub seeds: u64,
    /// Split seeds `0..splits`.
    pub splits: u64,
    /// Missions of the other scenario.
    pub other_trials: u64,
}

/// Bootstrap resamples of the study's plan-level intervals.
pub const STUDY_RESAMPLES: usize = 1000;

/// One predictor's results over the study's runs.
#[derive(Default)]
struct Runs {
    test: Vec<aeps_nn::study::StudySummary>,
    other: Vec<aeps_nn::study::StudySummary>,
    /// Plan-level bootstrap intervals of the first run's test set.
    first_intervals: Option<[(f64, f64); 6]>,
    /// The epistemic share of the predictive variance on each run's test set (the BNN
    /// only).
    epistemic_share: Vec<f64>,
}

/// `mean [min, max]` of the finite values.
fn spread(values: impl Iterator<Item = f64>, scale: f64, digits: usize) -> String {
    let v: Vec<f64> = values
        .filter(|x| x.is_finite())
        .map(|x| x * scale)
        .collect();
    if v.is_empty() {
        return "-".into();
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{mean:.digits$} [{lo:.digits$}, {hi:.digits$}]")
}

/// Study the predictors: train the BNN and the GNN for every (split seed, seed) on the
/// plans of `opts.trials` missions of `sc` (split by mission), and evaluate them and the
/// physics predictor on each run's test set and on every plan of `opts.other_trials`
/// missions of `other`. Returns the printed report. Writes nothing.
pub fn study(sc: &Scenario, other: &Scenario, opts: &StudyOptions) -> Result<String> {
    use aeps_nn::study::{bootstrap, plan_stats, summarize};
    let started = std::time::Instant::now();
    let data = Dataset::new(
        aeps_sim::dataset::generate(sc, 0..opts.trials, opts.plan_stride)
            .context("generating the dataset")?,
    )
    .context("building the dataset")?;
    let other_data = Dataset::new(
        aeps_sim::dataset::generate(other, 0..opts.other_trials, opts.plan_stride)
            .context("generating the other scenario's dataset")?,
    )
    .context("building the other scenario's dataset")?;
    let p_max = sc.budget().p_max_w;
    let physics = PhysicsPredictor::new(*sc.model());
    let other_physics = PhysicsPredictor::new(*other.model());
    let mut runs: [Runs; 3] = Default::default();
    let mut epochs = Vec::new();
    for split_seed in 0..opts.splits {
        let split = data
            .split(&SplitConfig {
                seed: split_seed,
                ..SplitConfig::default()
            })
            .context("splitting the dataset")?;
        let test_features: Vec<_> = split.test.samples().iter().map(|s| s.features).collect();
        for seed in 0..opts.seeds {
            let (bnn, brep) = train_bnn_with_validation(
                &split.train,
                &split.validation,
                &BnnTrainConfig {
                    seed,
                    ..BnnTrainConfig::default()
                },
            )
            .context("training the BNN")?;
            let (gnn, grep) = train_gnn_with_validation(
                &split.train,
                &split.validation,
                &GnnTrainConfig {
                    seed,
                    ..GnnTrainConfig::default()
                },
            )
            .context("training the GNN")?;
            epochs.push((split_seed, seed, brep.best_epoch, grep.best_epoch));
            let (epistemic, aleatoric) = bnn.variance_split(&test_features);
            runs[0]
                .epistemic_share
                .push(epistemic / (epistemic + aleatoric));
            type Pair<'a> = (&'a dyn PowerPredictor, &'a dyn PowerPredictor);
            let models: [Pair<'_>; 3] = [(&bnn, &bnn), (&gnn, &gnn), (&physics, &other_physics)];
            for (i, (r, (on_test, on_other))) in runs.iter_mut().zip(models).enumerate() {
                // The physics predictor has no seed: one run per split, and one on the
                // other scenario.
                let is_physics = i == 2;
                if is_physics && seed != 0 {
                    continue;
                }
                let plans = plan_stats(on_test, &split.test, p_max)?;
                if r.first_intervals.is_none() {
                    r.first_intervals = Some(bootstrap(&plans, STUDY_RESAMPLES, 0));
                }
                r.test.push(summarize(&plans));
                if !is_physics || split_seed == 0 {
                    r.other.push(summarize(&plan_stats(
                        on_other,
                        &other_data,
                        other.budget().p_max_w,
                    )?));
                }
            }
        }
    }
    let mut r = format!(
        "predictor study: {} knots in {} plans of {} missions of {} (split by mission into train / validation / test), {} split seeds x {} seeds; the other scenario {}: {} knots in {} plans of {} missions, never trained on; P_max {} W; {:.0} s\n",
        data.len(),
        data.num_trajectories(),
        opts.trials,
        sc.name,
        opts.splits,
        opts.seeds,
        other.name,
        other_data.len(),
        other_data.num_trajectories(),
        opts.other_trials,
        p_max,
        started.elapsed().as_secs_f64()
    );
    r.push_str(&format!(
        "best epochs (split seed, seed: BNN / GNN): {}\n\n",
        epochs
            .iter()
            .map(|(k, s, b, g)| format!("{k},{s}: {b} / {g}"))
            .collect::<Vec<_>>()
            .join("; ")
    ));
    r.push_str(&study_table(&runs));
    Ok(r)
}

/// The study's table: each metric's mean [min, max] over the runs, per predictor.
fn study_table(runs: &[Runs; 3]) -> String {
    use aeps_nn::study::StudySummary;
    type Get = fn(&StudySummary) -> f64;
    let rows: [(&str, bool, Get, f64, usize); 17] = [
        ("test MAE (W)", false, |s| s.all.mae_w, 1.0, 3),
        ("test RMSE (W)", false, |s| s.all.rmse_w, 1.0, 3),
        ("test max error (W)", false, |s| s.all.max_error_w, 1.0, 1),
        ("test NLL", false, |s| s.all.nll, 1.0, 3),
        (
            "test coverage 50 % (%)",
            false,
            |s| s.all.coverage[0],
            100.0,
            1,
        ),
        (
            "test coverage 90 % (%)",
            false,
            |s| s.all.coverage[1],
            100.0,
            1,
        ),
        (
            "test coverage 95 % (%)",
            false,
            |s| s.all.coverage[2],
            100.0,
            1,
        ),
        ("above P_max: knots", false, |s| s.above.n as f64, 1.0, 0),
        ("above P_max: MAE (W)", false, |s| s.above.mae_w, 1.0, 3),
        ("above P_max: NLL", false, |s| s.above.nll, 1.0, 3),
        (
            "above P_max: coverage 95 % (%)",
            false,
            |s| s.above.coverage[2],
            100.0,
            1,
        ),
        (
            "deficit plans (flown or predicted)",
            false,
            |s| s.deficit.plans as f64,
            1.0,
            0,
        ),
        (
            "deficit energy MAE (J)",
            false,
            |s| s.deficit.energy_mae_j,
            1.0,
            2,
        ),
        (
            "deficit peak MAE (W)",
            false,
            |s| s.deficit.peak_mae_w,
            1.0,
            2,
        ),
        ("other scenario: MAE (W)", true, |s| s.all.mae_w, 1.0, 3),
        ("other scenario: NLL", true, |s| s.all.nll, 1.0, 3),
        (
            "other scenario: coverage 95 % (%)",
            true,
            |s| s.all.coverage[2],
            100.0,
            1,
        ),
    ];
    let names = ["bnn", "gnn", "physics"];
    let mut o = format!(
        "mean [min, max] over the runs (physics: one run per split; on the other scenario, one)\n{:<36}",
        "metric"
    );
    for n in names {
        o.push_str(&format!("  {n:<28}"));
    }
    o.push('\n');
    for (label, on_other, get, scale, digits) in rows {
        o.push_str(&format!("{label:<36}"));
        for r in runs {
            let set = if on_other { &r.other } else { &r.test };
            o.push_str(&format!(
                "  {:<28}",
                spread(set.iter().map(get), scale, digits)
            ));
        }
        o.push('\n');
    }
    o.push_str(&format!("{:<36}", "epistemic share of variance (%)"));
    for r in runs {
        o.push_str(&format!(
            "  {:<28}",
            spread(r.epistemic_share.iter().copied(), 100.0, 1)
        ));
    }
    o.push('\n');
    o.push_str(&format!(
        "\nfirst run (split seed 0, seed 0), test set, 95 % plan-level bootstrap ({STUDY_RESAMPLES} resamples of its plans):\n"
    ));
    let labels = [
        "MAE (W)",
        "RMSE (W)",
        "NLL",
        "coverage 50 % (%)",
        "coverage 90 % (%)",
        "coverage 95 % (%)",
    ];
    for (i, label) in labels.iter().enumerate() {
        o.push_str(&format!("{label:<36}"));
        for r in runs {
            let scale = if i >= 3 { 100.0 } else { 1.0 };
            let cell = r.first_intervals.map_or("-".to_string(), |b| {
                format!("[{:.3}, {:.3}]", b[i].0 * scale, b[i].1 * scale)
            });
            o.push_str(&format!("  {cell:<28}"));
        }
        o.push('\n');
    }
    o.lines().map(str::trim_end).collect::<Vec<_>>().join("\n") + "\n"
}
