//! One mission: the loop of DESIGN.md section 3, from a validated scenario, a case
//! and a trial index to a [`MissionResult`].
//!
//! Seeds: trial `i` under master seed `m` takes `Seeds::new(m).trial(i)`, and every
//! stream (route, world entities, wind, lidar noise) is keyed from it
//! ([`crate::seeds`]), never from a thread or from how many draws came before, so the
//! normal and the AEPS case of a trial fly the same world and meet the same gusts.

use crate::fly::uav::UavModel;
use crate::plan::{Case, ObstacleTrack, Plan, PlanInput, PlanKind, Planner};
use crate::scenario::Scenario;
use crate::seeds::{Seeds, Stream};
use crate::sense::lidar::Lidar;
use crate::sense::tracker::{Tracker, TrackerConfig};
use crate::telemetry::{EventLevel, PowerFrame, StepFrame, TelemetryObserver, UavFrame};
use crate::world::route::PatrolRoute;
use crate::world::{EncounterCounter, ObstacleClass, ObstacleState, World};
use aeps_core::Vec3;
use aeps_core::bus::PowerBus;
use aeps_core::ems::{
    EnergyStrategy, PredictiveConfig, PredictiveStrategy, ProfileView, RuleBasedStrategy,
};
use aeps_core::metrics::{ComplexityAccumulator, MissionMetrics, PowerAccumulator};
use aeps_core::predictor::{OraclePredictor, PhysicsPredictor, PowerPredictor};
use aeps_core::wind::{TurbulentWind, WindField};
use serde::{Deserialize, Serialize};

/// Ablations of the AEPS case (DESIGN.md section 4; issue 7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Ablation {
    /// Full AEPS.
    #[default]
    None,
    /// AEPS without capacitor pre-charge.
    NoPrecharge,
    /// AEPS with the oracle predictor (true power, mission wind).
    Oracle,
    /// AEPS with the physics predictor instead of the learned one.
    PhysicsPredictor,
    /// AEPS without the uncertainty reserve.
    NoReserve,
}

impl Ablation {
    /// Every ablation, in documentation order.
    pub const ALL: [Ablation; 5] = [
        Ablation::None,
        Ablation::NoPrecharge,
        Ablation::Oracle,
        Ablation::PhysicsPredictor,
        Ablation::NoReserve,
    ];
    /// The one spelling of the ablation everywhere (command line, summary.json,
    /// trials.csv, tables): kebab-case, as serde writes it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Ablation::None => "none",
            Ablation::NoPrecharge => "no-precharge",
            Ablation::Oracle => "oracle",
            Ablation::PhysicsPredictor => "physics-predictor",
            Ablation::NoReserve => "no-reserve",
        }
    }
}

impl std::fmt::Display for Ablation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Ablation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ablation::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Ablation::ALL.iter().map(|a| a.name()).collect();
                format!("unknown ablation {s:?}: one of {}", names.join(", "))
            })
    }
}

/// How a mission ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Route completed without collision.
    Success,
    /// The hull touched something.
    Collision,
    /// The time limit passed.
    Timeout,
    /// The bus could not hold the UAV up.
    EnergyDepleted,
    /// NaN, infinity or an impossible state.
    NumericalFault,
}

impl Outcome {
    /// Lowercase name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Collision => "collision",
            Outcome::Timeout => "timeout",
            Outcome::EnergyDepleted => "energy_depleted",
            Outcome::NumericalFault => "numerical_fault",
        }
    }
}

