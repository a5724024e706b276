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
//! (`cargo test -p aeps-sim --test smoother_feasibility -- --nocapture`). With no
//! inequality, both match the minimizer of the normal equations built from
//! [`SmootherProblem::objective`] alone to 1e-6 m
//! (`--test smoother_unconstrained_closed_form`).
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

mod structured;

use crate::Error;
use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

/// Largest horizon accepted, to keep a typo from allocating gigabytes.
pub const MAX_KNOTS: usize = 10_000;

/// Smoother parameters: horizon, weights and interior-point settings.
///
/// Plain data with public fields; [`SmootherConfig::default`] gives the documented
/// defaults and [`SmootherConfig::check`] validates a value. It deserializes (with
/// serde) from a table in which every field is optional and unknown fields are
/// refused.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SmootherConfig {
    /// Number N of free knots after the fixed start; the horizon is `N * dt_s` long
    /// and a solution has N + 1 knots. Default 40.
    pub knots: usize,
    /// Knot spacing (s). Default 0.1.
    pub dt_s: f64,
    /// Weight `w_j` of the jerk integral `sum |j|^2 dt` (m^2/s^5). Must be > 0.
    /// Default 1.0.
    pub jerk_weight: f64,
    /// Weight of a waypoint added with [`SmootherProblemBuilder::waypoint`]
    /// (objective per m^2 of squared distance). Default 100.0.
    pub waypoint_weight: f64,
    /// Weight of the soft terminal velocity target (objective per (m/s)^2).
    /// Default 10.0.
    pub terminal_velocity_weight: f64,
    /// Interior-point iteration limit, of each solver when the structured one falls
    /// back to Clarabel. Default 50.
    pub max_iter: u32,
    /// Absolute and relative duality-gap tolerance. Default 1e-8.
    pub tol_gap: f64,
    /// Primal and dual feasibility tolerance. Default 1e-8.
    pub tol_feas: f64,
    /// Absolute and relative tolerance of Clarabel's infeasibility certificates.
    /// Default 1e-8.
    pub tol_infeas: f64,
    /// Passes of Clarabel's Ruiz equilibration of the problem data (0 disables it).
    /// Default 1: on this problem one pass takes fewer interior-point iterations than
    /// Clarabel's default of 10 and is as robust on the random feasibility suite,
    /// while none at all fails on some hard problems.
    pub equilibrate_iters: u32,
    /// Largest fraction of the step to the cone boundary an interior-point
    /// iteration takes, in (0, 1), in both solvers. Default 0.99, Clarabel's own:
    /// with Clarabel, 0.995 saved half an iteration on N = 40 replans but stalled at
    /// the iteration limit on some N = 20 replans of the bench.
    pub max_step_fraction: f64,
    /// Iterative refinement of each of Clarabel's KKT solves (the structured solver
    /// always refines). Default false: it doubles the cost of
    /// an iteration and this well-scaled problem reaches violations of about 1e-7
    /// without it.
    pub iterative_refinement: bool,
    /// A reduced-accuracy solution (Clarabel's `AlmostSolved`) is reported as
    /// [`SmootherStatus::Solved`] when its largest constraint violation is at most
    /// this (SI units of the constraint), otherwise as
    /// [`SmootherStatus::NumericalError`]. Default 1e-5.
    pub accept_violation: f64,
    /// Which interior-point solver runs first. Default `structured`: the Riccati
    /// solver of the module documentation, with Clarabel as the fallback for the
    /// problems it does not take or does not converge on. `clarabel` uses Clarabel
    /// alone.
    pub method: SmootherMethod,
}

/// The interior-point solver of a solve ([`SmootherConfig::method`],
/// [`SmootherSolution::method`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SmootherMethod {
    /// The structure-exploiting solver: a Mehrotra predictor-corrector whose Newton
    /// systems are solved by a Riccati recursion over the knots.
    #[default]
    Structured,
    /// Clarabel's general conic solver on the sparse formulation.
    Clarabel,
}

impl Default for SmootherConfig {
    fn default() -> Self {
        Self {
            knots: 40,
            dt_s: 0.1,
            jerk_weight: 1.0,
            waypoint_weight: 100.0,
            terminal_velocity_weight: 10.0,
            max_iter: 50,
            tol_gap: 1e-8,
            tol_feas: 1e-8,
            tol_infeas: 1e-8,
            equilibrate_iters: 1,
            max_step_fraction: 0.99,
            iterative_refinement: false,
            accept_violation: 1e-5,
            method: SmootherMethod::Structured,
        }
    }
}

