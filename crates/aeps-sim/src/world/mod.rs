//! The physical world of a mission: a rapier3d scene of ground, buildings, vehicles,
//! falling objects and other UAVs, generated from a seed, plus the ego UAV's body.
//!
//! Frame: ENU (x east, y north, z up), SI units; the ground is the plane `z = 0`.
//!
//! Everything random is keyed per entity ([`crate::seeds::noise::entity_rng`] with the
//! entity's stream and index), so a world is a pure function of
//! `(config, route, seed)`, and two missions flying different paths through the same
//! seeded world meet the same obstacles with the same parameters. Moving obstacles are
//! scheduled by *time* on the route: an obstacle meant to meet the UAV at route arc `s`
//! is there at `t = encounter_time_offset_s + s / nominal_speed_mps` plus a seeded
//! jitter. Falling objects wait, parked, above a point of the route and are released
//! when any UAV comes within their seeded release distance of that point.
//!
//! The files follow the life of a world: [`WorldConfig`] (`config.rs`) is generated
//! into bodies (`generate.rs`, over the obstacle and UAV bodies of `obstacle.rs` and
//! `uav.rs`), which [`World::step`] (here) moves; after a step the world answers
//! contacts (`contact.rs`), clearances (`clearance.rs`), rays (`raycast.rs`, over
//! `geometry.rs`) and encounters (`encounters.rs`). The route and street grid are in
//! [`route`].

mod clearance;
mod config;
mod contact;
mod encounters;
mod generate;
pub(crate) mod geometry;
mod obstacle;
mod raycast;
pub mod route;
mod uav;

pub use clearance::Clearance;
pub use config::{MAX_OBSTACLES, WorldConfig};
pub use contact::ContactTarget;
pub use encounters::EncounterCounter;
pub use generate::{BVH_OPTIMIZER_MIN_MOVING, MOVER_MARGIN_M, PARKING_SPREAD_M};
pub use obstacle::{ObstacleClass, ObstacleState};
pub use raycast::RayHit;
pub use uav::UavHandle;

use crate::Error;
use crate::world::contact::EventSink;
use crate::world::geometry::{OrientedBox, StaticScene, dot, sub};
use crate::world::obstacle::{Motion, Obstacle};
use crate::world::route::StreetGrid;
use crate::world::uav::UavBody;
use rapier3d::prelude::*;

/// The generated world: rapier physics plus the schedules of its moving obstacles.
pub struct World {
    cfg: WorldConfig,
    grid: StreetGrid,
    physics: PhysicsWorld,
    obstacles: Vec<Obstacle>,
    uavs: Vec<UavBody>,
    static_scene: StaticScene,
    /// Oriented boxes of all non-building obstacles, refreshed after every step.
    dynamic_boxes: Vec<OrientedBox>,
    events: Vec<WorldEvent>,
    sink: EventSink,
    time_s: f64,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("obstacles", &self.obstacles.len())
            .field("uavs", &self.uavs.len())
            .field("time_s", &self.time_s)
            .finish_non_exhaustive()
    }
}

