//! The hybrid DC power bus: fuel cell, battery and ultracapacitor, each behind a
//! DC/DC converter, serving one load under an energy-management strategy.
//!
//! Every step the strategy proposes an allocation; the bus clips it to what each
//! source can do this step, rebalances so that supply meets the load where the
//! sources allow, steps the sources and keeps the books: per step,
//! `sum(source terminal power) = power to load + converter losses + dumped surplus`.

use crate::battery::{Battery, BatteryConfig};
use crate::ems::{Allocation, EnergyStrategy};
use crate::error::{CoreError, non_negative};
use crate::fuel_cell::{FuelCell, FuelCellConfig};
use crate::ultracapacitor::{Ultracapacitor, UltracapacitorConfig};

/// The whole power system. Defaults: the x10-scaled AEPS bus of DESIGN.md section 4
/// (fuel cell 30 W, battery 130 W, capacitor 300 W; P_max 160 W; bus peak 460 W;
/// capacitor recharge 60 W).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PowerSystemConfig {
    /// Fuel cell stack.
    pub fuel_cell: FuelCellConfig,
    /// Battery pack.
    pub battery: BatteryConfig,
    /// Ultracapacitor.
    pub ultracapacitor: UltracapacitorConfig,
}

impl PowerSystemConfig {
    /// Check every parameter.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.fuel_cell.validate()?;
        self.battery.validate()?;
        self.ultracapacitor.validate()?;
        non_negative("power.fuel_cell.max_power_w", self.fuel_cell.max_power_w)?;
        Ok(())
    }
    /// The power figures this system gives: the one place they are derived.
    #[must_use]
    pub fn budget(&self) -> PowerBudget {
        let p_max_w = self.fuel_cell.max_power_w + self.battery.max_power_w;
        PowerBudget {
            p_max_w,
            capacitor_peak_w: self.ultracapacitor.max_power_w,
            bus_peak_w: p_max_w + self.ultracapacitor.max_power_w,
        }
    }
}

/// What a power system can deliver, derived once from its configuration
/// ([`PowerSystemConfig::budget`]) and handed to the planner, the energy-management
/// defaults and the agility reference, so that no figure is restated elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PowerBudget {
    /// P_max: the fuel cell's and the battery's rated peaks at the bus (W); sustained
    /// flight must fit in it.
    pub p_max_w: f64,
    /// The ultracapacitor's rated peak at the bus (W).
    pub capacitor_peak_w: f64,
    /// P_bus_peak: P_max plus the capacitor's peak (W).
    pub bus_peak_w: f64,
}

/// A snapshot of the bus handed to a strategy: what each source can do over the next
/// step, at the bus side of its converter.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BusState {
    /// Simulation time (s).
    pub t_s: f64,
    /// Step length (s).
    pub dt_s: f64,
    /// Configured P_max (W).
    pub p_max_w: f64,
    /// Most fuel-cell power this step (W).
    pub fuel_cell_max_w: f64,
    /// Most battery discharge this step (W).
    pub battery_max_w: f64,
    /// Most battery charge this step (W, positive).
    pub battery_max_charge_w: f64,
    /// Most capacitor discharge this step (W).
    pub capacitor_max_w: f64,
    /// Most capacitor charge this step (W, positive).
    pub capacitor_max_charge_w: f64,
    /// Capacitor usable energy now (J).
    pub capacitor_energy_j: f64,
    /// Capacitor usable capacity (J).
    pub capacitor_capacity_j: f64,
    /// Capacitor converter efficiency.
    pub capacitor_efficiency: f64,
    /// Capacitor SOC.
    pub capacitor_soc: f64,
    /// Battery SOC.
    pub battery_soc: f64,
}

impl BusState {
    /// Most the cells (fuel cell + battery) can give this step (W).
    #[must_use]
    pub fn cells_max_w(&self) -> f64 {
        self.fuel_cell_max_w + self.battery_max_w
    }
    /// Most the whole bus can give this step (W).
    #[must_use]
    pub fn bus_max_w(&self) -> f64 {
        self.cells_max_w() + self.capacitor_max_w
    }
}

