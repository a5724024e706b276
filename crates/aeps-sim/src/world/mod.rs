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

pub(crate) mod geometry;
pub mod route;

use crate::Error;
use crate::seeds::Stream;
use crate::seeds::noise::entity_rng;
use crate::world::geometry::{OrientedBox, StaticBox, StaticScene, dot, sub};
use crate::world::route::{PatrolRoute, StreetGrid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::parry::query as parry_query;
use rapier3d::prelude::*;

/// Dynamic obstacles (vehicles, falling objects, other UAVs) from which the world keeps
/// rapier's incremental broad-phase BVH optimizer on (measured crossover: between 100
/// and 200).
pub const BVH_OPTIMIZER_MIN_MOVING: u32 = 150;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// Most obstacles (buildings + vehicles + falling objects + other UAVs) a world may hold.
pub const MAX_OBSTACLES: usize = 5000;
/// How far past the edge of the community streets extend for moving obstacles (m).
/// Vehicles and UAVs wait at, and stop at, the ends of their street at least this far
/// out (plus a seeded spread of up to [`PARKING_SPREAD_M`]).
pub const MOVER_MARGIN_M: f64 = 20.0;
/// Parked movers wait up to this much further out than [`MOVER_MARGIN_M`] (m).
pub const PARKING_SPREAD_M: f64 = 40.0;
/// Cell size of the static ray-casting grid (m).
const STATIC_GRID_CELL_M: f64 = 8.0;

/// Parameters of a generated world.
///
/// The community is a square grid of blocks (`block_m`) and streets (`street_width_m`)
/// centred on the origin, as large as fits in `size_m`; buildings stand in the blocks,
/// never on the streets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Side of the square community (m). Default 300.
    pub size_m: f64,
    /// Side of a square block between streets (m). Default 50.
    pub block_m: f64,
    /// Width of a street (m); the route follows the centerlines. Default 14.
    pub street_width_m: f64,
    /// Gap between a building and its lot edge (m): buildings stand at least this far
    /// from the street and twice this from each other. Default 2.
    pub setback_m: f64,
    /// Lowest building (m). Default 8.
    pub building_height_min_m: f64,
    /// Highest building (m). Default 40.
    pub building_height_max_m: f64,
    /// Buildings per block, one per lot of a near-square grid of lots. Default 4.
    pub buildings_per_block: u32,
    /// Vehicles driving the streets. Default 6.
    pub vehicle_count: u32,
    /// Slowest vehicle (m/s). Default 4.
    pub vehicle_speed_min_mps: f64,
    /// Fastest vehicle (m/s). Default 12.
    pub vehicle_speed_max_mps: f64,
    /// Vehicle size, length x width x height (m). Default [4.5, 1.8, 1.5].
    pub vehicle_size_m: [f64; 3],
    /// Falling objects (dustbins, flower pots, boxes) parked above the route.
    /// Default 4.
    pub falling_object_count: u32,
    /// Smallest falling object, x y z (m). Default [0.4, 0.4, 0.4].
    pub falling_object_size_min_m: [f64; 3],
    /// Largest falling object, x y z (m); a dustbin is 0.6 x 0.6 x 0.9. Default
    /// [0.8, 0.8, 1.0].
    pub falling_object_size_max_m: [f64; 3],
    /// Mass of a falling object (kg). Default 10.
    pub falling_object_mass_kg: f64,
    /// Lowest parking height of a falling object above the route (m). Default 3.
    pub falling_object_height_above_route_min_m: f64,
    /// Highest parking height of a falling object above the route (m). Default 10.
    pub falling_object_height_above_route_max_m: f64,
    /// Largest sideways offset of a parked falling object from the route (m); on
    /// release it is pushed towards the route so that it crosses the route at patrol
    /// altitude. Default 3.
    pub falling_object_lateral_offset_max_m: f64,
    /// Shortest release distance (m): a falling object drops when a UAV comes this
    /// close to its release point (the route point below it). Default 6.
    pub release_distance_min_m: f64,
    /// Longest release distance (m). Default 14.
    pub release_distance_max_m: f64,
    /// Other UAVs flying the streets at patrol altitude. Default 3.
    pub uav_count: u32,
    /// Slowest other UAV (m/s). Default 3.
    pub uav_speed_min_mps: f64,
    /// Fastest other UAV (m/s). Default 8.
    pub uav_speed_max_mps: f64,
    /// Other-UAV hull size, x y z (m). Default [0.6, 0.6, 0.25].
    pub uav_size_m: [f64; 3],
    /// Largest altitude offset of another UAV from the route altitude (m). Default 1.
    pub uav_altitude_offset_max_m: f64,
    /// Largest sideways offset of another UAV from the street centerline (m).
    /// Default 1.5.
    pub uav_lateral_offset_max_m: f64,
    /// Patrol speed used to schedule encounters (m/s). Default 5.
    pub nominal_speed_mps: f64,
    /// Time at which the ego UAV is expected to leave the route start (s): added to
    /// every encounter time. Default 0.
    pub encounter_time_offset_s: f64,
    /// Largest random shift of an encounter time from the nominal arrival (s).
    /// Default 2.
    pub encounter_time_jitter_s: f64,
    /// No encounter is scheduled before this arc length of the route (m). Default 30.
    pub encounter_start_arc_m: f64,
    /// Gravitational acceleration (m/s^2), along -z. Default 9.81.
    pub gravity_mps2: f64,
    /// Rapier substeps per physics step (its `num_solver_iterations`). Default 4.
    pub physics_substeps: u32,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            size_m: 300.0,
            block_m: 50.0,
            street_width_m: 14.0,
            setback_m: 2.0,
            building_height_min_m: 8.0,
            building_height_max_m: 40.0,
            buildings_per_block: 4,
            vehicle_count: 6,
            vehicle_speed_min_mps: 4.0,
            vehicle_speed_max_mps: 12.0,
            vehicle_size_m: [4.5, 1.8, 1.5],
            falling_object_count: 4,
            falling_object_size_min_m: [0.4, 0.4, 0.4],
            falling_object_size_max_m: [0.8, 0.8, 1.0],
            falling_object_mass_kg: 10.0,
            falling_object_height_above_route_min_m: 3.0,
            falling_object_height_above_route_max_m: 10.0,
            falling_object_lateral_offset_max_m: 3.0,
            release_distance_min_m: 6.0,
            release_distance_max_m: 14.0,
            uav_count: 3,
            uav_speed_min_mps: 3.0,
            uav_speed_max_mps: 8.0,
            uav_size_m: [0.6, 0.6, 0.25],
            uav_altitude_offset_max_m: 1.0,
            uav_lateral_offset_max_m: 1.5,
            nominal_speed_mps: 5.0,
            encounter_time_offset_s: 0.0,
            encounter_time_jitter_s: 2.0,
            encounter_start_arc_m: 30.0,
            gravity_mps2: 9.81,
            physics_substeps: 4,
        }
    }
}

