//! One MCAP file per mission, in schemas the Foxglove app knows.
//!
//! [`McapLogger`] is a [`TelemetryObserver`]: hand it to a mission and it writes what
//! the mission emits to one MCAP file; [`verify_mcap`] reads such a file back with every
//! CRC checked.
//!
//! | topic | schema (encoding) | what |
//! |---|---|---|
//! | [`TOPIC_SCENE_STATIC`] `/scene/static` | `foxglove.SceneUpdate` (protobuf) | buildings, once, no lifetime |
//! | [`TOPIC_SCENE`] `/scene` | `foxglove.SceneUpdate` (protobuf) | the UAV and the dynamic obstacles, each frame, coloured by class |
//! | [`TOPIC_PLAN`] `/plan` | `foxglove.SceneUpdate` (protobuf) | the current plan as a line strip, per plan |
//! | [`TOPIC_TF`] `/tf` | `foxglove.FrameTransform` (protobuf) | `world` -> `uav`, each frame |
//! | [`TOPIC_LIDAR`] `/lidar` | `foxglove.PointCloud` (protobuf) | returns in frame `world`: float32 `x y z` relative to the cloud's pose, the sensor position |
//! | [`TOPIC_EVENTS`] `/events` | `foxglove.Log` (protobuf) | events, level from [`EventLevel`] |
//! | [`TOPIC_POWER`] `/power` | `aeps.Power` (jsonschema, json) | per-source power and SOC, plottable |
//! | [`TOPIC_UAV_STATE`] `/uav_state` | `aeps.UavState` (jsonschema, json) | speed, thrust, binding limit, wind |
//!
//! Buildings have a topic of their own: a player that, after a seek, restores only the
//! latest message of each topic would otherwise lose them at the first frame.
//!
//! **Determinism.** Log time and publish time are the simulation time in nanoseconds,
//! never the wall clock; channels are registered in a fixed order; zstd runs
//! single-threaded; nothing of the host or the path is written. So the same mission,
//! with the same build, gives a byte-identical file on any machine.
//!
//! **Atomicity.** The file is written as `.NAME.partial` in the folder of the final
//! path and renamed to `NAME` by [`McapLogger::finish`], after it is complete and synced:
//! a reader never sees half a file under the final name. A logger dropped without
//! `finish` removes its partial file.
//!
//! **Errors.** Observer methods return nothing, so the first error (I/O, an invalid
//! time) is kept, later calls are ignored, and [`McapLogger::finish`] returns it.

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsString;
use std::fmt;
use std::fs::{self, File};
use std::io::{self, BufWriter, Read};
use std::path::{Path, PathBuf};

