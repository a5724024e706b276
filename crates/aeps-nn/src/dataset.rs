//! Labelled knots of planned trajectories, their on-disk CSV format, grouping by
//! trajectory and a seeded split into train / validation / test sets.
//!
//! # CSV format (stable)
//!
//! UTF-8 text, `,`-separated, `\n` line ends (`\r\n` is accepted on reading), no
//! quoting, no comments. The first line is the header and must be exactly
//!
//! ```text
//! trajectory_id,knot_index,t_s,x_m,y_m,z_m,speed_mps,acceleration_mps2,climb_rate_mps,curvature_per_m,trajectory_length_m,mean_curvature_per_m,physics_w,paper_label_w,simulated_w
//! ```
//!
//! (the six feature columns are [`FEATURE_NAMES`], in the order of
//! [`KnotFeatures::to_array`]; a change of the feature schema changes the header).
//! Then one row per knot of a planned trajectory, i.e. one [`PowerSample`]:
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `trajectory_id` | u64 | trajectory the knot belongs to |
//! | `knot_index` | u32 | index of the knot in its trajectory |
//! | `t_s` | f64 | knot time from the trajectory's start (s) |
//! | `x_m`, `y_m`, `z_m` | f64 | knot position (m, ENU) |
//! | feature columns | f64 | [`KnotFeatures`] of the knot |
//! | `physics_w` | f64 | physics power of the plan in still air P~ (W) |
//! | `paper_label_w` | f64 | the paper's label (W) |
//! | `simulated_w` | f64 | power measured when the plan was flown (W) |
//!
//! Numbers are written with Rust's shortest round-trip formatting, so reading a file
//! back gives bit-identical samples. Rows are written sorted by
//! (`trajectory_id`, `knot_index`); the **canonical CSV** of a dataset is exactly what
//! [`Dataset::to_csv_string`] writes, and [`Dataset::hash`] is the SHA-256 of it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use aeps_core::Vec3;
use aeps_core::predictor::{
    FEATURE_NAMES, Knot, KnotFeatures, MIN_CURVATURE_SPEED_MPS, NUM_FEATURES, PowerEstimate,
    PowerPredictor,
};
use aeps_core::sample::PowerSample;
use rand::seq::SliceRandom;
use sha2::{Digest, Sha256};

use crate::NnError;
use crate::rng::{Stream, rng_for};

/// Number of CSV columns.
pub const NUM_COLUMNS: usize = 9 + NUM_FEATURES;

/// The CSV column names, in file order.
#[must_use]
pub fn csv_columns() -> [&'static str; NUM_COLUMNS] {
    let mut c = [""; NUM_COLUMNS];
    c[..6].copy_from_slice(&["trajectory_id", "knot_index", "t_s", "x_m", "y_m", "z_m"]);
    c[6..6 + NUM_FEATURES].copy_from_slice(&FEATURE_NAMES);
    c[6 + NUM_FEATURES..].copy_from_slice(&["physics_w", "paper_label_w", "simulated_w"]);
    c
}

/// The training target of a learned predictor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// The paper's label `P~ + 1e-4 |C| + 2e-5 D mean|C|` (nearly the physics power).
    Paper,
    /// The power measured when the plan was flown in the simulator (default).
    #[default]
    Simulated,
}

impl Label {
    /// The label of a sample (W).
    #[must_use]
    pub fn value(self, s: &PowerSample) -> f64 {
        match self {
            Label::Paper => s.paper_label_w,
            Label::Simulated => s.simulated_w,
        }
    }
    /// `paper` or `simulated`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Label::Paper => "paper",
            Label::Simulated => "simulated",
        }
    }
}

/// Labelled knots of planned trajectories, sorted by (trajectory, knot index).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    samples: Vec<PowerSample>,
}

/// Fractions and seed of [`Dataset::split`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SplitConfig {
    /// Seed of the shuffle of missions (or trajectories). Default 0.
    pub seed: u64,
    /// What is kept whole on one side of the split. Default `mission`: the plans of
    /// one mission, replanned every 0.5 s over a 10 s horizon, overlap in time, so a
    /// split by trajectory would test on near-copies of training plans.
    pub unit: SplitUnit,
    /// Share of trajectories in the validation set. Default 0.15.
    pub validation_fraction: f64,
    /// Share of trajectories in the test set. Default 0.15.
    pub test_fraction: f64,
}

