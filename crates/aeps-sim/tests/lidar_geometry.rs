//! Lidar geometry: a single box at a known place gives returns at the analytic range
//! (ray-plane intersection with its face, or with the ground) to the noise level, in
//! the right sensor-frame and world-frame positions, whatever the sensor yaw.

use aeps_sim::sense::lidar::{Lidar, LidarConfig};
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ObstacleClass, World, WorldConfig};

const SENSOR: [f64; 3] = [0.0, 0.0, 1.5];

/// Sensor-frame direction of ray `i` in scan `scan` (turned by its start azimuth).
fn dir(lidar: &Lidar, i: u32, scan: u64, seed: u64) -> [f64; 3] {
    let d = lidar.ray_direction(i).expect("ray");
    let (s, c) = lidar.start_azimuth_rad(scan, seed).sin_cos();
    [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]]
}

fn empty_world() -> World {
    let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
    World::generate(&WorldConfig::empty(), &route, 1).expect("world")
}

/// Analytic range of a sensor-frame ray `d` from height 1.5 m against a box whose
/// near face is the plane `x = 19` (sensor frame), spanning y in [-3, 3], z in [0, 4]
/// (world heights), and the ground plane.
fn analytic(d: [f64; 3], range: f64) -> Option<(f64, bool)> {
    let mut best: Option<(f64, bool)> = None;
    if d[0] > 0.0 {
        let t = 19.0 / d[0];
        let (y, z) = (t * d[1], SENSOR[2] + t * d[2]);
        if (-3.0..=3.0).contains(&y) && (0.0..=4.0).contains(&z) && t <= range {
            best = Some((t, true));
        }
    }
    if d[2] < 0.0 {
        let t = -SENSOR[2] / d[2];
        if t <= range && best.is_none_or(|b| t < b.0) {
            best = Some((t, false));
        }
    }
    best
}

fn check_scan(yaw: f64, box_center: [f64; 3], noise_std: f64) -> Vec<(u32, f64)> {
    let mut world = empty_world();
    // A 2 x 6 x 4 m box: its face towards the sensor is 19 m away.
    let half = if yaw == 0.0 {
        [1.0, 3.0, 2.0]
    } else {
        [3.0, 1.0, 2.0]
    };
    world
        .insert_box(ObstacleClass::Building, box_center, half, [0.0; 3])
        .expect("box");
    let cfg = LidarConfig {
        range_noise_std_m: noise_std,
        ..LidarConfig::default()
    };
    let mut lidar = Lidar::new(cfg.clone()).expect("lidar");
    let pts = lidar.scan(&world, SENSOR, yaw, 3, 42).to_vec();
    let tol = if noise_std > 0.0 {
        5.0 * noise_std
    } else {
        1e-9
    };
    let mut box_hits = 0;
    for p in &pts {
        let d = dir(&lidar, p.ray_index, 3, 42);
        let (t, on_box) =
            analytic(d, cfg.range_m).expect("a return where the analytic model has a hit");
        assert!(
            (p.range_m - t).abs() <= tol,
            "ray {}: range {} vs analytic {t}",
            p.ray_index,
            p.range_m
        );
        for (q, dk) in p.position_m.iter().zip(d) {
            assert!((q - dk * p.range_m).abs() < 1e-9);
        }
        box_hits += usize::from(on_box);
    }
    // Every ray the analytic model says hits something did return.
    let expected = (0..cfg.rays_per_scan() as u32)
        .filter(|i| analytic(dir(&lidar, *i, 3, 42), cfg.range_m).is_some())
        .count();
    assert_eq!(pts.len(), expected, "returns vs analytic hits");
    assert!(box_hits >= 20, "the box gives {box_hits} returns");
    // World-frame points: the sensor-frame point turned by the yaw.
    let (s, c) = yaw.sin_cos();
    for (p, w) in pts.iter().zip(lidar.points_world()) {
        let q = p.position_m;
        let expect = [
            SENSOR[0] + c * q[0] - s * q[1],
            SENSOR[1] + s * q[0] + c * q[1],
            SENSOR[2] + q[2],
        ];
        for k in 0..3 {
            assert!((w[k] - expect[k]).abs() < 1e-9);
        }
    }
    println!("yaw {yaw:.3}: {} returns, {box_hits} on the box", pts.len());
    pts.iter().map(|p| (p.ray_index, p.range_m)).collect()
}

#[test]
fn box_ahead_without_noise_is_exact() {
    check_scan(0.0, [20.0, 0.0, 2.0], 0.0);
}

#[test]
fn box_ahead_with_noise_is_within_noise() {
    check_scan(0.0, [20.0, 0.0, 2.0], 0.02);
}

#[test]
fn yawed_sensor_sees_the_same_in_its_frame() {
    let a = check_scan(0.0, [20.0, 0.0, 2.0], 0.02);
    // The same box north of the sensor, seen with the sensor turned north.
    let b = check_scan(core::f64::consts::FRAC_PI_2, [0.0, 20.0, 2.0], 0.02);
    assert_eq!(a.len(), b.len());
    for ((ia, ra), (ib, rb)) in a.iter().zip(&b) {
        assert_eq!(ia, ib);
        assert!((ra - rb).abs() < 1e-9, "ray {ia}: {ra} vs {rb}");
    }
}

#[test]
fn noise_is_keyed_by_scan_and_ray_only() {
    let world = empty_world();
    let mut lidar = Lidar::new(LidarConfig::default()).expect("lidar");
    let a = lidar.scan(&world, SENSOR, 0.0, 7, 9).to_vec();
    let b = lidar.scan(&world, SENSOR, 0.0, 7, 9).to_vec();
    let c = lidar.scan(&world, SENSOR, 0.0, 8, 9).to_vec();
    assert!(!a.is_empty());
    assert_eq!(a, b, "same scan index and seed, same noise");
    assert_ne!(a, c, "another scan index, other noise");
    assert_ne!(
        lidar.start_azimuth_rad(7, 9),
        lidar.start_azimuth_rad(8, 9),
        "each revolution starts at its own azimuth"
    );
    assert!(lidar.start_azimuth_rad(7, 9) < core::f64::consts::TAU / 180.0);
    // Measured noise statistics on the ground returns.
    let n = a.len() as f64;
    let mean_err: f64 = a
        .iter()
        .map(|p| {
            let d = dir(&lidar, p.ray_index, 7, 9);
            p.range_m - (-SENSOR[2] / d[2])
        })
        .sum::<f64>()
        / n;
    assert!(mean_err.abs() < 0.01, "mean range error {mean_err}");
}

#[test]
fn bad_config_is_refused() {
    let cfg = LidarConfig {
        channels: 0,
        ..LidarConfig::default()
    };
    let e = Lidar::new(cfg).expect_err("zero channels");
    assert!(e.to_string().contains("lidar.channels"), "{e}");
    let cfg = LidarConfig {
        range_m: f64::NAN,
        ..LidarConfig::default()
    };
    assert!(cfg.validate().is_err());
    let parsed: Result<LidarConfig, _> = toml::from_str("channels = 8\nbogus = 1\n");
    assert!(parsed.is_err(), "unknown fields are refused");
    let parsed: LidarConfig = toml::from_str("channels = 8\n").expect("defaults fill in");
    assert_eq!(parsed.azimuth_steps, 180);
}
