//! Perception: the lidar scan, the tracker update and the moving tracks the planner
//! is given, as one stage of the mission step ([`Perception::sense`]). The planner
//! learns of obstacles only through [`ObstacleTrack`]s, never from ground truth.

use crate::Error;
use crate::sense::lidar::{Lidar, LidarConfig};
use crate::sense::tracker::{TrackClass, Tracker, TrackerConfig};
use crate::world::World;
use aeps_core::{G, Vec3};
use serde::{Deserialize, Serialize};

/// How the planner predicts a track, from the tracker's class ([`TrackClass`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThreatClass {
    /// Falling: ballistic (gravity), down to the ground.
    Falling,
    /// A vehicle on the ground: constant horizontal velocity at its height.
    Vehicle,
    /// Another UAV: constant velocity.
    Uav,
    /// A parked object overhead, handed over only under
    /// `planner.parked_object_policy = "hazard"`: ballistic from rest as if released
    /// now (the worst case: the column below it).
    Parked,
}

impl ThreatClass {
    /// The name in logs and CSV files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ThreatClass::Falling => "falling",
            ThreatClass::Vehicle => "vehicle",
            ThreatClass::Uav => "uav",
            ThreatClass::Parked => "parked",
        }
    }
}

/// What the planner does with a tracked object that does not move (slower than
/// `planner.static_speed_mps`) and is not on the ground.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParkedObjectPolicy {
    /// Not a threat until it moves (as before this policy existed).
    #[default]
    Ignore,
    /// A hazard: the planner avoids the column below it as if it fell now. Every
    /// parked object in this generated world does fall when the UAV comes near, so
    /// this policy exploits how the world is generated; report it beside `ignore`.
    Hazard,
}

/// What the planner knows of an obstacle: a lidar track, never ground truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleTrack {
    /// Track id.
    pub id: u64,
    /// Centre (m).
    pub position: Vec3,
    /// Estimated velocity (m/s).
    pub velocity: Vec3,
    /// Half extents of its box (m).
    pub half_extents: Vec3,
    /// How it is predicted (the tracker's class; `Parked` under the hazard policy).
    pub class: ThreatClass,
}

impl ObstacleTrack {
    /// Predicted centre after `dt_s`, per class: ballistic for falling (and parked,
    /// from rest), constant horizontal velocity for vehicles, constant velocity for
    /// UAVs; never below the ground.
    #[must_use]
    pub fn predict(&self, dt_s: f64) -> Vec3 {
        let mut p = match self.class {
            ThreatClass::Falling => {
                let mut p = self.position + self.velocity * dt_s;
                p.z -= 0.5 * G * dt_s * dt_s;
                p
            }
            ThreatClass::Parked => {
                let mut p = self.position;
                p.z -= 0.5 * G * dt_s * dt_s;
                p
            }
            ThreatClass::Vehicle => {
                let mut v = self.velocity;
                v.z = 0.0;
                self.position + v * dt_s
            }
            ThreatClass::Uav => self.position + self.velocity * dt_s,
        };
        p.z = p.z.max(self.half_extents.z);
        p
    }
    /// Radius of a sphere around its box (m).
    #[must_use]
    pub fn radius_m(&self) -> f64 {
        self.half_extents.norm()
    }
}

/// The sensing stage of a mission: lidar, tracker and the moving tracks.
pub struct Perception {
    lidar: Lidar,
    /// The upward-looking lidar (`[upward_lidar]`) and its noise seed.
    upward: Option<(Lidar, u64)>,
    /// Both lidars' points of the last scan (the lidar's, then the upward one's).
    points: Vec<[f64; 3]>,
    tracker: Tracker,
    seed: u64,
    static_speed_mps: f64,
    parked: ParkedObjectPolicy,
    tracks: Vec<ObstacleTrack>,
    known_moving: Vec<u32>,
    /// When each track id was first seen (s).
    first_seen: std::collections::BTreeMap<u32, f64>,
}

