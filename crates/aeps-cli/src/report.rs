//! `aeps-cli report`: plots of a run folder, as PNG and SVG files and one
//! self-contained `report.html`, written to `RUN_DIR/report/`.
//!
//! | file | from | what |
//! |---|---|---|
//! | `power-<mission>.{png,svg}` | the mission's MCAP, `/power` | power per source (fuel cell, battery, capacitor), load and unmet load, and the SOC of capacitor and battery over time: the paper's power-distribution figure |
//! | `predictor-<mission>.{png,svg}` | AEPS missions' MCAP, `/power` | predicted (`predicted_w`) against flown (`load_w`) power over time, and the error |
//! | `predictor-scatter.{png,svg}` | up to [`SCATTER_MISSIONS`] AEPS MCAPs | predicted against flown power, every sample (thinned to [`SCATTER_POINTS`]) |
//! | `dist-<metric>.{png,svg}` | trials.csv | strip plot per case: one dot per mission (filled: success), mean and 95 % interval |
//! | `report.html` | all of the above | the summary table and the PNGs as `data:` URIs, no external resources |
//!
//! A mission is named as its MCAP file is, without folder and extension:
//! `trial-00000-aeps`. By default the report plots the lowest trial of each case.
//! A run made with `--no-mcap` has no time series: the report skips those plots and
//! says so.
//!
//! **Determinism.** Text is drawn with an embedded font (DejaVu Sans, pure-Rust
//! rasterizer), no system font is looked up, nothing depends on the clock or the host:
//! the same run folder gives byte-identical files.

use crate::columns::{TrialRow, metric, mission_id, summary_metrics};
use crate::mcap_log::TOPIC_POWER;
use crate::run_folder::{
    REPORT_DIR, RunFolder, is_report_file, read_run_folder, remove_files, write_atomic,
};
use crate::stats::{Estimate, estimate};
use crate::summary::{Summary, change_text, pct, table};
use aeps_sim::mission::{MissionResult, Outcome};
use aeps_sim::plan::Case;
use anyhow::{Context, Result, anyhow, bail};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Deserialize;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The font of every plot (DejaVu Sans 2.37, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// Font family name the plots ask for.
const FAMILY: &str = "sans-serif";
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
}

/// What [`report`] wrote.
#[derive(Clone, Debug)]
pub struct ReportOutcome {
    /// `RUN_DIR/report`.
    pub dir: PathBuf,
    /// Files written, relative to [`ReportOutcome::dir`], in order.
    pub files: Vec<String>,
    /// What was skipped and why.
    pub notes: Vec<String>,
}

/// One `/power` series of a mission, in time order (NaN where a value was null).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PowerSeries {
    /// Simulation time (s).
    pub t_s: Vec<f64>,
    /// Load demanded by the propulsion (W).
    pub load_w: Vec<f64>,
    /// Fuel cell output (W).
    pub fuel_cell_w: Vec<f64>,
    /// Battery output (W, < 0 charging).
    pub battery_w: Vec<f64>,
    /// Capacitor output (W, < 0 charging).
    pub capacitor_w: Vec<f64>,
    /// Load not served (W).
    pub unmet_w: Vec<f64>,
    /// Battery state of charge.
    pub battery_soc: Vec<f64>,
    /// Capacitor state of charge.
    pub capacitor_soc: Vec<f64>,
    /// Predicted power for now from the current plan (W; NaN without a prediction).
    pub predicted_w: Vec<f64>,
}

/// A `/power` message as far as the report reads it.
#[derive(Deserialize)]
struct PowerMessage {
    t_s: f64,
    load_w: Option<f64>,
    fuel_cell_w: Option<f64>,
    battery_w: Option<f64>,
    capacitor_w: Option<f64>,
    unmet_w: Option<f64>,
    battery_soc: Option<f64>,
    capacitor_soc: Option<f64>,
    predicted_w: Option<f64>,
}

