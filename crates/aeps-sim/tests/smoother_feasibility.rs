//! The smoother's solution of random feasible problems satisfies every constraint
//! (start state, exact jerk dynamics, acceleration and speed cones, half-spaces,
//! speed along a direction, altitude bounds, terminal equalities) to 1e-6 relative,
//! is no worse than a known feasible trajectory, agrees with a fresh solver when the
//! solver is reused, and is bit-for-bit repeatable.

use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use aeps_sim::plan::smoother::{
    HalfSpace, Smoother, SmootherConfig, SmootherMethod, SmootherProblem, SmootherSolution,
    SmootherStatus,
};
use rand::{Rng, SeedableRng};

use crate::common;
use common::integrate;
use rand_chacha::ChaCha8Rng;

/// Relative tolerance of every check.
const TOL: f64 = 1e-6;

fn rand_vec(rng: &mut ChaCha8Rng, r: f64) -> Vec3 {
    Vec3::new(
        rng.random_range(-r..r),
        rng.random_range(-r..r),
        rng.random_range(-r..r),
    )
}

fn unit(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        if let Some(u) = rand_vec(rng, 1.0).normalized() {
            return u;
        }
    }
}

/// Everything a random problem constrains, kept to check the solution independently
/// of the smoother's own `max_violation`.
struct Case {
    problem: SmootherProblem,
    reference: Vec<Knot>,
    start: Knot,
    dt: f64,
    a_max: Vec<f64>,
    v_max: f64,
    half_spaces: Vec<HalfSpace>,
    min_speed: (Vec3, f64, usize),
    z_bounds: (f64, f64),
    terminal_velocity: Option<Vec3>,
}

/// A problem that a random reference trajectory satisfies with margin, with
/// waypoints pulled away from it so that constraints become active.
fn random_case(rng: &mut ChaCha8Rng, n: usize) -> Case {
    let cfg = SmootherConfig {
        knots: n,
        ..SmootherConfig::default()
    };
    let dt = cfg.dt_s;
    let start = Knot {
        t_s: rng.random_range(0.0..100.0),
        position: Vec3::new(
            rng.random_range(-200.0..200.0),
            rng.random_range(-200.0..200.0),
            rng.random_range(5.0..40.0),
        ),
        velocity: rand_vec(rng, 4.0) + Vec3::new(3.0, 0.0, 0.0),
        acceleration: rand_vec(rng, 1.5),
    };
    let jerks: Vec<Vec3> = (0..n).map(|_| rand_vec(rng, 4.0)).collect();
    let reference = integrate(start, &jerks, dt);
    let r = &reference[1..];

    let a_max: Vec<f64> = reference
        .iter()
        .map(|k| k.acceleration.norm() + rng.random_range(0.1..1.0))
        .collect();
    let v_max = r.iter().map(|k| k.velocity.norm()).fold(0.0, f64::max) + 0.3;
    let half_spaces: Vec<HalfSpace> = (0..6)
        .map(|_| {
            let knot = rng.random_range(1..=n);
            let normal = unit(rng) * rng.random_range(0.5..2.0);
            HalfSpace {
                knot,
                normal,
                offset_m: normal.dot(reference[knot].position) - rng.random_range(0.05..0.5),
            }
        })
        .collect();
    let dir = (reference[n].position - start.position)
        .normalized()
        .unwrap_or(Vec3::X);
    let from = n / 4;
    let v_min = r[from - 1..]
        .iter()
        .map(|k| dir.dot(k.velocity))
        .fold(f64::INFINITY, f64::min)
        - 0.2;
    let z_lo = r.iter().map(|k| k.position.z).fold(f64::INFINITY, f64::min) - 0.2;
    let z_hi = r
        .iter()
        .map(|k| k.position.z)
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.2;

    let mut b = SmootherProblem::builder(&cfg, start)
        .accel_limits(a_max.clone())
        .max_speed(v_max)
        .half_spaces(half_spaces.iter().copied())
        .min_speed_along(dir * 3.0, v_min, from)
        .min_altitude(z_lo)
        .max_altitude(z_hi)
        .terminal_velocity_target(rand_vec(rng, 6.0));
    for knot in [n / 3, 2 * n / 3, n] {
        b = b.waypoint(knot, reference[knot].position + rand_vec(rng, 8.0));
    }
    let terminal_velocity = rng.random_bool(0.5).then(|| reference[n].velocity);
    if let Some(v) = terminal_velocity {
        b = b.terminal_velocity(v);
    }
    let problem = b.build().expect("valid problem");
    let half_spaces = half_spaces
        .into_iter()
        .map(|h| {
            let s = h.normal.norm();
            HalfSpace {
                normal: h.normal / s,
                offset_m: h.offset_m / s,
                ..h
            }
        })
        .collect();
    Case {
        problem,
        reference,
        start,
        dt,
        a_max,
        v_max,
        half_spaces,
        min_speed: (dir, v_min, from),
        z_bounds: (z_lo, z_hi),
        terminal_velocity,
    }
}