impl World {
    /// Advances the world from `t_s` to `t_s + dt_s`: releases the falling objects
    /// whose release rule fires for the UAV positions at `t_s`, moves the kinematic
    /// obstacles to their scheduled poses at `t_s + dt_s`, and steps rapier by `dt_s`.
    /// Events of the step are in [`World::events`].
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `t_s` is not finite or `dt_s` not in `(0, 1]` s.
    pub fn step(&mut self, t_s: f64, dt_s: f64) -> Result<(), Error> {
        if !(t_s.is_finite() && dt_s > 0.0 && dt_s <= 1.0) {
            return Err(Error::InvalidArgument(format!(
                "step needs a finite t_s and dt_s in (0, 1] s, got t_s = {t_s}, dt_s = {dt_s}"
            )));
        }
        self.events.clear();
        self.time_s = t_s;
        // Releases, judged on the UAV positions at the start of the step.
        for k in 0..self.obstacles.len() {
            let Motion::Falling(f) = self.obstacles[k].motion else {
                continue;
            };
            if f.released_at_s.is_some() {
                continue;
            }
            let close = self.uavs.iter().any(|u| {
                self.physics.bodies.get(u.body).is_some_and(|rb| {
                    let p = f3(rb.translation());
                    let d = sub(p, f.release_point);
                    dot(d, d).sqrt() <= f.release_distance_m
                })
            });
            if close {
                self.release_index(k, t_s);
            }
        }
        // Scheduled kinematic motion.
        let t_next = t_s + dt_s;
        for o in &self.obstacles {
            let Motion::Mover(path) = o.motion else {
                continue;
            };
            if path.travel(t_s) == path.travel(t_next)
                && path.travel(t_s) == path.travel(t_s - dt_s)
            {
                continue;
            }
            if let Some(rb) = self.physics.bodies.get_mut(o.body) {
                rb.set_next_kinematic_position(Pose::from_parts(
                    v3(path.position(t_next)),
                    yaw_rotation(path.dir),
                ));
            }
        }
        self.physics.integration_parameters.dt = dt_s as f32;
        self.physics.step_with_events(&(), &self.sink);
        self.time_s = t_next;
        self.collect_contact_events();
        self.refresh_after_motion();
        Ok(())
    }

    fn release_index(&mut self, k: usize, t_s: f64) {
        let o = &mut self.obstacles[k];
        let Motion::Falling(ref mut f) = o.motion else {
            return;
        };
        if f.released_at_s.is_some() {
            return;
        }
        f.released_at_s = Some(t_s);
        let v0 = f.release_velocity;
        if let Some(rb) = self.physics.bodies.get_mut(o.body) {
            rb.set_body_type(RigidBodyType::Dynamic, true);
            rb.set_linvel(v3(v0), true);
        }
        self.events.push(WorldEvent::Released { id: o.id, t_s });
    }

    /// Events of the last step (releases, UAV contacts).
    #[must_use]
    pub fn events(&self) -> &[WorldEvent] {
        &self.events
    }

    /// The configuration the world was generated from.
    #[must_use]
    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    /// The street grid.
    #[must_use]
    pub fn street_grid(&self) -> &StreetGrid {
        &self.grid
    }

    /// Time reached by the last step (s); 0 before the first.
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The gravity vector (m/s^2).
    #[must_use]
    pub fn gravity_mps2(&self) -> [f64; 3] {
        [0.0, 0.0, -self.cfg.gravity_mps2]
    }

    /// Read-only access to the rapier world (bodies, colliders, query pipeline).
    #[must_use]
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    /// Number of obstacles (ids are `0..obstacle_count()`).
    #[must_use]
    pub fn obstacle_count(&self) -> usize {
        self.obstacles.len()
    }
}

/// Something that happened during the last [`World::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WorldEvent {
    /// A falling object was released (at the start of the step at `t_s`).
    Released {
        /// The object's id.
        id: u32,
        /// Time of release (s).
        t_s: f64,
    },
    /// Rapier reported that a UAV started touching something.
    ContactStarted {
        /// The UAV.
        uav: UavHandle,
        /// What it touched.
        target: ContactTarget,
    },
    /// Rapier reported that a UAV stopped touching something.
    ContactStopped {
        /// The UAV.
        uav: UavHandle,
        /// What it was touching.
        target: ContactTarget,
    },
}

// The world's `f64` arrays to and from rapier's `f32` types, and their checks.

fn v3(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

fn f3(v: Vector) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

fn finite3(what: &str, p: [f64; 3]) -> Result<(), Error> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(Error::InvalidArgument(format!(
            "{what} must be finite, got {p:?}"
        )))
    }
}

/// A rapier rotation as the unit quaternion `[x, y, z, w]`.
fn xyzw(q: Rotation) -> [f64; 4] {
    [
        f64::from(q.x),
        f64::from(q.y),
        f64::from(q.z),
        f64::from(q.w),
    ]
}