/// Read the `/power` topic of an MCAP file written by [`crate::mcap_log::McapLogger`],
/// CRCs checked.
pub fn read_power_series(path: &Path) -> Result<PowerSeries> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true),
    );
    let mut power_channels = Vec::new();
    let mut messages: Vec<(u64, PowerMessage)> = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.with_context(|| format!("{}: not a readable MCAP file", path.display()))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = file
                    .read(reader.insert(need))
                    .with_context(|| format!("cannot read {}", path.display()))?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => match mcap::parse_record(opcode, data)
                .with_context(|| format!("{}: bad record", path.display()))?
            {
                Record::Channel(c) if c.topic == TOPIC_POWER => {
                    if c.message_encoding != "json" {
                        bail!(
                            "{}: {TOPIC_POWER} is {} encoded, expected json",
                            path.display(),
                            c.message_encoding
                        );
                    }
                    power_channels.push(c.id);
                }
                Record::Message { header, data } if power_channels.contains(&header.channel_id) => {
                    let m: PowerMessage = serde_json::from_slice(&data).with_context(|| {
                        format!("{}: bad {TOPIC_POWER} message", path.display())
                    })?;
                    messages.push((header.log_time, m));
                }
                _ => {}
            },
        }
    }
    if power_channels.is_empty() {
        bail!("{}: no {TOPIC_POWER} channel", path.display());
    }
    messages.sort_by_key(|(t, _)| *t);
    let mut s = PowerSeries::default();
    let v = |x: Option<f64>| x.unwrap_or(f64::NAN);
    for (_, m) in messages {
        s.t_s.push(m.t_s);
        s.load_w.push(v(m.load_w));
        s.fuel_cell_w.push(v(m.fuel_cell_w));
        s.battery_w.push(v(m.battery_w));
        s.capacitor_w.push(v(m.capacitor_w));
        s.unmet_w.push(v(m.unmet_w));
        s.battery_soc.push(v(m.battery_soc));
        s.capacitor_soc.push(v(m.capacitor_soc));
        s.predicted_w.push(v(m.predicted_w));
    }
    Ok(s)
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
    let case = match case {
        "normal" => Case::Normal,
        "aeps" => Case::Aeps,
        _ => return Err(bad()),
    };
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

// ---------------------------------------------------------------------------------
// Drawing.

fn register_font() -> Result<()> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        bail!("the embedded plot font does not load")
    }
}

const C_LOAD: RGBColor = RGBColor(0, 0, 0);
const C_FUEL_CELL: RGBColor = RGBColor(31, 119, 180);
const C_BATTERY: RGBColor = RGBColor(44, 160, 44);
const C_CAPACITOR: RGBColor = RGBColor(255, 127, 14);
const C_UNMET: RGBColor = RGBColor(214, 39, 40);
const C_PREDICTED: RGBColor = RGBColor(148, 103, 189);
const C_GRID: RGBColor = RGBColor(120, 120, 120);

fn case_color(c: Case) -> RGBColor {
    match c {
        Case::Normal => RGBColor(31, 119, 180),
        Case::Aeps => RGBColor(214, 39, 40),
    }
}

type DrawResult = std::result::Result<(), String>;

/// A tick label: at most three decimals, trailing zeros dropped, never `-0`.
fn tick(v: &f64) -> String {
    let t = format!("{v:.3}");
    let t = if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    };
    if t == "-0" { "0".into() } else { t }
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A figure that can draw itself on any plotters backend.
trait Figure {
    /// Pixel size.
    fn size(&self) -> (u32, u32);
    /// Draw on `root` (already white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
}

