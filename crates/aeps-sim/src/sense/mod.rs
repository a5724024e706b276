//! Sensing: the 3D lidar ([`lidar`]) scans the world, the tracker ([`tracker`]) turns
//! its points into obstacle tracks. The planner learns of obstacles only through these.
pub mod lidar;
pub mod perception;
pub mod tracker;
