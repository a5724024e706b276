//! Worlds are pure functions of (config, route, seed): the same seed gives bit-identical
//! obstacle states and lidar scans after thousands of steps; other seeds give other
//! worlds; parameters are keyed per entity (adding a vehicle changes no other
//! obstacle, and the scheduled obstacles move the same whatever the UAV does); and the
//! route runs on streets, clear of every building.

use aeps_sim::sense::lidar::{Lidar, LidarConfig};
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ObstacleClass, ObstacleState, World, WorldConfig};

const DT: f64 = 0.01;

fn bits(s: &ObstacleState) -> Vec<u64> {
    let mut v = vec![u64::from(s.id)];
    for a in [s.position, s.velocity, s.half_extents] {
        v.extend(a.iter().map(|x| x.to_bits()));
    }
    v.extend(s.rotation.iter().map(|x| x.to_bits()));
    v
}

/// Flies a UAV kinematically along the route at `speed` for `steps` steps (so the
/// falling objects are released by the rule) and returns the world.
fn fly(cfg: &WorldConfig, seed: u64, speed: f64, steps: usize) -> (World, Vec<Vec<u64>>) {
    let route = PatrolRoute::along_streets(cfg, 400.0, 10.0, seed).expect("route");
    let mut world = World::generate(cfg, &route, seed).expect("world");
    let uav = world
        .insert_uav(0.9, [0.25, 0.25, 0.1], route.point_at_arc(0.0).0)
        .expect("uav");
    let mut lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    let mut scans = Vec::new();
    for k in 0..steps {
        let t = k as f64 * DT;
        let (p, tangent) = route.point_at_arc(speed * t);
        world.set_uav_position(uav, p).expect("uav");
        world
            .set_uav_velocity(uav, [speed * tangent[0], speed * tangent[1], 0.0])
            .expect("uav");
        world.step(t, DT).expect("step");
        if k % 500 == 499 {
            let pts = lidar.scan(&world, p, 0.3, k as u64, seed);
            scans.push(
                pts.iter()
                    .flat_map(|q| q.position_m.map(f64::to_bits))
                    .collect(),
            );
        }
    }
    (world, scans)
}

#[test]
fn same_seed_same_bits() {
    let cfg = WorldConfig::default();
    let (a, scans_a) = fly(&cfg, 42, 5.0, 6000);
    let (b, scans_b) = fly(&cfg, 42, 5.0, 6000);
    let sa: Vec<_> = a.obstacles().map(|s| bits(&s)).collect();
    let sb: Vec<_> = b.obstacles().map(|s| bits(&s)).collect();
    assert!(!sa.is_empty());
    assert_eq!(sa, sb, "same seed, same obstacle states after 60 s");
    assert_eq!(scans_a, scans_b, "same seed, same lidar scans");
    let released = a
        .obstacles()
        .filter(|o| o.class == ObstacleClass::FallingObject)
        .filter(|o| a.falling_object_released_at(o.id).ok().flatten().is_some())
        .count();
    assert!(
        released > 0,
        "the run exercised falling objects ({released} released)"
    );
}

#[test]
fn different_seeds_different_worlds() {
    let cfg = WorldConfig::default();
    let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, 1).expect("route");
    let a = World::generate(&cfg, &route, 1).expect("world");
    let b = World::generate(&cfg, &route, 2).expect("world");
    let differing = a
        .obstacles()
        .zip(b.obstacles())
        .filter(|(x, y)| bits(x) != bits(y))
        .count();
    assert!(
        differing * 10 >= a.obstacle_count() * 9,
        "only {differing} of {} obstacles differ",
        a.obstacle_count()
    );
    let r1 = PatrolRoute::along_streets(&cfg, 400.0, 10.0, 1).expect("route");
    let routes_differ = (2..10)
        .filter(|s| PatrolRoute::along_streets(&cfg, 400.0, 10.0, *s).expect("route") != r1)
        .count();
    assert!(
        routes_differ >= 6,
        "routes vary with the seed ({routes_differ} of 8 differ)"
    );
}

#[test]
fn parameters_are_keyed_per_entity() {
    let cfg = WorldConfig::default();
    let more = WorldConfig {
        vehicle_count: cfg.vehicle_count + 1,
        ..cfg.clone()
    };
    let (a, _) = fly(&cfg, 9, 5.0, 1500);
    let (b, _) = fly(&more, 9, 5.0, 1500);
    for class in [
        ObstacleClass::Building,
        ObstacleClass::Vehicle,
        ObstacleClass::FallingObject,
        ObstacleClass::Uav,
    ] {
        let xa: Vec<_> = a.obstacles().filter(|o| o.class == class).collect();
        let xb: Vec<_> = b.obstacles().filter(|o| o.class == class).collect();
        assert!(xb.len() >= xa.len());
        for (p, q) in xa.iter().zip(&xb) {
            // Ids shift after the added vehicle; everything else is the same.
            let (mut p, mut q) = (*p, *q);
            p.id = 0;
            q.id = 0;
            assert_eq!(
                bits(&p),
                bits(&q),
                "{class:?}: an added vehicle changed another obstacle"
            );
        }
    }
}

#[test]
fn scheduled_obstacles_ignore_the_uav() {
    // Pairing: two UAVs flying differently in the same seeded world meet the same
    // vehicles and other UAVs at the same times, and the same falling-object rules.
    let cfg = WorldConfig::default();
    let (fast, _) = fly(&cfg, 5, 7.0, 2000);
    let (slow, _) = fly(&cfg, 5, 3.0, 2000);
    for (p, q) in fast.obstacles().zip(slow.obstacles()) {
        if matches!(p.class, ObstacleClass::Vehicle | ObstacleClass::Uav) {
            assert_eq!(bits(&p), bits(&q), "mover {} depends on the UAV", p.id);
        }
        if p.class == ObstacleClass::FallingObject {
            assert_eq!(
                fast.falling_object_release_rule(p.id).expect("rule"),
                slow.falling_object_release_rule(q.id).expect("rule")
            );
        }
    }
}

#[test]
fn route_runs_on_streets_clear_of_buildings() {
    let cfg = WorldConfig::default();
    for seed in 0..20 {
        let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, seed).expect("route");
        let world = World::generate(&cfg, &route, seed).expect("world");
        let mut nearest = f64::INFINITY;
        for b in world
            .obstacles()
            .filter(|o| o.class == ObstacleClass::Building)
        {
            let (lo, hi) = (
                [
                    b.position[0] - b.half_extents[0],
                    b.position[1] - b.half_extents[1],
                ],
                [
                    b.position[0] + b.half_extents[0],
                    b.position[1] + b.half_extents[1],
                ],
            );
            for w in route.waypoints.windows(2) {
                // Distance from the leg (axis-aligned) to the footprint, sampled densely.
                for k in 0..=200 {
                    let f = f64::from(k) / 200.0;
                    let p = [
                        w[0][0] + f * (w[1][0] - w[0][0]),
                        w[0][1] + f * (w[1][1] - w[0][1]),
                    ];
                    let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
                    let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
                    nearest = nearest.min((dx * dx + dy * dy).sqrt());
                }
            }
        }
        assert!(
            nearest >= 0.5 * cfg.street_width_m + cfg.setback_m - 1e-9,
            "seed {seed}: a building stands {nearest} m from the route"
        );
        if seed == 0 {
            println!("seed 0: nearest building {nearest:.2} m from the route centerline");
        }
    }
}