/// Range of finite values of several series with 4 % padding; `fallback` if none.
fn span<'a>(series: impl IntoIterator<Item = &'a [f64]>, fallback: (f64, f64)) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &x in s.iter().filter(|x| x.is_finite()) {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if !lo.is_finite() {
        return fallback;
    }
    if hi - lo < 1e-9 {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Runs of consecutive finite points of `(t, y)`, for lines with gaps.
fn finite_runs(t: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in t.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draw `(t, y)` as lines, broken where a value is not finite. Keep `width` at 1 for
/// dense series: plotters joins wider polylines with unbounded miters, which spike
/// far out of the plot at sharp turns in the bitmap backend.
fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    t: &[f64],
    y: &[f64],
    color: RGBColor,
    width: u32,
    label: &str,
) -> DrawResult {
    for (i, run) in finite_runs(t, y).into_iter().enumerate() {
        let s = chart
            .draw_series(LineSeries::new(run, color.stroke_width(width)))
            .map_err(err)?;
        if i == 0 {
            s.label(label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        }
    }
    Ok(())
}

fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> DrawResult {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(C_GRID)
        .label_font((FAMILY, 15))
        .draw()
        .map_err(err)
}

fn describe(r: &MissionResult) -> String {
    let mut s = format!(
        "trial {}, {} case: {}, {:.1} s",
        r.trial,
        r.case.name(),
        r.outcome.name(),
        r.duration_s
    );
    if r.outcome != Outcome::Success && !r.detail.is_empty() {
        let d: String = r.detail.chars().take(60).collect();
        s.push_str(&format!(" ({d})"));
    }
    s
}

struct PowerFigure<'a> {
    result: &'a MissionResult,
    s: &'a PowerSeries,
}

impl Figure for PowerFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 820)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.s;
        let t_end = s
            .t_s
            .last()
            .copied()
            .filter(|t| t.is_finite() && *t > 0.0)
            .unwrap_or(1.0);
        let (top, bottom) = root.split_vertically(540);
        let y = span(
            [
                &s.load_w[..],
                &s.fuel_cell_w,
                &s.battery_w,
                &s.capacitor_w,
                &s.unmet_w,
            ],
            (0.0, 1.0),
        );
        let mut c = ChartBuilder::on(&top)
            .caption(
                format!("Power by source: {}", describe(self.result)),
                (FAMILY, 22),
            )
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, y.0..y.1)
            .map_err(err)?;
        c.configure_mesh()
            .y_desc("power at the bus (W)")
            .label_style((FAMILY, 14))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(C_GRID.mix(0.2))
            .draw()
            .map_err(err)?;
        c.draw_series(LineSeries::new(
            [(0.0, 0.0), (t_end, 0.0)],
            C_GRID.stroke_width(1),
        ))
        .map_err(err)?;
        draw_lines(&mut c, &s.t_s, &s.load_w, C_LOAD, 1, "load")?;
        draw_lines(&mut c, &s.t_s, &s.fuel_cell_w, C_FUEL_CELL, 1, "fuel cell")?;
        draw_lines(
            &mut c,
            &s.t_s,
            &s.battery_w,
            C_BATTERY,
            1,
            "battery (< 0 charging)",
        )?;
        draw_lines(
            &mut c,
            &s.t_s,
            &s.capacitor_w,
            C_CAPACITOR,
            1,
            "capacitor (< 0 charging)",
        )?;
        draw_lines(&mut c, &s.t_s, &s.unmet_w, C_UNMET, 1, "unmet load")?;
        legend(&mut c)?;
        let mut c = ChartBuilder::on(&bottom)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, 0.0..1.0)
            .map_err(err)?;
        c.configure_mesh()
            .x_desc("simulation time (s)")
            .y_desc("state of charge")
            .label_style((FAMILY, 14))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(C_GRID.mix(0.2))
            .draw()
            .map_err(err)?;
        draw_lines(
            &mut c,
            &s.t_s,
            &s.capacitor_soc,
            C_CAPACITOR,
            1,
            "capacitor SOC",
        )?;
        draw_lines(&mut c, &s.t_s, &s.battery_soc, C_BATTERY, 1, "battery SOC")?;
        legend(&mut c)
    }
}

/// Mean absolute error of `predicted - load` over samples where both are finite.
fn mae(s: &PowerSeries) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0usize);
    for (p, l) in s.predicted_w.iter().zip(&s.load_w) {
        if p.is_finite() && l.is_finite() {
            sum += (p - l).abs();
            n += 1;
        }
    }
    (if n > 0 { sum / n as f64 } else { f64::NAN }, n)
}

struct PredictorFigure<'a> {
    result: &'a MissionResult,
    s: &'a PowerSeries,
}