/// The unit a [`Dataset::split`] keeps whole.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplitUnit {
    /// Every plan of a mission on one side ([`PowerSample::mission_id`]).
    #[default]
    Mission,
    /// Every knot of a trajectory on one side (plans of one mission may be on both).
    Trajectory,
}

impl SplitUnit {
    fn key(self, s: &PowerSample) -> u64 {
        match self {
            SplitUnit::Mission => s.mission_id(),
            SplitUnit::Trajectory => s.trajectory_id,
        }
    }
    fn name(self) -> &'static str {
        match self {
            SplitUnit::Mission => "missions",
            SplitUnit::Trajectory => "trajectories",
        }
    }
}

impl Default for SplitConfig {
    fn default() -> Self {
        SplitConfig {
            seed: 0,
            unit: SplitUnit::Mission,
            validation_fraction: 0.15,
            test_fraction: 0.15,
        }
    }
}

/// A dataset split by trajectory: no trajectory is in two parts.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetSplit {
    /// Training set.
    pub train: Dataset,
    /// Validation set (early stopping).
    pub validation: Dataset,
    /// Held-out test set.
    pub test: Dataset,
}

fn check_sample(s: &PowerSample) -> Result<(), String> {
    let vals = sample_floats(s);
    for (name, v) in csv_columns()[2..].iter().zip(vals.iter()) {
        if !v.is_finite() {
            return Err(format!(
                "trajectory {} knot {}: `{name}` is {v}, must be finite",
                s.trajectory_id, s.knot_index
            ));
        }
    }
    Ok(())
}

/// The float columns of a sample, in CSV order (from `t_s`).
fn sample_floats(s: &PowerSample) -> [f64; NUM_COLUMNS - 2] {
    let mut v = [0.0; NUM_COLUMNS - 2];
    v[0] = s.t_s;
    v[1..4].copy_from_slice(&s.position);
    v[4..4 + NUM_FEATURES].copy_from_slice(&s.features.to_array());
    v[4 + NUM_FEATURES] = s.physics_w;
    v[5 + NUM_FEATURES] = s.paper_label_w;
    v[6 + NUM_FEATURES] = s.simulated_w;
    v
}

/// Features from an array in [`FEATURE_NAMES`] order.
#[must_use]
pub fn features_from_array(a: [f64; NUM_FEATURES]) -> KnotFeatures {
    KnotFeatures {
        speed_mps: a[0],
        acceleration_mps2: a[1],
        climb_rate_mps: a[2],
        curvature_per_m: a[3],
        trajectory_length_m: a[4],
        mean_curvature_per_m: a[5],
    }
}

impl Dataset {
    /// A dataset from samples: checks that every value is finite and that no
    /// (trajectory, knot index) appears twice, then sorts by (trajectory, knot index).
    pub fn new(mut samples: Vec<PowerSample>) -> Result<Self, NnError> {
        for s in &samples {
            check_sample(s).map_err(NnError::Dataset)?;
        }
        samples.sort_by_key(|s| (s.trajectory_id, s.knot_index));
        if let Some(w) = samples.windows(2).find(|w| {
            (w[0].trajectory_id, w[0].knot_index) == (w[1].trajectory_id, w[1].knot_index)
        }) {
            return Err(NnError::Dataset(format!(
                "trajectory {} has knot index {} twice",
                w[0].trajectory_id, w[0].knot_index
            )));
        }
        Ok(Dataset { samples })
    }

    /// The samples, sorted by (trajectory, knot index).
    #[must_use]
    pub fn samples(&self) -> &[PowerSample] {
        &self.samples
    }

    /// The samples, sorted by (trajectory, knot index).
    #[must_use]
    pub fn into_samples(self) -> Vec<PowerSample> {
        self.samples
    }