fn check(field: &'static str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), Error> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Error::config(
            "world",
            field,
            format!("must be in [{lo}, {hi}] {unit}, got {v}"),
        ))
    }
}

fn check_min_max(
    min_field: &'static str,
    max_field: &'static str,
    min: f64,
    max: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), Error> {
    check(min_field, min, lo, hi, unit)?;
    check(max_field, max, lo, hi, unit)?;
    if max < min {
        return Err(Error::config(
            "world",
            max_field,
            format!("must be >= {min_field} = {min}, got {max}"),
        ));
    }
    Ok(())
}

fn lot_grid(buildings_per_block: u32) -> (u32, u32) {
    if buildings_per_block == 0 {
        return (0, 0);
    }
    let cols = f64::from(buildings_per_block).sqrt().ceil() as u32;
    let rows = buildings_per_block.div_ceil(cols);
    (cols, rows)
}

impl WorldConfig {
    /// The default community with no obstacles at all (only ground): a base for
    /// tests and scripted scenes.
    #[must_use]
    pub fn empty() -> Self {
        Self {
            buildings_per_block: 0,
            vehicle_count: 0,
            falling_object_count: 0,
            uav_count: 0,
            ..Self::default()
        }
    }

    /// Checks every field against its physical and resource bounds, before anything
    /// is allocated.
    ///
    /// # Errors
    /// [`Error::Config`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        check("size_m", self.size_m, 20.0, 5000.0, "m")?;
        check("block_m", self.block_m, 5.0, 1000.0, "m")?;
        check("street_width_m", self.street_width_m, 3.0, 200.0, "m")?;
        if self.size_m < self.block_m + 2.0 * self.street_width_m {
            return Err(Error::config(
                "world",
                "size_m",
                format!(
                    "must hold at least one block and its streets, {} m, got {}",
                    self.block_m + 2.0 * self.street_width_m,
                    self.size_m
                ),
            ));
        }
        check("setback_m", self.setback_m, 0.0, 100.0, "m")?;
        check_min_max(
            "building_height_min_m",
            "building_height_max_m",
            self.building_height_min_m,
            self.building_height_max_m,
            1.0,
            1000.0,
            "m",
        )?;
        check(
            "buildings_per_block",
            f64::from(self.buildings_per_block),
            0.0,
            400.0,
            "",
        )?;
        let (cols, rows) = lot_grid(self.buildings_per_block);
        if cols > 0 {
            let lot = self.block_m / f64::from(cols.max(rows));
            if lot - 2.0 * self.setback_m < 1.0 {
                return Err(Error::config(
                    "world",
                    "buildings_per_block",
                    format!(
                        "leaves lots of {lot:.2} m, too small for a building with setback_m = {}, got {}",
                        self.setback_m, self.buildings_per_block
                    ),
                ));
            }
        }
        for (field, count) in [
            ("vehicle_count", self.vehicle_count),
            ("falling_object_count", self.falling_object_count),
            ("uav_count", self.uav_count),
        ] {
            check(field, f64::from(count), 0.0, MAX_OBSTACLES as f64, "")?;
        }
        let pitch = self.block_m + self.street_width_m;
        let blocks = ((self.size_m - self.street_width_m) / pitch)
            .floor()
            .max(1.0);
        let total = blocks * blocks * f64::from(self.buildings_per_block)
            + f64::from(self.vehicle_count)
            + f64::from(self.falling_object_count)
            + f64::from(self.uav_count);
        if total > MAX_OBSTACLES as f64 {
            return Err(Error::config(
                "world",
                "buildings_per_block",
                format!(
                    "gives {total} obstacles ({blocks}^2 blocks x {} buildings + movers), more than {MAX_OBSTACLES}",
                    self.buildings_per_block
                ),
            ));
        }
        check_min_max(
            "vehicle_speed_min_mps",
            "vehicle_speed_max_mps",
            self.vehicle_speed_min_mps,
            self.vehicle_speed_max_mps,
            0.0,
            70.0,
            "m/s",
        )?;
        for v in self.vehicle_size_m {
            check("vehicle_size_m", v, 0.05, 30.0, "m")?;
        }
        for (lo, hi) in self
            .falling_object_size_min_m
            .iter()
            .zip(&self.falling_object_size_max_m)
        {
            check_min_max(
                "falling_object_size_min_m",
                "falling_object_size_max_m",
                *lo,
                *hi,
                0.05,
                10.0,
                "m",
            )?;
        }
        check(
            "falling_object_mass_kg",
            self.falling_object_mass_kg,
            1e-3,
            1e4,
            "kg",
        )?;
        check_min_max(
            "falling_object_height_above_route_min_m",
            "falling_object_height_above_route_max_m",
            self.falling_object_height_above_route_min_m,
            self.falling_object_height_above_route_max_m,
            0.0,
            500.0,
            "m",
        )?;
        check(
            "falling_object_lateral_offset_max_m",
            self.falling_object_lateral_offset_max_m,
            0.0,
            100.0,
            "m",
        )?;
        check_min_max(
            "release_distance_min_m",
            "release_distance_max_m",
            self.release_distance_min_m,
            self.release_distance_max_m,
            0.0,
            1000.0,
            "m",
        )?;
        check_min_max(
            "uav_speed_min_mps",
            "uav_speed_max_mps",
            self.uav_speed_min_mps,
            self.uav_speed_max_mps,
            0.0,
            70.0,
            "m/s",
        )?;
        for v in self.uav_size_m {
            check("uav_size_m", v, 0.05, 10.0, "m")?;
        }
        check(
            "uav_altitude_offset_max_m",
            self.uav_altitude_offset_max_m,
            0.0,
            100.0,
            "m",
        )?;
        check(
            "uav_lateral_offset_max_m",
            self.uav_lateral_offset_max_m,
            0.0,
            100.0,
            "m",
        )?;
        check(
            "nominal_speed_mps",
            self.nominal_speed_mps,
            0.1,
            100.0,
            "m/s",
        )?;
        check(
            "encounter_time_offset_s",
            self.encounter_time_offset_s,
            0.0,
            1e5,
            "s",
        )?;
        check(
            "encounter_time_jitter_s",
            self.encounter_time_jitter_s,
            0.0,
            1e4,
            "s",
        )?;
        check(
            "encounter_start_arc_m",
            self.encounter_start_arc_m,
            0.0,
            1e5,
            "m",
        )?;
        check("gravity_mps2", self.gravity_mps2, 0.0, 100.0, "m/s^2")?;
        check(
            "physics_substeps",
            f64::from(self.physics_substeps),
            1.0,
            64.0,
            "",
        )?;
        Ok(())
    }
}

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

