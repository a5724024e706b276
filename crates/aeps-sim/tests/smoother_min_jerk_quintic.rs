//! With hard start and terminal states and no active inequality, the discrete
//! minimum-jerk solution converges to the continuous minimum-jerk quintic of
//! Flash & Hogan (J. Neurosci. 5(7), 1985) between the same boundary states: within
//! 1 cm at N = 40 over 4 s, and closer at N = 80 over the same 4 s, the error
//! shrinking as dt^2 (halving dt divides it by about 4).

use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use aeps_sim::plan::smoother::{Smoother, SmootherConfig, SmootherProblem, SmootherStatus};

/// Coefficients c0..c5 of the quintic with p, v, a given at t = 0 and t = T (one axis).
fn quintic(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64, t: f64) -> [f64; 6] {
    let (c0, c1, c2) = (p0, v0, a0 / 2.0);
    // Remaining conditions on c3, c4, c5.
    let r = [
        p1 - (c0 + c1 * t + c2 * t * t),
        v1 - (c1 + 2.0 * c2 * t),
        a1 - 2.0 * c2,
    ];
    let m = [
        [t.powi(3), t.powi(4), t.powi(5)],
        [3.0 * t * t, 4.0 * t.powi(3), 5.0 * t.powi(4)],
        [6.0 * t, 12.0 * t * t, 20.0 * t.powi(3)],
    ];
    let x = solve3(m, r);
    [c0, c1, c2, x[0], x[1], x[2]]
}

/// Cramer's rule for a 3x3 system.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let mut mi = m;
        for row in 0..3 {
            mi[row][i] = r[row];
        }
        *o = det(mi) / d;
    }
    out
}

fn eval(c: &[f64; 6], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * t + ci)
}

/// Largest position error (m) of the smoother against the quintic, and the
/// largest acceleration error (m/s^2), with N knots over `horizon_s`.
fn max_error(n: usize, horizon_s: f64) -> (f64, f64) {
    let start = Knot {
        t_s: 12.0,
        position: Vec3::new(1.0, -2.0, 10.0),
        velocity: Vec3::new(3.0, 1.0, 0.5),
        acceleration: Vec3::new(0.5, -1.0, 0.2),
    };
    let (p1, v1, a1) = (
        Vec3::new(15.0, 4.0, 12.0),
        Vec3::new(2.0, 0.0, -0.5),
        Vec3::new(-0.3, 0.4, 0.0),
    );
    let cfg = SmootherConfig {
        knots: n,
        dt_s: horizon_s / n as f64,
        ..SmootherConfig::default()
    };
    let problem = SmootherProblem::builder(&cfg, start)
        .terminal_position(p1)
        .terminal_velocity(v1)
        .terminal_acceleration(a1)
        .build()
        .unwrap();
    let sol = Smoother::new(&cfg).unwrap().solve(&problem);
    assert_eq!(sol.status, SmootherStatus::Solved);
    assert_eq!(sol.knots.len(), n + 1);
    let axes = |v: Vec3| v.to_array();
    let coef: Vec<[f64; 6]> = (0..3)
        .map(|c| {
            quintic(
                axes(start.position)[c],
                axes(start.velocity)[c],
                axes(start.acceleration)[c],
                axes(p1)[c],
                axes(v1)[c],
                axes(a1)[c],
                horizon_s,
            )
        })
        .collect();
    let (mut ep, mut ea) = (0.0f64, 0.0f64);
    for k in &sol.knots {
        let t = k.t_s - start.t_s;
        let p = Vec3::new(eval(&coef[0], t), eval(&coef[1], t), eval(&coef[2], t));
        // Second derivative of each quintic.
        let acc = |c: &[f64; 6]| {
            2.0 * c[2] + 6.0 * c[3] * t + 12.0 * c[4] * t * t + 20.0 * c[5] * t.powi(3)
        };
        let a = Vec3::new(acc(&coef[0]), acc(&coef[1]), acc(&coef[2]));
        ep = ep.max((k.position - p).norm());
        ea = ea.max((k.acceleration - a).norm());
    }
    // The hard terminal state is met.
    let last = sol.knots.last().unwrap();
    assert!((last.position - p1).norm() < 1e-6);
    assert!((last.velocity - v1).norm() < 1e-6);
    assert!((last.acceleration - a1).norm() < 1e-6);
    (ep, ea)
}

#[test]
fn discrete_minimum_jerk_converges_to_the_quintic() {
    let (e40, a40) = max_error(40, 4.0);
    let (e80, a80) = max_error(80, 4.0);
    eprintln!("position error: N=40 {e40:e} m, N=80 {e80:e} m; acceleration {a40:e}, {a80:e}");
    assert!(e40 < 1e-2, "N = 40: {e40} m from the quintic");
    // Second order in dt: halving dt divides the error by about 4.
    assert!(
        e80 < e40 / 3.0,
        "N = 80 ({e80} m) must be ~4x closer than N = 40 ({e40} m)"
    );
    assert!(a80 < a40 / 3.0, "acceleration: N = 80 {a80}, N = 40 {a40}");
}

#[test]
fn quintic_reference_meets_its_boundary_conditions() {
    // Guard the reference itself: the quintic must hit its end state.
    let c = quintic(1.0, 2.0, 3.0, 10.0, -1.0, 0.5, 3.0);
    let t = 3.0;
    let v = c[1]
        + 2.0 * c[2] * t
        + 3.0 * c[3] * t * t
        + 4.0 * c[4] * t.powi(3)
        + 5.0 * c[5] * t.powi(4);
    let a = 2.0 * c[2] + 6.0 * c[3] * t + 12.0 * c[4] * t * t + 20.0 * c[5] * t.powi(3);
    assert!((eval(&c, t) - 10.0).abs() < 1e-9);
    assert!((v + 1.0).abs() < 1e-9);
    assert!((a - 0.5).abs() < 1e-9);
}
