//! A rotating multi-channel lidar and the fast ray caster behind it.
//!
//! The world holds only boxes and a ground plane, so rays are cast by a caster
//! specialised to that instead of rapier's query pipeline: the plane `z = 0`, the
//! static buildings as axis-aligned boxes, and the moving obstacles as oriented boxes.
//! [`World::cast_ray`] walks a coarse uniform 2D grid over the buildings
//! (Amanatides-Woo); a [`Lidar::scan`], whose rays all start at the sensor, instead
//! culls once per scan: the boxes in range are listed, nearest first, in the azimuth
//! bins they span seen from the sensor, and each ray tests only its bin's boxes until
//! one is nearer than the next box's distance. `tests/lidar_fast_caster.rs` checks
//! both against rapier's query pipeline. Range noise is a pure function of
//! `(seed, scan index, ray index)` ([`crate::seeds::noise::gaussian`]), and so is each
//! revolution's start azimuth, so both cases of a paired trial see the same noise.

use crate::Error;
use crate::seeds::Stream;
use crate::seeds::noise::{gaussian_from_hash, hash_prefix, hash_suffix, uniform};
use crate::world::World;
use crate::world::geometry::slab_inv;
use serde::{Deserialize, Serialize};

/// A lidar that UAVs fly, by name: its field of view, range, scan rate and range noise
/// are the device's datasheet values ([`LidarPreset::spec`]). The angular grid
/// (`channels` x `azimuth_steps`) stays the scenario's: the simulated lidar casts that
/// many rays per scan, fewer than the device's point rate (stated beside each preset).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LidarPreset {
    /// No device: every field as the scenario gives it (or its default).
    Custom,
    /// Velodyne VLP-16 "Puck", a spinning 16-channel lidar: vertical field of view
    /// -15..+15 deg (2 deg between channels), range 100 m, 5-20 Hz rotation (10 Hz
    /// taken), range accuracy +-3 cm typical (taken as the 1-sigma noise), about
    /// 300 000 points/s in single-return mode. Source: Velodyne LiDAR, "VLP-16 User
    /// Manual" (63-9243 Rev. D), and the VLP-16 datasheet (63-9229 Rev-C).
    VelodyneVlp16,
    /// Livox Mid-360, a dome lidar made for robots and drones: vertical field of view
    /// -7..+52 deg over 360 deg of azimuth, range 40 m at 10 % reflectivity (70 m at
    /// 80 %; 40 m taken), 10 Hz frame rate, range precision (1 sigma) 2 cm at 10 m,
    /// 200 000 points/s. Source: Livox, "Mid-360 User Manual" v1.2 (2023), and the
    /// product specifications at livoxtech.com/mid-360/specs.
    LivoxMid360,
    /// Livox Mid-70 mounted looking straight up, the upward-looking detector of
    /// `[upward_lidar]`: a circular field of view of 70.4 deg around the zenith, so
    /// elevations 54.8..90 deg over 360 deg of azimuth, range 90 m at 10 %
    /// reflectivity (260 m at 80 %; 90 m taken), 10 Hz frame rate, range precision
    /// (1 sigma) 2 cm at 20 m, 100 000 points/s. With the Mid-360 below it, elevations
    /// 52..54.8 deg stay unseen. Source: Livox, "Mid-70 User Manual" v1.2 (2020), and
    /// the product specifications at livoxtech.com/mid-70/specs.
    LivoxMid70Up,
}

/// The datasheet values a [`LidarPreset`] sets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarSpec {
    /// Lowest elevation (deg).
    pub vertical_fov_min_deg: f64,
    /// Highest elevation (deg).
    pub vertical_fov_max_deg: f64,
    /// Range (m).
    pub range_m: f64,
    /// Scan (frame) rate (Hz).
    pub rate_hz: f64,
    /// 1-sigma range noise (m).
    pub range_noise_std_m: f64,
    /// The device's point rate (points/s), for comparison with the simulated grid.
    pub points_per_s: f64,
}

