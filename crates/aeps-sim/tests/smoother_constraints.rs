//! Each constraint of the smoother acts and holds: an active acceleration cone
//! (scalar, per knot or about the thrust centre) changes the solution and bounds it,
//! the minimum speed along a direction binds, contradictory half-spaces give
//! `Infeasible` (not a panic), a tiny iteration budget gives `MaxIterations`, NaN or
//! out-of-range input is an `Err` from the builder, solver reuse survives structure
//! changes, the fallback manoeuvre obeys the same model and bound, and a smoother
//! can move to another thread.

use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use aeps_sim::Error;
use aeps_sim::plan::smoother::{
    Smoother, SmootherConfig, SmootherMethod, SmootherProblem, SmootherProblemBuilder,
    SmootherSolution, SmootherStatus, fallback_brake_and_climb,
};

const G: f64 = 9.80665;

fn start() -> Knot {
    Knot {
        t_s: 3.0,
        position: Vec3::new(10.0, 5.0, 20.0),
        velocity: Vec3::new(5.0, 0.0, 0.0),
        acceleration: Vec3::ZERO,
    }
}

/// A dodge: waypoints 6 m to the side and back, 4 s at 5 m/s.
fn dodge(cfg: &SmootherConfig) -> SmootherProblemBuilder {
    let n = cfg.knots;
    let s = start();
    let along = |k: usize| s.position + s.velocity * (k as f64 * cfg.dt_s);
    SmootherProblem::builder(cfg, s)
        .waypoint(n / 4, along(n / 4) + Vec3::new(0.0, 6.0, 1.0))
        .waypoint(n / 2, along(n / 2) + Vec3::new(0.0, 6.0, 1.0))
        .waypoint(n, along(n))
        .terminal_velocity_target(s.velocity)
}

fn max_accel(sol: &SmootherSolution) -> f64 {
    sol.knots[1..]
        .iter()
        .map(|k| k.acceleration.norm())
        .fold(0.0, f64::max)
}

fn solve(cfg: &SmootherConfig, p: &SmootherProblem) -> SmootherSolution {
    Smoother::new(cfg).unwrap().solve(p)
}

#[test]
fn active_acceleration_cone_changes_the_solution_and_holds() {
    let cfg = SmootherConfig::default();
    let free = solve(&cfg, &dodge(&cfg).build().unwrap());
    assert_eq!(free.status, SmootherStatus::Solved);
    let a_free = max_accel(&free);
    assert!(
        a_free > 2.0,
        "the dodge must need some acceleration, got {a_free}"
    );

    let a_max = 0.6 * a_free;
    let bounded = solve(&cfg, &dodge(&cfg).accel_limit(a_max).build().unwrap());
    assert_eq!(bounded.status, SmootherStatus::Solved);
    let a_bounded = max_accel(&bounded);
    assert!(a_bounded <= a_max * (1.0 + 1e-6), "{a_bounded} > {a_max}");
    assert!(
        a_bounded > a_max * (1.0 - 1e-4),
        "the cone must be active: {a_bounded} < {a_max}"
    );
    let moved = free
        .knots
        .iter()
        .zip(&bounded.knots)
        .map(|(a, b)| (a.position - b.position).norm())
        .fold(0.0, f64::max);
    assert!(
        moved > 0.05,
        "the bound must change the path, moved {moved} m"
    );
    assert!(
        bounded.objective > free.objective,
        "a binding bound costs something"
    );
    assert!(bounded.max_violation <= 1e-6);
}

#[test]
fn per_knot_acceleration_limits_hold_knot_by_knot() {
    let cfg = SmootherConfig::default();
    let n = cfg.knots;
    // Less power (acceleration) in the middle of the horizon.
    let limits: Vec<f64> = (0..=n)
        .map(|k| if (8..=24).contains(&k) { 1.0 } else { 6.0 })
        .collect();
    let sol = solve(
        &cfg,
        &dodge(&cfg).accel_limits(limits.clone()).build().unwrap(),
    );
    assert_eq!(sol.status, SmootherStatus::Solved);
    let mut active = 0;
    for (k, knot) in sol.knots.iter().enumerate().skip(1) {
        let a = knot.acceleration.norm();
        assert!(
            a <= limits[k] * (1.0 + 1e-6),
            "knot {k}: {a} > {}",
            limits[k]
        );
        active += usize::from(a > limits[k] * (1.0 - 1e-4));
    }
    assert!(active >= 3, "only {active} knots at their limit");
}

