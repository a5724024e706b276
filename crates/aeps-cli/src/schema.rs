//! `aeps-cli schema`: a JSON Schema (draft 2020-12) of the scenario TOML format, for
//! editor completion and checking (e.g. Even Better TOML / taplo: put
//! `#:schema ./scenario.schema.json` on the first line of a scenario).
//!
//! The schema is generated, not written by hand, so it cannot drift from the parser:
//! the minimal scenario `name = "x"` is parsed and validated by aeps-sim, its
//! serialized defaults are walked, and every table becomes an object with
//! `additionalProperties: false` (the parser's `deny_unknown_fields`) whose properties
//! are typed from their default values (`number`, `integer`, `boolean`, `string`,
//! `array`) and carry that default. Tagged enums ([`TAGGED_ENUMS`]) become a `oneOf`
//! of their variants, each with its tag as a `const`. Each field's `description` is
//! its doc comment in aeps-core or aeps-sim, and each number's range (`minimum`,
//! `exclusiveMinimum`, `maximum`, `exclusiveMaximum`) is what the validator refuses
//! ([`crate::schema_fields`]), so an editor flags a negative capacitance and shows
//! what each field means.

use crate::schema_fields::{Prober, field_docs};
use aeps_core::propulsion::{LiuConfig, PowerModelConfig, ZengConfig};
use aeps_sim::scenario::parse_scenario;
use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;

/// What the schema is generated with: the fields' docs and the validator's prober.
struct Ctx {
    docs: BTreeMap<String, String>,
    prober: Prober,
    /// `path#kind` of each tagged enum's default variant: the one the prober can vary.
    default_variants: Vec<String>,
}

impl Ctx {
    /// `schema` with the field's description and, for a number, its range.
    fn annotate(&self, path: &str, v: &Value, mut schema: Value) -> Value {
        let Some(o) = schema.as_object_mut() else {
            return schema;
        };
        let mut text = self.docs.get(path).cloned().unwrap_or_default();
        // Probe plain fields and the default variant's, not other variants'.
        let plain = match path.split_once('#') {
            None => Some(path.to_string()),
            Some((enum_path, rest)) => self
                .default_variants
                .iter()
                .find(|d| path.starts_with(&format!("{d}.")))
                .and_then(|_| rest.split_once('.'))
                .map(|(_, field)| format!("{enum_path}.{field}")),
        };
        if let (Value::Number(n), Some(plain)) = (v, plain)
            && let Some(d) = n.as_f64()
        {
            let (keys, mut said) = self.prober.range(&plain, d, !n.is_f64());
            said.dedup();
            for (k, x) in keys {
                o.insert(k, x);
            }
            if !said.is_empty() {
                if !text.is_empty() {
                    text.push(' ');
                }
                text.push_str(&format!("Checked: it {}.", said.join("; it ")));
            }
        }
        if !text.is_empty() {
            o.insert("description".into(), json!(text));
        }
        schema
    }
}

/// The JSON Schema dialect written.
pub const DIALECT: &str = "https://json-schema.org/draft/2020-12/schema";

/// A table of the scenario that is an internally tagged enum.
#[derive(Clone, Copy, Debug)]
pub struct TaggedEnum {
    /// Dotted path of the table, e.g. `airframe.power_model`.
    pub path: &'static str,
    /// The tag field, e.g. `kind`.
    pub tag: &'static str,
    /// Every variant with its defaults.
    pub variants: fn() -> Vec<PowerModelConfig>,
}

/// The tagged enums of the scenario format.
pub const TAGGED_ENUMS: [TaggedEnum; 1] = [TaggedEnum {
    path: "airframe.power_model",
    tag: "kind",
    variants: || {
        vec![
            PowerModelConfig::Liu(LiuConfig::default()),
            PowerModelConfig::Zeng(ZengConfig::default()),
        ]
    },
}];