use aeps_core::predictor::Knot;
use aeps_sim::telemetry::{BindingLimit, EventLevel, StepFrame, TelemetryObserver};
use aeps_sim::world::{ObstacleClass, ObstacleState};
use foxglove::Encode;
use foxglove::messages::{
    Color, CubePrimitive, FrameTransform, KeyValuePair, LinePrimitive, Log, PackedElementField,
    Point3, PointCloud, Pose, Quaternion, SceneEntity, SceneEntityDeletion, SceneUpdate, Timestamp,
    Vector3, line_primitive, log, packed_element_field, scene_entity_deletion,
};
use mcap::records::{MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;

/// Buildings (the static scene), once: `foxglove.SceneUpdate`.
pub const TOPIC_SCENE_STATIC: &str = "/scene/static";
/// The UAV and the dynamic obstacles, each frame: `foxglove.SceneUpdate`.
pub const TOPIC_SCENE: &str = "/scene";
/// The current plan as a line strip, per plan: `foxglove.SceneUpdate`.
pub const TOPIC_PLAN: &str = "/plan";
/// `world` -> `uav`, each frame: `foxglove.FrameTransform`.
pub const TOPIC_TF: &str = "/tf";
/// Lidar returns in frame `world`, per logged scan: `foxglove.PointCloud`.
pub const TOPIC_LIDAR: &str = "/lidar";
/// Events: `foxglove.Log`.
pub const TOPIC_EVENTS: &str = "/events";
/// The power bus, each frame: JSON `aeps.Power` (see [`POWER_FIELDS`]).
pub const TOPIC_POWER: &str = "/power";
/// The UAV's state, each frame: JSON `aeps.UavState` (see [`UAV_STATE_FIELDS`]).
pub const TOPIC_UAV_STATE: &str = "/uav_state";

/// Every topic a logger writes, in channel order.
pub const TOPICS: [&str; 8] = [
    TOPIC_SCENE_STATIC,
    TOPIC_SCENE,
    TOPIC_PLAN,
    TOPIC_TF,
    TOPIC_LIDAR,
    TOPIC_EVENTS,
    TOPIC_POWER,
    TOPIC_UAV_STATE,
];

/// The fixed frame of every message.
pub const WORLD_FRAME: &str = "world";
/// The UAV's body frame, child of [`WORLD_FRAME`] on [`TOPIC_TF`].
pub const UAV_FRAME: &str = "uav";

/// Fields of a `/power` message, `(name, description)`, all JSON numbers.
pub const POWER_FIELDS: [(&str, &str); 12] = [
    ("t_s", "Simulation time (s)"),
    ("load_w", "Load demanded by the propulsion (W)"),
    ("fuel_cell_w", "Fuel cell output (W)"),
    ("battery_w", "Battery output (W, < 0 charging)"),
    ("capacitor_w", "Capacitor output (W, < 0 charging)"),
    ("unmet_w", "Load not served (W)"),
    ("battery_soc", "Battery state of charge (0..1)"),
    ("capacitor_soc", "Capacitor state of charge (0..1)"),
    ("capacitor_energy_j", "Capacitor usable energy (J)"),
    ("precharge_target_j", "The strategy's pre-charge target (J)"),
    (
        "predicted_w",
        "Predicted power for now from the current plan (W)",
    ),
    ("hydrogen_used_g", "Hydrogen used so far (g)"),
];

/// Fields of a `/uav_state` message, `(name, description)`, all JSON numbers except
/// `binding`, a string (`none`, `power`, `tilt`).
pub const UAV_STATE_FIELDS: [(&str, &str); 12] = [
    ("t_s", "Simulation time (s)"),
    ("speed_mps", "Ground speed |v| (m/s)"),
    ("climb_rate_mps", "Vertical speed (m/s, up positive)"),
    ("altitude_m", "Height above the ground (m)"),
    ("thrust_n", "Thrust actually produced (N)"),
    ("commanded_accel_mps2", "|commanded acceleration| (m/s^2)"),
    (
        "binding",
        "Which limit bound the command: none, power or tilt",
    ),
    (
        "binding_code",
        "The binding limit as a number: 0 none, 1 power, 2 tilt",
    ),
    ("wind_east_mps", "Wind at the UAV, east (m/s)"),
    ("wind_north_mps", "Wind at the UAV, north (m/s)"),
    ("wind_up_mps", "Wind at the UAV, up (m/s)"),
    ("wind_speed_mps", "|wind| at the UAV (m/s)"),
];

/// Nanoseconds per second.
const NS_PER_S: u64 = 1_000_000_000;
/// Latest time a foxglove `Timestamp` (u32 seconds) can hold (s).
const MAX_TIME_S: f64 = u32::MAX as f64;

/// Lidar points are logged on a grid of this step (m), 1/1024 m: far below the
/// lidar's centimetre noise, and it leaves the low mantissa bits of the float32
/// coordinates zero so that zstd can compress them.
pub const LIDAR_QUANTUM_M: f64 = 1.0 / 1024.0;

/// Colour of the ego UAV.
const UAV_COLOR: [f64; 4] = [0.1, 0.85, 0.3, 1.0];
/// Colour of the plan's line strip.
const PLAN_COLOR: [f64; 4] = [0.0, 0.8, 1.0, 1.0];
/// Width of the plan's line strip (m).
const PLAN_THICKNESS_M: f64 = 0.08;

/// Errors of writing and verifying mission MCAP files.
#[derive(Debug)]
#[non_exhaustive]
pub enum McapLogError {
    /// A file operation failed.
    Io {
        /// What was being done (`creating`, `renaming`, ...).
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The MCAP writer failed (usually I/O underneath).
    Write {
        /// The file being written.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// The MCAP reader failed: bad magic, a CRC mismatch, truncation, bad records.
    Read {
        /// The file being read.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// The file reads but disagrees with itself (counts, channels, message bodies).
    Inconsistent {
        /// The file.
        path: PathBuf,
        /// What disagrees.
        reason: String,
    },
    /// The output path has no file name.
    InvalidPath(PathBuf),
    /// A logger option is out of its bounds.
    InvalidOption {
        /// The option's name.
        field: &'static str,
        /// What is wrong, with the value.
        reason: String,
    },
    /// A telemetry time that cannot be a log time.
    InvalidTime {
        /// The offending simulation time (s).
        t_s: f64,
    },
    /// A message could not be encoded.
    Encode {
        /// The topic.
        topic: &'static str,
        /// The encoder's message.
        reason: String,
    },
}

impl fmt::Display for McapLogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io {
                action,
                path,
                source,
            } => write!(f, "{action} {}: {source}", path.display()),
            Self::Write { path, source } => {
                write!(f, "writing MCAP file {}: {source}", path.display())
            }
            Self::Read { path, source } => {
                write!(f, "reading MCAP file {}: {source}", path.display())
            }
            Self::Inconsistent { path, reason } => {
                write!(f, "MCAP file {} is inconsistent: {reason}", path.display())
            }
            Self::InvalidPath(path) => {
                write!(f, "MCAP output path {} has no file name", path.display())
            }
            Self::InvalidOption { field, reason } => write!(f, "MCAP logger {field} {reason}"),
            Self::InvalidTime { t_s } => write!(
                f,
                "telemetry time {t_s} s cannot be logged: it must be finite, >= 0 and < 2^32 s"
            ),
            Self::Encode { topic, reason } => write!(f, "encoding a {topic} message: {reason}"),
        }
    }
}

impl std::error::Error for McapLogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Write { source, .. } | Self::Read { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Options of a [`McapLogger`].
#[derive(Clone, Debug, PartialEq)]
pub struct McapLogOptions {
    /// Size of the cube drawn for the ego UAV, x y z (m). Default
    /// `[0.347, 0.283, 0.107]` (the default airframe).
    pub uav_size_m: [f64; 3],
    /// zstd level of the chunks; 0 is zstd's default (3). Default 0.
    pub compression_level: u32,
}

impl Default for McapLogOptions {
    fn default() -> Self {
        Self {
            uav_size_m: [0.347, 0.283, 0.107],
            compression_level: 0,
        }
    }
}

impl McapLogOptions {
    /// Checks every field.
    ///
    /// # Errors
    /// [`McapLogError::InvalidOption`] naming the field.
    pub fn check(&self) -> Result<(), McapLogError> {
        if !self.uav_size_m.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(McapLogError::InvalidOption {
                field: "uav_size_m",
                reason: format!("must be finite and > 0, got {:?}", self.uav_size_m),
            });
        }
        if self.compression_level > 22 {
            return Err(McapLogError::InvalidOption {
                field: "compression_level",
                reason: format!("must be 0..=22, got {}", self.compression_level),
            });
        }
        Ok(())
    }
}

/// What [`McapLogger::finish`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct McapStats {
    /// The final path of the file.
    pub path: PathBuf,
    /// Size of the file (bytes).
    pub bytes: u64,
    /// Messages written per topic, every topic of [`TOPICS`] included.
    pub messages_per_topic: BTreeMap<String, u64>,
    /// Log time of the first and last message (ns), if any was written.
    pub time_range_ns: Option<(u64, u64)>,
}

