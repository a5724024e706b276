//! Minimum-jerk trajectory smoother for a multirotor: a second-order cone program
//! solved by a structure-exploiting interior-point method, with Clarabel as the
//! reference and the fallback.
//!
//! # Model
//!
//! Knots `k = 0..=N` are `dt_s` apart; knot 0 is the fixed start state. The state
//! `(p, v, a)` (position, velocity, acceleration, ENU, gravity excluded) follows an
//! exact triple integrator with a piecewise-constant jerk `j_k` on interval `k`:
//!
//! ```text
//! p[k+1] = p[k] + v[k] dt + a[k] dt^2/2 + j[k] dt^3/6
//! v[k+1] = v[k] + a[k] dt + j[k] dt^2/2
//! a[k+1] = a[k] + j[k] dt
//! ```
//!
//! # Objective
//!
//! ```text
//! J = w_j  sum_k |j[k]|^2 dt                  (minimum jerk)
//!   + sum_i w_i |p[k_i] - target_i|^2          (soft waypoints: "through or near")
//!   + w_v |v[N] - v_target|^2                  (optional soft terminal velocity)
//! ```
//!
//! # Constraints (on knots 1..=N; knot 0 is given)
//!
//! - optional hard terminal position, velocity and acceleration (equalities);
//! - acceleration cone `||a[k] - c|| <= a_max[k]` (scalar or per knot; `c` is zero
//!   unless set, e.g. `-g z` to bound the thrust acceleration);
//! - speed cone `||v[k]|| <= v_max`;
//! - speed along a reference direction `d . v[k] >= v_min` from a given knot on;
//! - half-spaces `n_i . p[k_i] >= d_i` (clearance from predicted obstacles);
//! - altitude bounds `z_min <= p_z[k] <= z_max`.
//!
//! # Solvers
//!
//! [`SmootherConfig::method`] picks the solver that runs first:
//!
//! - `structured` (the default): a Mehrotra predictor-corrector with
//!   Nesterov-Todd scaling in the jerks, the states following by exact rollout. Every
//!   constraint touches one knot's state, so each Newton system is a
//!   linear-quadratic regulator problem, solved exactly by a Riccati recursion over
//!   the knots (9 x 9 value matrices), with iterative refinement. Its cost is linear
//!   in N; at N = 40 it takes about a fifth of Clarabel's time on the full-constraint
//!   bench and a tenth on the planner's problem, in fewer iterations (see
//!   docs/PERFORMANCE.md).
//!   It does not handle the hard terminal equalities and does not certify
//!   infeasibility; a problem with a terminal equality, or one it does not
//!   converge on within `max_iter` iterations, goes to Clarabel.
//! - `clarabel`: Clarabel alone, on the formulation below.
//!
//! Both solve the same problem to the same tolerances; [`SmootherSolution::method`]
//! says which solver's result a solution is. On 29 random problems with every kind
//! of constraint active the two optima differ by at most 6e-8 in objective
//! (relative) and 0.11 mm in position; the test asserts 1e-6 and 1 mm, and that
//! the structured solver never fell back
//! (`cargo test -p aeps-sim --test integration smoother_feasibility:: -- --nocapture`). With no
//! inequality, both match the minimizer of the normal equations built from
//! [`SmootherProblem::objective`] alone to 1e-6 m
//! (`--test integration smoother_unconstrained_closed_form::`).
//!
//! # Formulation (Clarabel)
//!
//! The jerk is eliminated (`j[k] = (a[k+1] - a[k]) / dt`) and so is the velocity:
//! `dt v[k] = p[k+1] - p[k] - dt^2 (a[k]/3 + a[k+1]/6)` for `k < N` and
//! `dt v[N] = p[N] - p[N-1] + dt^2 (a[N-1]/6 + a[N]/3)`, which are the model's
//! position and velocity updates solved for `v`. The decision vector then holds the
//! 6 N positions (relative to the start, so nothing depends on where the world
//! origin is) and accelerations of knots 1..=N, and the dynamics become the 3 N
//! cubic-spline equalities `p[1] - dt^2 a[1]/6 = p[0] + dt v[0] + dt^2 a[0]/3` and
//! `p[k+1] - 2 p[k] + p[k-1] = dt^2 (a[k-1] + 4 a[k] + a[k+1]) / 6`. Speed cones
//! and the speed bound use the velocity expressions above. The problem is sparse and
//! banded, which Clarabel's sparse LDL factorization exploits.
//!
//! The Clarabel solver's sparsity pattern depends only on N, on which kinds of
//! constraint are present and on the knots of the half-spaces and of the minimum-speed bound (waypoints and
//! all values may change freely). A replan with the same structure as the previous
//! one reuses the solver, its symbolic factorization and all its memory through
//! Clarabel's data-update interface; to get that, give the half-spaces the same
//! knots each replan (for instance one per knot per tracked obstacle). Half-spaces
//! are sorted by knot on building, so their order does not matter. Reuse keeps the
//! equilibration computed for the first problem of a structure, so a solution may
//! differ in its last digits (about 1e-12 relative) from that of a fresh smoother.
//!
//! The knots of a solution are the solver's positions and accelerations with the
//! velocities from the expressions above, so every constraint holds on them to the
//! solver's tolerance; [`SmootherSolution::max_violation`] measures that.
//!
//! Time is passed in (the start knot's `t_s`); the solver's wall-clock time is never
//! reported, so outputs are deterministic.

