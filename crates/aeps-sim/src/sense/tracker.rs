//! Obstacle tracking from lidar points: the only way obstacles reach the planner.
//!
//! Each scan ([`Tracker::update_seen_from`], or [`Tracker::update`] when the sensor
//! position is unknown):
//! 1. ground returns (`z < ground_height_m`) are dropped;
//! 2. the rest are clustered: points fall into cells of `cell_xy_m x cell_xy_m x
//!    cell_z_m`, and cells that touch (26-neighbourhood) form a cluster. Clusters are
//!    numbered by their first cell in point order, so the result is deterministic;
//! 3. large clusters (taller than `static_min_height_m` or wider than
//!    `static_min_extent_m`), and clusters lying mostly in cells that earlier scans
//!    found static, are **static structures** (buildings): they are reported in
//!    [`Tracker::static_obstacles`], rebuilt every scan, and never become tracks;
//! 4. the other clusters are associated with the tracks (greedy nearest neighbour on
//!    the predicted centroid, within `gate_m`) and measured: seen from a known
//!    sensor position, by the middle of the silhouette across the line of sight and
//!    the nearest return pushed back by the track's box depth along it (the centroid
//!    drifts along an object as the faces in view change, which reads as a velocity
//!    error of several percent); otherwise by the centroid. Each track's position and
//!    velocity are a least-squares line through its last `velocity_window_scans`
//!    measurements, evaluated at the newest (a parabola instead when it fits markedly
//!    better: a falling object), which averages out the jitter of sparse returns;
//!    unmatched clusters start tracks, tracks unmatched for more than
//!    `max_missed_scans` scans are dropped.
//!
//! Tracks hold only what the lidar measured: no ids, classes or states of the world.

use crate::Error;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// Tracker parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Points below this height are ground returns and dropped (m). Default 0.3.
    pub ground_height_m: f64,
    /// Horizontal side of a clustering cell (m). Default 2.
    pub cell_xy_m: f64,
    /// Vertical side of a clustering cell (m); taller than wide so that the sparse
    /// channels of a far wall still connect. Default 2.5.
    pub cell_z_m: f64,
    /// Fewest points a cluster needs to count. Default 2.
    pub min_points: u32,
    /// Association gate: largest distance from a track's predicted centroid to a
    /// cluster centroid (m). Default 3.
    pub gate_m: f64,
    /// Velocity and position come from a least-squares fit through the centroids of
    /// the last this many matched scans. Default 15 (1.5 s at 10 Hz).
    pub velocity_window_scans: u32,
    /// With at least this many centroids in the window, a parabola is fitted too and
    /// used instead of the line when it fits markedly better (an accelerating object:
    /// a falling one). Default 6.
    pub quadratic_min_scans: u32,
    /// "Markedly better": the line's residual sum of squares is this many times the
    /// parabola's, and its RMS residual above `quadratic_min_rms_m`. Default 4.
    pub quadratic_ratio: f64,
    /// Smallest RMS residual of the line (m) for which a parabola is considered.
    /// Default 0.1.
    pub quadratic_min_rms_m: f64,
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
            cell_xy_m: 2.0,
            cell_z_m: 2.5,
            min_points: 2,
            gate_m: 3.0,
            velocity_window_scans: 15,
            quadratic_min_scans: 6,
            quadratic_ratio: 4.0,
            quadratic_min_rms_m: 0.1,
            max_missed_scans: 3,
            static_min_height_m: 3.0,
            static_min_extent_m: 8.0,
            static_memory: true,
        }
    }
}

/// Most points one update considers (the rest are ignored).
pub const MAX_POINTS_PER_UPDATE: usize = 1 << 21;
/// Largest dense clustering grid (cells); scans spanning more use a hash map.
pub const MAX_DENSE_CELLS: usize = 1 << 22;
/// Longest velocity window (scans).
pub const MAX_WINDOW: usize = 32;
/// Most cells the static memory holds; past it, no new cell is remembered.
pub const MAX_STATIC_CELLS: usize = 1 << 20;

