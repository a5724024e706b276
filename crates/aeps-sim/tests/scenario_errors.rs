//! Bad scenario input gets one clear message with file, line, column and field path,
//! for each kind of mistake; parsing never panics on arbitrary bytes or on mutations
//! of the shipped scenarios (a quick run by default; 100 000 cases with `--ignored`).

use aeps_sim::scenario::parse_scenario;
use proptest::prelude::*;

fn high() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/high.toml"
    ))
    .unwrap()
}

fn err(src: &str) -> aeps_sim::scenario::ScenarioError {
    parse_scenario(src, "x.toml").expect_err("must be refused")
}

#[test]
fn syntax_error_has_line_and_column() {
    let e = err("name = \"x\"\n[power\nmax = 1\n");
    assert_eq!(e.line, 2, "{e}");
    assert!(
        e.column > 0 && e.to_string().starts_with("x.toml:2:"),
        "{e}"
    );
}

#[test]
fn unknown_field_suggests_the_nearest() {
    let src = high().replace("slew_w_per_s = 10.0", "slew_w_per_sec = 10.0");
    let e = err(&src);
    assert_eq!(e.path, "power.fuel_cell.slew_w_per_sec", "{e}");
    assert!(e.reason.contains("did you mean `slew_w_per_s`"), "{e}");
    assert!(e.line > 1, "{e}");
}

#[test]
fn wrong_type_names_the_field() {
    let src = high().replace(
        "part = \"aeps-paper-lic-1000f\"",
        "part = \"custom\"\ncapacitance_f = \"big\"",
    );
    let e = err(&src);
    assert_eq!(e.path, "power.ultracapacitor.capacitance_f", "{e}");
    assert!(e.line > 1, "{e}");
}

#[test]
fn out_of_range_points_at_the_key() {
    let src = high().replace(
        "part = \"aeps-paper-lic-1000f\"",
        "part = \"custom\"\nesr_ohm = -0.002",
    );
    let e = err(&src);
    assert_eq!(e.path, "power.ultracapacitor.esr_ohm", "{e}");
    let line = src.lines().position(|l| l.starts_with("esr_ohm")).unwrap() + 1;
    assert_eq!(e.line, line, "{e}");
}

#[test]
fn infeasible_power_system_names_the_shortfall() {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-literal.toml"
    ))
    .unwrap();
    let e = err(&src);
    assert_eq!(e.path, "power", "{e}");
    assert!(
        e.reason.contains("16.0 W") && e.reason.contains("81.9 W") && e.reason.contains("65.9 W"),
        "{e}"
    );
}

#[test]
fn absurd_sizes_are_refused_with_the_limit() {
    let src = high().replace("vehicle_count = 10 ", "vehicle_count = 10000000 ");
    let e = err(&src);
    assert!(e.path.starts_with("world."), "{e}");
    let src = high().replace("azimuth_steps = 180", "azimuth_steps = 100000000");
    let e = err(&src);
    assert!(e.path.starts_with("lidar."), "{e}");
}

fn mutate(src: &str, ops: &[(usize, u8, u8)]) -> String {
    let mut b = src.as_bytes().to_vec();
    for &(pos, kind, byte) in ops {
        if b.is_empty() {
            break;
        }
        let i = pos % b.len();
        match kind % 3 {
            0 => b[i] = byte,
            1 => {
                b.remove(i);
            }
            _ => b.insert(i, byte),
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

fn check_never_panics(src: &str) {
    if let Err(e) = parse_scenario(src, "fuzz.toml") {
        let msg = e.to_string();
        assert!(msg.starts_with("fuzz.toml"), "{msg}");
        assert!(
            !msg.is_empty() && msg.lines().count() <= 2,
            "one clear message: {msg}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check_never_panics(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn mutated_shipped_scenarios_never_panic(ops in prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8)) {
        check_never_panics(&mutate(&high(), &ops));
    }
}

#[test]
#[ignore = "long fuzz run: cargo test -p aeps-sim --test integration scenario_errors:: -- --ignored"]
fn hundred_thousand_mutations_never_panic() {
    let src = high();
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 100_000,
        ..ProptestConfig::default()
    });
    runner
        .run(
            &prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8),
            |ops| {
                check_never_panics(&mutate(&src, &ops));
                Ok(())
            },
        )
        .unwrap();
}

#[test]
#[ignore = "long fuzz run: cargo test -p aeps-sim --test integration scenario_errors:: -- --ignored"]
fn hundred_thousand_arbitrary_inputs_never_panic() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 100_000,
        ..ProptestConfig::default()
    });
    runner
        .run(&prop::collection::vec(any::<u8>(), 0..600), |bytes| {
            check_never_panics(&String::from_utf8_lossy(&bytes));
            Ok(())
        })
        .unwrap();
}