/// Everything measured in one mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionResult {
    /// Case flown.
    pub case: Case,
    /// Trial index.
    pub trial: u64,
    /// Trial seed.
    pub seed: u64,
    /// Outcome.
    pub outcome: Outcome,
    /// Message for faults and collisions.
    pub detail: String,
    /// Mission duration (s).
    pub duration_s: f64,
    /// Route length (m).
    pub route_length_m: f64,
    /// Arc length of route completed (m).
    pub route_done_m: f64,
    /// Safety: minimum clearance (m), 0 after a collision.
    pub safety_min_m: f64,
    /// Minimum clearance to buildings (m).
    pub safety_static_m: f64,
    /// Minimum clearance to vehicles (m).
    pub safety_vehicle_m: f64,
    /// Minimum clearance to falling objects (m).
    pub safety_falling_m: f64,
    /// Minimum clearance to other UAVs (m).
    pub safety_uav_m: f64,
    /// Minimum clearance to the nearest dynamic obstacle (m).
    pub safety_dynamic_m: f64,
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
    /// Agility.
    pub agility: f64,
    /// Energy from fuel cell, battery, capacitor (J, net at the bus).
    pub energy_fuel_cell_j: f64,
    /// Battery energy (J).
    pub energy_battery_j: f64,
    /// Capacitor energy (J, net; negative when it ended fuller).
    pub energy_capacitor_j: f64,
    /// Hydrogen used (g).
    pub hydrogen_g: f64,
    /// Unmet energy (J).
    pub unmet_energy_j: f64,
    /// Time with load above P_max (s).
    pub time_above_p_max_s: f64,
    /// Mean capacitor SOC when an avoidance started (NaN if none).
    #[serde(deserialize_with = "f64_or_nan")]
    pub cap_soc_at_manoeuvre: f64,
    /// Capacitor SOC at the end.
    pub cap_soc_end: f64,
    /// Dynamic obstacles that came within lidar range.
    pub encounters: u32,
    /// Avoidance plans started.
    pub avoidances: u32,
    /// AEPS avoidances that fell back to the normal mode.
    pub fallbacks: u32,
    /// Replans.
    pub replans: u32,
    /// Mean clearance of the avoidance modes chosen (m; NaN if none).
    #[serde(deserialize_with = "f64_or_nan")]
    pub mode_clearance_mean_m: f64,
    /// Mean speed of the avoidance modes chosen (m/s; NaN if none).
    #[serde(deserialize_with = "f64_or_nan")]
    pub mode_speed_mean_mps: f64,
    /// Avoidance plans the QP smoother solved.
    pub smoother_solved: u32,
    /// Avoidance plans the smoother did not solve (the geometric plan was flown, or
    /// a safe stop when that was predicted to hit).
    pub smoother_failed: u32,
    /// Avoidance plans whose smoother solve fell back from the structured solver to
    /// Clarabel (it did not converge); they count in `smoother_solved` or
    /// `smoother_failed` by Clarabel's outcome.
    #[serde(default)]
    pub smoother_fallbacks: u32,
    /// Replans that fell back to the safe stop (brake and climb): the smoother failed
    /// and the geometric avoidance was predicted to hit.
    #[serde(default)]
    pub safe_stops: u32,
    /// Plans handed to the controller whose knot accelerations exceed their mode's
    /// acceleration limit (relative excess over 1e-5). Zero by construction (the
    /// governor, the QP's cone, the safe stop's bound); counted to prove it.
    #[serde(default)]
    pub infeasible_plans: u32,
    /// Steps where power bound the acceleration.
    pub power_bound_steps: u32,
    /// Steps where tilt bound.
    pub tilt_bound_steps: u32,
    /// Mean absolute error of the plan's predicted power against the flown power (W).
    #[serde(deserialize_with = "f64_or_nan")]
    pub predictor_mae_w: f64,
}

/// Deserialize an `f64` written as `null` (serde_json's NaN) back to NaN.
fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// What to fly: [`MissionSpec::new`], then the optional settings.
#[derive(Clone, Copy)]
pub struct MissionSpec<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The seed tree (default: the scenario's master seed).
    pub seeds: Seeds,
    /// Which case.
    pub case: Case,
    /// Trial index.
    pub trial: u64,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// The learned predictor for the AEPS case (None: physics predictor).
    pub predictor: Option<&'a dyn PowerPredictor>,
    /// Inject a NaN into the state at this time (s), for fault tests.
    pub inject_fault_at_s: Option<f64>,
}

