//! Agility metrics over a flown path (DESIGN.md section 5).
//!
//! - Trajectory complexity: the path resampled every `sample_spacing_m` (0.5 m) of arc
//!   length, Menger curvature of consecutive triples, samples below `min_speed_mps`
//!   (1.5 m/s, half the slowest avoidance speed of the paper's action modes) skipped,
//!   so hovering and slow turns on the spot do not count as agility; variance (the
//!   paper's trajectory complexity), mean and maximum (1/m).
//! - Safety: the minimum hull-to-surface clearance (m), 0 after a collision.
//! - Agility `A = P_peak / P_ref + C_max / C_ref + S_min / S_ref` with the references
//!   named parameters ([`AgilityConfig`]).

use crate::math::Vec3;

/// Complexity resampling parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ComplexityConfig {
    /// Arc length between resampled points (m). Default 0.5.
    pub sample_spacing_m: f64,
    /// Samples slower than this are skipped (m/s). Default 1.5: half the slowest
    /// avoidance speed of the paper's action modes (3 m/s), so the curvature of
    /// flying slowly (take-off, braking to a stop) is not counted as agility.
    pub min_speed_mps: f64,
}

impl Default for ComplexityConfig {
    fn default() -> Self {
        ComplexityConfig {
            sample_spacing_m: 0.5,
            min_speed_mps: 1.5,
        }
    }
}

/// Menger curvature of three points: `4 area / (|ab| |bc| |ca|)` (1/m).
#[must_use]
pub fn menger_curvature(a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let ab = a.distance(b);
    let bc = b.distance(c);
    let ca = c.distance(a);
    let den = ab * bc * ca;
    if den <= 1e-15 {
        return 0.0;
    }
    2.0 * (b - a).cross(c - a).norm() / den
}

/// Running mean / variance / maximum (Welford).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RunningStats {
    /// Number of values.
    pub count: u64,
    /// Mean.
    pub mean: f64,
    m2: f64,
    /// Maximum (0 when empty).
    pub max: f64,
}

impl RunningStats {
    /// Add a value.
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
        if self.count == 1 || x > self.max {
            self.max = x;
        }
    }
    /// Population variance (0 when fewer than 2 values).
    #[must_use]
    pub fn variance(&self) -> f64 {
        if self.count < 2 {
            0.0
        } else {
            self.m2 / self.count as f64
        }
    }
}

/// Streams a flown path into curvature statistics without allocation.
#[derive(Clone, Copy, Debug, Default)]
pub struct ComplexityAccumulator {
    cfg: ComplexityConfig,
    last: Option<Vec3>,
    arc_since: f64,
    r0: Option<Vec3>,
    r1: Option<Vec3>,
    stats: RunningStats,
    length_m: f64,
}

impl ComplexityAccumulator {
    /// An empty accumulator.
    #[must_use]
    pub fn new(cfg: ComplexityConfig) -> Self {
        ComplexityAccumulator {
            cfg,
            ..Default::default()
        }
    }
    /// Add a flown sample (position, speed).
    pub fn push(&mut self, p: Vec3, speed_mps: f64) {
        if !(p.is_finite() && speed_mps.is_finite()) || speed_mps < self.cfg.min_speed_mps {
            // A slow (or hovering) stretch breaks the chain: turning on the spot is not
            // path curvature.
            self.last = None;
            self.r0 = None;
            self.r1 = None;
            self.arc_since = 0.0;
            return;
        }
        let Some(mut prev) = self.last else {
            self.last = Some(p);
            self.emit(p);
            return;
        };
        let mut seg = p.distance(prev);
        self.length_m += seg;
        let h = self.cfg.sample_spacing_m;
        while self.arc_since + seg >= h {
            let need = h - self.arc_since;
            let q = prev + (p - prev) * (need / seg);
            self.emit(q);
            seg -= need;
            prev = q;
            self.arc_since = 0.0;
        }
        self.arc_since += seg;
        self.last = Some(p);
    }
    fn emit(&mut self, q: Vec3) {
        if let (Some(a), Some(b)) = (self.r0, self.r1) {
            self.stats.push(menger_curvature(a, b, q));
        }
        self.r0 = self.r1;
        self.r1 = Some(q);
    }
    /// Curvature statistics so far (1/m).
    #[must_use]
    pub fn stats(&self) -> RunningStats {
        self.stats
    }
    /// Arc length accumulated over fast samples (m).
    #[must_use]
    pub fn length_m(&self) -> f64 {
        self.length_m
    }
}

/// References that make agility's terms addable.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AgilityConfig {
    /// Power reference (W). Default: absent, meaning the bus's P_bus_peak
    /// ([`crate::bus::PowerBudget::bus_peak_w`], 460 W on the default bus); a value
    /// given wins.
    pub power_reference_w: Option<f64>,
    /// Curvature reference (1/m). Default 1.
    pub curvature_reference_per_m: f64,
    /// Safety reference (m). Default 3.
    pub safety_reference_m: f64,
}

impl Default for AgilityConfig {
    fn default() -> Self {
        AgilityConfig {
            power_reference_w: None,
            curvature_reference_per_m: 1.0,
            safety_reference_m: 3.0,
        }
    }
}

