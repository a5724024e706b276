//! Every kind of bad model file is a clear `NnError` naming the file and the problem
//! (and, for a stale feature schema or format, the rebuild command), never a panic.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use aeps_nn::{BnnPredictor, GnnPredictor, NnError, REBUILD_COMMAND, load_predictor};
use serde_json::Value;

fn dir() -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("aeps-nn-bad-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A valid BNN model file, as JSON text.
fn good_bnn() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let bnn = common::quick_bnn(&common::default_data(30, 61));
        let p = dir().join("good-bnn.json");
        bnn.save(&p).unwrap();
        std::fs::read_to_string(&p).unwrap()
    })
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn edited(name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let mut v: Value = serde_json::from_str(good_bnn()).unwrap();
    edit(&mut v);
    write(name, &serde_json::to_string(&v).unwrap())
}

fn load_err(p: &Path) -> (NnError, String) {
    let e = BnnPredictor::load(p).expect_err("a bad file must not load");
    let msg = e.to_string();
    assert!(
        msg.contains(&p.display().to_string()),
        "message must name the file: {msg}"
    );
    // The generic entry point fails the same way, without panicking.
    assert!(load_predictor(p).is_err());
    (e, msg)
}

#[test]
fn the_good_file_loads() {
    let p = write("good.json", good_bnn());
    assert!(BnnPredictor::load(&p).is_ok());
}

#[test]
fn missing_file() {
    let (e, msg) = load_err(&dir().join("does-not-exist.json"));
    assert!(matches!(e, NnError::Io { .. }), "{msg}");
}

#[test]
fn wrong_format_version() {
    let p = edited("version.json", |v| v["format_version"] = 99.into());
    let (e, msg) = load_err(&p);
    assert!(
        matches!(e, NnError::FormatVersion { found: 99, .. }),
        "{msg}"
    );
    assert!(msg.contains(REBUILD_COMMAND), "{msg}");
}

#[test]
fn wrong_kind() {
    let p = write("kind.json", good_bnn());
    let e = GnnPredictor::load(&p).expect_err("a BNN file is not a GNN");
    assert!(matches!(e, NnError::WrongKind { .. }), "{e}");
    assert!(
        e.to_string().contains("`bnn`") && e.to_string().contains("`gnn`"),
        "{e}"
    );
    let p = edited("kind-unknown.json", |v| v["kind"] = "transformer".into());
    let (e, msg) = load_err(&p);
    assert!(
        matches!(e, NnError::Corrupt { .. }) && msg.contains("transformer"),
        "{msg}"
    );
}

#[test]
fn wrong_feature_schema() {
    let p = edited("schema.json", |v| v["feature_schema_version"] = 0.into());
    let (e, msg) = load_err(&p);
    assert!(
        matches!(e, NnError::FeatureSchema { found: 0, .. }),
        "{msg}"
    );
    assert!(msg.contains(REBUILD_COMMAND), "{msg}");
    let p = edited("schema-names.json", |v| {
        v["feature_names"][0] = "airspeed_mps".into()
    });
    let (e, msg) = load_err(&p);
    assert!(matches!(e, NnError::FeatureSchema { .. }), "{msg}");
}

#[test]
fn wrong_shapes() {
    // A config whose network is wider than the stored tensors.
    let p = edited("shape-config.json", |v| {
        v["config"]["hidden"] = serde_json::json!([64, 32])
    });
    let (e, msg) = load_err(&p);
    assert!(matches!(e, NnError::Shape { .. }), "{msg}");
    assert!(msg.contains("`rho`") || msg.contains("`mu`"), "{msg}");
    // A tensor whose values disagree with its shape.
    let p = edited("shape-values.json", |v| {
        v["tensors"][0]["values"].as_array_mut().unwrap().pop();
    });
    let (e, msg) = load_err(&p);
    assert!(matches!(e, NnError::Corrupt { .. }), "{msg}");
}

#[test]
fn truncated() {
    let text = good_bnn();
    let p = write("truncated.json", &text[..text.len() / 2]);
    let (e, msg) = load_err(&p);
    assert!(matches!(e, NnError::Corrupt { .. }), "{msg}");
    assert!(msg.contains("truncated"), "{msg}");
    let p = write("empty.json", "");
    let (_, msg) = load_err(&p);
    assert!(msg.contains("truncated"), "{msg}");
}