impl SmootherConfig {
    /// Check every field; the message names the field and the value.
    pub fn check(&self) -> Result<(), Error> {
        fn bad(field: &'static str, requirement: &'static str, value: f64) -> Error {
            Error::config(
                "smoother",
                field,
                format!("must be {}, got {}", requirement, value),
            )
        }
        if self.knots == 0 || self.knots > MAX_KNOTS {
            return Err(bad("knots", "in 1..=10000", self.knots as f64));
        }
        let positive = [
            ("dt_s", self.dt_s),
            ("jerk_weight", self.jerk_weight),
            ("tol_gap", self.tol_gap),
            ("tol_feas", self.tol_feas),
            ("tol_infeas", self.tol_infeas),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, "finite and > 0", value));
            }
        }
        let non_negative = [
            ("waypoint_weight", self.waypoint_weight),
            ("terminal_velocity_weight", self.terminal_velocity_weight),
            ("accept_violation", self.accept_violation),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, "finite and >= 0", value));
            }
        }
        if !(self.max_step_fraction > 0.0 && self.max_step_fraction < 1.0) {
            return Err(bad(
                "max_step_fraction",
                "in (0, 1)",
                self.max_step_fraction,
            ));
        }
        if self.max_iter == 0 {
            return Err(bad("max_iter", ">= 1", 0.0));
        }
        Ok(())
    }

    fn solver_settings(&self) -> DefaultSettings<f64> {
        DefaultSettings {
            max_iter: self.max_iter,
            verbose: false,
            tol_gap_abs: self.tol_gap,
            tol_gap_rel: self.tol_gap,
            tol_feas: self.tol_feas,
            tol_infeas_abs: self.tol_infeas,
            tol_infeas_rel: self.tol_infeas,
            equilibrate_enable: self.equilibrate_iters > 0,
            equilibrate_max_iter: self.equilibrate_iters,
            iterative_refinement_enable: self.iterative_refinement,
            max_step_fraction: self.max_step_fraction,
            // Data updates (solver reuse) need the problem structure untouched.
            presolve_enable: false,
            input_sparse_dropzeros: false,
            direct_solve_method: "qdldl".to_string(),
            max_threads: 1,
            ..DefaultSettings::default()
        }
    }
}

/// A clearance constraint `normal . p[knot] >= offset_m`.
///
/// The normal need not be unit length: the constraint is normalized on building, so
/// its violation is reported in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    /// Knot the constraint applies to (1..=N).
    pub knot: usize,
    /// Outward normal of the allowed side (non-zero).
    pub normal: Vec3,
    /// Offset (m if `normal` is unit length).
    pub offset_m: f64,
}

/// A soft target: the cost `weight * |p[knot] - position|^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    /// Knot the target applies to (1..=N).
    pub knot: usize,
    /// Target position (m, ENU).
    pub position: Vec3,
    /// Weight (objective per m^2), >= 0.
    pub weight: f64,
}

/// A lower bound `direction . v[k] >= speed_mps` on knots `from_knot..=N`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct MinSpeedAlong {
    /// Reference direction (normalized on building).
    direction: Vec3,
    /// Least speed along `direction` (m/s).
    speed_mps: f64,
    /// First knot the bound applies to (1..=N).
    from_knot: usize,
}

#[derive(Clone, Debug, PartialEq)]
enum AccelLimit {
    None,
    Uniform(f64),
    PerKnot(Vec<f64>),
}

/// A validated smoothing problem. Build it with [`SmootherProblem::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct SmootherProblem {
    n: usize,
    dt: f64,
    jerk_weight: f64,
    start: Knot,
    /// One entry per knot (index 0 unused) when an acceleration bound is set.
    accel_limit: Option<Vec<f64>>,
    accel_center: Vec3,
    max_speed: Option<f64>,
    min_speed: Option<MinSpeedAlong>,
    half_spaces: Vec<HalfSpace>,
    z_min: Option<f64>,
    z_max: Option<f64>,
    waypoints: Vec<Waypoint>,
    terminal_velocity_target: Option<(Vec3, f64)>,
    terminal_position: Option<Vec3>,
    terminal_velocity: Option<Vec3>,
    terminal_acceleration: Option<Vec3>,
}

/// Builder of a [`SmootherProblem`]; every value is checked in
/// [`SmootherProblemBuilder::build`].
#[derive(Clone, Debug)]
#[must_use]
pub struct SmootherProblemBuilder {
    config: SmootherConfig,
    start: Knot,
    accel: AccelLimit,
    accel_center: Vec3,
    max_speed: Option<f64>,
    min_speed: Option<MinSpeedAlong>,
    half_spaces: Vec<HalfSpace>,
    z_min: Option<f64>,
    z_max: Option<f64>,
    waypoints: Vec<Waypoint>,
    terminal_velocity_target: Option<Vec3>,
    terminal_position: Option<Vec3>,
    terminal_velocity: Option<Vec3>,
    terminal_acceleration: Option<Vec3>,
}

impl SmootherProblem {
    /// Start a problem with the horizon and weights of `config`, from the fixed
    /// state `start`; knot k of the solution is at time `start.t_s + k * dt_s`.
    pub fn builder(config: &SmootherConfig, start: Knot) -> SmootherProblemBuilder {
        SmootherProblemBuilder {
            config: config.clone(),
            start,
            accel: AccelLimit::None,
            accel_center: Vec3::ZERO,
            max_speed: None,
            min_speed: None,
            half_spaces: Vec::new(),
            z_min: None,
            z_max: None,
            waypoints: Vec::new(),
            terminal_velocity_target: None,
            terminal_position: None,
            terminal_velocity: None,
            terminal_acceleration: None,
        }
    }

    /// Number N of free knots (a solution has N + 1).
    pub fn knots(&self) -> usize {
        self.n
    }

    /// Knot spacing (s).
    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    /// The fixed start state (knot 0).
    pub fn start(&self) -> &Knot {
        &self.start
    }

