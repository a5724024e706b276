//! The integration tests of aeps-sim, one module per file beside this one, built as
//! one test binary: one link of the dependencies instead of one per file, so
//! `cargo test --workspace` builds in a fraction of the time (the Speed issue, item
//! 3). Run one file's tests with `cargo test -p aeps-sim --test integration NAME::`.

mod avoidance_replans;
mod canonical_encounter;
mod common;
mod encounters_on_route;
mod ladder_cases;
mod lidar_fast_caster;
mod lidar_geometry;
mod lidar_presets;
mod mission_determinism;
mod module_flow;
mod plan_feasibility;
mod planner_misses;
mod planner_version;
mod power_limited_dynamics;
mod safe_stop;
mod scenario_errors;
mod smoother_constraints;
mod smoother_feasibility;
mod smoother_min_jerk_quintic;
mod smoother_unconstrained_closed_form;
mod tracker_classes;
mod tracker_velocity;
mod world_clearance;
mod world_determinism;
mod world_encounters;
mod world_free_fall;