    /// Number of samples (knots).
    #[must_use]
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// No samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The trajectories, each a slice of its samples in knot order, by increasing id.
    pub fn trajectories(&self) -> impl Iterator<Item = &[PowerSample]> + '_ {
        self.samples
            .chunk_by(|a, b| a.trajectory_id == b.trajectory_id)
    }

    /// Number of trajectories.
    #[must_use]
    pub fn num_trajectories(&self) -> usize {
        self.trajectories().count()
    }

    /// Split by mission (or by trajectory, `cfg.unit`): the missions' (trajectories')
    /// ids are shuffled with a ChaCha RNG seeded from `cfg.seed`, then the first
    /// `round(n * validation_fraction)` go to validation, the next
    /// `round(n * test_fraction)` to test, the rest to training. Each non-zero
    /// fraction gets at least one and training keeps at least one.
    pub fn split(&self, cfg: &SplitConfig) -> Result<DatasetSplit, NnError> {
        for (field, v) in [
            ("validation_fraction", cfg.validation_fraction),
            ("test_fraction", cfg.test_fraction),
        ] {
            if !(0.0..1.0).contains(&v) {
                return Err(NnError::config(field, "in [0, 1)", v));
            }
        }
        let unit = cfg.unit;
        let mut ids: Vec<u64> = self.trajectories().map(|t| unit.key(&t[0])).collect();
        ids.dedup();
        let n = ids.len();
        let count = |f: f64| {
            if f > 0.0 {
                ((n as f64 * f).round() as usize).max(1)
            } else {
                0
            }
        };
        let (n_val, n_test) = (count(cfg.validation_fraction), count(cfg.test_fraction));
        if n_val + n_test >= n {
            return Err(NnError::Dataset(format!(
                "cannot split {n} {} into {n_val} for validation, {n_test} for test and at least 1 for training",
                unit.name()
            )));
        }
        ids.shuffle(&mut rng_for(cfg.seed, Stream::Split));
        let mut part = std::collections::BTreeMap::new();
        for (i, id) in ids.iter().enumerate() {
            let p = if i < n_val {
                1u8
            } else if i < n_val + n_test {
                2
            } else {
                0
            };
            part.insert(*id, p);
        }
        let (mut tr, mut va, mut te) = (Vec::new(), Vec::new(), Vec::new());
        for s in &self.samples {
            match part[&unit.key(s)] {
                0 => tr.push(*s),
                1 => va.push(*s),
                _ => te.push(*s),
            }
        }
        Ok(DatasetSplit {
            train: Dataset { samples: tr },
            validation: Dataset { samples: va },
            test: Dataset { samples: te },
        })
    }

    /// The dataset restricted to the given trajectory ids.
    #[must_use]
    pub fn filter_trajectories(&self, keep: impl Fn(u64) -> bool) -> Dataset {
        Dataset {
            samples: self
                .samples
                .iter()
                .filter(|s| keep(s.trajectory_id))
                .copied()
                .collect(),
        }
    }

    /// The canonical CSV text (see the module documentation).
    #[must_use]
    pub fn to_csv_string(&self) -> String {
        let mut out = String::with_capacity(64 + self.samples.len() * 200);
        out.push_str(&csv_columns().join(","));
        out.push('\n');
        for s in &self.samples {
            let _ = write!(out, "{},{}", s.trajectory_id, s.knot_index);
            for v in sample_floats(s) {
                let _ = write!(out, ",{v}");
            }
            out.push('\n');
        }
        out
    }

    /// SHA-256 (lower-case hex) of the canonical CSV bytes.
    #[must_use]
    pub fn hash(&self) -> String {
        hex(&Sha256::digest(self.to_csv_string().as_bytes()))
    }

    /// Write the canonical CSV to `path`.
    pub fn write_csv(&self, path: impl AsRef<Path>) -> Result<(), NnError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_csv_string()).map_err(|source| NnError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Read a CSV file (see the module documentation for the format).
    pub fn read_csv(path: impl AsRef<Path>) -> Result<Self, NnError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| NnError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_csv_str(&text, path)
    }

    /// Parse CSV text; `path` names the source in errors.
    pub fn from_csv_str(text: &str, path: impl AsRef<Path>) -> Result<Self, NnError> {
        let path = path.as_ref();
        let err = |line: usize, column: &str, message: String| NnError::Csv {
            path: PathBuf::from(path),
            line,
            column: column.to_string(),
            message,
        };
        let cols = csv_columns();
        let mut lines = text.lines().enumerate();
        let header = lines
            .next()
            .map(|(_, l)| l.trim_end_matches('\r'))
            .ok_or_else(|| err(1, "header", "empty file, expected a header line".into()))?;
        let expected_header = cols.join(",");
        if header != expected_header {
            let found: Vec<&str> = header.split(',').collect();
            let detail = match cols.iter().zip(found.iter()).position(|(a, b)| a != b) {
                Some(i) => format!("column {} is `{}`, expected `{}`", i + 1, found[i], cols[i]),
                None => format!("{} columns, expected {}", found.len(), cols.len()),
            };
            return Err(err(
                1,
                "header",
                format!("{detail}; the header must be `{expected_header}`"),
            ));
        }
        let mut samples = Vec::new();
        let mut seen = std::collections::BTreeMap::new();
        for (i, raw) in lines {
            let line_no = i + 1;
            let line = raw.trim_end_matches('\r');
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != NUM_COLUMNS {
                return Err(err(
                    line_no,
                    "row",
                    format!("{} fields, expected {NUM_COLUMNS}", fields.len()),
                ));
            }
            let trajectory_id: u64 = fields[0].trim().parse().map_err(|e| {
                err(
                    line_no,
                    cols[0],
                    format!("`{}` is not a u64 ({e})", fields[0]),
                )
            })?;
            let knot_index: u32 = fields[1].trim().parse().map_err(|e| {
                err(
                    line_no,
                    cols[1],
                    format!("`{}` is not a u32 ({e})", fields[1]),
                )
            })?;
            let mut v = [0.0f64; NUM_COLUMNS - 2];
            for (j, x) in v.iter_mut().enumerate() {
                let f = fields[j + 2].trim();
                *x = f.parse().map_err(|e| {
                    err(line_no, cols[j + 2], format!("`{f}` is not a number ({e})"))
                })?;
                if !x.is_finite() {
                    return Err(err(line_no, cols[j + 2], format!("`{f}` is not finite")));
                }
            }
            if let Some(prev) = seen.insert((trajectory_id, knot_index), line_no) {
                return Err(err(
                    line_no,
                    "knot_index",
                    format!(
                        "trajectory {trajectory_id} knot {knot_index} already appears on line {prev}"
                    ),
                ));
            }
            let mut fa = [0.0; NUM_FEATURES];
            fa.copy_from_slice(&v[4..4 + NUM_FEATURES]);
            samples.push(PowerSample {
                trajectory_id,
                knot_index,
                t_s: v[0],
                position: [v[1], v[2], v[3]],
                features: features_from_array(fa),
                physics_w: v[4 + NUM_FEATURES],
                paper_label_w: v[5 + NUM_FEATURES],
                simulated_w: v[6 + NUM_FEATURES],
            });
        }
        Dataset::new(samples)
    }
}

