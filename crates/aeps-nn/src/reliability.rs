//! Reliability diagrams of a predictor's intervals: for each nominal level `p` of
//! [`RELIABILITY_LEVELS`], the share of knots whose flown power lies inside the
//! predicted central `p` interval (mean +- z_p std). A calibrated predictor lies on the
//! diagonal; above it its intervals are too wide (under-confident), below it too narrow
//! (over-confident), which is the side the EMS cannot afford: a narrow interval makes it
//! pre-charge too little.
//!
//! `aeps-cli train` stores the diagrams of the validation and the held-out test split
//! in each model file ([`crate::model_file`], field `reliability`) and `aeps-cli report`
//! draws them. Each level's observed share carries a 95 % plan-level bootstrap interval
//! (plans, not knots, are resampled: a plan's knots are not independent). Nothing is
//! fitted here: a diagram measures, it does not recalibrate.

use aeps_core::predictor::PowerPredictor;
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::dataset::{Dataset, for_each_prediction};
use crate::study::SplitMix64;

/// The nominal central-interval levels of a diagram.
pub const RELIABILITY_LEVELS: [f64; 11] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99];

/// Half-widths, in standard deviations, of the standard normal's central intervals at
/// [`RELIABILITY_LEVELS`] (the `(1 + p) / 2` quantiles).
pub const RELIABILITY_Z: [f64; 11] = [
    0.125_661_346_855_074_13,
    0.253_347_103_135_799_8,
    0.385_320_466_407_567_6,
    0.524_400_512_708_040_7,
    0.674_489_750_196_081_7,
    0.841_621_233_572_914_4,
    1.036_433_389_493_789_4,
    1.281_551_565_544_600_8,
    1.644_853_626_951_471_5,
    1.959_963_984_540_053_6,
    2.575_829_303_548_9,
];

/// Bootstrap resamples behind each level's interval.
pub const RELIABILITY_RESAMPLES: usize = 1000;

/// The diagram of one data split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReliabilityCurve {
    /// Which split: `validation` or `test`.
    pub split: String,
    /// Plans (trajectories) in it.
    pub plans: usize,
    /// Knots in it.
    pub knots: usize,
    /// Observed share inside each level's interval.
    pub observed: Vec<f64>,
    /// Lower end of each share's 95 % plan-level bootstrap interval.
    pub low: Vec<f64>,
    /// Upper end of each share's 95 % plan-level bootstrap interval.
    pub high: Vec<f64>,
}

/// A predictor's reliability diagrams: the levels and one curve per split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reliability {
    /// Nominal levels, increasing, in (0, 1).
    pub levels: Vec<f64>,
    /// One curve per split.
    pub curves: Vec<ReliabilityCurve>,
}

impl ReliabilityCurve {
    /// The mean of |observed - nominal| over the levels (0 for a calibrated predictor).
    #[must_use]
    pub fn mean_gap(&self, levels: &[f64]) -> f64 {
        let n = levels.len().min(self.observed.len()).max(1) as f64;
        levels
            .iter()
            .zip(&self.observed)
            .map(|(l, o)| (o - l).abs())
            .sum::<f64>()
            / n
    }

    /// The observed share at the nominal `level`, if it is one of the diagram's.
    #[must_use]
    pub fn at(&self, levels: &[f64], level: f64) -> Option<f64> {
        levels
            .iter()
            .position(|l| (l - level).abs() < 1e-9)
            .and_then(|i| self.observed.get(i).copied())
    }
}

impl Reliability {
    /// Check a diagram read from a file; the error says what is wrong.
    pub fn check(&self) -> Result<(), String> {
        let l = &self.levels;
        if l.is_empty() || l.iter().any(|x| !(*x > 0.0 && *x < 1.0)) {
            return Err("reliability levels must be non-empty and inside (0, 1)".into());
        }
        if l.windows(2).any(|w| !(w[0] < w[1])) {
            return Err("reliability levels must increase".into());
        }
        for c in &self.curves {
            for (what, v) in [
                ("observed", &c.observed),
                ("low", &c.low),
                ("high", &c.high),
            ] {
                if v.len() != l.len() {
                    return Err(format!(
                        "reliability curve `{}`: {what} holds {} values for {} levels",
                        c.split,
                        v.len(),
                        l.len()
                    ));
                }
                if v.iter().any(|x| !(0.0..=1.0).contains(x)) {
                    return Err(format!(
                        "reliability curve `{}`: {what} has a share outside [0, 1]",
                        c.split
                    ));
                }
            }
        }
        Ok(())
    }