/// Hull-to-surface distances from a UAV (m). A class with no obstacle is
/// `f64::INFINITY`; 0 means touching or overlapping (a collision).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearance {
    /// Smallest distance to anything (m).
    pub min_m: f64,
    /// Per class: ground, building, vehicle, falling object, UAV (m); see
    /// [`ObstacleClass::clearance_index`].
    pub per_class: [f64; 5],
}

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

/// A UAV body inserted with [`World::insert_uav`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct UavHandle(usize);

impl UavHandle {
    /// Index of the UAV in insertion order.
    #[must_use]
    pub fn index(self) -> usize {
        self.0
    }
}

/// A ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Distance along the (unit) ray (m).
    pub distance_m: f64,
    /// The obstacle hit, or `None` for the ground.
    pub obstacle: Option<u32>,
}

/// Straight-line motion along a street, clamped to its ends.
#[derive(Clone, Copy, Debug)]
struct MoverPath {
    /// Position at the meeting time.
    anchor: [f64; 3],
    /// Unit direction of travel.
    dir: [f64; 3],
    speed_mps: f64,
    t_meet_s: f64,
    /// Travel limits relative to the anchor (m).
    u_min: f64,
    u_max: f64,
}

impl MoverPath {
    fn travel(&self, t_s: f64) -> f64 {
        (self.speed_mps * (t_s - self.t_meet_s)).clamp(self.u_min, self.u_max)
    }

    fn position(&self, t_s: f64) -> [f64; 3] {
        let u = self.travel(t_s);
        [
            self.anchor[0] + u * self.dir[0],
            self.anchor[1] + u * self.dir[1],
            self.anchor[2] + u * self.dir[2],
        ]
    }

