//! Obstacle tracking from lidar points: the only way obstacles reach the planner.
//!
//! Each scan ([`Tracker::update`]):
//! 1. ground returns (`z < ground_height_m`) are dropped;
//! 2. the rest are clustered: points fall into cells of `cell_xy_m x cell_xy_m x
//!    cell_z_m`, and cells that touch (26-neighbourhood) form a cluster. Clusters are
//!    numbered by their first cell in point order, so the result is deterministic;
//! 3. large clusters (taller than `static_min_height_m` or wider than
//!    `static_min_extent_m`), and clusters lying mostly in cells that earlier scans
//!    found static, are **static structures** (buildings): they are reported in
//!    [`Tracker::static_obstacles`], rebuilt every scan, and never become tracks;
//! 4. the other clusters are associated with the tracks (greedy nearest neighbour on
//!    the predicted centroid, within `gate_m`); an alpha-beta filter on the centroid
//!    estimates each track's position and velocity (the first velocity is the
//!    two-point difference); unmatched clusters start tracks, tracks unmatched for more
//!    than `max_missed_scans` scans are dropped.
//!
//! Tracks hold only what the lidar measured: no ids, classes or states of the world.

use crate::world::WorldError;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// Tracker parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Points below this height are ground returns and dropped (m). Default 0.3.
    pub ground_height_m: f64,
    /// Horizontal side of a clustering cell (m). Default 1.5.
    pub cell_xy_m: f64,
    /// Vertical side of a clustering cell (m); taller than wide so that the sparse
    /// channels of a far wall still connect. Default 2.5.
    pub cell_z_m: f64,
    /// Fewest points a cluster needs to count. Default 2.
    pub min_points: u32,
    /// Association gate: largest distance from a track's predicted centroid to a
    /// cluster centroid (m). Default 3.
    pub gate_m: f64,
    /// Alpha-beta filter position gain. Default 0.5.
    pub alpha: f64,
    /// Alpha-beta filter velocity gain. Default 0.15.
    pub beta: f64,
    /// A track unmatched for more scans than this is dropped. Default 3.
    pub max_missed_scans: u32,
    /// A cluster at least this tall is a static structure (m). Default 3.
    pub static_min_height_m: f64,
    /// A cluster at least this wide (x or y) is a static structure (m). Default 8.
    pub static_min_extent_m: f64,
    /// Remember the cells of static structures, and call static a later cluster whose
    /// points lie mostly in them. Default true.
    pub static_memory: bool,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            ground_height_m: 0.3,
            cell_xy_m: 1.5,
            cell_z_m: 2.5,
            min_points: 2,
            gate_m: 3.0,
            alpha: 0.5,
            beta: 0.15,
            max_missed_scans: 3,
            static_min_height_m: 3.0,
            static_min_extent_m: 8.0,
            static_memory: true,
        }
    }
}

/// Most points one update considers (the rest are ignored).
pub const MAX_POINTS_PER_UPDATE: usize = 1 << 21;
/// Most cells the static memory holds; past it, no new cell is remembered.
pub const MAX_STATIC_CELLS: usize = 1 << 20;

impl TrackerConfig {
    /// Checks every field against its bounds.
    ///
    /// # Errors
    /// [`WorldError::InvalidConfig`] naming the first offending field.
    pub fn validate(&self) -> Result<(), WorldError> {
        let range = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(WorldError::InvalidConfig {
                    section: "tracker",
                    field,
                    reason: format!("must be in [{lo}, {hi}], got {v}"),
                })
            }
        };
        range("ground_height_m", self.ground_height_m, -100.0, 100.0)?;
        range("cell_xy_m", self.cell_xy_m, 0.05, 100.0)?;
        range("cell_z_m", self.cell_z_m, 0.05, 100.0)?;
        range("min_points", f64::from(self.min_points), 1.0, 1e6)?;
        range("gate_m", self.gate_m, 0.0, 1000.0)?;
        range("alpha", self.alpha, 0.0, 1.0)?;
        range("beta", self.beta, 0.0, 2.0)?;
        range("max_missed_scans", f64::from(self.max_missed_scans), 0.0, 1e4)?;
        range("static_min_height_m", self.static_min_height_m, 0.0, 1e4)?;
        range("static_min_extent_m", self.static_min_extent_m, 0.0, 1e4)?;
        Ok(())
    }
}