    /// The curve of `split`.
    #[must_use]
    pub fn curve(&self, split: &str) -> Option<&ReliabilityCurve> {
        self.curves.iter().find(|c| c.split == split)
    }
}

/// Knots inside each level's interval, and the knots, of one plan.
#[derive(Clone, Copy, Default)]
struct PlanCounts {
    inside: [usize; RELIABILITY_LEVELS.len()],
    knots: usize,
}

/// The reliability curve of `predictor` on `data` (named `split`), against the flown
/// power (`simulated_w`), with intervals from [`RELIABILITY_RESAMPLES`] plan resamples
/// drawn from `seed`.
pub fn reliability_curve(
    predictor: &dyn PowerPredictor,
    data: &Dataset,
    split: &str,
    seed: u64,
) -> Result<ReliabilityCurve, NnError> {
    let mut plans = Vec::new();
    for_each_prediction(predictor, data, |traj, out| {
        let mut c = PlanCounts::default();
        for (e, s) in out.iter().zip(traj) {
            let err = (s.simulated_w - e.mean_w).abs();
            for (n, z) in c.inside.iter_mut().zip(RELIABILITY_Z) {
                if err <= z * e.std_w {
                    *n += 1;
                }
            }
            c.knots += 1;
        }
        plans.push(c);
    })?;
    let total = sum(plans.iter());
    if total.knots == 0 {
        return Err(NnError::Dataset(format!(
            "cannot draw the reliability of an empty {split} set"
        )));
    }
    let mut rng = SplitMix64::new(seed);
    let mut draws: Vec<[f64; RELIABILITY_LEVELS.len()]> = Vec::with_capacity(RELIABILITY_RESAMPLES);
    for _ in 0..RELIABILITY_RESAMPLES {
        let picked = (0..plans.len()).map(|_| &plans[rng.below(plans.len())]);
        let s = sum(picked);
        if s.knots > 0 {
            draws.push(shares(&s));
        }
    }
    let quantile = |i: usize, p: f64| {
        let mut v: Vec<f64> = draws.iter().map(|d| d[i]).collect();
        v.sort_by(f64::total_cmp);
        v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
    };
    let n = RELIABILITY_LEVELS.len();
    Ok(ReliabilityCurve {
        split: split.to_string(),
        plans: plans.len(),
        knots: total.knots,
        observed: shares(&total).to_vec(),
        low: (0..n).map(|i| quantile(i, 0.025)).collect(),
        high: (0..n).map(|i| quantile(i, 0.975)).collect(),
    })
}

fn sum<'a>(plans: impl Iterator<Item = &'a PlanCounts>) -> PlanCounts {
    let mut t = PlanCounts::default();
    for p in plans {
        for (a, b) in t.inside.iter_mut().zip(p.inside) {
            *a += b;
        }
        t.knots += p.knots;
    }
    t
}

fn shares(c: &PlanCounts) -> [f64; RELIABILITY_LEVELS.len()] {
    c.inside.map(|k| k as f64 / c.knots as f64)
}

