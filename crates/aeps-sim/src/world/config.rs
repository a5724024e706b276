//! The parameters of a generated world ([`WorldConfig`]), their documented defaults
//! and their bounds ([`WorldConfig::validate`]).

use crate::Error;
use crate::world::route::StreetGrid;
use serde::{Deserialize, Serialize};

/// Most obstacles (buildings + vehicles + falling objects + other UAVs) a world may hold.
pub const MAX_OBSTACLES: usize = 5000;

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

pub(super) fn lot_grid(buildings_per_block: u32) -> (u32, u32) {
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
        self.validate_community()?;
        self.validate_vehicles_and_falling_objects()?;
        self.validate_uavs()?;
        self.validate_schedule()
    }

    /// The community's size, blocks, streets and buildings, and the obstacle count.
    fn validate_community(&self) -> Result<(), Error> {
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
        // size_m, block_m and street_width_m are checked above.
        let blocks = StreetGrid::from_validated(self).blocks as f64;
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
        Ok(())
    }

    /// Vehicles and falling objects.
    fn validate_vehicles_and_falling_objects(&self) -> Result<(), Error> {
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
        Ok(())
    }

    /// The other UAVs.
    fn validate_uavs(&self) -> Result<(), Error> {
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
        Ok(())
    }

    /// The encounter schedule and the physics.
    fn validate_schedule(&self) -> Result<(), Error> {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The field path of the error `cfg` fails with.
    fn offending_field(cfg: &WorldConfig) -> String {
        match cfg.validate() {
            Err(Error::Config(e)) => e.path,
            other => panic!("expected a config error, got {other:?}"),
        }
    }

    #[test]
    fn default_and_empty_validate() {
        assert_eq!(WorldConfig::default().validate(), Ok(()));
        let empty = WorldConfig::empty();
        assert_eq!(empty.validate(), Ok(()));
        assert_eq!(
            (
                empty.buildings_per_block,
                empty.vehicle_count,
                empty.falling_object_count,
                empty.uav_count
            ),
            (0, 0, 0, 0)
        );
        assert_eq!(empty.size_m, WorldConfig::default().size_m);
    }

    #[test]
    fn validate_names_the_offending_field() {
        type Edit = fn(&mut WorldConfig);
        let cases: [(&str, Edit); 17] = [
            ("size_m", |c| c.size_m = 10.0),
            ("size_m", |c| c.size_m = f64::NAN),
            // In range, but smaller than one block and its two streets (50 + 2 x 14).
            ("size_m", |c| c.size_m = 70.0),
            ("block_m", |c| c.block_m = 2.0),
            ("street_width_m", |c| c.street_width_m = 1.0),
            ("setback_m", |c| c.setback_m = -1.0),
            // 16 lots of 12.5 m leave 0.5 m with 6 m setbacks.
            ("buildings_per_block", |c| {
                c.buildings_per_block = 16;
                c.setback_m = 6.0;
            }),
            ("buildings_per_block", |c| c.buildings_per_block = 401),
            // 83^2 blocks x 1 building > MAX_OBSTACLES.
            ("buildings_per_block", |c| {
                c.size_m = 5000.0;
                c.block_m = 57.0;
                c.street_width_m = 3.0;
                c.buildings_per_block = 1;
            }),
            ("vehicle_count", |c| c.vehicle_count = 5001),
            ("falling_object_count", |c| c.falling_object_count = 5001),
            ("uav_count", |c| c.uav_count = 5001),
            ("building_height_max_m", |c| c.building_height_max_m = 5.0),
            ("falling_object_size_max_m", |c| {
                c.falling_object_size_max_m[2] = 0.3;
            }),
            ("uav_speed_min_mps", |c| c.uav_speed_min_mps = -1.0),
            ("gravity_mps2", |c| c.gravity_mps2 = f64::INFINITY),
            ("physics_substeps", |c| c.physics_substeps = 0),
        ];
        for (field, edit) in cases {
            let mut cfg = WorldConfig::default();
            edit(&mut cfg);
            assert_eq!(offending_field(&cfg), format!("world.{field}"), "{cfg:?}");
        }
    }

    #[test]
    fn the_obstacle_limit_counts_buildings_and_movers_together() {
        // 4 x 4 blocks of 4 buildings = 64; with movers at the limit the total passes it.
        let mut cfg = WorldConfig {
            vehicle_count: 4000,
            uav_count: 936,
            falling_object_count: 0,
            ..WorldConfig::default()
        };
        assert_eq!(cfg.validate(), Ok(()), "64 + 4936 = 5000 obstacles");
        cfg.uav_count += 1;
        assert_eq!(offending_field(&cfg), "world.buildings_per_block");
    }

    #[test]
    fn lots_form_a_near_square_grid() {
        assert_eq!(lot_grid(0), (0, 0));
        assert_eq!(lot_grid(1), (1, 1));
        assert_eq!(lot_grid(4), (2, 2));
        assert_eq!(lot_grid(5), (3, 2));
        assert_eq!(lot_grid(10), (4, 3));
        for n in 1..=400 {
            let (cols, rows) = lot_grid(n);
            assert!(
                cols * rows >= n && cols * (rows - 1) < n,
                "{n}: {cols} x {rows}"
            );
            assert!(cols >= rows && cols - rows <= 1, "{n}: {cols} x {rows}");
        }
    }
}