impl LidarPreset {
    /// Every preset, for documentation and tests.
    pub const ALL: [LidarPreset; 4] = [
        LidarPreset::Custom,
        LidarPreset::VelodyneVlp16,
        LidarPreset::LivoxMid360,
        LidarPreset::LivoxMid70Up,
    ];

    /// The name in scenario files (`lidar.preset`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            LidarPreset::Custom => "custom",
            LidarPreset::VelodyneVlp16 => "velodyne-vlp16",
            LidarPreset::LivoxMid360 => "livox-mid360",
            LidarPreset::LivoxMid70Up => "livox-mid70-up",
        }
    }

    /// The datasheet values, or `None` for [`LidarPreset::Custom`].
    #[must_use]
    pub fn spec(self) -> Option<LidarSpec> {
        match self {
            LidarPreset::Custom => None,
            LidarPreset::VelodyneVlp16 => Some(LidarSpec {
                vertical_fov_min_deg: -15.0,
                vertical_fov_max_deg: 15.0,
                range_m: 100.0,
                rate_hz: 10.0,
                range_noise_std_m: 0.03,
                points_per_s: 300_000.0,
            }),
            LidarPreset::LivoxMid360 => Some(LidarSpec {
                vertical_fov_min_deg: -7.0,
                vertical_fov_max_deg: 52.0,
                range_m: 40.0,
                rate_hz: 10.0,
                range_noise_std_m: 0.02,
                points_per_s: 200_000.0,
            }),
            LidarPreset::LivoxMid70Up => Some(LidarSpec {
                vertical_fov_min_deg: 54.8,
                vertical_fov_max_deg: 90.0,
                range_m: 90.0,
                rate_hz: 10.0,
                range_noise_std_m: 0.02,
                points_per_s: 100_000.0,
            }),
        }
    }
}

impl LidarSpec {
    /// The scenario fields a preset sets, with its values, in one order.
    fn owned(&self) -> [(&'static str, f64); 5] {
        [
            ("vertical_fov_min_deg", self.vertical_fov_min_deg),
            ("vertical_fov_max_deg", self.vertical_fov_max_deg),
            ("range_m", self.range_m),
            ("rate_hz", self.rate_hz),
            ("range_noise_std_m", self.range_noise_std_m),
        ]
    }

    /// Set the fields this spec owns in `c` to its values.
    fn apply(&self, c: &mut LidarConfig) {
        c.vertical_fov_min_deg = self.vertical_fov_min_deg;
        c.vertical_fov_max_deg = self.vertical_fov_max_deg;
        c.range_m = self.range_m;
        c.rate_hz = self.rate_hz;
        c.range_noise_std_m = self.range_noise_std_m;
    }
}

/// Lidar parameters.
///
/// With `preset` set to a device, the fields its datasheet gives
/// (`vertical_fov_min_deg`, `vertical_fov_max_deg`, `range_m`, `rate_hz`,
/// `range_noise_std_m`) take the device's values; a scenario may repeat one only with
/// that value (so a written-out scenario reads back), and any other value is an error
/// that names the field and the preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "LidarFile")]
pub struct LidarConfig {
    /// A device whose datasheet sets the field of view, range, rate and noise:
    /// `"custom"` (none: every field as given), `"velodyne-vlp16"` (spinning,
    /// 16 channels, -15..15 deg, 100 m, 10 Hz, 3 cm), `"livox-mid360"` (dome, made
    /// for drones, -7..52 deg, 40 m, 10 Hz, 2 cm) or `"livox-mid70-up"` (looking up,
    /// 54.8..90 deg, 90 m, 10 Hz, 2 cm: for `[upward_lidar]`). Default "custom".
    pub preset: LidarPreset,
    /// Number of channels (rows of rays), spread evenly over the vertical field of view.
    /// Default 16.
    pub channels: u32,
    /// Elevation of the lowest channel (deg, negative is down). Default -15.
    pub vertical_fov_min_deg: f64,
    /// Elevation of the highest channel (deg). Default 15.
    pub vertical_fov_max_deg: f64,
    /// Rays per channel per revolution, evenly spaced over 360 deg starting straight
    /// ahead. Default 180 (2 deg).
    pub azimuth_steps: u32,
    /// Maximum range (m); rays that hit nothing closer return no point. Default 60.
    pub range_m: f64,
    /// Scan rate (Hz): the mission scans every `1 / rate_hz` s. Default 10.
    pub rate_hz: f64,
    /// Standard deviation of the Gaussian range noise (m). Default 0.02.
    pub range_noise_std_m: f64,
    /// Each revolution starts at a random azimuth within the first azimuth step, keyed
    /// by `(seed, scan index)`, as a free-running spinning lidar does; so successive
    /// scans sample an object at different places and its outline does not alias
    /// with its motion. `false` fires every revolution at the same azimuths.
    /// Default true.
    pub random_start_azimuth: bool,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            preset: LidarPreset::Custom,
            channels: 16,
            vertical_fov_min_deg: -15.0,
            vertical_fov_max_deg: 15.0,
            azimuth_steps: 180,
            range_m: 60.0,
            rate_hz: 10.0,
            range_noise_std_m: 0.02,
            random_start_azimuth: true,
        }
    }
}