impl<'a> MissionSpec<'a> {
    /// Trial `trial` of `case` in `scenario`, under the scenario's master seed, with
    /// no ablation, the physics predictor and no injected fault.
    #[must_use]
    pub fn new(scenario: &'a Scenario, case: Case, trial: u64) -> Self {
        MissionSpec {
            scenario,
            seeds: Seeds::new(scenario.master_seed),
            case,
            trial,
            ablation: Ablation::None,
            predictor: None,
            inject_fault_at_s: None,
        }
    }
    /// Under another master seed's tree.
    #[must_use]
    pub fn seeds(mut self, seeds: Seeds) -> Self {
        self.seeds = seeds;
        self
    }
    /// With an AEPS ablation.
    #[must_use]
    pub fn ablation(mut self, ablation: Ablation) -> Self {
        self.ablation = ablation;
        self
    }
    /// With a learned predictor for the AEPS case.
    #[must_use]
    pub fn predictor(mut self, predictor: Option<&'a dyn PowerPredictor>) -> Self {
        self.predictor = predictor;
        self
    }
    /// With a NaN injected into the UAV state from `t_s` on (fault tests).
    #[must_use]
    pub fn inject_fault_at(mut self, t_s: f64) -> Self {
        self.inject_fault_at_s = Some(t_s);
        self
    }
}

enum Strategy {
    Rule(RuleBasedStrategy),
    Predictive(PredictiveStrategy),
}

impl Strategy {
    fn get(&mut self) -> &mut dyn EnergyStrategy {
        match self {
            Strategy::Rule(s) => s,
            Strategy::Predictive(s) => s,
        }
    }
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::from_array(a)
}

/// A mission in progress; [`Mission::run`] flies it to the end.
pub struct Mission;

