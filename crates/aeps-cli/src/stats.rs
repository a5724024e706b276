//! Aggregate statistics: means with seeded percentile-bootstrap intervals (which stay
//! within the values' range, so a bounded quantity's interval respects its bounds),
//! medians, Wilson intervals for rates, and seeded paired bootstraps for relative
//! changes and differences.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Mean, spread and a 95 % confidence interval of one metric in one case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// Values used (finite ones only).
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Lower end of the 95 % confidence interval of the mean (percentile bootstrap,
    /// 2000 resamples, seeded; NaN for fewer than two values).
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
}

/// Two-sided 97.5 % quantile of Student's t with `df` degrees of freedom.
#[must_use]
pub fn t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        _ => 1.959_964 + 2.4 / df as f64,
    }
}

/// Resamples of every bootstrap.
pub const RESAMPLES: usize = 2000;

/// The 2.5 % and 97.5 % quantiles of `boots` (sorted here; NaN when empty).
fn quantiles_95(boots: &mut [f64]) -> (f64, f64) {
    boots.sort_by(f64::total_cmp);
    let q = |p: f64| {
        if boots.is_empty() {
            f64::NAN
        } else {
            boots[((boots.len() - 1) as f64 * p).round() as usize]
        }
    };
    (q(0.025), q(0.975))
}

/// Estimate from values (non-finite values are left out); the interval of the mean
/// is a percentile bootstrap seeded with `seed`.
#[must_use]
pub fn estimate(values: &[f64], seed: u64) -> Estimate {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return Estimate {
            n,
            mean: f64::NAN,
            median: f64::NAN,
            std: f64::NAN,
            ci_low: f64::NAN,
            ci_high: f64::NAN,
        };
    }
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / n as f64;
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    let var = if n > 1 {
        v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let std = var.sqrt();
    let (ci_low, ci_high) = if n > 1 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut boots: Vec<f64> = (0..RESAMPLES)
            .map(|_| (0..n).map(|_| v[rng.random_range(0..n)]).sum::<f64>() / n as f64)
            .collect();
        quantiles_95(&mut boots)
    } else {
        (f64::NAN, f64::NAN)
    };
    Estimate {
        n,
        mean,
        median,
        std,
        ci_low,
        ci_high,
    }
}

/// A rate with its 95 % Wilson score interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rate {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// k / n.
    pub rate: f64,
    /// Wilson lower bound.
    pub ci_low: f64,
    /// Wilson upper bound.
    pub ci_high: f64,
}

/// Wilson score interval at 95 %.
#[must_use]
pub fn wilson(k: usize, n: usize) -> Rate {
    if n == 0 {
        return Rate {
            k,
            n,
            rate: f64::NAN,
            ci_low: f64::NAN,
            ci_high: f64::NAN,
        };
    }
    let z = 1.959_964f64;
    let nf = n as f64;
    let p = k as f64 / nf;
    let den = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / den;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / den;
    Rate {
        k,
        n,
        rate: p,
        ci_low: (centre - half).max(0.0),
        ci_high: (centre + half).min(1.0),
    }
}

/// Relative change `mean(b) / mean(a) - 1` with a paired bootstrap interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RelativeChange {
    /// Pairs used.
    pub pairs: usize,
    /// Point estimate.
    pub change: f64,
    /// 2.5 % bootstrap quantile.
    pub ci_low: f64,
    /// 97.5 % bootstrap quantile.
    pub ci_high: f64,
}