    fn velocity(&self, t_s: f64) -> [f64; 3] {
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
struct FallingState {
    release_point: [f64; 3],
    release_distance_m: f64,
    release_velocity: [f64; 3],
    released_at_s: Option<f64>,
}

#[derive(Clone, Copy, Debug)]
enum Motion {
    Static,
    Mover(MoverPath),
    Falling(FallingState),
}

#[derive(Clone, Debug)]
struct Obstacle {
    id: u32,
    class: ObstacleClass,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    half_extents: [f64; 3],
    motion: Motion,
}

#[derive(Clone, Copy, Debug)]
struct UavBody {
    body: RigidBodyHandle,
    collider: ColliderHandle,
}

/// Collects rapier's collision events during a step.
#[derive(Default)]
struct EventSink {
    events: Mutex<Vec<CollisionEvent>>,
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
const TAG_GROUND: u128 = 1 << 64;
const TAG_OBSTACLE: u128 = 2 << 64;
const TAG_UAV: u128 = 3 << 64;

fn decode_tag(tag: u128) -> Option<ContactTarget> {
    let index = (tag & u128::from(u64::MAX)) as u64;
    match tag >> 64 {
        1 => Some(ContactTarget::Ground),
        2 => Some(ContactTarget::Obstacle(index as u32)),
        3 => Some(ContactTarget::Uav(UavHandle(index as usize))),
        _ => None,
    }
}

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

fn yaw_rotation(dir: [f64; 3]) -> Rotation {
    Rotation::from_rotation_z(dir[1].atan2(dir[0]) as f32)
}

/// Width-first lateral unit vector (to the right of travel) in the horizontal plane.
fn right_of(dir: [f64; 3]) -> [f64; 3] {
    let n = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
    if n > 1e-12 {
        [dir[1] / n, -dir[0] / n, 0.0]
    } else {
        [0.0, -1.0, 0.0]
    }
}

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

/// A point of the route where it passes a street intersection.
#[derive(Clone, Copy, Debug)]
struct RouteNode {
    arc_m: f64,
    point: [f64; 3],
    /// Unit direction of the route leg arriving at the node.
    tangent: [f64; 3],
}

fn route_nodes(route: &PatrolRoute, grid: &StreetGrid) -> Vec<RouteNode> {
    let mut nodes = Vec::new();
    let mut s0 = 0.0;
    for w in route.waypoints.windows(2) {
        let d = sub(w[1], w[0]);
        let len = dot(d, d).sqrt();
        if len <= 0.0 {
            continue;
        }
        let t = [d[0] / len, d[1] / len, d[2] / len];
        // Axis-aligned legs on a street centerline only.
        let (axis, fixed) = if d[1].abs() < 1e-9 {
            (0, w[0][1])
        } else if d[0].abs() < 1e-9 {
            (1, w[0][0])
        } else {
            s0 += len;
            continue;
        };
        if grid.nearest_street(fixed).1 > 1e-6 {
            s0 += len;
            continue;
        }
        for k in 0..grid.street_count() {
            let c = grid.street_center_m(k);
            let u = (c - w[0][axis]) / d[axis];
            // Strictly after the leg start (the start node belongs to the previous leg
            // or is the route start), up to and including the leg end.
            if u > 1e-9 && u <= 1.0 + 1e-9 {
                let mut point = w[0];
                point[axis] = c;
                point[2] = w[0][2] + u * d[2];
                nodes.push(RouteNode {
                    arc_m: s0 + u * len,
                    point,
                    tangent: t,
                });
            }
        }
        s0 += len;
    }
    nodes.sort_by(|a, b| a.arc_m.total_cmp(&b.arc_m));
    nodes
}

/// Uniform draw in `[lo, hi]` (returns `lo` when the range is empty).
fn draw(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..=hi)
    } else {
        lo
    }
}

/// Where encounters may be scheduled on the route.
struct Schedule {
    nodes: Vec<RouteNode>,
    s_lo: f64,
    s_hi: f64,
    /// Street ends for movers: `[-lim, lim]` along the street axis.
    lim: f64,
}

fn unit_axis(axis: usize, sign: f64) -> [f64; 3] {
    let mut d = [0.0; 3];
    d[axis] = if sign < 0.0 { -1.0 } else { 1.0 };
    d
}

/// Rotation matrix columns (the box's local axes in the world) of a unit quaternion.
fn quat_axes(q: Rotation) -> [[f64; 3]; 3] {
    let (x, y, z, w) = (
        f64::from(q.x),
        f64::from(q.y),
        f64::from(q.z),
        f64::from(q.w),
    );
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let (x, y, z, w) = if n > 0.0 {
        (x / n, y / n, z / n, w / n)
    } else {
        (0.0, 0.0, 0.0, 1.0)
    };
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        ],
        [
            2.0 * (x * y - w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + w * x),
        ],
        [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn aabb_gap(amin: [f64; 3], amax: [f64; 3], bmin: [f64; 3], bmax: [f64; 3]) -> f64 {
    let mut s = 0.0;
    for i in 0..3 {
        let g = (amin[i] - bmax[i]).max(bmin[i] - amax[i]);
        if g > 0.0 {
            s += g * g;
        }
    }
    s.sqrt()
}

impl World {
    /// Builds the world of `cfg` around `route` from `seed`.
    ///
    /// Ids: buildings (block-major, lot by lot), then vehicles, falling objects and
    /// other UAVs, each in index order.
    ///
    /// # Errors
    /// [`Error::Config`] if `cfg` does not validate,
    /// [`Error::InvalidRoute`] if the route is degenerate.
    pub fn generate(cfg: &WorldConfig, route: &PatrolRoute, seed: u64) -> Result<Self, Error> {
        cfg.validate()?;
        // The route has a public field: check it again.
        let route = PatrolRoute::new(route.waypoints.clone())?;
        let grid = StreetGrid::from_validated(cfg);
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -(cfg.gravity_mps2 as f32));
        physics.integration_parameters.num_solver_iterations = cfg.physics_substeps as usize;
        // No continuous collision detection: at the speeds of this world (tens of m/s),
        // a body moves a few decimetres per 10 ms step, less than the smallest obstacle
        // plus a hull, so nothing tunnels; and a UAV that sinks into an obstacle within a
        // step is a collision anyway (clearance 0). Rapier would otherwise sweep every
        // fast dynamic body each step (a third of the step's cost here).
        physics.integration_parameters.max_ccd_substeps = 0;
        // Rapier re-optimizes subtrees of its broad-phase BVH every step. With few moving
        // bodies the refit alone keeps the tree good and the optimizer is pure cost (a
        // tenth of high.toml's mission time); with many it pays for itself
        // (`cargo bench -p aeps-sim --bench mission_scaling`, 1 core: without it 8 %
        // faster at 50 dynamic obstacles, 3 % slower at 200, 23 % slower at 800). The
        // outputs of high.toml's missions are byte-identical either way.
        let moving = cfg.vehicle_count + cfg.falling_object_count + cfg.uav_count;
        if moving < BVH_OPTIMIZER_MIN_MOVING {
            physics.broad_phase =
                BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None);
        }
        physics.insert_collider(
            ColliderBuilder::new(SharedShape::halfspace(Vector::Z)).user_data(TAG_GROUND),
            None,
        );
        let length = route.length_m();
        let (s_lo, s_hi) = if length - 5.0 > cfg.encounter_start_arc_m {
            (cfg.encounter_start_arc_m, length - 5.0)
        } else {
            (0.0, length)
        };
        let schedule = Schedule {
            nodes: route_nodes(&route, &grid),
            s_lo,
            s_hi,
            lim: 0.5 * grid.extent_m + MOVER_MARGIN_M,
        };
        let mut world = Self {
            cfg: cfg.clone(),
            grid,
            physics,
            obstacles: Vec::new(),
            uavs: Vec::new(),
            static_scene: StaticScene::default(),
            dynamic_boxes: Vec::new(),
            events: Vec::new(),
            sink: EventSink::default(),
            time_s: 0.0,
        };
        world.generate_buildings(seed);
        world.generate_movers(&route, &schedule, seed, ObstacleClass::Vehicle);
        world.generate_falling_objects(&route, &schedule, seed);
        world.generate_movers(&route, &schedule, seed, ObstacleClass::Uav);
        world.rebuild_static_scene();
        world.refresh_after_motion();
        world.physics.detect_collisions(&(), &());
        Ok(world)
    }

