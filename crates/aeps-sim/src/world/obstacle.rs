//! The obstacles of the world: what they are ([`ObstacleClass`]), how they move (a
//! street run, a parked or falling object, or nothing), their rapier bodies, and the
//! boxes scripted scenes add with [`World::insert_box`].

use super::{World, f3, finite3, v3, xyzw, yaw_rotation};
use crate::Error;
use crate::world::MAX_OBSTACLES;
use crate::world::contact::TAG_OBSTACLE;
use crate::world::geometry::dot;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// What an obstacle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ObstacleClass {
    /// A building: a fixed box standing on the ground.
    Building,
    /// A car driving the streets (kinematic).
    Vehicle,
    /// A dustbin, pot or box that drops from above the route (dynamic once released).
    FallingObject,
    /// Another UAV flying the streets (kinematic).
    Uav,
}

impl ObstacleClass {
    /// Index of this class in [`Clearance::per_class`] (0 is the ground).
    #[must_use]
    pub const fn clearance_index(self) -> usize {
        match self {
            Self::Building => 1,
            Self::Vehicle => 2,
            Self::FallingObject => 3,
            Self::Uav => 4,
        }
    }

    /// Whether obstacles of this class move (everything but buildings).
    #[must_use]
    pub const fn is_dynamic(self) -> bool {
        !matches!(self, Self::Building)
    }
}

/// The state of one obstacle, for telemetry (ground truth: never for the planner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleState {
    /// Stable id: buildings first, then vehicles, falling objects, other UAVs, then
    /// boxes added with [`World::insert_box`].
    pub id: u32,
    /// What it is.
    pub class: ObstacleClass,
    /// Centre of the box (m).
    pub position: [f64; 3],
    /// Linear velocity (m/s).
    pub velocity: [f64; 3],
    /// Half extents of the box in its own frame (m).
    pub half_extents: [f64; 3],
    /// Orientation as a unit quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

/// Straight-line motion along a street, clamped to its ends.
#[derive(Clone, Copy, Debug)]
pub(super) struct MoverPath {
    /// Position at the meeting time.
    pub(super) anchor: [f64; 3],
    /// Unit direction of travel.
    pub(super) dir: [f64; 3],
    pub(super) speed_mps: f64,
    pub(super) t_meet_s: f64,
    /// Travel limits relative to the anchor (m).
    pub(super) u_min: f64,
    pub(super) u_max: f64,
}

impl MoverPath {
    pub(super) fn travel(&self, t_s: f64) -> f64 {
        (self.speed_mps * (t_s - self.t_meet_s)).clamp(self.u_min, self.u_max)
    }

    pub(super) fn position(&self, t_s: f64) -> [f64; 3] {
        let u = self.travel(t_s);
        [
            self.anchor[0] + u * self.dir[0],
            self.anchor[1] + u * self.dir[1],
            self.anchor[2] + u * self.dir[2],
        ]
    }

