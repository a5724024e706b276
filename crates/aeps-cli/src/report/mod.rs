//! `aeps-cli report`: plots of a run folder, as PNG and SVG files and one
//! self-contained `report.html`, written to `RUN_DIR/report/` (or `--out DIR`).
//!
//! | file | from | what |
//! |---|---|---|
//! | `power-<mission>.{png,svg}` | the mission's MCAP, `/power` | power per source (fuel cell, battery, capacitor), load and unmet load, and the SOC of capacitor and battery over time: the paper's power-distribution figure |
//! | `predictor-<mission>.{png,svg}` | AEPS missions' MCAP, `/power` | predicted (`predicted_w`) against flown (`load_w`) power over time, and the error |
//! | `trajectory-<mission>.{png,svg}` | the mission's MCAP, `/tf`, `/scene/static`, `/scene`, `/decisions`, `/events` | top-down: the flown path, buildings, moving obstacles' tracks, threat replans and warning events |
//! | `predictor-scatter.{png,svg}` | up to [`SCATTER_MISSIONS`] AEPS MCAPs | predicted against flown power, every sample (thinned to [`SCATTER_POINTS`]) |
//! | `dist-<metric>.{png,svg}` | trials.csv | strip plot per case: one dot per mission (filled: success), mean and 95 % interval |
//! | `predictor-reliability.{png,svg}` | the model file run.json names | the reliability diagram of the learned predictor the run flew, as its model file records it (validation and test splits), when the file is still the one the run read |
//! | `report.html` | all of the above | the summary table and the PNGs as `data:` URIs, no external resources |
//!
//! A sweep folder (one with `sweep.json`) gets heatmaps instead, one cell per variant
//! ([`sweep`]). A model file (`aeps-cli report models/bnn.json`) gets its reliability
//! diagram, in `--out DIR` or beside the file (`models/bnn-report/`).
//!
//! A mission is named as its MCAP file is, without folder and extension:
//! `trial-00000-aeps`. By default the report plots the lowest trial of each case.
//! A run made with `--no-mcap` has no time series: the report skips those plots and
//! says so.
//!
//! **Determinism.** Text is drawn with an embedded font (DejaVu Sans, pure-Rust
//! rasterizer), no system font is looked up, nothing depends on the clock or the host:
//! the same run folder gives byte-identical files.
//!
//! The parts: `series` reads the time series, `plots` draws the figures, `html` writes
//! the page.

mod html;
mod plots;
mod reliability;
mod series;
pub mod sweep;
mod trajectory;

pub use html::{base64, html_escape};
pub use series::{PowerSeries, read_power_series};
pub use trajectory::{Trajectory, read_trajectory};

use crate::columns::{TrialRow, metric, mission_id};
use crate::mcap_log::TOPIC_POWER;
use crate::run_folder::{
    REPORT_DIR, RunFolder, is_report_file, read_run_folder, remove_files, write_atomic,
};
use crate::stats::estimate;
use aeps_sim::mission::Outcome;
use aeps_sim::plan::Case;
use anyhow::{Context, Result, anyhow, bail};
use plots::{
    DistFigure, PowerFigure, PredictorFigure, Rendered, ScatterFigure, Strip, TrajectoryFigure,
    describe, register_font, render,
};
use std::path::PathBuf;

/// AEPS missions read for the predicted-vs-flown scatter plot (lowest trials first).
pub const SCATTER_MISSIONS: usize = 10;
/// Most points drawn in the scatter plot (every k-th sample beyond that).
pub const SCATTER_POINTS: usize = 6000;
/// Metrics given a distribution plot, from trials.csv.
pub const DIST_METRICS: [(&str, &str); 4] = [
    ("duration_s", "mission duration (s)"),
    ("safety_min_m", "safety S_min (m)"),
    ("agility", "agility A"),
    ("predictor_mae_w", "predictor MAE (W)"),
];

/// What to report on.
#[derive(Clone, Debug, Default)]
pub struct ReportOptions {
    /// The run folder (as written by `aeps-cli run` or `aeps-cli merge`).
    pub run_dir: PathBuf,
    /// Missions to plot over time, e.g. `trial-00000-aeps`; empty: the lowest trial of
    /// each case.
    pub missions: Vec<String>,
    /// Folder to write the report to (created if missing); `None`: `RUN_DIR/report`.
    /// Only the report's own files there are replaced.
    pub out: Option<PathBuf>,
}

