//! What happens in a mission, as [`MissionEvent`]s: each feeds the [`Tally`] (the
//! mission's counters) and, where it is worth a line in the log, the telemetry
//! observer with its wording ([`MissionEvent::message`]). The wording lives here
//! only.

use crate::fly::uav::BindingLimit;
use crate::plan::smoother::SmootherStatus;
use crate::plan::{Plan, PlanKind};
use crate::telemetry::EventLevel;

/// One thing that happened in a mission.
#[derive(Clone, Copy, Debug)]
pub enum MissionEvent<'a> {
    /// The UAV's state went non-finite: the mission ends.
    NonFiniteState {
        /// Time (s).
        t_s: f64,
        /// Position (m).
        position: aeps_core::Vec3,
        /// Velocity (m/s).
        velocity: aeps_core::Vec3,
    },
    /// A plan asks for more than its mode's acceleration limit (m/s^2).
    PlanOverLimit {
        /// The limit.
        limit_mps2: f64,
    },
    /// The smoother did not solve the avoidance.
    SmootherFailed {
        /// Its status.
        status: SmootherStatus,
        /// The geometric avoidance was predicted to hit, so the safe stop is flown.
        safe_stop: bool,
    },
    /// A replan adopted `plan`.
    PlanAdopted {
        /// The plan.
        plan: &'a Plan,
        /// It starts an avoidance (the plan before it was a patrol).
        starts_avoidance: bool,
        /// Capacitor SOC when it was adopted.
        capacitor_soc: f64,
    },
    /// A control step ran.
    Controlled {
        /// Which limit bound the commanded acceleration.
        binding: BindingLimit,
        /// The plan's predicted power for now (W; NaN when not predicted).
        predicted_w: f64,
        /// The load asked of the bus (W).
        load_w: f64,
    },
    /// A falling object was released.
    Released {
        /// Its obstacle id.
        id: u32,
    },
    /// The thrust force went non-finite: the mission ends.
    NonFiniteForce {
        /// Time (s).
        t_s: f64,
    },
    /// The hull touched something: the mission ends.
    Collision {
        /// What it touched (ground, building, vehicle, falling object, UAV).
        with: &'static str,
        /// Time (s).
        t_s: f64,
    },
    /// The battery is empty and the load unmet for over a second: the mission ends.
    EnergyDepleted {
        /// Time (s).
        t_s: f64,
    },
}

impl MissionEvent<'_> {
    /// The log line of the event, if it has one.
    #[must_use]
    pub fn message(&self) -> Option<(EventLevel, String)> {
        match *self {
            MissionEvent::NonFiniteState {
                t_s,
                position,
                velocity,
            } => Some((
                EventLevel::Error,
                format!(
                    "non-finite UAV state at t = {t_s:.2} s (position {position:?}, velocity {velocity:?})"
                ),
            )),
            MissionEvent::PlanOverLimit { limit_mps2 } => Some((
                EventLevel::Warning,
                format!("plan asks for more than its {limit_mps2:.2} m/s^2 acceleration limit"),
            )),
            MissionEvent::SmootherFailed { status, safe_stop } => Some((
                EventLevel::Warning,
                if safe_stop {
                    format!(
                        "smoother {status:?} and the geometric avoidance is predicted to hit: safe stop (brake and climb)"
                    )
                } else {
                    format!("smoother {status:?}: flying the geometric avoidance")
                },
            )),
            MissionEvent::PlanAdopted { plan, .. } if plan.kind == PlanKind::SafeStop => Some((
                EventLevel::Info,
                format!(
                    "avoidance of track {} in {:.2} s: clearance {:.1} m, speed {:.1} m/s, accel limit {:.1} m/s^2 ({:?}, {} candidates)",
                    plan.threat.unwrap_or(0),
                    plan.time_to_conflict_s,
                    plan.mode.clearance_m,
                    plan.mode.speed_mps,
                    plan.mode.accel_limit_mps2,
                    plan.kind,
                    plan.candidates
                ),
            )),
            MissionEvent::Released { id } => {
                Some((EventLevel::Info, format!("falling object {id} released")))
            }
            MissionEvent::NonFiniteForce { t_s } => Some((
                EventLevel::Error,
                format!("non-finite thrust force at t = {t_s:.2} s"),
            )),
            MissionEvent::Collision { with, t_s } => Some((
                EventLevel::Error,
                format!("collision with {with} at t = {t_s:.2} s"),
            )),
            MissionEvent::EnergyDepleted { t_s } => Some((
                EventLevel::Error,
                format!("battery empty and load unmet at t = {t_s:.2} s"),
            )),
            MissionEvent::PlanAdopted { .. } | MissionEvent::Controlled { .. } => None,
        }
    }
    /// Whether the event goes to the telemetry log. Energy depletion ends the mission
    /// with its message as the result's detail but has never been a log line.
    #[must_use]
    pub fn is_logged(&self) -> bool {
        !matches!(self, MissionEvent::EnergyDepleted { .. })
    }
}

