//! The avoidance QP: the problem the smoother solves to refine a geometric
//! avoidance.

use crate::Error;
use crate::plan::AvoidanceMode;
use crate::plan::smoother::{SmootherConfig, SmootherProblem};
use crate::sense::perception::ObstacleTrack;
use aeps_core::Vec3;
use aeps_core::predictor::Knot;

/// The QP the planner smooths an avoidance with: minimum jerk near the geometric
/// plan's knots (a waypoint at each), the mode's acceleration bound as a cone at every
/// knot, a speed bound, a minimum altitude, and one separating half-space per knot
/// keeping the obstacle's predicted centre `radius + hull + clearance / 2` away (or, at
/// a knot where the geometric plan is already closer, no closer than it). Every knot
/// gets its half-space, so consecutive replans share the problem's structure and the
/// smoother reuses its solver and factorization pattern.
pub fn avoidance_problem(
    cfg: &SmootherConfig,
    knots: &[Knot],
    mode: &AvoidanceMode,
    track: &ObstacleTrack,
    t0: f64,
    hull: f64,
    max_speed_mps: f64,
) -> Result<SmootherProblem, Error> {
    let Some(first) = knots.first() else {
        return Err(Error::LengthMismatch {
            what: "avoidance knots",
            expected: cfg.knots + 1,
            got: 0,
        });
    };
    let mut b = SmootherProblem::builder(cfg, *first)
        .accel_limit(mode.accel_limit_mps2.max(0.5))
        .max_speed(max_speed_mps)
        .min_altitude(2.0);
    let need = track.radius_m() + hull + 0.5 * mode.clearance_m;
    for (k, kn) in knots.iter().enumerate().skip(1) {
        b = b.waypoint(k, kn.position);
        let o = track.predict(kn.t_s - t0);
        let rel = kn.position - o;
        let nrm = rel.normalized().unwrap_or_else(|| {
            Vec3::new(-kn.velocity.y, kn.velocity.x, 0.0)
                .normalized()
                .unwrap_or(Vec3::Y)
        });
        let offset = (nrm.dot(o) + need).min(nrm.dot(kn.position));
        b = b.half_space(k, nrm, offset);
    }
    b.build()
}