    /// The objective `J` of the module documentation, evaluated on `knots`
    /// (jerk from consecutive accelerations). NaN if `knots.len() != N + 1`.
    pub fn objective(&self, knots: &[Knot]) -> f64 {
        if knots.len() != self.n + 1 {
            return f64::NAN;
        }
        let mut j = 0.0;
        for w in knots.windows(2) {
            j += (w[1].acceleration - w[0].acceleration).norm_squared() / self.dt;
        }
        j *= self.jerk_weight;
        for wp in &self.waypoints {
            j += wp.weight * (knots[wp.knot].position - wp.position).norm_squared();
        }
        if let Some((v, w)) = self.terminal_velocity_target {
            j += w * (knots[self.n].velocity - v).norm_squared();
        }
        j
    }

    /// Largest violation, in the constraint's own SI unit (m, m/s, m/s^2), of every
    /// constraint on `knots`: the start state, the dynamics (the piecewise-constant
    /// jerk model), terminal equalities, cones, half-spaces and bounds. Zero for a
    /// trajectory that satisfies everything; infinite if `knots.len() != N + 1`.
    pub fn max_violation(&self, knots: &[Knot]) -> f64 {
        if knots.len() != self.n + 1 {
            return f64::INFINITY;
        }
        let dt = self.dt;
        let s = &self.start;
        let k0 = &knots[0];
        let mut worst = (k0.position - s.position)
            .norm()
            .max((k0.velocity - s.velocity).norm())
            .max((k0.acceleration - s.acceleration).norm());
        for w in knots.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let jerk_dt = b.acceleration - a.acceleration;
            let p = a.position
                + a.velocity * dt
                + a.acceleration * (dt * dt / 2.0)
                + jerk_dt * (dt * dt / 6.0);
            let v = a.velocity + a.acceleration * dt + jerk_dt * (dt / 2.0);
            worst = worst
                .max((b.position - p).norm())
                .max((b.velocity - v).norm());
        }
        let last = &knots[self.n];
        if let Some(p) = self.terminal_position {
            worst = worst.max((last.position - p).norm());
        }
        if let Some(v) = self.terminal_velocity {
            worst = worst.max((last.velocity - v).norm());
        }
        if let Some(a) = self.terminal_acceleration {
            worst = worst.max((last.acceleration - a).norm());
        }
        for (k, knot) in knots.iter().enumerate().skip(1) {
            if let Some(lim) = &self.accel_limit {
                worst = worst.max((knot.acceleration - self.accel_center).norm() - lim[k]);
            }
            if let Some(v_max) = self.max_speed {
                worst = worst.max(knot.velocity.norm() - v_max);
            }
            if let Some(ms) = &self.min_speed
                && k >= ms.from_knot
            {
                worst = worst.max(ms.speed_mps - ms.direction.dot(knot.velocity));
            }
            if let Some(z) = self.z_min {
                worst = worst.max(z - knot.position.z);
            }
            if let Some(z) = self.z_max {
                worst = worst.max(knot.position.z - z);
            }
        }
        for h in &self.half_spaces {
            worst = worst.max(h.offset_m - h.normal.dot(knots[h.knot].position));
        }
        if worst.is_nan() {
            f64::INFINITY
        } else {
            worst.max(0.0)
        }
    }
}

impl SmootherProblemBuilder {
    /// Bound the acceleration norm by `a_max_mps2` at every knot 1..=N.
    pub fn accel_limit(mut self, a_max_mps2: f64) -> Self {
        self.accel = AccelLimit::Uniform(a_max_mps2);
        self
    }

    /// Bound the acceleration norm per knot: one entry per knot 0..=N (N + 1
    /// entries; the entry for the fixed start is checked but not enforced).
    pub fn accel_limits(mut self, a_max_mps2: Vec<f64>) -> Self {
        self.accel = AccelLimit::PerKnot(a_max_mps2);
        self
    }

    /// Centre `c` of the acceleration cone `||a - c|| <= a_max`. Default zero; use
    /// `-g z` to bound the thrust acceleration `||a + g z||`.
    pub fn accel_center(mut self, center_mps2: Vec3) -> Self {
        self.accel_center = center_mps2;
        self
    }

    /// Bound the speed `||v[k]|| <= v_max_mps` at every knot 1..=N.
    pub fn max_speed(mut self, v_max_mps: f64) -> Self {
        self.max_speed = Some(v_max_mps);
        self
    }

    /// Require `direction . v[k] >= speed_mps` (direction normalized) at knots
    /// `from_knot..=N`.
    pub fn min_speed_along(mut self, direction: Vec3, speed_mps: f64, from_knot: usize) -> Self {
        self.min_speed = Some(MinSpeedAlong {
            direction,
            speed_mps,
            from_knot,
        });
        self
    }

    /// Add the clearance constraint `normal . p[knot] >= offset_m`.
    pub fn half_space(mut self, knot: usize, normal: Vec3, offset_m: f64) -> Self {
        self.half_spaces.push(HalfSpace {
            knot,
            normal,
            offset_m,
        });
        self
    }

    /// Add several clearance constraints.
    pub fn half_spaces(mut self, half_spaces: impl IntoIterator<Item = HalfSpace>) -> Self {
        self.half_spaces.extend(half_spaces);
        self
    }

