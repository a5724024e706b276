//! The UAV bodies inserted into the world ([`World::insert_uav`]): dynamic cuboids the
//! caller drives by force and attitude, and their state.

use super::{World, f3, finite3, v3, xyzw};
use crate::Error;
use crate::world::contact::TAG_UAV;
use rapier3d::prelude::*;

/// A UAV body inserted with [`World::insert_uav`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct UavHandle(pub(super) usize);

impl UavHandle {
    /// Index of the UAV in insertion order.
    #[must_use]
    pub fn index(self) -> usize {
        self.0
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) struct UavBody {
    pub(super) body: RigidBodyHandle,
    pub(super) collider: ColliderHandle,
}

impl World {
    /// Inserts a UAV: a dynamic cuboid body of `mass_kg` with half extents
    /// `half_extents_m`, at `position`, under gravity, with its rotation locked (the
    /// caller drives attitude with [`World::set_uav_rotation`]) and collision events on.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a mass outside `(0, 10000]` kg, half extents
    /// outside `(0, 10]` m or a non-finite position.
    pub fn insert_uav(
        &mut self,
        mass_kg: f64,
        half_extents_m: [f64; 3],
        position: [f64; 3],
    ) -> Result<UavHandle, Error> {
        if !(mass_kg > 0.0 && mass_kg <= 1e4) {
            return Err(Error::InvalidArgument(format!(
                "UAV mass_kg must be in (0, 10000] kg, got {mass_kg}"
            )));
        }
        if !half_extents_m.iter().all(|h| *h > 0.0 && *h <= 10.0) {
            return Err(Error::InvalidArgument(format!(
                "UAV half_extents_m must be in (0, 10] m, got {half_extents_m:?}"
            )));
        }
        finite3("UAV position", position)?;
        let index = self.uavs.len();
        let body = RigidBodyBuilder::dynamic()
            .translation(v3(position))
            .lock_rotations()
            .can_sleep(false);
        let collider = ColliderBuilder::cuboid(
            half_extents_m[0] as f32,
            half_extents_m[1] as f32,
            half_extents_m[2] as f32,
        )
        .mass(mass_kg as f32)
        .user_data(TAG_UAV | index as u128)
        .active_events(ActiveEvents::COLLISION_EVENTS);
        let (body, collider) = self.physics.insert(body, collider);
        self.uavs.push(UavBody { body, collider });
        self.physics.detect_collisions(&(), &());
        Ok(UavHandle(index))
    }

    pub(super) fn uav(&self, h: UavHandle) -> Result<&UavBody, Error> {
        self.uavs.get(h.0).ok_or(Error::UnknownUav(h.0))
    }

    fn uav_body_mut(&mut self, h: UavHandle) -> Result<&mut RigidBody, Error> {
        let body = self.uav(h)?.body;
        self.physics
            .bodies
            .get_mut(body)
            .ok_or(Error::UnknownUav(h.0))
    }

    fn uav_body(&self, h: UavHandle) -> Result<&RigidBody, Error> {
        let body = self.uav(h)?.body;
        self.physics.bodies.get(body).ok_or(Error::UnknownUav(h.0))
    }

    /// Sets the external force on a UAV (N, world frame), held for every following
    /// step until set again (gravity is added by the world).
    ///
    /// # Errors
    /// [`Error::UnknownUav`], or [`Error::InvalidArgument`] if not finite.
    pub fn set_uav_force(&mut self, h: UavHandle, force_n: [f64; 3]) -> Result<(), Error> {
        finite3("UAV force", force_n)?;
        let rb = self.uav_body_mut(h)?;
        rb.reset_forces(true);
        rb.add_force(v3(force_n), true);
        Ok(())
    }