#[test]
fn thrust_cone_about_gravity_bounds_the_thrust_acceleration() {
    let cfg = SmootherConfig::default();
    // Thrust-to-weight 1.3: ||a + g z|| <= 1.3 g.
    let a_max = 1.3 * G;
    let sol = solve(
        &cfg,
        &dodge(&cfg)
            .accel_limit(a_max)
            .accel_center(Vec3::new(0.0, 0.0, -G))
            .waypoint(cfg.knots / 2, start().position + Vec3::new(10.0, 8.0, 12.0))
            .build()
            .unwrap(),
    );
    assert_eq!(sol.status, SmootherStatus::Solved);
    let mut worst = 0.0f64;
    for k in &sol.knots[1..] {
        let thrust = (k.acceleration + Vec3::new(0.0, 0.0, G)).norm();
        assert!(thrust <= a_max * (1.0 + 1e-6), "{thrust} > {a_max}");
        worst = worst.max(thrust);
    }
    assert!(
        worst > a_max * (1.0 - 1e-4),
        "climb must use all the thrust: {worst}"
    );
}

#[test]
fn minimum_speed_along_a_direction_binds() {
    let cfg = SmootherConfig::default();
    // Hard stop at a point: without the bound the UAV would slow to 0.
    let stop = start().position + Vec3::new(12.0, 0.0, 0.0);
    let base = || {
        SmootherProblem::builder(&cfg, start())
            .accel_limit(6.0)
            .terminal_position(stop)
    };
    let free = solve(&cfg, &base().build().unwrap());
    assert_eq!(free.status, SmootherStatus::Solved);
    let slowest = |s: &SmootherSolution, from: usize| {
        s.knots[from..]
            .iter()
            .map(|k| k.velocity.x)
            .fold(f64::INFINITY, f64::min)
    };
    assert!(slowest(&free, 1) < 2.0);
    let bounded = solve(
        &cfg,
        &base().min_speed_along(Vec3::X, 2.0, 1).build().unwrap(),
    );
    assert_eq!(bounded.status, SmootherStatus::Solved);
    let v = slowest(&bounded, 1);
    assert!((2.0 - 1e-6..2.0 + 1e-4).contains(&v), "slowest {v}");
}

#[test]
fn contradictory_half_spaces_are_infeasible_not_a_panic() {
    let cfg = SmootherConfig::default();
    let p = dodge(&cfg)
        .accel_limit(5.0)
        .max_speed(8.0)
        .half_space(20, Vec3::Y, 7.0) // y >= 7 ...
        .half_space(20, -Vec3::Y, -3.0) // ... and y <= 3
        .build()
        .unwrap();
    let mut smoother = Smoother::new(&cfg).unwrap();
    let sol = smoother.solve(&p);
    assert_eq!(sol.status, SmootherStatus::Infeasible);
    assert!(sol.knots.is_empty());
    assert!(sol.max_violation.is_infinite());
    // The smoother is still usable afterwards.
    let ok = smoother.solve(&dodge(&cfg).accel_limit(5.0).build().unwrap());
    assert_eq!(ok.status, SmootherStatus::Solved);
}

#[test]
fn unreachable_terminal_state_is_infeasible() {
    let cfg = SmootherConfig::default();
    // 4 s at 5 m/s with at most 0.5 m/s^2 cannot end 100 m away at rest.
    let p = SmootherProblem::builder(&cfg, start())
        .accel_limit(0.5)
        .terminal_position(start().position + Vec3::new(100.0, 0.0, 0.0))
        .terminal_velocity(Vec3::ZERO)
        .build()
        .unwrap();
    assert_eq!(solve(&cfg, &p).status, SmootherStatus::Infeasible);
}

#[test]
fn tiny_iteration_budget_reports_max_iterations() {
    // Clarabel alone spends its budget; the structured solver spends its own and then
    // falls back to Clarabel, which spends the same again.
    for (method, iterations) in [
        (SmootherMethod::Clarabel, 2),
        (SmootherMethod::Structured, 4),
    ] {
        let cfg = SmootherConfig {
            max_iter: 2,
            method,
            ..SmootherConfig::default()
        };
        let sol = solve(
            &cfg,
            &dodge(&cfg).accel_limit(3.0).max_speed(6.0).build().unwrap(),
        );
        assert_eq!(sol.status, SmootherStatus::MaxIterations, "{method:?}");
        assert_eq!(sol.iterations, iterations, "{method:?}");
        assert_eq!(sol.method, SmootherMethod::Clarabel, "{method:?}");
        assert_eq!(sol.knots.len(), cfg.knots + 1);
    }
}

