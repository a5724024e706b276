//! Planner misses (issue "Avoidance", item 4): the `planner_miss` flag is 1 for a
//! collision with an obstacle tracked long before that the flown plan was predicted
//! clear of, and 0 when the obstacle was never seen in time; and, one canonical
//! encounter per class of miss (falling object, crossing UAV, head-on UAV, parked
//! object overhead, a UAV alongside the route while another crosses it), the avoiding cases (normal and AEPS) do not collide. Each
//! encounter is first shown to be a real conflict: the passive case, which never
//! avoids, collides. An encounter today's planner fails is `#[ignore]`d with the
//! reason, until it is fixed.
//!
//! The encounters are scripted in an empty community (no buildings, no generated
//! obstacles, no wind) with [`Mission::world_mut`]: the obstacle is added where and
//! when the UAV's own patrol plan says it will be, so every case meets the same
//! obstacle at the same place (each case then flies it its own way).

use aeps_core::Vec3;
use aeps_sim::mission::{Case, Mission, MissionResult, MissionSpec, Outcome};
use aeps_sim::scenario::{Scenario, parse_scenario};
use aeps_sim::telemetry::NullObserver;
use aeps_sim::world::ObstacleClass;

/// An empty community along a 150 m route at 12 m, no wind; `world` and `lidar` are
/// extra lines of those tables.
fn scenario(world: &str, lidar: &str) -> Scenario {
    let src = format!(
        r#"
name = "planner-misses"
master_seed = 7
[route]
length_m = 150.0
altitude_m = 12.0
[world]
buildings_per_block = 0
vehicle_count = 0
uav_count = 0
{world}
[lidar]
{lidar}
[wind]
mean_mps = [0.0, 0.0, 0.0]
turbulence_sigma_mps = 0.0
[simulation]
time_limit_s = 60.0
"#
    );
    parse_scenario(&src, "planner-misses.toml").expect("valid")
}

/// A scripted obstacle, at constant velocity through the meeting point `p` on the
/// route, at the time the patrol plan reaches it. (Only movers: a falling object added
/// after the world has stepped trips an assertion in rapier's island manager, so the
/// falling objects are the world's own, parked and released by its rule.)
#[derive(Clone, Copy)]
enum Script {
    /// Another UAV crossing the route at `p` at `speed`, from `side`.
    Crossing { speed: f64 },
    /// Another UAV flying down the route towards the UAV at `speed`.
    HeadOn { speed: f64 },
    /// A box of `half` half extents flying down the route at `speed`.
    Oncoming {
        class: ObstacleClass,
        half: [f64; 3],
        speed: f64,
    },
    /// Another UAV flying alongside the route, `offset_m` to the side and `up_m`
    /// above patrol height, the same way at `speed`, level with the UAV at the meeting
    /// point; and a second UAV crossing the route there from the other side at
    /// `cross_speed`, which the UAV must avoid (the planner misses of the normal case
    /// on high.toml: master seed 2022, trial 192; seed 7, trial 17).
    AlongsideAndCrossing {
        offset_m: f64,
        up_m: f64,
        speed: f64,
        cross_speed: f64,
    },
}

const OTHER_UAV: [f64; 3] = [0.3, 0.3, 0.125];
/// When the script reads the patrol plan (s): the UAV is at cruise by then.
const SCRIPT_AT_S: f64 = 3.0;
/// How far ahead on the plan the meeting point is (s).
const MEET_AHEAD_S: f64 = 7.0;

/// Fly `case` of trial 0 of `sc` with the obstacle of `script`.
fn fly(sc: &Scenario, case: Case, script: Script) -> MissionResult {
    let mut m = Mission::new(MissionSpec::new(sc, case, 0)).expect("builds");
    let mut obs = NullObserver;
    while m.time_s() < SCRIPT_AT_S {
        assert!(m.step(&mut obs).expect("steps").is_none(), "ended early");
    }
    let knots = m.plan().expect("a plan").knots.clone();
    let k = (MEET_AHEAD_S / (knots[1].t_s - knots[0].t_s)).round() as usize;
    let p = knots[k].position;
    let tan = (knots[k + 1].position - knots[k - 1].position)
        .normalized()
        .expect("moving");
    // The route is straight from here to the meeting point.
    for kn in &knots[..=k] {
        let off = kn.position - p;
        let across = off - tan * off.dot(tan);
        assert!(across.norm() < 0.5, "the route turns before the meeting");
    }
    let side = Vec3::new(-tan.y, tan.x, 0.0);
    // Where the obstacle must start now to be at `p` when the UAV is.
    let now = m.time_s();
    let travel = |speed: f64| speed * (knots[k].t_s - now);
    if let Script::AlongsideAndCrossing {
        offset_m,
        up_m,
        speed,
        cross_speed,
    } = script
    {
        // Level with the UAV at the meeting point: it started from `p` minus its own
        // travel, ahead of the UAV if slower.
        let along = p + side * offset_m + Vec3::new(0.0, 0.0, up_m) - tan * travel(speed);
        m.world_mut()
            .insert_box(
                ObstacleClass::Uav,
                along.to_array(),
                OTHER_UAV,
                (tan * speed).to_array(),
            )
            .expect("inserted");
        let cross = p - side * travel(cross_speed);
        m.world_mut()
            .insert_box(
                ObstacleClass::Uav,
                cross.to_array(),
                OTHER_UAV,
                (side * cross_speed).to_array(),
            )
            .expect("inserted");
        while m.step(&mut obs).expect("steps").is_none() {}
        return m.finish();
    }
    let (class, at, half, vel) = match script {
        Script::Crossing { speed } => (
            ObstacleClass::Uav,
            p + side * travel(speed),
            OTHER_UAV,
            side * -speed,
        ),
        Script::HeadOn { speed } => (
            ObstacleClass::Uav,
            p + tan * travel(speed),
            OTHER_UAV,
            tan * -speed,
        ),
        Script::Oncoming { class, half, speed } => {
            (class, p + tan * travel(speed), half, tan * -speed)
        }
        Script::AlongsideAndCrossing { .. } => unreachable!("flown above"),
    };
    m.world_mut()
        .insert_box(class, at.to_array(), half, vel.to_array())
        .expect("inserted");
    while m.step(&mut obs).expect("steps").is_none() {}
    m.finish()
}