impl Perception {
    /// A lidar of `lidar` and a tracker of `tracker`, with range noise keyed by
    /// `seed` (the trial's lidar stage seed); tracks slower than `static_speed_mps`
    /// are static and not handed to the planner, except, under
    /// [`ParkedObjectPolicy::Hazard`], those above the ground (as `Parked`).
    ///
    /// # Errors
    ///
    /// [`Error::Config`] if either configuration does not validate.
    pub fn new(
        lidar: LidarConfig,
        tracker: TrackerConfig,
        seed: u64,
        static_speed_mps: f64,
        parked: ParkedObjectPolicy,
    ) -> Result<Self, Error> {
        Ok(Perception {
            lidar: Lidar::new(lidar)?,
            upward: None,
            points: Vec::new(),
            tracker: Tracker::new(tracker)?,
            seed,
            static_speed_mps,
            parked,
            tracks: Vec::new(),
            known_moving: Vec::new(),
            first_seen: std::collections::BTreeMap::new(),
        })
    }

    /// The same with an upward-looking lidar of `config` beside the lidar (range noise
    /// and start azimuths keyed by `seed`, the trial's upward-lidar stage seed): it
    /// scans with the lidar, from the same position, and its points join the lidar's
    /// before tracking.
    ///
    /// # Errors
    ///
    /// [`Error::Config`] if `config` does not validate.
    pub fn with_upward_lidar(mut self, config: LidarConfig, seed: u64) -> Result<Self, Error> {
        config.validate_as("upward_lidar")?;
        self.upward = Some((Lidar::new(config)?, seed));
        Ok(self)
    }

    /// Scan number `scan_index` of `world` from `position` (heading along the
    /// horizontal velocity when it is above 0.5 m/s, else east), update the tracker
    /// and the moving tracks. Returns true when a track is moving for the first time
    /// (a new threat: the mission replans at once).
    ///
    /// # Errors
    ///
    /// As [`Tracker::update_seen_from`].
    pub fn sense(
        &mut self,
        world: &World,
        t_s: f64,
        scan_index: u64,
        position: Vec3,
        velocity: Vec3,
    ) -> Result<bool, Error> {
        let yaw = if velocity.horizontal_norm() > 0.5 {
            velocity.y.atan2(velocity.x)
        } else {
            0.0
        };
        self.lidar
            .scan(world, position.to_array(), yaw, scan_index, self.seed);
        let points = match &mut self.upward {
            None => self.lidar.points_world(),
            Some((up, seed)) => {
                up.scan(world, position.to_array(), yaw, scan_index, *seed);
                self.points.clear();
                self.points.extend_from_slice(self.lidar.points_world());
                self.points.extend_from_slice(up.points_world());
                &self.points
            }
        };
        self.tracker
            .update_seen_from(t_s, position.to_array(), points)?;
        self.tracks.clear();
        let mut new_threat = false;
        for tr in self.tracker.tracks() {
            self.first_seen.entry(tr.id).or_insert(t_s);
            let vel = Vec3::from_array(tr.velocity);
            let moving = vel.norm() >= self.static_speed_mps;
            let parked_hazard =
                !moving && self.parked == ParkedObjectPolicy::Hazard && tr.class == TrackClass::Uav;
            if tr.hits >= 2 && (moving || parked_hazard) {
                let class = match tr.class {
                    _ if !moving => ThreatClass::Parked,
                    TrackClass::Falling => ThreatClass::Falling,
                    TrackClass::Vehicle => ThreatClass::Vehicle,
                    TrackClass::Uav => ThreatClass::Uav,
                };
                self.tracks.push(ObstacleTrack {
                    id: u64::from(tr.id),
                    position: Vec3::from_array(tr.position),
                    velocity: if moving { vel } else { Vec3::ZERO },
                    half_extents: Vec3::from_array(tr.half_extents),
                    class,
                });
                if !self.known_moving.contains(&tr.id) {
                    self.known_moving.push(tr.id);
                    new_threat = true;
                }
            }
        }
        Ok(new_threat)
    }

    /// When track `id` was first seen (s), if it ever was.
    #[must_use]
    pub fn first_seen_s(&self, id: u64) -> Option<f64> {
        u32::try_from(id)
            .ok()
            .and_then(|id| self.first_seen.get(&id).copied())
    }

    /// The tracker, as the last scan left it: every track, moving or not (read only,
    /// for the mission's metrics).
    #[must_use]
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// The moving tracks after the last scan.
    #[must_use]
    pub fn tracks(&self) -> &[ObstacleTrack] {
        &self.tracks
    }

    /// The last scan's points in the world frame (the lidar's, then the upward
    /// lidar's when there is one).
    #[must_use]
    pub fn points_world(&self) -> &[[f64; 3]] {
        if self.upward.is_some() {
            &self.points
        } else {
            self.lidar.points_world()
        }
    }
}
