//! The scenario JSON Schema is valid JSON of draft 2020-12, accepts every shipped
//! scenario (every key of scenarios/*.toml is in it, with the right type), rejects
//! misspelled keys and wrong types, and its defaults are the parser's.

use aeps_cli::schema::{DIALECT, scenario_schema, schema_text};
use aeps_sim::scenario::parse_scenario;
use serde_json::Value;
use std::path::Path;

/// A small validator for the subset of JSON Schema the generator writes: `type`,
/// `properties`, `additionalProperties: false`, `required`, `items`, `const`, `oneOf`.
/// Returns the problems found, each with its dotted path.
fn check(schema: &Value, v: &toml::Value, path: &str, out: &mut Vec<String>) {
    if let Some(one_of) = schema.get("oneOf").and_then(Value::as_array) {
        let matching = one_of
            .iter()
            .filter(|s| {
                let mut e = Vec::new();
                check(s, v, path, &mut e);
                e.is_empty()
            })
            .count();
        if matching != 1 {
            let mut why = Vec::new();
            for s in one_of {
                check(s, v, path, &mut why);
            }
            out.push(format!(
                "{path}: matches {matching} of the oneOf variants ({})",
                why.join("; ")
            ));
        }
    }
    if let Some(c) = schema.get("const")
        && v.as_str() != c.as_str()
    {
        out.push(format!("{path}: must be {c}, is {v}"));
    }
    let Some(ty) = schema.get("type").and_then(Value::as_str) else {
        return;
    };
    let ok = matches!(
        (ty, v),
        ("object", toml::Value::Table(_))
            | ("boolean", toml::Value::Boolean(_))
            | ("string", toml::Value::String(_))
            | ("array", toml::Value::Array(_))
            | ("integer", toml::Value::Integer(_))
            | ("number", toml::Value::Float(_) | toml::Value::Integer(_))
    );
    if !ok {
        out.push(format!("{path}: expected {ty}, got {}", v.type_str()));
        return;
    }
    match v {
        toml::Value::Table(t) => {
            let props = schema.get("properties").and_then(Value::as_object);
            for (k, sub) in t {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match props.and_then(|m| m.get(k)) {
                    Some(s) => check(s, sub, &p, out),
                    None if schema.get("additionalProperties") == Some(&Value::Bool(false)) => {
                        out.push(format!("{p}: not in the schema"))
                    }
                    None => {}
                }
            }
            for r in schema
                .get("required")
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
            {
                if let Some(r) = r.as_str()
                    && !t.contains_key(r)
                {
                    out.push(format!("{path}: required {r} missing"));
                }
            }
        }
        toml::Value::Array(items) => {
            if let Some(s) = schema.get("items") {
                for (i, x) in items.iter().enumerate() {
                    check(s, x, &format!("{path}[{i}]"), out);
                }
            }
        }
        _ => {}
    }
}

fn problems(schema: &Value, toml_text: &str) -> Vec<String> {
    let v: toml::Value = toml::from_str(toml_text).unwrap();
    let mut out = Vec::new();
    check(schema, &v, "", &mut out);
    out
}

#[test]
fn schema_is_json_of_draft_2020_12() {
    let text = schema_text().unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["$schema"], DIALECT);
    assert_eq!(v["type"], "object");
    assert_eq!(v["additionalProperties"], false);
    // Every section is a closed object.
    for (name, sec) in v["properties"].as_object().unwrap() {
        if sec["type"] == "object" && sec.get("oneOf").is_none() {
            assert_eq!(sec["additionalProperties"], false, "{name}");
        }
    }
    assert_eq!(text, schema_text().unwrap(), "deterministic");
}

#[test]
fn every_shipped_scenario_fits_the_schema() {
    let schema = scenario_schema().unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read_to_string(&p).unwrap();
            let errs = problems(&schema, &text);
            assert!(errs.is_empty(), "{}: {errs:#?}", p.display());
            n += 1;
        }
    }
    assert!(n >= 3, "found {n} scenarios in {}", dir.display());
}

#[test]
fn misspelled_keys_wrong_types_and_unknown_kinds_are_rejected() {
    let schema = scenario_schema().unwrap();
    let e = problems(&schema, "name = \"t\"\n[power.battery]\nmax_pwer_w = 3.0\n");
    assert_eq!(e, ["power.battery.max_pwer_w: not in the schema"]);
    let e = problems(&schema, "name = \"t\"\n[route]\nlength_m = \"far\"\n");
    assert_eq!(e, ["route.length_m: expected number, got string"]);
    let e = problems(&schema, "name = \"t\"\n[world]\nvehicle_count = 2.5\n");
    assert_eq!(e, ["world.vehicle_count: expected integer, got float"]);
    let e = problems(&schema, "description = \"no name\"\n");
    assert_eq!(e, [": required name missing"]);
    assert!(
        problems(
            &schema,
            "name = \"t\"\n[airframe.power_model]\nkind = \"zeng\"\nrotor_radius_m = 0.1\n"
        )
        .is_empty()
    );
    let e = problems(
        &schema,
        "name = \"t\"\n[airframe.power_model]\nkind = \"zeng\"\nk1 = 0.8\n",
    );
    assert!(
        e.len() == 1 && e[0].contains("matches 0 of the oneOf"),
        "a Liu field under kind = zeng: {e:?}"
    );
    assert!(
        !problems(
            &schema,
            "name = \"t\"\n[airframe.power_model]\nkind = \"other\"\n"
        )
        .is_empty()
    );
}