impl McapStats {
    /// All messages written.
    #[must_use]
    pub fn message_count(&self) -> u64 {
        self.messages_per_topic.values().sum()
    }

    /// Simulated time from the first to the last message (s); 0 with no message.
    #[must_use]
    pub fn duration_s(&self) -> f64 {
        duration_s(self.time_range_ns)
    }

    /// File size per simulated minute (bytes); `None` when no time passed.
    #[must_use]
    pub fn bytes_per_sim_minute(&self) -> Option<f64> {
        let d = self.duration_s();
        (d > 0.0).then(|| self.bytes as f64 * 60.0 / d)
    }
}

/// What [`verify_mcap`] read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct McapSummary {
    /// Size of the file (bytes).
    pub bytes: u64,
    /// Messages read per topic, every channel in the file included (possibly with 0).
    pub messages_per_topic: BTreeMap<String, u64>,
    /// Schema name per topic (empty for a channel without schema).
    pub schema_per_topic: BTreeMap<String, String>,
    /// Smallest and largest log time (ns), if the file holds a message.
    pub time_range_ns: Option<(u64, u64)>,
    /// Chunks listed in the summary section.
    pub chunk_count: usize,
}

impl McapSummary {
    /// All messages read.
    #[must_use]
    pub fn message_count(&self) -> u64 {
        self.messages_per_topic.values().sum()
    }

    /// Simulated time from the first to the last message (s); 0 with no message.
    #[must_use]
    pub fn duration_s(&self) -> f64 {
        duration_s(self.time_range_ns)
    }
}

fn duration_s(range: Option<(u64, u64)>) -> f64 {
    range.map_or(0.0, |(a, b)| (b - a) as f64 / NS_PER_S as f64)
}

/// A topic's index in [`TOPICS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Topic {
    SceneStatic = 0,
    Scene = 1,
    Plan = 2,
    Tf = 3,
    Lidar = 4,
    Events = 5,
    Power = 6,
    UavState = 7,
}

impl Topic {
    const fn name(self) -> &'static str {
        TOPICS[self as usize]
    }
}

/// Writes one mission to one MCAP file; see the [module](self) documentation.
///
/// ```no_run
/// use aeps_cli::mcap_log::McapLogger;
/// # fn main() -> Result<(), aeps_cli::mcap_log::McapLogError> {
/// let mut logger = McapLogger::create("run/missions/0001.mcap")?;
/// // ... run a mission with `&mut logger` as its observer ...
/// let stats = logger.finish()?;
/// println!("{} bytes, {} messages", stats.bytes, stats.message_count());
/// # Ok(()) }
/// ```
pub struct McapLogger {
    /// `None` once finished.
    writer: Option<mcap::Writer<BufWriter<File>>>,
    partial_path: PathBuf,
    final_path: PathBuf,
    options: McapLogOptions,
    channel_ids: [u16; TOPICS.len()],
    counts: [u64; TOPICS.len()],
    time_range_ns: Option<(u64, u64)>,
    /// Latest time seen (ns): the static scene, which has no time of its own, is logged
    /// at it.
    clock_ns: u64,
    /// Dynamic entity ids shown by the last frame, to delete those that left.
    shown_dynamic: BTreeSet<String>,
    first_error: Option<McapLogError>,
    /// Set once the file has its final name.
    finished: bool,
    /// Reused encoding buffer.
    buf: Vec<u8>,
}

impl fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapLogger")
            .field("final_path", &self.final_path)
            .field("partial_path", &self.partial_path)
            .field("counts", &self.counts)
            .field("first_error", &self.first_error)
            .finish_non_exhaustive()
    }
}

