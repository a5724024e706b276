//! `aeps-cli check`: what a valid scenario would run, the power its parts can really
//! deliver, and warnings for what is valid but doubtful.
//!
//! The scenario loader refuses what is wrong (a negative capacitance, a bus that cannot
//! hover); [`check`] looks at a scenario that passed and warns (exit 0) where it is
//! likely not what its author meant: a route that cannot be flown within the time
//! limit at cruise speed, a lidar log rate above the lidar's scan rate, a source that
//! cannot deliver its rated peak. The bus peak it lists is what the fuel cell, the
//! battery (at its initial charge) and the capacitor (full) can deliver for one second
//! through their converters, each capped by its rated `max_power_w`, from the
//! aeps-core models of the parts; the rated sum ([`aeps_core::bus::PowerBudget`],
//! which the planner uses) is shown beside it when it differs.

use crate::numbers::{num, sig3};
use aeps_core::battery::Battery;
use aeps_core::bus::PowerSystemConfig;
use aeps_core::fuel_cell::FuelCell;
use aeps_core::ultracapacitor::Ultracapacitor;
use aeps_sim::scenario::Scenario;
use anyhow::Result;

/// The span over which a source's peak is held to count as deliverable (s).
pub const PEAK_HOLD_S: f64 = 1.0;

/// What each source can deliver at the bus for [`PEAK_HOLD_S`] (W).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deliverable {
    /// The fuel cell: its polarization curve at `max_current_a` through its converter,
    /// capped by `max_power_w` (slew aside).
    pub fuel_cell_w: f64,
    /// The battery at its initial state of charge: current, voltage and charge limits.
    pub battery_w: f64,
    /// The capacitor when full: current, voltage, ESR and stored energy.
    pub capacitor_w: f64,
}

impl Deliverable {
    /// The three together (W).
    #[must_use]
    pub fn bus_peak_w(&self) -> f64 {
        self.fuel_cell_w + self.battery_w + self.capacitor_w
    }
}

/// What the parts of `power` can deliver (see [`Deliverable`]).
///
/// # Errors
/// A part whose model cannot be built (the loader has checked them, so only a
/// configuration that bypassed it).
pub fn deliverable(power: &PowerSystemConfig) -> Result<Deliverable> {
    let fc = FuelCell::new(power.fuel_cell)?;
    // A long step (the longest the core accepts, an hour) lets the slew reach the
    // peak: what is left is the curve and the cap.
    let fuel_cell_w = fc.max_bus_w(3600.0);
    let battery = Battery::new(power.battery)?;
    let battery_w = (battery.max_discharge_terminal_w(PEAK_HOLD_S)
        * power.battery.converter_efficiency)
        .min(power.battery.max_power_w);
    let cap_cfg = power.ultracapacitor;
    let mut cap = Ultracapacitor::new(cap_cfg)?;
    cap.set_soc(1.0)?;
    let capacitor_w = (cap
        .max_discharge_terminal_w(PEAK_HOLD_S)
        .min(cap_cfg.usable_energy_j() / PEAK_HOLD_S)
        * cap_cfg.converter_efficiency)
        .min(cap_cfg.max_power_w);
    Ok(Deliverable {
        fuel_cell_w,
        battery_w,
        capacitor_w,
    })
}

/// A doubt about a valid scenario: the field it concerns and what is doubtful.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    /// The dotted field, as the scenario file names it.
    pub field: &'static str,
    /// What is doubtful, with the numbers, and what to change.
    pub message: String,
}

/// What `check` prints for a valid scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckReport {
    /// The description lines, in order.
    pub lines: Vec<String>,
    /// The warnings, in the order of the scenario's sections.
    pub warnings: Vec<Warning>,
    /// What the parts can deliver.
    pub deliverable: Deliverable,
}

fn warn(out: &mut Vec<Warning>, field: &'static str, message: String) {
    out.push(Warning { field, message });
}