    pub(super) fn velocity(&self, t_s: f64) -> [f64; 3] {
        let u = self.speed_mps * (t_s - self.t_meet_s);
        if u > self.u_min && u < self.u_max {
            [
                self.speed_mps * self.dir[0],
                self.speed_mps * self.dir[1],
                self.speed_mps * self.dir[2],
            ]
        } else {
            [0.0; 3]
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) struct FallingState {
    pub(super) release_point: [f64; 3],
    pub(super) release_distance_m: f64,
    pub(super) release_velocity: [f64; 3],
    pub(super) released_at_s: Option<f64>,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Motion {
    Static,
    Mover(MoverPath),
    Falling(FallingState),
}

#[derive(Clone, Debug)]
pub(super) struct Obstacle {
    pub(super) id: u32,
    pub(super) class: ObstacleClass,
    pub(super) body: RigidBodyHandle,
    pub(super) collider: ColliderHandle,
    pub(super) half_extents: [f64; 3],
    pub(super) motion: Motion,
}

impl World {
    pub(super) fn add_obstacle(
        &mut self,
        class: ObstacleClass,
        builder: RigidBodyBuilder,
        center: [f64; 3],
        rotation: Rotation,
        half_extents: [f64; 3],
        mass_kg: Option<f64>,
        motion: Motion,
    ) -> u32 {
        let id = self.obstacles.len() as u32;
        let body = builder
            .pose(Pose::from_parts(v3(center), rotation))
            .can_sleep(!matches!(motion, Motion::Mover(_)));
        let mut collider = ColliderBuilder::cuboid(
            half_extents[0] as f32,
            half_extents[1] as f32,
            half_extents[2] as f32,
        )
        .user_data(TAG_OBSTACLE | u128::from(id));
        if let Some(m) = mass_kg {
            collider = collider.mass(m as f32);
        }
        let (body, collider) = self.physics.insert(body, collider);
        self.obstacles.push(Obstacle {
            id,
            class,
            body,
            collider,
            half_extents,
            motion,
        });
        id
    }

    /// Adds a box to the world, at `center` now (at [`World::time_s`]):
    /// - [`ObstacleClass::Building`]: a fixed box (`velocity` is ignored);
    /// - [`ObstacleClass::Vehicle`] / [`ObstacleClass::Uav`]: a kinematic box moving at
    ///   constant `velocity` forever;
    /// - [`ObstacleClass::FallingObject`]: a free dynamic box of
    ///   `falling_object_mass_kg`, starting with `velocity`.
    ///
    /// For tests and scripted scenes. Returns the new obstacle's id.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for non-finite input, half extents outside
    /// `(0, 1000]` m, or a world already holding [`MAX_OBSTACLES`] obstacles.
    pub fn insert_box(
        &mut self,
        class: ObstacleClass,
        center: [f64; 3],
        half_extents: [f64; 3],
        velocity: [f64; 3],
    ) -> Result<u32, Error> {
        finite3("center", center)?;
        finite3("velocity", velocity)?;
        if !half_extents.iter().all(|h| *h > 0.0 && *h <= 1000.0) {
            return Err(Error::InvalidArgument(format!(
                "half_extents must be in (0, 1000] m, got {half_extents:?}"
            )));
        }
        if self.obstacles.len() >= MAX_OBSTACLES {
            return Err(Error::InvalidArgument(format!(
                "the world already holds {MAX_OBSTACLES} obstacles"
            )));
        }
        let id = match class {
            ObstacleClass::Building => {
                let id = self.add_obstacle(
                    class,
                    RigidBodyBuilder::fixed(),
                    center,
                    Rotation::IDENTITY,
                    half_extents,
                    None,
                    Motion::Static,
                );
                self.rebuild_static_scene();
                id
            }
            ObstacleClass::Vehicle | ObstacleClass::Uav => {
                let speed = dot(velocity, velocity).sqrt();
                let dir = if speed > 0.0 {
                    [
                        velocity[0] / speed,
                        velocity[1] / speed,
                        velocity[2] / speed,
                    ]
                } else {
                    [1.0, 0.0, 0.0]
                };
                let path = MoverPath {
                    anchor: center,
                    dir,
                    speed_mps: speed,
                    t_meet_s: self.time_s,
                    u_min: f64::NEG_INFINITY,
                    u_max: f64::INFINITY,
                };
                self.add_obstacle(
                    class,
                    RigidBodyBuilder::kinematic_position_based(),
                    center,
                    yaw_rotation(dir),
                    half_extents,
                    None,
                    Motion::Mover(path),
                )
            }
            ObstacleClass::FallingObject => self.add_obstacle(
                class,
                RigidBodyBuilder::dynamic().linvel(v3(velocity)),
                center,
                Rotation::IDENTITY,
                half_extents,
                Some(self.cfg.falling_object_mass_kg),
                Motion::Falling(FallingState {
                    release_point: center,
                    release_distance_m: 0.0,
                    release_velocity: velocity,
                    released_at_s: Some(self.time_s),
                }),
            ),
        };
        self.refresh_after_motion();
        self.physics.detect_collisions(&(), &());
        Ok(id)
    }

    /// Releases a parked falling object now, whatever the UAV's distance (for tests and
    /// scripted scenes). Releasing an object already released does nothing.
    ///
    /// # Errors
    /// [`Error::UnknownObstacle`] if `id` is not a falling object.
    pub fn release_falling_object(&mut self, id: u32) -> Result<(), Error> {
        self.falling_state(id)?;
        let t = self.time_s;
        self.release_index(id as usize, t);
        Ok(())
    }

    /// When a falling object was released (`None` while parked).
    ///
    /// # Errors
    /// [`Error::UnknownObstacle`] if `id` is not a falling object.
    pub fn falling_object_released_at(&self, id: u32) -> Result<Option<f64>, Error> {
        Ok(self.falling_state(id)?.released_at_s)
    }

    /// The release rule of a falling object: `(release point, release distance)` (m).
    ///
    /// # Errors
    /// [`Error::UnknownObstacle`] if `id` is not a falling object.
    pub fn falling_object_release_rule(&self, id: u32) -> Result<([f64; 3], f64), Error> {
        let f = self.falling_state(id)?;
        Ok((f.release_point, f.release_distance_m))
    }

    /// The release state of falling object `id`.
    fn falling_state(&self, id: u32) -> Result<FallingState, Error> {
        match self.obstacles.get(id as usize).map(|o| o.motion) {
            Some(Motion::Falling(f)) => Ok(f),
            _ => Err(Error::UnknownObstacle(id)),
        }
    }

    /// The state of every obstacle, by id.
    pub fn obstacles(&self) -> impl Iterator<Item = ObstacleState> + '_ {
        self.obstacles.iter().filter_map(|o| {
            let rb = self.physics.bodies.get(o.body)?;
            let velocity = match o.motion {
                Motion::Static => [0.0; 3],
                Motion::Mover(p) => p.velocity(self.time_s),
                Motion::Falling(_) => f3(rb.linvel()),
            };
            Some(ObstacleState {
                id: o.id,
                class: o.class,
                position: f3(rb.translation()),
                velocity,
                half_extents: o.half_extents,
                rotation: xyzw(*rb.rotation()),
            })
        })
    }
}