impl McapLogger {
    /// Starts a file that [`finish`](Self::finish) will move to `path`, with default
    /// options. The parent folder must exist.
    ///
    /// # Errors
    /// [`McapLogError::InvalidPath`] when `path` has no file name; [`McapLogError::Io`]
    /// or [`McapLogError::Write`] when the partial file cannot be created.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, McapLogError> {
        Self::create_with_options(path, McapLogOptions::default())
    }

    /// [`create`](Self::create) with options.
    ///
    /// # Errors
    /// As [`create`](Self::create), and [`McapLogError::InvalidOption`].
    pub fn create_with_options(
        path: impl AsRef<Path>,
        options: McapLogOptions,
    ) -> Result<Self, McapLogError> {
        options.check()?;
        let final_path = path.as_ref().to_path_buf();
        let partial_path = partial_path_for(&final_path)?;
        let file = File::create(&partial_path).map_err(|source| McapLogError::Io {
            action: "creating",
            path: partial_path.clone(),
            source,
        })?;
        let write_options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.compression_level)
            // Multithreaded zstd frames differ from single-threaded ones, and the default
            // thread count is the host's core count: one thread keeps files identical on
            // every machine (and missions already run in parallel).
            .compression_threads(0)
            .chunk_size(Some(mcap::WriteOptions::DEFAULT_CHUNK_SIZE))
            .use_chunks(true)
            .emit_message_indexes(true)
            .emit_chunk_indexes(true)
            .emit_statistics(true)
            .emit_summary_offsets(true)
            .repeat_channels(true)
            .repeat_schemas(true)
            .calculate_chunk_crcs(true)
            .calculate_data_section_crc(true)
            .calculate_summary_section_crc(true);
        let mut logger = Self {
            writer: None,
            partial_path,
            final_path,
            options,
            channel_ids: [0; TOPICS.len()],
            counts: [0; TOPICS.len()],
            time_range_ns: None,
            clock_ns: 0,
            shown_dynamic: BTreeSet::new(),
            first_error: None,
            finished: false,
            buf: Vec::with_capacity(64 * 1024),
        };
        // From here on, `logger`'s Drop removes the partial file on an early return.
        let mut writer = write_options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|source| logger.write_error(source))?;
        logger.channel_ids = register_channels(&mut writer).map_err(|e| match e {
            RegisterError::Mcap(source) => logger.write_error(source),
            RegisterError::NoSchema(topic) => McapLogError::Encode {
                topic,
                reason: "the message type has no schema".into(),
            },
        })?;
        logger.writer = Some(writer);
        Ok(logger)
    }

    /// The path `finish` renames the file to.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.final_path
    }

    /// The path the file is written to until `finish`.
    #[must_use]
    pub fn partial_path(&self) -> &Path {
        &self.partial_path
    }

    /// The first error so far, if any (it will also be returned by `finish`).
    #[must_use]
    pub fn error(&self) -> Option<&McapLogError> {
        self.first_error.as_ref()
    }

    /// Writes the summary section, syncs the file and renames it to its final path.
    ///
    /// # Errors
    /// The first error of any observer call, or of finishing, syncing or renaming. On
    /// error the partial file is removed and nothing appears under the final path.
    pub fn finish(mut self) -> Result<McapStats, McapLogError> {
        // On error, Drop removes the partial file.
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<McapStats, McapLogError> {
        if let Some(e) = self.first_error.take() {
            return Err(e);
        }
        let Some(mut writer) = self.writer.take() else {
            return Err(McapLogError::Inconsistent {
                path: self.partial_path.clone(),
                reason: "the logger has no open writer".into(),
            });
        };
        if let Err(source) = writer.finish() {
            return Err(self.write_error(source));
        }
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| self.io_error("flushing", e.into_error()))?;
        file.sync_all().map_err(|e| self.io_error("syncing", e))?;
        let bytes = file
            .metadata()
            .map_err(|e| self.io_error("reading the size of", e))?
            .len();
        drop(file);
        fs::rename(&self.partial_path, &self.final_path).map_err(|source| McapLogError::Io {
            action: "renaming to its final name",
            path: self.partial_path.clone(),
            source,
        })?;
        self.finished = true;
        Ok(McapStats {
            path: self.final_path.clone(),
            bytes,
            messages_per_topic: TOPICS
                .iter()
                .zip(self.counts)
                .map(|(t, n)| ((*t).to_string(), n))
                .collect(),
            time_range_ns: self.time_range_ns,
        })
    }

    fn write_error(&self, source: mcap::McapError) -> McapLogError {
        McapLogError::Write {
            path: self.partial_path.clone(),
            source,
        }
    }

    fn io_error(&self, action: &'static str, source: io::Error) -> McapLogError {
        McapLogError::Io {
            action,
            path: self.partial_path.clone(),
            source,
        }
    }

    /// Runs `f` unless an error is already stored; stores its error.
    fn guarded(&mut self, f: impl FnOnce(&mut Self) -> Result<(), McapLogError>) {
        if self.first_error.is_some() || self.writer.is_none() {
            return;
        }
        if let Err(e) = f(self) {
            self.first_error = Some(e);
        }
    }

    fn time_ns(&mut self, t_s: f64) -> Result<u64, McapLogError> {
        if !(t_s.is_finite() && (0.0..MAX_TIME_S).contains(&t_s)) {
            return Err(McapLogError::InvalidTime { t_s });
        }
        let ns = (t_s * NS_PER_S as f64).round() as u64;
        self.clock_ns = self.clock_ns.max(ns);
        Ok(ns)
    }

    fn write_proto(
        &mut self,
        topic: Topic,
        t_ns: u64,
        message: &impl Encode,
    ) -> Result<(), McapLogError> {
        self.buf.clear();
        message
            .encode(&mut self.buf)
            .map_err(|e| McapLogError::Encode {
                topic: topic.name(),
                reason: e.to_string(),
            })?;
        self.write_buf(topic, t_ns)
    }

    fn write_json(
        &mut self,
        topic: Topic,
        t_ns: u64,
        message: &impl Serialize,
    ) -> Result<(), McapLogError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, message).map_err(|e| McapLogError::Encode {
            topic: topic.name(),
            reason: e.to_string(),
        })?;
        self.write_buf(topic, t_ns)
    }

    fn write_buf(&mut self, topic: Topic, t_ns: u64) -> Result<(), McapLogError> {
        let i = topic as usize;
        let header = MessageHeader {
            channel_id: self.channel_ids[i],
            // MCAP sequences are u32 and may wrap.
            sequence: self.counts[i] as u32,
            log_time: t_ns,
            publish_time: t_ns,
        };
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        if let Err(source) = writer.write_to_known_channel(&header, &self.buf) {
            return Err(self.write_error(source));
        }
        self.counts[i] += 1;
        self.time_range_ns = Some(match self.time_range_ns {
            None => (t_ns, t_ns),
            Some((a, b)) => (a.min(t_ns), b.max(t_ns)),
        });
        Ok(())
    }

    fn static_scene(&mut self, obstacles: &[ObstacleState]) -> Result<(), McapLogError> {
        let t_ns = self.clock_ns;
        let stamp = timestamp(t_ns);
        let update = SceneUpdate {
            // A second static scene replaces the first.
            deletions: vec![SceneEntityDeletion {
                timestamp: Some(stamp),
                r#type: scene_entity_deletion::Type::All as i32,
                id: String::new(),
            }],
            entities: obstacles
                .iter()
                .map(|o| obstacle_entity(o, stamp))
                .collect(),
        };
        self.write_proto(Topic::SceneStatic, t_ns, &update)
    }

    fn frame(&mut self, frame: &StepFrame<'_>) -> Result<(), McapLogError> {
        let t_ns = self.time_ns(frame.t_s)?;
        let stamp = timestamp(t_ns);
        let uav = &frame.uav;

        let tf = FrameTransform {
            timestamp: Some(stamp),
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: UAV_FRAME.into(),
            translation: Some(vector3(uav.position)),
            rotation: Some(quaternion(uav.rotation)),
        };
        self.write_proto(Topic::Tf, t_ns, &tf)?;

        let mut entities = Vec::with_capacity(frame.obstacles.len() + 1);
        entities.push(SceneEntity {
            timestamp: Some(stamp),
            frame_id: WORLD_FRAME.into(),
            id: UAV_FRAME.into(),
            cubes: vec![CubePrimitive {
                pose: Some(pose(uav.position, uav.rotation)),
                size: Some(vector3(self.options.uav_size_m)),
                color: Some(color(UAV_COLOR)),
            }],
            ..Default::default()
        });
        let mut shown = BTreeSet::new();
        for o in frame.obstacles {
            let entity = obstacle_entity(o, stamp);
            shown.insert(entity.id.clone());
            entities.push(entity);
        }
        let deletions = self
            .shown_dynamic
            .difference(&shown)
            .map(|id| SceneEntityDeletion {
                timestamp: Some(stamp),
                r#type: scene_entity_deletion::Type::MatchingId as i32,
                id: id.clone(),
            })
            .collect();
        self.shown_dynamic = shown;
        self.write_proto(
            Topic::Scene,
            t_ns,
            &SceneUpdate {
                deletions,
                entities,
            },
        )?;

        let p = &frame.power;
        let power = PowerMessage {
            t_s: frame.t_s,
            load_w: p.load_w,
            fuel_cell_w: p.fuel_cell_w,
            battery_w: p.battery_w,
            capacitor_w: p.capacitor_w,
            unmet_w: p.unmet_w,
            battery_soc: p.battery_soc,
            capacitor_soc: p.capacitor_soc,
            capacitor_energy_j: p.capacitor_energy_j,
            precharge_target_j: p.precharge_target_j,
            predicted_w: p.predicted_w,
            hydrogen_used_g: p.hydrogen_used_g,
        };
        self.write_json(Topic::Power, t_ns, &power)?;

        let (binding, binding_code) = match uav.binding {
            BindingLimit::None => ("none", 0),
            BindingLimit::Power => ("power", 1),
            BindingLimit::Tilt => ("tilt", 2),
        };
        let state = UavStateMessage {
            t_s: frame.t_s,
            speed_mps: norm(uav.velocity),
            climb_rate_mps: uav.velocity[2],
            altitude_m: uav.position[2],
            thrust_n: uav.thrust_n,
            commanded_accel_mps2: norm(uav.commanded_accel),
            binding,
            binding_code,
            wind_east_mps: uav.wind[0],
            wind_north_mps: uav.wind[1],
            wind_up_mps: uav.wind[2],
            wind_speed_mps: norm(uav.wind),
        };
        self.write_json(Topic::UavState, t_ns, &state)
    }

    fn lidar(
        &mut self,
        t_s: f64,
        sensor: [f64; 3],
        points_world: &[[f64; 3]],
    ) -> Result<(), McapLogError> {
        let t_ns = self.time_ns(t_s)?;
        if !sensor.iter().all(|c| c.is_finite()) {
            return Err(McapLogError::Encode {
                topic: TOPIC_LIDAR,
                reason: format!("sensor position {sensor:?} is not finite"),
            });
        }
        let mut data = Vec::with_capacity(points_world.len() * 12);
        for p in points_world {
            for (c, o) in p.iter().zip(sensor) {
                let q = ((c - o) / LIDAR_QUANTUM_M).round() * LIDAR_QUANTUM_M;
                data.extend_from_slice(&(q as f32).to_le_bytes());
            }
        }
        let field = |name: &str, offset: u32| PackedElementField {
            name: name.into(),
            offset,
            r#type: packed_element_field::NumericType::Float32 as i32,
        };
        let cloud = PointCloud {
            timestamp: Some(timestamp(t_ns)),
            frame_id: WORLD_FRAME.into(),
            pose: Some(pose(sensor, [0.0, 0.0, 0.0, 1.0])),
            point_stride: 12,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            data: data.into(),
        };
        self.write_proto(Topic::Lidar, t_ns, &cloud)
    }

    fn plan(&mut self, t_s: f64, knots: &[Knot], mode: &str) -> Result<(), McapLogError> {
        let t_ns = self.time_ns(t_s)?;
        let stamp = timestamp(t_ns);
        let update = if knots.is_empty() {
            SceneUpdate {
                deletions: vec![SceneEntityDeletion {
                    timestamp: Some(stamp),
                    r#type: scene_entity_deletion::Type::MatchingId as i32,
                    id: "plan".into(),
                }],
                entities: Vec::new(),
            }
        } else {
            SceneUpdate {
                deletions: Vec::new(),
                entities: vec![SceneEntity {
                    timestamp: Some(stamp),
                    frame_id: WORLD_FRAME.into(),
                    id: "plan".into(),
                    metadata: vec![
                        KeyValuePair {
                            key: "mode".into(),
                            value: mode.into(),
                        },
                        KeyValuePair {
                            key: "knots".into(),
                            value: knots.len().to_string(),
                        },
                    ],
                    lines: vec![LinePrimitive {
                        r#type: line_primitive::Type::LineStrip as i32,
                        pose: Some(pose([0.0; 3], [0.0, 0.0, 0.0, 1.0])),
                        thickness: PLAN_THICKNESS_M,
                        scale_invariant: false,
                        points: knots
                            .iter()
                            .map(|k| Point3 {
                                x: k.position.x,
                                y: k.position.y,
                                z: k.position.z,
                            })
                            .collect(),
                        color: Some(color(PLAN_COLOR)),
                        colors: Vec::new(),
                        indices: Vec::new(),
                    }],
                    ..Default::default()
                }],
            }
        };
        self.write_proto(Topic::Plan, t_ns, &update)
    }

    fn event(&mut self, t_s: f64, level: EventLevel, message: &str) -> Result<(), McapLogError> {
        let t_ns = self.time_ns(t_s)?;
        let level = match level {
            EventLevel::Info => log::Level::Info,
            EventLevel::Warning => log::Level::Warning,
            EventLevel::Error => log::Level::Error,
        };
        let entry = Log {
            timestamp: Some(timestamp(t_ns)),
            level: level as i32,
            message: message.into(),
            name: "aeps-sim".into(),
            file: String::new(),
            line: 0,
        };
        self.write_proto(Topic::Events, t_ns, &entry)
    }
}

