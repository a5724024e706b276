//! # aeps-sim: the world AEPS missions fly in
//!
//! The modules follow one step of a mission, in order; each uses only itself and the
//! modules before it (`tests/module_flow.rs` keeps it so):
//!
//! 1. [`error`]: the crate's one error type.
//! 2. [`seeds`]: every random draw's seed, from `(master seed, trial, stream)`.
//! 3. [`world`]: the rapier3d community of buildings, vehicles, falling objects and
//!    other UAVs, its patrol route, clearance queries and ray geometry.
//! 4. [`sense`]: the 3D lidar and the tracker, through which alone the planner learns
//!    of obstacles.
//! 5. [`plan`]: threats, avoidance modes, the governor, trajectory sampling and the QP
//!    smoother.
//! 6. [`fly`]: the UAV model and controller, limited by the power the bus delivers.
//! 7. [`scenario`]: scenario files, validated into a typed scenario.
//! 8. [`telemetry`]: the observer a mission reports to (it writes no files).
//! 9. [`mission`]: the stepped mission loop and its result.
//! 10. [`dataset`]: labelled plans for the learned predictors.
pub mod dataset;
pub mod error;
pub mod fly;
pub mod mission;
pub mod plan;
pub mod scenario;
pub mod seeds;
pub mod sense;
pub mod telemetry;
pub mod world;

pub use error::{ConfigError, Error, Result, ScenarioError};