/// Check every constraint on `sol.knots`; returns how many inequalities are active
/// (within 1e-4 of their bound).
fn check(case: &Case, sol: &SmootherSolution) -> usize {
    let k = &sol.knots;
    let n = case.problem.knots();
    let dt = case.dt;
    assert_eq!(k.len(), n + 1);
    assert_eq!(k[0], case.start, "knot 0 must be the start state");
    let close = |a: Vec3, b: Vec3, scale: f64, what: &str, i: usize| {
        let e = (a - b).norm();
        assert!(e <= TOL * scale.max(1.0), "{what} at knot {i}: error {e:e}");
    };
    let mut active = 0;
    let mut ineq = |slack: f64, scale: f64, what: &str, i: usize| {
        assert!(
            slack >= -TOL * scale.max(1.0),
            "{what} at knot {i} violated by {:e}",
            -slack
        );
        if slack < 1e-4 * scale.max(1.0) {
            active += 1;
        }
    };
    for i in 0..n {
        let (a, b) = (&k[i], &k[i + 1]);
        assert!((b.t_s - (case.start.t_s + (i + 1) as f64 * dt)).abs() < 1e-9);
        let j = (b.acceleration - a.acceleration) / dt;
        let p = a.position
            + a.velocity * dt
            + a.acceleration * (dt * dt / 2.0)
            + j * (dt * dt * dt / 6.0);
        let v = a.velocity + a.acceleration * dt + j * (dt * dt / 2.0);
        close(b.position, p, b.position.norm(), "position dynamics", i + 1);
        close(b.velocity, v, b.velocity.norm(), "velocity dynamics", i + 1);
    }
    for (i, knot) in k.iter().enumerate().skip(1) {
        ineq(
            case.a_max[i] - knot.acceleration.norm(),
            case.a_max[i],
            "acceleration cone",
            i,
        );
        ineq(
            case.v_max - knot.velocity.norm(),
            case.v_max,
            "speed cone",
            i,
        );
        let (dir, v_min, from) = case.min_speed;
        if i >= from {
            ineq(
                dir.dot(knot.velocity) - v_min,
                v_min.abs(),
                "speed along",
                i,
            );
        }
        let (lo, hi) = case.z_bounds;
        ineq(knot.position.z - lo, lo.abs(), "minimum altitude", i);
        ineq(hi - knot.position.z, hi.abs(), "maximum altitude", i);
    }
    for h in &case.half_spaces {
        let p = k[h.knot].position;
        ineq(
            h.normal.dot(p) - h.offset_m,
            h.offset_m.abs().max(p.norm()),
            "half-space",
            h.knot,
        );
    }
    if let Some(v) = case.terminal_velocity {
        close(k[n].velocity, v, v.norm(), "terminal velocity", n);
    }
    active
}

#[test]
fn random_feasible_problems_satisfy_every_constraint() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0001);
    let mut total_active = 0;
    let mut problems_with_active = 0;
    for (trial, n) in [20, 40, 40, 60, 40, 30, 40, 50, 40, 25, 40, 60]
        .into_iter()
        .enumerate()
    {
        let case = random_case(&mut rng, n);
        let cfg = SmootherConfig {
            knots: n,
            ..SmootherConfig::default()
        };
        let mut smoother = Smoother::new(&cfg).unwrap();
        let sol = smoother.solve(&case.problem);
        assert_eq!(sol.status, SmootherStatus::Solved, "trial {trial}: {sol:?}");
        let active = check(&case, &sol);
        total_active += active;
        problems_with_active += usize::from(active > 0);
        assert!(
            sol.max_violation <= TOL,
            "trial {trial}: reported violation {:e}",
            sol.max_violation
        );
        // Optimality: no worse than the feasible reference trajectory.
        let j_ref = case.problem.objective(&case.reference);
        assert!(
            sol.objective <= j_ref + TOL * j_ref.abs().max(1.0),
            "trial {trial}: objective {} above the reference's {j_ref}",
            sol.objective
        );
        assert!((sol.objective - case.problem.objective(&sol.knots)).abs() < 1e-9);
        assert!(case.problem.max_violation(&case.reference) < 1e-9);
    }
    // The problems must exercise the constraints, or the test proves little.
    assert!(
        problems_with_active >= 8,
        "{problems_with_active} problems with active constraints"
    );
    assert!(
        total_active >= 20,
        "{total_active} active constraints in all"
    );
}

