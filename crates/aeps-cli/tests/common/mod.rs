//! Helpers the integration tests share: a quick scenario and scratch folders.

use aeps_sim::scenario::{Scenario, parse_scenario};
use std::path::{Path, PathBuf};

/// The text of scenarios/low.toml with a 60 m route, so a mission takes a fraction of
/// a second.
pub fn low_short_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/low.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let short = src.replacen("length_m = 400.0", "length_m = 60.0", 1);
    assert_ne!(
        src, short,
        "low.toml no longer sets route length_m = 400.0; update the tests' common helpers"
    );
    short
}

/// [`low_short_text`], parsed, named `low-short.toml` in errors.
pub fn low_short() -> Scenario {
    parse_scenario(&low_short_text(), "low-short.toml").unwrap()
}

/// An empty scratch folder `aeps-<test>-<pid>-<name>` under the target's tmp dir (not
/// created; an old one is removed).
pub fn scratch(test: &str, name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
