//! The reliability diagram of a learned predictor, from the diagrams its model file
//! records (`aeps-cli train` stores them: [`aeps_nn::reliability`]): in a run's report,
//! that of the model the run flew (when the file is still the one the run read); alone,
//! `aeps-cli report MODEL.json`.

use super::plots::{C_GRID, C_LOAD, DrawResult, FAMILY, Figure, err, key, mesh, with_key};
use super::{Page, render};
use crate::run::sha256_hex;
use crate::run_folder::read_config;
use aeps_nn::Reliability;
use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The colour of each split's curve.
fn split_color(split: &str) -> RGBColor {
    match split {
        "test" => RGBColor(214, 39, 40),
        _ => RGBColor(31, 119, 180),
    }
}

/// Observed against nominal coverage of a model's central intervals, one curve per
/// split, each share with its plan-level 95 % interval.
pub(super) struct ReliabilityFigure<'a> {
    /// The model, as the caption names it.
    pub(super) model: String,
    pub(super) rel: &'a Reliability,
}

impl Figure for ReliabilityFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (760 + super::plots::KEY_W, 720)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let (plot, key_area) = with_key(root);
        let mut c = ChartBuilder::on(&plot)
            .caption(
                format!("Reliability of {}'s intervals", self.model),
                (FAMILY, 18),
            )
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..100.0, 0.0..100.0)
            .map_err(err)?;
        mesh(
            &mut c,
            Some("nominal central interval (%)"),
            "flown power inside it (%)",
        )?;
        c.draw_series(LineSeries::new(
            [(0.0, 0.0), (100.0, 100.0)],
            C_GRID.stroke_width(1),
        ))
        .map_err(err)?;
        let mut entries = vec![("calibrated".to_string(), C_GRID)];
        for curve in &self.rel.curves {
            let color = split_color(&curve.split);
            let pts: Vec<(f64, f64)> = self
                .rel
                .levels
                .iter()
                .zip(&curve.observed)
                .map(|(l, o)| (100.0 * l, 100.0 * o))
                .collect();
            c.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(err)?;
            c.draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(err)?;
            for ((l, lo), hi) in self.rel.levels.iter().zip(&curve.low).zip(&curve.high) {
                c.draw_series(LineSeries::new(
                    [(100.0 * l, 100.0 * lo), (100.0 * l, 100.0 * hi)],
                    color.stroke_width(1),
                ))
                .map_err(err)?;
            }
            entries.push((format!("{} ({} plans)", curve.split, curve.plans), color));
        }
        let labels: Vec<(&str, RGBColor)> = entries.iter().map(|(s, c)| (s.as_str(), *c)).collect();
        key(&key_area, 60, &labels)?;
        key_area
            .draw(&Text::new(
                "below the line: too narrow".to_string(),
                (8, 60 + 24 * labels.len() as i32 + 8),
                (FAMILY, 13).into_font().color(&C_LOAD),
            ))
            .map_err(err)
    }
}

/// The caption of a model's diagram.
fn caption(model: &str, rel: &Reliability) -> String {
    let parts: Vec<String> = rel
        .curves
        .iter()
        .map(|c| {
            format!(
                "{}: {} plans, {} knots, 90 % interval holds {:.1} %, mean gap {:.1} pp",
                c.split,
                c.plans,
                c.knots,
                c.at(&rel.levels, 0.9).map_or(f64::NAN, |x| 100.0 * x),
                100.0 * c.mean_gap(&rel.levels)
            )
        })
        .collect();
    format!(
        "Share of the flown power inside the predicted central intervals of {model} against their nominal level, as its model file records them (aeps-cli train), with plan-level bootstrap 95 % intervals; {}. Below the diagonal the intervals are too narrow.",
        parts.join("; ")
    )
}

/// Add the diagram of the model `path` names to `page` (`name`: how to call it), or a
/// note saying why there is none.
pub(super) fn model_figure(page: &mut Page, path: &Path, name: &str) -> Result<()> {
    match aeps_nn::read_reliability(path).with_context(|| format!("reading {}", path.display()))? {
        None => page.note(format!(
            "{} records no reliability diagram (made before model format version 3): retrain it with `aeps-cli train` to get one.",
            path.display()
        )),
        Some(rel) => {
            let fig = ReliabilityFigure {
                model: name.to_string(),
                rel: &rel,
            };
            let cap = caption(name, &rel);
            page.figures
                .push(render(&page.dir, "predictor-reliability", cap, &fig)?);
        }
    }
    Ok(())
}

/// In a run's report: the diagram of the model the run flew, if the run flew one and
/// its file is still the one the run read.
pub(super) fn run_figure(page: &mut Page, run_dir: &Path) -> Result<()> {
    let cfg = read_config(run_dir)?;
    let Some(model) = cfg.model else {
        return Ok(());
    };
    let same = std::fs::read(&model)
        .ok()
        .map(|b| sha256_hex(&b))
        .is_some_and(|h| cfg.model_sha256.as_deref() == Some(h.as_str()));
    if !same {
        page.note(format!(
            "{} is missing or not the file this run read (its SHA-256 differs from run.json's): no reliability diagram of the run's predictor.",
            model.display()
        ));
        return Ok(());
    }
    let kind = aeps_nn::model_kind(&model)?;
    model_figure(
        page,
        &model,
        &format!("{} ({})", kind.as_str(), model.display()),
    )
}