impl TelemetryObserver for McapLogger {
    fn on_static_scene(&mut self, obstacles: &[ObstacleState]) {
        self.guarded(|s| s.static_scene(obstacles));
    }

    fn on_frame(&mut self, frame: &StepFrame<'_>) {
        self.guarded(|s| s.frame(frame));
    }

    fn on_lidar(&mut self, t_s: f64, sensor_position: [f64; 3], points_world: &[[f64; 3]]) {
        self.guarded(|s| s.lidar(t_s, sensor_position, points_world));
    }

    fn on_plan(&mut self, t_s: f64, knots: &[Knot], mode: &str) {
        self.guarded(|s| s.plan(t_s, knots, mode));
    }

    fn on_event(&mut self, t_s: f64, level: EventLevel, message: &str) {
        self.guarded(|s| s.event(t_s, level, message));
    }
}

impl Drop for McapLogger {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            // Close without writing a summary.
            drop(writer.into_inner());
        }
        if !self.finished {
            // Not finished, or failed: the partial file is not a mission log.
            let _ = fs::remove_file(&self.partial_path);
        }
    }
}

/// `DIR/.NAME.partial` for `DIR/NAME`.
fn partial_path_for(path: &Path) -> Result<PathBuf, McapLogError> {
    let name = path
        .file_name()
        .ok_or_else(|| McapLogError::InvalidPath(path.to_path_buf()))?;
    let mut partial = OsString::from(".");
    partial.push(name);
    partial.push(".partial");
    Ok(path.with_file_name(partial))
}

