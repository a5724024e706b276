//! Generation of a world from `(config, route, seed)`: the buildings in the blocks,
//! and the vehicles, falling objects and other UAVs scheduled to meet the UAV on its
//! route.

use super::{World, yaw_rotation};
use crate::Error;
use crate::seeds::Stream;
use crate::seeds::noise::entity_rng;
use crate::world::config::lot_grid;
use crate::world::contact::{EventSink, TAG_GROUND};
use crate::world::geometry::{StaticScene, dot, sub};
use crate::world::obstacle::{FallingState, Motion, MoverPath};
use crate::world::route::{PatrolRoute, StreetGrid};
use crate::world::{ObstacleClass, WorldConfig};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

/// Dynamic obstacles (vehicles, falling objects, other UAVs) from which the world keeps
/// rapier's incremental broad-phase BVH optimizer on (measured crossover: between 100
/// and 200).
pub const BVH_OPTIMIZER_MIN_MOVING: u32 = 150;

/// How far past the edge of the community streets extend for moving obstacles (m).
/// Vehicles and UAVs wait at, and stop at, the ends of their street at least this far
/// out (plus a seeded spread of up to [`PARKING_SPREAD_M`]).
pub const MOVER_MARGIN_M: f64 = 20.0;
/// Parked movers wait up to this much further out than [`MOVER_MARGIN_M`] (m).
pub const PARKING_SPREAD_M: f64 = 40.0;

