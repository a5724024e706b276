//! The power-motion relation (the paper's first contribution): what a given electrical
//! power can buy in thrust and acceleration, and what an acceleration costs.
//!
//! For a state (velocity, wind) the needed thrust vector is `T = m a + b` with
//! `b = m g z - F_body(v_air)`. The power is increasing in `|T|`, so the largest thrust
//! `T_max(P)` an available power `P` buys is found by a bracketed 1-D solve; the
//! largest acceleration along a unit direction `d` is then the positive root of
//! `|m a d + b| = T_max`.

use crate::G;
use crate::math::{Vec3, solve_increasing, sqrt};
use crate::propulsion::{FlightState, PowerModel};

/// Thrust-to-weight ratio above which the thrust search stops (a bracket, not a limit
/// of any real airframe).
const MAX_THRUST_TO_WEIGHT: f64 = 20.0;

/// The power-motion relation of one airframe.
#[derive(Clone, Copy, Debug)]
pub struct PowerMotion<'a, M: PowerModel + ?Sized> {
    model: &'a M,
}

impl<'a, M: PowerModel + ?Sized> PowerMotion<'a, M> {
    /// The relation for a power model.
    #[must_use]
    pub fn new(model: &'a M) -> Self {
        PowerMotion { model }
    }

    /// `b = m g z - F_body(v_air)`: the thrust needed at zero acceleration.
    #[must_use]
    pub fn base_thrust_n(&self, state: &FlightState) -> Vec3 {
        Vec3::Z * (self.model.mass_kg() * G) - self.model.body_force_n(state.air_velocity())
    }

    /// The largest thrust magnitude (N) that `power_w` buys in this state; 0 when the
    /// power does not even cover the zero-thrust losses.
    #[must_use]
    pub fn max_thrust_n(&self, power_w: f64, state: &FlightState) -> f64 {
        if !(power_w.is_finite()) || power_w <= 0.0 {
            return 0.0;
        }
        let v = state.air_velocity();
        let hi = MAX_THRUST_TO_WEIGHT * self.model.mass_kg() * G;
        let tol = 1e-12 * hi;
        solve_increasing(0.0, hi, tol, |t| {
            self.model.power_at_thrust_w(t, v) - power_w
        })
    }

    /// Electrical power (W) needed to produce the acceleration `accel` in this state
    /// (the state's own acceleration is ignored).
    #[must_use]
    pub fn power_for_acceleration_w(&self, accel: Vec3, state: &FlightState) -> f64 {
        let t = accel * self.model.mass_kg() + self.base_thrust_n(state);
        self.model.power_at_thrust_w(t.norm(), state.air_velocity())
    }

    /// The largest acceleration magnitude (m/s^2) along `direction` that `power_w`
    /// buys, or `None` when `direction` is zero or the power cannot hold the airframe
    /// against the base load in that direction (no non-negative solution).
    #[must_use]
    pub fn max_acceleration(
        &self,
        power_w: f64,
        state: &FlightState,
        direction: Vec3,
    ) -> Option<f64> {
        let d = direction.normalized()?;
        let t_max = self.max_thrust_n(power_w, state);
        max_along(d, self.base_thrust_n(state), t_max, self.model.mass_kg())
    }

    /// Thrust margin over the base load (N): `T_max(P) - |b|`. Zero at hover power.
    #[must_use]
    pub fn thrust_margin_n(&self, power_w: f64, state: &FlightState) -> f64 {
        self.max_thrust_n(power_w, state) - self.base_thrust_n(state).norm()
    }

    /// Clip a commanded acceleration to what `power_w` buys, keeping its direction
    /// when possible. Returns the clipped acceleration and whether it was clipped.
    #[must_use]
    pub fn clip_acceleration(
        &self,
        accel: Vec3,
        power_w: f64,
        state: &FlightState,
    ) -> (Vec3, bool) {
        let b = self.base_thrust_n(state);
        let m = self.model.mass_kg();
        let t_max = self.max_thrust_n(power_w, state);
        let t = accel * m + b;
        if t.norm() <= t_max {
            return (accel, false);
        }
        match accel.normalized().and_then(|d| max_along(d, b, t_max, m)) {
            Some(a) => (accel.normalized().unwrap_or(Vec3::ZERO) * a, true),
            // The direction is unreachable: spend what there is against the base load.
            None => match b.normalized() {
                Some(bh) => ((bh * t_max - b) / m, true),
                None => (Vec3::ZERO, true),
            },
        }
    }
}

