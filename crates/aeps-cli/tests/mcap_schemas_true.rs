//! The JSON schemas an MCAP declares are true to its data: every JSON message of a run
//! of every case (the normal case writes no prediction) validates against the JSON
//! Schema of its channel, read from the file itself, as Foxglove would read it.

use aeps_cli::mcap_log::read_records;
use aeps_cli::run::{RunOptions, run};
use aeps_sim::plan::Case;
use mcap::records::Record;
use serde_json::Value;
use std::collections::BTreeMap;

use crate::common;

#[test]
fn every_json_message_of_a_run_validates_against_its_channels_schema() {
    let sc = common::low_short();
    let out = common::scratch("mcap-schemas", "ladder");
    let opts = RunOptions {
        trials: 1,
        threads: 2,
        cases: Case::ALL.to_vec(),
        force: true,
        ..RunOptions::new(&sc, "low-short.toml", &out)
    };
    run(&sc, &opts).unwrap();
    let mut files: Vec<_> = std::fs::read_dir(out.join("mcap"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    assert_eq!(files.len(), Case::ALL.len());
    let mut nulls = 0u64;
    for path in &files {
        let mut schemas: BTreeMap<u16, jsonschema::Validator> = BTreeMap::new();
        // Channel id -> (topic, schema id) of the JSON channels.
        let mut channels: BTreeMap<u16, (String, u16)> = BTreeMap::new();
        let mut checked = BTreeMap::<String, u64>::new();
        read_records(path, |record| {
            match record {
                Record::Schema { header, data } if header.encoding == "jsonschema" => {
                    let schema: Value = serde_json::from_slice(&data).unwrap();
                    let v = jsonschema::validator_for(&schema).unwrap_or_else(|e| {
                        panic!("{}: schema {}: {e}", path.display(), header.name)
                    });
                    schemas.insert(header.id, v);
                }
                Record::Channel(c) if c.message_encoding == "json" => {
                    channels.insert(c.id, (c.topic, c.schema_id));
                }
                Record::Message { header, data } => {
                    if let Some((topic, schema)) = channels.get(&header.channel_id) {
                        let msg: Value = serde_json::from_slice(&data).unwrap();
                        let v = schemas.get(schema).expect("the channel's schema");
                        let errors: Vec<String> =
                            v.iter_errors(&msg).map(|e| e.to_string()).collect();
                        assert!(
                            errors.is_empty(),
                            "{} {topic} message {msg}: {errors:?}",
                            path.display()
                        );
                        nulls += msg
                            .as_object()
                            .unwrap()
                            .values()
                            .filter(|v| v.is_null())
                            .count() as u64;
                        *checked.entry(topic.clone()).or_default() += 1;
                    }
                }
                _ => {}
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(
            schemas.len(),
            3,
            "{}: aeps.Power, aeps.UavState, aeps.Decision",
            path.display()
        );
        assert!(
            checked["/power"] > 0 && checked["/uav_state"] > 0,
            "{checked:?}"
        );
    }
    // The normal case predicts nothing: its null predicted_w was the schema's lie.
    assert!(
        nulls > 0,
        "no null field seen: the test no longer covers the case"
    );
}
