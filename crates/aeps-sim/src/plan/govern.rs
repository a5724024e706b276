//! The governor: a geometric plan made dynamically feasible for an acceleration
//! limit, as the UAV would fly it.

use crate::plan::trajectory::sample_trajectory;
use aeps_core::Vec3;
use aeps_core::predictor::Knot;

/// Make a geometric plan dynamically feasible for an acceleration limit: fly its
/// reference (the curve the controller samples, [`sample_trajectory`]) with a
/// critically damped tracking law (natural frequency [`GOVERNOR_OMEGA`], acceleration
/// feedforward) whose acceleration is saturated at `a_max`, integrated in
/// [`GOVERNOR_SUBSTEPS`] exact constant-acceleration sub-steps per knot interval, and
/// keep the flown state at the knots: each knot takes the position and velocity
/// reached and the acceleration held over the sub-step before it.
///
/// Knot 0 keeps its position and velocity and takes the acceleration `a0` (the
/// UAV's, clamped to `a_max`), so a plan is continuous in acceleration with the one
/// flown before it: the controller's reference ramps from `a0` over the first
/// interval instead of stepping. Where the geometric plan asks for no more than
/// `a_max` the result follows it closely; where it asks for more (a route corner, a
/// start velocity far from the plan's, a speed step) it rounds the corner as the UAV
/// would have to. Every knot's acceleration norm is at most `a_max` afterwards, and so
/// is the controller's reference between knots, which interpolates it linearly.
pub fn govern(knots: &mut [Knot], a_max: f64, a0: Vec3) {
    let a_max = if a_max.is_finite() {
        a_max.max(0.0)
    } else {
        0.0
    };
    let clamp = |a: Vec3| {
        let n = a.norm();
        if n > a_max && n > 0.0 {
            a * (a_max / n)
        } else if n.is_finite() {
            a
        } else {
            Vec3::ZERO
        }
    };
    let a0 = clamp(a0);
    if knots.len() < 2 {
        if let Some(k) = knots.first_mut() {
            k.acceleration = a0;
        }
        return;
    }
    let reference = knots.to_vec();
    let (w2, w2z) = (GOVERNOR_OMEGA * GOVERNOR_OMEGA, 2.0 * GOVERNOR_OMEGA);
    let law = |t: f64, p: Vec3, v: Vec3| {
        sample_trajectory(&reference, t).map_or(Vec3::ZERO, |r| {
            clamp(r.acceleration + (r.position - p) * w2 + (r.velocity - v) * w2z)
        })
    };
    let (mut p, mut v, mut a) = (reference[0].position, reference[0].velocity, a0);
    knots[0].acceleration = a0;
    for k in 1..knots.len() {
        let (t0, t1) = (reference[k - 1].t_s, reference[k].t_s);
        let h = (t1 - t0) / GOVERNOR_SUBSTEPS as f64;
        for i in 0..GOVERNOR_SUBSTEPS {
            a = law(t0 + i as f64 * h, p, v);
            p += v * h + a * (0.5 * h * h);
            v += a * h;
        }
        knots[k] = Knot {
            t_s: t1,
            position: p,
            velocity: v,
            acceleration: a,
        };
    }
}

/// Natural frequency (rad/s) of [`govern`]'s tracking law.
pub const GOVERNOR_OMEGA: f64 = 4.0;

/// Sub-steps per knot interval in [`govern`] (0.05 s at the default 0.25 s knots).
pub const GOVERNOR_SUBSTEPS: usize = 5;

/// Largest knot acceleration norm of a plan over its limit, relative: 0 when every
/// knot's `|a| <= limit`.
#[must_use]
pub fn accel_excess(knots: &[Knot], limit_mps2: f64) -> f64 {
    let worst = knots
        .iter()
        .map(|k| k.acceleration.norm())
        .fold(0.0, f64::max);
    ((worst - limit_mps2) / limit_mps2.max(1e-9)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(f: impl Fn(f64) -> Vec3, n: usize, dt: f64) -> Vec<Knot> {
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let (p, pm, pp) = (f(t), f(t - dt), f(t + dt));
                Knot {
                    t_s: t,
                    position: p,
                    velocity: (pp - pm) / (2.0 * dt),
                    acceleration: (pp - p * 2.0 + pm) / (dt * dt),
                }
            })
            .collect()
    }

    #[test]
    fn govern_follows_a_feasible_plan_and_bounds_an_infeasible_one() {
        // A sidestep of 2 m over 1.5 s at 5 m/s: peak lateral acceleration ~ 3.5 m/s^2.
        let f = |t: f64| {
            Vec3::new(
                5.0 * t,
                2.0 * (1.0 - (std::f64::consts::PI * t / 1.5).cos()) * 0.5,
                10.0,
            )
        };
        let r = reference(f, 40, 0.1);
        let mut g = r.clone();
        govern(&mut g, 10.0, r[0].acceleration);
        let worst = r
            .iter()
            .zip(&g)
            .map(|(a, b)| a.position.distance(b.position))
            .fold(0.0, f64::max);
        println!("feasible: worst deviation {worst:.4} m");
        assert!(
            worst < 0.05,
            "governed plan strays {worst} m from a feasible one"
        );
        // A right-angle corner at 5 m/s: the polyline asks for ~50 m/s^2 at the corner.
        let corner = |t: f64| {
            if t < 1.0 {
                Vec3::new(5.0 * t, 0.0, 10.0)
            } else {
                Vec3::new(5.0, 5.0 * (t - 1.0), 10.0)
            }
        };
        let mut c = reference(corner, 40, 0.1);
        assert!(accel_excess(&c, 6.0) > 1.0);
        govern(&mut c, 6.0, Vec3::ZERO);
        assert!(accel_excess(&c, 6.0) < 1e-12);
        let end = c.last().unwrap();
        println!("corner: end {:?} vs {:?}", end.position, corner(3.9));
        assert!(
            end.position.distance(corner(3.9)) < 0.5,
            "settles back onto the route"
        );
    }

    #[test]
    fn govern_starts_from_the_given_acceleration_within_the_limit() {
        let f = |t: f64| Vec3::new(5.0 * t, 0.0, 10.0);
        let mut g = reference(f, 20, 0.25);
        let a0 = Vec3::new(0.0, 3.0, 0.0);
        govern(&mut g, 6.0, a0);
        assert_eq!(g[0].acceleration, a0);
        assert_eq!(g[0].position, f(0.0));
        // The reference ramps from a0 instead of stepping to the plan's (zero).
        let mid = sample_trajectory(&g, 0.125).unwrap().acceleration;
        assert!(mid.y > 0.5 && mid.y < 3.0, "{mid:?}");
        let mut h = reference(f, 20, 0.25);
        govern(&mut h, 6.0, Vec3::new(20.0, 0.0, 0.0));
        assert!((h[0].acceleration.norm() - 6.0).abs() < 1e-12, "clamped");
        assert!(accel_excess(&h, 6.0) < 1e-12);
        let mut nan = reference(f, 20, 0.25);
        govern(&mut nan, 6.0, Vec3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(nan[0].acceleration, Vec3::ZERO, "non-finite taken as zero");
    }
}