/// String fields that take one of a fixed set of names, with the names.
type Names = fn() -> Vec<&'static str>;
const STRING_ENUMS: [(&str, Names); 2] = [
    ("lidar.preset", || {
        aeps_sim::sense::lidar::LidarPreset::ALL
            .iter()
            .map(|p| p.name())
            .collect()
    }),
    ("power.ultracapacitor.part", || {
        aeps_core::ultracapacitor::CapacitorPart::ALL
            .iter()
            .map(|p| p.name())
            .collect()
    }),
];

/// Top-level sections that are absent by default (so the walk of the defaults does
/// not meet them), each with the section whose fields and defaults it takes. Their
/// schema has no `default` of its own; its fields' defaults apply once it is given.
pub const OPTIONAL_SECTIONS: [(&str, &str); 1] = [("upward_lidar", "lidar")];

/// Top-level fields without a default (the parser requires them).
const REQUIRED: [&str; 1] = ["name"];

/// The schema of one default value at `path`.
fn of_value(ctx: &Ctx, path: &str, v: &Value) -> Result<Value> {
    if let Some(e) = TAGGED_ENUMS.iter().find(|e| e.path == path) {
        return tagged(ctx, path, e.tag, &(e.variants)(), v);
    }
    let s = match v {
        Value::Object(m) => object(ctx, path, m, &[])?,
        Value::Bool(_) => json!({ "type": "boolean", "default": v }),
        Value::Number(n) if n.is_f64() => json!({ "type": "number", "default": v }),
        Value::Number(_) => json!({ "type": "integer", "default": v }),
        Value::String(_) => match STRING_ENUMS.iter().find(|(p, _)| *p == path) {
            Some((_, names)) => json!({ "type": "string", "default": v, "enum": names() }),
            None => json!({ "type": "string", "default": v }),
        },
        Value::Array(items) => {
            let mut s = json!({ "type": "array", "default": v });
            if let Some(first) = items.first() {
                let item = of_value(ctx, &format!("{path}[]"), first)?;
                let mut item = item.as_object().cloned().unwrap_or_default();
                item.remove("default");
                s["items"] = Value::Object(item);
            }
            s
        }
        // An optional field that defaults to none: any value.
        Value::Null => json!({}),
    };
    Ok(ctx.annotate(path, v, s))
}

/// An object schema from a default table; `skip_default` names fields that get no
/// `default` (required ones, and a tagged enum's tag).
fn object(ctx: &Ctx, path: &str, m: &Map<String, Value>, skip_default: &[&str]) -> Result<Value> {
    // Sections carry no `default` of their own: each field has one.
    let mut props = Map::new();
    for (k, v) in m {
        let sub = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        let mut s = of_value(ctx, &sub, v)?;
        if skip_default.contains(&k.as_str())
            && let Some(o) = s.as_object_mut()
        {
            o.remove("default");
        }
        props.insert(k.clone(), s);
    }
    Ok(json!({ "type": "object", "additionalProperties": false, "properties": props }))
}

/// `oneOf` the variants of an internally tagged enum, each an object whose tag is a
/// `const` (required) and whose other fields default as the variant's defaults do.
fn tagged(
    ctx: &Ctx,
    path: &str,
    tag: &str,
    variants: &[PowerModelConfig],
    default: &Value,
) -> Result<Value> {
    let mut one_of = Vec::new();
    let mut kinds = Vec::new();
    for var in variants {
        let v = serde_json::to_value(var)
            .with_context(|| format!("serializing a variant of {path}"))?;
        let Some(m) = v.as_object() else {
            bail!("{path}: a variant does not serialize as a table")
        };
        let Some(kind) = m.get(tag).and_then(Value::as_str) else {
            bail!("{path}: a variant has no string `{tag}`")
        };
        kinds.push(kind.to_string());
        let mut s = object(ctx, &format!("{path}#{kind}"), m, &[tag])?;
        s["properties"][tag] = json!({ "const": kind });
        s["required"] = json!([tag]);
        s["title"] = json!(kind);
        one_of.push(s);
    }
    let default_kind = default.get(tag).and_then(Value::as_str).unwrap_or_default();
    if !kinds.iter().any(|k| k == default_kind) {
        bail!(
            "{path}: the default `{tag}` {default_kind:?} is none of the listed variants {kinds:?}"
        );
    }
    let doc = ctx
        .docs
        .get(path)
        .map_or(String::new(), |d| format!("{d} "));
    Ok(json!({
        "type": "object",
        "description": format!("{doc}Tagged by `{tag}`: one of {}.", kinds.iter().map(|k| format!("\"{k}\"")).collect::<Vec<_>>().join(", ")),
        "default": default,
        "oneOf": one_of,
    }))
}