/// The structured solver and Clarabel reach the same optimum on the random problems
/// the structured one takes (those without a hard terminal velocity), and the
/// structured one solves every one of them without falling back.
#[test]
fn structured_solver_matches_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0004);
    let mut compared = 0;
    let mut worst_objective: f64 = 0.0;
    let mut worst_position: f64 = 0.0;
    let mut active = 0;
    for n in [20, 30, 40, 50, 60].into_iter().cycle().take(60) {
        let case = random_case(&mut rng, n);
        if case.terminal_velocity.is_some() {
            continue;
        }
        let cfg = SmootherConfig {
            knots: n,
            ..SmootherConfig::default()
        };
        let fast = Smoother::new(&cfg).unwrap().solve(&case.problem);
        let reference = Smoother::new(&SmootherConfig {
            method: SmootherMethod::Clarabel,
            ..cfg.clone()
        })
        .unwrap()
        .solve(&case.problem);
        assert_eq!(fast.status, SmootherStatus::Solved, "{fast:?}");
        assert_eq!(fast.method, SmootherMethod::Structured, "it fell back");
        assert_eq!(reference.status, SmootherStatus::Solved);
        assert_eq!(reference.method, SmootherMethod::Clarabel);
        active += check(&case, &fast);
        assert!(
            fast.max_violation <= TOL,
            "violation {:e}",
            fast.max_violation
        );
        let scale = 1.0 + reference.objective.abs();
        let dj = (fast.objective - reference.objective).abs() / scale;
        worst_objective = worst_objective.max(dj);
        for (x, y) in fast.knots.iter().zip(&reference.knots) {
            worst_position = worst_position.max((x.position - y.position).norm());
        }
        compared += 1;
    }
    println!(
        "{compared} problems: objective differs by at most {worst_objective:e} relative, \
         positions by {worst_position:e} m; {active} active constraints"
    );
    assert!(compared >= 20, "only {compared} problems compared");
    assert!(active >= 40, "{active} active constraints");
    assert!(
        worst_objective <= 1e-6,
        "objective differs by {worst_objective:e}"
    );
    assert!(
        worst_position <= 1e-3,
        "positions differ by {worst_position:e} m"
    );
}

#[test]
fn reused_solver_matches_a_fresh_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0002);
    let n = 40;
    let cfg = SmootherConfig {
        knots: n,
        ..SmootherConfig::default()
    };
    let mut reused = Smoother::new(&cfg).unwrap();
    for trial in 0..6 {
        let case = random_case(&mut rng, n);
        let a = reused.solve(&case.problem);
        let b = Smoother::new(&cfg).unwrap().solve(&case.problem);
        assert_eq!(a.status, SmootherStatus::Solved, "trial {trial}");
        assert_eq!(b.status, SmootherStatus::Solved, "trial {trial}");
        check(&case, &a);
        let scale = 1.0 + b.objective.abs();
        assert!(
            (a.objective - b.objective).abs() <= 1e-6 * scale,
            "trial {trial}: {} vs {}",
            a.objective,
            b.objective
        );
        for (x, y) in a.knots.iter().zip(&b.knots) {
            assert!((x.position - y.position).norm() < 1e-4, "trial {trial}");
        }
    }
}

#[test]
fn the_same_sequence_of_problems_gives_identical_bits() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0003);
    let cases: Vec<Case> = (0..3).map(|_| random_case(&mut rng, 40)).collect();
    let run = || {
        let mut s = Smoother::new(&SmootherConfig::default()).unwrap();
        cases
            .iter()
            .chain(cases.iter())
            .map(|c| s.solve(&c.problem))
            .collect::<Vec<_>>()
    };
    let (a, b) = (run(), run());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.status, SmootherStatus::Solved);
        assert_eq!(x.iterations, y.iterations);
        assert_eq!(x.objective.to_bits(), y.objective.to_bits());
        for (u, v) in x.knots.iter().zip(&y.knots) {
            for (f, g) in [
                (u.position, v.position),
                (u.velocity, v.velocity),
                (u.acceleration, v.acceleration),
            ] {
                for (r, s) in f.to_array().iter().zip(g.to_array()) {
                    assert_eq!(r.to_bits(), s.to_bits());
                }
            }
        }
    }
}
