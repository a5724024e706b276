//! Foxglove out of the box: every topic and field the shipped layout
//! (`foxglove/aeps-layout.json`) shows is a channel (and a schema field) of an MCAP of a
//! shipped scenario, every panel the layout places is configured, and the MCAP carries
//! the run and mission metadata and the scenario it flew as an attachment.

use aeps_cli::mcap_log::{POWER_FIELDS, UAV_FRAME, read_records, verify_mcap};
use aeps_cli::run::{RunOptions, run};
use aeps_sim::plan::Case;
use aeps_sim::scenario::{load_scenario, parse_scenario};
use mcap::records::Record;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

#[allow(dead_code, reason = "this test needs only some of the shared helpers")]
use crate::common;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// Panel ids the layout tree places.
fn placed(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        Value::Object(m) => {
            for k in ["first", "second"] {
                if let Some(n) = m.get(k) {
                    placed(n, out);
                }
            }
        }
        _ => {}
    }
}

/// `(topic, field)` of every message path the layout's panels read (`field` empty
/// for a whole topic).
fn paths(layout: &Value) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    for (panel, cfg) in layout["configById"].as_object().unwrap() {
        if let Some(topics) = cfg.get("topics").and_then(Value::as_object) {
            for t in topics.keys() {
                out.push((panel.clone(), t.clone(), String::new()));
            }
        }
        for p in cfg
            .get("paths")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let v = p["value"].as_str().unwrap();
            let (t, f) = v.split_once('.').unwrap_or((v, ""));
            out.push((panel.clone(), t.to_string(), f.to_string()));
        }
        for k in ["topicToRender", "topicPath"] {
            if let Some(t) = cfg.get(k).and_then(Value::as_str) {
                out.push((panel.clone(), t.to_string(), String::new()));
            }
        }
    }
    out
}

