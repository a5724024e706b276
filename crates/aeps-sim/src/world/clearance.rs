//! Clearance queries: hull-to-surface distances from a UAV to the ground and to every
//! obstacle class, and the moving obstacles near a point.

use super::{UavHandle, World, f3};
use crate::Error;
use crate::world::ObstacleClass;
use crate::world::geometry::{OrientedBox, StaticBox};
use rapier3d::parry::query as parry_query;
use rapier3d::prelude::*;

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
}