/// `[lidar]` as written in a scenario: every field optional, so a preset can tell the
/// fields it sets from the ones the scenario gives.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LidarFile {
    preset: Option<LidarPreset>,
    channels: Option<u32>,
    vertical_fov_min_deg: Option<f64>,
    vertical_fov_max_deg: Option<f64>,
    azimuth_steps: Option<u32>,
    range_m: Option<f64>,
    rate_hz: Option<f64>,
    range_noise_std_m: Option<f64>,
    random_start_azimuth: Option<bool>,
}

impl TryFrom<LidarFile> for LidarConfig {
    type Error = String;

    fn try_from(f: LidarFile) -> Result<Self, String> {
        let d = LidarConfig::default();
        let preset = f.preset.unwrap_or(LidarPreset::Custom);
        let mut c = LidarConfig {
            preset,
            channels: f.channels.unwrap_or(d.channels),
            vertical_fov_min_deg: f.vertical_fov_min_deg.unwrap_or(d.vertical_fov_min_deg),
            vertical_fov_max_deg: f.vertical_fov_max_deg.unwrap_or(d.vertical_fov_max_deg),
            azimuth_steps: f.azimuth_steps.unwrap_or(d.azimuth_steps),
            range_m: f.range_m.unwrap_or(d.range_m),
            rate_hz: f.rate_hz.unwrap_or(d.rate_hz),
            range_noise_std_m: f.range_noise_std_m.unwrap_or(d.range_noise_std_m),
            random_start_azimuth: f.random_start_azimuth.unwrap_or(d.random_start_azimuth),
        };
        if let Some(spec) = preset.spec() {
            let given = [
                f.vertical_fov_min_deg,
                f.vertical_fov_max_deg,
                f.range_m,
                f.rate_hz,
                f.range_noise_std_m,
            ];
            for ((field, value), given) in spec.owned().into_iter().zip(given) {
                if let Some(g) = given
                    && g.to_bits() != value.to_bits()
                {
                    return Err(format!(
                        "`{field} = {g}` disagrees with `preset = \"{}\"`, whose datasheet sets {field} = {value}; remove `{field}` to fly the device, or set `preset = \"custom\"` to give every field yourself",
                        preset.name()
                    ));
                }
            }
            spec.apply(&mut c);
        }
        Ok(c)
    }
}

/// Most rays one scan may cast (`channels * azimuth_steps`).
pub const MAX_RAYS_PER_SCAN: u64 = 1 << 20;

impl LidarConfig {
    /// The default lidar with `preset`'s datasheet values (the grid and the
    /// start-azimuth setting stay the defaults).
    #[must_use]
    pub fn from_preset(preset: LidarPreset) -> Self {
        let mut c = LidarConfig {
            preset,
            ..LidarConfig::default()
        };
        if let Some(spec) = preset.spec() {
            spec.apply(&mut c);
        }
        c
    }

    /// The fields a preset sets, as this config holds them, in
    /// [`LidarSpec::owned`]'s order.
    fn preset_fields(&self) -> [f64; 5] {
        [
            self.vertical_fov_min_deg,
            self.vertical_fov_max_deg,
            self.range_m,
            self.rate_hz,
            self.range_noise_std_m,
        ]
    }

