//! The telemetry observer: everything a mission emits that is worth logging.
//!
//! aeps-sim writes no files. A mission calls a [`TelemetryObserver`]; the CLI's MCAP
//! writer is one implementation, [`Recorder`] (in memory, for tests) another, and
//! [`NullObserver`] discards everything. Times are simulation seconds.

pub use crate::fly::uav::BindingLimit;
use crate::plan::{AvoidanceMode, Decision, PlanKind};
use crate::world::ObstacleState;
use aeps_core::predictor::Knot;

/// The UAV's state in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct UavFrame {
    /// Position (m, ENU).
    pub position: [f64; 3],
    /// Velocity (m/s).
    pub velocity: [f64; 3],
    /// Orientation quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
    /// Thrust actually produced (N).
    pub thrust_n: f64,
    /// Commanded acceleration (m/s^2).
    pub commanded_accel: [f64; 3],
    /// Which limit bound.
    pub binding: BindingLimit,
    /// Wind at the UAV (m/s).
    pub wind: [f64; 3],
}

/// The power bus in one frame (bus-side powers, W).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PowerFrame {
    /// Load demanded by the propulsion (W).
    pub load_w: f64,
    /// Fuel cell output (W).
    pub fuel_cell_w: f64,
    /// Battery output (W, < 0 charging).
    pub battery_w: f64,
    /// Capacitor output (W, < 0 charging).
    pub capacitor_w: f64,
    /// Load not served (W).
    pub unmet_w: f64,
    /// Battery state of charge.
    pub battery_soc: f64,
    /// Capacitor state of charge.
    pub capacitor_soc: f64,
    /// Capacitor usable energy (J).
    pub capacitor_energy_j: f64,
    /// The strategy's pre-charge target (J).
    pub precharge_target_j: f64,
    /// Hydrogen used so far (g).
    pub hydrogen_used_g: f64,
    /// Predicted power for now from the current plan (W), if any.
    pub predicted_w: f64,
}

/// One logged frame.
#[derive(Clone, Copy, Debug)]
pub struct StepFrame<'a> {
    /// Simulation time (s).
    pub t_s: f64,
    /// The UAV.
    pub uav: UavFrame,
    /// The bus.
    pub power: PowerFrame,
    /// Dynamic obstacles (vehicles, falling objects, other UAVs), ground truth.
    pub obstacles: &'a [ObstacleState],
}

/// Severity of an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventLevel {
    /// Informational (replans, releases, mode changes).
    Info,
    /// Something went wrong but the mission goes on (smoother fallback, unmet power).
    Warning,
    /// The mission ended badly (collision, fault).
    Error,
}

/// A mission's observer. Every method has a default that ignores the call.
pub trait TelemetryObserver {
    /// The static scene (buildings), once at the start.
    fn on_static_scene(&mut self, _obstacles: &[ObstacleState]) {}
    /// A state frame, at the mission's telemetry rate.
    fn on_frame(&mut self, _frame: &StepFrame<'_>) {}
    /// A lidar scan in the world frame, at the mission's lidar log rate.
    fn on_lidar(&mut self, _t_s: f64, _sensor_position: [f64; 3], _points_world: &[[f64; 3]]) {}
    /// A new plan handed to the controller, with the avoidance mode's name.
    fn on_plan(&mut self, _t_s: f64, _knots: &[Knot], _mode: &str) {}
    /// A threat replan's decision: every candidate weighed and the choice, with the
    /// kind and mode of the plan adopted.
    fn on_decision(
        &mut self,
        _t_s: f64,
        _decision: &Decision,
        _kind: PlanKind,
        _mode: &AvoidanceMode,
    ) {
    }
    /// An event.
    fn on_event(&mut self, _t_s: f64, _level: EventLevel, _message: &str) {}
}

/// Discards everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct NullObserver;

impl TelemetryObserver for NullObserver {}

/// Records everything in memory (for tests).
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    /// Static obstacles seen.
    pub static_scene: Vec<ObstacleState>,
    /// `(t, uav, power, number of dynamic obstacles)` per frame.
    pub frames: Vec<(f64, UavFrame, PowerFrame, usize)>,
    /// `(t, number of points)` per logged scan.
    pub scans: Vec<(f64, usize)>,
    /// `(t, knots, mode)` per plan.
    pub plans: Vec<(f64, Vec<Knot>, String)>,
    /// `(t, level, message)` per event.
    pub events: Vec<(f64, EventLevel, String)>,
    /// `(t, decision)` per threat replan.
    pub decisions: Vec<(f64, Decision)>,
}

impl TelemetryObserver for Recorder {
    fn on_static_scene(&mut self, obstacles: &[ObstacleState]) {
        self.static_scene = obstacles.to_vec();
    }
    fn on_frame(&mut self, f: &StepFrame<'_>) {
        self.frames.push((f.t_s, f.uav, f.power, f.obstacles.len()));
    }
    fn on_lidar(&mut self, t_s: f64, _p: [f64; 3], pts: &[[f64; 3]]) {
        self.scans.push((t_s, pts.len()));
    }
    fn on_plan(&mut self, t_s: f64, knots: &[Knot], mode: &str) {
        self.plans.push((t_s, knots.to_vec(), mode.to_string()));
    }
    fn on_event(&mut self, t_s: f64, level: EventLevel, message: &str) {
        self.events.push((t_s, level, message.to_string()));
    }
    fn on_decision(
        &mut self,
        t_s: f64,
        decision: &Decision,
        _kind: PlanKind,
        _mode: &AvoidanceMode,
    ) {
        self.decisions.push((t_s, decision.clone()));
    }
}
