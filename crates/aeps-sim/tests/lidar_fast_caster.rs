//! The fast ray caster (static grid + moving boxes + ground plane) returns the same
//! first hit as rapier's query pipeline, to 1e-4 m and the same obstacle, on thousands
//! of random rays in generated worlds with vehicles, UAVs and tumbling falling objects.

use aeps_sim::seeds::noise::{hash4, unit_interval};

/// A uniform test draw keyed by `(seed, key, a, b)` (test-only keys, outside the
/// engine's streams).
fn uniform(seed: u64, key: u64, a: u64, b: u64) -> f64 {
    unit_interval(hash4(seed, key, a, b))
}
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ObstacleClass, World, WorldConfig};

/// A world stepped for `seconds` with a UAV flown kinematically along the route, so
/// movers are under way and falling objects released (rotated, bouncing).
fn busy_world(seed: u64, seconds: f64) -> (World, PatrolRoute) {
    let cfg = WorldConfig {
        falling_object_count: 8,
        vehicle_count: 10,
        uav_count: 6,
        ..WorldConfig::default()
    };
    let route = PatrolRoute::along_streets(&cfg, 400.0, 8.0, seed).expect("route");
    let mut world = World::generate(&cfg, &route, seed).expect("world");
    let (p0, _) = route.point_at_arc(0.0);
    let uav = world.insert_uav(0.9, [0.25, 0.25, 0.1], p0).expect("uav");
    let dt = 0.01;
    let steps = (seconds / dt) as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (p, _) = route.point_at_arc(5.0 * t);
        world.set_uav_position(uav, p).expect("uav");
        world.step(t, dt).expect("step");
    }
    (world, route)
}

fn unit(seed: u64, k: u64) -> [f64; 3] {
    // Uniform on the sphere.
    let z = 2.0 * uniform(seed, 99, k, 0) - 1.0;
    let a = core::f64::consts::TAU * uniform(seed, 99, k, 1);
    let r = (1.0 - z * z).sqrt();
    [r * a.cos(), r * a.sin(), z]
}

#[test]
fn fast_caster_matches_rapier_query_pipeline() {
    let mut total = 0;
    let (mut hits, mut dynamic_hits, mut ground_hits) = (0, 0, 0);
    let mut worst: f64 = 0.0;
    let mut ties = 0;
    for seed in [3u64, 17] {
        let (world, route) = busy_world(seed, 40.0);
        let released = world
            .obstacles()
            .filter(|o| o.class == ObstacleClass::FallingObject)
            .filter(|o| {
                world
                    .falling_object_released_at(o.id)
                    .ok()
                    .flatten()
                    .is_some()
            })
            .count();
        assert!(released > 0, "seed {seed}: some falling objects are down");
        let movers: Vec<[f64; 3]> = world
            .obstacles()
            .filter(|o| o.class.is_dynamic())
            .map(|o| o.position)
            .collect();
        for k in 0..3000u64 {
            // Three kinds of origin: anywhere in the community, on the route (where
            // the lidar is), and near a moving obstacle.
            let u = |a| uniform(seed, 7, k, a);
            let origin = match k % 3 {
                0 => [
                    300.0 * u(0) - 150.0,
                    300.0 * u(1) - 150.0,
                    0.2 + 45.0 * u(2),
                ],
                1 => route.point_at_arc(400.0 * u(0)).0,
                _ => {
                    let m = movers[(k as usize / 3) % movers.len()];
                    [
                        m[0] + 6.0 * u(0) - 3.0,
                        m[1] + 6.0 * u(1) - 3.0,
                        m[2] + 2.0 * u(2),
                    ]
                }
            };
            let dir = unit(seed, k);
            let fast = world.cast_ray(origin, dir, 60.0);
            let reference = world.cast_ray_rapier(origin, dir, 60.0);
            total += 1;
            match (fast, reference) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    let e = (a.distance_m - b.distance_m).abs();
                    worst = worst.max(e);
                    assert!(
                        e < 1e-4,
                        "seed {seed} ray {k} from {origin:?} dir {dir:?}: fast {a:?} vs rapier {b:?}"
                    );
                    // Two surfaces within 1e-4 m of each other (e.g. two cars parked
                    // nose to tail at a street end) may resolve either way.
                    if a.obstacle != b.obstacle {
                        assert!(
                            a.obstacle.is_some() && b.obstacle.is_some(),
                            "seed {seed} ray {k}: {a:?} vs {b:?}"
                        );
                        ties += 1;
                    }
                    hits += 1;
                    match a.obstacle {
                        None => ground_hits += 1,
                        Some(id) => {
                            if world
                                .obstacles()
                                .nth(id as usize)
                                .is_some_and(|o| o.class.is_dynamic())
                            {
                                dynamic_hits += 1;
                            }
                        }
                    }
                }
                other => panic!("seed {seed} ray {k} from {origin:?} dir {dir:?}: {other:?}"),
            }
        }
    }
    println!(
        "{total} rays: {hits} hits ({ground_hits} ground, {dynamic_hits} moving obstacles, {ties} ties between touching boxes), worst difference {worst:.2e} m"
    );
    assert!(ties * 100 <= hits, "ties are rare: {ties}");
    assert!(total >= 1000);
    assert!(
        dynamic_hits >= 100,
        "enough rays hit moving obstacles: {dynamic_hits}"
    );
    assert!(
        hits - ground_hits - dynamic_hits >= 100,
        "enough rays hit buildings"
    );
}

