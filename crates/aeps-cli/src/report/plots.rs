//! The figures, drawn with plotters on any backend: power by source and SOC, predicted
//! against flown power, the predicted-vs-flown scatter, and the per-case strip plots;
//! [`render`] writes each as SVG and PNG.

use super::series::{PowerSeries, mae};
use super::trajectory::Trajectory;
use crate::run_folder::write_atomic;
use crate::stats::Estimate;
use aeps_sim::mission::{MissionResult, Outcome};
use aeps_sim::plan::Case;
use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The font of every plot (DejaVu Sans 2.37, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
/// Font family name the plots ask for.
pub(super) const FAMILY: &str = "sans-serif";

pub(super) fn register_font() -> Result<()> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        bail!("the embedded plot font does not load")
    }
}

pub(super) const C_LOAD: RGBColor = RGBColor(0, 0, 0);
const C_FUEL_CELL: RGBColor = RGBColor(31, 119, 180);
const C_BATTERY: RGBColor = RGBColor(44, 160, 44);
const C_CAPACITOR: RGBColor = RGBColor(255, 127, 14);
const C_UNMET: RGBColor = RGBColor(214, 39, 40);
const C_PREDICTED: RGBColor = RGBColor(148, 103, 189);
pub(super) const C_GRID: RGBColor = RGBColor(120, 120, 120);

fn case_color(c: Case) -> RGBColor {
    match c {
        Case::Passive => RGBColor(127, 127, 127),
        Case::Normal => RGBColor(31, 119, 180),
        Case::NormalGeometry => RGBColor(23, 190, 207),
        Case::Greedy => RGBColor(188, 189, 34),
        Case::Aeps(aeps_sim::plan::Variant::Full) => RGBColor(214, 39, 40),
        Case::Aeps(_) => RGBColor(227, 119, 194),
        Case::Oracle => RGBColor(140, 86, 75),
    }
}

pub(super) type DrawResult = std::result::Result<(), String>;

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

pub(super) fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A figure that can draw itself on any plotters backend.
pub(super) trait Figure {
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
pub(super) fn finite_runs(t: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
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

/// A chart over simulation time `0..t_end` and `y`: the upper one of a figure with its
/// caption (text, size), or the lower one without, with room for the time axis.
fn time_chart<'a, DB: DrawingBackend + 'a>(
    area: &'a DrawingArea<DB, Shift>,
    caption: Option<(String, u32)>,
    t_end: f64,
    y: (f64, f64),
) -> Result<Chart<'a, DB>, String> {
    let mut b = ChartBuilder::on(area);
    let x_labels = if let Some((text, size)) = caption {
        b.caption(text, (FAMILY, size));
        30
    } else {
        40
    };
    b.margin(12)
        .x_label_area_size(x_labels)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, y.0..y.1)
        .map_err(err)
}

/// The usual axes: tick labels, axis descriptions, a faint grid.
pub(super) fn mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x_desc: Option<&str>,
    y_desc: &str,
) -> DrawResult {
    let mut m = chart.configure_mesh();
    if let Some(x) = x_desc {
        m.x_desc(x);
    }
    m.y_desc(y_desc)
        .label_style((FAMILY, 14))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .axis_desc_style((FAMILY, 16))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(C_GRID.mix(0.2))
        .draw()
        .map_err(err)
}

/// The line y = 0 over `0..t_end`.
fn zero_line<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, t_end: f64) -> DrawResult {
    chart
        .draw_series(LineSeries::new(
            [(0.0, 0.0), (t_end, 0.0)],
            C_GRID.stroke_width(1),
        ))
        .map_err(err)?;
    Ok(())
}

/// The time axis' end: the last sample's time (1 s without one).
fn t_end(s: &PowerSeries) -> f64 {
    s.t_s
        .last()
        .copied()
        .filter(|t| t.is_finite() && *t > 0.0)
        .unwrap_or(1.0)
}

/// Width of the key beside a chart (px): legends go there, never over the data.
pub(super) const KEY_W: u32 = 230;

/// A chart's area and its key to the right of it.
pub(super) fn with_key<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let w = area.dim_in_pixel().0;
    area.split_horizontally(w.saturating_sub(KEY_W))
}