/// Hash of the union of two datasets (as one [`Dataset`]).
pub(crate) fn union_hash(a: &Dataset, b: &Dataset) -> Result<String, NnError> {
    let mut all = a.samples.clone();
    all.extend_from_slice(&b.samples);
    Ok(Dataset::new(all)?.hash())
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// Call `f` with each trajectory of `data` (samples in knot order) and `predictor`'s
/// estimates for it, one per knot, predicted on the knots [`reconstruct_knots`]
/// rebuilds from the samples.
pub(crate) fn for_each_prediction(
    predictor: &dyn PowerPredictor,
    data: &Dataset,
    mut f: impl FnMut(&[PowerSample], &[PowerEstimate]),
) -> Result<(), NnError> {
    let mut out = Vec::new();
    for traj in data.trajectories() {
        let knots = reconstruct_knots(traj);
        out.clear();
        out.resize(knots.len(), PowerEstimate::default());
        predictor.predict(&knots, &mut out)?;
        f(traj, &out);
    }
    Ok(())
}

/// Rebuild the knots of one trajectory (samples in knot order) so that
/// [`aeps_core::predictor::knot_features`] of the result gives the stored features
/// (up to rounding): speed, climb rate, |acceleration| and curvature are exact, the
/// positions and times are the stored ones (hence the length). A [`PowerSample`] does
/// not store the velocity and acceleration vectors, so their directions are estimated
/// from the positions (heading from central differences, the turn's normal from second
/// differences, the sign of the along-track acceleration from the speed change): a
/// physics model evaluated on these knots is close to, not equal to, `physics_w`.
#[must_use]
pub fn reconstruct_knots(traj: &[PowerSample]) -> Vec<Knot> {
    let n = traj.len();
    let pos: Vec<Vec3> = traj.iter().map(|s| Vec3::from_array(s.position)).collect();
    let mut knots = Vec::with_capacity(n);
    let mut last_heading = Vec3::X;
    for i in 0..n {
        let f = &traj[i].features;
        let (lo, hi) = (i.saturating_sub(1), (i + 1).min(n - 1));
        // Horizontal heading from the displacement around the knot.
        let d = pos[hi] - pos[lo];
        let dh = Vec3::new(d.x, d.y, 0.0);
        let heading = dh.normalized().unwrap_or(last_heading);
        last_heading = heading;
        let v = f.speed_mps;
        let vz = f.climb_rate_mps.clamp(-v, v);
        let vh = (v * v - vz * vz).max(0.0).sqrt();
        let vel = heading * vh + Vec3::Z * vz;
        // Finite-difference acceleration, for directions only.
        let a_fd = if n >= 3 {
            let c = i.clamp(1, n - 2);
            let (t0, t1, t2) = (traj[c - 1].t_s, traj[c].t_s, traj[c + 1].t_s);
            let v01 = (pos[c] - pos[c - 1]) * (1.0 / (t1 - t0).max(1e-9));
            let v12 = (pos[c + 1] - pos[c]) * (1.0 / (t2 - t1).max(1e-9));
            (v12 - v01) * (2.0 / (t2 - t0).max(1e-9))
        } else {
            Vec3::ZERO
        };
        let a_mag = f.acceleration_mps2;
        let acc = match vel.normalized() {
            Some(u) if v >= MIN_CURVATURE_SPEED_MPS => {
                let a_perp = (f.curvature_per_m * v * v).min(a_mag);
                let a_par = (a_mag * a_mag - a_perp * a_perp).max(0.0).sqrt();
                let dv = traj[hi].features.speed_mps - traj[lo].features.speed_mps;
                let sign = if dv < 0.0 { -1.0 } else { 1.0 };
                let perp_fd = a_fd - u * a_fd.dot(u);
                let normal = perp_fd
                    .normalized()
                    .or_else(|| Vec3::Z.cross(u).normalized())
                    .unwrap_or(Vec3::Y);
                u * (sign * a_par) + normal * a_perp
            }
            _ => a_fd.normalized().unwrap_or(Vec3::X) * a_mag,
        };
        knots.push(Knot {
            t_s: traj[i].t_s,
            position: pos[i],
            velocity: vel,
            acceleration: acc,
        });
    }
    knots
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(id: u64, k: u32, x: f64) -> PowerSample {
        PowerSample {
            trajectory_id: id,
            knot_index: k,
            t_s: 0.1 * f64::from(k),
            position: [x, 1.0 / 3.0, 10.0],
            features: features_from_array([5.0, 1e-7, 0.1, 0.2, 100.0, 0.05]),
            physics_w: 90.0 + x,
            paper_label_w: 90.001 + x,
            simulated_w: 93.0 + x,
        }
    }

    #[test]
    fn csv_round_trip_is_bit_exact_and_sorted() {
        let d = Dataset::new(vec![
            sample(2, 1, 0.7),
            sample(1, 0, 0.1),
            sample(2, 0, 1e-300),
        ])
        .unwrap();
        assert_eq!(d.samples()[0].trajectory_id, 1);
        let text = d.to_csv_string();
        let back = Dataset::from_csv_str(&text, "mem.csv").unwrap();
        assert_eq!(back, d);
        assert_eq!(back.hash(), d.hash());
        assert_eq!(d.hash().len(), 64);
        assert_eq!(d.num_trajectories(), 2);
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let d = Dataset::new(vec![sample(1, 0, 0.1), sample(1, 1, 0.2)]).unwrap();
        let text = d.to_csv_string().replace("93.2", "9x3.2");
        let e = Dataset::from_csv_str(&text, "d.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.csv:3") && e.contains("simulated_w"), "{e}");
        let text = d.to_csv_string().replacen("speed_mps", "speed", 1);
        let e = Dataset::from_csv_str(&text, "d.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.csv:1") && e.contains("`speed`"), "{e}");
        let mut text = d.to_csv_string();
        text.push_str("1,1,0,0,0,0,0,0,0,0,0,0,0,0,0\n");
        let e = Dataset::from_csv_str(&text, "d.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("d.csv:4") && e.contains("already appears on line 3"),
            "{e}"
        );
        let e = Dataset::from_csv_str("", "d.csv").unwrap_err().to_string();
        assert!(e.contains("header"), "{e}");
        let text = d.to_csv_string() + "1,2,3\n";
        let e = Dataset::from_csv_str(&text, "d.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 fields"), "{e}");
    }

    #[test]
    fn split_by_mission_keeps_a_missions_plans_together() {
        // 10 missions of 4 plans each.
        let per = aeps_core::sample::TRAJECTORIES_PER_MISSION;
        let samples = (0..10u64)
            .flat_map(|m| (0..4u64).map(move |p| m * per + p))
            .flat_map(|t| (0..3u32).map(move |k| sample(t, k, t as f64)))
            .collect();
        let d = Dataset::new(samples).unwrap();
        let a = d.split(&SplitConfig::default()).unwrap();
        let missions = |x: &Dataset| {
            x.samples()
                .iter()
                .map(PowerSample::mission_id)
                .collect::<std::collections::BTreeSet<_>>()
        };
        let (tr, va, te) = (
            missions(&a.train),
            missions(&a.validation),
            missions(&a.test),
        );
        assert_eq!((tr.len(), va.len(), te.len()), (6, 2, 2));
        assert!(tr.is_disjoint(&va) && tr.is_disjoint(&te) && va.is_disjoint(&te));
        assert_eq!(a.validation.num_trajectories(), 8, "whole missions");
        // By trajectory, plans of one mission land on both sides.
        let b = d
            .split(&SplitConfig {
                unit: SplitUnit::Trajectory,
                ..SplitConfig::default()
            })
            .unwrap();
        assert!(!missions(&b.train).is_disjoint(&missions(&b.test)));
        // A seed moves the split; one mission cannot be split three ways.
        let c = d
            .split(&SplitConfig {
                seed: 1,
                ..SplitConfig::default()
            })
            .unwrap();
        assert_ne!(a.test, c.test);
        let one = d.filter_trajectories(|t| t / per == 0);
        let e = one.split(&SplitConfig::default()).unwrap_err().to_string();
        assert!(e.contains("1 missions"), "{e}");
    }

    #[test]
    fn split_is_by_trajectory_and_seeded() {
        let samples = (0..20u64)
            .flat_map(|t| (0..5u32).map(move |k| sample(t, k, t as f64)))
            .collect();
        let d = Dataset::new(samples).unwrap();
        let cfg = SplitConfig {
            unit: SplitUnit::Trajectory,
            ..SplitConfig::default()
        };
        let a = d.split(&cfg).unwrap();
        let b = d.split(&cfg).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.validation.num_trajectories(), 3);
        assert_eq!(a.test.num_trajectories(), 3);
        assert_eq!(a.train.num_trajectories(), 14);
        assert_eq!(a.train.len() + a.validation.len() + a.test.len(), d.len());
        for s in a.test.samples() {
            assert!(
                a.train
                    .samples()
                    .iter()
                    .all(|t| t.trajectory_id != s.trajectory_id)
            );
        }
        let c = d.split(&SplitConfig { seed: 1, ..cfg }).unwrap();
        assert_ne!(a.test, c.test);
    }

    #[test]
    fn label_selects_the_target() {
        let s = sample(0, 0, 1.0);
        assert_eq!(Label::Paper.value(&s), 91.001);
        assert_eq!(Label::Simulated.value(&s), 94.0);
    }
}
