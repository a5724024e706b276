//! The planner: patrol along the route, threat assessment from lidar tracks, and
//! the choice of an avoidance mode, power-aware in the AEPS case.
//!
//! Every replan (at `replan_hz`, and at once on a new threat) builds a trajectory of
//! `horizon_knots` knots `knot_dt_s` apart. Without threats it follows the route at
//! cruise speed. A threat is a track whose predicted motion (constant velocity; for a
//! falling track, ballistic) comes within its clearance of the nominal trajectory
//! inside the horizon. An avoidance is a lateral offset away from the threat, reached
//! before the conflict with a smooth (quintic) profile whose peak acceleration is the
//! mode's limit, held while the threat passes, then released.
//!
//! - Normal case: the fixed mode (clearance 1 m, 5 m/s, acceleration that P_max
//!   supports less a 10 % margin), power-unaware.
//! - AEPS case: candidate modes from the paper's ranges, most aggressive first
//!   (largest clearance, then speed), each with the acceleration the whole bus
//!   (P_max plus the capacitor's power) supports; the predictor gives each
//!   candidate's power profile and the strategy the capacitor energy it will hold
//!   when the manoeuvre starts; the first candidate the predicted supply covers wins.
//!   If none does, the normal mode is flown.

use aeps_core::Vec3;
use aeps_core::bus::{BusState, PowerBudget};
use aeps_core::ems::{EnergyStrategy, ProfileView};
use aeps_core::power_motion::PowerMotion;
use aeps_core::predictor::{Knot, PowerEstimate, PowerPredictor};
use aeps_core::propulsion::{AnyPowerModel, FlightState};
use serde::{Deserialize, Serialize};

pub mod smoother;
pub mod trajectory;

use crate::plan::smoother::{
    Smoother, SmootherConfig, SmootherMethod, SmootherProblem, SmootherStatus,
    fallback_brake_and_climb,
};
use crate::plan::trajectory::sample_trajectory;
pub use crate::sense::perception::ObstacleTrack;
use crate::world::route::PatrolRoute;
use crate::{ConfigError, Error};

/// The normal case's fixed avoidance setting (DESIGN.md section 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NormalModeConfig {
    /// Clearance kept from obstacles (m). Default 1.0.
    pub clearance_m: f64,
    /// Speed (m/s). Default 5.
    pub speed_mps: f64,
    /// Fraction of the P_max-supported acceleration held back. Default 0.1.
    pub accel_margin: f64,
}

impl Default for NormalModeConfig {
    fn default() -> Self {
        NormalModeConfig {
            clearance_m: 1.0,
            speed_mps: 5.0,
            accel_margin: 0.1,
        }
    }
}

/// The AEPS action-mode ranges (the paper's).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AepsModesConfig {
    /// Smallest clearance (m). Default 1.
    pub clearance_min_m: f64,
    /// Largest clearance (m). Default 3.
    pub clearance_max_m: f64,
    /// Clearance candidates between min and max. Default 3.
    pub clearance_steps: u32,
    /// Slowest speed (m/s). Default 3.
    pub speed_min_mps: f64,
    /// Fastest speed (m/s). Default 8.
    pub speed_max_mps: f64,
    /// Speed candidates between min and max. Default 3.
    pub speed_steps: u32,
    /// Largest mean curvature of an avoidance (1/m). Default 1.
    pub mean_curvature_max_per_m: f64,
    /// Shortest avoidance leg (m). Default 30.
    pub leg_min_m: f64,
    /// Longest avoidance leg (m). Default 45.
    pub leg_max_m: f64,
    /// Fraction of the whole-bus-supported acceleration held back. Default 0.1.
    pub accel_margin: f64,
}

impl Default for AepsModesConfig {
    fn default() -> Self {
        AepsModesConfig {
            clearance_min_m: 1.0,
            clearance_max_m: 3.0,
            clearance_steps: 3,
            speed_min_mps: 3.0,
            speed_max_mps: 8.0,
            speed_steps: 3,
            mean_curvature_max_per_m: 1.0,
            leg_min_m: 30.0,
            leg_max_m: 45.0,
            accel_margin: 0.1,
        }
    }
}

