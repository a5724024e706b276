//! Seeds: the one tree every random draw of a mission comes from.
//!
//! ```text
//! master seed ──trial i──> trial seed ──stage──> stage seed ──(stream, key)──> draw
//!   Seeds                   TrialSeeds   Route     route seed   RouteTurns, 0
//!                                        World     world seed   Buildings | Vehicles | FallingObjects | OtherUavs, entity index
//!                                        Wind      wind seed    (the wind field's own generator)
//!                                        Lidar     lidar seed   LidarRange (scan, ray) | LidarAzimuth (scan)
//! ```
//!
//! Every node is a pure function of its parent and its [`Stream`], never of a thread
//! or of how many draws came before, so the normal and the AEPS case of a trial fly
//! the same world, meet the same gusts and see the same sensor noise. The summary's
//! paired bootstrap takes its seeds from the same tree ([`Seeds::bootstrap`]).
//!
//! The draws themselves (hashes, uniform and normal values, per-entity generators)
//! are in [`noise`].

pub mod noise;

use noise::{hash4, splitmix64};

/// Every random stream of a trial, in one namespace. The first four are the stages a
/// trial seed branches into ([`TrialSeeds::stage`]); the others key draws inside
/// their stage's seed ([`Stream::stage`] names it), with the [`noise`] functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stream {
    /// The patrol route (stage).
    Route,
    /// The world's entities (stage).
    World,
    /// The wind field (stage).
    Wind,
    /// Lidar noise (stage).
    Lidar,
    /// The route's turns at intersections (in [`Stream::Route`]).
    RouteTurns,
    /// Building lots, keyed by block-major lot index (in [`Stream::World`]).
    Buildings,
    /// Vehicles, keyed by vehicle index (in [`Stream::World`]).
    Vehicles,
    /// Falling objects, keyed by object index (in [`Stream::World`]).
    FallingObjects,
    /// Other UAVs, keyed by UAV index (in [`Stream::World`]).
    OtherUavs,
    /// Lidar range noise, keyed by scan index and ray index (in [`Stream::Lidar`]).
    LidarRange,
    /// Lidar start azimuth of each revolution, keyed by scan index (in [`Stream::Lidar`]).
    LidarAzimuth,
    /// The upward lidar's noise (stage; `[upward_lidar]`): its range noise and start
    /// azimuths are keyed as the lidar's, under this stage's seed.
    UpwardLidar,
}

impl Stream {
    /// The stream's id in the hash key. The values are those the engine has always
    /// used, so results do not depend on this module's layout.
    #[must_use]
    pub const fn id(self) -> u64 {
        match self {
            Self::Route => 1,
            Self::World => 2,
            Self::Wind => 3,
            Self::Lidar => 4,
            Self::RouteTurns => 0x524f_5554,
            Self::Buildings => 0x4255_494c,
            Self::Vehicles => 0x5645_4849,
            Self::FallingObjects => 0x4641_4c4c,
            Self::OtherUavs => 0x5541_5653,
            Self::LidarRange => 0x4c49_4441,
            Self::LidarAzimuth => 0x4c41_5a49,
            Self::UpwardLidar => 0x5550_4c49,
        }
    }
    /// The stage whose seed this stream's draws are keyed in (a stage is its own).
    #[must_use]
    pub const fn stage(self) -> Stream {
        match self {
            Self::Route | Self::RouteTurns => Self::Route,
            Self::World
            | Self::Buildings
            | Self::Vehicles
            | Self::FallingObjects
            | Self::OtherUavs => Self::World,
            Self::Wind => Self::Wind,
            Self::Lidar | Self::LidarRange | Self::LidarAzimuth => Self::Lidar,
            Self::UpwardLidar => Self::UpwardLidar,
        }
    }
    /// True for the stages a trial seed branches into (the first four, and the
    /// upward lidar's).
    #[must_use]
    pub const fn is_stage(self) -> bool {
        self.stage().id() == self.id()
    }
}

/// The root of the tree: a run's master seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Seeds {
    master: u64,
}

impl Seeds {
    /// The tree of a master seed.
    #[must_use]
    pub const fn new(master_seed: u64) -> Self {
        Seeds {
            master: master_seed,
        }
    }
    /// The master seed.
    #[must_use]
    pub const fn master(&self) -> u64 {
        self.master
    }
    /// The seeds of trial `trial`.
    #[must_use]
    pub const fn trial(&self, trial: u64) -> TrialSeeds {
        TrialSeeds {
            trial,
            seed: splitmix64(self.master ^ splitmix64(trial.wrapping_add(0x5eed))),
        }
    }
    /// The seed of the paired bootstrap of the summary's metric number `index` (the
    /// summary's intervals are reproducible for a master seed).
    #[must_use]
    pub const fn bootstrap(&self, index: u64) -> u64 {
        self.master ^ (0xb007 + index)
    }
}

/// The seeds of one trial: the trial seed and the stages it branches into.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TrialSeeds {
    trial: u64,
    seed: u64,
}

impl TrialSeeds {
    /// The trial index.
    #[must_use]
    pub const fn trial(&self) -> u64 {
        self.trial
    }
    /// The trial seed (trials.csv's `seed` column).
    #[must_use]
    pub const fn seed(&self) -> u64 {
        self.seed
    }
    /// The seed of a stage (`stream.stage()`, so a stream inside a stage gives its
    /// stage's seed, in which its draws are keyed).
    #[must_use]
    pub const fn stage(&self, stream: Stream) -> u64 {
        hash4(self.seed, stream.stage().id(), 0, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_the_engines_own() {
        // The trial seed and stage hashes that every shipped result was made with.
        let t = Seeds::new(1).trial(0);
        assert_eq!(
            t.seed(),
            splitmix64(1 ^ splitmix64(0x5eed)),
            "trial seed recipe"
        );
        assert_eq!(t.stage(Stream::World), hash4(t.seed(), 2, 0, 0));
        assert_eq!(t.stage(Stream::Vehicles), t.stage(Stream::World));
        assert_eq!(Seeds::new(7).bootstrap(3), 7 ^ 0xb00a);
    }

    #[test]
    fn ids_are_distinct_and_stages_are_stages() {
        let all = [
            Stream::Route,
            Stream::World,
            Stream::Wind,
            Stream::Lidar,
            Stream::RouteTurns,
            Stream::Buildings,
            Stream::Vehicles,
            Stream::FallingObjects,
            Stream::OtherUavs,
            Stream::LidarRange,
            Stream::LidarAzimuth,
            Stream::UpwardLidar,
        ];
        for (i, a) in all.iter().enumerate() {
            assert_eq!(a.is_stage(), i < 4 || *a == Stream::UpwardLidar, "{a:?}");
            assert!(a.stage().is_stage());
            for b in &all[i + 1..] {
                assert_ne!(a.id(), b.id(), "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn trials_and_masters_differ() {
        let s = Seeds::new(5);
        assert_ne!(s.trial(0).seed(), s.trial(1).seed());
        assert_ne!(s.trial(0).seed(), Seeds::new(6).trial(0).seed());
        assert_eq!(s.trial(3), Seeds::new(5).trial(3), "pure");
    }
}