/// What [`report`] wrote.
#[derive(Clone, Debug)]
pub struct ReportOutcome {
    /// The report's folder: `--out`, else `RUN_DIR/report`.
    pub dir: PathBuf,
    /// Files written, relative to [`ReportOutcome::dir`], in order.
    pub files: Vec<String>,
    /// What was skipped and why.
    pub notes: Vec<String>,
}

/// Parse a mission name: `trial-00000-aeps`, also with `mcap/` and `.mcap` around it.
pub fn parse_mission_id(s: &str) -> Result<(u64, Case)> {
    let bare = s
        .trim()
        .trim_start_matches("mcap/")
        .trim_end_matches(".mcap");
    let bad = || {
        anyhow!(
            "--missions: {s:?} is not a mission name like trial-00000-aeps or trial-00003-normal"
        )
    };
    let rest = bare.strip_prefix("trial-").ok_or_else(bad)?;
    let (num, case) = rest.split_once('-').ok_or_else(bad)?;
    let trial: u64 = num.parse().map_err(|_| bad())?;
    let case = Case::ALL
        .into_iter()
        .find(|c| c.file_stem() == case)
        .ok_or_else(bad)?;
    Ok((trial, case))
}

fn select_missions(folder: &RunFolder, asked: &[String]) -> Result<Vec<(u64, Case)>> {
    if asked.is_empty() {
        let mut out = Vec::new();
        for case in &folder.header.run.cases {
            if let Some(((t, c), _)) = folder.rows.iter().find(|((_, c), _)| c == case) {
                out.push((*t, *c));
            }
        }
        return Ok(out);
    }
    let mut out = Vec::new();
    for s in asked {
        let key = parse_mission_id(s)?;
        if !folder.rows.contains_key(&key) {
            let have: Vec<String> = folder
                .rows
                .keys()
                .take(6)
                .map(|(t, c)| mission_id(*t, *c))
                .collect();
            let more = if folder.rows.len() > have.len() {
                ", ..."
            } else {
                ""
            };
            bail!(
                "--missions: {} is not in {}/trials.csv (missions there: {}{more})",
                mission_id(key.0, key.1),
                folder.dir.display(),
                have.join(", ")
            );
        }
        if !out.contains(&key) {
            out.push(key);
        }
    }
    Ok(out)
}

fn read_series(folder: &RunFolder, row: &TrialRow) -> Result<PowerSeries> {
    let path = folder.dir.join(&row.mcap);
    if !path.is_file() {
        bail!(
            "{} is missing (trials.csv lists it for {})",
            path.display(),
            mission_id(row.result.trial, row.result.case)
        );
    }
    read_power_series(&path)
}

/// The figures and notes of a report, as they are made.
struct Page {
    /// `RUN_DIR/report`.
    dir: PathBuf,
    figures: Vec<Rendered>,
    notes: Vec<String>,
}

impl Page {
    fn new(dir: PathBuf) -> Self {
        Page {
            dir,
            figures: Vec::new(),
            notes: Vec::new(),
        }
    }

    fn note(&mut self, n: impl Into<String>) {
        self.notes.push(n.into());
    }

    /// Write `report.html` (the page `html` makes of the figures and notes) and say
    /// what the report wrote.
    fn finish(self, html: impl FnOnce(&[Rendered], &[String]) -> String) -> Result<ReportOutcome> {
        let Page {
            dir,
            figures,
            notes,
        } = self;
        write_atomic(&dir.join("report.html"), html(&figures, &notes).as_bytes())?;
        Ok(outcome(dir, figures.iter().map(|f| f.stem.as_str()), notes))
    }
}