/// A seeded paired bootstrap (resampling trial pairs) of `stat(sum a, sum b, n)`.
/// Pairs with a non-finite member are left out.
fn paired_bootstrap(
    a: &[f64],
    b: &[f64],
    resamples: usize,
    seed: u64,
    stat: fn(f64, f64, usize) -> f64,
) -> RelativeChange {
    let pairs: Vec<(f64, f64)> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    let n = pairs.len();
    let of = |idx: &mut dyn Iterator<Item = usize>| {
        let (mut sa, mut sb) = (0.0, 0.0);
        for i in idx {
            sa += pairs[i].0;
            sb += pairs[i].1;
        }
        stat(sa, sb, n)
    };
    if n == 0 {
        return RelativeChange {
            pairs: 0,
            change: f64::NAN,
            ci_low: f64::NAN,
            ci_high: f64::NAN,
        };
    }
    let change = of(&mut (0..n));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut boots: Vec<f64> = (0..resamples)
        .map(|_| {
            let draws: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
            of(&mut draws.into_iter())
        })
        .filter(|x| x.is_finite())
        .collect();
    let (ci_low, ci_high) = quantiles_95(&mut boots);
    RelativeChange {
        pairs: n,
        change,
        ci_low,
        ci_high,
    }
}

/// Seeded paired bootstrap (resampling trial pairs) of `mean(b) / mean(a) - 1`.
/// Pairs with a non-finite member are left out.
#[must_use]
pub fn paired_relative_change(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> RelativeChange {
    paired_bootstrap(a, b, resamples, seed, |sa, sb, _| {
        if sa == 0.0 { f64::NAN } else { sb / sa - 1.0 }
    })
}

/// Seeded paired bootstrap of the difference of means `mean(b) - mean(a)` (for a 0/1
/// quantity such as success, a difference of rates). Pairs with a non-finite member
/// are left out.
#[must_use]
pub fn paired_difference(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> RelativeChange {
    paired_bootstrap(a, b, resamples, seed, |sa, sb, n| (sb - sa) / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_of_known_values() {
        let e = estimate(&[1.0, 2.0, 3.0, 4.0, f64::NAN], 3);
        assert_eq!(e.n, 4);
        assert!((e.mean - 2.5).abs() < 1e-12 && (e.median - 2.5).abs() < 1e-12);
        assert!(e.ci_low < 2.5 && e.ci_high > 2.5, "{e:?}");
        assert_eq!(e, estimate(&[1.0, 2.0, 3.0, 4.0], 3), "seeded");
        assert!(
            estimate(&[1.0], 3).ci_low.is_nan(),
            "no interval from one value"
        );
    }

    #[test]
    fn a_bounded_quantity_keeps_its_interval_within_bounds() {
        // Rare ones among zeros: a Student-t interval of the mean would reach below 0.
        let mut v = vec![0.0; 18];
        v.extend([1.0, 1.0]);
        let e = estimate(&v, 11);
        assert!(e.ci_low >= 0.0 && e.ci_high <= 1.0, "{e:?}");
        let half = t_975(19) * e.std / 20f64.sqrt();
        assert!(
            e.mean - half < 0.0,
            "the t interval would have left the bounds"
        );
    }

    #[test]
    fn paired_difference_of_rates() {
        let a = [1.0, 0.0, 0.0, 1.0, 0.0];
        let b = [1.0, 1.0, 0.0, 1.0, 1.0];
        let d = paired_difference(&a, &b, 2000, 5);
        assert!((d.change - 0.4).abs() < 1e-12);
        assert!(d.ci_low >= 0.0 && d.ci_high <= 1.0 && d.ci_low <= 0.4);
    }

    #[test]
    fn wilson_matches_textbook() {
        // 8 of 10: Wilson 95 % interval (0.490, 0.943).
        let r = wilson(8, 10);
        assert!(
            (r.ci_low - 0.490).abs() < 1e-3 && (r.ci_high - 0.943).abs() < 1e-3,
            "{r:?}"
        );
    }

    #[test]
    fn bootstrap_brackets_the_change_and_is_seeded() {
        let a = [1.0, 1.1, 0.9, 1.0, 1.2, 0.8];
        let b = [1.5, 1.6, 1.4, 1.5, 1.8, 1.2];
        let r = paired_relative_change(&a, &b, 2000, 7);
        assert!((r.change - 0.5).abs() < 1e-12);
        assert!(r.ci_low < 0.5 && r.ci_high > 0.5);
        assert_eq!(r, paired_relative_change(&a, &b, 2000, 7));
    }
}