/// The mission's counters, fed by [`MissionEvent`]s only.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Replans.
    pub replans: u32,
    /// Avoidance plans started.
    pub avoidances: u32,
    /// AEPS avoidances that fell back to the normal mode.
    pub fallbacks: u32,
    /// Replans that fell back to the safe stop.
    pub safe_stops: u32,
    /// Smoother solves that fell back from the structured solver to Clarabel.
    pub smoother_fallbacks: u32,
    /// Plans over their mode's acceleration limit.
    pub infeasible_plans: u32,
    /// Avoidances the smoother solved.
    pub smoother_solved: u32,
    /// Avoidances the smoother did not solve.
    pub smoother_failed: u32,
    /// Sum of the chosen modes' clearances (m).
    pub mode_clearance_sum_m: f64,
    /// Sum of the chosen modes' speeds (m/s).
    pub mode_speed_sum_mps: f64,
    /// Sum of the capacitor SOC when avoidances started.
    pub soc_at_manoeuvre_sum: f64,
    /// Steps where power bound the acceleration.
    pub power_bound_steps: u32,
    /// Steps where tilt bound.
    pub tilt_bound_steps: u32,
    /// Sum of |predicted - load| over predicted steps (W).
    pub prediction_error_sum_w: f64,
    /// Steps with a prediction.
    pub predicted_steps: u32,
    /// Failed predictions.
    pub predictor_errors: u32,
    /// Avoidance QPs that could not be built.
    pub smoother_problem_errors: u32,
    /// Replans for a threat.
    pub threat_replans: u32,
    /// Threat replans where the energy gate bound.
    pub energy_gate_bound: u32,
    /// Threat replans where pre-charge changed the choice.
    pub precharge_changed_choice: u32,
}

impl Tally {
    /// Count `event`.
    pub fn record(&mut self, event: &MissionEvent<'_>) {
        match *event {
            MissionEvent::PlanOverLimit { .. } => self.infeasible_plans += 1,
            MissionEvent::SmootherFailed { .. } => self.smoother_failed += 1,
            MissionEvent::PlanAdopted {
                plan,
                starts_avoidance,
                capacitor_soc,
            } => {
                self.replans += 1;
                self.smoother_fallbacks += u32::from(plan.smoother_fell_back);
                self.predictor_errors += plan.predictor_errors;
                self.smoother_problem_errors += plan.smoother_problem_errors;
                if let Some(d) = &plan.decision {
                    self.threat_replans += 1;
                    self.energy_gate_bound += u32::from(d.energy_gate_bound());
                    self.precharge_changed_choice += u32::from(d.precharge_changed_choice());
                }
                if plan.smoother == Some(SmootherStatus::Solved) {
                    self.smoother_solved += 1;
                }
                if starts_avoidance {
                    self.avoidances += 1;
                    self.soc_at_manoeuvre_sum += capacitor_soc;
                    self.mode_clearance_sum_m += plan.mode.clearance_m;
                    self.mode_speed_sum_mps += plan.mode.speed_mps;
                    if plan.kind == PlanKind::AvoidFallback {
                        self.fallbacks += 1;
                    }
                }
                if plan.kind == PlanKind::SafeStop {
                    self.safe_stops += 1;
                }
            }
            MissionEvent::Controlled {
                binding,
                predicted_w,
                load_w,
            } => {
                match binding {
                    BindingLimit::Power => self.power_bound_steps += 1,
                    BindingLimit::Tilt => self.tilt_bound_steps += 1,
                    BindingLimit::None => {}
                }
                if predicted_w.is_finite() {
                    self.prediction_error_sum_w += (predicted_w - load_w).abs();
                    self.predicted_steps += 1;
                }
            }
            MissionEvent::NonFiniteState { .. }
            | MissionEvent::Released { .. }
            | MissionEvent::NonFiniteForce { .. }
            | MissionEvent::Collision { .. }
            | MissionEvent::EnergyDepleted { .. } => {}
        }
    }
}
