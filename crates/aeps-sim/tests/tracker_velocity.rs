//! The tracker turns a moving car's lidar returns into a track whose velocity error
//! is under 0.5 m/s at about 20 m range (crossing at 5-15 m/s, approaching head-on and
//! diagonally; the errors are printed), and a static wall into a static obstacle, not
//! a track.

use aeps_sim::sense::lidar::{Lidar, LidarConfig};
use aeps_sim::sense::tracker::{Tracker, TrackerConfig};
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ObstacleClass, World, WorldConfig};

const DT: f64 = 0.01;

fn empty_world() -> World {
    let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
    World::generate(&WorldConfig::empty(), &route, 1).expect("world")
}

/// Runs the scene for `seconds`, scanning at 10 Hz from `sensor`, and returns the
/// worst and mean velocity error of the box's track, over the scans once the track has
/// filled its velocity window (1.5 s) while the box is within `max_range` of the
/// sensor, and the number of such scans.
fn track_box(
    class: ObstacleClass,
    start: [f64; 3],
    half: [f64; 3],
    velocity: [f64; 3],
    sensor: [f64; 3],
    seconds: f64,
    max_range: f64,
) -> (f64, f64, usize) {
    let mut world = empty_world();
    let id = world.insert_box(class, start, half, velocity).expect("box");
    let mut lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    let mut tracker = Tracker::new(TrackerConfig::default()).expect("tracker");
    let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0);
    let steps = (seconds / DT).round() as usize;
    for k in 0..steps {
        let t = k as f64 * DT;
        world.step(t, DT).expect("step");
        if (k + 1) % 10 != 0 {
            continue;
        }
        let t = (k + 1) as f64 * DT;
        let scan = ((k + 1) / 10) as u64;
        lidar.scan(&world, sensor, 0.0, scan, 77);
        tracker
            .update_seen_from(t, sensor, lidar.points_world())
            .expect("update");
        let truth = world.obstacles().find(|o| o.id == id).expect("box");
        let range = ((truth.position[0] - sensor[0]).powi(2)
            + (truth.position[1] - sensor[1]).powi(2))
        .sqrt();
        // A face seen edge-on can return a stray point or two that form a short-lived
        // extra track; the box itself is the track nearest to it.
        assert!(
            tracker.tracks().len() <= 2,
            "t = {t:.1}: one box, {} tracks",
            tracker.tracks().len()
        );
        if t < 1.5 - 1e-9 || range > max_range {
            continue;
        }
        let dist = |p: [f64; 3]| {
            ((p[0] - truth.position[0]).powi(2) + (p[1] - truth.position[1]).powi(2)).sqrt()
        };
        // The box's track: the oldest one on it.
        let track = tracker
            .tracks()
            .iter()
            .filter(|tr| dist(tr.position) < 3.0)
            .max_by_key(|tr| (tr.hits, std::cmp::Reverse(tr.id)))
            .expect("the box is tracked");
        assert!(
            track.hits >= 15,
            "one track followed the box from the start: {track:?}"
        );
        let e = ((track.velocity[0] - velocity[0]).powi(2)
            + (track.velocity[1] - velocity[1]).powi(2)
            + (track.velocity[2] - velocity[2]).powi(2))
        .sqrt();
        println!(
            "t = {t:4.1} s  range {range:5.1} m  track v = [{:6.2} {:6.2} {:6.2}]  error {e:.3} m/s  ({} points, {} tracks)",
            track.velocity[0],
            track.velocity[1],
            track.velocity[2],
            lidar.points_world().iter().filter(|p| p[2] > 0.3).count(),
            tracker.tracks().len()
        );
        worst = worst.max(e);
        sum += e;
        n += 1;
    }
    (worst, sum / n.max(1) as f64, n)
}

#[test]
fn car_crossing_at_20_m() {
    // Cars driving east past a sensor 20 m to their south, at three speeds, seen from
    // the ground and from patrol altitude.
    let mut worst_all: f64 = 0.0;
    for sensor_z in [1.5, 3.0] {
        for speed in [5.0, 10.0, 15.0] {
            let start_x = -1.5 * speed;
            let (worst, mean, n) = track_box(
                ObstacleClass::Vehicle,
                [start_x, 20.0, 0.75],
                [2.25, 0.9, 0.75],
                [speed, 0.0, 0.0],
                [0.0, 0.0, sensor_z],
                3.0,
                25.0,
            );
            println!(
                "car at {speed:4.1} m/s crossing 20 m away, sensor at {sensor_z} m: velocity error worst {worst:.3} m/s, mean {mean:.3} m/s over {n} scans"
            );
            assert!(n >= 5, "{n} scans evaluated");
            worst_all = worst_all.max(worst);
        }
    }
    assert!(worst_all < 0.5, "worst velocity error {worst_all} m/s");
}

#[test]
fn car_approaching_at_20_m() {
    // A car driving at 8 m/s straight at a sensor, tracked from 28 m to about 12 m,
    // and one passing diagonally.
    for (start, velocity) in [
        ([28.0, 3.0, 0.75], [-8.0, 0.0, 0.0]),
        ([20.0, 16.0, 0.75], [-4.0, -3.0, 0.0]),
    ] {
        let (worst, mean, n) = track_box(
            ObstacleClass::Vehicle,
            start,
            [2.25, 0.9, 0.75],
            velocity,
            [0.0, 0.0, 1.5],
            3.0,
            25.0,
        );
        println!(
            "car approaching from {start:?} at {velocity:?} m/s: velocity error worst {worst:.3} m/s, mean {mean:.3} m/s over {n} scans"
        );
        assert!(n >= 5, "{n} scans evaluated");
        assert!(worst < 0.5, "worst velocity error {worst} m/s");
    }
}

#[test]
fn walls_are_static_obstacles_not_tracks() {
    let mut world = empty_world();
    world
        .insert_box(
            ObstacleClass::Building,
            [0.0, 15.0, 10.0],
            [20.0, 4.0, 10.0],
            [0.0; 3],
        )
        .expect("building");
    let mut lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    let mut tracker = Tracker::new(TrackerConfig::default()).expect("tracker");
    // The sensor flies along the building at 5 m/s.
    for k in 0..30 {
        let t = f64::from(k) * 0.1;
        lidar.scan(&world, [-10.0 + 5.0 * t, 0.0, 8.0], 0.0, k as u64, 3);
        tracker.update(t, lidar.points_world()).expect("update");
        assert!(
            tracker.tracks().is_empty(),
            "t = {t}: {:?}",
            tracker.tracks()
        );
        assert!(!tracker.static_obstacles().is_empty());
    }
}