enum RegisterError {
    Mcap(mcap::McapError),
    NoSchema(&'static str),
}

/// Adds the schemas and channels of [`TOPICS`], in that order; returns channel ids.
fn register_channels<W: io::Write + io::Seek>(
    writer: &mut mcap::Writer<W>,
) -> Result<[u16; TOPICS.len()], RegisterError> {
    let scene = foxglove_schema::<SceneUpdate>(writer, TOPIC_SCENE)?;
    let tf = foxglove_schema::<FrameTransform>(writer, TOPIC_TF)?;
    let cloud = foxglove_schema::<PointCloud>(writer, TOPIC_LIDAR)?;
    let log = foxglove_schema::<Log>(writer, TOPIC_EVENTS)?;
    let power = writer
        .add_schema(
            "aeps.Power",
            "jsonschema",
            &json_schema("aeps.Power", &POWER_FIELDS, None),
        )
        .map_err(RegisterError::Mcap)?;
    let uav_state = writer
        .add_schema(
            "aeps.UavState",
            "jsonschema",
            &json_schema("aeps.UavState", &UAV_STATE_FIELDS, Some("binding")),
        )
        .map_err(RegisterError::Mcap)?;
    let channels = [
        (scene, "protobuf"),
        (scene, "protobuf"),
        (scene, "protobuf"),
        (tf, "protobuf"),
        (cloud, "protobuf"),
        (log, "protobuf"),
        (power, "json"),
        (uav_state, "json"),
    ];
    let mut ids = [0; TOPICS.len()];
    for (i, (topic, (schema, encoding))) in TOPICS.iter().zip(channels).enumerate() {
        ids[i] = writer
            .add_channel(schema, topic, encoding, &BTreeMap::new())
            .map_err(RegisterError::Mcap)?;
    }
    Ok(ids)
}

fn foxglove_schema<T: Encode>(
    writer: &mut mcap::Writer<impl io::Write + io::Seek>,
    topic: &'static str,
) -> Result<u16, RegisterError> {
    let schema = T::get_schema().ok_or(RegisterError::NoSchema(topic))?;
    writer
        .add_schema(&schema.name, &schema.encoding, &schema.data)
        .map_err(RegisterError::Mcap)
}

/// A JSON Schema of an object whose fields are all numbers but `string_field`.
fn json_schema(title: &str, fields: &[(&str, &str)], string_field: Option<&str>) -> Vec<u8> {
    let properties: serde_json::Map<String, serde_json::Value> = fields
        .iter()
        .map(|(name, description)| {
            let ty = if Some(*name) == string_field {
                "string"
            } else {
                "number"
            };
            (
                (*name).to_string(),
                serde_json::json!({ "type": ty, "description": description }),
            )
        })
        .collect();
    let required: Vec<&str> = fields.iter().map(|(name, _)| *name).collect();
    let schema = serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": properties,
        "required": required,
    });
    schema.to_string().into_bytes()
}