    fn generate_buildings(&mut self, seed: u64) {
        let cfg = self.cfg.clone();
        let (cols, rows) = lot_grid(cfg.buildings_per_block);
        if cols == 0 {
            return;
        }
        let g = self.grid;
        let lot_x = g.block_m / f64::from(cols);
        let lot_y = g.block_m / f64::from(rows);
        let avail_x = lot_x - 2.0 * cfg.setback_m;
        let avail_y = lot_y - 2.0 * cfg.setback_m;
        for bi in 0..g.blocks {
            for bj in 0..g.blocks {
                let (x0, _) = g.block_span_m(bi);
                let (y0, _) = g.block_span_m(bj);
                for lot in 0..cfg.buildings_per_block {
                    let index = ((bi * g.blocks + bj) as u64) * u64::from(cfg.buildings_per_block)
                        + u64::from(lot);
                    let mut rng = entity_rng(seed, Stream::Buildings, index);
                    let (c, r) = (lot % cols, lot / cols);
                    let sx = avail_x * draw(&mut rng, 0.6, 1.0);
                    let sy = avail_y * draw(&mut rng, 0.6, 1.0);
                    let ox = draw(&mut rng, 0.0, avail_x - sx);
                    let oy = draw(&mut rng, 0.0, avail_y - sy);
                    let h = draw(
                        &mut rng,
                        cfg.building_height_min_m,
                        cfg.building_height_max_m,
                    );
                    let min_x = x0 + f64::from(c) * lot_x + cfg.setback_m + ox;
                    let min_y = y0 + f64::from(r) * lot_y + cfg.setback_m + oy;
                    self.add_obstacle(
                        ObstacleClass::Building,
                        RigidBodyBuilder::fixed(),
                        [min_x + 0.5 * sx, min_y + 0.5 * sy, 0.5 * h],
                        Rotation::IDENTITY,
                        [0.5 * sx, 0.5 * sy, 0.5 * h],
                        None,
                        Motion::Static,
                    );
                }
            }
        }
    }

    /// Vehicles or other UAVs: straight runs along streets, timed to meet the UAV.
    fn generate_movers(
        &mut self,
        route: &PatrolRoute,
        schedule: &Schedule,
        seed: u64,
        class: ObstacleClass,
    ) {
        let cfg = self.cfg.clone();
        let (count, stream_id, size, speeds) = match class {
            ObstacleClass::Vehicle => (
                cfg.vehicle_count,
                Stream::Vehicles,
                cfg.vehicle_size_m,
                (cfg.vehicle_speed_min_mps, cfg.vehicle_speed_max_mps),
            ),
            _ => (
                cfg.uav_count,
                Stream::OtherUavs,
                cfg.uav_size_m,
                (cfg.uav_speed_min_mps, cfg.uav_speed_max_mps),
            ),
        };
        let half = [0.5 * size[0], 0.5 * size[1], 0.5 * size[2]];
        for i in 0..count {
            let mut rng = entity_rng(seed, stream_id, u64::from(i));
            // Every draw is made, in the same order, whatever the branch taken.
            let s = draw(&mut rng, schedule.s_lo, schedule.s_hi);
            let speed = draw(&mut rng, speeds.0, speeds.1);
            let cross = rng.random_bool(0.5);
            let head_on = rng.random_bool(0.7);
            let jitter = draw(
                &mut rng,
                -cfg.encounter_time_jitter_s,
                cfg.encounter_time_jitter_s,
            );
            let lateral = draw(&mut rng, -1.0, 1.0);
            let vertical = draw(&mut rng, -1.0, 1.0);
            // Where it waits and stops, past the street ends: staggered so parked
            // movers rarely overlap.
            let park_start = draw(&mut rng, 0.0, PARKING_SPREAD_M);
            let park_end = draw(&mut rng, 0.0, PARKING_SPREAD_M);

            let node = if cross {
                schedule
                    .nodes
                    .iter()
                    .filter(|n| n.arc_m >= schedule.s_lo)
                    .min_by(|a, b| (a.arc_m - s).abs().total_cmp(&(b.arc_m - s).abs()))
            } else {
                None
            };
            let (arc, point, dir) = match node {
                Some(n) => {
                    // Along the street that crosses the route's leg at this node.
                    let axis = if n.tangent[0].abs() >= n.tangent[1].abs() {
                        1
                    } else {
                        0
                    };
                    (
                        n.arc_m,
                        n.point,
                        unit_axis(axis, if head_on { 1.0 } else { -1.0 }),
                    )
                }
                None => {
                    let (p, t) = route.point_at_arc(s);
                    let axis = if t[0].abs() >= t[1].abs() { 0 } else { 1 };
                    let along = if t[axis] < 0.0 { -1.0 } else { 1.0 };
                    (s, p, unit_axis(axis, if head_on { -along } else { along }))
                }
            };
            let right = right_of(dir);
            let (offset, z) = match class {
                ObstacleClass::Vehicle => (0.25 * cfg.street_width_m, half[2]),
                _ => (
                    lateral * cfg.uav_lateral_offset_max_m,
                    (point[2] + vertical * cfg.uav_altitude_offset_max_m).max(half[2] + 0.1),
                ),
            };
            let anchor = [
                point[0] + offset * right[0],
                point[1] + offset * right[1],
                z,
            ];
            let axis = if dir[0] != 0.0 { 0 } else { 1 };
            let (m, sign) = (anchor[axis], dir[axis]);
            let (lo, hi) = (schedule.lim + park_start, schedule.lim + park_end);
            let (u_min, u_max) = if sign > 0.0 {
                (-lo - m, hi - m)
            } else {
                (m - lo, m + hi)
            };
            let path = MoverPath {
                anchor,
                dir,
                speed_mps: speed,
                t_meet_s: cfg.encounter_time_offset_s + arc / cfg.nominal_speed_mps + jitter,
                u_min: u_min.min(0.0),
                u_max: u_max.max(0.0),
            };
            self.add_obstacle(
                class,
                RigidBodyBuilder::kinematic_position_based(),
                path.position(0.0),
                yaw_rotation(dir),
                half,
                None,
                Motion::Mover(path),
            );
        }
    }