/// The diagrams of `predictor` on its validation and test splits (seeded from `seed`,
/// one stream per split).
pub fn reliability(
    predictor: &dyn PowerPredictor,
    validation: &Dataset,
    test: &Dataset,
    seed: u64,
) -> Result<Reliability, NnError> {
    Ok(Reliability {
        levels: RELIABILITY_LEVELS.to_vec(),
        curves: vec![
            reliability_curve(predictor, validation, "validation", seed)?,
            reliability_curve(predictor, test, "test", seed ^ 0x5445_5354)?,
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard normal CDF by Simpson's rule on [0, z] (test-only accuracy 1e-12).
    fn central_mass(z: f64) -> f64 {
        let n = 20_000;
        let h = z / f64::from(n);
        let f = |x: f64| (-0.5 * x * x).exp() / std::f64::consts::TAU.sqrt();
        let mut s = f(0.0) + f(z);
        for i in 1..n {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            s += w * f(h * f64::from(i));
        }
        2.0 * s * h / 3.0
    }

    #[test]
    fn the_half_widths_are_the_levels_quantiles() {
        for (p, z) in RELIABILITY_LEVELS.iter().zip(RELIABILITY_Z) {
            assert!(
                (central_mass(z) - p).abs() < 1e-10,
                "{p}: {}",
                central_mass(z)
            );
        }
        assert!(RELIABILITY_LEVELS.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn a_curve_counts_the_knots_inside_each_interval() {
        use crate::SyntheticConfig;
        use crate::dataset::Label;
        use crate::eval::ConstantPredictor;
        let data = SyntheticConfig {
            seed: 5,
            num_trajectories: 40,
            ..SyntheticConfig::default()
        }
        .generate()
        .unwrap();
        let c = ConstantPredictor::fit(&data, Label::Simulated);
        let curve = reliability_curve(&c, &data, "test", 9).unwrap();
        assert_eq!(curve.knots, data.len());
        assert_eq!(curve.plans, data.num_trajectories());
        for (i, z) in RELIABILITY_Z.iter().enumerate() {
            let inside = data
                .samples()
                .iter()
                .filter(|s| (s.simulated_w - c.mean_w).abs() <= z * c.std_w)
                .count();
            assert_eq!(
                curve.observed[i],
                inside as f64 / data.len() as f64,
                "level {i}"
            );
            assert!(curve.low[i] <= curve.observed[i] && curve.observed[i] <= curve.high[i]);
        }
        assert!(curve.observed.windows(2).all(|w| w[0] <= w[1]));
        assert!(
            curve.low[4] < curve.high[4],
            "plans vary, so the interval has width"
        );
        // Seeded: the same seed gives the same intervals, another seed others.
        assert_eq!(curve, reliability_curve(&c, &data, "test", 9).unwrap());
        assert_ne!(
            curve.low,
            reliability_curve(&c, &data, "test", 10).unwrap().low
        );
        // Far too wide intervals hold everything; far too narrow ones almost nothing.
        let wide = ConstantPredictor { std_w: 1e6, ..c };
        let wide = reliability_curve(&wide, &data, "test", 9).unwrap();
        assert!(wide.observed.iter().all(|&o| o == 1.0));
        let narrow = ConstantPredictor { std_w: 1e-9, ..c };
        let narrow = reliability_curve(&narrow, &data, "test", 9).unwrap();
        assert!(narrow.observed.iter().all(|&o| o < 0.01));
        let both = reliability(&c, &data, &data, 9).unwrap();
        assert_eq!(both.check(), Ok(()));
        assert_eq!(both.curve("validation").unwrap().observed, curve.observed);
        assert!(both.curve("test").is_some());
    }

    #[test]
    fn checks_catch_inconsistent_diagrams() {
        let c = ReliabilityCurve {
            split: "test".into(),
            plans: 2,
            knots: 10,
            observed: vec![0.1, 0.6],
            low: vec![0.0, 0.5],
            high: vec![0.2, 0.7],
        };
        let ok = Reliability {
            levels: vec![0.1, 0.5],
            curves: vec![c.clone()],
        };
        assert_eq!(ok.check(), Ok(()));
        assert!((c.mean_gap(&ok.levels) - 0.05).abs() < 1e-12);
        assert_eq!(c.at(&ok.levels, 0.5), Some(0.6));
        let mut bad = ok.clone();
        bad.levels = vec![0.5, 0.1];
        assert!(bad.check().unwrap_err().contains("increase"));
        let mut bad = ok.clone();
        bad.curves[0].high.pop();
        assert!(bad.check().unwrap_err().contains("high holds 1 values"));
        let mut bad = ok;
        bad.curves[0].observed[0] = 1.5;
        assert!(bad.check().unwrap_err().contains("outside [0, 1]"));
    }
}