    /// Bound the altitude `z_min_m <= p_z[k]` at knots 1..=N.
    pub fn min_altitude(mut self, z_min_m: f64) -> Self {
        self.z_min = Some(z_min_m);
        self
    }

    /// Bound the altitude `p_z[k] <= z_max_m` at knots 1..=N.
    pub fn max_altitude(mut self, z_max_m: f64) -> Self {
        self.z_max = Some(z_max_m);
        self
    }

    /// Add a soft waypoint at `knot` with the config's `waypoint_weight`.
    pub fn waypoint(self, knot: usize, position: Vec3) -> Self {
        let weight = self.config.waypoint_weight;
        self.weighted_waypoint(knot, position, weight)
    }

    /// Add a soft waypoint with its own weight (objective per m^2).
    pub fn weighted_waypoint(mut self, knot: usize, position: Vec3, weight: f64) -> Self {
        self.waypoints.push(Waypoint {
            knot,
            position,
            weight,
        });
        self
    }

    /// Add several soft waypoints, each with its own weight.
    pub fn waypoints(mut self, waypoints: impl IntoIterator<Item = Waypoint>) -> Self {
        self.waypoints.extend(waypoints);
        self
    }

    /// Add the soft terminal velocity target, weighted by the config's
    /// `terminal_velocity_weight`.
    pub fn terminal_velocity_target(mut self, velocity_mps: Vec3) -> Self {
        self.terminal_velocity_target = Some(velocity_mps);
        self
    }

    /// Require `p[N] == position` (hard).
    pub fn terminal_position(mut self, position: Vec3) -> Self {
        self.terminal_position = Some(position);
        self
    }

    /// Require `v[N] == velocity` (hard).
    pub fn terminal_velocity(mut self, velocity_mps: Vec3) -> Self {
        self.terminal_velocity = Some(velocity_mps);
        self
    }

    /// Require `a[N] == acceleration` (hard).
    pub fn terminal_acceleration(mut self, acceleration_mps2: Vec3) -> Self {
        self.terminal_acceleration = Some(acceleration_mps2);
        self
    }

    /// Check dimensions, knot indices and values, and build the problem.
    pub fn build(self) -> Result<SmootherProblem, Error> {
        let cfg = &self.config;
        cfg.check()?;
        let n = cfg.knots;
        let finite = |what: &str, v: Vec3| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::NonFinite {
                    what: what.to_string(),
                })
            }
        };
        let in_range = |what: String, knot: usize| {
            if (1..=n).contains(&knot) {
                Ok(())
            } else {
                Err(Error::KnotOutOfRange {
                    what,
                    knot,
                    last: n,
                })
            }
        };
        let positive = |what: String, v: f64| {
            if !v.is_finite() {
                Err(Error::NonFinite { what })
            } else if v <= 0.0 {
                Err(Error::InvalidValue {
                    what,
                    requirement: "> 0",
                    value: v,
                })
            } else {
                Ok(())
            }
        };
        let s = &self.start;
        if !s.t_s.is_finite() {
            return Err(Error::NonFinite {
                what: "start time".into(),
            });
        }
        finite("start position", s.position)?;
        finite("start velocity", s.velocity)?;
        finite("start acceleration", s.acceleration)?;

        let accel_limit = match self.accel {
            AccelLimit::None => None,
            AccelLimit::Uniform(a) => {
                positive("acceleration limit".into(), a)?;
                Some(vec![a; n + 1])
            }
            AccelLimit::PerKnot(v) => {
                if v.len() != n + 1 {
                    return Err(Error::LengthMismatch {
                        what: "per-knot acceleration limits",
                        expected: n + 1,
                        got: v.len(),
                    });
                }
                for (k, &a) in v.iter().enumerate() {
                    positive(format!("acceleration limit at knot {k}"), a)?;
                }
                Some(v)
            }
        };
        finite("acceleration cone centre", self.accel_center)?;
        if let Some(v) = self.max_speed {
            positive("maximum speed".into(), v)?;
        }
        let min_speed = match self.min_speed {
            None => None,
            Some(ms) => {
                finite("minimum-speed direction", ms.direction)?;
                if !ms.speed_mps.is_finite() {
                    return Err(Error::NonFinite {
                        what: "minimum speed".into(),
                    });
                }
                in_range("minimum-speed bound".into(), ms.from_knot)?;
                let direction = ms.direction.normalized().ok_or(Error::InvalidValue {
                    what: "minimum-speed direction norm".into(),
                    requirement: "> 0",
                    value: ms.direction.norm(),
                })?;
                Some(MinSpeedAlong { direction, ..ms })
            }
        };
        let mut half_spaces = Vec::with_capacity(self.half_spaces.len());
        for (i, h) in self.half_spaces.iter().enumerate() {
            in_range(format!("half-space {i}"), h.knot)?;
            finite(&format!("half-space {i} normal"), h.normal)?;
            if !h.offset_m.is_finite() {
                return Err(Error::NonFinite {
                    what: format!("half-space {i} offset"),
                });
            }
            let norm = h.normal.norm();
            if norm <= 0.0 || !norm.is_finite() {
                return Err(Error::InvalidValue {
                    what: format!("half-space {i} normal norm"),
                    requirement: "> 0",
                    value: norm,
                });
            }
            half_spaces.push(HalfSpace {
                knot: h.knot,
                normal: h.normal / norm,
                offset_m: h.offset_m / norm,
            });
        }
        half_spaces.sort_by_key(|h| h.knot);
        for (what, z) in [
            ("minimum altitude", self.z_min),
            ("maximum altitude", self.z_max),
        ] {
            if let Some(z) = z
                && !z.is_finite()
            {
                return Err(Error::NonFinite { what: what.into() });
            }
        }
        if let (Some(lo), Some(hi)) = (self.z_min, self.z_max)
            && lo > hi
        {
            return Err(Error::InvalidValue {
                what: format!("maximum altitude (minimum is {lo} m)"),
                requirement: ">= the minimum altitude",
                value: hi,
            });
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            in_range(format!("waypoint {i}"), w.knot)?;
            finite(&format!("waypoint {i} position"), w.position)?;
            if !w.weight.is_finite() {
                return Err(Error::NonFinite {
                    what: format!("waypoint {i} weight"),
                });
            }
            if w.weight < 0.0 {
                return Err(Error::InvalidValue {
                    what: format!("waypoint {i} weight"),
                    requirement: ">= 0",
                    value: w.weight,
                });
            }
        }
        if let Some(v) = self.terminal_velocity_target {
            finite("terminal velocity target", v)?;
        }
        if let Some(p) = self.terminal_position {
            finite("terminal position", p)?;
        }
        if let Some(v) = self.terminal_velocity {
            finite("terminal velocity", v)?;
        }
        if let Some(a) = self.terminal_acceleration {
            finite("terminal acceleration", a)?;
        }
        Ok(SmootherProblem {
            n,
            dt: cfg.dt_s,
            jerk_weight: cfg.jerk_weight,
            start: self.start,
            accel_limit,
            accel_center: self.accel_center,
            max_speed: self.max_speed,
            min_speed,
            half_spaces,
            z_min: self.z_min,
            z_max: self.z_max,
            waypoints: self.waypoints,
            terminal_velocity_target: self
                .terminal_velocity_target
                .map(|v| (v, cfg.terminal_velocity_weight)),
            terminal_position: self.terminal_position,
            terminal_velocity: self.terminal_velocity,
            terminal_acceleration: self.terminal_acceleration,
        })
    }
}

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

