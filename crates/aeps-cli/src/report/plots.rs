//! The figures, drawn with plotters on any backend: power by source and SOC, predicted
//! against flown power, the predicted-vs-flown scatter, and the per-case strip plots;
//! [`render`] writes each as SVG and PNG.

use super::series::{PowerSeries, mae};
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
const FAMILY: &str = "sans-serif";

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

const C_LOAD: RGBColor = RGBColor(0, 0, 0);
const C_FUEL_CELL: RGBColor = RGBColor(31, 119, 180);
const C_BATTERY: RGBColor = RGBColor(44, 160, 44);
const C_CAPACITOR: RGBColor = RGBColor(255, 127, 14);
const C_UNMET: RGBColor = RGBColor(214, 39, 40);
const C_PREDICTED: RGBColor = RGBColor(148, 103, 189);
const C_GRID: RGBColor = RGBColor(120, 120, 120);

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
fn mesh<'a, DB: DrawingBackend + 'a>(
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
    pub(super) result: &'a MissionResult,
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
        let caption = format!("Power by source: {}", describe(self.result));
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
        legend(&mut c)?;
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
        legend(&mut c)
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
        legend(&mut c)?;
        let e = span([&error[..]], (-1.0, 1.0));
        let mut c = time_chart(&bottom, None, t_end, e)?;
        mesh(&mut c, Some("simulation time (s)"), "predicted - flown (W)")?;
        zero_line(&mut c, t_end)?;
        draw_lines(&mut c, &s.t_s, &error, C_UNMET, 1, "error")?;
        legend(&mut c)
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
        .map_err(err)?
        .label("predicted = flown")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], C_LOAD.stroke_width(2)));
        legend(&mut c)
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

    #[test]
    fn runs_split_at_nan() {
        let r = finite_runs(&[0.0, 1.0, 2.0, 3.0], &[1.0, f64::NAN, 2.0, 3.0]);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