impl TrackerConfig {
    /// Checks every field against its bounds.
    ///
    /// # Errors
    /// [`Error::Config`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        let range = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(Error::config(
                    "tracker",
                    field,
                    format!("must be in [{lo}, {hi}], got {v}"),
                ))
            }
        };
        range("ground_height_m", self.ground_height_m, -100.0, 100.0)?;
        range("cell_xy_m", self.cell_xy_m, 0.05, 100.0)?;
        range("cell_z_m", self.cell_z_m, 0.05, 100.0)?;
        range("min_points", f64::from(self.min_points), 1.0, 1e6)?;
        range("gate_m", self.gate_m, 0.0, 1000.0)?;
        range(
            "velocity_window_scans",
            f64::from(self.velocity_window_scans),
            2.0,
            MAX_WINDOW as f64,
        )?;
        range(
            "quadratic_min_scans",
            f64::from(self.quadratic_min_scans),
            3.0,
            1e6,
        )?;
        range("quadratic_ratio", self.quadratic_ratio, 1.0, 1e6)?;
        range("quadratic_min_rms_m", self.quadratic_min_rms_m, 0.0, 100.0)?;
        range(
            "max_missed_scans",
            f64::from(self.max_missed_scans),
            0.0,
            1e4,
        )?;
        range("static_min_height_m", self.static_min_height_m, 0.0, 1e4)?;
        range("static_min_extent_m", self.static_min_extent_m, 0.0, 1e4)?;
        Ok(())
    }
}

/// A tracked (moving or movable) obstacle, as measured by the lidar.
///
/// Its position is the fitted centroid of the object's visible returns (not the
/// centre of the object): the visible surface lies within about `half_extents` of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track {
    /// Track id, unique for the tracker's life, in creation order.
    pub id: u32,
    /// Filtered centroid of the track's points (m, world frame).
    pub position: [f64; 3],
    /// Estimated velocity (m/s); zero until the second hit.
    pub velocity: [f64; 3],
    /// Half extents of the axis-aligned box of the track (m): per axis, half the
    /// largest extent its clusters showed.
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

/// The centroids of a track's last matched scans (a ring buffer, no allocation).
#[derive(Clone, Copy, Debug)]
struct History {
    t_s: [f64; MAX_WINDOW],
    p: [[f64; 3]; MAX_WINDOW],
    /// Extent of the cluster's box in each scan.
    ext: [[f64; 3]; MAX_WINDOW],
    /// Horizontal line of sight of each sample (zero when the sample is a centroid):
    /// the sample's position is `p` pushed back along it by the box's support depth
    /// for the *current* size estimate, so that learning the size later does not
    /// read as motion.
    los: [[f64; 2]; MAX_WINDOW],
    /// Largest extent per axis over the track's life.
    size: [f64; 3],
    len: usize,
    head: usize,
}

impl History {
    fn new(t_s: f64, p: [f64; 3], los: [f64; 2], ext: [f64; 3]) -> Self {
        let mut h = Self {
            t_s: [0.0; MAX_WINDOW],
            p: [[0.0; 3]; MAX_WINDOW],
            ext: [[0.0; 3]; MAX_WINDOW],
            los: [[0.0; 2]; MAX_WINDOW],
            size: ext,
            len: 0,
            head: 0,
        };
        h.push(t_s, p, los, ext, 1);
        h
    }

    fn push(&mut self, t_s: f64, p: [f64; 3], los: [f64; 2], ext: [f64; 3], window: usize) {
        let window = window.clamp(1, MAX_WINDOW);
        self.t_s[self.head] = t_s;
        self.p[self.head] = p;
        self.los[self.head] = los;
        self.ext[self.head] = ext;
        for (s, e) in self.size.iter_mut().zip(ext) {
            *s = s.max(e);
        }
        self.head = (self.head + 1) % MAX_WINDOW;
        self.len = (self.len + 1).min(window);
    }

    /// Drops the newest sample (to replace it).
    fn pop(&mut self) {
        if self.len > 0 {
            self.head = (self.head + MAX_WINDOW - 1) % MAX_WINDOW;
            self.len -= 1;
        }
    }