/// Decision-vector index of field `f` (`FP` position, `FA` acceleration), component
/// `c`, knot `k >= 1`.
#[inline]
fn col(k: usize, f: usize, c: usize) -> usize {
    6 * (k - 1) + f + c
}
const FP: usize = 0;
const FA: usize = 3;
/// Variables per knot.
const NX: usize = 6;

/// A term `coef * field_c[knot]` of a linear expression; knot 0 is a constant.
#[derive(Clone, Copy, Debug)]
struct Term {
    knot: usize,
    field: usize,
    c: usize,
    coef: f64,
}

const fn term(knot: usize, field: usize, c: usize, coef: f64) -> Term {
    Term {
        knot,
        field,
        c,
        coef,
    }
}

/// `dt * v[k]` (component `c`, `k >= 1`) in the position/acceleration variables:
/// `p[k+1] - p[k] - dt^2 (a[k]/3 + a[k+1]/6)` for `k < N` and
/// `p[N] - p[N-1] + dt^2 (a[N-1]/6 + a[N]/3)` at the last knot.
fn velocity_terms(k: usize, n: usize, c: usize, dt: f64) -> [Term; 4] {
    let h = dt * dt;
    if k < n {
        [
            term(k + 1, FP, c, 1.0),
            term(k, FP, c, -1.0),
            term(k, FA, c, -h / 3.0),
            term(k + 1, FA, c, -h / 6.0),
        ]
    } else {
        [
            term(k, FP, c, 1.0),
            term(k - 1, FP, c, -1.0),
            term(k - 1, FA, c, h / 6.0),
            term(k, FA, c, h / 3.0),
        ]
    }
}

/// Counts of constraint rows by cone, in the order given to Clarabel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct ConeLayout {
    zero: usize,
    nonneg: usize,
    soc4: usize,
}

/// Reusable buffers for the problem data.
#[derive(Debug, Default)]
struct Workspace {
    /// Start position and acceleration (the knot-0 constants).
    start: [[f64; 3]; 2],
    // A row by row (CSR), then transposed to CSC.
    row_ptr: Vec<usize>,
    row_col: Vec<usize>,
    row_val: Vec<f64>,
    row_const: f64,
    b: Vec<f64>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_nzval: Vec<f64>,
    next: Vec<usize>,
    // P as (col, row, value) triplets of the upper triangle, then CSC.
    p_trip: Vec<(usize, usize, f64)>,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    p_nzval: Vec<f64>,
    q: Vec<f64>,
    layout: ConeLayout,
    cones: Vec<SupportedConeT<f64>>,
}

impl Workspace {
    /// Value of a knot-0 term.
    fn constant(&self, t: &Term) -> f64 {
        let field = if t.field == FP { 0 } else { 1 };
        t.coef * self.start[field][t.c]
    }