    /// Checks every field against its physical and resource bounds, and that a
    /// preset's fields hold its datasheet values.
    ///
    /// # Errors
    /// [`Error::Config`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        self.validate_as("lidar")
    }

    /// [`LidarConfig::validate`], with errors naming the scenario section `section`
    /// (`lidar` or `upward_lidar`).
    ///
    /// # Errors
    /// [`Error::Config`] naming the first offending field.
    pub fn validate_as(&self, section: &'static str) -> Result<(), Error> {
        let bad = |field: &'static str, reason: String| Error::config(section, field, reason);
        if let Some(spec) = self.preset.spec() {
            for ((field, want), got) in spec.owned().into_iter().zip(self.preset_fields()) {
                if got.to_bits() != want.to_bits() {
                    return Err(bad(
                        field,
                        format!(
                            "is {got}, but preset {:?} sets it to {want} (its datasheet); use LidarConfig::from_preset, or preset \"custom\"",
                            self.preset.name()
                        ),
                    ));
                }
            }
        }
        if !(1..=1024).contains(&self.channels) {
            return Err(bad(
                "channels",
                format!("must be in [1, 1024], got {}", self.channels),
            ));
        }
        if !(1..=65_536).contains(&self.azimuth_steps) {
            return Err(bad(
                "azimuth_steps",
                format!("must be in [1, 65536], got {}", self.azimuth_steps),
            ));
        }
        let rays = u64::from(self.channels) * u64::from(self.azimuth_steps);
        if rays > MAX_RAYS_PER_SCAN {
            return Err(bad(
                "azimuth_steps",
                format!(
                    "channels * azimuth_steps = {rays} exceeds {MAX_RAYS_PER_SCAN} rays per scan"
                ),
            ));
        }
        if !(self.vertical_fov_min_deg >= -90.0 && self.vertical_fov_min_deg <= 90.0) {
            return Err(bad(
                "vertical_fov_min_deg",
                format!(
                    "must be in [-90, 90] deg, got {}",
                    self.vertical_fov_min_deg
                ),
            ));
        }
        if !(self.vertical_fov_max_deg >= self.vertical_fov_min_deg
            && self.vertical_fov_max_deg <= 90.0)
        {
            return Err(bad(
                "vertical_fov_max_deg",
                format!(
                    "must be in [vertical_fov_min_deg = {}, 90] deg, got {}",
                    self.vertical_fov_min_deg, self.vertical_fov_max_deg
                ),
            ));
        }
        if !(self.range_m > 0.0 && self.range_m <= 10_000.0) {
            return Err(bad(
                "range_m",
                format!("must be in (0, 10000] m, got {}", self.range_m),
            ));
        }
        if !(self.rate_hz > 0.0 && self.rate_hz <= 1_000.0) {
            return Err(bad(
                "rate_hz",
                format!("must be in (0, 1000] Hz, got {}", self.rate_hz),
            ));
        }
        if !(self.range_noise_std_m >= 0.0 && self.range_noise_std_m <= 10.0) {
            return Err(bad(
                "range_noise_std_m",
                format!("must be in [0, 10] m, got {}", self.range_noise_std_m),
            ));
        }
        Ok(())
    }

    /// Time between scans (s).
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Rays per scan.
    #[must_use]
    pub fn rays_per_scan(&self) -> usize {
        self.channels as usize * self.azimuth_steps as usize
    }
}

/// One lidar return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarPoint {
    /// Index of the ray: `channel * azimuth_steps + azimuth_index`.
    pub ray_index: u32,
    /// Measured range, noise included (m).
    pub range_m: f64,
    /// The return in the sensor frame (m): x forward (along the sensor yaw), y left, z up.
    pub position_m: [f64; 3],
}

/// A box that may be hit during one scan, with the azimuth bins it covers.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    /// Distance from the sensor to the box's AABB (m): rays stop looking once their
    /// best hit is nearer.
    near_m: f64,
    /// Index into the world's dynamic boxes if `dynamic`, else its static boxes.
    index: u32,
    dynamic: bool,
    /// Seen from the sensor over every azimuth (the sensor is above or inside it).
    full: bool,
    /// First azimuth bin and number of bins covered.
    first_bin: i64,
    bins: u32,
}