/// Planner parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Steady replanning rate (Hz). Default 2.
    pub replan_hz: f64,
    /// Knots per plan. Default 40.
    pub horizon_knots: u32,
    /// Time between knots (s). Default 0.25 (a 10 s horizon).
    pub knot_dt_s: f64,
    /// Patrol (cruise) speed of both cases outside avoidances (m/s). Default 5.
    pub cruise_speed_mps: f64,
    /// The normal case's fixed mode.
    pub normal: NormalModeConfig,
    /// The AEPS case's mode ranges.
    pub aeps: AepsModesConfig,
    /// Tracks slower than this are static obstacles (m/s). Default 0.5.
    pub static_speed_mps: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            replan_hz: 2.0,
            horizon_knots: 40,
            knot_dt_s: 0.25,
            cruise_speed_mps: 5.0,
            normal: NormalModeConfig::default(),
            aeps: AepsModesConfig::default(),
            static_speed_mps: 0.5,
        }
    }
}

impl PlannerConfig {
    /// Check the ranges.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let a = &self.aeps;
        let checks = [
            ("planner.replan_hz", self.replan_hz, 0.1, 50.0),
            ("planner.knot_dt_s", self.knot_dt_s, 0.02, 2.0),
            ("planner.cruise_speed_mps", self.cruise_speed_mps, 0.5, 30.0),
            (
                "planner.normal.clearance_m",
                self.normal.clearance_m,
                0.0,
                20.0,
            ),
            ("planner.normal.speed_mps", self.normal.speed_mps, 0.5, 30.0),
            (
                "planner.normal.accel_margin",
                self.normal.accel_margin,
                0.0,
                0.9,
            ),
            ("planner.aeps.clearance_min_m", a.clearance_min_m, 0.0, 20.0),
            (
                "planner.aeps.clearance_max_m",
                a.clearance_max_m,
                a.clearance_min_m,
                20.0,
            ),
            ("planner.aeps.speed_min_mps", a.speed_min_mps, 0.5, 30.0),
            (
                "planner.aeps.speed_max_mps",
                a.speed_max_mps,
                a.speed_min_mps,
                30.0,
            ),
            (
                "planner.aeps.mean_curvature_max_per_m",
                a.mean_curvature_max_per_m,
                0.0,
                10.0,
            ),
            ("planner.aeps.leg_min_m", a.leg_min_m, 1.0, 500.0),
            ("planner.aeps.leg_max_m", a.leg_max_m, a.leg_min_m, 500.0),
            ("planner.aeps.accel_margin", a.accel_margin, 0.0, 0.9),
            ("planner.static_speed_mps", self.static_speed_mps, 0.0, 10.0),
        ];
        for (f, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(ConfigError::new(
                    f,
                    format!("must be within {lo}..{hi}, got {v}"),
                ));
            }
        }
        if !(2..=400).contains(&self.horizon_knots) {
            return Err(ConfigError::new(
                "planner.horizon_knots",
                format!("must be within 2..400, got {}", self.horizon_knots),
            ));
        }
        for (f, n) in [
            ("planner.aeps.clearance_steps", a.clearance_steps),
            ("planner.aeps.speed_steps", a.speed_steps),
        ] {
            if !(1..=20).contains(&n) {
                return Err(ConfigError::new(
                    f,
                    format!("must be within 1..20, got {n}"),
                ));
            }
        }
        Ok(())
    }
}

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

/// The closest approach of a track's predicted centre to a plan on each knot
/// interval, both moving linearly between knots: `(time from t0, distance, obstacle
/// centre then)` per interval (or the single knot of a one-knot plan). Checking only
/// the knots would miss a fast crossing between them (two UAVs closing at 13 m/s
/// cover 3 m per 0.25 s knot interval).
fn closest_approaches<'a>(
    track: &'a ObstacleTrack,
    knots: &'a [Knot],
    t0: f64,
) -> impl Iterator<Item = (f64, f64, Vec3)> + 'a {
    let single = (knots.len() == 1).then(|| {
        let k = knots[0];
        let o = track.predict(k.t_s - t0);
        (k.t_s - t0, k.position.distance(o), o)
    });
    knots
        .windows(2)
        .map(move |w| {
            let (a, b) = (w[0], w[1]);
            let (oa, ob) = (track.predict(a.t_s - t0), track.predict(b.t_s - t0));
            let r0 = a.position - oa;
            let d = (b.position - ob) - r0;
            let dd = d.dot(d);
            let s = if dd > 1e-12 {
                (-r0.dot(d) / dd).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = a.t_s + s * (b.t_s - a.t_s) - t0;
            ((r0 + d * s).norm(), t, oa + (ob - oa) * s)
        })
        .map(|(dist, t, o)| (t, dist, o))
        .chain(single)
}