/// The `/power` message; its fields are [`POWER_FIELDS`].
#[derive(Serialize)]
struct PowerMessage {
    t_s: f64,
    load_w: f64,
    fuel_cell_w: f64,
    battery_w: f64,
    capacitor_w: f64,
    unmet_w: f64,
    battery_soc: f64,
    capacitor_soc: f64,
    capacitor_energy_j: f64,
    precharge_target_j: f64,
    predicted_w: f64,
    hydrogen_used_g: f64,
}

/// The `/uav_state` message; its fields are [`UAV_STATE_FIELDS`].
#[derive(Serialize)]
struct UavStateMessage {
    t_s: f64,
    speed_mps: f64,
    climb_rate_mps: f64,
    altitude_m: f64,
    thrust_n: f64,
    commanded_accel_mps2: f64,
    binding: &'static str,
    binding_code: u8,
    wind_east_mps: f64,
    wind_north_mps: f64,
    wind_up_mps: f64,
    wind_speed_mps: f64,
}

fn obstacle_entity(o: &ObstacleState, stamp: Timestamp) -> SceneEntity {
    let h = o.half_extents;
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: WORLD_FRAME.into(),
        id: format!("{}/{}", class_name(o.class), o.id),
        cubes: vec![CubePrimitive {
            pose: Some(pose(o.position, o.rotation)),
            size: Some(vector3([2.0 * h[0], 2.0 * h[1], 2.0 * h[2]])),
            color: Some(color(class_color(o.class))),
        }],
        ..Default::default()
    }
}

fn class_name(class: ObstacleClass) -> &'static str {
    match class {
        ObstacleClass::Building => "building",
        ObstacleClass::Vehicle => "vehicle",
        ObstacleClass::FallingObject => "falling_object",
        ObstacleClass::Uav => "uav_other",
    }
}

fn class_color(class: ObstacleClass) -> [f64; 4] {
    match class {
        ObstacleClass::Building => [0.62, 0.62, 0.68, 0.6],
        ObstacleClass::Vehicle => [0.2, 0.45, 0.95, 1.0],
        ObstacleClass::FallingObject => [1.0, 0.55, 0.1, 1.0],
        ObstacleClass::Uav => [0.75, 0.3, 0.9, 1.0],
    }
}

fn timestamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / NS_PER_S).unwrap_or(u32::MAX);
    Timestamp::new_checked(sec, (ns % NS_PER_S) as u32).unwrap_or(Timestamp::MAX)
}

fn vector3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