#[test]
fn corrupted() {
    // Not JSON at all.
    let p = write("garbage.json", "\u{1}\u{2}PK not json");
    let (e, msg) = load_err(&p);
    assert!(
        matches!(e, NnError::Corrupt { .. }) && msg.contains("not valid JSON"),
        "{msg}"
    );
    // Valid JSON, but not a model file.
    let p = write("other.json", r#"{"hello": 1}"#);
    let (_, msg) = load_err(&p);
    assert!(msg.contains("not an aeps-nn model file"), "{msg}");
    // One weight changed: the checksum catches it.
    let p = edited("flipped.json", |v| {
        // Doubling keeps the value an f32, so only the checksum can tell.
        let x = &mut v["tensors"][0]["values"][3];
        let f = x.as_f64().unwrap();
        *x = if f == 0.0 { 1.0 } else { 2.0 * f }.into();
    });
    let (e, msg) = load_err(&p);
    assert!(
        matches!(e, NnError::Corrupt { .. }) && msg.contains("checksum"),
        "{msg}"
    );
    // A missing field.
    let p = edited("no-normalization.json", |v| {
        v.as_object_mut().unwrap().remove("normalization");
    });
    let (_, msg) = load_err(&p);
    assert!(msg.contains("normalization"), "{msg}");
    // An unknown config field.
    let p = edited("unknown-field.json", |v| {
        v["config"]["dropout"] = 0.5.into()
    });
    let (_, msg) = load_err(&p);
    assert!(msg.contains("dropout"), "{msg}");
    // A non-finite value smuggled in as null.
    let p = edited("null.json", |v| v["tensors"][1]["values"][0] = Value::Null);
    let (e, _) = load_err(&p);
    assert!(matches!(e, NnError::Corrupt { .. }));
}

#[test]
fn provenance_round_trips_and_a_version_1_file_reads_without_it() {
    use aeps_nn::{Provenance, read_provenance};
    // A model saved without provenance records none.
    let plain = write("plain.json", good_bnn());
    assert_eq!(read_provenance(&plain).unwrap(), None);
    let p = Provenance {
        planner_version: 7,
        command: "aeps-cli train --trials 3".into(),
        commit: "0123456789ab".into(),
    };
    let bnn = BnnPredictor::load(&plain)
        .unwrap()
        .with_provenance(p.clone());
    let with = dir().join("with-provenance.json");
    bnn.save(&with).unwrap();
    assert_eq!(read_provenance(&with).unwrap(), Some(p.clone()));
    let back = BnnPredictor::load(&with).unwrap();
    assert_eq!(back.provenance(), Some(&p));
    assert_eq!(
        back.weights_sha256(),
        bnn.weights_sha256(),
        "the weights are untouched"
    );
    // A version 1 file (the format before provenance) still loads, with none.
    let v1 = edited("v1.json", |v| v["format_version"] = 1.into());
    assert!(BnnPredictor::load(&v1).unwrap().provenance().is_none());
    // A damaged provenance is a clear error naming the file.
    let bad = edited("bad-provenance.json", |v| {
        v["provenance"] = serde_json::json!({ "planner_version": "two" });
    });
    let e = read_provenance(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad-provenance.json") && e.contains("provenance"),
        "{e}"
    );
    assert!(BnnPredictor::load(&bad).is_err());
}

#[test]
fn reliability_round_trips_and_a_version_2_file_reads_without_it() {
    use aeps_nn::read_reliability;
    use aeps_nn::reliability::reliability;
    let plain = write("plain-rel.json", good_bnn());
    assert_eq!(read_reliability(&plain).unwrap(), None);
    let data = common::default_data(12, 62);
    let bnn = BnnPredictor::load(&plain).unwrap();
    let rel = reliability(&bnn, &data, &data, 1).unwrap();
    let bnn = bnn.with_reliability(rel.clone());
    let with = dir().join("with-reliability.json");
    bnn.save(&with).unwrap();
    assert_eq!(read_reliability(&with).unwrap(), Some(rel.clone()));
    assert_eq!(BnnPredictor::load(&with).unwrap().reliability(), Some(&rel));
    // A version 2 file (provenance, no reliability) still loads, with none.
    let v2 = edited("v2.json", |v| v["format_version"] = 2.into());
    assert!(BnnPredictor::load(&v2).unwrap().reliability().is_none());
    // A diagram that cannot be one is a clear error naming the file, for both readers.
    let text = std::fs::read_to_string(&with).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["reliability"]["curves"][0]["observed"][3] = 1.5.into();
    let bad = write("bad-reliability.json", &serde_json::to_string(&v).unwrap());
    let e = read_reliability(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad-reliability.json") && e.contains("outside [0, 1]"),
        "{e}"
    );
    let (_, msg) = load_err(&bad);
    assert!(msg.contains("outside [0, 1]"), "{msg}");
}
