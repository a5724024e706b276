//! One mission: the loop of DESIGN.md section 3, from a validated scenario, a case
//! and a trial index to a [`MissionResult`], as a pipeline you can step.
//!
//! ```text
//! Mission::new(spec)                      build the world, the UAV, the bus, the planner
//! loop Mission::step(obs) -> Option<Outcome>, every dt:
//!   sense     Perception::sense           lidar scan, tracker, moving tracks (at the lidar rate)
//!   plan      Planner::plan               a Plan on a schedule or a new threat; the EMS hears its prediction
//!   fly       FlightStep::along           command -> power limit -> bus -> thrust -> force
//!   world     World::step                 rapier; releases, clearance, collision
//!   measure   metrics and end conditions  (every stage reports MissionEvents to the Tally and telemetry)
//! Mission::finish() -> MissionResult
//! ```
//!
//! [`Mission::run`] does all of it. An external host (a hardware-in-the-loop rig, a
//! robotics runtime) can step a mission itself and read it between steps.
//!
//! Seeds: trial `i` under master seed `m` takes `Seeds::new(m).trial(i)`, and every
//! stream (route, world entities, wind, lidar noise) is keyed from it
//! ([`crate::seeds`]), never from a thread or from how many draws came before, so the
//! normal and the AEPS case of a trial fly the same world and meet the same gusts.

mod decisions;
mod encounters;
mod misses;
mod result;
mod spec;
mod strategy;
mod tally;

pub use crate::plan::{Ablation, Case, Variant};
pub use decisions::DecisionRecord;
pub use encounters::{EncounterRecord, SAMPLE_DT_S as ENCOUNTER_SAMPLE_DT_S};
pub use misses::{ASSOCIATION_GATE_M, MISS_WARNING_S, PlannerMiss};
pub use result::{MissionResult, Outcome};
pub use spec::MissionSpec;
pub use tally::{MissionEvent, Tally};

use crate::Error;
use crate::fly::FlightStep;
use crate::fly::uav::UavModel;
use crate::plan::{Plan, PlanInput, PlanKind, Planner};
use crate::seeds::Stream;
use crate::sense::perception::Perception;
use crate::sense::tracker::TrackerConfig;
use crate::telemetry::{PowerFrame, StepFrame, TelemetryObserver, UavFrame};
use crate::world::route::PatrolRoute;
use crate::world::{EncounterCounter, ObstacleClass, ObstacleState, UavHandle, World};
use aeps_core::Vec3;
use aeps_core::bus::{PowerBudget, PowerBus};
use aeps_core::ems::ProfileView;
use aeps_core::metrics::{ComplexityAccumulator, PowerAccumulator};
use aeps_core::predictor::{OraclePredictor, PhysicsPredictor, PowerPredictor};
use aeps_core::propulsion::AnyPowerModel;
use aeps_core::wind::{TurbulentWind, WindField};
use decisions::{AtDecision, DecisionLog};
use encounters::{EncounterLog, EncounterRule};
use misses::MissLog;
use strategy::Strategy;

/// A predicting case's predictor: the learned one handed in (else physics), the
/// physics one for `aeps:physics`, the oracle for `oracle`.
struct Predictors<'a> {
    physics: PhysicsPredictor<AnyPowerModel>,
    oracle: OraclePredictor<AnyPowerModel, TurbulentWind>,
    learned: Option<&'a dyn PowerPredictor>,
    case: Case,
}

impl Predictors<'_> {
    fn get(&self) -> &dyn PowerPredictor {
        match (self.case, self.learned) {
            (Case::Oracle, _) => &self.oracle,
            (Case::Aeps(Variant::Physics), _) | (_, None) => &self.physics,
            (_, Some(p)) => p,
        }
    }
}

/// Steps between events of a rate (Hz) at the physics step, at least 1.
#[derive(Clone, Copy, Debug)]
struct Rates {
    dt_s: f64,
    lidar: u64,
    lidar_log: u64,
    frame: u64,
    replan: u64,
    max_steps: u64,
}