    /// Add terms of the expression `e(x)` whose slack is `s = e(x)`: Clarabel's
    /// `A x + s = b` takes `-coef` in A and the constant part in b.
    fn add(&mut self, terms: &[Term]) {
        for t in terms {
            if t.knot == 0 {
                self.row_const += self.constant(t);
            } else {
                self.row_col.push(col(t.knot, t.field, t.c));
                self.row_val.push(-t.coef);
            }
        }
    }

    /// Close the current row, adding `constant` to its expression.
    fn end_row(&mut self, constant: f64) {
        self.b.push(self.row_const + constant);
        self.row_const = 0.0;
        self.row_ptr.push(self.row_col.len());
    }

    /// Add `w * (sum terms + constant)^2` to the objective `1/2 x'Px + q'x`.
    fn add_square(&mut self, terms: &[Term], constant: f64, w: f64) {
        let mut e0 = constant;
        for t in terms.iter().filter(|t| t.knot == 0) {
            e0 += self.constant(t);
        }
        for (i, ti) in terms.iter().enumerate().filter(|(_, t)| t.knot > 0) {
            let ci = col(ti.knot, ti.field, ti.c);
            self.q[ci] += 2.0 * w * ti.coef * e0;
            for tj in terms[i..].iter().filter(|t| t.knot > 0) {
                let cj = col(tj.knot, tj.field, tj.c);
                let v = 2.0 * w * ti.coef * tj.coef;
                self.p_trip.push((ci.max(cj), ci.min(cj), v));
            }
        }
    }

