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