mod config;
mod conic;
mod problem;
mod structured;

pub use config::{MAX_KNOTS, SmootherConfig, SmootherMethod};
pub use problem::{HalfSpace, SmootherProblem, SmootherProblemBuilder, Waypoint};

use crate::Error;
use aeps_core::Vec3;
use aeps_core::predictor::Knot;

/// Outcome of a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SmootherStatus {
    /// Converged to the requested tolerances (or to reduced accuracy with a
    /// violation within `accept_violation`).
    Solved,
    /// The iteration limit was reached; `knots` holds the last iterate.
    MaxIterations,
    /// The constraints contradict each other; `knots` is empty.
    Infeasible,
    /// The solver failed numerically; `knots` is empty.
    NumericalError,
}

/// Result of [`Smoother::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct SmootherSolution {
    /// Outcome.
    pub status: SmootherStatus,
    /// N + 1 knots at `t0 + k dt`, knot 0 being the start, when `status` is
    /// `Solved` or `MaxIterations` (then the last iterate, which may violate
    /// constraints: see `max_violation`); empty otherwise.
    pub knots: Vec<Knot>,
    /// Interior-point iterations used, those of both solvers when the structured
    /// one fell back to Clarabel.
    pub iterations: u32,
    /// Objective `J` on `knots` (NaN when `knots` is empty).
    pub objective: f64,
    /// [`SmootherProblem::max_violation`] of `knots` (infinite when empty).
    pub max_violation: f64,
    /// The solver whose result this is: `Clarabel` when the structured solver was
    /// not configured, did not take the problem or did not converge on it.
    pub method: SmootherMethod,
}

/// The trajectory smoother: owns the solver settings and the buffers and solver it
/// reuses between solves of problems with the same structure.
pub struct Smoother {
    config: SmootherConfig,
    clarabel: conic::Clarabel,
    structured: structured::Solver,
}

impl std::fmt::Debug for Smoother {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Smoother")
            .field("config", &self.config)
            .field("cached_solver", &self.clarabel.has_cached_solver())
            .finish_non_exhaustive()
    }
}

impl Smoother {
    /// A smoother with the solver settings of `config` (checked). The horizon and
    /// the weights of a solve come from its problem, so one smoother can solve
    /// problems of any N (a change of N rebuilds the solver).
    pub fn new(config: &SmootherConfig) -> Result<Self, Error> {
        config.check()?;
        Ok(Self {
            config: config.clone(),
            clarabel: conic::Clarabel::new(config.solver_settings()),
            structured: structured::Solver::default(),
        })
    }

    /// The configuration this smoother was built with.
    pub fn config(&self) -> &SmootherConfig {
        &self.config
    }

