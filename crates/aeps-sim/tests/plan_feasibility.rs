//! Every plan handed to the controller is dynamically feasible for the acceleration
//! (the power) its mode was planned with: the mission counts the plans whose knot
//! accelerations exceed the mode's limit, and over seeded missions of both shipped
//! scenarios and both cases that count is zero. Without the planner's governor the
//! patrol plans alone break it at route corners (a polyline corner at 5 m/s asks for
//! about 50 m/s^2), so this test can fail.

use aeps_sim::mission::{Mission, MissionSpec};
use aeps_sim::plan::Case;
use aeps_sim::scenario::load_scenario;
use aeps_sim::telemetry::NullObserver;
use std::path::Path;

#[test]
fn every_plan_respects_its_modes_acceleration_limit() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for name in ["low.toml", "high.toml"] {
        let sc = load_scenario(&dir.join(name)).unwrap();
        for trial in 0..3 {
            for case in [Case::Normal, Case::AEPS] {
                let spec = MissionSpec::new(&sc, case, trial);
                let r = Mission::run(&spec, &mut NullObserver).unwrap();
                println!(
                    "{name} trial {trial} {}: {} replans, {} avoidances, QP {} solved / {} failed \
                     ({} fell back to Clarabel), {} safe stops, {} infeasible",
                    case.name(),
                    r.replans,
                    r.avoidances,
                    r.smoother_solved,
                    r.smoother_failed,
                    r.smoother_fallbacks,
                    r.safe_stops,
                    r.infeasible_plans
                );
                assert!(r.replans > 0);
                // A fallback is one solve, counted once more by its outcome.
                assert!(r.smoother_fallbacks <= r.smoother_solved + r.smoother_failed);
                assert_eq!(
                    r.infeasible_plans,
                    0,
                    "{name} trial {trial} {}: plans over their acceleration limit",
                    case.name()
                );
            }
        }
    }
}