impl Rates {
    fn of(sc: &crate::scenario::Scenario) -> Self {
        let dt = sc.simulation.dt_s;
        let every = |hz: f64| ((1.0 / (hz * dt)).round() as u64).max(1);
        Rates {
            dt_s: dt,
            lidar: every(sc.lidar.rate_hz),
            lidar_log: every(sc.simulation.lidar_log_hz),
            frame: every(sc.simulation.telemetry_hz),
            replan: every(sc.planner.replan_hz),
            max_steps: (sc.simulation.time_limit_s / dt).ceil() as u64,
        }
    }
}

/// What the metrics accumulate while the mission flies.
struct Measures {
    complexity: ComplexityAccumulator,
    power: PowerAccumulator,
    /// Minimum clearance per class (ground, building, vehicle, falling object, UAV).
    safety: [f64; 5],
    encounters: EncounterCounter,
    route_arc_m: f64,
    depleted_s: f64,
    /// Energy lost in the converters and the sources' internal resistance (J).
    losses_j: f64,
}

/// A mission in progress: [`Mission::new`], [`Mission::step`] until it returns an
/// outcome, then [`Mission::finish`]; or [`Mission::run`].
pub struct Mission<'a> {
    spec: MissionSpec<'a>,
    trial_seed: u64,
    rates: Rates,
    budget: PowerBudget,
    route: PatrolRoute,
    world: World,
    uav_handle: UavHandle,
    uav: UavModel,
    hull_radius_m: f64,
    wind: TurbulentWind,
    bus: PowerBus,
    strategy: Strategy,
    predictors: Predictors<'a>,
    planner: Planner,
    perception: Perception,
    plan: Option<Plan>,
    dynamic: Vec<ObstacleState>,
    measures: Measures,
    tally: Tally,
    decisions: DecisionLog,
    /// Tracks associated with obstacles, for planner misses (metrics only).
    misses: MissLog,
    /// The collision that ended the mission, if it was a planner miss.
    planner_miss: Option<misses::PlannerMiss>,
    /// Every obstacle that threatened the route (ground truth, metrics only).
    encounter_log: EncounterLog,
    /// The moving obstacles' distances from the UAV after the last world step
    /// (metrics only; one pass serves the decision and encounter records).
    near: Vec<(u32, ObstacleClass, f64)>,
    /// Steps begun (the next step's index).
    step: u64,
    /// Steps whose world step completed.
    steps_done: u64,
    t_s: f64,
    started: bool,
    end: Option<(Outcome, String)>,
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::from_array(a)
}

fn yaw_of(v: Vec3) -> f64 {
    if v.horizontal_norm() > 0.5 {
        v.y.atan2(v.x)
    } else {
        0.0
    }
}