/// Power and predictor time series of the chosen missions.
fn mission_figures(page: &mut Page, folder: &RunFolder, chosen: &[(u64, Case)]) -> Result<()> {
    for key in chosen {
        let row = &folder.rows[key];
        let id = mission_id(key.0, key.1);
        let s = read_series(folder, row)?;
        if s.t_s.is_empty() {
            page.note(format!(
                "{id}: its MCAP holds no {TOPIC_POWER} messages; no time series."
            ));
            continue;
        }
        let mission = describe(&row.result);
        let cap = format!(
            "Power at the bus by source, load and unmet load, and capacitor and battery SOC over time, {}, from {}.",
            mission, row.mcap
        );
        let fig = PowerFigure {
            mission: mission.clone(),
            s: &s,
        };
        page.figures
            .push(render(&page.dir, &format!("power-{id}"), cap, &fig)?);
        let path = folder.dir.join(&row.mcap);
        let t = read_trajectory(&path)?;
        let cap = format!(
            "Top-down view of the flown path with the buildings near it, the tracks of the moving obstacles, the threat replans (at the UAV's position when it replanned) and the warning and error events, {}, from {}.",
            mission, row.mcap
        );
        let fig = TrajectoryFigure {
            mission: mission.clone(),
            t: &t,
        };
        page.figures
            .push(render(&page.dir, &format!("trajectory-{id}"), cap, &fig)?);
        if key.1.predicts() {
            let cap = format!(
                "The current plan's predicted power for now (predicted_w) against the power flown (load_w), and their difference, {mission}."
            );
            let fig = PredictorFigure {
                result: &row.result,
                s: &s,
            };
            page.figures
                .push(render(&page.dir, &format!("predictor-{id}"), cap, &fig)?);
        }
    }
    Ok(())
}

/// Predicted against flown power of the lowest AEPS trials.
fn scatter_figure(page: &mut Page, folder: &RunFolder) -> Result<()> {
    let aeps: Vec<&TrialRow> = folder
        .rows
        .values()
        .filter(|r| r.result.case == Case::AEPS)
        .take(SCATTER_MISSIONS)
        .collect();
    if aeps.is_empty() {
        page.note("The run has no AEPS missions: no predicted-vs-flown plots.");
        return Ok(());
    }
    let mut all = Vec::new();
    let (mut sum, mut n) = (0.0, 0usize);
    for r in &aeps {
        let s = read_series(folder, r)?;
        for (l, p) in s.load_w.iter().zip(&s.predicted_w) {
            if l.is_finite() && p.is_finite() {
                all.push((*l, *p));
                sum += (p - l).abs();
                n += 1;
            }
        }
    }
    if all.is_empty() {
        page.note(
            "The AEPS missions' MCAPs hold no predicted power: no predicted-vs-flown scatter plot.",
        );
        return Ok(());
    }
    let stride = all.len().div_ceil(SCATTER_POINTS);
    let points: Vec<(f64, f64)> = all.iter().step_by(stride).copied().collect();
    let fig = ScatterFigure {
        points,
        missions: aeps.len(),
        samples: all.len(),
        mae_w: sum / n as f64,
    };
    let cap = format!(
        "Predicted (predicted_w) against flown (load_w) power of every logged sample of the {} AEPS mission(s) with the lowest trial numbers (at most {SCATTER_MISSIONS}); the line is a perfect prediction.",
        aeps.len()
    );
    page.figures
        .push(render(&page.dir, "predictor-scatter", cap, &fig)?);
    Ok(())
}

/// One strip plot per [`DIST_METRICS`] metric, from trials.csv.
fn dist_figures(page: &mut Page, folder: &RunFolder) -> Result<()> {
    for (m, label) in DIST_METRICS {
        let Some(metric) = metric(m) else {
            bail!("report: {m} is no metric of trials.csv (a bug)");
        };
        let strips: Vec<Strip> = folder
            .header
            .run
            .cases
            .iter()
            .map(|case| {
                let points: Vec<(u64, f64, bool)> = folder
                    .rows
                    .values()
                    .filter(|r| r.result.case == *case)
                    .map(|r| {
                        let ok = r.result.outcome == Outcome::Success;
                        (r.result.trial, metric.value(&r.result), ok)
                    })
                    .filter(|p| p.1.is_finite())
                    .collect();
                // Seeded as summary.json's estimate of the metric, so the two agree.
                let seed = crate::summary::seed_of(
                    aeps_sim::seeds::Seeds::new(folder.header.run.master_seed),
                    &["estimate", case.name(), m],
                );
                let est = estimate(&points.iter().map(|p| p.1).collect::<Vec<_>>(), seed);
                Strip {
                    case: *case,
                    points,
                    est,
                }
            })
            .filter(|s| !s.points.is_empty())
            .collect();
        if strips.is_empty() {
            if !folder.rows.is_empty() {
                page.note(format!(
                    "No finite {m} values in trials.csv: no distribution plot of it."
                ));
            }
            continue;
        }
        let cap =
            format!("Distribution of {label} ({m} in trials.csv) per case, one dot per mission.");
        let fig = DistFigure { label, strips };
        page.figures
            .push(render(&page.dir, &format!("dist-{m}"), cap, &fig)?);
    }
    Ok(())
}