fn quaternion(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

fn pose(position: [f64; 3], rotation: [f64; 4]) -> Pose {
    Pose {
        position: Some(vector3(position)),
        orientation: Some(quaternion(rotation)),
    }
}

fn color(c: [f64; 4]) -> Color {
    Color {
        r: c[0],
        g: c[1],
        b: c[2],
        a: c[3],
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Reads every message of an MCAP file with the chunk, data-section and summary-section
/// CRCs checked, counts messages per topic and checks the counts and time range against
/// the file's statistics record and every JSON message parses as an object.
///
/// # Errors
/// [`McapLogError::Io`] when the file cannot be read, [`McapLogError::Read`] on a bad
/// file (magic, CRC, truncation, records), [`McapLogError::Inconsistent`] when it reads
/// but disagrees with its own statistics or holds a bad JSON message.
pub fn verify_mcap(path: impl AsRef<Path>) -> Result<McapSummary, McapLogError> {
    let path = path.as_ref();
    let io_err = |action, source| McapLogError::Io {
        action,
        path: path.to_path_buf(),
        source,
    };
    let read_err = |source| McapLogError::Read {
        path: path.to_path_buf(),
        source,
    };
    let inconsistent = |reason: String| McapLogError::Inconsistent {
        path: path.to_path_buf(),
        reason,
    };
    let mut file = File::open(path).map_err(|e| io_err("opening", e))?;
    let bytes = file
        .metadata()
        .map_err(|e| io_err("reading the size of", e))?
        .len();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );

    // Channel id -> (topic, message encoding); schema id -> name.
    let mut channels: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut schema_per_topic = BTreeMap::new();
    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let mut range: Option<(u64, u64)> = None;
    let mut statistics = None;
    let mut chunk_count = 0usize;

    while let Some(event) = reader.next_event() {
        match event.map_err(read_err)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = file
                    .read(reader.insert(need))
                    .map_err(|e| io_err("reading", e))?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                match mcap::parse_record(opcode, data).map_err(read_err)? {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(c) => {
                        let schema = if c.schema_id == 0 {
                            String::new()
                        } else {
                            schemas.get(&c.schema_id).cloned().ok_or_else(|| {
                                inconsistent(format!(
                                    "channel {} refers to unknown schema {}",
                                    c.topic, c.schema_id
                                ))
                            })?
                        };
                        schema_per_topic.insert(c.topic.clone(), schema);
                        counts.entry(c.id).or_insert(0);
                        channels.insert(c.id, (c.topic, c.message_encoding));
                    }
                    Record::Message { header, data } => {
                        let (topic, encoding) =
                            channels.get(&header.channel_id).ok_or_else(|| {
                                inconsistent(format!(
                                    "message on unknown channel {}",
                                    header.channel_id
                                ))
                            })?;
                        if encoding == "json" {
                            let value: serde_json::Value = serde_json::from_slice(&data)
                                .map_err(|e| inconsistent(format!("{topic}: bad JSON: {e}")))?;
                            if !value.is_object() {
                                return Err(inconsistent(format!(
                                    "{topic}: JSON message is not an object"
                                )));
                            }
                        }
                        *counts.entry(header.channel_id).or_insert(0) += 1;
                        let t = header.log_time;
                        range = Some(range.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
                    }
                    Record::Statistics(s) => statistics = Some(s),
                    Record::ChunkIndex(_) => chunk_count += 1,
                    _ => {}
                }
            }
        }
    }

    let stats = statistics
        .ok_or_else(|| inconsistent("no statistics record in the summary section".into()))?;
    let total: u64 = counts.values().sum();
    if stats.message_count != total {
        return Err(inconsistent(format!(
            "statistics count {} messages, the file holds {total}",
            stats.message_count
        )));
    }
    for (id, n) in &counts {
        let listed = stats.channel_message_counts.get(id).copied().unwrap_or(0);
        if listed != *n {
            return Err(inconsistent(format!(
                "statistics count {listed} messages on channel {id}, the file holds {n}"
            )));
        }
    }
    if let Some((a, b)) = range
        && (stats.message_start_time, stats.message_end_time) != (a, b)
    {
        return Err(inconsistent(format!(
            "statistics time range {}..{} ns, messages span {a}..{b} ns",
            stats.message_start_time, stats.message_end_time
        )));
    }
    if stats.chunk_count as usize != chunk_count {
        return Err(inconsistent(format!(
            "statistics count {} chunks, the summary indexes {chunk_count}",
            stats.chunk_count
        )));
    }

    let mut messages_per_topic = BTreeMap::new();
    for (id, n) in counts {
        if let Some((topic, _)) = channels.get(&id) {
            *messages_per_topic.entry(topic.clone()).or_insert(0) += n;
        }
    }
    Ok(McapSummary {
        bytes,
        messages_per_topic,
        schema_per_topic,
        time_range_ns: range,
        chunk_count,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_messages_carry_exactly_the_schema_fields() {
        let power = serde_json::to_value(PowerMessage {
            t_s: 0.0,
            load_w: 1.0,
            fuel_cell_w: 2.0,
            battery_w: 3.0,
            capacitor_w: 4.0,
            unmet_w: 5.0,
            battery_soc: 0.5,
            capacitor_soc: 0.6,
            capacitor_energy_j: 7.0,
            precharge_target_j: 8.0,
            predicted_w: 9.0,
            hydrogen_used_g: 0.1,
        })
        .unwrap();
        let keys: BTreeSet<&str> = power
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let fields: BTreeSet<&str> = POWER_FIELDS.iter().map(|(n, _)| *n).collect();
        assert_eq!(keys, fields);

        let state = serde_json::to_value(UavStateMessage {
            t_s: 0.0,
            speed_mps: 1.0,
            climb_rate_mps: 0.0,
            altitude_m: 10.0,
            thrust_n: 9.0,
            commanded_accel_mps2: 0.0,
            binding: "none",
            binding_code: 0,
            wind_east_mps: 0.0,
            wind_north_mps: 0.0,
            wind_up_mps: 0.0,
            wind_speed_mps: 0.0,
        })
        .unwrap();
        let keys: BTreeSet<&str> = state
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let fields: BTreeSet<&str> = UAV_STATE_FIELDS.iter().map(|(n, _)| *n).collect();
        assert_eq!(keys, fields);
    }

    #[test]
    fn json_schema_lists_every_field_with_its_type() {
        let schema: serde_json::Value = serde_json::from_slice(&json_schema(
            "aeps.UavState",
            &UAV_STATE_FIELDS,
            Some("binding"),
        ))
        .unwrap();
        let props = schema["properties"].as_object().unwrap();
        assert_eq!(props.len(), UAV_STATE_FIELDS.len());
        assert_eq!(props["binding"]["type"], "string");
        assert_eq!(props["thrust_n"]["type"], "number");
        assert_eq!(schema["type"], "object");
    }

    #[test]
    fn partial_file_is_hidden_next_to_the_final_one() {
        let p = partial_path_for(Path::new("run/missions/m_0001.mcap")).unwrap();
        assert_eq!(p, Path::new("run/missions/.m_0001.mcap.partial"));
        assert!(matches!(
            partial_path_for(Path::new("/")),
            Err(McapLogError::InvalidPath(_))
        ));
    }

    #[test]
    fn timestamps_split_seconds_and_nanoseconds() {
        let t = timestamp(12_345_678_901);
        assert_eq!((t.sec(), t.nsec()), (12, 345_678_901));
    }

    #[test]
    fn options_are_checked() {
        assert!(McapLogOptions::default().check().is_ok());
        let bad = McapLogOptions {
            uav_size_m: [0.3, 0.0, 0.1],
            ..McapLogOptions::default()
        };
        assert!(matches!(
            bad.check(),
            Err(McapLogError::InvalidOption {
                field: "uav_size_m",
                ..
            })
        ));
    }
}