impl Figure for PredictorFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 760)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.s;
        let t_end = s
            .t_s
            .last()
            .copied()
            .filter(|t| t.is_finite() && *t > 0.0)
            .unwrap_or(1.0);
        let (m, n) = mae(s);
        let error: Vec<f64> = s
            .predicted_w
            .iter()
            .zip(&s.load_w)
            .map(|(p, l)| p - l)
            .collect();
        let (top, bottom) = root.split_vertically(480);
        let y = span([&s.load_w[..], &s.predicted_w], (0.0, 1.0));
        let mut c = ChartBuilder::on(&top)
            .caption(
                format!(
                    "Predicted vs flown: {}; MAE {m:.2} W ({n} logged samples; {:.2} W every step)",
                    describe(self.result),
                    self.result.predictor_mae_w
                ),
                (FAMILY, 18),
            )
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, y.0..y.1)
            .map_err(err)?;
        c.configure_mesh()
            .y_desc("power (W)")
            .label_style((FAMILY, 14))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(C_GRID.mix(0.2))
            .draw()
            .map_err(err)?;
        draw_lines(&mut c, &s.t_s, &s.load_w, C_LOAD, 1, "flown (load_w)")?;
        draw_lines(
            &mut c,
            &s.t_s,
            &s.predicted_w,
            C_PREDICTED,
            1,
            "predicted (predicted_w)",
        )?;
        legend(&mut c)?;
        let e = span([&error[..]], (-1.0, 1.0));
        let mut c = ChartBuilder::on(&bottom)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, e.0..e.1)
            .map_err(err)?;
        c.configure_mesh()
            .x_desc("simulation time (s)")
            .y_desc("predicted - flown (W)")
            .label_style((FAMILY, 14))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(C_GRID.mix(0.2))
            .draw()
            .map_err(err)?;
        c.draw_series(LineSeries::new(
            [(0.0, 0.0), (t_end, 0.0)],
            C_GRID.stroke_width(1),
        ))
        .map_err(err)?;
        draw_lines(&mut c, &s.t_s, &error, C_UNMET, 1, "error")?;
        legend(&mut c)
    }
}

struct ScatterFigure {
    points: Vec<(f64, f64)>,
    missions: usize,
    samples: usize,
    mae_w: f64,
}

impl Figure for ScatterFigure {
    fn size(&self) -> (u32, u32) {
        (820, 780)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let xs: Vec<f64> = self.points.iter().flat_map(|(a, b)| [*a, *b]).collect();
        let r = span([&xs[..]], (0.0, 1.0));
        let shown = if self.points.len() < self.samples {
            format!(", {} shown", self.points.len())
        } else {
            String::new()
        };
        let mut c = ChartBuilder::on(root)
            .caption(
                format!(
                    "Predicted vs flown, {} AEPS missions: {} samples{shown}, MAE {:.2} W",
                    self.missions, self.samples, self.mae_w
                ),
                (FAMILY, 18),
            )
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(r.0..r.1, r.0..r.1)
            .map_err(err)?;
        c.configure_mesh()
            .x_desc("flown power, load_w (W)")
            .y_desc("predicted power, predicted_w (W)")
            .label_style((FAMILY, 14))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(C_GRID.mix(0.2))
            .draw()
            .map_err(err)?;
        c.draw_series(
            self.points
                .iter()
                .map(|p| Circle::new(*p, 2, C_PREDICTED.mix(0.35).filled())),
        )
        .map_err(err)?;
        c.draw_series(LineSeries::new(
            [(r.0, r.0), (r.1, r.1)],
            C_LOAD.stroke_width(1),
        ))
        .map_err(err)?
        .label("predicted = flown")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], C_LOAD.stroke_width(2)));
        legend(&mut c)
    }
}

/// One case's values of a metric, with trial and success.
struct Strip {
    case: Case,
    points: Vec<(u64, f64, bool)>,
    est: Estimate,
}

struct DistFigure {
    label: &'static str,
    strips: Vec<Strip>,
}

/// Deterministic horizontal offset of a trial's dot in its strip (golden-ratio sequence).
fn jitter(trial: u64) -> f64 {
    let x = (trial as f64 * 0.618_033_988_749_895).fract();
    0.36 * (x - 0.5)
}