/// A tracked (moving or movable) obstacle, as measured by the lidar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track {
    /// Track id, unique for the tracker's life, in creation order.
    pub id: u32,
    /// Filtered centroid of the track's points (m, world frame).
    pub position: [f64; 3],
    /// Estimated velocity (m/s); zero until the second hit.
    pub velocity: [f64; 3],
    /// Half extents of the axis-aligned box around the last cluster (m).
    pub half_extents: [f64; 3],
    /// Scans since the track was created, counting that scan.
    pub age_scans: u32,
    /// Scans in which the track was matched to a cluster, counting the first.
    pub hits: u32,
    /// Consecutive scans without a match (0 when matched in the last scan).
    pub missed_scans: u32,
}

/// A static structure seen in the last scan: the axis-aligned box of its points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticObstacle {
    /// Centre of the box (m).
    pub position: [f64; 3],
    /// Half extents of the box (m).
    pub half_extents: [f64; 3],
}

type CellKey = (i32, i32, i32);

/// A small multiplicative hasher for cell keys (only lookups are made, never
/// iteration, so its order cannot reach any output).
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        crate::noise::splitmix64(self.0)
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn write_i32(&mut self, i: i32) {
        self.0 = (self.0.rotate_left(21) ^ u64::from(i as u32)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

type CellMap = HashMap<CellKey, u32, BuildHasherDefault<CellHasher>>;
type CellSet = HashSet<CellKey, BuildHasherDefault<CellHasher>>;

#[derive(Clone, Copy, Debug)]
struct Cluster {
    count: u32,
    in_static: u32,
    sum: [f64; 3],
    min: [f64; 3],
    max: [f64; 3],
    is_static: bool,
}

impl Cluster {
    const EMPTY: Self = Self {
        count: 0,
        in_static: 0,
        sum: [0.0; 3],
        min: [f64::INFINITY; 3],
        max: [f64::NEG_INFINITY; 3],
        is_static: false,
    };
}

/// The lidar obstacle tracker. Buffers are reused: after a few scans an update
/// allocates only when a scan is larger than any before.
#[derive(Debug, Default)]
pub struct Tracker {
    cfg: TrackerConfig,
    tracks: Vec<Track>,
    statics: Vec<StaticObstacle>,
    next_id: u32,
    last_t_s: Option<f64>,
    static_cells: CellSet,
    // Scratch.
    cells: CellMap,
    cell_keys: Vec<CellKey>,
    parent: Vec<u32>,
    point_cell: Vec<(u32, u32)>,
    cell_cluster: Vec<u32>,
    clusters: Vec<Cluster>,
    pairs: Vec<(f64, u32, u32)>,
    track_taken: Vec<bool>,
    cluster_taken: Vec<bool>,
}

impl std::fmt::Debug for CellHasher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("CellHasher")
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// The 13 neighbour offsets that come after `(0, 0, 0)` in lexicographic order: each
/// touching pair of cells is visited once.
const FORWARD: [(i32, i32, i32); 13] = [
    (0, 0, 1),
    (0, 1, -1),
    (0, 1, 0),
    (0, 1, 1),
    (1, -1, -1),
    (1, -1, 0),
    (1, -1, 1),
    (1, 0, -1),
    (1, 0, 0),
    (1, 0, 1),
    (1, 1, -1),
    (1, 1, 0),
    (1, 1, 1),
];

impl Tracker {
    /// A tracker with the given configuration.
    ///
    /// # Errors
    /// [`WorldError::InvalidConfig`] if the configuration does not validate.
    pub fn new(cfg: TrackerConfig) -> Result<Self, WorldError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            ..Self::default()
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// The current tracks, in creation order.
    #[must_use]
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The static structures of the last scan.
    #[must_use]
    pub fn static_obstacles(&self) -> &[StaticObstacle] {
        &self.statics
    }

    /// Forgets all tracks, static memory and timing.
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.statics.clear();
        self.static_cells.clear();
        self.last_t_s = None;
    }

    fn key(&self, p: [f64; 3]) -> CellKey {
        let q = |v: f64, s: f64| (v / s).floor().clamp(-1e9, 1e9) as i32;
        (
            q(p[0], self.cfg.cell_xy_m),
            q(p[1], self.cfg.cell_xy_m),
            q(p[2], self.cfg.cell_z_m),
        )
    }

    /// Processes one scan taken at `t_s` (world-frame points, m). Non-finite points
    /// are ignored, and at most [`MAX_POINTS_PER_UPDATE`] points are used.
    ///
    /// # Errors
    /// [`WorldError::InvalidArgument`] if `t_s` is not finite or earlier than the
    /// previous update.
    pub fn update(&mut self, t_s: f64, points_world: &[[f64; 3]]) -> Result<(), WorldError> {
        if !t_s.is_finite() || self.last_t_s.is_some_and(|t0| t_s < t0) {
            return Err(WorldError::InvalidArgument(format!(
                "tracker update time must be finite and not decrease, got {t_s} after {:?}",
                self.last_t_s
            )));
        }
        let dt = self.last_t_s.map_or(0.0, |t0| t_s - t0);
        self.last_t_s = Some(t_s);
        self.cluster(points_world);
        self.classify(points_world);
        self.associate(dt);
        Ok(())
    }

    fn cluster(&mut self, points: &[[f64; 3]]) {
        self.cells.clear();
        self.cell_keys.clear();
        self.point_cell.clear();
        for (i, p) in points.iter().take(MAX_POINTS_PER_UPDATE).enumerate() {
            if !p.iter().all(|c| c.is_finite()) || p[2] < self.cfg.ground_height_m {
                continue;
            }
            let k = self.key(*p);
            let next = self.cell_keys.len() as u32;
            let c = *self.cells.entry(k).or_insert(next);
            if c == next {
                self.cell_keys.push(k);
            }
            self.point_cell.push((i as u32, c));
        }
        let n = self.cell_keys.len();
        self.parent.clear();
        self.parent.extend(0..n as u32);
        for c in 0..n {
            let (x, y, z) = self.cell_keys[c];
            for (dx, dy, dz) in FORWARD {
                let nk = (x.saturating_add(dx), y.saturating_add(dy), z.saturating_add(dz));
                if let Some(&o) = self.cells.get(&nk) {
                    let (a, b) = (find(&mut self.parent, c as u32), find(&mut self.parent, o));
                    // The smaller index becomes the root: roots are first cells.
                    if a < b {
                        self.parent[b as usize] = a;
                    } else if b < a {
                        self.parent[a as usize] = b;
                    }
                }
            }
        }
        self.cell_cluster.clear();
        self.cell_cluster.resize(n, u32::MAX);
        self.clusters.clear();
        for c in 0..n {
            let r = find(&mut self.parent, c as u32) as usize;
            if self.cell_cluster[r] == u32::MAX {
                self.cell_cluster[r] = self.clusters.len() as u32;
                self.clusters.push(Cluster::EMPTY);
            }
            self.cell_cluster[c] = self.cell_cluster[r];
        }
        for &(i, c) in &self.point_cell {
            let p = points[i as usize];
            let in_static = self.cfg.static_memory && self.static_cells.contains(&self.cell_keys[c as usize]);
            let cl = &mut self.clusters[self.cell_cluster[c as usize] as usize];
            cl.count += 1;
            cl.in_static += u32::from(in_static);
            for (k, pk) in p.iter().enumerate() {
                cl.sum[k] += pk;
                cl.min[k] = cl.min[k].min(*pk);
                cl.max[k] = cl.max[k].max(*pk);
            }
        }
    }

    fn classify(&mut self, _points: &[[f64; 3]]) {
        self.statics.clear();
        for cl in &mut self.clusters {
            if cl.count < self.cfg.min_points {
                continue;
            }
            let ext = [cl.max[0] - cl.min[0], cl.max[1] - cl.min[1], cl.max[2] - cl.min[2]];
            cl.is_static = ext[2] >= self.cfg.static_min_height_m
                || ext[0].max(ext[1]) >= self.cfg.static_min_extent_m
                || (self.cfg.static_memory && 2 * cl.in_static > cl.count);
            if cl.is_static {
                self.statics.push(StaticObstacle {
                    position: [
                        0.5 * (cl.min[0] + cl.max[0]),
                        0.5 * (cl.min[1] + cl.max[1]),
                        0.5 * (cl.min[2] + cl.max[2]),
                    ],
                    half_extents: [0.5 * ext[0], 0.5 * ext[1], 0.5 * ext[2]],
                });
            }
        }
        if self.cfg.static_memory {
            for (c, key) in self.cell_keys.iter().enumerate() {
                if self.static_cells.len() >= MAX_STATIC_CELLS {
                    break;
                }
                if self.clusters[self.cell_cluster[c] as usize].is_static {
                    self.static_cells.insert(*key);
                }
            }
        }
    }

    fn associate(&mut self, dt: f64) {
        let gate = self.cfg.gate_m;
        let measured = |cl: &Cluster| {
            let n = f64::from(cl.count);
            [cl.sum[0] / n, cl.sum[1] / n, cl.sum[2] / n]
        };
        // Candidate pairs within the gate, nearest first (ties by index).
        self.pairs.clear();
        for (ti, t) in self.tracks.iter().enumerate() {
            let pred = [
                t.position[0] + t.velocity[0] * dt,
                t.position[1] + t.velocity[1] * dt,
                t.position[2] + t.velocity[2] * dt,
            ];
            for (ci, cl) in self.clusters.iter().enumerate() {
                if cl.is_static || cl.count < self.cfg.min_points {
                    continue;
                }
                let m = measured(cl);
                let d = ((m[0] - pred[0]).powi(2) + (m[1] - pred[1]).powi(2) + (m[2] - pred[2]).powi(2))
                    .sqrt();
                if d <= gate {
                    self.pairs.push((d, ti as u32, ci as u32));
                }
            }
        }
        self.pairs
            .sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        self.track_taken.clear();
        self.track_taken.resize(self.tracks.len(), false);
        self.cluster_taken.clear();
        self.cluster_taken.resize(self.clusters.len(), false);
        let (alpha, beta) = (self.cfg.alpha, self.cfg.beta);
        for &(_, ti, ci) in &self.pairs {
            let (ti, ci) = (ti as usize, ci as usize);
            if self.track_taken[ti] || self.cluster_taken[ci] {
                continue;
            }
            self.track_taken[ti] = true;
            self.cluster_taken[ci] = true;
            let cl = self.clusters[ci];
            let z = measured(&cl);
            let t = &mut self.tracks[ti];
            if dt > 0.0 {
                if t.hits == 1 {
                    for (k, zk) in z.iter().enumerate() {
                        t.velocity[k] = (zk - t.position[k]) / dt;
                        t.position[k] = *zk;
                    }
                } else {
                    for (k, zk) in z.iter().enumerate() {
                        let pred = t.position[k] + t.velocity[k] * dt;
                        let r = zk - pred;
                        t.position[k] = pred + alpha * r;
                        t.velocity[k] += beta / dt * r;
                    }
                }
            } else {
                t.position = z;
            }
            for k in 0..3 {
                t.half_extents[k] = 0.5 * (cl.max[k] - cl.min[k]);
            }
            t.hits += 1;
            t.age_scans += 1;
            t.missed_scans = 0;
        }
        // Unmatched tracks coast, and die after too many misses.
        let max_missed = self.cfg.max_missed_scans;
        for (ti, t) in self.tracks.iter_mut().enumerate() {
            if !self.track_taken[ti] {
                for k in 0..3 {
                    t.position[k] += t.velocity[k] * dt;
                }
                t.age_scans += 1;
                t.missed_scans += 1;
            }
        }
        self.tracks.retain(|t| t.missed_scans <= max_missed);
        // Unmatched clusters start tracks.
        for (ci, cl) in self.clusters.iter().enumerate() {
            if cl.is_static || cl.count < self.cfg.min_points || self.cluster_taken[ci] {
                continue;
            }
            let z = measured(cl);
            self.tracks.push(Track {
                id: self.next_id,
                position: z,
                velocity: [0.0; 3],
                half_extents: [
                    0.5 * (cl.max[0] - cl.min[0]),
                    0.5 * (cl.max[1] - cl.min[1]),
                    0.5 * (cl.max[2] - cl.min[2]),
                ],
                age_scans: 1,
                hits: 1,
                missed_scans: 0,
            });
            self.next_id = self.next_id.wrapping_add(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blob(c: [f64; 3], n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let a = i as f64 * 0.7;
                [c[0] + 0.3 * a.cos(), c[1] + 0.3 * a.sin(), c[2] + 0.05 * i as f64 / n as f64]
            })
            .collect()
    }

    #[test]
    fn two_blobs_two_tracks_and_velocity() {
        let mut tr = Tracker::new(TrackerConfig::default()).expect("valid");
        for k in 0..20 {
            let t = k as f64 * 0.1;
            let mut pts = blob([10.0 + 2.0 * t, 0.0, 5.0], 20);
            pts.extend(blob([0.0, 10.0, 5.0], 20));
            pts.push([3.0, 3.0, 0.01]); // ground
            tr.update(t, &pts).expect("update");
        }
        assert_eq!(tr.tracks().len(), 2);
        let moving = tr.tracks().iter().find(|t| t.position[0] > 5.0).expect("moving track");
        assert!((moving.velocity[0] - 2.0).abs() < 1e-6, "{:?}", moving.velocity);
        assert_eq!(moving.hits, 20);
        let still = tr.tracks().iter().find(|t| t.position[1] > 5.0).expect("still track");
        assert!(still.velocity.iter().all(|v| v.abs() < 1e-9));
    }

    #[test]
    fn walls_are_static() {
        let mut tr = Tracker::new(TrackerConfig::default()).expect("valid");
        let wall: Vec<[f64; 3]> = (0..40)
            .flat_map(|i| (0..10).map(move |j| [i as f64 * 0.5, 9.0, 1.0 + j as f64]))
            .collect();
        tr.update(0.0, &wall).expect("update");
        assert!(tr.tracks().is_empty());
        assert_eq!(tr.static_obstacles().len(), 1);
        // A small piece of the same wall, seen later, is remembered as static.
        tr.update(0.1, &wall[..6]).expect("update");
        assert!(tr.tracks().is_empty());
    }

    #[test]
    fn lost_tracks_are_dropped() {
        let mut tr = Tracker::new(TrackerConfig::default()).expect("valid");
        tr.update(0.0, &blob([5.0, 5.0, 5.0], 10)).expect("update");
        for k in 1..=4 {
            tr.update(f64::from(k) * 0.1, &[]).expect("update");
        }
        assert!(tr.tracks().is_empty());
        assert!(tr.update(0.0, &[]).is_err(), "time going backwards is refused");
    }
}
