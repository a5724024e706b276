//! Lidar presets (`lidar.preset`): a device's datasheet sets the field of view, range,
//! rate and noise; a scenario may repeat those fields only with the device's values; a
//! written-out scenario reads back; the dome lidar sees a falling object parked
//! above the route that the spinning one does not, and the upward lidar
//! (`[upward_lidar]`) one overhead that the dome does not.

use aeps_sim::scenario::parse_scenario;
use aeps_sim::sense::lidar::{Lidar, LidarConfig, LidarPreset};
use aeps_sim::world::route::PatrolRoute;
use aeps_sim::world::{ObstacleClass, World, WorldConfig};

fn lidar_of(toml_lidar: &str) -> Result<LidarConfig, String> {
    let src = format!("name = \"x\"\n\n[lidar]\n{toml_lidar}\n");
    parse_scenario(&src, "test.toml")
        .map(|sc| sc.file().lidar.clone())
        .map_err(|e| e.to_string())
}

#[test]
fn a_preset_sets_the_datasheet_fields_and_keeps_the_grid() {
    let c = lidar_of("preset = \"livox-mid360\"\nazimuth_steps = 90").expect("parses");
    assert_eq!(c.preset, LidarPreset::LivoxMid360);
    assert_eq!(
        (
            c.vertical_fov_min_deg,
            c.vertical_fov_max_deg,
            c.range_m,
            c.rate_hz,
            c.range_noise_std_m
        ),
        (-7.0, 52.0, 40.0, 10.0, 0.02)
    );
    assert_eq!((c.channels, c.azimuth_steps), (16, 90));
    let v = lidar_of("preset = \"velodyne-vlp16\"").expect("parses");
    assert_eq!(
        (v.vertical_fov_min_deg, v.vertical_fov_max_deg, v.range_m),
        (-15.0, 15.0, 100.0)
    );
    assert_eq!(v, LidarConfig::from_preset(LidarPreset::VelodyneVlp16));
    // No preset: the defaults, as before presets existed.
    assert_eq!(lidar_of("").expect("parses"), LidarConfig::default());
    for p in LidarPreset::ALL {
        LidarConfig::from_preset(p)
            .validate()
            .expect("every preset validates");
        assert_eq!(p.spec().is_none(), p == LidarPreset::Custom);
    }
}

#[test]
fn a_field_that_disagrees_with_its_preset_is_an_error_naming_both() {
    let e = lidar_of("preset = \"livox-mid360\"\nrange_m = 60.0").expect_err("refused");
    assert!(e.contains("test.toml:"), "{e}");
    assert!(e.contains("range_m = 60"), "{e}");
    assert!(e.contains("livox-mid360"), "{e}");
    assert!(e.contains("preset = \"custom\""), "the fix is named: {e}");
    // Repeating the datasheet's own value is fine.
    lidar_of("preset = \"livox-mid360\"\nrange_m = 40.0").expect("same value accepted");
    // An unknown device names the valid ones.
    let e = lidar_of("preset = \"ouster-os1\"").expect_err("refused");
    assert!(
        e.contains("velodyne-vlp16") && e.contains("livox-mid360"),
        "{e}"
    );
    // A config built in code with a preset but other values does not validate.
    let mut c = LidarConfig::from_preset(LidarPreset::LivoxMid360);
    c.vertical_fov_max_deg = 15.0;
    let e = c.validate().expect_err("refused").to_string();
    assert!(e.contains("vertical_fov_max_deg"), "{e}");
}

#[test]
fn a_written_out_scenario_with_a_preset_reads_back() {
    let src = "name = \"x\"\n[lidar]\npreset = \"livox-mid360\"\n";
    let sc = parse_scenario(src, "a.toml").expect("parses");
    let text = toml::to_string(sc.file()).expect("serializes");
    let back = parse_scenario(&text, "b.toml").expect("reads back");
    assert_eq!(back.file().lidar, sc.file().lidar);
}