    fn generate_falling_objects(&mut self, route: &PatrolRoute, schedule: &Schedule, seed: u64) {
        let cfg = self.cfg.clone();
        for i in 0..cfg.falling_object_count {
            let mut rng = entity_rng(seed, Stream::FallingObjects, u64::from(i));
            let s = draw(&mut rng, schedule.s_lo, schedule.s_hi);
            let lateral = draw(
                &mut rng,
                -cfg.falling_object_lateral_offset_max_m,
                cfg.falling_object_lateral_offset_max_m,
            );
            let height = draw(
                &mut rng,
                cfg.falling_object_height_above_route_min_m,
                cfg.falling_object_height_above_route_max_m,
            );
            let mut size = [0.0; 3];
            for (k, v) in size.iter_mut().enumerate() {
                *v = draw(
                    &mut rng,
                    cfg.falling_object_size_min_m[k],
                    cfg.falling_object_size_max_m[k],
                );
            }
            let yaw = draw(&mut rng, 0.0, core::f64::consts::TAU);
            let release_distance_m = draw(
                &mut rng,
                cfg.release_distance_min_m,
                cfg.release_distance_max_m,
            );

            let (p, t) = route.point_at_arc(s);
            let r = right_of(t);
            let left = [-r[0], -r[1], 0.0];
            let half = [0.5 * size[0], 0.5 * size[1], 0.5 * size[2]];
            let center = [
                p[0] + lateral * left[0],
                p[1] + lateral * left[1],
                (p[2] + height).max(half[2] + 0.05),
            ];
            // Pushed towards the route so that it crosses it when it falls through the
            // route's altitude.
            let drop = center[2] - p[2];
            let t_cross = if cfg.gravity_mps2 > 0.0 && drop > 0.0 {
                (2.0 * drop / cfg.gravity_mps2).sqrt()
            } else {
                f64::INFINITY
            };
            let release_velocity = if t_cross.is_finite() {
                [
                    -lateral * left[0] / t_cross,
                    -lateral * left[1] / t_cross,
                    0.0,
                ]
            } else {
                [0.0; 3]
            };
            self.add_obstacle(
                ObstacleClass::FallingObject,
                RigidBodyBuilder::fixed(),
                center,
                Rotation::from_rotation_z(yaw as f32),
                half,
                Some(cfg.falling_object_mass_kg),
                Motion::Falling(FallingState {
                    release_point: p,
                    release_distance_m,
                    release_velocity,
                    released_at_s: None,
                }),
            );
        }
    }

