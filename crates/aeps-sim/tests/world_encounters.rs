//! Encounters really happen on the route: for seeds 0..20, a point flown along the
//! patrol route at 5 m/s meets moving obstacles within lidar range (counted once each,
//! by id), falling objects are released ahead of it by their rule, and the
//! encounters differ in time, place and speed between seeds.

use aeps_sim::sense::lidar::LidarConfig;
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{EncounterCounter, ObstacleClass, World, WorldConfig, WorldEvent};

const DT: f64 = 0.01;

#[test]
fn every_seed_meets_obstacles_on_the_route() {
    let cfg = WorldConfig::default();
    let range = LidarConfig::default().range_m;
    let mut closest_moving = Vec::new();
    let mut first_times = Vec::new();
    for seed in 0..20u64 {
        let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, seed).expect("route");
        let mut world = World::generate(&cfg, &route, seed).expect("world");
        let uav = world
            .insert_uav(0.9, [0.25, 0.25, 0.1], route.point_at_arc(0.0).0)
            .expect("uav");
        let mut counter = EncounterCounter::new();
        let mut releases = 0;
        let mut nearest_mover = f64::INFINITY;
        let mut first_encounter_s = None;
        let steps = (route.length_m() / 5.0 / DT) as usize;
        for k in 0..steps {
            let t = k as f64 * DT;
            let (p, _) = route.point_at_arc(5.0 * t);
            world.set_uav_position(uav, p).expect("uav");
            world.step(t, DT).expect("step");
            releases += world
                .events()
                .iter()
                .filter(|e| matches!(e, WorldEvent::Released { .. }))
                .count();
            if k % 10 == 0 && counter.observe(&world, p, range) > 0 && first_encounter_s.is_none() {
                first_encounter_s = Some(t);
            }
            for (_, class, d) in world.dynamic_obstacles_within(p, 30.0) {
                if matches!(class, ObstacleClass::Vehicle | ObstacleClass::Uav) {
                    nearest_mover = nearest_mover.min(d);
                }
            }
        }
        println!(
            "seed {seed:2}: {} encounters (vehicles {}, falling objects {}, UAVs {}), {releases} releases, nearest vehicle/UAV {nearest_mover:.1} m",
            counter.count(),
            counter.count_of(ObstacleClass::Vehicle),
            counter.count_of(ObstacleClass::FallingObject),
            counter.count_of(ObstacleClass::Uav),
        );
        assert!(counter.count() >= 1, "seed {seed}: no encounter");
        assert!(
            counter.count_of(ObstacleClass::Vehicle) + counter.count_of(ObstacleClass::Uav) >= 1,
            "seed {seed}: no moving vehicle or UAV within lidar range"
        );
        assert_eq!(
            releases, cfg.falling_object_count as usize,
            "seed {seed}: every falling object on the route is released as the UAV passes"
        );
        closest_moving.push(nearest_mover);
        first_times.push(first_encounter_s.expect("an encounter"));
    }
    // Most seeds bring a vehicle or UAV close (within 15 m) to the flown route.
    let close = closest_moving.iter().filter(|d| **d < 15.0).count();
    assert!(
        close >= 15,
        "only {close} of 20 seeds bring a mover within 15 m"
    );
    // Times and places vary between seeds.
    let mut sorted = first_times.clone();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    assert!(sorted.len() >= 5, "first encounter times {first_times:?}");
}

#[test]
fn encounter_schedule_is_randomized_per_seed() {
    // The vehicles' speeds differ between vehicles and seeds, within the configured
    // range, and every vehicle drives at some point.
    let cfg = WorldConfig::default();
    let mut speeds = Vec::new();
    for seed in 0..5u64 {
        let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, seed).expect("route");
        let mut world = World::generate(&cfg, &route, seed).expect("world");
        let mut top = vec![0.0f64; world.obstacle_count()];
        for k in 0..8000 {
            world.step(k as f64 * DT, DT).expect("step");
            if k % 50 == 0 {
                for o in world.obstacles() {
                    let v = o.velocity;
                    top[o.id as usize] = top[o.id as usize].max((v[0] * v[0] + v[1] * v[1]).sqrt());
                }
            }
        }
        for o in world
            .obstacles()
            .filter(|o| o.class == ObstacleClass::Vehicle)
        {
            speeds.push((top[o.id as usize] * 1000.0).round() as i64);
        }
    }
    speeds.sort_unstable();
    speeds.dedup();
    assert!(speeds.len() >= 25, "vehicle speeds {speeds:?}");
    assert!(
        speeds.iter().all(|v| (4000..=12000).contains(v)),
        "speeds within the configured range: {speeds:?}"
    );
}