fn yaw_rotation(dir: [f64; 3]) -> Rotation {
    Rotation::from_rotation_z(dir[1].atan2(dir[0]) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::route::PatrolRoute;

    const HULL: [f64; 3] = [0.25, 0.25, 0.125];

    #[test]
    fn a_step_needs_usable_times_and_advances_the_clock() {
        let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
        let mut world = World::generate(&WorldConfig::empty(), &route, 1).expect("world");
        assert_eq!(world.time_s(), 0.0);
        assert_eq!(world.gravity_mps2(), [0.0, 0.0, -9.81]);
        for (t, dt) in [
            (f64::NAN, 0.01),
            (0.0, 0.0),
            (0.0, -0.01),
            (0.0, 1.5),
            (0.0, f64::NAN),
        ] {
            assert!(
                matches!(world.step(t, dt), Err(Error::InvalidArgument(_))),
                "t {t}, dt {dt}"
            );
        }
        assert_eq!(world.time_s(), 0.0, "a refused step changes nothing");
        world.step(2.0, 0.5).expect("step");
        assert_eq!(world.time_s(), 2.5);
    }

    #[test]
    fn movers_follow_their_schedule() {
        let cfg = WorldConfig {
            vehicle_count: 10,
            uav_count: 10,
            ..WorldConfig::empty()
        };
        let route = PatrolRoute::along_streets(&cfg, 400.0, 10.0, 6).expect("route");
        let mut world = World::generate(&cfg, &route, 6).expect("world");
        let dt = 0.05;
        let mut moved = 0;
        for k in 0..400 {
            world.step(f64::from(k) * dt, dt).expect("step");
            if k % 100 != 99 {
                continue;
            }
            let t = world.time_s();
            for (o, s) in world.obstacles.iter().zip(world.obstacles()) {
                let Motion::Mover(path) = o.motion else {
                    panic!("{:?} {} is no mover", o.class, o.id);
                };
                // Poses go through rapier's f32.
                let p = path.position(t);
                assert!(
                    sub(s.position, p)
                        .iter()
                        .all(|d| d.abs() < 1e-3 * (1.0 + p[0].abs() + p[1].abs())),
                    "{:?} {} at t = {t}: {:?} vs the schedule's {p:?}",
                    o.class,
                    o.id,
                    s.position
                );
                assert_eq!(s.velocity, path.velocity(t));
                moved += usize::from(s.velocity != [0.0; 3]);
            }
        }
        assert!(moved > 0, "no mover was ever under way");
    }

    #[test]
    fn a_falling_object_is_released_when_a_uav_comes_close() {
        let cfg = WorldConfig {
            falling_object_count: 1,
            ..WorldConfig::empty()
        };
        let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
        let mut world = World::generate(&cfg, &route, 3).expect("world");
        let (point, distance) = world.falling_object_release_rule(0).expect("rule");
        let z0 = world.obstacles().next().expect("object").position[2];
        let uav = world
            .insert_uav(1.0, HULL, [point[0] - distance - 0.5, point[1], point[2]])
            .expect("uav");
        world.step(0.0, 0.01).expect("step");
        assert_eq!(world.events(), [], "out of reach");
        assert_eq!(world.falling_object_released_at(0).expect("object"), None);
        // Judged at the start of the step, on the UAV's position then.
        world
            .set_uav_position(uav, [point[0] - distance + 0.01, point[1], point[2]])
            .expect("uav");
        world.step(0.01, 0.01).expect("step");
        assert_eq!(world.events(), [WorldEvent::Released { id: 0, t_s: 0.01 }]);
        assert_eq!(
            world.falling_object_released_at(0).expect("object"),
            Some(0.01)
        );
        // Once: releasing again changes nothing, and the next step has no event.
        world.release_falling_object(0).expect("object");
        world.step(0.02, 0.01).expect("step");
        assert_eq!(world.events(), []);
        assert_eq!(
            world.falling_object_released_at(0).expect("object"),
            Some(0.01)
        );
        for k in 3..50 {
            world.step(f64::from(k) * 0.01, 0.01).expect("step");
        }
        let s = world.obstacles().next().expect("object");
        assert!(
            s.position[2] < z0 - 1.0 && s.velocity[2] < -4.0,
            "{s:?} from z {z0}"
        );
    }
}
