//! # aeps-sim: the world AEPS missions fly in
//!
//! A rapier3d community of buildings, vehicles, falling objects and other UAVs
//! ([`world`]), a 3D lidar ([`lidar`]) and a tracker ([`tracker`]) through which alone
//! the planner ([`planner`]) learns of obstacles, UAV dynamics limited by the power the
//! bus delivers ([`uav`]), scenario files ([`scenario`]) and the mission loop
//! ([`mission`]). It writes no files: telemetry goes through [`telemetry`].
pub mod dataset;
pub mod lidar;
pub mod mission;
pub mod noise;
pub mod planner;
pub mod route;
pub mod scenario;
pub mod smoother;
pub mod telemetry;
pub mod tracker;
pub mod uav;
pub mod world;