    fn add_obstacle(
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

    fn rebuild_static_scene(&mut self) {
        let boxes = self
            .obstacles
            .iter()
            .filter(|o| o.class == ObstacleClass::Building)
            .filter_map(|o| {
                let co = self.physics.colliders.get(o.collider)?;
                let h = co.shape().as_cuboid()?.half_extents;
                let c = co.position().translation;
                Some(StaticBox {
                    min: f3(c - h),
                    max: f3(c + h),
                    id: o.id,
                })
            })
            .collect();
        self.static_scene = StaticScene::new(boxes, STATIC_GRID_CELL_M);
    }

    /// Copies the poses of the moving obstacles out of rapier.
    fn refresh_after_motion(&mut self) {
        self.dynamic_boxes.clear();
        for o in self.obstacles.iter().filter(|o| o.class.is_dynamic()) {
            let Some(co) = self.physics.colliders.get(o.collider) else {
                continue;
            };
            let Some(cuboid) = co.shape().as_cuboid() else {
                continue;
            };
            let half = f3(cuboid.half_extents);
            let pose = co.position();
            self.dynamic_boxes.push(OrientedBox {
                id: o.id,
                center: f3(pose.translation),
                axes: quat_axes(pose.rotation),
                half,
                radius: dot(half, half).sqrt(),
            });
        }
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

    fn uav(&self, h: UavHandle) -> Result<&UavBody, Error> {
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
        let q = self.uav_body(h)?.rotation();
        Ok([
            f64::from(q.x),
            f64::from(q.y),
            f64::from(q.z),
            f64::from(q.w),
        ])
    }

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

    fn collect_contact_events(&mut self) {
        let mut raw = match self.sink.events.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(_) => return,
        };
        for e in raw.drain(..) {
            let (h1, h2, started) = match e {
                CollisionEvent::Started(a, b, _) => (a, b, true),
                CollisionEvent::Stopped(a, b, _) => (a, b, false),
            };
            let tag = |h: ColliderHandle| {
                self.physics
                    .colliders
                    .get(h)
                    .and_then(|c| decode_tag(c.user_data))
            };
            for (me, other) in [(h1, h2), (h2, h1)] {
                if let (Some(ContactTarget::Uav(uav)), Some(target)) = (tag(me), tag(other)) {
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

    /// Releases a parked falling object now, whatever the UAV's distance (for tests and
    /// scripted scenes). Releasing an object already released does nothing.
    ///
    /// # Errors
    /// [`Error::UnknownObstacle`] if `id` is not a falling object.
    pub fn release_falling_object(&mut self, id: u32) -> Result<(), Error> {
        match self.obstacles.get(id as usize).map(|o| o.motion) {
            Some(Motion::Falling(_)) => {
                let t = self.time_s;
                self.release_index(id as usize, t);
                Ok(())
            }
            _ => Err(Error::UnknownObstacle(id)),
        }
    }

    /// When a falling object was released (`None` while parked).
    ///
    /// # Errors
    /// [`Error::UnknownObstacle`] if `id` is not a falling object.
    pub fn falling_object_released_at(&self, id: u32) -> Result<Option<f64>, Error> {
        match self.obstacles.get(id as usize).map(|o| o.motion) {
            Some(Motion::Falling(f)) => Ok(f.released_at_s),
            _ => Err(Error::UnknownObstacle(id)),
        }
    }

    /// The release rule of a falling object: `(release point, release distance)` (m).
    ///
    /// # Errors
    /// [`Error::UnknownObstacle`] if `id` is not a falling object.
    pub fn falling_object_release_rule(&self, id: u32) -> Result<([f64; 3], f64), Error> {
        match self.obstacles.get(id as usize).map(|o| o.motion) {
            Some(Motion::Falling(f)) => Ok((f.release_point, f.release_distance_m)),
            _ => Err(Error::UnknownObstacle(id)),
        }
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

    /// The state of every obstacle, by id.
    pub fn obstacles(&self) -> impl Iterator<Item = ObstacleState> + '_ {
        self.obstacles.iter().filter_map(|o| {
            let rb = self.physics.bodies.get(o.body)?;
            let q = rb.rotation();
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
                rotation: [
                    f64::from(q.x),
                    f64::from(q.y),
                    f64::from(q.z),
                    f64::from(q.w),
                ],
            })
        })
    }

    /// Hull-to-surface distances from a UAV to the ground and every obstacle class
    /// (parry distance queries, after an AABB lower-bound cut), and to other UAVs.
    ///
    /// # Errors
    /// [`Error::UnknownUav`].
    pub fn clearance(&self, h: UavHandle) -> Result<Clearance, Error> {
        let uav = *self.uav(h)?;
        let co = self
            .physics
            .colliders
            .get(uav.collider)
            .ok_or(Error::UnknownUav(h.0))?;
        // The body's pose, not the collider's: a teleported UAV's collider only follows
        // at the next step.
        let pose = *self
            .physics
            .bodies
            .get(uav.body)
            .ok_or(Error::UnknownUav(h.0))?
            .position();
        let shape = co.shape();
        let aabb = shape.compute_aabb(&pose);
        let (amin, amax) = (f3(aabb.mins), f3(aabb.maxs));
        let exact = |other: ColliderHandle, bound: f64| -> f64 {
            self.physics
                .colliders
                .get(other)
                .and_then(|c| parry_query::distance(&pose, shape, c.position(), c.shape()).ok())
                .map_or(bound, |d| f64::from(d.distance).max(0.0))
        };
        let mut per = [f64::INFINITY; 5];
        // The ground is the half-space z <= 0: the hull's lowest point is its AABB's.
        per[0] = amin[2].max(0.0);

        // Buildings: exact distances for the few boxes with the smallest lower bounds,
        // then for any other box whose bound still beats the best exact distance.
        const K: usize = 4;
        let boxes = &self.static_scene.boxes;
        let lb = |b: &StaticBox| aabb_gap(amin, amax, b.min, b.max);
        let mut nearest = [(f64::INFINITY, usize::MAX); K];
        for (k, b) in boxes.iter().enumerate() {
            let d = lb(b);
            if d < nearest[K - 1].0 {
                let mut j = K - 1;
                while j > 0 && nearest[j - 1].0 > d {
                    nearest[j] = nearest[j - 1];
                    j -= 1;
                }
                nearest[j] = (d, k);
            }
        }
        let mut best = f64::INFINITY;
        for &(d, k) in &nearest {
            if k != usize::MAX && d < best {
                best = best.min(exact(self.obstacles[boxes[k].id as usize].collider, d));
            }
        }
        if boxes.len() > K && nearest[K - 1].0 < best {
            for (k, b) in boxes.iter().enumerate() {
                let d = lb(b);
                if d < best && !nearest.iter().any(|n| n.1 == k) {
                    best = best.min(exact(self.obstacles[b.id as usize].collider, d));
                }
            }
        }
        per[1] = best;
        // Moving obstacles: per class, the smallest lower bound first, then the rest
        // whose bound beats the best exact distance.
        let bound = |b: &OrientedBox| {
            let hh = b.aabb_half();
            let bmin = [
                b.center[0] - hh[0],
                b.center[1] - hh[1],
                b.center[2] - hh[2],
            ];
            let bmax = [
                b.center[0] + hh[0],
                b.center[1] + hh[1],
                b.center[2] + hh[2],
            ];
            aabb_gap(amin, amax, bmin, bmax)
        };
        let class_of = |b: &OrientedBox| self.obstacles[b.id as usize].class.clearance_index();
        let mut first = [(f64::INFINITY, usize::MAX); 5];
        for (k, b) in self.dynamic_boxes.iter().enumerate() {
            let (lb, c) = (bound(b), class_of(b));
            if lb < first[c].0 {
                first[c] = (lb, k);
            }
        }
        for (c, &(lb, k)) in first.iter().enumerate() {
            if let Some(b) = self.dynamic_boxes.get(k) {
                per[c] = exact(self.obstacles[b.id as usize].collider, lb);
            }
        }
        for (k, b) in self.dynamic_boxes.iter().enumerate() {
            let c = class_of(b);
            if k != first[c].1 {
                let lb = bound(b);
                if lb < per[c] {
                    per[c] = per[c].min(exact(self.obstacles[b.id as usize].collider, lb));
                }
            }
        }
        // Other inserted UAVs count as UAVs.
        for (i, other) in self.uavs.iter().enumerate() {
            if i != h.0 {
                per[4] = per[4].min(exact(other.collider, f64::INFINITY));
            }
        }
        let min_m = per.iter().copied().fold(f64::INFINITY, f64::min);
        Ok(Clearance {
            min_m,
            per_class: per,
        })
    }

    /// The moving obstacles (vehicles, falling objects, other UAVs) whose surface is
    /// within `range_m` of `position`: `(id, class, distance in m)`, by id.
    pub fn dynamic_obstacles_within(
        &self,
        position: [f64; 3],
        range_m: f64,
    ) -> impl Iterator<Item = (u32, ObstacleClass, f64)> + '_ {
        self.dynamic_boxes.iter().filter_map(move |b| {
            let d = b.distance_to_point(position);
            (d <= range_m).then(|| (b.id, self.obstacles[b.id as usize].class, d))
        })
    }

    /// Casts a ray with the fast caster against everything but the inserted UAVs.
    /// `dir` need not be unit length; `distance_m` is in metres along it. `None` if
    /// nothing is hit within `max_range_m` or the input is unusable.
    #[must_use]
    pub fn cast_ray(&self, origin: [f64; 3], dir: [f64; 3], max_range_m: f64) -> Option<RayHit> {
        self.cast_ray_impl(origin, dir, max_range_m, 0..self.dynamic_boxes.len())
    }

    /// The static buildings as axis-aligned boxes (for the lidar's scan set-up).
    pub(crate) fn static_boxes(&self) -> &[StaticBox] {
        &self.static_scene.boxes
    }

    /// The moving obstacles as oriented boxes, as of the last step.
    pub(crate) fn dynamic_boxes(&self) -> &[OrientedBox] {
        &self.dynamic_boxes
    }

    #[inline]
    fn cast_ray_impl(
        &self,
        o: [f64; 3],
        dir: [f64; 3],
        max_range_m: f64,
        candidates: impl Iterator<Item = usize>,
    ) -> Option<RayHit> {
        let n = dot(dir, dir).sqrt();
        if !(n > 0.0 && n.is_finite() && max_range_m > 0.0 && o.iter().all(|c| c.is_finite())) {
            return None;
        }
        let d = [dir[0] / n, dir[1] / n, dir[2] / n];
        // The ground half-space is solid.
        if o[2] <= 0.0 {
            return Some(RayHit {
                distance_m: 0.0,
                obstacle: None,
            });
        }
        let mut best: Option<RayHit> = None;
        let mut t_max = max_range_m;
        if d[2] < 0.0 {
            let t = -o[2] / d[2];
            if t <= t_max {
                t_max = t;
                best = Some(RayHit {
                    distance_m: t,
                    obstacle: None,
                });
            }
        }
        if let Some((t, id)) = self.static_scene.cast(o, d, t_max)
            && (best.is_none() || t < t_max)
        {
            t_max = t;
            best = Some(RayHit {
                distance_m: t,
                obstacle: Some(id),
            });
        }
        for k in candidates {
            let Some(b) = self.dynamic_boxes.get(k) else {
                continue;
            };
            // Bounding-sphere rejection.
            let v = sub(b.center, o);
            let tc = dot(v, d);
            if tc + b.radius < 0.0 || tc - b.radius > t_max {
                continue;
            }
            if dot(v, v) - tc * tc > b.radius * b.radius {
                continue;
            }
            if let Some(t) = b.cast(o, d, t_max)
                && (best.is_none() || t < t_max)
            {
                t_max = t;
                best = Some(RayHit {
                    distance_m: t,
                    obstacle: Some(b.id),
                });
            }
        }
        best
    }

    /// Casts a ray through rapier's query pipeline (the reference for
    /// [`World::cast_ray`]; solid shapes, inserted UAVs excluded).
    #[must_use]
    pub fn cast_ray_rapier(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        max_range_m: f64,
    ) -> Option<RayHit> {
        let n = dot(dir, dir).sqrt();
        if !(n > 0.0 && n.is_finite() && max_range_m > 0.0 && origin.iter().all(|c| c.is_finite()))
        {
            return None;
        }
        let d = [dir[0] / n, dir[1] / n, dir[2] / n];
        let not_uav = |_: ColliderHandle, c: &Collider| c.user_data >> 64 != TAG_UAV >> 64;
        let filter = QueryFilter::default().predicate(&not_uav);
        let ray = Ray::new(v3(origin), v3(d));
        let (h, toi) = self
            .physics
            .cast_ray(&ray, max_range_m as f32, true, filter)?;
        let obstacle = match self
            .physics
            .colliders
            .get(h)
            .and_then(|c| decode_tag(c.user_data))
        {
            Some(ContactTarget::Obstacle(id)) => Some(id),
            _ => None,
        };
        Some(RayHit {
            distance_m: f64::from(toi),
            obstacle,
        })
    }
}

/// Counts encounters: moving obstacles that came within a range (the lidar's) of the
/// UAV, each counted once, by id.
#[derive(Clone, Debug, Default)]
pub struct EncounterCounter {
    seen: Vec<bool>,
    per_class: [usize; 5],
    total: usize,
}

impl EncounterCounter {
    /// An empty counter.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Records the moving obstacles within `range_m` of `position` now; returns how
    /// many were new.
    pub fn observe(&mut self, world: &World, position: [f64; 3], range_m: f64) -> usize {
        if self.seen.len() < world.obstacle_count() {
            self.seen.resize(world.obstacle_count(), false);
        }
        let mut new = 0;
        for (id, class, _) in world.dynamic_obstacles_within(position, range_m) {
            if let Some(s) = self.seen.get_mut(id as usize)
                && !*s
            {
                *s = true;
                new += 1;
                self.per_class[class.clearance_index()] += 1;
            }
        }
        self.total += new;
        new
    }

    /// Encounters so far.
    #[must_use]
    pub fn count(&self) -> usize {
        self.total
    }

    /// Encounters so far with obstacles of `class`.
    #[must_use]
    pub fn count_of(&self, class: ObstacleClass) -> usize {
        self.per_class[class.clearance_index()]
    }

    /// Whether obstacle `id` has been encountered.
    #[must_use]
    pub fn seen(&self, id: u32) -> bool {
        self.seen.get(id as usize).copied().unwrap_or(false)
    }
}
