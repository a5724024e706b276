//! The dataset CSV format round-trips bit-exactly through a file, its hash is stable
//! (golden digest of a seeded synthetic dataset), read errors name file, line and
//! column, and knots rebuilt from samples reproduce the stored features.

use crate::common;

use aeps_core::predictor::{KnotFeatures, knot_features};
use aeps_nn::{Dataset, NnError, SyntheticConfig, reconstruct_knots};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-nn-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn file_round_trip_is_exact() {
    let d = common::default_data(20, 71);
    let p = tmp("d.csv");
    d.write_csv(&p).unwrap();
    let back = Dataset::read_csv(&p).unwrap();
    assert_eq!(back, d);
    assert_eq!(back.hash(), d.hash());
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("trajectory_id,knot_index,t_s,x_m,y_m,z_m,speed_mps,"));
    assert_eq!(text.lines().count(), d.len() + 1);
}

#[test]
fn synthetic_dataset_hash_is_stable() {
    // Golden digest: changes only if the generator, the RNG streams or the CSV format
    // change (then update it deliberately and say so in the change log).
    let d = SyntheticConfig {
        num_trajectories: 3,
        ..SyntheticConfig::default()
    }
    .generate()
    .unwrap();
    assert_eq!(d.hash(), GOLDEN);
}

const GOLDEN: &str = "4863052c7d3264b68783f3f86a918b075f9c97e2a46e67310ebcc4b6cf544d60";

#[test]
fn read_errors_name_file_line_and_column() {
    let d = common::default_data(2, 72);
    let text = d.to_csv_string();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[3].split(',').map(String::from).collect();
    fields[8] = "fast".into();
    lines[3] = fields.join(",");
    let p = tmp("bad.csv");
    std::fs::write(&p, lines.join("\n")).unwrap();
    let e = Dataset::read_csv(&p).unwrap_err();
    assert!(
        matches!(&e, NnError::Csv { line: 4, column, .. } if column == "climb_rate_mps"),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains(&format!("{}:4", p.display())) && msg.contains("`fast`"),
        "{msg}"
    );
    let e = Dataset::read_csv(tmp("missing.csv")).unwrap_err();
    assert!(matches!(e, NnError::Io { .. }), "{e}");
}

#[test]
fn rebuilt_knots_reproduce_the_stored_features() {
    let d = common::default_data(30, 73);
    for traj in d.trajectories() {
        let knots = reconstruct_knots(traj);
        let mut f = vec![KnotFeatures::default(); knots.len()];
        knot_features(&knots, &mut f).unwrap();
        for (a, s) in f.iter().zip(traj) {
            for (x, y) in a.to_array().iter().zip(s.features.to_array()) {
                assert!(
                    (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                    "{a:?} vs {:?}",
                    s.features
                );
            }
        }
    }
}