/// The report's folder (`--out`, else `RUN_DIR/report`), made ready: the files an
/// earlier report wrote are removed (a smaller choice leaves no stale plots), other
/// files stay.
fn report_dir(opts: &ReportOptions) -> Result<PathBuf> {
    let dir = opts
        .out
        .clone()
        .unwrap_or_else(|| opts.run_dir.join(REPORT_DIR));
    remove_files(&dir, is_report_file)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir)
}

/// What a report wrote: each figure's PNG and SVG, in order, then `report.html`.
fn outcome<'a>(
    dir: PathBuf,
    stems: impl Iterator<Item = &'a str>,
    notes: Vec<String>,
) -> ReportOutcome {
    let mut files: Vec<String> = stems
        .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
        .collect();
    files.push("report.html".to_string());
    ReportOutcome { dir, files, notes }
}

/// The report of a model file alone: its reliability diagram, in `--out` or beside it
/// (`models/bnn.json`: `models/bnn-report/`).
fn model_report(opts: &ReportOptions) -> Result<ReportOutcome> {
    let path = &opts.run_dir;
    let kind = aeps_nn::model_kind(path).with_context(|| {
        format!(
            "{} is a file, so no run or sweep folder; as a model file it does not read",
            path.display()
        )
    })?;
    register_font()?;
    let dir = match &opts.out {
        Some(d) => d.clone(),
        None => {
            let stem = path
                .file_stem()
                .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
            path.with_file_name(format!("{stem}-report"))
        }
    };
    let dir = report_dir(&ReportOptions {
        out: Some(dir),
        ..opts.clone()
    })?;
    let mut page = Page::new(dir);
    let name = format!("{} ({})", kind.as_str(), path.display());
    reliability::model_figure(&mut page, path, &name)?;
    page.finish(|figures, notes| html::model_html(&name, figures, notes))
}

/// Write the report of `opts.run_dir` into `RUN_DIR/report/` (a sweep folder's
/// heatmaps, [`sweep`]; a model file's reliability diagram).
pub fn report(opts: &ReportOptions) -> Result<ReportOutcome> {
    if opts.run_dir.join(crate::sweep::MANIFEST).is_file() {
        return sweep::report(opts);
    }
    if opts.run_dir.is_file() {
        return model_report(opts);
    }
    let folder = read_run_folder(&opts.run_dir)?;
    let summary = folder.summary();
    let chosen = select_missions(&folder, &opts.missions)?;
    register_font()?;
    let mut page = Page::new(report_dir(opts)?);
    if folder.rows.is_empty() {
        page.note("trials.csv holds no missions yet: nothing to plot.");
    } else if !folder.has_mcap() {
        page.note("This run wrote no MCAP logs (--no-mcap): the per-mission power, SOC and predictor time-series plots are skipped.");
    } else {
        mission_figures(&mut page, &folder, &chosen)?;
        scatter_figure(&mut page, &folder)?;
    }
    if folder.header.run.cases.iter().any(|c| c.predicts()) {
        reliability::run_figure(&mut page, &folder.dir)?;
    }
    dist_figures(&mut page, &folder)?;
    page.finish(|figures, notes| html::html(&summary, figures, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_names_round_trip() {
        assert_eq!(
            parse_mission_id("trial-00012-aeps").unwrap(),
            (12, Case::AEPS)
        );
        assert_eq!(
            parse_mission_id("mcap/trial-00003-normal.mcap").unwrap(),
            (3, Case::Normal)
        );
        assert_eq!(mission_id(12, Case::AEPS), "trial-00012-aeps");
        assert!(parse_mission_id("trial-1-fast").is_err());
        assert!(parse_mission_id("00001-aeps").is_err());
    }

    #[test]
    fn distribution_plots_are_of_metrics() {
        for (m, _) in DIST_METRICS {
            assert!(
                metric(m).is_some(),
                "{m} is no numeric column of trials.csv"
            );
        }
    }
}