impl Mission {
    /// Fly a mission, reporting to `obs`. Errors only for an unbuildable world (bad
    /// scenario input that validation could not see); a mission that goes wrong ends
    /// with an [`Outcome`].
    pub fn run(
        spec: &MissionSpec<'_>,
        obs: &mut dyn TelemetryObserver,
    ) -> Result<MissionResult, crate::Error> {
        let sc = spec.scenario;
        let seeds = spec.seeds.trial(spec.trial);
        let seed = seeds.seed();
        let route = PatrolRoute::along_streets(
            &sc.world,
            sc.route.length_m,
            sc.route.altitude_m,
            seeds.stage(Stream::Route),
        )?;
        let mut world = World::generate(&sc.world, &route, seeds.stage(Stream::World))?;
        let uav_cfg = sc.airframe;
        let mut uav = UavModel::new(uav_cfg);
        let start = route.waypoints[0];
        let h = world.insert_uav(uav.mass_kg(), uav_cfg.half_extents_m(), start)?;
        let hull_radius = v3(uav_cfg.half_extents_m()).norm();
        let wind = TurbulentWind::new(&sc.wind, seeds.stage(Stream::Wind))?;
        let mut bus = PowerBus::new(&sc.power)?;
        let budget = *sc.budget();
        let p_max = budget.p_max_w;
        let mut strategy = match spec.case {
            Case::Normal => Strategy::Rule(RuleBasedStrategy::new(sc.ems.rule_based)),
            Case::Aeps => {
                let mut c: PredictiveConfig = sc.ems.predictive;
                match spec.ablation {
                    Ablation::NoPrecharge => c.precharge = false,
                    Ablation::NoReserve => c.reserve_sigma = 0.0,
                    _ => {}
                }
                Strategy::Predictive(PredictiveStrategy::new(c))
            }
        };
        let physics = PhysicsPredictor::new(*uav.model());
        let oracle = OraclePredictor::new(*uav.model(), wind);
        let predictor: &dyn PowerPredictor = match (spec.ablation, spec.predictor) {
            (Ablation::Oracle, _) => &oracle,
            (Ablation::PhysicsPredictor, _) | (_, None) => &physics,
            (_, Some(p)) => p,
        };
        let use_predictor = spec.case == Case::Aeps;
        let mut planner = Planner::new(
            sc.planner,
            spec.case,
            route.clone(),
            *uav.model(),
            &budget,
            sc.route.altitude_m,
        )?;
        let mut lidar = Lidar::new(sc.lidar.clone())?;
        let mut tracker = Tracker::new(TrackerConfig::default())?;
        let mut encounters = EncounterCounter::new();
        let lidar_seed = seeds.stage(Stream::Lidar);

        let statics: Vec<ObstacleState> = world
            .obstacles()
            .filter(|o| o.class == ObstacleClass::Building)
            .collect();
        obs.on_static_scene(&statics);
        let mut dynamic: Vec<ObstacleState> = Vec::new();

        let dt = sc.simulation.dt_s;
        let steps_per = |hz: f64| ((1.0 / (hz * dt)).round() as u64).max(1);
        let lidar_every = steps_per(sc.lidar.rate_hz);
        let lidar_log_every = steps_per(sc.simulation.lidar_log_hz);
        let frame_every = steps_per(sc.simulation.telemetry_hz);
        let replan_every = steps_per(sc.planner.replan_hz);
        let max_steps = (sc.simulation.time_limit_s / dt).ceil() as u64;

        let mut complexity = ComplexityAccumulator::new(sc.metrics.complexity);
        let mut power = PowerAccumulator::default();
        let mut safety = [f64::INFINITY; 5];
        let mut outcome = Outcome::Timeout;
        let mut detail = String::new();
        let mut plan: Option<Plan> = None;
        let mut tracks: Vec<ObstacleTrack> = Vec::new();
        let mut known_moving: Vec<u32> = Vec::new();
        let (mut replans, mut avoidances, mut fallbacks) = (0u32, 0u32, 0u32);
        let mut safe_stops = 0u32;
        let mut qp_fallbacks = 0u32;
        let mut infeasible_plans = 0u32;
        let (mut qp_ok, mut qp_failed) = (0u32, 0u32);
        let (mut mode_c, mut mode_v) = (0.0, 0.0);
        let (mut soc_at, mut n_soc) = (0.0, 0u32);
        let (mut power_bound, mut tilt_bound) = (0u32, 0u32);
        let (mut pred_err, mut n_pred) = (0.0, 0u32);
        let mut arc = 0.0f64;
        let mut t = 0.0;
        let mut steps_done = 0u64;
        let mut times: Vec<f64> = Vec::new();
        let mut depleted_s = 0.0;

        for step in 0..max_steps {
            t = step as f64 * dt;
            let p = v3(world.uav_position(h)?);
            let mut v = v3(world.uav_velocity(h)?);
            if spec.inject_fault_at_s.is_some_and(|tf| t >= tf) {
                v.x = f64::NAN;
            }
            if !(p.is_finite() && v.is_finite()) {
                outcome = Outcome::NumericalFault;
                detail = format!(
                    "non-finite UAV state at t = {t:.2} s (position {p:?}, velocity {v:?})"
                );
                obs.on_event(t, EventLevel::Error, &detail);
                break;
            }
            let w = wind.wind_at(t, p);
            // Sensing.
            let mut new_threat = false;
            if step % lidar_every == 0 {
                let yaw = v.y.atan2(v.x);
                lidar.scan(
                    &world,
                    p.to_array(),
                    if v.horizontal_norm() > 0.5 { yaw } else { 0.0 },
                    step / lidar_every,
                    lidar_seed,
                );
                tracker.update_seen_from(t, p.to_array(), lidar.points_world())?;
                encounters.observe(&world, p.to_array(), sc.lidar.range_m);
                tracks.clear();
                for tr in tracker.tracks() {
                    let vel = v3(tr.velocity);
                    if tr.hits >= 2 && vel.norm() >= sc.planner.static_speed_mps {
                        tracks.push(ObstacleTrack {
                            id: u64::from(tr.id),
                            position: v3(tr.position),
                            velocity: vel,
                            half_extents: v3(tr.half_extents),
                        });
                        if !known_moving.contains(&tr.id) {
                            known_moving.push(tr.id);
                            new_threat = true;
                        }
                    }
                }
                if step % lidar_log_every == 0 {
                    obs.on_lidar(t, p.to_array(), lidar.points_world());
                }
            }
            // Planning.
            if plan.is_none() || step % replan_every == 0 || new_threat {
                let st = bus.state(dt);
                let input = PlanInput {
                    t_s: t,
                    position: p,
                    velocity: v,
                    // The feedforward being flown: plans stay continuous.
                    acceleration: plan
                        .as_ref()
                        .and_then(|c| crate::plan::trajectory::sample_trajectory(&c.knots, t))
                        .map_or(Vec3::ZERO, |r| r.acceleration),
                    route_arc_m: arc,
                    tracks: &tracks,
                    bus: st,
                    hull_radius_m: hull_radius,
                };
                let pred = if use_predictor { Some(predictor) } else { None };
                let new_plan = planner.plan(&input, pred, strategy.get());
                replans += 1;
                // Contract: the plan is dynamically feasible for the acceleration its
                // mode was planned with (the QP's cone is applied at >= 0.5 m/s^2).
                let limit = new_plan.mode.accel_limit_mps2.max(0.5);
                if crate::plan::accel_excess(&new_plan.knots, limit) > 1e-5 {
                    infeasible_plans += 1;
                    obs.on_event(
                        t,
                        EventLevel::Warning,
                        &format!("plan asks for more than its {limit:.2} m/s^2 acceleration limit"),
                    );
                }
                qp_fallbacks += u32::from(new_plan.smoother_fell_back);
                match new_plan.smoother {
                    Some(crate::plan::smoother::SmootherStatus::Solved) => qp_ok += 1,
                    Some(status) => {
                        qp_failed += 1;
                        obs.on_event(
                            t,
                            EventLevel::Warning,
                            &if new_plan.kind == PlanKind::SafeStop {
                                format!(
                                    "smoother {status:?} and the geometric avoidance is predicted to hit: safe stop (brake and climb)"
                                )
                            } else {
                                format!("smoother {status:?}: flying the geometric avoidance")
                            },
                        );
                    }
                    None => {}
                }
                let was_avoiding = plan.as_ref().is_some_and(|p| p.kind != PlanKind::Patrol);
                if new_plan.kind != PlanKind::Patrol && !was_avoiding {
                    avoidances += 1;
                    soc_at += bus.capacitor().soc();
                    n_soc += 1;
                    mode_c += new_plan.mode.clearance_m;
                    mode_v += new_plan.mode.speed_mps;
                    if new_plan.kind == PlanKind::AvoidFallback {
                        fallbacks += 1;
                    }
                }
                if new_plan.kind == PlanKind::SafeStop {
                    safe_stops += 1;
                    obs.on_event(t, EventLevel::Info, &format!(
                        "avoidance of track {} in {:.2} s: clearance {:.1} m, speed {:.1} m/s, accel limit {:.1} m/s^2 ({:?}, {} candidates)",
                        new_plan.threat.unwrap_or(0), new_plan.time_to_conflict_s, new_plan.mode.clearance_m, new_plan.mode.speed_mps, new_plan.mode.accel_limit_mps2, new_plan.kind, new_plan.candidates
                    ));
                }
                if use_predictor && !new_plan.predicted.is_empty() {
                    times.clear();
                    times.extend(new_plan.knots.iter().map(|k| k.t_s));
                    strategy.get().set_prediction(
                        &st,
                        &ProfileView {
                            t_s: &times,
                            estimates: &new_plan.predicted,
                        },
                    );
                }
                obs.on_plan(t, &new_plan.knots, new_plan.kind.name());
                plan = Some(new_plan);
            }
            let Some(current) = plan.as_ref() else { break };
            // Control through the power limit.
            let Some(a_cmd) = uav.track_plan(&current.knots, t, p, v) else {
                break;
            };
            let available = bus.state(dt).bus_max_w();
            let demand = uav.demand(a_cmd, v, w, available, dt);
            match demand.binding {
                crate::fly::uav::BindingLimit::Power => power_bound += 1,
                crate::fly::uav::BindingLimit::Tilt => tilt_bound += 1,
                crate::fly::uav::BindingLimit::None => {}
            }
            let bstep = bus.step(demand.load_w, dt, strategy.get());
            let thrust = uav.thrust_for_delivered(&demand, bstep.to_load_w, v, w);
            let force = uav.force_n(thrust, v, w);
            if !force.is_finite() {
                outcome = Outcome::NumericalFault;
                detail = format!("non-finite thrust force at t = {t:.2} s");
                obs.on_event(t, EventLevel::Error, &detail);
                break;
            }
            world.set_uav_force(h, force.to_array())?;
            let yaw = if v.horizontal_norm() > 0.5 {
                v.y.atan2(v.x)
            } else {
                0.0
            };
            let q = uav.orientation(yaw);
            world.set_uav_rotation(h, q)?;
            // Prediction error: the plan's predicted power for now against the load.
            let predicted_now = if current.predicted.is_empty() {
                f64::NAN
            } else {
                let k = current
                    .knots
                    .partition_point(|k| k.t_s <= t)
                    .saturating_sub(1)
                    .min(current.predicted.len() - 1);
                current.predicted[k].mean_w
            };
            if predicted_now.is_finite() {
                pred_err += (predicted_now - bstep.load_w).abs();
                n_pred += 1;
            }
            power.push(&bstep, p_max, dt);
            if step % frame_every == 0 {
                dynamic.clear();
                dynamic.extend(
                    world
                        .obstacles()
                        .filter(|o| o.class != ObstacleClass::Building),
                );
                let frame = StepFrame {
                    t_s: t,
                    uav: UavFrame {
                        position: p.to_array(),
                        velocity: v.to_array(),
                        rotation: q,
                        thrust_n: thrust,
                        commanded_accel: demand.accel.to_array(),
                        binding: demand.binding,
                        wind: w.to_array(),
                    },
                    power: PowerFrame {
                        load_w: bstep.load_w,
                        fuel_cell_w: bstep.fuel_cell_w,
                        battery_w: bstep.battery_w,
                        capacitor_w: bstep.capacitor_w,
                        unmet_w: bstep.unmet_w,
                        battery_soc: bus.battery().soc(),
                        capacitor_soc: bus.capacitor().soc(),
                        capacitor_energy_j: bus.capacitor().energy_j(),
                        precharge_target_j: strategy.get().precharge_target_j(),
                        hydrogen_used_g: bus.fuel_cell().hydrogen_used_g(),
                        predicted_w: predicted_now,
                    },
                    obstacles: &dynamic,
                };
                obs.on_frame(&frame);
            }
            world.step(t, dt)?;
            steps_done = step + 1;
            for ev in world.events() {
                if let crate::world::WorldEvent::Released { id, t_s } = ev {
                    obs.on_event(
                        *t_s,
                        EventLevel::Info,
                        &format!("falling object {id} released"),
                    );
                }
            }
            // Metrics and end conditions.
            let p1 = v3(world.uav_position(h)?);
            let v1 = v3(world.uav_velocity(h)?);
            complexity.push(p1, v1.norm());
            let c = world.clearance(h)?;
            for (s, cur) in safety.iter_mut().zip(c.per_class) {
                *s = s.min(cur);
            }
            arc = arc.max(route.closest_arc_m(p1.to_array()).min(arc + 5.0));
            if c.min_m <= 0.0 || world.uav_in_contact(h)? {
                outcome = Outcome::Collision;
                let what = ["ground", "building", "vehicle", "falling object", "UAV"];
                let k = (0..5)
                    .min_by(|a, b| c.per_class[*a].total_cmp(&c.per_class[*b]))
                    .unwrap_or(0);
                detail = format!("collision with {} at t = {:.2} s", what[k], t + dt);
                obs.on_event(t + dt, EventLevel::Error, &detail);
                safety = safety.map(|s| s.min(0.0));
                break;
            }
            if bstep.unmet_w > 1.0 && bus.battery().soc() <= 1e-6 {
                depleted_s += dt;
                if depleted_s > 1.0 {
                    outcome = Outcome::EnergyDepleted;
                    detail = format!("battery empty and load unmet at t = {:.2} s", t + dt);
                    break;
                }
            }
            if arc >= route.length_m() - 1.0 && v1.norm() < 1.0 {
                outcome = Outcome::Success;
                break;
            }
        }
        let duration = if steps_done > 0 {
            steps_done as f64 * dt
        } else {
            t
        };
        let stats = complexity.stats();
        let safety_min = safety
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .max(0.0);
        let metrics =
            MissionMetrics::from_parts(safety_min, &stats, &power, &sc.metrics.agility, &budget);
        let nan_if = |n: u32, s: f64| if n > 0 { s / f64::from(n) } else { f64::NAN };
        let fin = |x: f64| if x.is_finite() { x } else { -1.0 };
        Ok(MissionResult {
            case: spec.case,
            trial: spec.trial,
            seed,
            outcome,
            detail,
            duration_s: duration,
            route_length_m: route.length_m(),
            route_done_m: arc,
            safety_min_m: metrics.safety_min_m,
            safety_static_m: fin(safety[1]),
            safety_vehicle_m: fin(safety[2]),
            safety_falling_m: fin(safety[3]),
            safety_uav_m: fin(safety[4]),
            safety_dynamic_m: fin(safety[2].min(safety[3]).min(safety[4])),
            curvature_mean_per_m: metrics.curvature_mean_per_m,
            curvature_var: metrics.curvature_var,
            curvature_max_per_m: metrics.curvature_max_per_m,
            power_mean_w: metrics.power_mean_w,
            power_peak_w: metrics.power_peak_w,
            agility: metrics.agility,
            energy_fuel_cell_j: power.source_energy_j[0],
            energy_battery_j: power.source_energy_j[1],
            energy_capacitor_j: power.source_energy_j[2],
            hydrogen_g: bus.fuel_cell().hydrogen_used_g(),
            unmet_energy_j: power.unmet_energy_j,
            time_above_p_max_s: power.time_above_p_max_s,
            cap_soc_at_manoeuvre: nan_if(n_soc, soc_at),
            cap_soc_end: bus.capacitor().soc(),
            encounters: encounters.count() as u32,
            avoidances,
            fallbacks,
            replans,
            mode_clearance_mean_m: nan_if(n_soc, mode_c),
            mode_speed_mean_mps: nan_if(n_soc, mode_v),
            smoother_solved: qp_ok,
            smoother_failed: qp_failed,
            smoother_fallbacks: qp_fallbacks,
            safe_stops,
            infeasible_plans,
            power_bound_steps: power_bound,
            tilt_bound_steps: tilt_bound,
            predictor_mae_w: nan_if(n_pred, pred_err),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ablation_has_one_spelling() {
        for a in Ablation::ALL {
            let serde = serde_json::to_value(a).unwrap();
            assert_eq!(serde.as_str(), Some(a.name()), "serde and name agree");
            assert_eq!(a.to_string(), a.name());
            assert_eq!(a.name().parse::<Ablation>(), Ok(a));
        }
        let e = "NoPrecharge".parse::<Ablation>().unwrap_err();
        assert!(e.contains("no-precharge"), "{e}");
    }
}
