//! Sampling a plan: the reference state the controller tracks between knots (cubic
//! Hermite in position, linear in acceleration) and its jerk.

use aeps_core::Vec3;
use aeps_core::predictor::Knot;

/// The reference state at time `t_s` along a trajectory (cubic Hermite in position
/// from the knots' positions and velocities, linear in acceleration); holds the last
/// knot (at rest there) after the end.
#[must_use]
pub fn sample_trajectory(knots: &[Knot], t_s: f64) -> Option<Knot> {
    let first = knots.first()?;
    let last = knots.last()?;
    if t_s <= first.t_s {
        return Some(*first);
    }
    if t_s >= last.t_s {
        return Some(Knot {
            t_s,
            position: last.position,
            velocity: last.velocity,
            acceleration: Vec3::ZERO,
        });
    }
    let (a, b) = interval_at(knots, t_s)?;
    let h = b.t_s - a.t_s;
    if h <= 0.0 {
        return Some(*b);
    }
    let s = (t_s - a.t_s) / h;
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    let position =
        a.position * h00 + a.velocity * (h10 * h) + b.position * h01 + b.velocity * (h11 * h);
    let d00 = (6.0 * s2 - 6.0 * s) / h;
    let d10 = 3.0 * s2 - 4.0 * s + 1.0;
    let d01 = (-6.0 * s2 + 6.0 * s) / h;
    let d11 = 3.0 * s2 - 2.0 * s;
    let velocity = a.position * d00 + a.velocity * d10 + b.position * d01 + b.velocity * d11;
    let acceleration = a.acceleration * (1.0 - s) + b.acceleration * s;
    Some(Knot {
        t_s,
        position,
        velocity,
        acceleration,
    })
}

/// The jerk (m/s^3) of the reference [`sample_trajectory`] gives at `t_s`: its
/// acceleration is linear between knots, so this is the slope on the knot interval
/// that holds `t_s`. Zero before the first knot, after the last and for an empty or
/// single-knot plan.
#[must_use]
pub fn sample_jerk(knots: &[Knot], t_s: f64) -> Vec3 {
    let (Some(first), Some(last)) = (knots.first(), knots.last()) else {
        return Vec3::ZERO;
    };
    if t_s < first.t_s || t_s >= last.t_s {
        return Vec3::ZERO;
    }
    match interval_at(knots, t_s) {
        Some((a, b)) if b.t_s > a.t_s => (b.acceleration - a.acceleration) / (b.t_s - a.t_s),
        _ => Vec3::ZERO,
    }
}

/// The knot interval `[knots[k], knots[k + 1]]` that holds `t_s` (the first or last
/// interval outside the plan's span); None for fewer than two knots.
fn interval_at(knots: &[Knot], t_s: f64) -> Option<(&Knot, &Knot)> {
    let last = knots.len().checked_sub(2)?;
    let k = knots
        .partition_point(|k| k.t_s <= t_s)
        .saturating_sub(1)
        .min(last);
    Some((&knots[k], &knots[k + 1]))
}
