//! Encounter counting: the moving obstacles that came within a range of the UAV.

use super::World;
use crate::world::ObstacleClass;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::WorldConfig;
    use crate::world::route::PatrolRoute;

    #[test]
    fn each_moving_obstacle_counts_once() {
        let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
        let mut world = World::generate(&WorldConfig::empty(), &route, 1).expect("world");
        let car = world
            .insert_box(
                ObstacleClass::Vehicle,
                [10.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
                [0.0; 3],
            )
            .expect("vehicle");
        let bin = world
            .insert_box(
                ObstacleClass::FallingObject,
                [0.0, 15.0, 1.0],
                [0.5, 0.5, 0.5],
                [0.0; 3],
            )
            .expect("falling object");
        let house = world
            .insert_box(
                ObstacleClass::Building,
                [0.0, -5.0, 5.0],
                [1.0, 1.0, 5.0],
                [0.0; 3],
            )
            .expect("building");
        let mut counter = EncounterCounter::new();
        assert_eq!(counter.observe(&world, [0.0, 0.0, 1.0], 12.0), 1, "the car");
        assert_eq!(
            counter.observe(&world, [0.0, 0.0, 1.0], 12.0),
            0,
            "seen already"
        );
        assert_eq!(counter.observe(&world, [0.0, 0.0, 1.0], 20.0), 1, "the bin");
        assert_eq!(counter.observe(&world, [0.0, 0.0, 1.0], 20.0), 0);
        assert_eq!(counter.count(), 2);
        assert_eq!(counter.count_of(ObstacleClass::Vehicle), 1);
        assert_eq!(counter.count_of(ObstacleClass::FallingObject), 1);
        assert_eq!(
            counter.count_of(ObstacleClass::Building),
            0,
            "buildings never count"
        );
        assert_eq!(counter.count_of(ObstacleClass::Uav), 0);
        assert!(counter.seen(car) && counter.seen(bin));
        assert!(!counter.seen(house) && !counter.seen(99));

        // An obstacle added later is counted when it comes in range.
        let other = world
            .insert_box(
                ObstacleClass::Uav,
                [0.0, 0.0, 4.0],
                [0.3, 0.3, 0.1],
                [0.0; 3],
            )
            .expect("uav");
        assert_eq!(counter.observe(&world, [0.0, 0.0, 1.0], 20.0), 1);
        assert!(counter.seen(other));
        assert_eq!(counter.count(), 3);
        assert_eq!(counter.count_of(ObstacleClass::Uav), 1);
    }
}