/// The warnings of a valid scenario whose parts deliver `d`.
#[must_use]
pub fn warnings(sc: &Scenario, d: &Deliverable) -> Vec<Warning> {
    let mut w = Vec::new();
    let cruise = sc.planner.cruise_speed_mps;
    let needed_s = sc.route.length_m / cruise;
    if needed_s > sc.simulation.time_limit_s {
        warn(
            &mut w,
            "route.length_m",
            format!(
                "a {} m route takes {} s at the cruise speed of {} m/s (planner.cruise_speed_mps), more than simulation.time_limit_s = {} s: every mission will time out; shorten the route to {} m or less, or raise the time limit (at most 3600 s) well above {} s",
                num(sc.route.length_m),
                num(needed_s.round()),
                num(cruise),
                num(sc.simulation.time_limit_s),
                num((sc.simulation.time_limit_s * cruise * 0.8).floor()),
                num(needed_s.round())
            ),
        );
    }
    if sc.simulation.lidar_log_hz > sc.lidar.rate_hz {
        warn(
            &mut w,
            "simulation.lidar_log_hz",
            format!(
                "simulation.lidar_log_hz = {} Hz is above the lidar's scan rate (lidar.rate_hz = {} Hz): the log cannot hold more scans than the lidar makes; set it to {} Hz or less",
                num(sc.simulation.lidar_log_hz),
                num(sc.lidar.rate_hz),
                num(sc.lidar.rate_hz)
            ),
        );
    }
    let p = &sc.power;
    let short = |rated: f64, got: f64| got < rated * (1.0 - 1e-6);
    if short(p.ultracapacitor.max_power_w, d.capacitor_w) {
        let c = &p.ultracapacitor;
        let (field, what, fix) = match c.module() {
            None => (
                "power.ultracapacitor.capacitance_f",
                String::new(),
                "raise the capacitance or the current limit, or lower max_power_w",
            ),
            Some(_) => (
                "power.ultracapacitor.part",
                format!(
                    "part = \"{}\", {} in series x {} in parallel: ",
                    c.part, c.series_cells, c.parallel_cells
                ),
                "choose a larger part or more parallel_cells, or lower max_power_w",
            ),
        };
        warn(
            &mut w,
            field,
            format!(
                "the capacitor, full, can deliver {} W for {} s ({what}capacitance_f = {} F, {} J usable between {} and {} V, max_current_a = {} A, esr_ohm = {} ohm), below its rated max_power_w = {} W; {fix}",
                sig3(d.capacitor_w),
                num(PEAK_HOLD_S),
                num(p.ultracapacitor.capacitance_f),
                sig3(p.ultracapacitor.usable_energy_j()),
                num(p.ultracapacitor.min_voltage_v),
                num(p.ultracapacitor.max_voltage_v),
                num(p.ultracapacitor.max_current_a),
                num(p.ultracapacitor.esr_ohm),
                num(p.ultracapacitor.max_power_w)
            ),
        );
    }
    if short(p.battery.max_power_w, d.battery_w) {
        warn(
            &mut w,
            "power.battery.max_power_w",
            format!(
                "the battery, at its initial SOC {}, can deliver {} W (max_current_a = {} A, {} cells in series), below its rated max_power_w = {} W; raise the current limit or the cell count, or lower max_power_w",
                num(p.battery.initial_soc),
                sig3(d.battery_w),
                num(p.battery.max_current_a),
                p.battery.series_cells,
                num(p.battery.max_power_w)
            ),
        );
    }
    if short(p.fuel_cell.max_power_w, d.fuel_cell_w) {
        warn(
            &mut w,
            "power.fuel_cell.max_power_w",
            format!(
                "the fuel cell can deliver {} W ({} cells at max_current_a = {} A through its converter), below its rated max_power_w = {} W; raise the cell count or the current limit, or lower max_power_w",
                sig3(d.fuel_cell_w),
                p.fuel_cell.cells,
                num(p.fuel_cell.max_current_a),
                num(p.fuel_cell.max_power_w)
            ),
        );
    }
    w
}