impl<'a> Mission<'a> {
    /// Build everything `spec` flies: route, world, UAV, wind, bus, strategy,
    /// predictor, planner and sensors, each from its own seed.
    ///
    /// # Errors
    ///
    /// Only for an unbuildable world (bad scenario input that validation could not
    /// see); a mission that goes wrong ends with an [`Outcome`].
    pub fn new(spec: MissionSpec<'a>) -> Result<Self, Error> {
        let sc = spec.scenario;
        let seeds = spec.seeds.trial(spec.trial);
        let route = PatrolRoute::along_streets(
            &sc.world,
            sc.route.length_m,
            sc.route.altitude_m,
            seeds.stage(Stream::Route),
        )?;
        let mut world = World::generate(&sc.world, &route, seeds.stage(Stream::World))?;
        let uav = UavModel::new(*sc.flown_airframe())?;
        let uav_handle = world.insert_uav(
            uav.mass_kg(),
            sc.airframe.half_extents_m(),
            route.waypoints[0],
        )?;
        let wind = TurbulentWind::new(&sc.wind, seeds.stage(Stream::Wind))?;
        // The bus runs on the mission's clock, which starts at 0.
        let bus = PowerBus::new(&sc.power, 0.0).map_err(|e| Error::core_in("power", e))?;
        let budget = *sc.budget();
        let physics = PhysicsPredictor::new(*uav.model());
        let predictors = Predictors {
            physics,
            oracle: OraclePredictor::with_error_of(*uav.model(), wind, &physics),
            learned: spec.predictor,
            case: spec.case,
        };
        let mut planner = Planner::new(
            sc.planner,
            spec.case,
            route.clone(),
            *uav.model(),
            &sc.power,
            sc.route.altitude_m,
        )?;
        // The community's building map is known to the UAV (never the moving
        // obstacles): avoidances keep out of buildings.
        planner.set_building_map(world.building_map());
        let mut perception = Perception::new(
            sc.lidar.clone(),
            TrackerConfig::default(),
            seeds.stage(Stream::Lidar),
            sc.planner.static_speed_mps,
            sc.planner.parked_object_policy,
        )?;
        if let Some(up) = &sc.upward_lidar {
            perception =
                perception.with_upward_lidar(up.clone(), seeds.stage(Stream::UpwardLidar))?;
        }
        let hull_radius_m = v3(sc.airframe.half_extents_m()).norm();
        let encounter_log = EncounterLog::new(EncounterRule {
            clearance_m: sc.planner.largest_clearance_m(),
            hull_m: hull_radius_m,
            horizon_s: sc.planner.horizon_s(),
            cruise_mps: sc.planner.cruise_speed_mps,
            range_m: sc.lidar.range_m,
        });
        Ok(Mission {
            trial_seed: seeds.seed(),
            rates: Rates::of(sc),
            budget,
            hull_radius_m,
            strategy: Strategy::for_case(spec.case, &sc.ems, &budget)?,
            measures: Measures {
                complexity: ComplexityAccumulator::new(sc.metrics.complexity)
                    .map_err(|e| Error::core_in("metrics.complexity", e))?,
                power: PowerAccumulator::default(),
                safety: [f64::INFINITY; 5],
                encounters: EncounterCounter::new(),
                route_arc_m: 0.0,
                depleted_s: 0.0,
                losses_j: 0.0,
            },
            spec,
            route,
            world,
            uav_handle,
            uav,
            wind,
            bus,
            predictors,
            planner,
            perception,
            plan: None,
            dynamic: Vec::new(),
            tally: Tally::default(),
            decisions: DecisionLog::default(),
            misses: MissLog::default(),
            planner_miss: None,
            encounter_log,
            near: Vec::new(),
            step: 0,
            steps_done: 0,
            t_s: 0.0,
            started: false,
            end: None,
        })
    }

    /// Fly a mission to its end, reporting to `obs`.
    ///
    /// # Errors
    ///
    /// As [`Mission::new`] and [`Mission::step`].
    pub fn run(
        spec: &MissionSpec<'_>,
        obs: &mut dyn TelemetryObserver,
    ) -> Result<MissionResult, Error> {
        let mut mission = Mission::new(*spec)?;
        while mission.step(obs)?.is_none() {}
        Ok(mission.finish())
    }