#[test]
fn lidar_scans_match_rapier() {
    // Whole noise-free lidar scans (with and without a random start azimuth, so with
    // exact zero direction components too: level channel, azimuths 0 and 90 deg; one
    // vertical channel) from points of the route and
    // above a roof, at several yaws: every ray's return or miss equals rapier's.
    let (world, route) = busy_world(5, 20.0);
    let mut lidar = aeps_sim::sense::lidar::Lidar::new(aeps_sim::sense::lidar::LidarConfig {
        channels: 19,
        vertical_fov_min_deg: -90.0,
        vertical_fov_max_deg: 45.0,
        range_noise_std_m: 0.0,
        ..Default::default()
    })
    .expect("lidar");
    let roof = world
        .obstacles()
        .find(|o| o.class == ObstacleClass::Building)
        .map(|b| [b.position[0], b.position[1], 2.0 * b.half_extents[2] + 3.0])
        .expect("a building");
    let mut origins: Vec<[f64; 3]> = [0.0, 55.0, 130.0, 260.0, 399.0]
        .iter()
        .map(|s| route.point_at_arc(*s).0)
        .collect();
    origins.push(roof);
    let (mut compared, mut hits) = (0, 0);
    for (k, o) in origins.iter().enumerate() {
        if k == 3 {
            lidar = aeps_sim::sense::lidar::Lidar::new(aeps_sim::sense::lidar::LidarConfig {
                random_start_azimuth: false,
                ..lidar.config().clone()
            })
            .expect("lidar");
        }
        let yaw = 0.7 * k as f64 - 1.0;
        let (sy, cy) = f64::sin_cos(yaw);
        let pts = lidar.scan(&world, *o, yaw, k as u64, 0).to_vec();
        let mut next = pts.iter().peekable();
        for i in 0..lidar.config().rays_per_scan() as u32 {
            let d = lidar.ray_direction(i).expect("ray");
            let (ss, cs) = lidar.start_azimuth_rad(k as u64, 0).sin_cos();
            let d = [cs * d[0] - ss * d[1], ss * d[0] + cs * d[1], d[2]];
            let dw = [cy * d[0] - sy * d[1], sy * d[0] + cy * d[1], d[2]];
            let reference = world.cast_ray_rapier(*o, dw, 60.0);
            let mine = next.next_if(|p| p.ray_index == i);
            match (mine, reference) {
                (None, None) => {}
                (Some(p), Some(r)) => {
                    assert!(
                        (p.range_m - r.distance_m).abs() < 1e-4,
                        "origin {o:?} ray {i}: {} vs rapier {r:?}",
                        p.range_m
                    );
                    hits += 1;
                }
                other => panic!("origin {o:?} yaw {yaw} ray {i}: {other:?}"),
            }
            compared += 1;
        }
    }
    println!("{compared} lidar rays compared, {hits} returns");
    assert!(hits > 5000, "{hits} returns compared");
}