/// The description and the warnings of a scenario that loaded.
///
/// # Errors
/// As [`deliverable`].
pub fn check(sc: &Scenario) -> Result<CheckReport> {
    let d = deliverable(&sc.power)?;
    let mut lines = vec![format!(
        "scenario {} (master seed {}): {}",
        sc.name, sc.master_seed, sc.description
    )];
    let rated = sc.budget().bus_peak_w;
    let peak = d.bus_peak_w();
    let peak_text = if (peak - rated).abs() > 1e-6 * rated.abs().max(1.0) {
        format!("{:.1} W deliverable (rated {:.1} W)", peak, rated)
    } else {
        format!("{peak:.1} W")
    };
    match aeps_core::feasibility::check_hover_feasible(sc.model(), &sc.power) {
        Ok(h) => lines.push(format!(
            "hover {:.1} W, P_max {:.1} W (x{:.2}), bus peak {peak_text}",
            h.hover_w, h.p_max_w, h.ratio
        )),
        Err(_) => lines.push(format!("bus peak {peak_text}")),
    }
    lines.push(format!(
        "  fuel cell {:.1} W, battery {:.1} W (initial SOC), capacitor {:.1} W (full), each for {} s",
        d.fuel_cell_w,
        d.battery_w,
        d.capacitor_w,
        num(PEAK_HOLD_S)
    ));
    let c = &sc.power.ultracapacitor;
    {
        use aeps_core::propulsion::PowerModel;
        lines.push(format!(
            "  capacitor {} ({} in series x {} in parallel): {} F, {} mOhm, {}-{} V, {} A, {} J usable; airframe {} kg as flown ({}{} kg from the shipped part)",
            c.part,
            c.series_cells,
            c.parallel_cells,
            sig3(c.capacitance_f),
            sig3(c.esr_ohm * 1000.0),
            sig3(c.min_voltage_v),
            sig3(c.max_voltage_v),
            sig3(c.max_current_a),
            sig3(c.usable_energy_j()),
            sig3(sc.model().mass_kg()),
            if c.mass_change_kg() < 0.0 { "" } else { "+" },
            sig3(c.mass_change_kg())
        ));
    }
    lines.push(format!(
        "world {} m, {} vehicles, {} falling objects, {} other UAVs; route {} m at {} m",
        num(sc.world.size_m),
        sc.world.vehicle_count,
        sc.world.falling_object_count,
        sc.world.uav_count,
        num(sc.route.length_m),
        num(sc.route.altitude_m)
    ));
    lines.push(format!(
        "lidar {} x {} rays at {} Hz, dt {} s, time limit {} s",
        sc.lidar.channels,
        sc.lidar.azimuth_steps,
        num(sc.lidar.rate_hz),
        num(sc.simulation.dt_s),
        num(sc.simulation.time_limit_s)
    ));
    if let Some(u) = &sc.upward_lidar {
        lines.push(format!(
            "upward lidar ({}) {} x {} rays over {}..{} deg, {} m",
            u.preset.name(),
            u.channels,
            u.azimuth_steps,
            num(u.vertical_fov_min_deg),
            num(u.vertical_fov_max_deg),
            num(u.range_m)
        ));
    }
    Ok(CheckReport {
        warnings: warnings(sc, &d),
        lines,
        deliverable: d,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeps_sim::scenario::parse_scenario;
    use std::path::Path;

    fn shipped(name: &str) -> String {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(name);
        std::fs::read_to_string(p).unwrap()
    }

    fn low_with(from: &str, to: &str) -> Scenario {
        let src = shipped("low.toml");
        let changed = src.replacen(from, to, 1);
        assert_ne!(src, changed, "low.toml has no {from:?}");
        parse_scenario(&changed, "low.toml").unwrap()
    }

    fn fields(sc: &Scenario) -> Vec<&'static str> {
        check(sc)
            .unwrap()
            .warnings
            .iter()
            .map(|w| w.field)
            .collect()
    }

    #[test]
    fn shipped_scenarios_give_no_warning_and_the_rated_bus_peak() {
        for name in ["low.toml", "high.toml"] {
            let sc = parse_scenario(&shipped(name), name).unwrap();
            let r = check(&sc).unwrap();
            assert!(r.warnings.is_empty(), "{name}: {:?}", r.warnings);
            assert!(
                (r.deliverable.bus_peak_w() - sc.budget().bus_peak_w).abs() < 1e-6,
                "{name}: {:?}",
                r.deliverable
            );
            assert!(r.lines[1].contains("bus peak 460.0 W"), "{:?}", r.lines);
        }
    }

    #[test]
    fn a_route_too_long_for_the_time_limit_is_a_warning() {
        let sc = low_with("length_m = 400.0", "length_m = 5000.0");
        let r = check(&sc).unwrap();
        assert_eq!(fields(&sc), ["route.length_m"]);
        let m = &r.warnings[0].message;
        assert!(
            m.contains("5000 m") && m.contains("1000 s") && m.contains("240 s"),
            "{m}"
        );
    }

    #[test]
    fn a_lidar_log_rate_above_the_lidar_rate_is_a_warning() {
        let sc = low_with("lidar_log_hz = 2.0", "lidar_log_hz = 50.0");
        assert_eq!(fields(&sc), ["simulation.lidar_log_hz"]);
    }

    #[test]
    fn a_tiny_capacitor_is_a_warning_and_the_bus_peak_is_what_it_delivers() {
        // 10 mF, valid (the core refuses below 1 mF) but 0.048 J usable.
        let sc = low_with(
            "part = \"aeps-paper-lic-1000f\"",
            "part = \"custom\"\ncapacitance_f = 0.01",
        );
        let r = check(&sc).unwrap();
        assert_eq!(fields(&sc), ["power.ultracapacitor.capacitance_f"]);
        assert!(r.deliverable.capacitor_w < 0.1, "{:?}", r.deliverable);
        let peak = &r.lines[1];
        assert!(
            !peak.contains("bus peak 460.0 W,") && peak.contains("(rated 460.0 W)"),
            "{peak}"
        );
        assert!(peak.contains("bus peak 160.0 W deliverable"), "{peak}");
        assert!(r.warnings[0].message.contains("0.01 F"), "{:?}", r.warnings);
        // A named part's warning names the part and its fix.
        let sc = low_with(
            "part = \"aeps-paper-lic-1000f\"",
            "part = \"maxwell-bcap0025\"",
        );
        assert_eq!(fields(&sc), ["power.ultracapacitor.part"]);
        let w = &check(&sc).unwrap().warnings[0];
        assert!(
            w.message
                .contains("part = \"maxwell-bcap0025\", 1 in series x 1 in parallel"),
            "{}",
            w.message
        );
    }

    #[test]
    fn a_huge_value_is_refused_with_a_short_echo() {
        let src = shipped("low.toml").replacen("time_limit_s = 240.0", "time_limit_s = 1e300", 1);
        let e = parse_scenario(&src, "low.toml").unwrap_err().to_string();
        let shown = crate::numbers::compact_numbers(&e);
        assert!(shown.contains("got 1e300"), "{shown}");
        assert!(shown.len() < 200, "{shown}");
    }
}