/// Positive root `a` of `|m a d + b| = t_max` for unit `d`.
fn max_along(d: Vec3, b: Vec3, t_max: f64, m: f64) -> Option<f64> {
    let db = d.dot(b);
    let mut disc = db * db - b.norm_squared() + t_max * t_max;
    if disc < 0.0 {
        // Rounding at the edge of reachability (e.g. sideways at exactly hover power).
        if disc > -1e-9 * (t_max * t_max + b.norm_squared()) {
            disc = 0.0;
        } else {
            return None;
        }
    }
    let a = (-db + sqrt(disc)) / m;
    // Tolerate rounding at zero margin.
    if a >= -1e-9 * (1.0 + t_max / m) {
        Some(a.max(0.0))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propulsion::{LiuModel, ZengModel};

    #[test]
    fn zero_margin_at_hover_power() {
        let m = LiuModel::iris_plus(0.9);
        let pm = PowerMotion::new(&m);
        let s = FlightState::hover();
        let hover = m.power_w(&s);
        assert!(pm.thrust_margin_n(hover, &s).abs() < 1e-9);
        let a_up = pm.max_acceleration(hover, &s, Vec3::Z).unwrap();
        assert!(a_up.abs() < 1e-8, "{a_up}");
        let a_side = pm.max_acceleration(hover, &s, Vec3::X).unwrap();
        assert!(a_side.abs() < 1e-3, "{a_side}");
    }

    #[test]
    fn round_trip_power_to_acceleration() {
        let m = ZengModel::table_i();
        let pm = PowerMotion::new(&m);
        let s = FlightState {
            velocity: Vec3::new(4.0, 1.0, 0.5),
            wind: Vec3::new(-1.0, 0.5, 0.0),
            ..Default::default()
        };
        for p in [200.0, 250.0, 400.0, 800.0] {
            for d in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, 1.0, 0.3)] {
                let a = pm.max_acceleration(p, &s, d).unwrap();
                let back = pm.power_for_acceleration_w(d.normalized().unwrap() * a, &s);
                assert!(((back - p) / p).abs() < 1e-9, "p={p} back={back}");
            }
        }
    }

    #[test]
    fn monotonic_in_power() {
        let m = LiuModel::iris_plus(0.9);
        let pm = PowerMotion::new(&m);
        let s = FlightState::level(5.0);
        let mut last = -1.0;
        for i in 0..50 {
            let p = 90.0 + 10.0 * f64::from(i);
            let a = pm
                .max_acceleration(p, &s, Vec3::new(0.3, 1.0, 0.0))
                .unwrap();
            assert!(a > last);
            last = a;
        }
    }

    #[test]
    fn design_thrust_to_weight_at_p_max() {
        // DESIGN.md section 4: at P_max = 160 W the Liu model allows T/W ~ 1.5, and
        // with the capacitor (460 W) ~ 3.2.
        let m = LiuModel::iris_plus(0.9);
        let pm = PowerMotion::new(&m);
        let w = 0.9 * G;
        let tw = pm.max_thrust_n(160.0, &FlightState::hover()) / w;
        let tw_cap = pm.max_thrust_n(460.0, &FlightState::hover()) / w;
        assert!((tw - 1.56).abs() < 0.1, "{tw}");
        assert!((tw_cap - 3.2).abs() < 0.2, "{tw_cap}");
    }

    #[test]
    fn clip_keeps_direction() {
        let m = LiuModel::iris_plus(0.9);
        let pm = PowerMotion::new(&m);
        let s = FlightState::hover();
        let (a, clipped) = pm.clip_acceleration(Vec3::new(30.0, 0.0, 0.0), 160.0, &s);
        assert!(clipped);
        assert!(a.y.abs() < 1e-12 && a.z.abs() < 1e-12 && a.x > 0.0);
        let p = pm.power_for_acceleration_w(a, &s);
        assert!((p - 160.0).abs() < 1e-6);
    }
}