impl AgilityConfig {
    /// The power reference for a bus (W): the configured value, else its P_bus_peak.
    #[must_use]
    pub fn power_reference(&self, budget: &crate::bus::PowerBudget) -> f64 {
        self.power_reference_w.unwrap_or(budget.bus_peak_w)
    }
    /// `A = P_peak / P_ref + C_max / C_ref + S_min / S_ref`, with `P_ref` from
    /// [`AgilityConfig::power_reference`].
    #[must_use]
    pub fn agility(
        &self,
        budget: &crate::bus::PowerBudget,
        peak_power_w: f64,
        max_curvature_per_m: f64,
        min_clearance_m: f64,
    ) -> f64 {
        peak_power_w / self.power_reference(budget)
            + max_curvature_per_m / self.curvature_reference_per_m
            + min_clearance_m.max(0.0) / self.safety_reference_m
    }
}

/// Power books of a mission, accumulated per step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PowerAccumulator {
    /// Time accumulated (s).
    pub time_s: f64,
    /// Energy delivered to the load (J).
    pub load_energy_j: f64,
    /// Peak load served (W).
    pub peak_w: f64,
    /// Energy from fuel cell, battery, capacitor at the bus (J, net).
    pub source_energy_j: [f64; 3],
    /// Unmet energy (J).
    pub unmet_energy_j: f64,
    /// Time with load above P_max (s).
    pub time_above_p_max_s: f64,
}

impl PowerAccumulator {
    /// Add one bus step.
    pub fn push(&mut self, step: &crate::bus::BusStep, p_max_w: f64, dt_s: f64) {
        self.time_s += dt_s;
        self.load_energy_j += step.to_load_w * dt_s;
        self.peak_w = self.peak_w.max(step.to_load_w);
        self.source_energy_j[0] += step.fuel_cell_w * dt_s;
        self.source_energy_j[1] += step.battery_w * dt_s;
        self.source_energy_j[2] += step.capacitor_w * dt_s;
        self.unmet_energy_j += step.unmet_w * dt_s;
        if step.load_w > p_max_w {
            self.time_above_p_max_s += dt_s;
        }
    }
    /// Mean power to the load (W).
    #[must_use]
    pub fn mean_w(&self) -> f64 {
        if self.time_s > 0.0 {
            self.load_energy_j / self.time_s
        } else {
            0.0
        }
    }
}

/// The per-mission figures of DESIGN.md section 5 that aeps-core computes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MissionMetrics {
    /// Minimum clearance (m), 0 after a collision.
    pub safety_min_m: f64,
    /// Mean Menger curvature (1/m).
    pub curvature_mean_per_m: f64,
    /// Variance of curvature (1/m^2).
    pub curvature_var: f64,
    /// Maximum curvature (1/m).
    pub curvature_max_per_m: f64,
    /// Mean electrical power (W).
    pub power_mean_w: f64,
    /// Peak electrical power (W).
    pub power_peak_w: f64,
    /// Agility (dimensionless).
    pub agility: f64,
}

impl MissionMetrics {
    /// Assemble from the accumulators.
    #[must_use]
    pub fn from_parts(
        safety_min_m: f64,
        complexity: &RunningStats,
        power: &PowerAccumulator,
        agility: &AgilityConfig,
        budget: &crate::bus::PowerBudget,
    ) -> Self {
        MissionMetrics {
            safety_min_m: safety_min_m.max(0.0),
            curvature_mean_per_m: complexity.mean,
            curvature_var: complexity.variance(),
            curvature_max_per_m: complexity.max,
            power_mean_w: power.mean_w(),
            power_peak_w: power.peak_w,
            agility: agility.agility(budget, power.peak_w, complexity.max, safety_min_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_gives_one_over_r() {
        for r in [2.0, 5.0, 20.0] {
            let mut acc = ComplexityAccumulator::new(ComplexityConfig::default());
            let n = 20000;
            for i in 0..n {
                let th = f64::from(i) / f64::from(n) * core::f64::consts::TAU;
                acc.push(Vec3::new(r * libm::cos(th), r * libm::sin(th), 10.0), 3.0);
            }
            let s = acc.stats();
            assert!(s.count > 10);
            assert!((s.mean - 1.0 / r).abs() < 1e-4 / r, "r={r} mean={}", s.mean);
            assert!((s.max - 1.0 / r).abs() < 1e-4 / r);
            assert!(s.variance() < 1e-8);
        }
    }

    #[test]
    fn straight_line_zero_and_slow_samples_skipped() {
        let mut acc = ComplexityAccumulator::new(ComplexityConfig::default());
        for i in 0..1000 {
            acc.push(Vec3::new(f64::from(i) * 0.05, 0.0, 0.0), 2.0);
        }
        assert!(acc.stats().max < 1e-9);
        // Hovering jitter at low speed adds nothing.
        let before = acc.stats().count;
        for i in 0..100 {
            acc.push(Vec3::new(50.0, 0.01 * f64::from(i % 2), 0.0), 0.1);
        }
        assert_eq!(acc.stats().count, before);
    }

    #[test]
    fn agility_formula() {
        let budget = crate::bus::PowerSystemConfig::default().budget();
        assert_eq!(budget.bus_peak_w, 460.0);
        let a = AgilityConfig::default().agility(&budget, 230.0, 0.5, 1.5);
        assert!((a - 1.5).abs() < 1e-12);
        let given = AgilityConfig {
            power_reference_w: Some(230.0),
            ..AgilityConfig::default()
        };
        assert!((given.agility(&budget, 230.0, 0.5, 1.5) - 2.0).abs() < 1e-12);
    }
}