/// Width-first lateral unit vector (to the right of travel) in the horizontal plane.
fn right_of(dir: [f64; 3]) -> [f64; 3] {
    let n = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
    if n > 1e-12 {
        [dir[1] / n, -dir[0] / n, 0.0]
    } else {
        [0.0, -1.0, 0.0]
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

/// Half of each side of a box.
fn halved(size: [f64; 3]) -> [f64; 3] {
    [0.5 * size[0], 0.5 * size[1], 0.5 * size[2]]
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
        let half = halved(size);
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
            let half = halved(size);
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::ObstacleState;

    fn route(cfg: &WorldConfig) -> PatrolRoute {
        PatrolRoute::along_streets(cfg, 400.0, 10.0, 3).expect("route")
    }

    /// Every number of every obstacle's state, as bits.
    fn bits(world: &World) -> Vec<u64> {
        world
            .obstacles()
            .flat_map(|s: ObstacleState| {
                let mut v = vec![u64::from(s.id), s.class.clearance_index() as u64];
                for a in [s.position, s.velocity, s.half_extents] {
                    v.extend(a.map(f64::to_bits));
                }
                v.extend(s.rotation.map(f64::to_bits));
                v
            })
            .collect()
    }

    #[test]
    fn a_world_is_a_pure_function_of_config_route_and_seed() {
        let cfg = WorldConfig::default();
        let r = route(&cfg);
        let a = World::generate(&cfg, &r, 7).expect("world");
        let b = World::generate(&cfg, &r, 7).expect("world");
        let c = World::generate(&cfg, &r, 8).expect("world");
        assert_eq!(bits(&a), bits(&b), "same seed, same obstacles");
        assert_ne!(bits(&a), bits(&c), "another seed, another world");
        assert_eq!(a.obstacle_count(), c.obstacle_count());
    }

    #[test]
    fn ids_run_buildings_then_vehicles_falling_objects_and_uavs() {
        let cfg = WorldConfig::default();
        let world = World::generate(&cfg, &route(&cfg), 1).expect("world");
        let blocks = world.street_grid().blocks as u32;
        let buildings = blocks * blocks * cfg.buildings_per_block;
        let mut expected = Vec::new();
        for (class, n) in [
            (ObstacleClass::Building, buildings),
            (ObstacleClass::Vehicle, cfg.vehicle_count),
            (ObstacleClass::FallingObject, cfg.falling_object_count),
            (ObstacleClass::Uav, cfg.uav_count),
        ] {
            expected.extend(std::iter::repeat_n(class, n as usize));
        }
        let classes: Vec<_> = world.obstacles().map(|s| s.class).collect();
        assert_eq!(classes, expected);
        assert!(
            world
                .obstacles()
                .enumerate()
                .all(|(k, s)| s.id as usize == k)
        );
    }

    #[test]
    fn buildings_stand_inside_blocks_within_their_setback() {
        let cfg = WorldConfig {
            buildings_per_block: 9,
            ..WorldConfig::default()
        };
        for seed in 0..5 {
            let world = World::generate(&cfg, &route(&cfg), seed).expect("world");
            let g = *world.street_grid();
            // The block that holds coordinate `c`, if any.
            let block = |c: f64| {
                (0..g.blocks)
                    .map(|k| g.block_span_m(k))
                    .find(|(lo, hi)| *lo <= c && c <= *hi)
            };
            let mut n = 0;
            for s in world
                .obstacles()
                .filter(|s| s.class == ObstacleClass::Building)
            {
                n += 1;
                for axis in 0..2 {
                    let (lo, hi) = (
                        s.position[axis] - s.half_extents[axis],
                        s.position[axis] + s.half_extents[axis],
                    );
                    let (b_lo, b_hi) = block(s.position[axis])
                        .unwrap_or_else(|| panic!("seed {seed}: building {} on a street", s.id));
                    // rapier holds poses in f32: allow its rounding.
                    assert!(
                        lo >= b_lo + cfg.setback_m - 1e-4 && hi <= b_hi - cfg.setback_m + 1e-4,
                        "seed {seed}: building {} spans [{lo}, {hi}] in block [{b_lo}, {b_hi}]",
                        s.id
                    );
                }
                let height = 2.0 * s.half_extents[2];
                assert!(
                    (cfg.building_height_min_m..=cfg.building_height_max_m).contains(&height),
                    "seed {seed}: building {} is {height} m tall",
                    s.id
                );
                assert!(
                    (s.position[2] - s.half_extents[2]).abs() < 1e-4,
                    "on the ground"
                );
            }
            assert_eq!(n, g.blocks * g.blocks * 9);
        }
    }

    #[test]
    fn vehicles_and_uavs_start_on_a_street() {
        let cfg = WorldConfig {
            vehicle_count: 20,
            uav_count: 20,
            ..WorldConfig::default()
        };
        let world = World::generate(&cfg, &route(&cfg), 11).expect("world");
        let g = *world.street_grid();
        for s in world
            .obstacles()
            .filter(|s| matches!(s.class, ObstacleClass::Vehicle | ObstacleClass::Uav))
        {
            // The coordinate across the street lies within the street.
            let across = g
                .nearest_street(s.position[0])
                .1
                .min(g.nearest_street(s.position[1]).1);
            assert!(
                across <= 0.5 * cfg.street_width_m,
                "{:?} {} at {:?} is {across} m from any centerline",
                s.class,
                s.id,
                s.position
            );
            // At t = 0 either parked past a street end, or already driving along the
            // street at a speed of its class.
            let speed = dot(s.velocity, s.velocity).sqrt();
            if speed == 0.0 {
                let along = s.position[0].abs().max(s.position[1].abs());
                assert!(
                    along >= 0.5 * g.extent_m + MOVER_MARGIN_M - 1e-3,
                    "{:?}",
                    s.position
                );
            } else {
                let (lo, hi) = match s.class {
                    ObstacleClass::Vehicle => {
                        (cfg.vehicle_speed_min_mps, cfg.vehicle_speed_max_mps)
                    }
                    _ => (cfg.uav_speed_min_mps, cfg.uav_speed_max_mps),
                };
                assert!(speed >= lo - 1e-9 && speed <= hi + 1e-9, "{speed}");
                assert_eq!(
                    s.velocity.iter().filter(|v| **v != 0.0).count(),
                    1,
                    "along an axis"
                );
            }
        }
    }

    #[test]
    fn falling_objects_park_above_a_point_of_the_route() {
        let cfg = WorldConfig {
            falling_object_count: 12,
            ..WorldConfig::default()
        };
        let r = route(&cfg);
        let world = World::generate(&cfg, &r, 5).expect("world");
        let mut n = 0;
        for s in world
            .obstacles()
            .filter(|s| s.class == ObstacleClass::FallingObject)
        {
            n += 1;
            let (point, distance) = world.falling_object_release_rule(s.id).expect("falling");
            assert_eq!(
                world.falling_object_released_at(s.id).expect("falling"),
                None
            );
            // The release point is on the route, past the start of the encounters.
            let arc = r.closest_arc_m(point);
            assert!(arc >= cfg.encounter_start_arc_m - 1e-9, "arc {arc}");
            let on_route = r.point_at_arc(arc).0;
            assert!(sub(on_route, point).iter().all(|d| d.abs() < 1e-9));
            assert!((cfg.release_distance_min_m..=cfg.release_distance_max_m).contains(&distance));
            // Parked above it, within the lateral offset.
            let d = sub(s.position, point);
            assert!(
                d[2] >= cfg.falling_object_height_above_route_min_m - 1e-4
                    && d[2] <= cfg.falling_object_height_above_route_max_m + 1e-4,
                "{d:?}"
            );
            let lateral = (d[0] * d[0] + d[1] * d[1]).sqrt();
            assert!(
                lateral <= cfg.falling_object_lateral_offset_max_m + 1e-4,
                "{d:?}"
            );
        }
        assert_eq!(n, 12);
    }

    #[test]
    fn route_nodes_are_the_intersections_along_the_route() {
        let cfg = WorldConfig::default();
        let grid = StreetGrid::from_validated(&cfg);
        // Along the street y = 0 from x = -128 to 128, then north to y = 64.
        let r = PatrolRoute::new(vec![
            [-128.0, 0.0, 10.0],
            [128.0, 0.0, 10.0],
            [128.0, 64.0, 10.0],
        ])
        .expect("route");
        let nodes = route_nodes(&r, &grid);
        let arcs: Vec<f64> = nodes.iter().map(|n| n.arc_m).collect();
        // The start is no node; streets every 64 m, the corner and the end included.
        assert_eq!(arcs, [64.0, 128.0, 192.0, 256.0, 320.0]);
        assert_eq!(nodes[3].point, [128.0, 0.0, 10.0]);
        assert_eq!(nodes[3].tangent, [1.0, 0.0, 0.0]);
        assert_eq!(nodes[4].point, [128.0, 64.0, 10.0]);
        assert_eq!(nodes[4].tangent, [0.0, 1.0, 0.0]);
    }
}
