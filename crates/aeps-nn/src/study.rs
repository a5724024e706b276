//! The numbers of the predictor study (`aeps-cli train --study`): per plan, the sums
//! behind MAE, RMSE, max error, NLL and the coverage of the 50, 90 and 95 % intervals,
//! over all knots and over the knots whose flown power is above P_max, and the plan's
//! deficit (the energy and the peak above P_max, of the label and of the predicted
//! mean); then their aggregates, and plan-level bootstrap intervals (plans, not knots,
//! are resampled: a plan's knots are not independent). [`KnotSums`] is also what
//! [`crate::eval::evaluate`] sums.

use aeps_core::predictor::{PowerEstimate, PowerPredictor};

use crate::NnError;
use crate::dataset::{Dataset, for_each_prediction};
use crate::eval::{MIN_NLL_STD_W, Z_95};

/// Half-width of the central 50 % interval of a standard normal, in standard deviations.
pub const Z_50: f64 = 0.674_489_750_196_081_7;
/// Half-width of the central 90 % interval of a standard normal, in standard deviations.
pub const Z_90: f64 = 1.644_853_626_951_472_2;

/// Running sums over knots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KnotSums {
    abs: f64,
    sq: f64,
    max: f64,
    nll: f64,
    covered: [usize; 3],
    n: usize,
}

/// Error statistics over knots (W; NLL in nats with W units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StudyMetrics {
    /// Mean absolute error (W).
    pub mae_w: f64,
    /// Root mean square error (W).
    pub rmse_w: f64,
    /// Largest absolute error (W).
    pub max_error_w: f64,
    /// Mean Gaussian negative log-likelihood per knot.
    pub nll: f64,
    /// Shares of knots inside the central 50, 90 and 95 % intervals.
    pub coverage: [f64; 3],
    /// Knots.
    pub n: usize,
}

impl KnotSums {
    pub(crate) fn add(&mut self, e: &PowerEstimate, actual_w: f64) {
        let err = actual_w - e.mean_w;
        let s = e.std_w.max(MIN_NLL_STD_W);
        self.abs += err.abs();
        self.sq += err * err;
        self.max = self.max.max(err.abs());
        self.nll += 0.5 * (std::f64::consts::TAU * s * s).ln() + 0.5 * (err / s) * (err / s);
        for (c, z) in self.covered.iter_mut().zip([Z_50, Z_90, Z_95]) {
            if err.abs() <= z * e.std_w {
                *c += 1;
            }
        }
        self.n += 1;
    }
    pub(crate) fn is_empty(&self) -> bool {
        self.n == 0
    }
    fn merge(&mut self, o: &KnotSums) {
        self.abs += o.abs;
        self.sq += o.sq;
        self.max = self.max.max(o.max);
        self.nll += o.nll;
        for (a, b) in self.covered.iter_mut().zip(o.covered) {
            *a += b;
        }
        self.n += o.n;
    }
    /// The statistics; NaN without knots.
    #[must_use]
    pub fn metrics(&self) -> StudyMetrics {
        if self.n == 0 {
            return StudyMetrics {
                mae_w: f64::NAN,
                rmse_w: f64::NAN,
                max_error_w: f64::NAN,
                nll: f64::NAN,
                coverage: [f64::NAN; 3],
                n: 0,
            };
        }
        let n = self.n as f64;
        StudyMetrics {
            mae_w: self.abs / n,
            rmse_w: (self.sq / n).sqrt(),
            max_error_w: self.max,
            nll: self.nll / n,
            coverage: self.covered.map(|c| c as f64 / n),
            n: self.n,
        }
    }
}

/// One plan's sums and deficits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanStats {
    /// Over all its knots.
    pub all: KnotSums,
    /// Over its knots whose flown power is above P_max.
    pub above: KnotSums,
    /// Energy of the flown power above P_max (J).
    pub deficit_label_j: f64,
    /// Energy of the predicted mean above P_max (J).
    pub deficit_predicted_j: f64,
    /// Peak flown power (W).
    pub peak_label_w: f64,
    /// Peak predicted mean (W).
    pub peak_predicted_w: f64,
}

/// The per-plan statistics of `predictor` on every trajectory of `data` against the
/// flown power (`simulated_w`), with `p_max_w` the cells' sustained peak. Each knot's
/// energy is its power times its step to the next knot (the last knot's, the step
/// before it).
pub fn plan_stats(
    predictor: &dyn PowerPredictor,
    data: &Dataset,
    p_max_w: f64,
) -> Result<Vec<PlanStats>, NnError> {
    let mut plans = Vec::new();
    for_each_prediction(predictor, data, |traj, out| {
        let mut p = PlanStats::default();
        for (i, (e, s)) in out.iter().zip(traj).enumerate() {
            p.all.add(e, s.simulated_w);
            if s.simulated_w > p_max_w {
                p.above.add(e, s.simulated_w);
            }
            let dt = match (traj.get(i + 1), i.checked_sub(1).and_then(|j| traj.get(j))) {
                (Some(next), _) => next.t_s - s.t_s,
                (None, Some(prev)) => s.t_s - prev.t_s,
                (None, None) => 0.0,
            };
            p.deficit_label_j += (s.simulated_w - p_max_w).max(0.0) * dt;
            p.deficit_predicted_j += (e.mean_w - p_max_w).max(0.0) * dt;
            p.peak_label_w = p.peak_label_w.max(s.simulated_w);
            p.peak_predicted_w = p.peak_predicted_w.max(e.mean_w);
        }
        plans.push(p);
    })?;
    if plans.is_empty() {
        return Err(NnError::Dataset("cannot study an empty dataset".into()));
    }
    Ok(plans)
}