    /// Solve `problem`. Never panics: a hard problem comes back as a
    /// [`SmootherStatus`]. The solver is reused when the problem has the structure
    /// of the previous one (see the module documentation).
    pub fn solve(&mut self, problem: &SmootherProblem) -> SmootherSolution {
        let mut spent = 0;
        if self.config.method == SmootherMethod::Structured && structured::applies(problem) {
            let settings = structured::Settings {
                max_iter: self.config.max_iter,
                tol_gap: self.config.tol_gap,
                tol_feas: self.config.tol_feas,
                max_step_fraction: self.config.max_step_fraction,
            };
            let out = self.structured.solve(problem, &settings);
            if out.converged {
                return SmootherSolution {
                    status: SmootherStatus::Solved,
                    objective: problem.objective(&out.knots),
                    max_violation: problem.max_violation(&out.knots),
                    knots: out.knots,
                    iterations: out.iterations,
                    method: SmootherMethod::Structured,
                };
            }
            spent = out.iterations;
        }
        let mut sol = self.clarabel.solve(problem, self.config.accept_violation);
        sol.iterations += spent;
        sol
    }
}

pub(super) fn failed(status: SmootherStatus, iterations: u32) -> SmootherSolution {
    SmootherSolution {
        status,
        knots: Vec::new(),
        iterations,
        objective: f64::NAN,
        max_violation: f64::INFINITY,
        method: SmootherMethod::Clarabel,
    }
}

/// One interval of the triple integrator from `k0` to the acceleration `a1`.
fn step(k0: &Knot, a1: Vec3, dt: f64, t_s: f64) -> Knot {
    let jerk_dt = a1 - k0.acceleration;
    Knot {
        t_s,
        position: k0.position
            + k0.velocity * dt
            + k0.acceleration * (dt * dt / 2.0)
            + jerk_dt * (dt * dt / 6.0),
        velocity: k0.velocity + k0.acceleration * dt + jerk_dt * (dt / 2.0),
        acceleration: a1,
    }
}

