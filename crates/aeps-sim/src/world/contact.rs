//! Contacts: what a UAV touches, as rapier reports it (collision events of a step and
//! active contact pairs), and the collider tags that name the touched thing.

use super::{UavHandle, World, WorldEvent};
use crate::Error;
use rapier3d::prelude::*;
use std::sync::Mutex;

/// What a UAV touched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactTarget {
    /// The ground plane.
    Ground,
    /// An obstacle, by id.
    Obstacle(u32),
    /// Another UAV inserted with [`World::insert_uav`].
    Uav(UavHandle),
}

/// Collects rapier's collision events during a step.
#[derive(Default)]
pub(super) struct EventSink {
    pub(super) events: Mutex<Vec<CollisionEvent>>,
}

impl EventHandler for EventSink {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if let Ok(mut v) = self.events.lock() {
            v.push(event);
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

// Collider user-data tags: kind in the high 64 bits, index in the low.
pub(super) const TAG_GROUND: u128 = 1 << 64;
pub(super) const TAG_OBSTACLE: u128 = 2 << 64;
pub(super) const TAG_UAV: u128 = 3 << 64;

fn decode_tag(tag: u128) -> Option<ContactTarget> {
    let index = (tag & u128::from(u64::MAX)) as u64;
    match tag >> 64 {
        1 => Some(ContactTarget::Ground),
        2 => Some(ContactTarget::Obstacle(index as u32)),
        3 => Some(ContactTarget::Uav(UavHandle(index as usize))),
        _ => None,
    }
}

impl World {
    /// Whether rapier holds an active contact between the UAV and anything, after the
    /// last step.
    ///
    /// # Errors
    /// [`Error::UnknownUav`].
    pub fn uav_in_contact(&self, h: UavHandle) -> Result<bool, Error> {
        let collider = self.uav(h)?.collider;
        Ok(self
            .physics
            .narrow_phase
            .contact_pairs_with(collider)
            .any(|p| p.has_any_active_contact()))
    }

    /// What collider `h` stands for, from its tag.
    pub(super) fn contact_target(&self, h: ColliderHandle) -> Option<ContactTarget> {
        self.physics
            .colliders
            .get(h)
            .and_then(|c| decode_tag(c.user_data))
    }

    pub(super) fn collect_contact_events(&mut self) {
        let mut raw = match self.sink.events.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(_) => return,
        };
        for e in raw.drain(..) {
            let (h1, h2, started) = match e {
                CollisionEvent::Started(a, b, _) => (a, b, true),
                CollisionEvent::Stopped(a, b, _) => (a, b, false),
            };
            for (me, other) in [(h1, h2), (h2, h1)] {
                if let (Some(ContactTarget::Uav(uav)), Some(target)) =
                    (self.contact_target(me), self.contact_target(other))
                {
                    self.events.push(if started {
                        WorldEvent::ContactStarted { uav, target }
                    } else {
                        WorldEvent::ContactStopped { uav, target }
                    });
                }
            }
        }
        if let Ok(mut v) = self.sink.events.lock() {
            // Keep the buffer's capacity for the next step.
            *v = raw;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::route::PatrolRoute;
    use crate::world::{ObstacleClass, WorldConfig};

    const HULL: [f64; 3] = [0.25, 0.25, 0.125];

    fn empty_world() -> World {
        let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
        World::generate(&WorldConfig::empty(), &route, 1).expect("world")
    }

    #[test]
    fn tags_decode_to_what_they_name() {
        assert_eq!(decode_tag(TAG_GROUND), Some(ContactTarget::Ground));
        assert_eq!(
            decode_tag(TAG_OBSTACLE | 4999),
            Some(ContactTarget::Obstacle(4999))
        );
        assert_eq!(
            decode_tag(TAG_UAV | 7),
            Some(ContactTarget::Uav(UavHandle(7)))
        );
        assert_eq!(decode_tag(0), None);
        assert_eq!(decode_tag(4 << 64), None);
    }

    #[test]
    fn every_collider_names_its_body() {
        let mut world = empty_world();
        let id = world
            .insert_box(
                ObstacleClass::Building,
                [0.0, 0.0, 5.0],
                [1.0, 1.0, 5.0],
                [0.0; 3],
            )
            .expect("building");
        let uav = world.insert_uav(1.0, HULL, [5.0, 0.0, 5.0]).expect("uav");
        let mut targets: Vec<_> = world
            .physics
            .colliders
            .iter()
            .map(|(h, _)| world.contact_target(h))
            .collect();
        targets.sort_by_key(|t| format!("{t:?}"));
        assert_eq!(
            targets,
            [
                Some(ContactTarget::Ground),
                Some(ContactTarget::Obstacle(id)),
                Some(ContactTarget::Uav(uav)),
            ]
        );
    }

    #[test]
    fn contact_starts_and_stops_with_what_was_touched() {
        let mut world = empty_world();
        let uav = world.insert_uav(1.0, HULL, [0.0, 0.0, 5.0]).expect("uav");
        let far = world.insert_uav(1.0, HULL, [20.0, 0.0, 5.0]).expect("uav");
        // A vehicle driving at 10 m/s through the UAV's place, its face 0.25 m away.
        let car = world
            .insert_box(
                ObstacleClass::Vehicle,
                [-1.5, 0.0, 5.0],
                [1.0, 1.0, 1.0],
                [10.0, 0.0, 0.0],
            )
            .expect("vehicle");
        let started = WorldEvent::ContactStarted {
            uav,
            target: ContactTarget::Obstacle(car),
        };
        let stopped = WorldEvent::ContactStopped {
            uav,
            target: ContactTarget::Obstacle(car),
        };
        let mut seen = Vec::new();
        for k in 0..100 {
            // Hold the UAV in place: the car passes through it.
            world.set_uav_position(uav, [0.0, 0.0, 5.0]).expect("uav");
            world.set_uav_velocity(uav, [0.0; 3]).expect("uav");
            world.step(f64::from(k) * 0.01, 0.01).expect("step");
            if world.events().contains(&started) {
                assert!(world.uav_in_contact(uav).expect("uav"));
            }
            seen.extend(world.events().iter().copied());
        }
        assert_eq!(
            seen.iter().filter(|e| **e == started).count(),
            1,
            "{seen:?}"
        );
        assert!(seen.contains(&stopped), "{seen:?}");
        assert!(!world.uav_in_contact(far).expect("far"));
        assert!(matches!(
            world.uav_in_contact(UavHandle(2)),
            Err(Error::UnknownUav(2))
        ));
    }

    #[test]
    fn landing_touches_the_ground() {
        let mut world = empty_world();
        let uav = world.insert_uav(1.0, HULL, [0.0, 0.0, 1.0]).expect("uav");
        world.step(0.0, 0.01).expect("step");
        assert_eq!(world.events(), [], "in the air");
        world.set_uav_position(uav, [0.0, 0.0, 0.1]).expect("uav");
        world.step(0.01, 0.01).expect("step");
        assert_eq!(
            world.events(),
            [WorldEvent::ContactStarted {
                uav,
                target: ContactTarget::Ground
            }]
        );
    }
}