/// What one bus step did. Bus-side powers are `> 0` into the bus.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BusStep {
    /// Load demanded (W).
    pub load_w: f64,
    /// Fuel cell output at the bus (W).
    pub fuel_cell_w: f64,
    /// Battery output at the bus (W, `< 0` charging).
    pub battery_w: f64,
    /// Capacitor output at the bus (W, `< 0` charging).
    pub capacitor_w: f64,
    /// Power that reached the load (W).
    pub to_load_w: f64,
    /// Load not served (W).
    pub unmet_w: f64,
    /// Converter losses (W).
    pub converter_loss_w: f64,
    /// Internal source dissipation (W): ohmic losses, fuel cell heat.
    pub source_loss_w: f64,
    /// Surplus dissipated in the bus (W; numerical rounding only in practice).
    pub dumped_w: f64,
    /// Terminal powers of fuel cell, battery, capacitor (W).
    pub terminal_w: [f64; 3],
}

/// The hybrid power bus.
#[derive(Clone, Copy, Debug)]
pub struct PowerBus {
    cfg: PowerSystemConfig,
    fuel_cell: FuelCell,
    battery: Battery,
    capacitor: Ultracapacitor,
    t_s: f64,
}

impl PowerBus {
    /// A bus in its configured initial state.
    pub fn new(cfg: &PowerSystemConfig) -> Result<Self, CoreError> {
        cfg.validate()?;
        Ok(PowerBus {
            cfg: *cfg,
            fuel_cell: FuelCell::new(cfg.fuel_cell)?,
            battery: Battery::new(cfg.battery)?,
            capacitor: Ultracapacitor::new(cfg.ultracapacitor)?,
            t_s: 0.0,
        })
    }
    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &PowerSystemConfig {
        &self.cfg
    }
    /// The fuel cell.
    #[must_use]
    pub fn fuel_cell(&self) -> &FuelCell {
        &self.fuel_cell
    }
    /// The battery.
    #[must_use]
    pub fn battery(&self) -> &Battery {
        &self.battery
    }
    /// The capacitor.
    #[must_use]
    pub fn capacitor(&self) -> &Ultracapacitor {
        &self.capacitor
    }
    /// The capacitor, mutable (for test setups that fix its SOC).
    pub fn capacitor_mut(&mut self) -> &mut Ultracapacitor {
        &mut self.capacitor
    }
    /// Bus time (s): the sum of the steps taken.
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// What the sources can do over a step of `dt_s`.
    #[must_use]
    pub fn state(&self, dt_s: f64) -> BusState {
        let eb = self.cfg.battery.converter_efficiency;
        let ec = self.cfg.ultracapacitor.converter_efficiency;
        BusState {
            t_s: self.t_s,
            dt_s,
            p_max_w: self.cfg.budget().p_max_w,
            fuel_cell_max_w: self.fuel_cell.max_bus_w(dt_s),
            battery_max_w: (self.battery.max_discharge_terminal_w(dt_s) * eb)
                .min(self.cfg.battery.max_power_w),
            battery_max_charge_w: (self.battery.max_charge_terminal_w(dt_s) / eb)
                .min(self.cfg.battery.max_power_w),
            capacitor_max_w: (self.capacitor.max_discharge_terminal_w(dt_s) * ec)
                .min(self.cfg.ultracapacitor.max_power_w),
            capacitor_max_charge_w: (self.capacitor.max_charge_terminal_w(dt_s) / ec)
                .min(self.cfg.ultracapacitor.max_power_w),
            capacitor_energy_j: self.capacitor.energy_j(),
            capacitor_capacity_j: self.cfg.ultracapacitor.usable_energy_j(),
            capacitor_efficiency: ec,
            capacitor_soc: self.capacitor.soc(),
            battery_soc: self.battery.soc(),
        }
    }

    /// Serve `load_w` for `dt_s` under `strategy`.
    pub fn step<S: EnergyStrategy + ?Sized>(
        &mut self,
        load_w: f64,
        dt_s: f64,
        strategy: &mut S,
    ) -> BusStep {
        let load = if load_w.is_finite() {
            load_w.max(0.0)
        } else {
            0.0
        };
        let st = self.state(dt_s);
        let proposed = strategy.allocate(load, &st);
        let a = rebalance(proposed, load, &st);

        let (fc_bus, fc_step) = self.fuel_cell.step_bus_power(a.fuel_cell_w, dt_s);
        let eb = self.cfg.battery.converter_efficiency;
        let b_step = self.battery.step_power(to_terminal(a.battery_w, eb), dt_s);
        let ec = self.cfg.ultracapacitor.converter_efficiency;
        let c_step = self
            .capacitor
            .step_power(to_terminal(a.capacitor_w, ec), dt_s);
        let b_bus = to_bus(b_step.terminal_w, eb);
        let c_bus = to_bus(c_step.terminal_w, ec);

        let net = fc_bus + b_bus + c_bus;
        let to_load = net.clamp(0.0, load);
        let dumped = (net - load).max(0.0);
        let unmet = (load - net).max(0.0);
        let conv_loss = (fc_step.terminal_w - fc_bus)
            + (b_step.terminal_w - b_bus)
            + (c_step.terminal_w - c_bus);
        self.t_s += dt_s;
        BusStep {
            load_w: load,
            fuel_cell_w: fc_bus,
            battery_w: b_bus,
            capacitor_w: c_bus,
            to_load_w: to_load,
            unmet_w: unmet,
            converter_loss_w: conv_loss,
            source_loss_w: fc_step.loss_w + b_step.loss_w + c_step.loss_w,
            dumped_w: dumped,
            terminal_w: [fc_step.terminal_w, b_step.terminal_w, c_step.terminal_w],
        }
    }
}

