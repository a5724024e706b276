//! A released falling object follows the physics integrator's discrete-time free fall
//! (semi-implicit Euler per rapier substep: v += g h; z += v h) to 1e-4 m over 2 s, and
//! the analytic z0 - g t^2 / 2 to within g t dt.

use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ObstacleClass, World, WorldConfig};

fn fall(substeps: u32) {
    let mut cfg = WorldConfig::empty();
    cfg.falling_object_count = 1;
    cfg.falling_object_lateral_offset_max_m = 0.0;
    cfg.physics_substeps = substeps;
    let route = PatrolRoute::new(vec![[-100.0, 0.0, 30.0], [100.0, 0.0, 30.0]]).expect("route");
    let mut world = World::generate(&cfg, &route, 11).expect("world");
    let obj = world
        .obstacles()
        .find(|o| o.class == ObstacleClass::FallingObject)
        .expect("one falling object");
    let (x0, y0, z0) = (obj.position[0], obj.position[1], obj.position[2]);
    assert!(z0 > 33.0, "parked above the route, z0 = {z0}");
    world.release_falling_object(obj.id).expect("release");

    // The integrator's gravity is f32; use the same value.
    let g = f64::from(world.config().gravity_mps2 as f32);
    let dt = 0.01;
    let h = dt / f64::from(substeps);
    let (mut v, mut z) = (0.0f64, z0);
    let mut worst_discrete: f64 = 0.0;
    let mut worst_analytic_ratio: f64 = 0.0;
    for k in 0..200 {
        world.step(k as f64 * dt, dt).expect("step");
        for _ in 0..substeps {
            v -= g * h;
            z += v * h;
        }
        let s = world
            .obstacles()
            .find(|o| o.id == obj.id)
            .expect("still there");
        let t = (k + 1) as f64 * dt;
        let e = (s.position[2] - z).abs();
        worst_discrete = worst_discrete.max(e);
        assert!(
            e < 1e-4,
            "substeps {substeps}, t = {t:.2}: z = {} vs discrete {z} (error {e:.2e})",
            s.position[2]
        );
        let analytic = z0 - 0.5 * g * t * t;
        let ea = (s.position[2] - analytic).abs();
        worst_analytic_ratio = worst_analytic_ratio.max(ea / (g * t * dt));
        assert!(
            ea <= g * t * dt,
            "t = {t:.2}: z = {} vs analytic {analytic}, error {ea} > g t dt = {}",
            s.position[2],
            g * t * dt
        );
        // f32 velocity: 4 x 200 rounded additions.
        assert!(
            (s.velocity[2] - v).abs() < 1e-3,
            "vz {} vs {v}",
            s.velocity[2]
        );
        assert_eq!(s.position[0], x0, "no sideways drift");
        assert_eq!(s.position[1], y0, "no sideways drift");
    }
    println!(
        "substeps {substeps}: worst |z - discrete| = {worst_discrete:.2e} m, worst |z - analytic| / (g t dt) = {worst_analytic_ratio:.3}"
    );
}

#[test]
fn free_fall_one_substep_is_semi_implicit_euler_at_dt() {
    fall(1);
}

#[test]
fn free_fall_default_substeps_is_semi_implicit_euler_at_dt_over_substeps() {
    fall(WorldConfig::default().physics_substeps);
}

#[test]
fn release_rule_fires_on_distance_only() {
    let mut cfg = WorldConfig::empty();
    cfg.falling_object_count = 1;
    let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
    let mut world = World::generate(&cfg, &route, 5).expect("world");
    let id = world
        .obstacles()
        .find(|o| o.class == ObstacleClass::FallingObject)
        .expect("object")
        .id;
    let (point, distance) = world.falling_object_release_rule(id).expect("rule");
    let uav = world
        .insert_uav(
            0.9,
            [0.25, 0.25, 0.1],
            [point[0] - distance - 1.0, point[1], point[2]],
        )
        .expect("uav");
    world.step(0.0, 0.01).expect("step");
    assert_eq!(world.falling_object_released_at(id).expect("id"), None);
    world
        .set_uav_position(uav, [point[0] - distance + 0.01, point[1], point[2]])
        .expect("move");
    world.step(0.01, 0.01).expect("step");
    assert_eq!(
        world.falling_object_released_at(id).expect("id"),
        Some(0.01)
    );
    assert!(
        world
            .events()
            .iter()
            .any(|e| matches!(e, aeps_sim::world::WorldEvent::Released { id: i, .. } if *i == id))
    );
}