/// The scenario schema as a JSON value.
pub fn scenario_schema() -> Result<Value> {
    let sc =
        parse_scenario("name = \"x\"\n", "<minimal scenario>").context("the minimal scenario")?;
    let defaults = serde_json::to_value(sc.file()).context("serializing the default scenario")?;
    let Some(m) = defaults.as_object() else {
        bail!("the scenario does not serialize as a table")
    };
    for r in REQUIRED {
        if !m.contains_key(r) {
            bail!("required field {r} is not a field of the scenario");
        }
    }
    let default_variants = TAGGED_ENUMS
        .iter()
        .filter_map(|e| {
            let mut v = &defaults;
            for part in e.path.split('.') {
                v = v.get(part)?;
            }
            Some(format!("{}#{}", e.path, v.get(e.tag)?.as_str()?))
        })
        .collect();
    let ctx = Ctx {
        docs: field_docs(),
        prober: Prober::new(&defaults),
        default_variants,
    };
    let mut s = object(&ctx, "", m, &REQUIRED)?;
    for (name, like) in OPTIONAL_SECTIONS {
        let Some(v) = m.get(like) else {
            bail!("{name} takes the fields of {like}, which is no section of the scenario")
        };
        let mut sub = of_value(&ctx, like, v)?;
        let doc = ctx.docs.get(name).cloned().unwrap_or_default();
        sub["description"] = json!(format!(
            "{doc} The same fields as `[{like}]`, with the same defaults; the section is absent by default."
        ));
        s["properties"][name] = sub;
    }
    let top = s.as_object_mut().context("object schema")?;
    let mut out = Map::new();
    out.insert("$schema".into(), json!(DIALECT));
    out.insert("title".into(), json!("AEPS scenario"));
    out.insert(
        "description".into(),
        json!(format!(
            "Scenario file of the AEPS simulator (TOML), generated by aeps-cli {} from the parser's defaults. Every field but `name` is optional and defaults as shown.",
            env!("CARGO_PKG_VERSION")
        )),
    );
    out.append(top);
    out.insert("required".into(), json!(REQUIRED));
    Ok(Value::Object(out))
}

/// The schema as pretty JSON text ending in a newline, as `aeps-cli schema` prints it.
pub fn schema_text() -> Result<String> {
    let mut t = serde_json::to_string_pretty(&scenario_schema()?)?;
    t.push('\n');
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_model_is_one_of_liu_and_zeng() {
        let s = scenario_schema().unwrap();
        let pm = &s["properties"]["airframe"]["properties"]["power_model"];
        let kinds: Vec<&str> = pm["oneOf"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v["properties"]["kind"]["const"].as_str().unwrap())
            .collect();
        assert_eq!(kinds, ["liu", "zeng"]);
        assert_eq!(pm["default"]["kind"], "liu");
    }

    #[test]
    fn name_is_required_without_default() {
        let s = scenario_schema().unwrap();
        assert_eq!(s["required"], json!(["name"]));
        assert!(s["properties"]["name"].get("default").is_none());
        assert_eq!(s["properties"]["master_seed"]["type"], "integer");
        assert_eq!(
            s["properties"]["route"]["properties"]["length_m"]["type"],
            "number"
        );
    }
}