/// The key of a chart, in its own area beside the plot: a line and a label per entry,
/// from `top` px down.
pub(super) fn key<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[(&str, RGBColor)],
) -> DrawResult {
    for (i, (label, color)) in entries.iter().enumerate() {
        let y = top + 24 * i as i32;
        area.draw(&PathElement::new(
            vec![(8, y), (36, y)],
            color.stroke_width(3),
        ))
        .map_err(err)?;
        area.draw(&Text::new(
            (*label).to_string(),
            (44, y - 8),
            (FAMILY, 15).into_font().color(&C_LOAD),
        ))
        .map_err(err)?;
    }
    Ok(())
}

pub(super) fn describe(r: &MissionResult) -> String {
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

pub(super) struct PowerFigure<'a> {
    /// What the mission was ([`describe`]).
    pub(super) mission: String,
    pub(super) s: &'a PowerSeries,
}

impl Figure for PowerFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 820)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.s;
        let t_end = t_end(s);
        let (top, bottom) = root.split_vertically(540);
        let (top, top_key) = with_key(&top);
        let (bottom, bottom_key) = with_key(&bottom);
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
        let caption = format!("Power by source: {}", self.mission);
        let mut c = time_chart(&top, Some((caption, 22)), t_end, y)?;
        mesh(&mut c, None, "power at the bus (W)")?;
        zero_line(&mut c, t_end)?;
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
        key(
            &top_key,
            60,
            &[
                ("load", C_LOAD),
                ("fuel cell", C_FUEL_CELL),
                ("battery (< 0 charging)", C_BATTERY),
                ("capacitor (< 0 charging)", C_CAPACITOR),
                ("unmet load", C_UNMET),
            ],
        )?;
        let mut c = time_chart(&bottom, None, t_end, (0.0, 1.0))?;
        mesh(&mut c, Some("simulation time (s)"), "state of charge")?;
        draw_lines(
            &mut c,
            &s.t_s,
            &s.capacitor_soc,
            C_CAPACITOR,
            1,
            "capacitor SOC",
        )?;
        draw_lines(&mut c, &s.t_s, &s.battery_soc, C_BATTERY, 1, "battery SOC")?;
        key(
            &bottom_key,
            30,
            &[("capacitor SOC", C_CAPACITOR), ("battery SOC", C_BATTERY)],
        )
    }
}

pub(super) struct PredictorFigure<'a> {
    pub(super) result: &'a MissionResult,
    pub(super) s: &'a PowerSeries,
}

impl Figure for PredictorFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 760)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.s;
        let t_end = t_end(s);
        let (m, n) = mae(s);
        let error: Vec<f64> = s
            .predicted_w
            .iter()
            .zip(&s.load_w)
            .map(|(p, l)| p - l)
            .collect();
        let (top, bottom) = root.split_vertically(480);
        let (top, top_key) = with_key(&top);
        let (bottom, bottom_key) = with_key(&bottom);
        let y = span([&s.load_w[..], &s.predicted_w], (0.0, 1.0));
        let caption = format!(
            "Predicted vs flown: {}; MAE {m:.2} W ({n} logged samples; {:.2} W every step)",
            describe(self.result),
            self.result.predictor_mae_w
        );
        let mut c = time_chart(&top, Some((caption, 18)), t_end, y)?;
        mesh(&mut c, None, "power (W)")?;
        draw_lines(&mut c, &s.t_s, &s.load_w, C_LOAD, 1, "flown (load_w)")?;
        draw_lines(
            &mut c,
            &s.t_s,
            &s.predicted_w,
            C_PREDICTED,
            1,
            "predicted (predicted_w)",
        )?;
        key(
            &top_key,
            60,
            &[
                ("flown (load_w)", C_LOAD),
                ("predicted (predicted_w)", C_PREDICTED),
            ],
        )?;
        let e = span([&error[..]], (-1.0, 1.0));
        let mut c = time_chart(&bottom, None, t_end, e)?;
        mesh(&mut c, Some("simulation time (s)"), "predicted - flown (W)")?;
        zero_line(&mut c, t_end)?;
        draw_lines(&mut c, &s.t_s, &error, C_UNMET, 1, "error")?;
        key(&bottom_key, 30, &[("predicted - flown", C_UNMET)])
    }
}

