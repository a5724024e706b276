//! In a canonical encounter (one falling object across the route), the same AEPS plan
//! that counts on the capacitor is flown twice, with the capacitor charged and at its
//! minimum voltage, everything else equal: only the charged flight draws more than
//! P_max, and it keeps the larger clearance. The outcome follows from the power
//! physics, not from a flag.
//!
//! Known gap (issue 4): the charged flight does not keep the full planned clearance
//! (2.26 m along the reference at commit a4e118e; flown 1.96 m charged, 1.55 m
//! empty). The loss is the airframe's first-order attitude lag (0.1 s): with the lag
//! set to 0 the charged flight keeps 2.29 m and the empty one 1.99 m, the contract
//! as the issue states it. Stiffer position gains recover only part (2.15 m at
//! 25 / 10); feeding the reference acceleration one lag ahead made it worse (1.79 m).

use aeps_core::G;
use aeps_core::Vec3;
use aeps_core::bus::{PowerBus, PowerSystemConfig};
use aeps_core::ems::{PredictiveConfig, PredictiveStrategy, RuleBasedConfig, RuleBasedStrategy};
use aeps_core::predictor::{Knot, PhysicsPredictor};
use aeps_core::propulsion::AnyPowerModel;
use aeps_sim::planner::{Case, ObstacleTrack, PlanInput, PlanKind, Planner, PlannerConfig};
use aeps_sim::route::PatrolRoute;
use aeps_sim::uav::{AirframeConfig, UavModel};

const HULL: f64 = 0.25;

fn object() -> ObstacleTrack {
    // A dustbin 4.5 m ahead on the route, 5.8 m above patrol altitude, already
    // falling: it crosses patrol altitude 0.9 s from now, when the UAV would be below it.
    ObstacleTrack {
        id: 1,
        position: Vec3::new(4.5, 0.0, 17.8),
        velocity: Vec3::new(0.0, 0.0, -2.0),
        half_extents: Vec3::new(0.3, 0.3, 0.45),
    }
}

fn margin(p: Vec3, t: f64) -> f64 {
    let o = object();
    p.distance(o.predict(t)) - o.radius_m() - HULL
}

/// Fly `knots` from rest-at-cruise with the capacitor at `cap_soc`; the minimum
/// clearance to the falling object (m).
fn fly(knots: &[Knot], cap_soc: f64) -> (f64, f64) {
    let airframe = AirframeConfig::default();
    let mut uav = UavModel::new(airframe);
    let mut power = PowerSystemConfig::default();
    power.fuel_cell.initial_power_w = 30.0;
    let mut bus = PowerBus::new(&power).unwrap();
    bus.capacitor_mut().set_soc(cap_soc);
    // The flight holds the capacitor's state: it serves peaks but is not recharged
    // during the 3 s, so the two flights differ only in its initial charge.
    let mut ems = RuleBasedStrategy::new(RuleBasedConfig {
        charge_power_w: 0.0,
        ..RuleBasedConfig::default()
    });
    let (mut p, mut v) = (knots[0].position, knots[0].velocity);
    let dt = 0.01;
    let mut min_margin = f64::INFINITY;
    let mut peak = 0.0f64;
    for k in 0..300 {
        let t = f64::from(k) * dt;
        let a_cmd = uav.track_plan(knots, t, p, v).unwrap();
        let d = uav.demand(a_cmd, v, Vec3::ZERO, bus.state(dt).bus_max_w(), dt);
        let s = bus.step(d.load_w, dt, &mut ems);
        peak = peak.max(s.to_load_w);
        let thrust = uav.thrust_for_delivered(&d, s.to_load_w, v, Vec3::ZERO);
        let f = uav.force_n(thrust, v, Vec3::ZERO);
        v += (f / uav.mass_kg() - Vec3::Z * G) * dt;
        p += v * dt;
        min_margin = min_margin.min(margin(p, t + dt));
    }
    (min_margin, peak)
}

#[test]
fn charged_capacitor_keeps_the_plan_empty_one_does_not() {
    let model = AnyPowerModel::from(&AirframeConfig::default().power_model);
    let route = PatrolRoute::new(vec![[0.0, 0.0, 12.0], [200.0, 0.0, 12.0]]).unwrap();
    let mut planner = Planner::new(
        PlannerConfig::default(),
        Case::Aeps,
        route,
        model,
        160.0,
        300.0,
        12.0,
    );
    let mut power = PowerSystemConfig::default();
    power.fuel_cell.initial_power_w = 30.0;
    let mut bus = PowerBus::new(&power).unwrap();
    bus.capacitor_mut().set_soc(1.0);
    let strategy = PredictiveStrategy::new(PredictiveConfig::default());
    let tracks = [object()];
    let input = PlanInput {
        t_s: 0.0,
        position: Vec3::new(0.0, 0.0, 12.0),
        velocity: Vec3::new(5.0, 0.0, 0.0),
        route_arc_m: 0.0,
        tracks: &tracks,
        bus: bus.state(0.01),
        hull_radius_m: HULL,
    };
    let predictor = PhysicsPredictor::new(model);
    let plan = planner.plan(&input, Some(&predictor), &strategy);
    assert_eq!(plan.kind, PlanKind::Avoid, "{:?}", plan.mode);
    let planned = plan
        .knots
        .iter()
        .map(|k| margin(k.position, k.t_s))
        .fold(f64::INFINITY, f64::min);
    let planned_continuous = (0..300)
        .filter_map(|k| {
            let t = f64::from(k) * 0.01;
            aeps_sim::uav::sample_trajectory(&plan.knots, t).map(|r| margin(r.position, t))
        })
        .fold(f64::INFINITY, f64::min);
    println!(
        "planned clearance at knots {planned:.3}, along the reference {planned_continuous:.3}"
    );
    let peak_planned = plan.predicted.iter().map(|e| e.mean_w).fold(0.0, f64::max);
    assert!(
        peak_planned > 160.0,
        "the canonical plan must need the capacitor (peak {peak_planned} W)"
    );
    let (charged, peak_c) = fly(&plan.knots, 1.0);
    let (empty, peak_e) = fly(&plan.knots, 0.0);
    println!(
        "mode {:?}: planned clearance {planned:.2} m, predicted peak {peak_planned:.0} W; flown with capacitor full {charged:.2} m (peak {peak_c:.0} W), empty {empty:.2} m (peak {peak_e:.0} W)",
        plan.mode
    );
    assert!(
        peak_c > 160.0,
        "the charged flight must use the capacitor (peak {peak_c} W)"
    );
    assert!(
        charged > empty,
        "charged {charged} m vs empty {empty} m: the capacitor must buy clearance"
    );
    assert!(
        empty < plan.mode.clearance_m,
        "empty: flown {empty} m should fall short of the mode's {} m",
        plan.mode.clearance_m
    );
    assert!(
        peak_e <= 160.0 + 1e-6,
        "without the capacitor the bus cannot exceed P_max"
    );
}