    /// The world as it is now.
    #[must_use]
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The plan being flown, if any.
    #[must_use]
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }
    /// The power bus.
    #[must_use]
    pub fn bus(&self) -> &PowerBus {
        &self.bus
    }
    /// The counters so far.
    #[must_use]
    pub fn tally(&self) -> &Tally {
        &self.tally
    }
    /// The handle of the mission's UAV in its world.
    #[must_use]
    pub fn uav_handle(&self) -> UavHandle {
        self.uav_handle
    }
    /// The world, to script an encounter before the first step (tests, scripted
    /// scenes): what is added is seen by the lidar like any obstacle.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }
    /// Simulation time of the step last begun (s).
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Count an event and log it.
    fn report(&mut self, obs: &mut dyn TelemetryObserver, t_s: f64, event: &MissionEvent<'_>) {
        self.tally.record(event);
        if event.is_logged()
            && let Some((level, message)) = event.message()
        {
            obs.on_event(t_s, level, &message);
        }
    }

    /// End the mission with `outcome`; the event's message is the result's detail.
    fn end_with(
        &mut self,
        obs: &mut dyn TelemetryObserver,
        t_s: f64,
        outcome: Outcome,
        event: &MissionEvent<'_>,
    ) -> Option<Outcome> {
        let detail = event.message().map(|(_, m)| m).unwrap_or_default();
        self.report(obs, t_s, event);
        self.end = Some((outcome, detail));
        Some(outcome)
    }

    /// One physics step of `dt`: sense, plan, fly, step the world, measure. Returns
    /// the outcome once the mission has ended (and again on every later call).
    ///
    /// # Errors
    ///
    /// Only for a world that refuses its own UAV handle (a bug, not a mission event).
    pub fn step(&mut self, obs: &mut dyn TelemetryObserver) -> Result<Option<Outcome>, Error> {
        if let Some((outcome, _)) = &self.end {
            return Ok(Some(*outcome));
        }
        if !self.started {
            self.started = true;
            let statics: Vec<ObstacleState> = self
                .world
                .obstacles()
                .filter(|o| o.class == ObstacleClass::Building)
                .collect();
            obs.on_static_scene(&statics);
        }
        if self.step >= self.rates.max_steps {
            self.end = Some((Outcome::Timeout, String::new()));
            return Ok(Some(Outcome::Timeout));
        }
        let step = self.step;
        self.step += 1;
        let dt = self.rates.dt_s;
        let t = step as f64 * dt;
        self.t_s = t;
        let h = self.uav_handle;
        let p = v3(self.world.uav_position(h)?);
        let mut v = v3(self.world.uav_velocity(h)?);
        if self.spec.inject_fault_at_s.is_some_and(|tf| t >= tf) {
            v.x = f64::NAN;
        }
        if !(p.is_finite() && v.is_finite()) {
            let event = MissionEvent::NonFiniteState {
                t_s: t,
                position: p,
                velocity: v,
            };
            return Ok(self.end_with(obs, t, Outcome::NumericalFault, &event));
        }
        let w = self.wind.wind_at(t, p);
        let new_threat = self.sense(obs, step, t, p, v)?;
        if self.plan.is_none() || step.is_multiple_of(self.rates.replan) || new_threat {
            self.replan(obs, t, p, v);
        }
        let capacitor_before_j = self.bus.capacitor().energy_j();
        let Some(flight) = self.fly(t, p, v, w)? else {
            // No plan to fly (cannot happen after a replan): the mission stops here.
            self.end = Some((Outcome::Timeout, String::new()));
            return Ok(Some(Outcome::Timeout));
        };
        if !flight.force_n.is_finite() {
            let event = MissionEvent::NonFiniteForce { t_s: t };
            return Ok(self.end_with(obs, t, Outcome::NumericalFault, &event));
        }
        self.world.set_uav_force(h, flight.force_n.to_array())?;
        let q = self.uav.orientation(yaw_of(v));
        self.world.set_uav_rotation(h, q)?;
        let predicted_w = self.predicted_now(t);
        let event = MissionEvent::Controlled {
            binding: flight.demand.binding,
            predicted_w,
            load_w: flight.power.load_w,
        };
        self.report(obs, t, &event);
        self.measures
            .power
            .push(&flight.power, self.budget.p_max_w, dt);
        self.measures.losses_j += (flight.power.converter_loss_w + flight.power.source_loss_w) * dt;
        if step.is_multiple_of(self.rates.frame) {
            self.frame(obs, t, p, v, q, w, &flight, predicted_w);
        }
        self.world.step(t, dt)?;
        self.steps_done = step + 1;
        self.measure(obs, t, &flight, capacitor_before_j)
    }

    /// The sensing stage, at the lidar rate: returns whether a new threat appeared.
    fn sense(
        &mut self,
        obs: &mut dyn TelemetryObserver,
        step: u64,
        t: f64,
        p: Vec3,
        v: Vec3,
    ) -> Result<bool, Error> {
        if !step.is_multiple_of(self.rates.lidar) {
            return Ok(false);
        }
        let new_threat = self
            .perception
            .sense(&self.world, t, step / self.rates.lidar, p, v)?;
        self.misses
            .seen(&self.world, self.perception.tracker().tracks(), t);
        self.measures.encounters.observe(
            &self.world,
            p.to_array(),
            self.spec.scenario.lidar.range_m,
        );
        if step.is_multiple_of(self.rates.lidar_log) {
            obs.on_lidar(t, p.to_array(), self.perception.points_world());
        }
        Ok(new_threat)
    }

    /// The planning stage: a new plan from the current state, its events, and the
    /// strategy told of its predicted power (AEPS case).
    fn replan(&mut self, obs: &mut dyn TelemetryObserver, t: f64, p: Vec3, v: Vec3) {
        let dt = self.rates.dt_s;
        let st = self.bus.state(dt);
        let input = PlanInput {
            t_s: t,
            position: p,
            velocity: v,
            // The feedforward being flown: plans stay continuous.
            acceleration: self
                .plan
                .as_ref()
                .and_then(|c| crate::plan::trajectory::sample_trajectory(&c.knots, t))
                .map_or(Vec3::ZERO, |r| r.acceleration),
            route_arc_m: self.measures.route_arc_m,
            tracks: self.perception.tracks(),
            bus: st,
            hull_radius_m: self.hull_radius_m,
        };
        let use_predictor = self.spec.case.predicts();
        let pred = use_predictor.then(|| self.predictors.get());
        let plan = self.planner.plan(&input, pred, self.strategy.get());
        // Contract: the plan is dynamically feasible for the acceleration its mode
        // was planned with (the QP's cone is applied at >= 0.5 m/s^2).
        let limit = plan.mode.accel_limit_mps2.max(0.5);
        if crate::plan::accel_excess(&plan.knots, limit) > 1e-5 {
            self.report(obs, t, &MissionEvent::PlanOverLimit { limit_mps2: limit });
        }
        if let Some(status) = plan.smoother
            && status != crate::plan::smoother::SmootherStatus::Solved
        {
            let event = MissionEvent::SmootherFailed {
                status,
                safe_stop: plan.kind == PlanKind::SafeStop,
            };
            self.report(obs, t, &event);
        }
        let was_avoiding = self
            .plan
            .as_ref()
            .is_some_and(|c| c.kind != PlanKind::Patrol);
        let event = MissionEvent::PlanAdopted {
            plan: &plan,
            starts_avoidance: plan.kind != PlanKind::Patrol && !was_avoiding,
            capacitor_soc: self.bus.capacitor().soc(),
        };
        self.report(obs, t, &event);
        if use_predictor
            && !plan.predicted.is_empty()
            && let Ok(profile) = ProfileView::new(&plan.knots, &plan.predicted)
        {
            self.strategy.get().set_prediction(&st, &profile);
        }
        let track_position = plan
            .threat
            .and_then(|id| self.perception.tracks().iter().find(|tr| tr.id == id))
            .map(|tr| tr.position);
        self.decisions.adopted(
            &plan,
            &AtDecision {
                world: &self.world,
                model: self.uav.model(),
                p_max_w: self.budget.p_max_w,
                capacitor_energy_j: st.capacitor_energy_j(),
                track_position,
                first_tracked_s: plan
                    .threat
                    .and_then(|id| self.perception.first_seen_s(id))
                    .unwrap_or(f64::NAN),
            },
        );
        self.misses.adopted(t, self.perception.tracks());
        if let Some(d) = &plan.decision {
            obs.on_decision(t, d, plan.kind, &plan.mode);
        }
        obs.on_plan(t, &plan.knots, plan.kind.name());
        self.plan = Some(plan);
    }

    /// The flight stage: the control chain on the current plan (None without one).
    fn fly(&mut self, t: f64, p: Vec3, v: Vec3, w: Vec3) -> Result<Option<FlightStep>, Error> {
        let Some(plan) = self.plan.as_ref() else {
            return Ok(None);
        };
        FlightStep::along(
            &mut self.uav,
            &mut self.bus,
            self.strategy.get(),
            &plan.knots,
            t,
            p,
            v,
            w,
            self.rates.dt_s,
        )
    }

    /// The current plan's predicted power for now (W; NaN when it has none).
    fn predicted_now(&self, t: f64) -> f64 {
        match &self.plan {
            Some(plan) if !plan.predicted.is_empty() => {
                let k = plan
                    .knots
                    .partition_point(|k| k.t_s <= t)
                    .saturating_sub(1)
                    .min(plan.predicted.len() - 1);
                plan.predicted[k].mean_w
            }
            _ => f64::NAN,
        }
    }

    /// A telemetry frame of this step.
    fn frame(
        &mut self,
        obs: &mut dyn TelemetryObserver,
        t: f64,
        p: Vec3,
        v: Vec3,
        q: [f64; 4],
        w: Vec3,
        flight: &FlightStep,
        predicted_w: f64,
    ) {
        self.dynamic.clear();
        self.dynamic.extend(
            self.world
                .obstacles()
                .filter(|o| o.class != ObstacleClass::Building),
        );
        let s = &flight.power;
        let frame = StepFrame {
            t_s: t,
            uav: UavFrame {
                position: p.to_array(),
                velocity: v.to_array(),
                rotation: q,
                thrust_n: flight.thrust_n,
                commanded_accel: flight.demand.accel.to_array(),
                binding: flight.demand.binding,
                wind: w.to_array(),
            },
            power: PowerFrame {
                load_w: s.load_w,
                fuel_cell_w: s.fuel_cell_w,
                battery_w: s.battery_w,
                capacitor_w: s.capacitor_w,
                unmet_w: s.unmet_w,
                battery_soc: self.bus.battery().soc(),
                capacitor_soc: self.bus.capacitor().soc(),
                capacitor_energy_j: self.bus.capacitor().energy_j(),
                precharge_target_j: self.strategy.get().precharge_target_j(),
                hydrogen_used_g: self.bus.fuel_cell().hydrogen_used_g(),
                predicted_w,
            },
            obstacles: &self.dynamic,
        };
        obs.on_frame(&frame);
    }

    /// After the world step: releases, metrics and the end conditions.
    fn measure(
        &mut self,
        obs: &mut dyn TelemetryObserver,
        t: f64,
        flight: &FlightStep,
        capacitor_before_j: f64,
    ) -> Result<Option<Outcome>, Error> {
        let dt = self.rates.dt_s;
        let released: Vec<(u32, f64)> = self
            .world
            .events()
            .iter()
            .filter_map(|ev| match ev {
                crate::world::WorldEvent::Released { id, t_s } => Some((*id, *t_s)),
                _ => None,
            })
            .collect();
        for (id, t_s) in released {
            self.report(obs, t_s, &MissionEvent::Released { id });
        }
        let h = self.uav_handle;
        let p1 = v3(self.world.uav_position(h)?);
        let v1 = v3(self.world.uav_velocity(h)?);
        let c = self.world.clearance(h)?;
        let contact = self.world.uav_in_contact(h)?;
        self.decisions.flown(
            flight.power.load_w,
            capacitor_before_j,
            c.min_m,
            self.budget.p_max_w,
        );
        self.near.clear();
        self.near.extend(
            self.world
                .dynamic_obstacles_within(p1.to_array(), f64::INFINITY),
        );
        self.decisions.observe(&self.near, t + dt);
        self.encounter_log.observe(
            &self.world,
            &self.route,
            &self.near,
            self.measures.route_arc_m,
            t + dt,
        );
        let m = &mut self.measures;
        m.complexity.push(p1, v1.norm());
        for (s, cur) in m.safety.iter_mut().zip(c.per_class) {
            *s = s.min(cur);
        }
        m.route_arc_m = m.route_arc_m.max(
            self.route
                .closest_arc_m(p1.to_array())
                .min(m.route_arc_m + 5.0),
        );
        if c.min_m <= 0.0 || contact {
            let what = ["ground", "building", "vehicle", "falling object", "UAV"];
            let k = (0..5)
                .min_by(|a, b| c.per_class[*a].total_cmp(&c.per_class[*b]))
                .unwrap_or(0);
            m.safety = m.safety.map(|s| s.min(0.0));
            if let Some(&(id, _, _)) = self
                .near
                .iter()
                .filter(|(_, c, _)| c.clearance_index() == k)
                .min_by(|a, b| a.2.total_cmp(&b.2))
            {
                self.encounter_log.collided(id);
            }
            self.planner_miss = self.misses.judge(
                &self.world,
                p1.to_array(),
                k,
                t + dt,
                self.plan.as_ref(),
                self.hull_radius_m,
            );
            let event = MissionEvent::Collision {
                with: what[k],
                t_s: t + dt,
            };
            return Ok(self.end_with(obs, t + dt, Outcome::Collision, &event));
        }
        if flight.power.unmet_w > 1.0 && self.bus.battery().soc() <= 1e-6 {
            m.depleted_s += dt;
            if m.depleted_s > 1.0 {
                let event = MissionEvent::EnergyDepleted { t_s: t + dt };
                return Ok(self.end_with(obs, t + dt, Outcome::EnergyDepleted, &event));
            }
        }
        if m.route_arc_m >= self.route.length_m() - 1.0 && v1.norm() < 1.0 {
            self.end = Some((Outcome::Success, String::new()));
            return Ok(Some(Outcome::Success));
        }
        Ok(None)
    }
}
