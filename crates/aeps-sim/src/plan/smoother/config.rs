//! The smoother's parameters: horizon, weights and interior-point settings.

use crate::Error;
use clarabel::solver::DefaultSettings;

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

    pub(super) fn solver_settings(&self) -> DefaultSettings<f64> {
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
