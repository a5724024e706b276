//! `World::clearance` is the hull-to-surface distance: it matches the analytic
//! distance to a box and the ground, equals a brute-force parry distance query over
//! every collider (the AABB cut loses nothing), reaches 0 on contact, and rapier's
//! contact events name what the UAV touched.

use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ContactTarget, ObstacleClass, World, WorldConfig, WorldEvent};
use rapier3d::parry::query;

const HALF: [f64; 3] = [0.25, 0.25, 0.1];

fn empty_world() -> World {
    let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
    World::generate(&WorldConfig::empty(), &route, 1).expect("world")
}

#[test]
fn analytic_box_and_ground() {
    let mut world = empty_world();
    world
        .insert_box(
            ObstacleClass::Building,
            [10.0, 0.0, 5.0],
            [2.0, 3.0, 5.0],
            [0.0; 3],
        )
        .expect("box");
    let uav = world.insert_uav(0.9, HALF, [3.0, 1.0, 4.0]).expect("uav");
    let c = world.clearance(uav).expect("clearance");
    // Face x = 8 is 8 - 3 - 0.25 = 4.75 m from the hull; the ground 4 - 0.1 = 3.9 m.
    assert!((c.per_class[1] - 4.75).abs() < 1e-5, "{c:?}");
    assert!((c.per_class[0] - 3.9).abs() < 1e-5, "{c:?}");
    assert!(
        c.per_class[2].is_infinite()
            && c.per_class[3].is_infinite()
            && c.per_class[4].is_infinite()
    );
    assert!((c.min_m - 3.9).abs() < 1e-5);
    // Diagonal: hull edge (7.25, 3.25, z) to box edge (8, 3, z).
    world.set_uav_position(uav, [7.0, 3.5, 4.0]).expect("uav");
    let c = world.clearance(uav).expect("clearance");
    let expect = (0.75f64 * 0.75 + 0.25 * 0.25).sqrt();
    assert!((c.per_class[1] - expect).abs() < 1e-5, "{c:?} vs {expect}");
    // Rotated hull: 45 deg about z puts a corner 0.25 * sqrt(2) from the centre.
    world.set_uav_position(uav, [7.0, 0.0, 4.0]).expect("uav");
    let s = (std::f64::consts::PI / 8.0).sin();
    let cz = (std::f64::consts::PI / 8.0).cos();
    world.set_uav_rotation(uav, [0.0, 0.0, s, cz]).expect("uav");
    let c = world.clearance(uav).expect("clearance");
    let expect = 1.0 - 0.25 * std::f64::consts::SQRT_2;
    assert!(
        (c.per_class[1] - expect).abs() < 1e-5,
        "{} vs {expect}",
        c.per_class[1]
    );
}

#[test]
fn aabb_cut_equals_brute_force() {
    let cfg = WorldConfig::default();
    let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, 4).expect("route");
    let mut world = World::generate(&cfg, &route, 4).expect("world");
    let uav = world
        .insert_uav(0.9, HALF, route.point_at_arc(0.0).0)
        .expect("uav");
    for k in 0..3000 {
        let t = k as f64 * 0.01;
        world
            .set_uav_position(uav, route.point_at_arc(5.0 * t).0)
            .expect("uav");
        world.step(t, 0.01).expect("step");
        if k % 25 != 0 {
            continue;
        }
        let c = world.clearance(uav).expect("clearance");
        let phys = world.physics();
        let me = phys
            .colliders
            .iter()
            .find(|(_, co)| co.user_data >> 64 == 3)
            .map(|(_, co)| co)
            .expect("uav collider");
        let mut brute = [f64::INFINITY; 5];
        let class_of: Vec<ObstacleClass> = world.obstacles().map(|o| o.class).collect();
        for (_, co) in phys.colliders.iter() {
            let kind = co.user_data >> 64;
            if kind == 3 {
                continue;
            }
            let d = f64::from(
                query::distance(me.position(), me.shape(), co.position(), co.shape())
                    .expect("distance")
                    .distance,
            );
            let idx = if kind == 1 {
                0
            } else {
                class_of[(co.user_data & u128::from(u64::MAX)) as usize].clearance_index()
            };
            brute[idx] = brute[idx].min(d.max(0.0));
        }
        for (i, (mine, reference)) in c.per_class.iter().zip(brute).enumerate() {
            assert!(
                *mine == reference || (mine - reference).abs() < 1e-4,
                "t = {t}: class {i}: {mine} vs brute force {reference}"
            );
        }
    }
}

#[test]
fn contact_drives_clearance_to_zero_and_is_reported() {
    let mut world = empty_world();
    let car = world
        .insert_box(
            ObstacleClass::Vehicle,
            [10.0, 0.0, 0.75],
            [2.25, 0.9, 0.75],
            [-5.0, 0.0, 0.0],
        )
        .expect("car");
    // A UAV resting near the ground in the car's way.
    let uav = world.insert_uav(0.9, HALF, [0.0, 0.0, 1.0]).expect("uav");
    world
        .set_uav_force(uav, [0.0, 0.0, 0.9 * 9.81])
        .expect("hover");
    let mut touched_at = None;
    let mut min_clear = f64::INFINITY;
    for k in 0..300 {
        let t = k as f64 * 0.01;
        world.step(t, 0.01).expect("step");
        let c = world.clearance(uav).expect("clearance");
        min_clear = min_clear.min(c.per_class[2]);
        let started = world.events().iter().any(|e| {
            matches!(e, WorldEvent::ContactStarted { uav: u, target: ContactTarget::Obstacle(id) } if *u == uav && *id == car)
        });
        if started && touched_at.is_none() {
            touched_at = Some(t);
            assert!(
                c.per_class[2] <= 0.02,
                "contact event at clearance {}",
                c.per_class[2]
            );
            assert!(world.uav_in_contact(uav).expect("uav"));
        }
    }
    // The car's front reaches the hull after (10 - 2.25 - 0.25) / 5 = 1.5 s.
    let t = touched_at.expect("rapier reported the contact");
    assert!((t - 1.5).abs() < 0.05, "contact at {t} s");
    assert_eq!(min_clear, 0.0, "clearance reaches 0 on contact");
}