    /// The samples, newest first: `(t, position)`.
    fn iter(&self) -> impl Iterator<Item = (f64, [f64; 3])> + '_ {
        (1..=self.len).map(move |k| {
            let i = (self.head + MAX_WINDOW - k) % MAX_WINDOW;
            let u = self.los[i];
            let d = 0.5 * (u[0].abs() * self.size[0] + u[1].abs() * self.size[1]);
            let p = self.p[i];
            (self.t_s[i], [p[0] + d * u[0], p[1] + d * u[1], p[2]])
        })
    }
}

/// Fits `y(tau) = a + b tau (+ c tau^2)` per axis through the history, with `tau`
/// relative to the newest sample, and returns `(a, b)`: position and velocity now.
fn fit(h: &History, cfg: &TrackerConfig) -> ([f64; 3], [f64; 3]) {
    let Some((t0, newest)) = h.iter().next() else {
        return ([0.0; 3], [0.0; 3]);
    };
    if h.len < 2 {
        return (newest, [0.0; 3]);
    }
    // Moments of tau.
    let mut m = [0.0f64; 5];
    for (t, _) in h.iter() {
        let tau = t - t0;
        let mut pw = 1.0;
        for mk in &mut m {
            *mk += pw;
            pw *= tau;
        }
    }
    let mut pos = newest;
    let mut vel = [0.0; 3];
    for k in 0..3 {
        let (mut sy, mut sty, mut st2y) = (0.0, 0.0, 0.0);
        for (t, p) in h.iter() {
            let tau = t - t0;
            sy += p[k];
            sty += tau * p[k];
            st2y += tau * tau * p[k];
        }
        let den = m[0] * m[2] - m[1] * m[1];
        if den.abs() < 1e-12 {
            continue;
        }
        let b = (m[0] * sty - m[1] * sy) / den;
        let a = (sy - b * m[1]) / m[0];
        let (mut best_a, mut best_b) = (a, b);
        if h.len >= cfg.quadratic_min_scans as usize {
            let ssr_lin: f64 = h
                .iter()
                .map(|(t, p)| (p[k] - a - b * (t - t0)).powi(2))
                .sum();
            // Normal equations of the parabola, by Cramer's rule.
            let mat = [[m[0], m[1], m[2]], [m[1], m[2], m[3]], [m[2], m[3], m[4]]];
            let rhs = [sy, sty, st2y];
            let det3 = |c: &[[f64; 3]; 3]| {
                c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
                    - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
                    + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0])
            };
            let d = det3(&mat);
            if d.abs() > 1e-18 {
                let solve = |col: usize| {
                    let mut c = mat;
                    for r in 0..3 {
                        c[r][col] = rhs[r];
                    }
                    det3(&c) / d
                };
                let (qa, qb, qc) = (solve(0), solve(1), solve(2));
                let ssr_quad: f64 = h
                    .iter()
                    .map(|(t, p)| {
                        let tau = t - t0;
                        (p[k] - qa - qb * tau - qc * tau * tau).powi(2)
                    })
                    .sum();
                let rms_lin = (ssr_lin / h.len as f64).sqrt();
                if rms_lin > cfg.quadratic_min_rms_m && ssr_lin > cfg.quadratic_ratio * ssr_quad {
                    best_a = qa;
                    best_b = qb;
                }
            }
        }
        pos[k] = best_a;
        vel[k] = best_b;
    }
    (pos, vel)
}

/// A small multiplicative hasher for cell keys (only lookups are made, never
/// iteration, so its order cannot reach any output).
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        crate::seeds::noise::splitmix64(self.0)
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
    /// Centroid of the points.
    z: [f64; 3],
    /// Horizontal unit vector along the line of sight (zero if the sensor is
    /// unknown), the nearest depth of the points along it, and their span across it.
    los: [f64; 2],
    depth_min: f64,
    across_min: f64,
    across_max: f64,
    sum: [f64; 3],
    min: [f64; 3],
    max: [f64; 3],
    is_static: bool,
}