    /// Fill P, q, A, b and the cones for `pb`.
    fn assemble(&mut self, pb: &SmootherProblem) {
        let n = pb.n;
        let dt = pb.dt;
        let h = dt * dt;
        let nv = NX * n;
        // Positions are solved relative to the start, so the data (and Clarabel's
        // stopping tests) do not depend on where the world origin is.
        let p0 = pb.start.position;
        self.start = [[0.0; 3], pb.start.acceleration.to_array()];
        let v0 = pb.start.velocity.to_array();
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.row_col.clear();
        self.row_val.clear();
        self.row_const = 0.0;
        self.b.clear();

        // Zero cone. The dynamics with the velocity eliminated: the first interval
        // `p[1] - dt^2 a[1]/6 = p[0] + dt v[0] + dt^2 a[0]/3`, then the cubic-spline
        // relations `p[k+1] - 2 p[k] + p[k-1] = dt^2 (a[k-1] + 4 a[k] + a[k+1]) / 6`.
        for (c, v0c) in v0.into_iter().enumerate() {
            self.add(&[
                term(1, FP, c, 1.0),
                term(1, FA, c, -h / 6.0),
                term(0, FP, c, -1.0),
                term(0, FA, c, -h / 3.0),
            ]);
            self.end_row(-dt * v0c);
        }
        for k in 1..n {
            for c in 0..3 {
                self.add(&[
                    term(k + 1, FP, c, 1.0),
                    term(k, FP, c, -2.0),
                    term(k - 1, FP, c, 1.0),
                    term(k - 1, FA, c, -h / 6.0),
                    term(k, FA, c, -4.0 * h / 6.0),
                    term(k + 1, FA, c, -h / 6.0),
                ]);
                self.end_row(0.0);
            }
        }
        if let Some(p) = pb.terminal_position {
            for (c, pc) in (p - p0).to_array().into_iter().enumerate() {
                self.add(&[term(n, FP, c, 1.0)]);
                self.end_row(-pc);
            }
        }
        if let Some(v) = pb.terminal_velocity {
            for (c, vc) in v.to_array().into_iter().enumerate() {
                self.add(&velocity_terms(n, n, c, dt));
                self.end_row(-dt * vc);
            }
        }
        if let Some(a) = pb.terminal_acceleration {
            for (c, ac) in a.to_array().into_iter().enumerate() {
                self.add(&[term(n, FA, c, 1.0)]);
                self.end_row(-ac);
            }
        }
        let zero = self.b.len();

        // Nonnegative cone.
        for hs in &pb.half_spaces {
            let nn = hs.normal.to_array();
            self.add(&[
                term(hs.knot, FP, 0, nn[0]),
                term(hs.knot, FP, 1, nn[1]),
                term(hs.knot, FP, 2, nn[2]),
            ]);
            self.end_row(hs.normal.dot(p0) - hs.offset_m);
        }
        if let Some(ms) = &pb.min_speed {
            let d = ms.direction.to_array();
            for k in ms.from_knot..=n {
                for (c, dc) in d.into_iter().enumerate() {
                    let mut t = velocity_terms(k, n, c, dt);
                    t.iter_mut().for_each(|t| t.coef *= dc);
                    self.add(&t);
                }
                self.end_row(-dt * ms.speed_mps);
            }
        }
        if let Some(z) = pb.z_min {
            for k in 1..=n {
                self.add(&[term(k, FP, 2, 1.0)]);
                self.end_row(p0.z - z);
            }
        }
        if let Some(z) = pb.z_max {
            for k in 1..=n {
                self.add(&[term(k, FP, 2, -1.0)]);
                self.end_row(z - p0.z);
            }
        }
        let nonneg = self.b.len() - zero;

        // Second-order cones: s = (a_max, a - c) and dt (v_max, v).
        let mut soc4 = 0;
        if let Some(lim) = &pb.accel_limit {
            let center = pb.accel_center.to_array();
            for (k, &a_max) in lim.iter().enumerate().skip(1) {
                self.end_row(a_max);
                for (c, cc) in center.into_iter().enumerate() {
                    self.add(&[term(k, FA, c, 1.0)]);
                    self.end_row(-cc);
                }
                soc4 += 1;
            }
        }
        if let Some(v_max) = pb.max_speed {
            for k in 1..=n {
                self.end_row(dt * v_max);
                for c in 0..3 {
                    self.add(&velocity_terms(k, n, c, dt));
                    self.end_row(0.0);
                }
                soc4 += 1;
            }
        }
        self.layout = ConeLayout { zero, nonneg, soc4 };
        self.cones.clear();
        self.cones.push(ZeroConeT(zero));
        if nonneg > 0 {
            self.cones.push(NonnegativeConeT(nonneg));
        }
        self.cones.extend((0..soc4).map(|_| SecondOrderConeT(4)));

        // Transpose A (CSR -> CSC) by counting sort; rows stay sorted per column.
        let m = self.b.len();
        self.a_colptr.clear();
        self.a_colptr.resize(nv + 1, 0);
        for &c in &self.row_col {
            self.a_colptr[c + 1] += 1;
        }
        for j in 0..nv {
            self.a_colptr[j + 1] += self.a_colptr[j];
        }
        let nnz = self.row_col.len();
        self.a_rowval.clear();
        self.a_rowval.resize(nnz, 0);
        self.a_nzval.clear();
        self.a_nzval.resize(nnz, 0.0);
        self.next.clear();
        self.next.extend_from_slice(&self.a_colptr[..nv]);
        for r in 0..m {
            for i in self.row_ptr[r]..self.row_ptr[r + 1] {
                let c = self.row_col[i];
                let dst = self.next[c];
                self.a_rowval[dst] = r;
                self.a_nzval[dst] = self.row_val[i];
                self.next[c] += 1;
            }
        }

        // P = 2 x Hessian of J (upper triangle) and q. Every diagonal entry and the
        // terminal-velocity block are kept, zero or not, so the pattern of P depends
        // on N alone.
        self.q.clear();
        self.q.resize(nv, 0.0);
        self.p_trip.clear();
        self.p_trip.extend((0..nv).map(|j| (j, j, 0.0)));
        let wj = pb.jerk_weight / dt;
        for k in 0..n {
            for c in 0..3 {
                self.add_square(&[term(k + 1, FA, c, 1.0), term(k, FA, c, -1.0)], 0.0, wj);
            }
        }
        for w in &pb.waypoints {
            for (c, tc) in (w.position - p0).to_array().into_iter().enumerate() {
                self.add_square(&[term(w.knot, FP, c, 1.0)], -tc, w.weight);
            }
        }
        let (v_target, w_v) = pb.terminal_velocity_target.unwrap_or((Vec3::ZERO, 0.0));
        for (c, vc) in v_target.to_array().into_iter().enumerate() {
            self.add_square(&velocity_terms(n, n, c, dt), -dt * vc, w_v / h);
        }
        self.p_trip.sort_unstable_by_key(|&(c, r, _)| (c, r));
        self.p_colptr.clear();
        self.p_colptr.resize(nv + 1, 0);
        self.p_rowval.clear();
        self.p_nzval.clear();
        let mut last = None;
        for &(c, r, v) in &self.p_trip {
            if last == Some((c, r)) {
                if let Some(x) = self.p_nzval.last_mut() {
                    *x += v;
                }
            } else {
                self.p_rowval.push(r);
                self.p_nzval.push(v);
                self.p_colptr[c + 1] += 1;
                last = Some((c, r));
            }
        }
        for j in 0..nv {
            self.p_colptr[j + 1] += self.p_colptr[j];
        }
    }
    fn p_matrix(&self) -> CscMatrix<f64> {
        let nv = self.q.len();
        CscMatrix::new(
            nv,
            nv,
            self.p_colptr.clone(),
            self.p_rowval.clone(),
            self.p_nzval.clone(),
        )
    }

    fn a_matrix(&self) -> CscMatrix<f64> {
        CscMatrix::new(
            self.b.len(),
            self.q.len(),
            self.a_colptr.clone(),
            self.a_rowval.clone(),
            self.a_nzval.clone(),
        )
    }
}

/// A Clarabel solver kept between solves with the pattern it was built for.
struct Cached {
    solver: DefaultSolver<f64>,
    layout: ConeLayout,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
}

impl Cached {
    fn matches(&self, ws: &Workspace) -> bool {
        self.layout == ws.layout
            && self.p_colptr == ws.p_colptr
            && self.p_rowval == ws.p_rowval
            && self.a_colptr == ws.a_colptr
            && self.a_rowval == ws.a_rowval
    }
}

/// The trajectory smoother: owns the solver settings and the buffers and solver it
/// reuses between solves of problems with the same structure.
pub struct Smoother {
    config: SmootherConfig,
    settings: DefaultSettings<f64>,
    ws: Workspace,
    cached: Option<Cached>,
    structured: structured::Solver,
}

