//! With no inequality at all (soft waypoints and a soft terminal velocity only), the
//! smoother's problem is an unconstrained quadratic in the jerks. Its minimizer is
//! computed here independently of both solvers: the Hessian and gradient are read off
//! the problem's own objective (exact for a quadratic), and the normal equations are
//! solved by Gaussian elimination. The structured solver must match it (at its
//! starting point, without falling back) and so must Clarabel.

use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use aeps_sim::plan::smoother::{
    Smoother, SmootherConfig, SmootherMethod, SmootherProblem, SmootherStatus,
};

use crate::common;

/// Knots from `start` under the jerks `u`, 3 components per interval.
fn integrate(start: Knot, u: &[f64], dt: f64) -> Vec<Knot> {
    let jerks: Vec<Vec3> = u.chunks(3).map(|j| Vec3::new(j[0], j[1], j[2])).collect();
    common::integrate(start, &jerks, dt)
}

/// Solve `a x = b` by Gaussian elimination with partial pivoting.
fn gauss(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        let b_c = b[c];
        let (done, rest) = a.split_at_mut(c + 1);
        let pivot = &done[c];
        for (row, br) in rest.iter_mut().zip(&mut b[c + 1..]) {
            let f = row[c] / pivot[c];
            for (x, p) in row[c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            *br -= f * b_c;
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// The minimizer of the problem's objective over the jerks, from its Hessian and
/// gradient (finite differences of a quadratic are exact up to round-off).
fn closed_form(problem: &SmootherProblem) -> Vec<Knot> {
    let n = 3 * problem.knots();
    let dt = problem.dt_s();
    let start = *problem.start();
    let j = |u: &[f64]| problem.objective(&integrate(start, u, dt));
    let unit = |i: usize, s: f64| {
        let mut u = vec![0.0; n];
        u[i] = s;
        u
    };
    let c = j(&vec![0.0; n]);
    let plus: Vec<f64> = (0..n).map(|i| j(&unit(i, 1.0))).collect();
    let minus: Vec<f64> = (0..n).map(|i| j(&unit(i, -1.0))).collect();
    let g: Vec<f64> = (0..n).map(|i| (plus[i] - minus[i]) / 2.0).collect();
    let mut h = vec![vec![0.0; n]; n];
    for i in 0..n {
        h[i][i] = plus[i] + minus[i] - 2.0 * c;
        for k in 0..i {
            let mut u = unit(i, 1.0);
            u[k] = 1.0;
            let v = j(&u) - plus[i] - plus[k] + c;
            h[i][k] = v;
            h[k][i] = v;
        }
    }
    let u = gauss(h, g.iter().map(|x| -x).collect());
    integrate(start, &u, dt)
}

#[test]
fn unconstrained_problem_matches_the_normal_equations() {
    let cfg = SmootherConfig {
        knots: 20,
        dt_s: 0.15,
        ..SmootherConfig::default()
    };
    let start = Knot {
        t_s: 3.0,
        position: Vec3::new(120.0, -40.0, 12.0),
        velocity: Vec3::new(4.0, 1.0, -0.5),
        acceleration: Vec3::new(-1.0, 0.5, 0.3),
    };
    let problem = SmootherProblem::builder(&cfg, start)
        .waypoint(5, start.position + Vec3::new(3.5, 2.0, 0.5))
        .weighted_waypoint(12, start.position + Vec3::new(9.0, -1.0, 1.0), 40.0)
        .waypoint(20, start.position + Vec3::new(13.0, 0.0, 0.0))
        .terminal_velocity_target(Vec3::new(5.0, 0.0, 0.0))
        .build()
        .unwrap();
    let want = closed_form(&problem);
    let scale = 1.0 + problem.objective(&want).abs();
    for method in [SmootherMethod::Structured, SmootherMethod::Clarabel] {
        let sol = Smoother::new(&SmootherConfig {
            method,
            ..cfg.clone()
        })
        .unwrap()
        .solve(&problem);
        assert_eq!(sol.status, SmootherStatus::Solved, "{method:?}");
        assert_eq!(sol.method, method, "{method:?} fell back");
        if method == SmootherMethod::Structured {
            // Its starting point (the solve with identity cone scaling) is already
            // the minimizer when there is no cone at all.
            assert_eq!(sol.iterations, 0, "no iteration after the starting point");
        }
        let worst = sol
            .knots
            .iter()
            .zip(&want)
            .map(|(a, b)| {
                (a.position - b.position)
                    .norm()
                    .max((a.acceleration - b.acceleration).norm())
            })
            .fold(0.0, f64::max);
        println!(
            "{method:?}: objective {} vs {} (normal equations), largest knot difference {worst:e}",
            sol.objective,
            problem.objective(&want)
        );
        assert!(worst < 1e-6, "{method:?}: knots differ by {worst:e}");
        assert!((sol.objective - problem.objective(&want)).abs() <= 1e-9 * scale);
    }
}
