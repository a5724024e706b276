//! Ray-casting throughput of the fast caster against rapier's query pipeline, a full
//! lidar scan, one `World::step`, one clearance query and one tracker update, in a
//! generated default world.
#![allow(
    missing_docs,
    reason = "criterion_group! generates an undocumented pub fn"
)]

use aeps_sim::sense::lidar::{Lidar, LidarConfig};
use aeps_sim::sense::tracker::{Tracker, TrackerConfig};
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{UavHandle, World, WorldConfig};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

const DT: f64 = 0.01;

/// The default world of seed 3, stepped 20 s with a UAV flown along its route.
fn world() -> (World, PatrolRoute, UavHandle, f64) {
    let cfg = WorldConfig::default();
    let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, 3).expect("route");
    let mut world = World::generate(&cfg, &route, 3).expect("world");
    let uav = world
        .insert_uav(0.9, [0.25, 0.25, 0.1], route.point_at_arc(0.0).0)
        .expect("uav");
    let mut t = 0.0;
    for _ in 0..2000 {
        world
            .set_uav_position(uav, route.point_at_arc(5.0 * t).0)
            .expect("uav");
        world.step(t, DT).expect("step");
        t += DT;
    }
    (world, route, uav, t)
}

fn rays(c: &mut Criterion) {
    let (world, route, _, _) = world();
    let lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    let n = lidar.config().rays_per_scan();
    let dirs: Vec<[f64; 3]> = (0..n as u32)
        .map(|i| lidar.ray_direction(i).expect("ray"))
        .collect();
    let origins: Vec<[f64; 3]> = (0..8)
        .map(|k| route.point_at_arc(50.0 * f64::from(k)).0)
        .collect();
    let mut g = c.benchmark_group("rays");
    g.throughput(Throughput::Elements((n * origins.len()) as u64));
    g.bench_function("fast_caster", |b| {
        b.iter(|| {
            let mut hits = 0usize;
            for o in &origins {
                for d in &dirs {
                    hits += usize::from(world.cast_ray(*o, *d, 60.0).is_some());
                }
            }
            black_box(hits)
        });
    });
    g.bench_function("rapier_query_pipeline", |b| {
        b.iter(|| {
            let mut hits = 0usize;
            for o in &origins {
                for d in &dirs {
                    hits += usize::from(world.cast_ray_rapier(*o, *d, 60.0).is_some());
                }
            }
            black_box(hits)
        });
    });
    g.finish();

    let mut lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    let mut g = c.benchmark_group("lidar");
    g.throughput(Throughput::Elements(n as u64));
    let mut k = 0u64;
    g.bench_function("scan_16x180", |b| {
        b.iter(|| {
            k += 1;
            let o = origins[(k % origins.len() as u64) as usize];
            black_box(lidar.scan(&world, o, 0.3, k, 1).len())
        });
    });
    g.finish();
}

fn step(c: &mut Criterion) {
    let (mut world, route, uav, mut t) = world();
    c.bench_function("world_step", |b| {
        b.iter(|| {
            let s = (5.0 * t) % route.length_m();
            world
                .set_uav_position(uav, route.point_at_arc(s).0)
                .expect("uav");
            world.step(t, DT).expect("step");
            t += DT;
        });
    });
    c.bench_function("world_clearance", |b| {
        b.iter(|| black_box(world.clearance(uav).expect("clearance").min_m));
    });
}

fn tracker(c: &mut Criterion) {
    let (world, route, _, _) = world();
    let mut lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    // Ten scans along the route at 10 Hz and 5 m/s, replayed in a loop.
    let scans: Vec<([f64; 3], Vec<[f64; 3]>)> = (0..10u64)
        .map(|k| {
            let p = route.point_at_arc(100.0 + 0.5 * k as f64).0;
            lidar.scan(&world, p, 0.0, k, 1);
            (p, lidar.points_world().to_vec())
        })
        .collect();
    let mut tracker = Tracker::new(TrackerConfig::default()).expect("tracker");
    let mut k = 0usize;
    c.bench_function("tracker_update", |b| {
        b.iter(|| {
            let (p, pts) = &scans[k % scans.len()];
            tracker
                .update_seen_from(k as f64 * 0.1, *p, pts)
                .expect("update");
            k += 1;
            black_box(tracker.tracks().len())
        });
    });
}

criterion_group!(benches, rays, step, tracker);
criterion_main!(benches);
