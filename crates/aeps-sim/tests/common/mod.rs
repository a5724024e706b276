//! Helpers shared by the smoother tests.

use aeps_core::Vec3;
use aeps_core::predictor::Knot;

/// Exact triple integrator with piecewise-constant jerk (the smoother's model): the
/// knots from `start` under `jerks[k]` on interval `k`.
pub fn integrate(start: Knot, jerks: &[Vec3], dt: f64) -> Vec<Knot> {
    let mut out = vec![start];
    let mut k = start;
    for (i, &j) in jerks.iter().enumerate() {
        k = Knot {
            t_s: start.t_s + (i + 1) as f64 * dt,
            position: k.position
                + k.velocity * dt
                + k.acceleration * (dt * dt / 2.0)
                + j * (dt * dt * dt / 6.0),
            velocity: k.velocity + k.acceleration * dt + j * (dt * dt / 2.0),
            acceleration: k.acceleration + j * dt,
        };
        out.push(k);
    }
    out
}
