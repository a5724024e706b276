//! A smoothing problem: the start state, the soft targets and the constraints,
//! checked when built.

use crate::Error;
use crate::plan::smoother::SmootherConfig;
use aeps_core::Vec3;
use aeps_core::predictor::Knot;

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
pub(super) struct MinSpeedAlong {
    /// Reference direction (normalized on building).
    pub(super) direction: Vec3,
    /// Least speed along `direction` (m/s).
    pub(super) speed_mps: f64,
    /// First knot the bound applies to (1..=N).
    pub(super) from_knot: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub(super) enum AccelLimit {
    None,
    Uniform(f64),
    PerKnot(Vec<f64>),
}

/// A validated smoothing problem. Build it with [`SmootherProblem::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct SmootherProblem {
    pub(super) n: usize,
    pub(super) dt: f64,
    pub(super) jerk_weight: f64,
    pub(super) start: Knot,
    /// One entry per knot (index 0 unused) when an acceleration bound is set.
    pub(super) accel_limit: Option<Vec<f64>>,
    pub(super) accel_center: Vec3,
    pub(super) max_speed: Option<f64>,
    pub(super) min_speed: Option<MinSpeedAlong>,
    pub(super) half_spaces: Vec<HalfSpace>,
    pub(super) z_min: Option<f64>,
    pub(super) z_max: Option<f64>,
    pub(super) waypoints: Vec<Waypoint>,
    pub(super) terminal_velocity_target: Option<(Vec3, f64)>,
    pub(super) terminal_position: Option<Vec3>,
    pub(super) terminal_velocity: Option<Vec3>,
    pub(super) terminal_acceleration: Option<Vec3>,
}

/// Builder of a [`SmootherProblem`]; every value is checked in
/// [`SmootherProblemBuilder::build`].
#[derive(Clone, Debug)]
#[must_use]
pub struct SmootherProblemBuilder {
    pub(super) config: SmootherConfig,
    pub(super) start: Knot,
    pub(super) accel: AccelLimit,
    pub(super) accel_center: Vec3,
    pub(super) max_speed: Option<f64>,
    pub(super) min_speed: Option<MinSpeedAlong>,
    pub(super) half_spaces: Vec<HalfSpace>,
    pub(super) z_min: Option<f64>,
    pub(super) z_max: Option<f64>,
    pub(super) waypoints: Vec<Waypoint>,
    pub(super) terminal_velocity_target: Option<Vec3>,
    pub(super) terminal_position: Option<Vec3>,
    pub(super) terminal_velocity: Option<Vec3>,
    pub(super) terminal_acceleration: Option<Vec3>,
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
        let s = &self.start;
        if !s.t_s.is_finite() {
            return Err(Error::NonFinite {
                what: "start time".into(),
            });
        }
        finite("start position", s.position)?;
        finite("start velocity", s.velocity)?;
        finite("start acceleration", s.acceleration)?;
        let accel_limit = checked_accel_limit(self.accel, n)?;
        finite("acceleration cone centre", self.accel_center)?;
        if let Some(v) = self.max_speed {
            positive("maximum speed".into(), v)?;
        }
        let min_speed = self
            .min_speed
            .map(|ms| checked_min_speed(ms, n))
            .transpose()?;
        let half_spaces = checked_half_spaces(&self.half_spaces, n)?;
        check_altitudes(self.z_min, self.z_max)?;
        check_waypoints(&self.waypoints, n)?;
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

fn finite(what: &str, v: Vec3) -> Result<(), Error> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite { what: what.into() })
    }
}

fn in_range(what: String, knot: usize, n: usize) -> Result<(), Error> {
    if (1..=n).contains(&knot) {
        Ok(())
    } else {
        Err(Error::KnotOutOfRange {
            what,
            knot,
            last: n,
        })
    }
}

fn positive(what: String, v: f64) -> Result<(), Error> {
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
}

/// The acceleration bound per knot (index 0 unused), if any.
fn checked_accel_limit(accel: AccelLimit, n: usize) -> Result<Option<Vec<f64>>, Error> {
    Ok(match accel {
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
    })
}

/// The minimum-speed bound with its direction normalized.
fn checked_min_speed(ms: MinSpeedAlong, n: usize) -> Result<MinSpeedAlong, Error> {
    finite("minimum-speed direction", ms.direction)?;
    if !ms.speed_mps.is_finite() {
        return Err(Error::NonFinite {
            what: "minimum speed".into(),
        });
    }
    in_range("minimum-speed bound".into(), ms.from_knot, n)?;
    let direction = ms.direction.normalized().ok_or(Error::InvalidValue {
        what: "minimum-speed direction norm".into(),
        requirement: "> 0",
        value: ms.direction.norm(),
    })?;
    Ok(MinSpeedAlong { direction, ..ms })
}

/// The half-spaces normalized (unit normals) and sorted by knot.
fn checked_half_spaces(given: &[HalfSpace], n: usize) -> Result<Vec<HalfSpace>, Error> {
    let mut half_spaces = Vec::with_capacity(given.len());
    for (i, h) in given.iter().enumerate() {
        in_range(format!("half-space {i}"), h.knot, n)?;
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
    Ok(half_spaces)
}

fn check_altitudes(z_min: Option<f64>, z_max: Option<f64>) -> Result<(), Error> {
    for (what, z) in [("minimum altitude", z_min), ("maximum altitude", z_max)] {
        if let Some(z) = z
            && !z.is_finite()
        {
            return Err(Error::NonFinite { what: what.into() });
        }
    }
    if let (Some(lo), Some(hi)) = (z_min, z_max)
        && lo > hi
    {
        return Err(Error::InvalidValue {
            what: format!("maximum altitude (minimum is {lo} m)"),
            requirement: ">= the minimum altitude",
            value: hi,
        });
    }
    Ok(())
}

fn check_waypoints(waypoints: &[Waypoint], n: usize) -> Result<(), Error> {
    for (i, w) in waypoints.iter().enumerate() {
        in_range(format!("waypoint {i}"), w.knot, n)?;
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
    Ok(())
}