/// Errors of the predicted deficit over the plans where the label or the prediction
/// has one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeficitErrors {
    /// Plans with a deficit, flown or predicted.
    pub plans: usize,
    /// Mean absolute error of the deficit energy (J).
    pub energy_mae_j: f64,
    /// Mean absolute error of the plan's peak (W).
    pub peak_mae_w: f64,
}

/// The aggregate of a set of plans: over all knots, over the knots above P_max, and the
/// deficit errors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StudySummary {
    /// Over all knots.
    pub all: StudyMetrics,
    /// Over the knots whose flown power is above P_max.
    pub above: StudyMetrics,
    /// The deficit errors.
    pub deficit: DeficitErrors,
}

/// Aggregate `plans`.
#[must_use]
pub fn summarize(plans: &[PlanStats]) -> StudySummary {
    let (mut all, mut above) = (KnotSums::default(), KnotSums::default());
    let (mut n, mut e, mut pk) = (0usize, 0.0, 0.0);
    for p in plans {
        all.merge(&p.all);
        above.merge(&p.above);
        if p.deficit_label_j > 0.0 || p.deficit_predicted_j > 0.0 {
            n += 1;
            e += (p.deficit_predicted_j - p.deficit_label_j).abs();
            pk += (p.peak_predicted_w - p.peak_label_w).abs();
        }
    }
    let per = |x: f64| if n == 0 { f64::NAN } else { x / n as f64 };
    StudySummary {
        all: all.metrics(),
        above: above.metrics(),
        deficit: DeficitErrors {
            plans: n,
            energy_mae_j: per(e),
            peak_mae_w: per(pk),
        },
    }
}

/// The splitmix64 generator (Steele, Lea & Flood 2014) of the plan-level bootstraps:
/// small, fast and fixed, so intervals stay the same across dependency upgrades.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// An index below `n` (> 0), by the modulo of the draw as the study has always used.
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// 95 % plan-level bootstrap intervals of the all-knot metrics: `(low, high)` of MAE,
/// RMSE, NLL and the 50, 90 and 95 % coverages, from `resamples` resamples of the plans
/// drawn with a seeded generator (splitmix64 from `seed`).
#[must_use]
pub fn bootstrap(plans: &[PlanStats], resamples: usize, seed: u64) -> [(f64, f64); 6] {
    let mut rng = SplitMix64::new(seed);
    let mut draws: [Vec<f64>; 6] = Default::default();
    if plans.is_empty() {
        return [(f64::NAN, f64::NAN); 6];
    }
    for _ in 0..resamples {
        let mut sums = KnotSums::default();
        for _ in 0..plans.len() {
            sums.merge(&plans[rng.below(plans.len())].all);
        }
        let m = sums.metrics();
        for (d, v) in draws.iter_mut().zip([
            m.mae_w,
            m.rmse_w,
            m.nll,
            m.coverage[0],
            m.coverage[1],
            m.coverage[2],
        ]) {
            d.push(v);
        }
    }
    draws.map(|mut d| {
        d.retain(|x| x.is_finite());
        d.sort_by(f64::total_cmp);
        if d.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        let q = |p: f64| d[((p * (d.len() - 1) as f64).round() as usize).min(d.len() - 1)];
        (q(0.025), q(0.975))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sums(errs: &[(f64, f64)]) -> KnotSums {
        let mut s = KnotSums::default();
        for &(err, std) in errs {
            s.add(
                &PowerEstimate {
                    mean_w: 100.0,
                    std_w: std,
                },
                100.0 + err,
            );
        }
        s
    }

    #[test]
    fn coverages_follow_the_intervals_and_nest() {
        // Errors of 0.5, 1.5 and 1.8 std: inside the 90 % (1.64 std) only the first two.
        let m = sums(&[(0.5, 1.0), (1.5, 1.0), (1.8, 1.0), (3.0, 1.0)]).metrics();
        assert_eq!(m.coverage, [0.25, 0.5, 0.75]);
        assert!((m.mae_w - 1.7).abs() < 1e-12);
        assert_eq!(m.max_error_w, 3.0);
        assert!(KnotSums::default().metrics().mae_w.is_nan());
    }

    #[test]
    fn the_bootstrap_brackets_the_estimate_and_is_seeded() {
        let plans: Vec<PlanStats> = (0..40)
            .map(|i| PlanStats {
                all: sums(&[(f64::from(i % 7), 2.0), (1.0, 2.0)]),
                ..PlanStats::default()
            })
            .collect();
        let s = summarize(&plans);
        let b = bootstrap(&plans, 500, 3);
        assert!(
            b[0].0 <= s.all.mae_w && s.all.mae_w <= b[0].1,
            "{b:?} {:?}",
            s.all
        );
        assert!(b[0].0 < b[0].1);
        assert_eq!(b, bootstrap(&plans, 500, 3));
        assert_ne!(b, bootstrap(&plans, 500, 4));
    }

    #[test]
    fn deficits_count_plans_where_either_side_has_one() {
        let p = |label: f64, predicted: f64| PlanStats {
            deficit_label_j: label,
            deficit_predicted_j: predicted,
            peak_label_w: 100.0 + label,
            peak_predicted_w: 100.0 + predicted,
            ..PlanStats::default()
        };
        let d = summarize(&[p(0.0, 0.0), p(10.0, 0.0), p(0.0, 4.0), p(5.0, 7.0)]).deficit;
        assert_eq!(d.plans, 3);
        assert!((d.energy_mae_j - (10.0 + 4.0 + 2.0) / 3.0).abs() < 1e-12);
        assert!((d.peak_mae_w - d.energy_mae_j).abs() < 1e-12);
    }
}