#[test]
fn the_layouts_topics_are_channels_of_a_shipped_scenarios_mcap() {
    let text = std::fs::read_to_string(root().join("foxglove/aeps-layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).unwrap();
    let mut ids = Vec::new();
    placed(&layout["layout"], &mut ids);
    let configured: BTreeSet<&String> = layout["configById"].as_object().unwrap().keys().collect();
    for id in &ids {
        assert!(
            configured.contains(id),
            "panel {id} is placed but not configured"
        );
    }
    let kinds: BTreeSet<&str> = ids.iter().map(|i| i.split('!').next().unwrap()).collect();
    assert_eq!(kinds, BTreeSet::from(["3D", "Plot", "RosOut"]), "{ids:?}");

    let path = root().join("scenarios/low.toml");
    let sc = load_scenario(&path).unwrap();
    let out = common::scratch("foxglove-layout", "low");
    let opts = RunOptions {
        trials: 1,
        cases: vec![Case::AEPS],
        force: true,
        ..RunOptions::new(&sc, &path, &out)
    };
    run(&sc, &opts).unwrap();
    let mcap = out.join("mcap/trial-00000-aeps.mcap");
    let summary = verify_mcap(&mcap).unwrap();
    let channels: BTreeSet<&String> = summary.schema_per_topic.keys().collect();

    // JSON fields per JSON topic, from the schemas in the file.
    let mut schema_names: BTreeMap<u16, Value> = BTreeMap::new();
    let mut fields: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    read_records(&mcap, |r| {
        match r {
            Record::Schema { header, data } if header.encoding == "jsonschema" => {
                schema_names.insert(header.id, serde_json::from_slice(&data).unwrap());
            }
            Record::Channel(c) if c.message_encoding == "json" => {
                let props = schema_names[&c.schema_id]["properties"]
                    .as_object()
                    .unwrap();
                fields.insert(c.topic, props.keys().cloned().collect());
            }
            _ => {}
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(fields["/power"].len(), POWER_FIELDS.len());

    let used = paths(&layout);
    assert!(used.len() >= 10, "{used:?}");
    for (panel, topic, field) in &used {
        assert!(
            channels.contains(topic),
            "{panel} shows {topic}, which is no channel of {} (channels: {channels:?})",
            mcap.display()
        );
        if !field.is_empty() {
            assert!(
                fields.get(topic).is_some_and(|f| f.contains(field)),
                "{panel} plots {topic}.{field}, which is no field of its schema"
            );
        }
    }
    let topics: BTreeSet<&str> = used.iter().map(|u| u.1.as_str()).collect();
    for t in [
        "/scene/static",
        "/scene",
        "/plan",
        "/trail",
        "/lidar",
        "/power",
        "/events",
    ] {
        assert!(topics.contains(t), "the layout does not show {t}");
    }
    assert_eq!(layout["configById"]["3D!aeps"]["followTf"], UAV_FRAME);

    // Metadata and the scenario attachment.
    let run_md = &summary.metadata["run"];
    assert_eq!(run_md["scenario"], "low");
    assert_eq!(run_md["master_seed"], sc.master_seed.to_string());
    assert_eq!(run_md["cases"], "aeps");
    assert_eq!(run_md["aeps_cli_version"], env!("CARGO_PKG_VERSION"));
    let mission = &summary.metadata["mission"];
    assert_eq!(mission["case"], "aeps");
    assert_eq!(mission["trial"], "0");
    let csv = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    assert!(csv.contains(&format!(",{},", mission["outcome"])), "{csv}");
    if let Ok(host) = std::env::var("HOSTNAME")
        && host.len() >= 4
    {
        for v in run_md.values().chain(mission.values()) {
            assert!(!v.contains(&host), "a host name in the metadata: {v}");
        }
    }
    assert_eq!(summary.attachments.len(), 1);
    let (name, media, data) = &summary.attachments[0];
    assert_eq!(
        (name.as_str(), media.as_str()),
        ("scenario.toml", "application/toml")
    );
    let back = parse_scenario(std::str::from_utf8(data).unwrap(), "scenario.toml").unwrap();
    assert_eq!(
        back.file(),
        sc.file(),
        "the attachment is the scenario flown"
    );
}

/// Every key of each panel's config is one the panel reads, as Foxglove's sources
/// declare them (studio-base `panels/Plot/config.ts` `PlotConfig`, `panels/Log`'s
/// config, `panels/ThreeDeeRender` `RendererConfig`; the panel title is the key
/// `foxglovePanelTitle` of `util/layout.ts`), and every plot path has the fields a
/// `PlotPath` needs; an unknown key would be ignored silently by the app.
#[test]
fn every_panel_config_key_is_one_foxglove_reads() {
    let text = std::fs::read_to_string(root().join("foxglove/aeps-layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).unwrap();
    const TITLE: &str = "foxglovePanelTitle";
    let plot = [
        "paths",
        "minXValue",
        "maxXValue",
        "minYValue",
        "maxYValue",
        "showLegend",
        "legendDisplay",
        "showPlotValuesInLegend",
        "showXAxisLabels",
        "showYAxisLabels",
        "isSynced",
        "xAxisVal",
        "xAxisPath",
        "followingViewWidth",
        "sidebarDimension",
        TITLE,
    ];
    let log = ["searchTerms", "minLogLevel", "topicToRender", TITLE];
    let three_d = [
        "cameraState",
        "followMode",
        "followTf",
        "scene",
        "transforms",
        "topics",
        "layers",
        "publish",
        "imageMode",
        TITLE,
    ];
    let configs = layout["configById"].as_object().expect("configById");
    assert!(!configs.is_empty());
    for (id, cfg) in configs {
        let kind = id.split('!').next().unwrap_or("");
        let known: &[&str] = match kind {
            "Plot" => &plot,
            "RosOut" => &log,
            "3D" => &three_d,
            other => panic!("panel {id}: type {other} is not one this test knows"),
        };
        for key in cfg.as_object().expect("a config object").keys() {
            assert!(
                known.contains(&key.as_str()),
                "panel {id}: unknown config key {key}"
            );
        }
        if kind == "Plot" {
            assert!(cfg[TITLE].is_string(), "panel {id} has a title");
            for p in cfg["paths"].as_array().expect("paths") {
                assert!(p["value"].is_string() && p["enabled"].is_boolean(), "{p}");
                let ts = p["timestampMethod"].as_str().unwrap_or("");
                assert!(["receiveTime", "headerStamp"].contains(&ts), "{p}");
            }
            let legend = cfg["legendDisplay"].as_str().unwrap_or("");
            assert!(
                ["floating", "top", "left", "none"].contains(&legend),
                "{id}"
            );
            let x = cfg["xAxisVal"].as_str().unwrap_or("");
            assert!(
                ["timestamp", "index", "custom", "currentCustom"].contains(&x),
                "{id}"
            );
        }
        if kind == "3D" {
            let follow = cfg["followMode"].as_str().unwrap_or("");
            assert!(
                ["follow-pose", "follow-position", "follow-none"].contains(&follow),
                "{id}"
            );
        }
    }
}