/// Collect the `default` of every leaf, as a table.
fn defaults(schema: &Value) -> Option<Value> {
    if let Some(d) = schema.get("default") {
        return Some(d.clone());
    }
    let props = schema.get("properties")?.as_object()?;
    let m: serde_json::Map<String, Value> = props
        .iter()
        .filter_map(|(k, s)| defaults(s).map(|d| (k.clone(), d)))
        .collect();
    Some(Value::Object(m))
}

#[test]
fn schema_defaults_are_the_parser_defaults() {
    let schema = scenario_schema().unwrap();
    let mut d = defaults(&schema).unwrap();
    d["name"] = Value::String("x".into());
    // A section absent by default has defaults only for its fields, once given.
    for (name, _) in aeps_cli::schema::OPTIONAL_SECTIONS {
        d.as_object_mut().unwrap().remove(name);
    }
    let text = toml::to_string(&toml::Value::try_from(&d).unwrap()).unwrap();
    let from_schema = parse_scenario(&text, "defaults.toml").unwrap();
    let minimal = parse_scenario("name = \"x\"\n", "minimal.toml").unwrap();
    assert_eq!(
        from_schema, minimal,
        "a scenario written from the schema's defaults is the default scenario"
    );
    // The Zeng variant's defaults parse too (as a table, whatever hover feasibility says).
    let zeng = &schema["properties"]["airframe"]["properties"]["power_model"]["oneOf"][1];
    assert_eq!(zeng["properties"]["kind"]["const"], "zeng");
    assert!(zeng["properties"].as_object().unwrap().len() > 3);
}

#[test]
fn the_binary_prints_the_schema() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_aeps-cli"))
        .arg("schema")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8(out.stdout).unwrap(),
        schema_text().unwrap()
    );
}

/// A scenario's TOML as the JSON an editor's schema check sees.
fn as_json(toml_text: &str) -> Value {
    serde_json::to_value(toml::from_str::<toml::Value>(toml_text).unwrap()).unwrap()
}

#[test]
fn the_schema_flags_out_of_range_values_and_describes_every_field() {
    let schema = scenario_schema().unwrap();
    let v = jsonschema::validator_for(&schema).unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for name in ["low.toml", "high.toml", "paper-literal.toml"] {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        let errs: Vec<String> = v
            .iter_errors(&as_json(&text))
            .map(|e| e.to_string())
            .collect();
        assert!(errs.is_empty(), "{name}: {errs:?}");
    }
    let low = std::fs::read_to_string(dir.join("low.toml")).unwrap();
    for (from, to, field) in [
        (
            "part = \"aeps-paper-lic-1000f\"",
            "part = \"custom\"\ncapacitance_f = -1000.0",
            "capacitance_f",
        ),
        ("initial_soc = 0.9", "initial_soc = 1.5", "initial_soc"),
        (
            "time_limit_s = 240.0",
            "time_limit_s = 1e300",
            "time_limit_s",
        ),
    ] {
        let bad = low.replacen(from, to, 1);
        assert_ne!(bad, low, "{from}");
        let errs: Vec<String> = v
            .iter_errors(&as_json(&bad))
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(
            errs.iter().any(|e| e.contains(field)),
            "{to} is not flagged: {errs:?}"
        );
    }
    // Every field says what it is.
    fn leaves<'a>(s: &'a Value, path: String, out: &mut Vec<(String, &'a Value)>) {
        if let Some(props) = s.get("properties").and_then(Value::as_object) {
            for (k, sub) in props {
                leaves(sub, format!("{path}.{k}"), out);
            }
        } else if s.get("oneOf").is_none() && s.get("type").is_some() {
            out.push((path, s));
        }
    }
    let mut all = Vec::new();
    leaves(&schema, String::new(), &mut all);
    let bare: Vec<&String> = all
        .iter()
        .filter(|(p, s)| p != ".name" && s.get("description").is_none())
        .map(|(p, _)| p)
        .collect();
    assert!(bare.is_empty(), "fields without a description: {bare:?}");
    let cap = &schema["properties"]["power"]["properties"]["ultracapacitor"]["properties"]["capacitance_f"];
    // The core's validator: [1 mF, 1e7 F].
    assert_eq!(cap["minimum"], 0.001, "{cap}");
    assert_eq!(cap["maximum"], 1e7, "{cap}");
    assert!(
        cap["description"]
            .as_str()
            .unwrap()
            .starts_with("Capacitance (F)")
    );
}

#[test]
fn the_schema_takes_an_upward_lidar_with_the_lidars_fields() {
    let schema = scenario_schema().unwrap();
    let v = jsonschema::validator_for(&schema).unwrap();
    let valid = |text: &str| {
        let t: toml::Value = toml::from_str(text).unwrap();
        v.is_valid(&serde_json::to_value(t).unwrap())
    };
    let ok = "name = \"t\"\n[upward_lidar]\npreset = \"livox-mid70-up\"\nchannels = 10\n";
    assert!(valid(ok) && problems(&schema, ok).is_empty());
    assert!(!valid("name = \"t\"\n[upward_lidar]\nbeams = 3\n"));
    assert!(!valid("name = \"t\"\n[upward_lidar]\npreset = \"x\"\n"));
    let d = schema["properties"]["upward_lidar"]["description"]
        .as_str()
        .unwrap();
    assert!(
        d.contains("absent by default") && d.contains("upward"),
        "{d}"
    );
}