impl Figure for DistFigure {
    fn size(&self) -> (u32, u32) {
        (820, 560)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let n = self.strips.len();
        let vals: Vec<f64> = self
            .strips
            .iter()
            .flat_map(|s| {
                s.points
                    .iter()
                    .map(|p| p.1)
                    .chain([s.est.ci_low, s.est.ci_high])
            })
            .collect();
        let y = span([&vals[..]], (0.0, 1.0));
        let names: Vec<String> = self
            .strips
            .iter()
            .map(|s| format!("{} (n = {})", s.case.name(), s.points.len()))
            .collect();
        let mut c = ChartBuilder::on(root)
            .caption(format!("{} per case: dots are missions (hollow: not a success), bar the mean with its 95 % interval", self.label), (FAMILY, 16))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, y.0..y.1)
            .map_err(err)?;
        c.configure_mesh()
            .y_desc(self.label)
            // n + 1 labels over a width of n: the axis picks the integers, one per case.
            .x_labels(n + 1)
            .x_label_formatter(&|x| {
                if (x - x.round()).abs() < 1e-6 && *x >= -1e-6 {
                    names.get(x.round() as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .label_style((FAMILY, 15))
            .y_label_formatter(&tick)
            .axis_desc_style((FAMILY, 16))
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(C_GRID.mix(0.2))
            .draw()
            .map_err(err)?;
        for (i, s) in self.strips.iter().enumerate() {
            let x0 = i as f64;
            let col = case_color(s.case);
            c.draw_series(s.points.iter().map(|(t, v, ok)| {
                let style = if *ok {
                    col.mix(0.7).filled()
                } else {
                    col.stroke_width(2)
                };
                Circle::new((x0 + jitter(*t), *v), 5, style)
            }))
            .map_err(err)?;
            if s.est.mean.is_finite() {
                c.draw_series(LineSeries::new(
                    [(x0 - 0.3, s.est.mean), (x0 + 0.3, s.est.mean)],
                    C_LOAD.stroke_width(3),
                ))
                .map_err(err)?;
            }
            if s.est.ci_low.is_finite() && s.est.ci_high.is_finite() {
                c.draw_series(LineSeries::new(
                    [(x0 + 0.3, s.est.ci_low), (x0 + 0.3, s.est.ci_high)],
                    C_LOAD.stroke_width(2),
                ))
                .map_err(err)?;
                for yv in [s.est.ci_low, s.est.ci_high] {
                    c.draw_series(LineSeries::new(
                        [(x0 + 0.26, yv), (x0 + 0.34, yv)],
                        C_LOAD.stroke_width(2),
                    ))
                    .map_err(err)?;
                }
            }
        }
        Ok(())
    }
}

/// A rendered figure: its PNG bytes (for the HTML) and caption.
struct Rendered {
    stem: String,
    png: Vec<u8>,
    caption: String,
}

fn render(dir: &Path, stem: &str, caption: String, fig: &impl Figure) -> Result<Rendered> {
    let size = fig.size();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{stem}.svg: {e}"))?;
        fig.draw(&root).map_err(|e| anyhow!("{stem}.svg: {e}"))?;
        root.present().map_err(|e| anyhow!("{stem}.svg: {e}"))?;
    }
    write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    let tmp = dir.join(format!(".{stem}.partial.png"));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{stem}.png: {e}"))?;
        fig.draw(&root).map_err(|e| anyhow!("{stem}.png: {e}"))?;
        root.present().map_err(|e| anyhow!("{stem}.png: {e}"))?;
    }
    let png = std::fs::read(&tmp).with_context(|| format!("cannot read {}", tmp.display()))?;
    let path = dir.join(format!("{stem}.png"));
    std::fs::rename(&tmp, &path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(Rendered {
        stem: stem.to_string(),
        png,
        caption,
    })
}

// ---------------------------------------------------------------------------------
// HTML.

/// Standard base64 with padding (RFC 4648), for `data:` URIs.
#[must_use]
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(A[((n >> (18 - 6 * i)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Escape text for HTML.
#[must_use]
pub fn html_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A number for the table: three decimals, or three significant digits when tiny.
fn num(x: f64) -> String {
    if x != 0.0 && x.abs() < 5e-4 {
        format!("{x:.2e}")
    } else {
        format!("{x:.3}")
    }
}

fn est_cell(e: Option<&Estimate>) -> String {
    match e {
        None => "-".into(),
        Some(e) if e.n == 0 => "n/a".into(),
        Some(e) if e.n == 1 => format!("{} (n = 1)", num(e.mean)),
        Some(e) => format!("{} [{}, {}]", num(e.mean), num(e.ci_low), num(e.ci_high)),
    }
}

fn summary_table_html(s: &Summary) -> String {
    let paper = |m: &str| match m {
        "safety_min_m" => Some(s.paper.safety_change),
        "curvature_mean_per_m" => Some(s.paper.complexity_change),
        "agility" => Some(s.paper.agility_change),
        "duration_s" => s.paper.duration_change,
        _ => None,
    };
    // Normal first, as in the printed table.
    let mut cases: Vec<&String> = s.cases.keys().collect();
    cases.sort_by_key(|c| (c.as_str() != "normal", c.as_str() != "aeps", c.as_str()));
    let mut o = String::from("<table>\n<thead><tr><th>metric</th>");
    for c in &cases {
        o.push_str(&format!("<th>{} mean [95 % CI]</th>", html_escape(c)));
    }
    o.push_str("<th>AEPS vs normal [95 % CI]</th><th>paper</th></tr></thead>\n<tbody>\n");
    for m in summary_metrics().iter().map(|m| m.name) {
        o.push_str(&format!("<tr><td>{m}</td>"));
        for c in &cases {
            o.push_str(&format!(
                "<td>{}</td>",
                est_cell(s.cases.get(*c).and_then(|x| x.metrics.get(m)))
            ));
        }
        let rc = s
            .relative_change
            .get(m)
            .map_or("-".to_string(), change_text);
        o.push_str(&format!(
            "<td>{rc}</td><td>{}</td></tr>\n",
            paper(m).map_or("-".into(), pct)
        ));
    }
    o.push_str("<tr><td>success (Wilson 95 %)</td>");
    for c in &cases {
        o.push_str(&format!("<td>{}</td>", s.cases[*c].success_text()));
    }
    o.push_str("<td></td><td></td></tr>\n<tr><td>outcomes</td>");
    for c in &cases {
        o.push_str(&format!(
            "<td>{}</td>",
            html_escape(&s.cases[*c].outcomes_text())
        ));
    }
    o.push_str("<td></td><td></td></tr>\n</tbody>\n</table>\n");
    o
}

fn html(s: &Summary, figures: &[Rendered], notes: &[String]) -> String {
    let mut o = String::new();
    let title = format!("AEPS run report: scenario {}", s.scenario);
    o.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    o.push_str(&format!("<title>{}</title>\n", html_escape(&title)));
    o.push_str(
        "<style>\nbody{font-family:sans-serif;margin:2em auto;max-width:1250px;color:#222}\n\
         table{border-collapse:collapse;font-size:0.9em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}\n\
         td:first-child,th:first-child{text-align:left}figure{margin:2em 0}img{max-width:100%;border:1px solid #ddd}\n\
         figcaption{font-size:0.9em;color:#444}pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:0.8em}\n\
         .note{background:#fff6dd;border-left:4px solid #e0a800;padding:0.5em 1em}\n</style>\n</head>\n<body>\n",
    );
    o.push_str(&format!("<h1>{}</h1>\n", html_escape(&title)));
    let partial = if s.partial {
        " <strong>(PARTIAL)</strong>"
    } else {
        ""
    };
    o.push_str(&format!(
        "<p>master seed {}, {} trials requested, shard {}, missions {}/{}{partial}, ablation {}, predictor {}.</p>\n",
        s.master_seed,
        s.trials_requested,
        html_escape(&s.shard),
        s.missions_done,
        s.missions_planned,
        html_escape(s.ablation.name()),
        html_escape(&s.predictor)
    ));
    for n in notes {
        o.push_str(&format!("<p class=\"note\">{}</p>\n", html_escape(n)));
    }
    o.push_str("<h2>Summary</h2>\n");
    o.push_str(&summary_table_html(s));
    o.push_str("<p>Relative change is mean(AEPS) / mean(normal) - 1 over paired trials, 95 % paired bootstrap (2000 resamples).</p>\n");
    o.push_str("<h2>Figures</h2>\n");
    for f in figures {
        o.push_str(&format!(
            "<figure id=\"{0}\">\n<img alt=\"{0}\" src=\"data:image/png;base64,{1}\">\n<figcaption>{2} Files: <code>{0}.png</code>, <code>{0}.svg</code>.</figcaption>\n</figure>\n",
            html_escape(&f.stem),
            base64(&f.png),
            html_escape(&f.caption)
        ));
    }
    o.push_str("<h2>The printed table</h2>\n<pre>");
    o.push_str(&html_escape(&table(s)));
    o.push_str("</pre>\n</body>\n</html>\n");
    o
}

// ---------------------------------------------------------------------------------
// The command.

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

/// Write the report of `opts.run_dir` into `RUN_DIR/report/`.
pub fn report(opts: &ReportOptions) -> Result<ReportOutcome> {
    let folder = read_run_folder(&opts.run_dir)?;
    let summary = folder.summary();
    let chosen = select_missions(&folder, &opts.missions)?;
    register_font()?;
    let dir = opts.run_dir.join(REPORT_DIR);
    // Files an earlier report wrote go (a smaller mission choice leaves no stale
    // plots); other files in the folder stay.
    remove_files(&dir, is_report_file)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut figures = Vec::new();
    let mut notes = Vec::new();

    if folder.rows.is_empty() {
        notes.push("trials.csv holds no missions yet: nothing to plot.".to_string());
    } else if !folder.has_mcap() {
        notes.push("This run wrote no MCAP logs (--no-mcap): the per-mission power, SOC and predictor time-series plots are skipped.".to_string());
    } else {
        for key in &chosen {
            let row = &folder.rows[key];
            let id = mission_id(key.0, key.1);
            let s = read_series(&folder, row)?;
            if s.t_s.is_empty() {
                notes.push(format!(
                    "{id}: its MCAP holds no {TOPIC_POWER} messages; no time series."
                ));
                continue;
            }
            let cap = format!(
                "Power at the bus by source, load and unmet load, and capacitor and battery SOC over time, {}, from {}.",
                describe(&row.result),
                row.mcap
            );
            figures.push(render(
                &dir,
                &format!("power-{id}"),
                cap,
                &PowerFigure {
                    result: &row.result,
                    s: &s,
                },
            )?);
            if key.1 == Case::Aeps {
                let cap = format!(
                    "The current plan's predicted power for now (predicted_w) against the power flown (load_w), and their difference, {}.",
                    describe(&row.result)
                );
                figures.push(render(
                    &dir,
                    &format!("predictor-{id}"),
                    cap,
                    &PredictorFigure {
                        result: &row.result,
                        s: &s,
                    },
                )?);
            }
        }
        let aeps: Vec<&TrialRow> = folder
            .rows
            .values()
            .filter(|r| r.result.case == Case::Aeps)
            .take(SCATTER_MISSIONS)
            .collect();
        if !aeps.is_empty() {
            let mut all = Vec::new();
            let (mut sum, mut n) = (0.0, 0usize);
            for r in &aeps {
                let s = read_series(&folder, r)?;
                for (l, p) in s.load_w.iter().zip(&s.predicted_w) {
                    if l.is_finite() && p.is_finite() {
                        all.push((*l, *p));
                        sum += (p - l).abs();
                        n += 1;
                    }
                }
            }
            if all.is_empty() {
                notes.push("The AEPS missions' MCAPs hold no predicted power: no predicted-vs-flown scatter plot.".to_string());
            } else {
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
                figures.push(render(&dir, "predictor-scatter", cap, &fig)?);
            }
        } else {
            notes.push("The run has no AEPS missions: no predicted-vs-flown plots.".to_string());
        }
    }

    for (m, label) in DIST_METRICS {
        let Some(value) = metric(m).map(|m| move |r: &MissionResult| m.value(r)) else {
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
                        (
                            r.result.trial,
                            value(&r.result),
                            r.result.outcome == Outcome::Success,
                        )
                    })
                    .filter(|p| p.1.is_finite())
                    .collect();
                let est = estimate(&points.iter().map(|p| p.1).collect::<Vec<_>>());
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
                notes.push(format!(
                    "No finite {m} values in trials.csv: no distribution plot of it."
                ));
            }
            continue;
        }
        let cap =
            format!("Distribution of {label} ({m} in trials.csv) per case, one dot per mission.");
        figures.push(render(
            &dir,
            &format!("dist-{m}"),
            cap,
            &DistFigure { label, strips },
        )?);
    }

    let page = html(&summary, &figures, &notes);
    write_atomic(&dir.join("report.html"), page.as_bytes())?;
    let mut files: Vec<String> = figures
        .iter()
        .flat_map(|f| [format!("{}.png", f.stem), format!("{}.svg", f.stem)])
        .collect();
    files.push("report.html".to_string());
    Ok(ReportOutcome { dir, files, notes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }

    #[test]
    fn mission_names_round_trip() {
        assert_eq!(
            parse_mission_id("trial-00012-aeps").unwrap(),
            (12, Case::Aeps)
        );
        assert_eq!(
            parse_mission_id("mcap/trial-00003-normal.mcap").unwrap(),
            (3, Case::Normal)
        );
        assert_eq!(mission_id(12, Case::Aeps), "trial-00012-aeps");
        assert!(parse_mission_id("trial-1-fast").is_err());
        assert!(parse_mission_id("00001-aeps").is_err());
    }

    #[test]
    fn runs_split_at_nan() {
        let r = finite_runs(&[0.0, 1.0, 2.0, 3.0], &[1.0, f64::NAN, 2.0, 3.0]);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