fn line(case: Case, r: &MissionResult) -> String {
    let first = r.decisions.first().map_or(String::new(), |d| {
        format!(
            "; first decision at {:.2} s, its track first seen at {:.2} s",
            d.decision.t_s, d.first_tracked_s
        )
    });
    let hit: String = r
        .encounter_records
        .iter()
        .filter(|e| e.collided)
        .map(|e| {
            format!(
                "; hit obstacle {} (first tracked {:.2} s)",
                e.obstacle, e.first_tracked_s
            )
        })
        .collect();
    format!(
        "{case}: {} {} (planner_miss {} {:?}, warning {:.2} s; safety to dynamic obstacles {:.2} m, {} avoidances, {} safe stops{first}{hit})",
        r.outcome.name(),
        r.detail,
        r.planner_miss,
        r.planner_miss_class,
        r.miss_warning_s,
        r.safety_dynamic_m,
        r.avoidances,
        r.safe_stops
    )
}

/// The passive case collides (the encounter is a real conflict); then each avoiding
/// case must neither collide nor be a planner miss.
fn avoiding_cases_keep_clear(run: &dyn Fn(Case) -> MissionResult) {
    let passive = run(Case::Passive);
    println!("{}", line(Case::Passive, &passive));
    assert_eq!(
        passive.outcome,
        Outcome::Collision,
        "not a conflict: {}",
        line(Case::Passive, &passive)
    );
    let mut failed = Vec::new();
    for case in [Case::Normal, Case::AEPS] {
        let r = run(case);
        println!("{}", line(case, &r));
        if r.outcome == Outcome::Collision || r.planner_miss != 0 {
            failed.push(line(case, &r));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

/// [`avoiding_cases_keep_clear`] for a scripted encounter.
fn scripted_keep_clear(script: Script) {
    let sc = scenario("falling_object_count = 0", "");
    avoiding_cases_keep_clear(&|case| fly(&sc, case, script));
}

/// [`avoiding_cases_keep_clear`] for one falling object generated by the world with
/// its own release rule: parked `height_m` above the route (within 0.5 m of it),
/// released when a UAV comes within `release_m` of the point below it.
fn generated_keep_clear(height_m: f64, release_m: f64) {
    generated_keep_clear_with(height_m, release_m, "");
}

/// [`generated_keep_clear`] with `lidar` as the `[lidar]` table's lines.
fn generated_keep_clear_with(height_m: f64, release_m: f64, lidar: &str) {
    let sc = scenario(
        &format!(
            "falling_object_count = 1\n\
             falling_object_height_above_route_min_m = {height_m}\n\
             falling_object_height_above_route_max_m = {height_m}\n\
             falling_object_lateral_offset_max_m = 0.5\n\
             release_distance_min_m = {release_m}\n\
             release_distance_max_m = {release_m}"
        ),
        lidar,
    );
    avoiding_cases_keep_clear(&|case| {
        Mission::run(&MissionSpec::new(&sc, case, 0), &mut NullObserver).expect("flies")
    });
}

#[test]
fn the_flag_is_set_for_an_obstacle_tracked_long_before() {
    // A 2 m box coming down the route at 1 m/s, in view from 60 m: the passive case
    // plans patrols through it (it never judges a track a threat) and hits it.
    let sc = scenario("falling_object_count = 0", "");
    let box_ = Script::Oncoming {
        class: ObstacleClass::Vehicle,
        half: [1.0, 1.0, 1.0],
        speed: 1.0,
    };
    let r = fly(&sc, Case::Passive, box_);
    println!("{}", line(Case::Passive, &r));
    assert_eq!(r.outcome, Outcome::Collision, "{}", line(Case::Passive, &r));
    assert_eq!(r.planner_miss, 1, "{}", line(Case::Passive, &r));
    assert_eq!(r.planner_miss_class, "vehicle");
    assert!(r.miss_warning_s >= 2.0, "{}", r.miss_warning_s);
    // The avoiding cases see the same box in time and keep clear of it.
    for case in [Case::Normal, Case::AEPS] {
        let r = fly(&sc, case, box_);
        assert_eq!(r.outcome, Outcome::Success, "{}", line(case, &r));
        assert_eq!(r.planner_miss, 0);
        assert!(r.miss_warning_s.is_nan() && r.planner_miss_class.is_empty());
    }
}

#[test]
fn the_flag_is_clear_for_an_obstacle_not_seen_in_time() {
    // The same box with a 1.5 m lidar: the collision comes less than 2 s after its
    // first track (if it is tracked at all), so it is no planner miss.
    let sc = scenario("falling_object_count = 0", "range_m = 1.5");
    let r = fly(
        &sc,
        Case::Passive,
        Script::Oncoming {
            class: ObstacleClass::Vehicle,
            half: [1.0, 1.0, 1.0],
            speed: 1.0,
        },
    );
    println!("{}", line(Case::Passive, &r));
    assert_eq!(r.outcome, Outcome::Collision, "{}", line(Case::Passive, &r));
    assert_eq!(r.planner_miss, 0, "{}", line(Case::Passive, &r));
    assert!(r.planner_miss_class.is_empty() && r.miss_warning_s.is_nan());
}

#[test]
#[ignore = "planner miss (flagged: planner_miss 1), from the sensor's geometry: tracked while parked from 4.7 s before (ignored under parked_object_policy = ignore), at its release 10 m up and 7 m ahead it is 55 deg above the horizon, over the dome lidar's 52 deg top, so its track is lost as it falls and it is seen again 0.04 s before the impact; every case hits it with 0 avoidances (an upward-looking detector, or the hazard policy, would see it)"]
fn falling_object() {
    // Parked 10 m up, dropped when the UAV is 7 m from the point below it: about the
    // 1.4 s it takes to fall. The shipped scenarios' dome lidar (-7..52 deg) sees it
    // parked overhead and falling.
    generated_keep_clear_with(10.0, 7.0, "preset = \"livox-mid360\"");
}

#[test]
fn falling_object_with_an_upward_lidar() {
    // The canonical falling-object miss above, with the upward-looking detector beside
    // the dome lidar (`[upward_lidar]`, a Livox Mid-70 looking up: 54.8..90 deg): it
    // keeps the object in view as it falls.
    generated_keep_clear_with(
        10.0,
        7.0,
        "preset = \"livox-mid360\"\n[upward_lidar]\npreset = \"livox-mid70-up\"\nchannels = 10",
    );
}

#[test]
#[ignore = "sensor limit, not a planner miss: every case hits it and none avoids (parked 10 m up, above the spinning lidar's +15 deg view, dropped 1.4 s ahead, seen only as it falls into the band); the flag stays 0"]
fn falling_object_above_a_spinning_lidar() {
    // The same object under a spinning lidar's -15..15 deg (+15 deg reaches 10 m above
    // only from 37 m, where a 0.8 m object returns too few points).
    generated_keep_clear_with(10.0, 7.0, "preset = \"velodyne-vlp16\"");
}

#[test]
fn crossing_uav() {
    scripted_keep_clear(Script::Crossing { speed: 6.0 });
}

#[test]
fn head_on_uav() {
    scripted_keep_clear(Script::HeadOn { speed: 4.0 });
}

#[test]
fn parked_object_overhead() {
    // Parked 4 m up, in view (and tracked, as a static track) from about 15 m, dropped
    // when the UAV is 4.5 m from the point below it: the 0.9 s it takes to fall.
    generated_keep_clear(4.0, 4.5);
}

#[test]
#[ignore = "planner fault, reproduced: the normal case hits the UAV flying alongside (obstacle 0, tracked from 3.1 s) at 10.25 s, after avoiding the crossing one (3 avoidances, then a safe stop); AEPS keeps 2.9 m clear. Not flagged planner_miss here (the plan flown at the impact, after the safe stop, was not predicted clear), unlike the two high.toml misses it stands for (seed 2022 trial 192, seed 7 trial 17), where the flag is 1; with the alongside UAV 1.3-1.8 m aside, instead of 2.2, normal passes it 0.2-0.9 m clear"]
fn alongside_uav_and_a_crossing_one() {
    scripted_keep_clear(Script::AlongsideAndCrossing {
        offset_m: 2.2,
        up_m: 0.9,
        speed: 4.6,
        cross_speed: 6.0,
    });
}