impl Cluster {
    const EMPTY: Self = Self {
        count: 0,
        in_static: 0,
        z: [0.0; 3],
        los: [0.0; 2],
        depth_min: f64::INFINITY,
        across_min: f64::INFINITY,
        across_max: f64::NEG_INFINITY,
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
    /// Centroid history of each track, same order as `tracks`.
    histories: Vec<History>,
    statics: Vec<StaticObstacle>,
    next_id: u32,
    last_t_s: Option<f64>,
    /// Sensor position of the scan being processed, if known.
    sensor: Option<[f64; 3]>,
    static_cells: CellSet,
    // Scratch.
    cells: CellMap,
    /// Dense cell grid of the current scan (all `u32::MAX` between scans).
    grid: Vec<u32>,
    point_keys: Vec<(u32, CellKey)>,
    cell_static: Vec<bool>,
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

/// The base point of a cluster seen from `sensor`, and the horizontal line of sight:
/// across the line of sight, the middle of the silhouette (for a box, the projection
/// of its centre, whatever faces are in view); along it, the nearest return; in
/// height, the centroid. The track's position pushes the base point back along the
/// line of sight by its box's support depth `(|u_x| size_x + |u_y| size_y) / 2` (see
/// `History::iter`), which follows the box as the aspect changes.
fn los_base(cl: &Cluster, sensor: [f64; 3]) -> ([f64; 3], [f64; 2]) {
    let u = cl.los;
    let across = 0.5 * (cl.across_min + cl.across_max);
    (
        [
            sensor[0] + cl.depth_min * u[0] - across * u[1],
            sensor[1] + cl.depth_min * u[1] + across * u[0],
            cl.z[2],
        ],
        u,
    )
}

impl Tracker {
    /// A tracker with the given configuration.
    ///
    /// # Errors
    /// [`Error::Config`] if the configuration does not validate.
    pub fn new(cfg: TrackerConfig) -> Result<Self, Error> {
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
        self.histories.clear();
        self.statics.clear();
        self.static_cells.clear();
        self.last_t_s = None;
    }

    fn key(&self, p: [f64; 3]) -> CellKey {
        // floor(v / s) without a division or a libm call; clamped far inside i32.
        let q = |v: f64, inv: f64| {
            let f = (v * inv).clamp(-1e9, 1e9);
            let i = f as i32;
            i - i32::from(f64::from(i) > f)
        };
        let inv_xy = 1.0 / self.cfg.cell_xy_m;
        (
            q(p[0], inv_xy),
            q(p[1], inv_xy),
            q(p[2], 1.0 / self.cfg.cell_z_m),
        )
    }

    /// Processes one scan taken at `t_s` (world-frame points, m). Non-finite points
    /// are ignored, and at most [`MAX_POINTS_PER_UPDATE`] points are used.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `t_s` is not finite or earlier than the
    /// previous update.
    pub fn update(&mut self, t_s: f64, points_world: &[[f64; 3]]) -> Result<(), Error> {
        self.update_impl(t_s, None, points_world)
    }

    /// [`Tracker::update`] for a scan taken from `sensor_position` (world frame, m):
    /// the better measurement. Seen from the sensor, an object's near surface gives
    /// its depth well and its silhouette edges give its position across the line of
    /// sight, while the centroid of its returns drifts along the object as the faces
    /// in view change with the aspect. So each cluster is measured in height by its
    /// centroid, across the horizontal line of sight by the middle of its
    /// silhouette across the line of sight.
    ///
    /// # Errors
    /// As [`Tracker::update`]; also if `sensor_position` is not finite.
    pub fn update_seen_from(
        &mut self,
        t_s: f64,
        sensor_position: [f64; 3],
        points_world: &[[f64; 3]],
    ) -> Result<(), Error> {
        if !sensor_position.iter().all(|c| c.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "tracker sensor position must be finite, got {sensor_position:?}"
            )));
        }
        self.update_impl(t_s, Some(sensor_position), points_world)
    }

    fn update_impl(
        &mut self,
        t_s: f64,
        sensor: Option<[f64; 3]>,
        points_world: &[[f64; 3]],
    ) -> Result<(), Error> {
        if !t_s.is_finite() || self.last_t_s.is_some_and(|t0| t_s < t0) {
            return Err(Error::InvalidArgument(format!(
                "tracker update time must be finite and not decrease, got {t_s} after {:?}",
                self.last_t_s
            )));
        }
        let dt = self.last_t_s.map_or(0.0, |t0| t_s - t0);
        self.last_t_s = Some(t_s);
        self.cluster(points_world);
        self.classify(points_world);
        self.measure(points_world, sensor);
        self.associate(dt);
        Ok(())
    }

    /// Per cluster: the centroid and, with a known sensor position, the line-of-sight
    /// statistics that [`los_measurement`] turns into a position.
    fn measure(&mut self, points: &[[f64; 3]], sensor: Option<[f64; 3]>) {
        self.sensor = sensor;
        for cl in &mut self.clusters {
            let n = f64::from(cl.count.max(1));
            cl.z = [cl.sum[0] / n, cl.sum[1] / n, cl.sum[2] / n];
            cl.los = [0.0; 2];
            if let Some(s) = sensor {
                let (dx, dy) = (cl.z[0] - s[0], cl.z[1] - s[1]);
                let r = (dx * dx + dy * dy).sqrt();
                if r > 1e-6 {
                    cl.los = [dx / r, dy / r];
                }
            }
        }
        let Some(s) = sensor else {
            return;
        };
        for &(i, c) in &self.point_cell {
            let cl = &mut self.clusters[self.cell_cluster[c as usize] as usize];
            if cl.is_static {
                continue;
            }
            let (dx, dy) = (points[i as usize][0] - s[0], points[i as usize][1] - s[1]);
            let depth = dx * cl.los[0] + dy * cl.los[1];
            let across = dy * cl.los[0] - dx * cl.los[1];
            cl.depth_min = cl.depth_min.min(depth);
            cl.across_min = cl.across_min.min(across);
            cl.across_max = cl.across_max.max(across);
        }
    }

    fn cluster(&mut self, points: &[[f64; 3]]) {
        self.cells.clear();
        self.cell_keys.clear();
        self.point_cell.clear();
        self.point_keys.clear();
        let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
        for (i, p) in points.iter().take(MAX_POINTS_PER_UPDATE).enumerate() {
            if !p.iter().all(|c| c.is_finite()) || p[2] < self.cfg.ground_height_m {
                continue;
            }
            let k = self.key(*p);
            for (a, v) in [k.0, k.1, k.2].into_iter().enumerate() {
                lo[a] = lo[a].min(v);
                hi[a] = hi[a].max(v);
            }
            self.point_keys.push((i as u32, k));
        }
        // A dense grid over the scan's cells when it is small enough (the usual case:
        // one scan spans the lidar's range), else a hash map.
        let dims = [
            i64::from(hi[0]) - i64::from(lo[0]) + 3,
            i64::from(hi[1]) - i64::from(lo[1]) + 3,
            i64::from(hi[2]) - i64::from(lo[2]) + 3,
        ];
        let dense = !self.point_keys.is_empty()
            && dims.iter().all(|d| *d > 0)
            && dims[0] * dims[1] * dims[2] <= MAX_DENSE_CELLS as i64;
        // Grid index of a key, with a one-cell border so every neighbour is in range.
        let index = |k: CellKey| -> usize {
            let x = (i64::from(k.0) - i64::from(lo[0]) + 1) as usize;
            let y = (i64::from(k.1) - i64::from(lo[1]) + 1) as usize;
            let z = (i64::from(k.2) - i64::from(lo[2]) + 1) as usize;
            (x * dims[1] as usize + y) * dims[2] as usize + z
        };
        if dense {
            let n = (dims[0] * dims[1] * dims[2]) as usize;
            if self.grid.len() < n {
                self.grid.resize(n, u32::MAX);
            }
        }
        for &(i, k) in &self.point_keys {
            let next = self.cell_keys.len() as u32;
            let c = if dense {
                let g = &mut self.grid[index(k)];
                if *g == u32::MAX {
                    *g = next;
                }
                *g
            } else {
                *self.cells.entry(k).or_insert(next)
            };
            if c == next {
                self.cell_keys.push(k);
            }
            self.point_cell.push((i, c));
        }
        let n = self.cell_keys.len();
        self.parent.clear();
        self.parent.extend(0..n as u32);
        for c in 0..n {
            let (x, y, z) = self.cell_keys[c];
            for (dx, dy, dz) in FORWARD {
                // Keys are within +-1e9: no overflow.
                let nk = (x + dx, y + dy, z + dz);
                let other = if dense {
                    Some(self.grid[index(nk)]).filter(|o| *o != u32::MAX)
                } else {
                    self.cells.get(&nk).copied()
                };
                if let Some(o) = other {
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
        if dense {
            // Leave the grid empty for the next scan.
            for k in &self.cell_keys {
                self.grid[index(*k)] = u32::MAX;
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
        // Static memory, looked up once per cell.
        self.cell_static.clear();
        for k in &self.cell_keys {
            self.cell_static
                .push(self.cfg.static_memory && self.static_cells.contains(k));
        }
        for &(i, c) in &self.point_cell {
            let p = points[i as usize];
            let cl = &mut self.clusters[self.cell_cluster[c as usize] as usize];
            cl.count += 1;
            cl.in_static += u32::from(self.cell_static[c as usize]);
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
            let ext = [
                cl.max[0] - cl.min[0],
                cl.max[1] - cl.min[1],
                cl.max[2] - cl.min[2],
            ];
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
                if !self.cell_static[c] && self.clusters[self.cell_cluster[c] as usize].is_static {
                    self.static_cells.insert(*key);
                }
            }
        }
    }

    fn associate(&mut self, dt: f64) {
        let gate = self.cfg.gate_m;
        let extent = |cl: &Cluster| {
            [
                cl.max[0] - cl.min[0],
                cl.max[1] - cl.min[1],
                cl.max[2] - cl.min[2],
            ]
        };
        let measured = |cl: &Cluster| cl.z;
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
                let d = ((m[0] - pred[0]).powi(2)
                    + (m[1] - pred[1]).powi(2)
                    + (m[2] - pred[2]).powi(2))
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
        let window = self.cfg.velocity_window_scans as usize;
        for &(_, ti, ci) in &self.pairs {
            let (ti, ci) = (ti as usize, ci as usize);
            if self.track_taken[ti] || self.cluster_taken[ci] {
                continue;
            }
            self.track_taken[ti] = true;
            self.cluster_taken[ci] = true;
            let cl = self.clusters[ci];
            let h = &mut self.histories[ti];
            if dt <= 0.0 {
                // A second scan at the same time replaces the newest sample.
                h.pop();
            }
            let ext = extent(&cl);
            let (base, los) = match self.sensor {
                Some(sensor) if cl.los != [0.0; 2] => los_base(&cl, sensor),
                _ => (measured(&cl), [0.0; 2]),
            };
            h.push(self.last_t_s.unwrap_or(0.0), base, los, ext, window);
            let (p, v) = fit(h, &self.cfg);
            let size = h.size;
            let t = &mut self.tracks[ti];
            t.position = p;
            t.velocity = v;
            t.half_extents = [0.5 * size[0], 0.5 * size[1], 0.5 * size[2]];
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
        let mut k = 0;
        self.histories.retain(|_| {
            let keep = self.tracks[k].missed_scans <= max_missed;
            k += 1;
            keep
        });
        self.tracks.retain(|t| t.missed_scans <= max_missed);
        // Unmatched clusters start tracks.
        for (ci, cl) in self.clusters.iter().enumerate() {
            if cl.is_static || cl.count < self.cfg.min_points || self.cluster_taken[ci] {
                continue;
            }
            let z = measured(cl);
            let (base, los) = match self.sensor {
                Some(sensor) if cl.los != [0.0; 2] => los_base(cl, sensor),
                _ => (z, [0.0; 2]),
            };
            let h = History::new(self.last_t_s.unwrap_or(0.0), base, los, extent(cl));
            let z = h.iter().next().map_or(z, |s| s.1);
            self.histories.push(h);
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
                [
                    c[0] + 0.3 * a.cos(),
                    c[1] + 0.3 * a.sin(),
                    c[2] + 0.05 * i as f64 / n as f64,
                ]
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
        let moving = tr
            .tracks()
            .iter()
            .find(|t| t.position[0] > 5.0)
            .expect("moving track");
        assert!(
            (moving.velocity[0] - 2.0).abs() < 1e-6,
            "{:?}",
            moving.velocity
        );
        assert_eq!(moving.hits, 20);
        let still = tr
            .tracks()
            .iter()
            .find(|t| t.position[1] > 5.0)
            .expect("still track");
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
        assert!(
            tr.update(0.0, &[]).is_err(),
            "time going backwards is refused"
        );
    }
}