/// A rotating lidar with reusable buffers: after the first scan, scanning allocates
/// nothing (unless a scan meets more obstacles than any before).
///
/// The sensor is yaw-stabilised: its frame is level (z up) and turned by the yaw passed
/// to [`Lidar::scan`]; the airframe's roll and pitch do not tilt it.
///
/// A scan casts against the same boxes and ground plane as [`World::cast_ray`], culled
/// per scan: boxes out of range are dropped, and each remaining box is listed only in
/// the azimuth bins it spans as seen from the sensor, nearest first.
#[derive(Clone, Debug)]
pub struct Lidar {
    cfg: LidarConfig,
    /// Unit ray directions in the sensor frame, by ray index.
    dirs: Vec<[f64; 3]>,
    /// Channels whose rays are (nearly) vertical: they test every candidate.
    polar: Vec<bool>,
    points: Vec<LidarPoint>,
    points_world: Vec<[f64; 3]>,
    candidates: Vec<Candidate>,
    bin_start: Vec<u32>,
    bin_items: Vec<u32>,
    full_items: Vec<u32>,
    all_items: Vec<u32>,
}

impl Lidar {
    /// A lidar with the given configuration.
    ///
    /// # Errors
    /// [`Error::Config`] if the configuration does not validate.
    pub fn new(cfg: LidarConfig) -> Result<Self, Error> {
        cfg.validate()?;
        let mut dirs = Vec::with_capacity(cfg.rays_per_scan());
        let mut polar = Vec::with_capacity(cfg.channels as usize);
        for ch in 0..cfg.channels {
            let elev_deg = if cfg.channels == 1 {
                0.5 * (cfg.vertical_fov_min_deg + cfg.vertical_fov_max_deg)
            } else {
                cfg.vertical_fov_min_deg
                    + f64::from(ch) * (cfg.vertical_fov_max_deg - cfg.vertical_fov_min_deg)
                        / f64::from(cfg.channels - 1)
            };
            let (se, ce) = elev_deg.to_radians().sin_cos();
            polar.push(ce < 1e-6);
            for az in 0..cfg.azimuth_steps {
                let a = core::f64::consts::TAU * f64::from(az) / f64::from(cfg.azimuth_steps);
                let (sa, ca) = a.sin_cos();
                dirs.push([ce * ca, ce * sa, se]);
            }
        }
        Ok(Self {
            cfg,
            dirs,
            polar,
            points: Vec::new(),
            points_world: Vec::new(),
            candidates: Vec::new(),
            bin_start: Vec::new(),
            bin_items: Vec::new(),
            full_items: Vec::new(),
            all_items: Vec::new(),
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &LidarConfig {
        &self.cfg
    }

    /// Unit direction of ray `ray_index` in the sensor frame, if it exists, for a
    /// revolution starting at azimuth 0 (see [`Lidar::start_azimuth_rad`]).
    #[must_use]
    pub fn ray_direction(&self, ray_index: u32) -> Option<[f64; 3]> {
        self.dirs.get(ray_index as usize).copied()
    }

    /// Start azimuth of scan `scan_index` (rad, in `[0, 2 pi / azimuth_steps)`): ray
    /// `r` of that scan points along [`Lidar::ray_direction`]`(r)` turned by it about z.
    #[must_use]
    pub fn start_azimuth_rad(&self, scan_index: u64, seed: u64) -> f64 {
        if self.cfg.random_start_azimuth {
            core::f64::consts::TAU / f64::from(self.cfg.azimuth_steps)
                * uniform(seed, Stream::LidarAzimuth, scan_index, 0)
        } else {
            0.0
        }
    }

    /// Casts one full revolution from `sensor_position` (world frame, m) with the sensor
    /// turned by `sensor_yaw_rad` about z, and returns the hits in the sensor frame.
    ///
    /// The ego UAV(s) inserted with [`World::insert_uav`] are invisible to the sensor.
    /// Range noise for ray `r` of scan `scan_index` is
    /// `range_noise_std_m * gaussian(seed, LIDAR_RANGE, scan_index, r)`; a noisy range
    /// below 0 is clamped to 0. A non-finite position or yaw gives an empty scan.
    pub fn scan(
        &mut self,
        world: &World,
        sensor_position: [f64; 3],
        sensor_yaw_rad: f64,
        scan_index: u64,
        seed: u64,
    ) -> &[LidarPoint] {
        self.points.clear();
        self.points_world.clear();
        if !(sensor_position.iter().all(|c| c.is_finite()) && sensor_yaw_rad.is_finite()) {
            return &self.points;
        }
        let start = self.start_azimuth_rad(scan_index, seed);
        self.prepare(world, sensor_position, sensor_yaw_rad + start);
        let o = sensor_position;
        let range = self.cfg.range_m;
        let steps = self.cfg.azimuth_steps as usize;
        let (sy, cy) = sensor_yaw_rad.sin_cos();
        let (ss, cs) = start.sin_cos();
        let std = self.cfg.range_noise_std_m;
        let noise_key = hash_prefix(seed, Stream::LidarRange, scan_index);
        let statics = world.static_boxes();
        let dynamics = world.dynamic_boxes();
        for (i, d0) in self.dirs.iter().enumerate() {
            // Sensor frame (turned by the start azimuth), then world frame.
            let d = [cs * d0[0] - ss * d0[1], ss * d0[0] + cs * d0[1], d0[2]];
            let dw = [cy * d[0] - sy * d[1], sy * d[0] + cy * d[1], d[2]];
            // Ground plane (solid half-space z <= 0).
            let mut best = range;
            let mut hit = false;
            if o[2] <= 0.0 {
                best = 0.0;
                hit = true;
            } else if dw[2] < 0.0 {
                let t = -o[2] / dw[2];
                if t <= best {
                    best = t;
                    hit = true;
                }
            }
            let inv = [1.0 / dw[0], 1.0 / dw[1], 1.0 / dw[2]];
            let bin = i % steps;
            let lists: [&[u32]; 2] = if self.polar[i / steps] {
                [&self.all_items, &[]]
            } else {
                let (s, e) = (
                    self.bin_start[bin] as usize,
                    self.bin_start[bin + 1] as usize,
                );
                [&self.full_items, &self.bin_items[s..e]]
            };
            for list in lists {
                for &c in list {
                    let c = &self.candidates[c as usize];
                    if hit && c.near_m > best {
                        break;
                    }
                    let t = if c.dynamic {
                        dynamics[c.index as usize].cast(o, dw, best)
                    } else {
                        slab_inv(o, dw, inv, &statics[c.index as usize], best)
                    };
                    if let Some(t) = t
                        && (!hit || t < best)
                    {
                        best = t;
                        hit = true;
                    }
                }
            }
            if !hit {
                continue;
            }
            let noise = if std > 0.0 {
                std * gaussian_from_hash(hash_suffix(noise_key, i as u64))
            } else {
                0.0
            };
            let r = (best + noise).max(0.0);
            self.points.push(LidarPoint {
                ray_index: i as u32,
                range_m: r,
                position_m: [d[0] * r, d[1] * r, d[2] * r],
            });
            self.points_world
                .push([o[0] + dw[0] * r, o[1] + dw[1] * r, o[2] + dw[2] * r]);
        }
        &self.points
    }

    /// Collects the boxes in range and bins them by the azimuths they span.
    fn prepare(&mut self, world: &World, o: [f64; 3], yaw: f64) {
        let range = self.cfg.range_m;
        let steps = i64::from(self.cfg.azimuth_steps);
        let step = core::f64::consts::TAU / steps as f64;
        self.candidates.clear();
        let mut push = |min: [f64; 3], max: [f64; 3], index: usize, dynamic: bool| {
            let mut s = 0.0;
            for k in 0..3 {
                let g = (min[k] - o[k]).max(o[k] - max[k]);
                if g > 0.0 {
                    s += g * g;
                }
            }
            let near_m = s.sqrt();
            if near_m > range {
                return;
            }
            const EPS: f64 = 1e-6;
            let inside = o[0] >= min[0] - EPS
                && o[0] <= max[0] + EPS
                && o[1] >= min[1] - EPS
                && o[1] <= max[1] + EPS;
            let (mut first_bin, mut bins, mut full) = (0, 0, inside);
            if !inside {
                // The footprint lies in an open half-plane seen from the sensor: its
                // corners span less than pi around the direction to its centre.
                let cx = 0.5 * (min[0] + max[0]) - o[0];
                let cy = 0.5 * (min[1] + max[1]) - o[1];
                let phi = cy.atan2(cx);
                let (sp, cp) = phi.sin_cos();
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for (x, y) in [
                    (min[0], min[1]),
                    (max[0], min[1]),
                    (min[0], max[1]),
                    (max[0], max[1]),
                ] {
                    let (dx, dy) = (x - o[0], y - o[1]);
                    let rel = (cp * dy - sp * dx).atan2(cp * dx + sp * dy);
                    lo = lo.min(rel);
                    hi = hi.max(rel);
                }
                // Sensor-frame azimuths, widened by a bin each side against rounding.
                let a0 = phi + lo - yaw;
                let a1 = phi + hi - yaw;
                let k0 = (a0 / step).floor() as i64 - 1;
                let k1 = (a1 / step).ceil() as i64 + 1;
                if k1 - k0 + 1 >= steps {
                    full = true;
                } else {
                    first_bin = k0.rem_euclid(steps);
                    bins = (k1 - k0 + 1) as u32;
                }
            }
            self.candidates.push(Candidate {
                near_m,
                index: index as u32,
                dynamic,
                full,
                first_bin,
                bins,
            });
        };
        for (k, b) in world.static_boxes().iter().enumerate() {
            push(b.min, b.max, k, false);
        }
        for (k, b) in world.dynamic_boxes().iter().enumerate() {
            let h = b.aabb_half();
            push(
                [b.center[0] - h[0], b.center[1] - h[1], b.center[2] - h[2]],
                [b.center[0] + h[0], b.center[1] + h[1], b.center[2] + h[2]],
                k,
                true,
            );
        }
        self.candidates.sort_by(|a, b| {
            a.near_m
                .total_cmp(&b.near_m)
                .then(a.dynamic.cmp(&b.dynamic))
                .then(a.index.cmp(&b.index))
        });
        // CSR lists per azimuth bin, in nearest-first order.
        let n_bins = steps as usize;
        self.bin_start.clear();
        self.bin_start.resize(n_bins + 1, 0);
        self.full_items.clear();
        self.all_items.clear();
        for (ci, c) in self.candidates.iter().enumerate() {
            self.all_items.push(ci as u32);
            if c.full {
                self.full_items.push(ci as u32);
            } else {
                for m in 0..i64::from(c.bins) {
                    self.bin_start[((c.first_bin + m) % steps) as usize + 1] += 1;
                }
            }
        }
        for k in 1..=n_bins {
            self.bin_start[k] += self.bin_start[k - 1];
        }
        self.bin_items.clear();
        self.bin_items.resize(self.bin_start[n_bins] as usize, 0);
        // Fill, using the starts as cursors, then shift them back.
        for (ci, c) in self.candidates.iter().enumerate() {
            if c.full {
                continue;
            }
            for m in 0..i64::from(c.bins) {
                let b = ((c.first_bin + m) % steps) as usize;
                self.bin_items[self.bin_start[b] as usize] = ci as u32;
                self.bin_start[b] += 1;
            }
        }
        for k in (1..=n_bins).rev() {
            self.bin_start[k] = self.bin_start[k - 1];
        }
        self.bin_start[0] = 0;
    }

    /// The returns of the last scan, sensor frame.
    #[must_use]
    pub fn points(&self) -> &[LidarPoint] {
        &self.points
    }

    /// The returns of the last scan in the world frame (m), same order as
    /// [`Lidar::points`].
    #[must_use]
    pub fn points_world(&self) -> &[[f64; 3]] {
        &self.points_world
    }
}