/// A safe manoeuvre for when the solver fails: brake to hover horizontally while
/// climbing at `climb_rate_mps`, never asking more than `a_max_mps2` at knots 1..=n.
///
/// The knots follow the smoother's piecewise-constant-jerk model exactly (so
/// [`SmootherProblem::max_violation`] can judge them): knot 0 is `start`, and each
/// next acceleration is a saturated velocity feedback
/// `a[k+1] = sat(K (v_target - v[k]), a_max)` with `K = 2 (3 - 2 sqrt 2) / dt`, the
/// gain at which the discrete loop is critically damped (a double pole at
/// `sqrt 2 - 1`, no ringing). After a braking phase at full acceleration the velocity
/// therefore settles to `(0, 0, climb_rate_mps)`, the error shrinking by about 0.41
/// per interval. The acceleration varies linearly between knots, so the bound holds
/// between knots too.
///
/// Infallible: a non-finite or non-positive `a_max_mps2` means no acceleration is
/// available (the velocity is held), a non-finite `climb_rate_mps` is taken as 0,
/// and a non-finite or non-positive `dt_s` gives the start knot alone. The result
/// otherwise has `n + 1` knots at times `start.t_s + k * dt_s`.
pub fn fallback_brake_and_climb(
    start: Knot,
    dt_s: f64,
    n: usize,
    a_max_mps2: f64,
    climb_rate_mps: f64,
) -> Vec<Knot> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return vec![start];
    }
    let a_max = if a_max_mps2.is_finite() && a_max_mps2 > 0.0 {
        a_max_mps2
    } else {
        0.0
    };
    let climb = if climb_rate_mps.is_finite() {
        climb_rate_mps
    } else {
        0.0
    };
    let target = Vec3::new(0.0, 0.0, climb);
    let gain = 2.0 * (3.0 - 2.0 * std::f64::consts::SQRT_2) / dt_s;
    let mut knots = Vec::with_capacity(n + 1);
    let mut k0 = start;
    knots.push(k0);
    for k in 1..=n {
        let want = (target - k0.velocity) * gain;
        let norm = want.norm();
        let a1 = if norm > a_max {
            // norm > a_max >= 0, so the division is safe.
            want * (a_max / norm)
        } else {
            want
        };
        k0 = step(&k0, a1, dt_s, start.t_s + k as f64 * dt_s);
        knots.push(k0);
    }
    knots
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start() -> Knot {
        Knot {
            t_s: 1.5,
            position: Vec3::new(0.0, 0.0, 10.0),
            velocity: Vec3::new(4.0, 1.0, 0.0),
            acceleration: Vec3::ZERO,
        }
    }

    #[test]
    fn default_config_is_valid_and_documented_values_hold() {
        let c = SmootherConfig::default();
        c.check().unwrap();
        assert_eq!(c.knots, 40);
        assert_eq!(c.dt_s, 0.1);
    }

    #[test]
    fn config_reads_from_toml_with_defaults_and_refuses_unknown_fields() {
        let c: SmootherConfig = toml::from_str("knots = 20\ndt_s = 0.05\n").unwrap();
        assert_eq!(c.knots, 20);
        assert_eq!(c.dt_s, 0.05);
        assert_eq!(c.max_iter, SmootherConfig::default().max_iter);
        assert!(toml::from_str::<SmootherConfig>("knot = 20\n").is_err());
        assert_eq!(c.method, SmootherMethod::Structured);
        let c: SmootherConfig = toml::from_str("method = \"clarabel\"\n").unwrap();
        assert_eq!(c.method, SmootherMethod::Clarabel);
        let e = toml::from_str::<SmootherConfig>("method = \"qdldl\"\n").unwrap_err();
        assert!(e.to_string().contains("structured"), "{e}");
    }

    #[test]
    fn bad_config_is_an_error_naming_the_field() {
        let c = SmootherConfig {
            dt_s: -0.1,
            ..SmootherConfig::default()
        };
        let e = Smoother::new(&c).unwrap_err();
        assert!(e.to_string().contains("dt_s"), "{e}");
    }

    #[test]
    fn knot_zero_constraint_is_rejected() {
        let e = SmootherProblem::builder(&SmootherConfig::default(), start())
            .half_space(0, Vec3::Z, 0.0)
            .build()
            .unwrap_err();
        assert!(matches!(e, Error::KnotOutOfRange { knot: 0, .. }), "{e}");
    }

    #[test]
    fn per_knot_limits_need_n_plus_one_entries() {
        let e = SmootherProblem::builder(&SmootherConfig::default(), start())
            .accel_limits(vec![5.0; 40])
            .build()
            .unwrap_err();
        assert_eq!(
            e,
            Error::LengthMismatch {
                what: "per-knot acceleration limits",
                expected: 41,
                got: 40
            }
        );
    }

    #[test]
    fn fallback_brakes_climbs_and_respects_the_bound() {
        let s = Knot {
            velocity: Vec3::new(6.0, -3.0, -1.0),
            ..start()
        };
        let a_max = 4.0;
        let knots = fallback_brake_and_climb(s, 0.1, 60, a_max, 1.0);
        assert_eq!(knots.len(), 61);
        assert_eq!(knots[0], s);
        for k in &knots[1..] {
            assert!(k.acceleration.norm() <= a_max * (1.0 + 1e-12));
        }
        let last = knots.last().unwrap();
        assert!(
            (last.velocity - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-3,
            "{last:?}"
        );
        assert!((last.t_s - (1.5 + 6.0)).abs() < 1e-12);
        // Consistent with the smoother's model: zero violation for an unconstrained
        // problem of the same horizon.
        let cfg = SmootherConfig {
            knots: 60,
            ..SmootherConfig::default()
        };
        let pb = SmootherProblem::builder(&cfg, s)
            .accel_limit(a_max)
            .build()
            .unwrap();
        assert!(pb.max_violation(&knots) < 1e-9);
    }

    #[test]
    fn fallback_with_bad_inputs_does_not_panic() {
        assert_eq!(
            fallback_brake_and_climb(start(), f64::NAN, 10, 3.0, 1.0).len(),
            1
        );
        let k = fallback_brake_and_climb(start(), 0.1, 10, f64::NAN, f64::INFINITY);
        assert_eq!(k.len(), 11);
        assert!(k.iter().all(|k| k.acceleration == Vec3::ZERO));
    }
}