impl std::fmt::Debug for Smoother {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Smoother")
            .field("config", &self.config)
            .field("cached_solver", &self.cached.is_some())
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
            settings: config.solver_settings(),
            ws: Workspace::default(),
            cached: None,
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
        let mut sol = self.solve_clarabel(problem);
        sol.iterations += spent;
        sol
    }

    /// [`Smoother::solve`] on Clarabel alone.
    fn solve_clarabel(&mut self, problem: &SmootherProblem) -> SmootherSolution {
        self.ws.assemble(problem);
        let ws = &self.ws;
        let reused = match &mut self.cached {
            Some(c) if c.matches(ws) => c
                .solver
                .update_data(&ws.p_nzval, &ws.q, &ws.a_nzval, &ws.b)
                .is_ok(),
            _ => false,
        };
        if !reused {
            self.cached = None;
            let p = ws.p_matrix();
            let a = ws.a_matrix();
            match DefaultSolver::new(&p, &ws.q, &a, &ws.b, &ws.cones, self.settings.clone()) {
                Ok(solver) => {
                    self.cached = Some(Cached {
                        solver,
                        layout: ws.layout,
                        p_colptr: p.colptr,
                        p_rowval: p.rowval,
                        a_colptr: a.colptr,
                        a_rowval: a.rowval,
                    });
                }
                Err(_) => return failed(SmootherStatus::NumericalError, 0),
            }
        }
        let Some(cached) = self.cached.as_mut() else {
            return failed(SmootherStatus::NumericalError, 0);
        };
        let solver = &mut cached.solver;
        solver.solve();
        let sol = &solver.solution;
        let iterations = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => SmootherStatus::Solved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => SmootherStatus::MaxIterations,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                SmootherStatus::Infeasible
            }
            _ => SmootherStatus::NumericalError,
        };
        if !matches!(
            status,
            SmootherStatus::Solved | SmootherStatus::MaxIterations
        ) {
            return failed(status, iterations);
        }
        if sol.x.iter().any(|x| !x.is_finite()) {
            return failed(SmootherStatus::NumericalError, iterations);
        }
        let knots = extract(problem, &sol.x);
        let max_violation = problem.max_violation(&knots);
        if sol.status == SolverStatus::AlmostSolved && max_violation > self.config.accept_violation
        {
            return failed(SmootherStatus::NumericalError, iterations);
        }
        SmootherSolution {
            status,
            objective: problem.objective(&knots),
            knots,
            iterations,
            max_violation,
            method: SmootherMethod::Clarabel,
        }
    }
}

fn failed(status: SmootherStatus, iterations: u32) -> SmootherSolution {
    SmootherSolution {
        status,
        knots: Vec::new(),
        iterations,
        objective: f64::NAN,
        max_violation: f64::INFINITY,
        method: SmootherMethod::Clarabel,
    }
}

/// Knots from the solver's positions and accelerations; the velocities come from
/// the same expressions the constraints use ([`velocity_terms`]), so every
/// constraint holds on the knots to the solver's tolerance.
fn extract(pb: &SmootherProblem, x: &[f64]) -> Vec<Knot> {
    let (n, dt) = (pb.n, pb.dt);
    let p0 = pb.start.position;
    let a0 = pb.start.acceleration.to_array();
    // Field value (position relative to the start) at any knot, knot 0 included.
    let value = |k: usize, f: usize, c: usize| {
        if k > 0 {
            x[col(k, f, c)]
        } else if f == FP {
            0.0
        } else {
            a0[c]
        }
    };
    let mut knots = Vec::with_capacity(n + 1);
    knots.push(pb.start);
    for k in 1..=n {
        let mut p = [0.0; 3];
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for c in 0..3 {
            p[c] = value(k, FP, c);
            a[c] = value(k, FA, c);
            v[c] = velocity_terms(k, n, c, dt)
                .iter()
                .map(|t| t.coef * value(t.knot, t.field, t.c))
                .sum::<f64>()
                / dt;
        }
        knots.push(Knot {
            t_s: pb.start.t_s + k as f64 * dt,
            position: p0 + Vec3::from_array(p),
            velocity: Vec3::from_array(v),
            acceleration: Vec3::from_array(a),
        });
    }
    knots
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
    use clarabel::algebra::TriangularMatrixChecks;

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
    fn matrices_are_well_formed() {
        let cfg = SmootherConfig {
            knots: 5,
            ..SmootherConfig::default()
        };
        let pb = SmootherProblem::builder(&cfg, start())
            .accel_limit(5.0)
            .max_speed(8.0)
            .half_space(3, Vec3::X, 1.0)
            .min_altitude(2.0)
            .waypoint(5, Vec3::new(2.0, 0.0, 10.0))
            .terminal_velocity(Vec3::ZERO)
            .build()
            .unwrap();
        let mut ws = Workspace::default();
        ws.assemble(&pb);
        ws.p_matrix().check_format().unwrap();
        ws.a_matrix().check_format().unwrap();
        assert!(ws.p_matrix().is_triu());
        let l = ws.layout;
        assert_eq!(l.zero + l.nonneg + 4 * l.soc4, ws.b.len());
        assert_eq!(l.zero, 3 * 5 + 3);
        assert_eq!(l.nonneg, 1 + 5);
        assert_eq!(l.soc4, 10);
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