/// A smoother over the planner's horizon (its knots after the fixed start, at its
/// knot spacing) with the interior-point settings of `settings`.
fn smoother_for(cfg: &PlannerConfig, settings: &SmootherConfig) -> Result<Smoother, Error> {
    Smoother::new(&SmootherConfig {
        knots: (cfg.horizon_knots as usize).saturating_sub(1).max(1),
        dt_s: cfg.knot_dt_s,
        ..settings.clone()
    })
}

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

/// An avoidance mode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AvoidanceMode {
    /// Clearance (m).
    pub clearance_m: f64,
    /// Speed (m/s).
    pub speed_mps: f64,
    /// Acceleration limit (m/s^2).
    pub accel_limit_mps2: f64,
}

/// Why a plan looks the way it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanKind {
    /// Following the route.
    Patrol,
    /// Avoiding a threat with the chosen mode.
    Avoid,
    /// The AEPS case found no covered aggressive mode and fell back to the normal one.
    AvoidFallback,
    /// Neither the QP smoother nor the geometric avoidance gave a plan predicted to
    /// keep clear of the threat: brake at the mode's acceleration limit and climb
    /// (or hold altitude when the threat is above), the safe manoeuvre of last resort.
    SafeStop,
}

impl PlanKind {
    /// Name in logs and telemetry.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Patrol => "patrol",
            Self::Avoid => "avoid",
            Self::AvoidFallback => "avoid-fallback",
            Self::SafeStop => "safe-stop",
        }
    }
}

/// A plan and how it was chosen.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The knots handed to the controller.
    pub knots: Vec<Knot>,
    /// What kind of plan.
    pub kind: PlanKind,
    /// The mode flown.
    pub mode: AvoidanceMode,
    /// Track the avoidance is for.
    pub threat: Option<u64>,
    /// Time to the conflict (s).
    pub time_to_conflict_s: f64,
    /// Predicted power per knot (empty when not predicted).
    pub predicted: Vec<PowerEstimate>,
    /// Candidates evaluated.
    pub candidates: u32,
    /// Outcome of the QP smoother on this plan (None: not smoothed, a patrol plan).
    pub smoother: Option<SmootherStatus>,
    /// The smoother's structured solver did not converge (or did not take the
    /// problem) and Clarabel solved it instead (see [`crate::smoother`]).
    pub smoother_fell_back: bool,
}

/// Which case a planner plans for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Case {
    /// Power-unaware, fixed mode, rule-based EMS.
    Normal,
    /// Predictor + predictive EMS + power-aware mode choice.
    Aeps,
}

impl Case {
    /// Lowercase name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Case::Normal => "normal",
            Case::Aeps => "aeps",
        }
    }
}

/// Everything a replan needs from the mission.
pub struct PlanInput<'a> {
    /// Now (s).
    pub t_s: f64,
    /// UAV position, velocity (m, m/s).
    pub position: Vec3,
    /// UAV velocity.
    pub velocity: Vec3,
    /// The acceleration the UAV is flying now (m/s^2, gravity excluded; the mission
    /// passes the current plan's reference acceleration, the controller's
    /// feedforward): every plan starts from it, so the reference stays continuous in
    /// acceleration across replans (a thrust axis that lags cannot step).
    pub acceleration: Vec3,
    /// Arc length already flown along the route (m).
    pub route_arc_m: f64,
    /// Tracks.
    pub tracks: &'a [ObstacleTrack],
    /// The bus now.
    pub bus: BusState,
    /// UAV hull radius (m).
    pub hull_radius_m: f64,
}

/// The planner.
pub struct Planner {
    cfg: PlannerConfig,
    case: Case,
    route: PatrolRoute,
    model: AnyPowerModel,
    budget: PowerBudget,
    a_normal: f64,
    a_bus: f64,
    altitude_m: f64,
    est: Vec<PowerEstimate>,
    times: Vec<f64>,
    offset: f64,
    side: Vec3,
    smoother: Smoother,
}

/// A reference state along the plan: arc length, lateral offset and their rates.
#[derive(Clone, Copy, Debug)]
struct Lateral {
    amp: f64,
    t_start: f64,
    t_reach: f64,
    t_release: f64,
    t_back: f64,
    from: f64,
}