/// For a 0.8 m falling object parked at `centre` above an empty world, the number of
/// points more than 6 m up that one scan of a preset's lidar at (0, 0, 10) returns.
fn points_above(centre: [f64; 3]) -> impl Fn(LidarPreset) -> usize {
    let route = PatrolRoute::new(vec![[-100.0, 0.0, 10.0], [100.0, 0.0, 10.0]]).expect("route");
    let mut world = World::generate(&WorldConfig::empty(), &route, 1).expect("world");
    world
        .insert_box(
            ObstacleClass::FallingObject,
            centre,
            [0.4, 0.4, 0.4],
            [0.0; 3],
        )
        .expect("box");
    move |preset| {
        let mut lidar = Lidar::new(LidarConfig::from_preset(preset)).expect("lidar");
        lidar
            .scan(&world, [0.0, 0.0, 10.0], 0.0, 0, 7)
            .iter()
            .filter(|p| p.position_m[2] > 6.0)
            .count()
    }
}

/// A falling object parked 8 m above the route, 10 m ahead of the UAV (38.7 deg up):
/// the dome lidar returns points from it, the spinning one (up to 15 deg) none.
#[test]
fn the_dome_lidar_sees_an_object_parked_above_the_route() {
    let above = points_above([10.0, 0.0, 18.0]);
    assert_eq!(above(LidarPreset::VelodyneVlp16), 0);
    assert!(above(LidarPreset::LivoxMid360) > 0);
}

#[test]
fn an_upward_lidar_is_its_own_section_scanned_at_the_lidars_rate() {
    let parse = |extra: &str| {
        let src = format!(
            "name = \"x\"\n[lidar]\npreset = \"livox-mid360\"\n[upward_lidar]\npreset = \"livox-mid70-up\"\n{extra}"
        );
        parse_scenario(&src, "up.toml").map_err(|e| e.to_string())
    };
    let sc = parse("channels = 10").expect("parses");
    let u = sc.file().upward_lidar.clone().expect("an upward lidar");
    assert_eq!(
        (
            u.vertical_fov_min_deg,
            u.vertical_fov_max_deg,
            u.range_m,
            u.channels
        ),
        (54.8, 90.0, 90.0, 10)
    );
    // Absent by default, and absent from a written-out scenario without one.
    let plain = parse_scenario("name = \"x\"\n", "a.toml").expect("parses");
    assert!(plain.file().upward_lidar.is_none());
    assert!(
        !toml::to_string(plain.file())
            .unwrap()
            .contains("upward_lidar")
    );
    // One with it reads back.
    let back = parse_scenario(&toml::to_string(sc.file()).unwrap(), "b.toml").expect("reads back");
    assert_eq!(back.file().upward_lidar, sc.file().upward_lidar);
    // Errors name the section's field: a preset disagreement, a rate other than the
    // lidar's, a bad grid.
    let e = parse("range_m = 40.0").expect_err("refused");
    assert!(
        e.contains("range_m = 40") && e.contains("livox-mid70-up"),
        "{e}"
    );
    let src = "name = \"x\"\n[upward_lidar]\nrate_hz = 20.0\n";
    let e = parse_scenario(src, "up.toml")
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("upward_lidar.rate_hz") && e.contains("lidar.rate_hz = 10"),
        "{e}"
    );
    let e = parse("channels = 0").expect_err("refused");
    assert!(e.contains("upward_lidar.channels"), "{e}");
}

/// A falling object parked 8 m straight above the UAV: above the dome lidar's 52 deg
/// top, inside the upward lidar's 54.8..90 deg.
#[test]
fn the_upward_lidar_sees_an_object_overhead_that_the_dome_does_not() {
    let above = points_above([2.0, 0.0, 18.0]);
    assert_eq!(above(LidarPreset::LivoxMid360), 0);
    assert!(above(LidarPreset::LivoxMid70Up) > 0);
}