#[test]
fn nan_and_out_of_range_input_is_an_error() {
    let cfg = SmootherConfig::default();
    let nan = Vec3::new(f64::NAN, 0.0, 0.0);
    let bad_start = Knot {
        velocity: nan,
        ..start()
    };
    let cases: Vec<(&str, Result<SmootherProblem, Error>)> = vec![
        ("start", SmootherProblem::builder(&cfg, bad_start).build()),
        ("waypoint", dodge(&cfg).waypoint(5, nan).build()),
        (
            "weight",
            dodge(&cfg)
                .weighted_waypoint(5, Vec3::ZERO, f64::NAN)
                .build(),
        ),
        ("accel", dodge(&cfg).accel_limit(f64::NAN).build()),
        ("accel per knot", {
            let mut l = vec![4.0; cfg.knots + 1];
            l[7] = f64::INFINITY;
            dodge(&cfg).accel_limits(l).build()
        }),
        ("speed", dodge(&cfg).max_speed(f64::NAN).build()),
        (
            "half-space normal",
            dodge(&cfg).half_space(3, nan, 1.0).build(),
        ),
        (
            "half-space offset",
            dodge(&cfg).half_space(3, Vec3::Z, f64::NAN).build(),
        ),
        ("altitude", dodge(&cfg).min_altitude(f64::NAN).build()),
        ("terminal", dodge(&cfg).terminal_position(nan).build()),
        ("target", dodge(&cfg).terminal_velocity_target(nan).build()),
        (
            "zero normal",
            dodge(&cfg).half_space(3, Vec3::ZERO, 1.0).build(),
        ),
        ("knot 0", dodge(&cfg).waypoint(0, Vec3::ZERO).build()),
        ("knot N+1", dodge(&cfg).half_space(41, Vec3::Z, 0.0).build()),
        ("negative accel", dodge(&cfg).accel_limit(-1.0).build()),
        (
            "altitudes crossed",
            dodge(&cfg).min_altitude(30.0).max_altitude(10.0).build(),
        ),
        ("length", dodge(&cfg).accel_limits(vec![3.0; 5]).build()),
        (
            "dt",
            SmootherProblem::builder(
                &SmootherConfig {
                    dt_s: f64::NAN,
                    ..SmootherConfig::default()
                },
                start(),
            )
            .build(),
        ),
    ];
    for (what, r) in cases {
        let e = r.expect_err(what);
        assert!(!e.to_string().is_empty());
        if what == "waypoint" {
            assert!(matches!(e, Error::NonFinite { .. }), "{e}");
            assert!(e.to_string().contains("waypoint"), "{e}");
        }
    }
}

#[test]
fn solver_reuse_survives_structure_changes() {
    let cfg = SmootherConfig::default();
    let a = dodge(&cfg)
        .accel_limit(4.0)
        .half_space(10, Vec3::Y, -1.0)
        .build()
        .unwrap();
    let b = dodge(&cfg)
        .accel_limit(4.0)
        .max_speed(7.0)
        .half_space(30, Vec3::Z, 0.0)
        .build()
        .unwrap();
    let mut s = Smoother::new(&cfg).unwrap();
    for p in [&a, &b, &a, &b] {
        let reused = s.solve(p);
        let fresh = solve(&cfg, p);
        assert_eq!(reused.status, SmootherStatus::Solved);
        assert!((reused.objective - fresh.objective).abs() <= 1e-8 * (1.0 + fresh.objective));
    }
}

#[test]
fn fallback_respects_the_acceleration_bound_of_a_problem() {
    let cfg = SmootherConfig::default();
    let s = Knot {
        velocity: Vec3::new(7.0, 2.0, -1.0),
        ..start()
    };
    let knots = fallback_brake_and_climb(s, cfg.dt_s, cfg.knots, 3.0, 1.5);
    let p = SmootherProblem::builder(&cfg, s)
        .accel_limit(3.0)
        .build()
        .unwrap();
    // Same model and bound as the smoother: no violation at all.
    assert!(p.max_violation(&knots) < 1e-9);
    let last = knots.last().unwrap();
    assert!(
        last.velocity.horizontal_norm() < 0.05,
        "{:?}",
        last.velocity
    );
    assert!((last.velocity.z - 1.5).abs() < 0.05, "{:?}", last.velocity);
    assert!(
        last.position.z > s.position.z,
        "it must end higher than it started"
    );
}

#[test]
fn smoother_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Smoother>();
    assert_send::<SmootherProblem>();
}