    /// Sets a UAV's attitude (unit quaternion `[x, y, z, w]`, normalised here) and zeroes
    /// its angular velocity.
    ///
    /// # Errors
    /// [`Error::UnknownUav`], or [`Error::InvalidArgument`] if not finite or
    /// of zero norm.
    pub fn set_uav_rotation(&mut self, h: UavHandle, q_xyzw: [f64; 4]) -> Result<(), Error> {
        let n = q_xyzw.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9) {
            return Err(Error::InvalidArgument(format!(
                "UAV rotation must be a finite non-zero quaternion, got {q_xyzw:?}"
            )));
        }
        let q = Rotation::from_xyzw(
            (q_xyzw[0] / n) as f32,
            (q_xyzw[1] / n) as f32,
            (q_xyzw[2] / n) as f32,
            (q_xyzw[3] / n) as f32,
        );
        let rb = self.uav_body_mut(h)?;
        rb.set_rotation(q, true);
        rb.set_angvel(Vector::ZERO, true);
        Ok(())
    }

    /// Teleports a UAV (m). For initial placement and kinematic tests.
    ///
    /// # Errors
    /// [`Error::UnknownUav`], or [`Error::InvalidArgument`] if not finite.
    pub fn set_uav_position(&mut self, h: UavHandle, position: [f64; 3]) -> Result<(), Error> {
        finite3("UAV position", position)?;
        self.uav_body_mut(h)?.set_translation(v3(position), true);
        Ok(())
    }

    /// Sets a UAV's linear velocity (m/s).
    ///
    /// # Errors
    /// [`Error::UnknownUav`], or [`Error::InvalidArgument`] if not finite.
    pub fn set_uav_velocity(&mut self, h: UavHandle, velocity: [f64; 3]) -> Result<(), Error> {
        finite3("UAV velocity", velocity)?;
        self.uav_body_mut(h)?.set_linvel(v3(velocity), true);
        Ok(())
    }

    /// A UAV's position (m).
    ///
    /// # Errors
    /// [`Error::UnknownUav`].
    pub fn uav_position(&self, h: UavHandle) -> Result<[f64; 3], Error> {
        Ok(f3(self.uav_body(h)?.translation()))
    }

    /// A UAV's linear velocity (m/s).
    ///
    /// # Errors
    /// [`Error::UnknownUav`].
    pub fn uav_velocity(&self, h: UavHandle) -> Result<[f64; 3], Error> {
        Ok(f3(self.uav_body(h)?.linvel()))
    }