/// Bus-side request to terminal-side request through a converter of efficiency `e`.
fn to_terminal(bus_w: f64, e: f64) -> f64 {
    if bus_w >= 0.0 { bus_w / e } else { bus_w * e }
}

/// Terminal-side power to bus side.
fn to_bus(terminal_w: f64, e: f64) -> f64 {
    if terminal_w >= 0.0 {
        terminal_w * e
    } else {
        terminal_w / e
    }
}

fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    if x.is_finite() {
        x.clamp(lo, hi.max(lo))
    } else {
        0.0
    }
}

/// Clip an allocation to the sources' limits and make supply meet the load where
/// the limits allow: a shortfall is taken from the fuel cell, then the battery, then
/// the capacitor; a surplus goes into the capacitor, then the battery, then is taken
/// off the fuel cell.
fn rebalance(a: Allocation, load: f64, s: &BusState) -> Allocation {
    let mut fc = clip(a.fuel_cell_w, 0.0, s.fuel_cell_max_w);
    let mut b = clip(a.battery_w, -s.battery_max_charge_w, s.battery_max_w);
    let mut c = clip(a.capacitor_w, -s.capacitor_max_charge_w, s.capacitor_max_w);
    let mut gap = load - (fc + b + c);
    if gap > 0.0 {
        let d = gap.min(s.fuel_cell_max_w - fc).max(0.0);
        fc += d;
        gap -= d;
        let d = gap.min(s.battery_max_w - b).max(0.0);
        b += d;
        gap -= d;
        let d = gap.min(s.capacitor_max_w - c).max(0.0);
        c += d;
    } else if gap < 0.0 {
        let mut surplus = -gap;
        let d = surplus.min(c + s.capacitor_max_charge_w).max(0.0);
        c -= d;
        surplus -= d;
        let d = surplus.min(b + s.battery_max_charge_w).max(0.0);
        b -= d;
        surplus -= d;
        let d = surplus.min(fc).max(0.0);
        fc -= d;
    }
    Allocation {
        fuel_cell_w: fc,
        battery_w: b,
        capacitor_w: c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ems::{RuleBasedConfig, RuleBasedStrategy};

    #[test]
    fn hover_is_served_and_capacitor_recharges() {
        let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
        let mut ems = RuleBasedStrategy::new(RuleBasedConfig::default());
        let soc0 = bus.capacitor().soc();
        for _ in 0..1000 {
            let s = bus.step(82.0, 0.01, &mut ems);
            assert!(s.unmet_w < 1e-9);
        }
        assert!(bus.capacitor().soc() > soc0);
    }

    #[test]
    fn peak_beyond_p_max_uses_capacitor() {
        let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
        let mut ems = RuleBasedStrategy::new(RuleBasedConfig::default());
        for _ in 0..400 {
            bus.step(82.0, 0.01, &mut ems);
        }
        let s = bus.step(400.0, 0.01, &mut ems);
        assert!(s.capacitor_w > 200.0, "{s:?}");
        assert!(s.unmet_w < 1e-6, "{s:?}");
        let s = bus.step(1000.0, 0.01, &mut ems);
        assert!(s.unmet_w > 500.0);
    }

    #[test]
    fn books_balance() {
        let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
        let mut ems = RuleBasedStrategy::new(RuleBasedConfig::default());
        for k in 0..500 {
            let load = 50.0 + 300.0 * f64::from((k % 37) as u8) / 37.0;
            let s = bus.step(load, 0.01, &mut ems);
            let lhs: f64 = s.terminal_w.iter().sum();
            let rhs = s.to_load_w + s.converter_loss_w + s.dumped_w;
            assert!((lhs - rhs).abs() <= 1e-9 * lhs.abs().max(1.0));
        }
    }
}