pub(super) struct ScatterFigure {
    pub(super) points: Vec<(f64, f64)>,
    pub(super) missions: usize,
    pub(super) samples: usize,
    pub(super) mae_w: f64,
}

impl Figure for ScatterFigure {
    fn size(&self) -> (u32, u32) {
        (820 + KEY_W, 780)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let xs: Vec<f64> = self.points.iter().flat_map(|(a, b)| [*a, *b]).collect();
        let r = span([&xs[..]], (0.0, 1.0));
        let shown = if self.points.len() < self.samples {
            format!(", {} shown", self.points.len())
        } else {
            String::new()
        };
        let (plot, key_area) = with_key(root);
        let mut c = ChartBuilder::on(&plot)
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
        mesh(
            &mut c,
            Some("flown power, load_w (W)"),
            "predicted power, predicted_w (W)",
        )?;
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
        .map_err(err)?;
        key(
            &key_area,
            60,
            &[
                ("predicted = flown", C_LOAD),
                ("a logged sample", C_PREDICTED),
            ],
        )
    }
}

/// One case's values of a metric, with trial and success.
pub(super) struct Strip {
    pub(super) case: Case,
    pub(super) points: Vec<(u64, f64, bool)>,
    pub(super) est: Estimate,
}

pub(super) struct DistFigure {
    pub(super) label: &'static str,
    pub(super) strips: Vec<Strip>,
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

pub(super) struct TrajectoryFigure<'a> {
    /// What the mission was ([`describe`]).
    pub(super) mission: String,
    pub(super) t: &'a Trajectory,
}

const C_BUILDING: RGBColor = RGBColor(190, 190, 198);
const C_VEHICLE: RGBColor = RGBColor(51, 115, 242);
const C_FALLING: RGBColor = RGBColor(255, 140, 26);
const C_OTHER_UAV: RGBColor = RGBColor(191, 77, 230);
const C_DECISION: RGBColor = RGBColor(200, 0, 120);

fn track_color(id: &str) -> RGBColor {
    match id.split('/').next().unwrap_or_default() {
        "vehicle" => C_VEHICLE,
        "falling_object" => C_FALLING,
        _ => C_OTHER_UAV,
    }
}

impl TrajectoryFigure<'_> {
    /// A square view of the path and the buildings near it (40 m around the path).
    fn view(&self) -> ((f64, f64), (f64, f64)) {
        let xs: Vec<f64> = self.t.path.iter().map(|p| p.1).collect();
        let ys: Vec<f64> = self.t.path.iter().map(|p| p.2).collect();
        let (x0, x1) = span([&xs[..]], (-50.0, 50.0));
        let (y0, y1) = span([&ys[..]], (-50.0, 50.0));
        let half = ((x1 - x0).max(y1 - y0) / 2.0 + 40.0).max(20.0);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        ((cx - half, cx + half), (cy - half, cy + half))
    }
}

