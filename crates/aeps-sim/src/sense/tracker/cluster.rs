//! Clustering of one scan: points fall into cells, and cells that touch
//! (26-neighbourhood) form a cluster, numbered by its first cell in point order.

use super::{MAX_DENSE_CELLS, MAX_POINTS_PER_UPDATE, TrackerConfig};
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// A clustering cell: `floor` of the point's coordinates over the cell sides.
pub(super) type CellKey = (i32, i32, i32);

/// A small multiplicative hasher for cell keys (only lookups are made, never
/// iteration, so its order cannot reach any output).
#[derive(Default)]
pub(super) struct CellHasher(u64);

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
pub(super) type CellSet = HashSet<CellKey, BuildHasherDefault<CellHasher>>;

impl std::fmt::Debug for CellHasher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("CellHasher")
    }
}

/// A cluster of one scan: its points' count, sum and box, and the line-of-sight
/// statistics of its measurement.
#[derive(Clone, Copy, Debug)]
pub(super) struct Cluster {
    pub(super) count: u32,
    /// Points lying in cells of the static memory.
    pub(super) in_static: u32,
    /// Centroid of the points.
    pub(super) z: [f64; 3],
    /// Horizontal unit vector along the line of sight (zero if the sensor is
    /// unknown), the nearest depth of the points along it, and their span across it.
    pub(super) los: [f64; 2],
    pub(super) depth_min: f64,
    pub(super) across_min: f64,
    pub(super) across_max: f64,
    pub(super) sum: [f64; 3],
    pub(super) min: [f64; 3],
    pub(super) max: [f64; 3],
    pub(super) is_static: bool,
}

impl Cluster {
    pub(super) const EMPTY: Self = Self {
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

    /// Extent of the points' box per axis (m).
    pub(super) fn extent(&self) -> [f64; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }

    /// Whether the cluster can be (or start) a track: enough points, not static.
    pub(super) fn is_trackable(&self, min_points: u32) -> bool {
        !self.is_static && self.count >= min_points
    }
}

/// The cells and clusters of the scan being processed (scratch reused between scans:
/// after a few scans, building allocates only for a scan larger than any before).
#[derive(Debug, Default)]
pub(super) struct ScanClusters {
    cells: CellMap,
    /// Dense cell grid of the current scan (all `u32::MAX` between scans).
    grid: Vec<u32>,
    point_keys: Vec<(u32, CellKey)>,
    /// Per cell: whether the static memory holds it.
    pub(super) cell_static: Vec<bool>,
    /// Per cell: its key, in order of first point.
    pub(super) cell_keys: Vec<CellKey>,
    parent: Vec<u32>,
    /// Per used point: `(point index, cell)`.
    pub(super) point_cell: Vec<(u32, u32)>,
    /// Per cell: its cluster.
    pub(super) cell_cluster: Vec<u32>,
    /// The clusters, numbered by their first cell.
    pub(super) clusters: Vec<Cluster>,
}

/// The root of cell `i` in the union-find forest (halving the path on the way).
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

/// The cell of point `p`.
fn cell_key(cfg: &TrackerConfig, p: [f64; 3]) -> CellKey {
    // floor(v / s) without a division or a libm call; clamped far inside i32.
    let q = |v: f64, inv: f64| {
        let f = (v * inv).clamp(-1e9, 1e9);
        let i = f as i32;
        i - i32::from(f64::from(i) > f)
    };
    let inv_xy = 1.0 / cfg.cell_xy_m;
    (
        q(p[0], inv_xy),
        q(p[1], inv_xy),
        q(p[2], 1.0 / cfg.cell_z_m),
    )
}

impl ScanClusters {
    /// Clusters the points of one scan: drops non-finite points and ground returns,
    /// then sums each cluster's points and counts those in `static_cells`.
    pub(super) fn build(
        &mut self,
        cfg: &TrackerConfig,
        static_cells: &CellSet,
        points: &[[f64; 3]],
    ) {
        self.cells.clear();
        self.cell_keys.clear();
        self.point_cell.clear();
        self.point_keys.clear();
        let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
        for (i, p) in points.iter().take(MAX_POINTS_PER_UPDATE).enumerate() {
            if !p.iter().all(|c| c.is_finite()) || p[2] < cfg.ground_height_m {
                continue;
            }
            let k = cell_key(cfg, *p);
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
                .push(cfg.static_memory && static_cells.contains(k));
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clusters of `points` as `(count, count in static cells, sum)`, in order.
    fn clusters(points: &[[f64; 3]], static_cells: &CellSet) -> Vec<(u32, u32, [f64; 3])> {
        let mut scan = ScanClusters::default();
        scan.build(&TrackerConfig::default(), static_cells, points);
        scan.clusters
            .iter()
            .map(|c| (c.count, c.in_static, c.sum))
            .collect()
    }

    #[test]
    fn cells_that_touch_form_one_cluster() {
        // Cells of 2 x 2 x 2.5 m: (0,0,0) and (1,1,1) touch by a corner, (3,0,0) is
        // alone, and the ground return and the NaN are dropped.
        let points = [
            [7.5, 0.5, 1.0],
            [0.5, 0.5, 1.0],
            [2.5, 2.5, 3.0],
            [1.0, 0.1, 0.1],
            [f64::NAN, 0.0, 1.0],
            [0.7, 0.5, 1.2],
        ];
        let found = clusters(&points, &CellSet::default());
        // Numbered by their first cell in point order: the lone cell first.
        assert_eq!(
            found,
            [
                (1, 0, [7.5, 0.5, 1.0]),
                (3, 0, [0.5 + 2.5 + 0.7, 0.5 + 2.5 + 0.5, 1.0 + 3.0 + 1.2])
            ]
        );
    }

    #[test]
    fn a_sparse_scan_clusters_as_a_dense_one() {
        // The same two blobs, once close together (a dense grid) and once with a far
        // point that makes the grid too large (a hash map).
        let blobs = [
            [0.5, 0.5, 1.0],
            [2.5, 0.5, 1.0],
            [10.5, 0.5, 1.0],
            [10.5, 2.5, 3.5],
        ];
        let mut sparse = blobs.to_vec();
        sparse.push([9.0e5, 9.0e5, 1.0]);
        let dense = clusters(&blobs, &CellSet::default());
        let hashed = clusters(&sparse, &CellSet::default());
        assert_eq!(dense.len(), 2);
        assert_eq!(&hashed[..2], &dense[..]);
        assert_eq!(hashed[2].0, 1, "the far point is its own cluster");
    }

    #[test]
    fn points_in_remembered_cells_are_counted() {
        let mut remembered = CellSet::default();
        remembered.insert((0, 0, 0));
        let found = clusters(
            &[[0.5, 0.5, 1.0], [1.5, 0.5, 1.0], [2.5, 0.5, 1.0]],
            &remembered,
        );
        assert_eq!(found.len(), 1);
        assert_eq!((found[0].0, found[0].1), (3, 2));
    }

    #[test]
    fn cell_keys_floor_each_coordinate() {
        let cfg = TrackerConfig::default();
        assert_eq!(cell_key(&cfg, [0.0, 1.99, 2.49]), (0, 0, 0));
        assert_eq!(cell_key(&cfg, [-0.01, 2.0, 2.5]), (-1, 1, 1));
        assert_eq!(cell_key(&cfg, [-4.0, -4.01, -2.5]), (-2, -3, -1));
        assert_eq!(
            cell_key(&cfg, [1e30, -1e30, 0.0]),
            (1_000_000_000, -1_000_000_000, 0)
        );
    }
}