fn quintic(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

impl Lateral {
    fn at(&self, t: f64) -> f64 {
        if t <= self.t_start {
            self.from
        } else if t <= self.t_reach {
            self.from
                + (self.amp - self.from)
                    * quintic((t - self.t_start) / (self.t_reach - self.t_start).max(1e-6))
        } else if t <= self.t_release {
            self.amp
        } else {
            self.amp
                * (1.0 - quintic((t - self.t_release) / (self.t_back - self.t_release).max(1e-6)))
        }
    }
}

impl Planner {
    /// A planner for one case along a route, on a bus of `budget`.
    ///
    /// # Errors
    ///
    /// [`Error::Config`] if the smoother cannot be built for the planner's horizon.
    pub fn new(
        cfg: PlannerConfig,
        case: Case,
        route: PatrolRoute,
        model: AnyPowerModel,
        budget: &PowerBudget,
        altitude_m: f64,
    ) -> Result<Self, Error> {
        let pm = PowerMotion::new(&model);
        let s = FlightState::level(cfg.cruise_speed_mps);
        let lateral = Vec3::Y;
        let a_normal = pm
            .max_acceleration(budget.p_max_w, &s, lateral)
            .unwrap_or(0.0)
            * (1.0 - cfg.normal.accel_margin);
        let a_bus = pm
            .max_acceleration(budget.bus_peak_w, &s, lateral)
            .unwrap_or(0.0)
            * (1.0 - cfg.aeps.accel_margin);
        let n = cfg.horizon_knots as usize;
        let smoother = smoother_for(&cfg, &SmootherConfig::default())?;
        Ok(Planner {
            cfg,
            case,
            route,
            model,
            budget: *budget,
            a_normal,
            a_bus,
            altitude_m,
            est: vec![PowerEstimate::default(); n],
            times: vec![0.0; n],
            offset: 0.0,
            side: Vec3::Y,
            smoother,
        })
    }

    /// Use the smoother's interior-point settings of `settings` (its horizon and knot
    /// spacing stay the planner's). For studies of the smoother's effect and for
    /// tests that need it to fail (e.g. `max_iter = 1`).
    pub fn set_smoother_settings(&mut self, settings: &SmootherConfig) -> Result<(), Error> {
        self.smoother = smoother_for(&self.cfg, settings)?;
        Ok(())
    }

    /// Refine an avoidance on the QP smoother ([`avoidance_problem`]). A failed solve
    /// keeps the geometric plan (already checked against the predicted obstacle) and
    /// is reported in the status (with whether the structured solver fell back to
    /// Clarabel); [`Planner::plan`] then falls back to the safe stop
    /// if that plan is predicted to hit.
    fn smooth(
        &mut self,
        knots: Vec<Knot>,
        mode: &AvoidanceMode,
        track: &ObstacleTrack,
        t0: f64,
        hull: f64,
    ) -> (Vec<Knot>, Option<SmootherStatus>, bool) {
        let smoother = &mut self.smoother;
        let n = knots.len();
        if n < 3 || smoother.config().knots + 1 != n {
            return (knots, None, false);
        }
        let max_speed = mode.speed_mps.max(self.cfg.cruise_speed_mps) + 2.0;
        let Ok(problem) =
            avoidance_problem(smoother.config(), &knots, mode, track, t0, hull, max_speed)
        else {
            return (knots, Some(SmootherStatus::NumericalError), false);
        };
        let sol = smoother.solve(&problem);
        let fell_back = smoother.config().method == SmootherMethod::Structured
            && sol.method == SmootherMethod::Clarabel;
        if sol.status == SmootherStatus::Solved && sol.knots.len() == n {
            (sol.knots, Some(SmootherStatus::Solved), fell_back)
        } else {
            (knots, Some(sol.status), fell_back)
        }
    }
    /// The case.
    #[must_use]
    pub fn case(&self) -> Case {
        self.case
    }
    /// The route.
    #[must_use]
    pub fn route(&self) -> &PatrolRoute {
        &self.route
    }
    /// The normal mode's acceleration limit (m/s^2).
    #[must_use]
    pub fn normal_accel_limit(&self) -> f64 {
        self.a_normal
    }
    /// The whole-bus acceleration limit of AEPS candidates (m/s^2).
    #[must_use]
    pub fn bus_accel_limit(&self) -> f64 {
        self.a_bus
    }
    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    fn normal_mode(&self) -> AvoidanceMode {
        AvoidanceMode {
            clearance_m: self.cfg.normal.clearance_m,
            speed_mps: self.cfg.normal.speed_mps,
            accel_limit_mps2: self.a_normal,
        }
    }

    /// Build the knots for a mode and a lateral profile.
    fn build(
        &self,
        inp: &PlanInput<'_>,
        speed: f64,
        accel: f64,
        lat: Option<&Lateral>,
    ) -> Vec<Knot> {
        let n = self.cfg.horizon_knots as usize;
        let dt = self.cfg.knot_dt_s;
        let total = self.route.length_m();
        let mut pos = Vec::with_capacity(n + 2);
        let mut s = inp.route_arc_m;
        let (_, tan0) = self.route.point_at_arc(s);
        let mut u = Vec3::from_array(tan0).dot(inp.velocity).max(0.0);
        let a_long = (0.5 * accel).max(0.5);
        for k in 0..n + 2 {
            let t = inp.t_s + k as f64 * dt;
            let (p, tan) = self.route.point_at_arc(s.min(total));
            let tan = Vec3::from_array(tan);
            let side = Vec3::new(-tan.y, tan.x, 0.0);
            let off = lat.map_or_else(|| self.offset_decay(t - inp.t_s), |l| l.at(t));
            let mut q = Vec3::from_array(p) + side * (off * self.side.dot(side).signum());
            q.z = self.altitude_m;
            if k == 0 {
                q = inp.position;
            }
            pos.push(q);
            // Speed profile towards the mode's speed, stopping at the route's end.
            let remaining = total - s;
            let target = if remaining < u * u / (2.0 * a_long) + 0.5 {
                0.0
            } else {
                speed
            };
            let du = (target - u).clamp(-a_long * dt, a_long * dt);
            u = (u + du).max(0.0);
            s = (s + u * dt).min(total);
        }
        let mut knots = Vec::with_capacity(n);
        for k in 0..n {
            let t = inp.t_s + k as f64 * dt;
            let v = if k == 0 {
                inp.velocity
            } else {
                (pos[k + 1] - pos[k - 1]) / (2.0 * dt)
            };
            let a = if k == 0 {
                Vec3::ZERO
            } else {
                (pos[k + 1] - pos[k] * 2.0 + pos[k - 1]) / (dt * dt)
            };
            knots.push(Knot {
                t_s: t,
                position: pos[k],
                velocity: v,
                acceleration: a,
            });
        }
        // The geometric plan's own first acceleration, from the second knot's
        // velocity; the flown plan starts from the UAV's.
        if n > 1 {
            knots[0].acceleration = (knots[1].velocity - knots[0].velocity) / dt;
        }
        govern(&mut knots, accel, inp.acceleration);
        knots
    }

    fn offset_decay(&self, dt: f64) -> f64 {
        // Return to the route smoothly after an avoidance (over 3 s).
        self.offset * (1.0 - quintic(dt / 3.0))
    }

    /// Time to conflict and the closest approach of a track to a trajectory.
    fn conflict(
        track: &ObstacleTrack,
        knots: &[Knot],
        t0: f64,
        needed: f64,
    ) -> Option<(f64, f64, Vec3)> {
        let mut best: Option<(f64, f64, Vec3)> = None;
        for (t, dist, o) in closest_approaches(track, knots, t0) {
            let d = dist - track.radius_m();
            if d < needed && best.is_none_or(|b| d < b.1) {
                best = Some((t, d, o));
            }
        }
        best
    }

    fn min_margin(tracks: &[ObstacleTrack], knots: &[Knot], t0: f64, hull: f64) -> f64 {
        let mut m = f64::INFINITY;
        for tr in tracks {
            for (_, dist, _) in closest_approaches(tr, knots, t0) {
                m = m.min(dist - tr.radius_m() - hull);
            }
        }
        m
    }

    fn lateral_for(
        &self,
        inp: &PlanInput<'_>,
        nominal: &[Knot],
        track: &ObstacleTrack,
        ttc: f64,
        clearance: f64,
        accel: f64,
        speed: f64,
    ) -> (Lateral, Vec3) {
        // Side away from the obstacle at the conflict.
        let k = ((ttc / self.cfg.knot_dt_s).round() as usize).min(nominal.len() - 1);
        let kn = nominal[k];
        let o = track.predict(ttc);
        let tan = kn.velocity.normalized().unwrap_or(Vec3::X);
        let side = Vec3::new(-tan.y, tan.x, 0.0);
        let rel = kn.position - o;
        let sgn = if rel.dot(side) >= 0.0 { 1.0 } else { -1.0 };
        let side = side * sgn;
        let lateral_now = rel.dot(side).max(0.0);
        let need = (clearance + track.radius_m() + inp.hull_radius_m - lateral_now).max(0.0) + 0.3;
        // Quintic rest-to-rest peak acceleration is 5.77 d / T^2. The sidestep gets
        // 80 % of the acceleration budget, the speed change (at most half of it, see
        // `build`) the rest: sqrt(0.8^2 + 0.5^2) < 1, so `govern` need not saturate.
        let t_move = (5.77 * need / (0.8 * accel).max(0.1)).sqrt().max(0.4);
        let t_start = inp.t_s;
        let leg = (self.cfg.aeps.leg_min_m + self.cfg.aeps.leg_max_m) * 0.5;
        let hold = (leg / speed.max(0.5)).max(2.0 * track.radius_m() / speed.max(0.5));
        let t_reach = t_start + t_move;
        let t_release = t_start + ttc.max(t_move) + 0.5 * hold.min(4.0);
        (
            Lateral {
                amp: need,
                t_start,
                t_reach,
                t_release,
                t_back: t_release + t_move.max(1.5),
                from: 0.0,
            },
            side,
        )
    }

    /// Plan from the current state.
    pub fn plan<S: EnergyStrategy + ?Sized>(
        &mut self,
        inp: &PlanInput<'_>,
        predictor: Option<&dyn PowerPredictor>,
        strategy: &S,
    ) -> Plan {
        let cruise = self.cfg.cruise_speed_mps;
        let nominal = self.build(inp, cruise, self.a_normal, None);
        // Threats: moving tracks that conflict with the nominal plan, earliest first.
        let mut threat: Option<(ObstacleTrack, f64)> = None;
        let needed = self
            .cfg
            .aeps
            .clearance_max_m
            .max(self.cfg.normal.clearance_m)
            + inp.hull_radius_m;
        for tr in inp.tracks {
            if let Some((ttc, _, _)) = Self::conflict(tr, &nominal, inp.t_s, needed)
                && threat.is_none_or(|(_, t)| ttc < t)
            {
                threat = Some((*tr, ttc));
            }
        }
        let Some((track, ttc)) = threat else {
            self.offset = self.offset_decay(1.0 / self.cfg.replan_hz);
            let predicted = self.predict(predictor, &nominal);
            return Plan {
                knots: nominal,
                kind: PlanKind::Patrol,
                mode: AvoidanceMode {
                    clearance_m: 0.0,
                    speed_mps: cruise,
                    accel_limit_mps2: self.a_normal,
                },
                threat: None,
                time_to_conflict_s: f64::INFINITY,
                predicted,
                candidates: 0,
                smoother: None,
                smoother_fell_back: false,
            };
        };
        let mut candidates = 0u32;
        if self.case == Case::Aeps {
            let a = self.cfg.aeps;
            for ci in (0..a.clearance_steps).rev() {
                let c = lerp(a.clearance_min_m, a.clearance_max_m, ci, a.clearance_steps);
                for si in (0..a.speed_steps).rev() {
                    let v = lerp(a.speed_min_mps, a.speed_max_mps, si, a.speed_steps);
                    candidates += 1;
                    let (lat, side) =
                        self.lateral_for(inp, &nominal, &track, ttc, c, self.a_bus, v);
                    self.side = side;
                    let knots = self.build(inp, v, self.a_bus, Some(&lat));
                    let mm = Self::min_margin(
                        std::slice::from_ref(&track),
                        &knots,
                        inp.t_s,
                        inp.hull_radius_m,
                    );
                    if mm < c * 0.8 {
                        continue;
                    }
                    if !curvature_ok(&knots, a.mean_curvature_max_per_m) {
                        continue;
                    }
                    if let Some(pred) = predictor
                        && !self.covered(inp, pred, strategy, &knots)
                    {
                        continue;
                    }
                    self.offset = lat.amp;
                    let mode = AvoidanceMode {
                        clearance_m: c,
                        speed_mps: v,
                        accel_limit_mps2: self.a_bus,
                    };
                    let (knots, status, fell_back) =
                        self.smooth(knots, &mode, &track, inp.t_s, inp.hull_radius_m);
                    let predicted = self.predict(predictor, &knots);
                    return Plan {
                        knots,
                        kind: PlanKind::Avoid,
                        mode,
                        threat: Some(track.id),
                        time_to_conflict_s: ttc,
                        predicted,
                        candidates,
                        smoother: status,
                        smoother_fell_back: fell_back,
                    };
                }
            }
        }
        let mode = self.normal_mode();
        let (lat, side) = self.lateral_for(
            inp,
            &nominal,
            &track,
            ttc,
            mode.clearance_m,
            mode.accel_limit_mps2,
            mode.speed_mps,
        );
        self.side = side;
        self.offset = lat.amp;
        let knots = self.build(inp, mode.speed_mps, mode.accel_limit_mps2, Some(&lat));
        let (mut knots, status, fell_back) =
            self.smooth(knots, &mode, &track, inp.t_s, inp.hull_radius_m);
        let mut kind = if self.case == Case::Aeps {
            PlanKind::AvoidFallback
        } else {
            PlanKind::Avoid
        };
        if status != Some(SmootherStatus::Solved)
            && Self::min_margin(
                std::slice::from_ref(&track),
                &knots,
                inp.t_s,
                inp.hull_radius_m,
            ) < 0.0
            && let Some(first) = knots.first().copied()
        {
            // The QP failed and the geometric plan is predicted to hit: brake and
            // climb (hold altitude if the threat comes from above) within the mode's
            // acceleration limit.
            let climb = if track.position.z > first.position.z + 0.5 {
                0.0
            } else {
                1.0
            };
            knots = fallback_brake_and_climb(
                first,
                self.cfg.knot_dt_s,
                knots.len().saturating_sub(1),
                mode.accel_limit_mps2,
                climb,
            );
            kind = PlanKind::SafeStop;
        }
        let predicted = self.predict(predictor, &knots);
        Plan {
            knots,
            kind,
            mode,
            threat: Some(track.id),
            time_to_conflict_s: ttc,
            predicted,
            candidates,
            smoother: status,
            smoother_fell_back: fell_back,
        }
    }

    fn predict(
        &mut self,
        predictor: Option<&dyn PowerPredictor>,
        knots: &[Knot],
    ) -> Vec<PowerEstimate> {
        match predictor {
            Some(p) => {
                self.est.resize(knots.len(), PowerEstimate::default());
                if p.predict(knots, &mut self.est).is_ok() {
                    self.est.clone()
                } else {
                    Vec::new()
                }
            }
            None => Vec::new(),
        }
    }

    /// Does the supply the strategy projects cover the predicted profile?
    fn covered<S: EnergyStrategy + ?Sized>(
        &mut self,
        inp: &PlanInput<'_>,
        pred: &dyn PowerPredictor,
        strategy: &S,
        knots: &[Knot],
    ) -> bool {
        self.est.resize(knots.len(), PowerEstimate::default());
        self.times.clear();
        self.times.extend(knots.iter().map(|k| k.t_s));
        if pred.predict(knots, &mut self.est).is_err() {
            return false;
        }
        let view = ProfileView {
            t_s: &self.times,
            estimates: &self.est,
        };
        let z = 2.0;
        if view.peak_w(z) > self.budget.bus_peak_w {
            return false;
        }
        let deficit =
            view.deficit_energy_j(self.budget.p_max_w, z) / inp.bus.capacitor_efficiency.max(1e-6);
        if deficit <= 0.0 {
            return true;
        }
        let lead = view
            .first_deficit_time_s(self.budget.p_max_w, z)
            .map_or(0.0, |t| (t - inp.t_s).max(0.0));
        strategy.projected_capacitor_energy_j(&inp.bus, &view, lead) >= deficit
    }

    /// The power model (for the mission's logs).
    #[must_use]
    pub fn model(&self) -> &AnyPowerModel {
        &self.model
    }
}

fn lerp(lo: f64, hi: f64, i: u32, n: u32) -> f64 {
    if n <= 1 {
        hi
    } else {
        lo + (hi - lo) * f64::from(i) / f64::from(n - 1)
    }
}

fn curvature_ok(knots: &[Knot], max_mean: f64) -> bool {
    let (mut s, mut n) = (0.0, 0);
    for k in knots {
        let c = aeps_core::predictor::knot_curvature(k);
        if c > 0.0 {
            s += c;
            n += 1;
        }
    }
    n == 0 || s / f64::from(n) <= max_mean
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