    /// A UAV's attitude, unit quaternion `[x, y, z, w]`.
    ///
    /// # Errors
    /// [`Error::UnknownUav`].
    pub fn uav_rotation(&self, h: UavHandle) -> Result<[f64; 4], Error> {
        Ok(xyzw(*self.uav_body(h)?.rotation()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::WorldConfig;
    use crate::world::route::PatrolRoute;

    const HULL: [f64; 3] = [0.25, 0.25, 0.125];

    fn empty_world() -> World {
        let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
        World::generate(&WorldConfig::empty(), &route, 1).expect("world")
    }

    #[test]
    fn a_uav_holds_what_it_is_set_to() {
        let mut world = empty_world();
        let a = world.insert_uav(1.0, HULL, [0.0, 0.0, 5.0]).expect("uav");
        let b = world.insert_uav(1.0, HULL, [10.0, 0.0, 5.0]).expect("uav");
        assert_eq!((a.index(), b.index()), (0, 1));
        world
            .set_uav_position(b, [1.5, -2.0, 7.25])
            .expect("position");
        world
            .set_uav_velocity(b, [0.5, 0.25, -1.0])
            .expect("velocity");
        assert_eq!(world.uav_position(b).expect("b"), [1.5, -2.0, 7.25]);
        assert_eq!(world.uav_velocity(b).expect("b"), [0.5, 0.25, -1.0]);
        assert_eq!(world.uav_position(a).expect("a"), [0.0, 0.0, 5.0]);
        // Attitudes are normalised.
        world
            .set_uav_rotation(b, [0.0, 0.0, 0.0, 2.0])
            .expect("rotation");
        assert_eq!(world.uav_rotation(b).expect("b"), [0.0, 0.0, 0.0, 1.0]);
        world
            .set_uav_rotation(b, [0.0, 0.0, 3.0, 4.0])
            .expect("rotation");
        let q = world.uav_rotation(b).expect("b");
        assert!(
            (q[2] - 0.6).abs() < 1e-6 && (q[3] - 0.8).abs() < 1e-6,
            "{q:?}"
        );
    }

    #[test]
    fn a_force_against_gravity_holds_a_uav_aloft() {
        let mut world = empty_world();
        let (m, g) = (2.0, world.config().gravity_mps2);
        let hover = world.insert_uav(m, HULL, [0.0, 0.0, 5.0]).expect("uav");
        let drop = world.insert_uav(m, HULL, [5.0, 0.0, 5.0]).expect("uav");
        // Set once, held for every following step: 1 s of steps.
        world
            .set_uav_force(hover, [0.0, 0.0, m * g])
            .expect("force");
        world.set_uav_force(drop, [0.0; 3]).expect("force");
        for k in 0..100 {
            world.step(f64::from(k) * 0.01, 0.01).expect("step");
        }
        let z = world.uav_position(hover).expect("hover")[2];
        assert!((z - 5.0).abs() < 1e-3, "hovering UAV at {z}");
        let v = world.uav_velocity(drop).expect("drop")[2];
        assert!((v + g).abs() < 1e-3, "free fall at {v} m/s after 1 s");
    }

    #[test]
    #[ignore = "known bug: an inserted UAV stays still (rapier does not simulate it) until \
                a force is set; fixing it is not a pure refactor"]
    fn an_inserted_uav_falls_before_any_force_is_set() {
        let mut world = empty_world();
        let uav = world.insert_uav(1.0, HULL, [0.0, 0.0, 5.0]).expect("uav");
        for k in 0..100 {
            world.step(f64::from(k) * 0.01, 0.01).expect("step");
        }
        let v = world.uav_velocity(uav).expect("uav")[2];
        assert!(v < -9.0, "still at {v} m/s after 1 s under gravity");
    }

    #[test]
    fn bad_uav_input_is_refused() {
        let mut world = empty_world();
        let ok = [0.0, 0.0, 5.0];
        for (mass, half, p) in [
            (0.0, HULL, ok),
            (f64::NAN, HULL, ok),
            (1e5, HULL, ok),
            (1.0, [0.0, 0.25, 0.125], ok),
            (1.0, [0.25, 0.25, 11.0], ok),
            (1.0, HULL, [0.0, f64::NAN, 5.0]),
        ] {
            assert!(
                matches!(
                    world.insert_uav(mass, half, p),
                    Err(Error::InvalidArgument(_))
                ),
                "{mass} {half:?} {p:?}"
            );
        }
        let h = world.insert_uav(1.0, HULL, ok).expect("uav");
        assert_eq!(h.index(), 0, "refused UAVs take no handle");
        let nan = [f64::NAN, 0.0, 0.0];
        assert!(matches!(
            world.set_uav_force(h, nan),
            Err(Error::InvalidArgument(_))
        ));
        assert!(matches!(
            world.set_uav_position(h, nan),
            Err(Error::InvalidArgument(_))
        ));
        assert!(matches!(
            world.set_uav_velocity(h, nan),
            Err(Error::InvalidArgument(_))
        ));
        assert!(matches!(
            world.set_uav_rotation(h, [0.0; 4]),
            Err(Error::InvalidArgument(_))
        ));
        let unknown = UavHandle(1);
        assert!(matches!(
            world.uav_position(unknown),
            Err(Error::UnknownUav(1))
        ));
        assert!(matches!(
            world.uav_velocity(unknown),
            Err(Error::UnknownUav(1))
        ));
        assert!(matches!(
            world.uav_rotation(unknown),
            Err(Error::UnknownUav(1))
        ));
        assert!(matches!(
            world.set_uav_position(unknown, ok),
            Err(Error::UnknownUav(1))
        ));
    }
}