impl Figure for TrajectoryFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (880 + KEY_W, 900)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let t = self.t;
        let (plot, key_area) = with_key(root);
        let ((x0, x1), (y0, y1)) = self.view();
        let mut c = ChartBuilder::on(&plot)
            .caption(format!("Top-down: {}", self.mission), (FAMILY, 18))
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        mesh(&mut c, Some("east (m)"), "north (m)")?;
        let inside = |p: &(f64, f64)| (x0..x1).contains(&p.0) && (y0..y1).contains(&p.1);
        c.draw_series(
            t.buildings
                .iter()
                .filter(|b| b.iter().any(inside))
                .map(|b| Polygon::new(b.to_vec(), C_BUILDING.filled())),
        )
        .map_err(err)?;
        for (id, track) in &t.tracks {
            let col = track_color(id);
            c.draw_series(LineSeries::new(track.iter().copied(), col.mix(0.6)))
                .map_err(err)?;
        }
        let path: Vec<(f64, f64)> = t.path.iter().map(|p| (p.1, p.2)).collect();
        c.draw_series(LineSeries::new(
            path.iter().copied(),
            C_LOAD.stroke_width(2),
        ))
        .map_err(err)?;
        if let (Some(a), Some(b)) = (path.first(), path.last()) {
            c.draw_series([Circle::new(*a, 7, C_BATTERY.filled())])
                .map_err(err)?;
            c.draw_series([Rectangle::new(
                [
                    (b.0 - 0.012 * (x1 - x0), b.1 - 0.012 * (y1 - y0)),
                    (b.0 + 0.012 * (x1 - x0), b.1 + 0.012 * (y1 - y0)),
                ],
                C_LOAD.filled(),
            )])
            .map_err(err)?;
        }
        c.draw_series(
            t.decisions
                .iter()
                .filter_map(|d| t.at(d.0))
                .map(|p| TriangleMarker::new(p, 8, C_DECISION.filled())),
        )
        .map_err(err)?;
        c.draw_series(
            t.events
                .iter()
                .filter(|e| e.1)
                .filter_map(|e| t.at(e.0))
                .map(|p| Cross::new(p, 8, C_UNMET.stroke_width(3))),
        )
        .map_err(err)?;
        key(
            &key_area,
            60,
            &[
                ("flown path", C_LOAD),
                ("start (dot), end (square)", C_BATTERY),
                ("buildings", C_BUILDING),
                ("vehicles", C_VEHICLE),
                ("falling objects", C_FALLING),
                ("other UAVs", C_OTHER_UAV),
                ("threat replans", C_DECISION),
                ("warning / error events", C_UNMET),
            ],
        )
    }
}

/// A rendered figure: its PNG bytes (for the HTML) and caption.
pub(super) struct Rendered {
    pub(super) stem: String,
    pub(super) png: Vec<u8>,
    pub(super) caption: String,
}

pub(super) fn render(
    dir: &Path,
    stem: &str,
    caption: String,
    fig: &impl Figure,
) -> Result<Rendered> {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The battery trace at the top of the power plot, where a legend used to sit:
    /// every column of the plot shows it in its own colour, nothing covers it.
    #[test]
    fn legends_do_not_cover_the_data() {
        register_font().unwrap();
        let n = 400;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.25).collect();
        let zero = vec![0.0; n];
        let s = PowerSeries {
            t_s: t,
            load_w: zero.clone(),
            fuel_cell_w: zero.clone(),
            battery_w: vec![100.0; n],
            capacitor_w: zero.clone(),
            unmet_w: zero.clone(),
            battery_soc: vec![0.98; n],
            capacitor_soc: vec![0.02; n],
            predicted_w: vec![f64::NAN; n],
        };
        let fig = PowerFigure {
            mission: "test".into(),
            s: &s,
        };
        let (w, h) = fig.size();
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            fig.draw(&root).unwrap();
            root.present().unwrap();
        }
        let px = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            RGBColor(buf[i], buf[i + 1], buf[i + 2])
        };
        let has = |x: u32, rows: std::ops::Range<u32>, c: RGBColor| {
            rows.into_iter().any(|y| {
                let p = px(x, y);
                (p.0, p.1, p.2) == (c.0, c.1, c.2)
            })
        };
        // The plot spans x = 12 + 70 .. w - KEY_W - 12; stay clear of its ends.
        let (x0, x1) = (12 + 70 + 6, w - KEY_W - 12 - 6);
        let covered: Vec<u32> = (x0..x1).filter(|x| !has(*x, 0..540, C_BATTERY)).collect();
        assert!(
            covered.is_empty(),
            "battery trace hidden at x = {covered:?}"
        );
        let covered: Vec<u32> = (x0..x1).filter(|x| !has(*x, 540..h, C_BATTERY)).collect();
        assert!(covered.is_empty(), "battery SOC hidden at x = {covered:?}");
    }

    #[test]
    fn runs_split_at_nan() {
        let r = finite_runs(&[0.0, 1.0, 2.0, 3.0], &[1.0, f64::NAN, 2.0, 3.0]);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
