//! Scenario files: TOML, deserialized into `deny_unknown_fields` types, then validated
//! into a typed [`Scenario`].
//!
//! Every error names the file, line, column and field path, and says what a valid
//! value looks like:
//!
//! ```text
//! scenarios/x.toml:42:1: power.battery.max_power_w: must be a finite number > 0, got -5
//! ```
//!
//! The power, airframe-model, EMS, wind and metric sections deserialize straight into
//! aeps-core's own configuration structs.

use crate::error::ConfigError;
pub use crate::error::ScenarioError;
use crate::fly::uav::AirframeConfig;
use crate::plan::PlannerConfig;
use crate::sense::lidar::LidarConfig;
use crate::world::WorldConfig;
use aeps_core::bus::PowerBudget;
use aeps_core::bus::PowerSystemConfig;
use aeps_core::ems::{PredictiveConfig, RuleBasedConfig};
use aeps_core::metrics::{AgilityConfig, ComplexityConfig};
use aeps_core::propulsion::AnyPowerModel;
use aeps_core::wind::WindConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Largest scenario file read (bytes).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// A scenario as written in TOML. Every section has documented defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name of the scenario (required).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Master seed: trial `i` uses seeds derived from `(master_seed, i)`. Default 1.
    #[serde(default = "default_seed")]
    pub master_seed: u64,
    /// The generated community.
    #[serde(default)]
    pub world: WorldConfig,
    /// The patrol route.
    #[serde(default)]
    pub route: RouteConfig,
    /// The UAV.
    #[serde(default)]
    pub airframe: AirframeConfig,
    /// The hybrid power system.
    #[serde(default)]
    pub power: PowerSystemConfig,
    /// Energy-management strategies.
    #[serde(default)]
    pub ems: EmsConfig,
    /// Planner and action modes.
    #[serde(default)]
    pub planner: PlannerConfig,
    /// The 3D lidar.
    #[serde(default)]
    pub lidar: LidarConfig,
    /// An optional upward-looking detector (`[upward_lidar]`, the same fields as
    /// `[lidar]`; its preset `"livox-mid70-up"` is a Livox Mid-70 looking straight up,
    /// 54.8..90 deg): scanned with the lidar at the lidar's rate (the two must be
    /// equal), its points join the lidar's before tracking. Absent by default, and in
    /// the shipped scenarios.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upward_lidar: Option<LidarConfig>,
    /// Time step, limits and logging rates.
    #[serde(default)]
    pub simulation: SimulationConfig,
    /// Wind field.
    #[serde(default)]
    pub wind: WindConfig,
    /// Metric references.
    #[serde(default)]
    pub metrics: MetricsConfig,
}

fn default_seed() -> u64 {
    1
}

/// The patrol route.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RouteConfig {
    /// Route length along the streets (m). Default 400.
    pub length_m: f64,
    /// Patrol altitude (m). Default 12.
    pub altitude_m: f64,
}

impl Default for RouteConfig {
    fn default() -> Self {
        RouteConfig {
            length_m: 400.0,
            altitude_m: 12.0,
        }
    }
}

/// The two energy-management strategies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EmsConfig {
    /// The normal case's rule-based strategy.
    pub rule_based: RuleBasedConfig,
    /// The AEPS case's predictive strategy.
    pub predictive: PredictiveConfig,
}

/// Simulation settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationConfig {
    /// Physics and controller step (s). Default 0.01.
    pub dt_s: f64,
    /// A mission not done by then ends as a timeout (s). Default 240.
    pub time_limit_s: f64,
    /// Rate of state frames sent to telemetry (Hz). Default 20.
    pub telemetry_hz: f64,
    /// Rate of lidar scans sent to telemetry (Hz). Default 2.
    pub lidar_log_hz: f64,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        SimulationConfig {
            dt_s: 0.01,
            time_limit_s: 240.0,
            telemetry_hz: 20.0,
            lidar_log_hz: 2.0,
        }
    }
}

/// Metric references.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Agility normalization.
    pub agility: AgilityConfig,
    /// Curvature resampling.
    pub complexity: ComplexityConfig,
}

/// A validated scenario: the file's content, every field checked, and the values
/// derived from it once ([`Scenario::budget`], [`Scenario::model`]). Built only by
/// [`validate`] (and the loaders that call it), so it cannot be changed after it was
/// checked; read its fields through `Deref` to [`ScenarioFile`].
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    file: ScenarioFile,
    flown_airframe: AirframeConfig,
    model: AnyPowerModel,
    budget: PowerBudget,
}

impl Scenario {
    /// The file's content as validated.
    #[must_use]
    pub fn file(&self) -> &ScenarioFile {
        &self.file
    }
    /// The airframe that flies: the file's, with its mass changed by the capacitor
    /// part's mass difference from the shipped part
    /// (`power.ultracapacitor.part`; [`aeps_core::ultracapacitor::UltracapacitorConfig::mass_change_kg`]).
    /// The file's `airframe` is the total with the shipped part, as written.
    #[must_use]
    pub fn flown_airframe(&self) -> &AirframeConfig {
        &self.flown_airframe
    }
    /// The flown airframe's power model ([`Scenario::flown_airframe`]).
    #[must_use]
    pub fn model(&self) -> &AnyPowerModel {
        &self.model
    }
    /// What the power system can deliver (P_max, capacitor peak, bus peak), derived
    /// once from `power`.
    #[must_use]
    pub fn budget(&self) -> &PowerBudget {
        &self.budget
    }
}

impl std::ops::Deref for Scenario {
    type Target = ScenarioFile;
    fn deref(&self) -> &ScenarioFile {
        &self.file
    }
}

fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let off = offset.min(src.len());
    let before = &src[..off];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(off, |i| off - i - 1) + 1;
    (line, col)
}

/// Span of a dotted field path in the TOML source: the key's value if present, else
/// the deepest table present (a missing field defaults; point at its section).
fn span_of(src: &str, field: &str) -> Option<std::ops::Range<usize>> {
    let doc = toml::de::DeTable::parse(src).ok()?;
    let mut table = doc.get_ref();
    let mut best: Option<std::ops::Range<usize>> = None;
    for part in field.split('.') {
        let (key, value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == part)?;
        best = Some(key.span());
        match value.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => return best,
        }
    }
    best
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Turn serde's "unknown field `x`, expected one of `a`, `b`" into a message that
/// names the nearest valid field.
fn improve_message(msg: &str) -> String {
    let first = msg.lines().next().unwrap_or(msg).trim().to_string();
    if let Some(rest) = first.strip_prefix("unknown field `") {
        let bad = rest.split('`').next().unwrap_or("");
        let expected: Vec<&str> = rest.split('`').skip(2).step_by(2).collect();
        let nearest = expected
            .iter()
            .map(|c| (levenshtein(bad, c), *c))
            .min_by_key(|(d, _)| *d);
        return match nearest {
            // A name that is nearly right: at most a third of its letters off.
            Some((d, best)) if 3 * d <= bad.chars().count().max(best.chars().count()) => {
                format!(
                    "unknown field `{bad}`; did you mean `{best}`? (valid fields: {})",
                    expected.join(", ")
                )
            }
            Some(_) => format!(
                "unknown field `{bad}` (valid fields: {})",
                expected.join(", ")
            ),
            None => format!("unknown field `{bad}` (this section takes no fields)"),
        };
    }
    first
}

/// Parse and validate scenario text. `file` names it in errors.
pub fn parse_scenario(src: &str, file: &str) -> Result<Scenario, ScenarioError> {
    let de = toml::Deserializer::parse(src).map_err(|e| {
        let (line, column) = e.span().map_or((0, 0), |s| line_col(src, s.start));
        ScenarioError {
            file: file.to_string(),
            line,
            column,
            path: String::new(),
            reason: format!("TOML syntax error: {}", e.message().trim()),
        }
    })?;
    let parsed: Result<ScenarioFile, _> = serde_path_to_error::deserialize(de);
    let sf = parsed.map_err(|e| {
        let mut path = e.path().to_string();
        let inner = e.into_inner();
        let mut span = inner.span();
        // A field that disagrees with its section's preset or part ("`range_m = 30`
        // disagrees with `preset = ...`") is reported at the section: point at the field.
        let msg = inner.message();
        if msg.contains("` disagrees with `")
            && let Some(field) = msg.strip_prefix('`').and_then(|r| r.split(" = ").next())
        {
            path = format!("{path}.{field}");
            span = span_of(src, &path).or(span);
        }
        let (line, column) = span.map_or((0, 0), |s| line_col(src, s.start));
        ScenarioError {
            file: file.to_string(),
            line,
            column,
            path: if path == "." { String::new() } else { path },
            reason: improve_message(inner.message()),
        }
    })?;
    validate(sf).map_err(|e| {
        let (line, column) = span_of(src, &e.path).map_or((0, 0), |s| line_col(src, s.start));
        ScenarioError {
            file: file.to_string(),
            line,
            column,
            path: e.path,
            reason: e.reason,
        }
    })
}

/// Read, parse and validate a scenario file.
pub fn load_scenario(path: &Path) -> Result<Scenario, ScenarioError> {
    let name = path.display().to_string();
    let err = |reason: String| ScenarioError {
        file: name.clone(),
        line: 0,
        column: 0,
        path: String::new(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read: {e}")))?;
    if meta.len() > MAX_SCENARIO_BYTES {
        return Err(err(format!(
            "file is {} bytes; scenario files are limited to {MAX_SCENARIO_BYTES} bytes",
            meta.len()
        )));
    }
    let src = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
    parse_scenario(&src, &name)
}

/// Longest scenario name (it names the run folder).
pub const MAX_NAME_LEN: usize = 64;

/// Check a scenario name: it becomes a folder name (`runs/<name>`), so it may hold
/// only ASCII letters, digits, `-`, `_` and `.`, must start with a letter or digit and
/// be at most [`MAX_NAME_LEN`] characters long; `..` and `/` can then never appear.
pub fn check_name(name: &str) -> Result<(), ConfigError> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
    let starts_ok = name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphanumeric());
    if !starts_ok || !name.chars().all(ok_char) || name.len() > MAX_NAME_LEN {
        return Err(ConfigError::new(
            "name",
            format!(
                "must be 1..={MAX_NAME_LEN} ASCII letters, digits, '-', '_' or '.', starting with a letter or digit (it names the run folder runs/<name>), got {name:?}"
            ),
        ));
    }
    Ok(())
}

/// `lo <= v <= hi` and finite, else an error naming `path`.
fn within(path: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ConfigError::new(
            path,
            format!("must be within {lo}..{hi}{unit}, got {v}"),
        ))
    }
}

/// A value given in place of a derived one must be finite and > 0.
fn positive_if_given(path: &str, v: Option<f64>) -> Result<(), ConfigError> {
    match v {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(ConfigError::new(
            path,
            format!("must be a finite number > 0 (or left out for the derived value), got {v}"),
        )),
        _ => Ok(()),
    }
}

/// A configuration error of another module, as a scenario error.
fn config(e: crate::Error) -> ConfigError {
    match e {
        crate::Error::Config(c) => c,
        other => ConfigError::new("", other.to_string()),
    }
}

/// The pure check of a parsed scenario: ranges, resource bounds and physical
/// feasibility; the values derived from it are built here, once.
pub fn validate(sf: ScenarioFile) -> Result<Scenario, ConfigError> {
    check_name(&sf.name)?;
    sf.world.validate().map_err(config)?;
    sf.lidar.validate().map_err(config)?;
    if let Some(u) = &sf.upward_lidar {
        u.validate_as("upward_lidar").map_err(config)?;
        if u.rate_hz.to_bits() != sf.lidar.rate_hz.to_bits() {
            return Err(ConfigError::new(
                "upward_lidar.rate_hz",
                format!(
                    "is {} Hz, but the upward lidar scans with the lidar, at lidar.rate_hz = {} Hz: give both the same rate",
                    u.rate_hz, sf.lidar.rate_hz
                ),
            ));
        }
    }
    let r = &sf.route;
    within("route.length_m", r.length_m, 20.0, 20_000.0, " m")?;
    if !(r.altitude_m.is_finite() && r.altitude_m > 1.0 && r.altitude_m < 120.0) {
        return Err(ConfigError::new(
            "route.altitude_m",
            format!("must be within 1..120 m, got {}", r.altitude_m),
        ));
    }
    sf.airframe.validate()?;
    sf.power
        .validate()
        .map_err(|e| config(crate::Error::core_in("power", e)))?;
    sf.wind
        .validate()
        .map_err(|e| config(crate::Error::core_in("wind", e)))?;
    sf.planner.validate()?;
    positive_if_given(
        "ems.predictive.precharge_power_w",
        sf.ems.predictive.precharge_power_w,
    )?;
    sf.ems
        .rule_based
        .validate()
        .map_err(|e| config(crate::Error::core_in("ems.rule_based", e)))?;
    sf.ems
        .predictive
        .validate()
        .map_err(|e| config(crate::Error::core_in("ems.predictive", e)))?;
    let s = &sf.simulation;
    within("simulation.dt_s", s.dt_s, 1e-4, 0.05, " s")?;
    if !(s.time_limit_s.is_finite() && s.time_limit_s > 1.0 && s.time_limit_s <= 3600.0) {
        return Err(ConfigError::new(
            "simulation.time_limit_s",
            format!("must be within 1..3600 s, got {}", s.time_limit_s),
        ));
    }
    for (f, v) in [
        ("simulation.telemetry_hz", s.telemetry_hz),
        ("simulation.lidar_log_hz", s.lidar_log_hz),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 1.0 / s.dt_s + 1e-9) {
            return Err(ConfigError::new(
                f,
                format!(
                    "must be > 0 and at most the physics rate {} Hz, got {v}",
                    1.0 / s.dt_s
                ),
            ));
        }
    }
    if sf.lidar.rate_hz > 1.0 / s.dt_s + 1e-9 {
        return Err(ConfigError::new(
            "lidar.rate_hz",
            format!("must be at most the physics rate {} Hz", 1.0 / s.dt_s),
        ));
    }
    let m = &sf.metrics.agility;
    positive_if_given("metrics.agility.power_reference_w", m.power_reference_w)?;
    for (f, v) in [
        (
            "metrics.agility.curvature_reference_per_m",
            m.curvature_reference_per_m,
        ),
        ("metrics.agility.safety_reference_m", m.safety_reference_m),
        (
            "metrics.complexity.sample_spacing_m",
            sf.metrics.complexity.sample_spacing_m,
        ),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ConfigError::new(
                f,
                format!("must be a finite number > 0, got {v}"),
            ));
        }
    }
    // The core's own ranges (upper bounds, the complexity's minimum speed).
    sf.metrics
        .agility
        .validate()
        .map_err(|e| config(crate::Error::core_in("metrics.agility", e)))?;
    sf.metrics
        .complexity
        .validate()
        .map_err(|e| config(crate::Error::core_in("metrics.complexity", e)))?;
    let mut airframe = sf.airframe;
    airframe.power_model = airframe
        .power_model
        .with_added_mass(sf.power.ultracapacitor.mass_change_kg());
    // A named capacitor part changes the airframe's mass: say so in its errors.
    let with_part = |e: ConfigError| {
        let c = &sf.power.ultracapacitor;
        if c.module().is_none() {
            return e;
        }
        ConfigError::new(
            e.path,
            format!(
                "{} (the airframe as flown with power.ultracapacitor.part = \"{}\", {} x {} cells: {:+.4} kg from the shipped part)",
                e.reason,
                c.part,
                c.series_cells,
                c.parallel_cells,
                c.mass_change_kg()
            ),
        )
    };
    let model = AnyPowerModel::new(&airframe.power_model)
        .map_err(|e| with_part(config(crate::Error::core_in("airframe.power_model", e))))?;
    aeps_core::feasibility::check_hover_feasible(&model, &sf.power)
        .map_err(|e| with_part(config(crate::Error::from(e))))?;
    let budget = sf.power.budget();
    Ok(Scenario {
        file: sf,
        flown_airframe: airframe,
        model,
        budget,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_scenario_gets_defaults() {
        let s = parse_scenario("name = \"t\"\n", "t.toml").unwrap();
        assert_eq!(s.simulation.dt_s, 0.01);
        assert_eq!(s.budget().p_max_w, 160.0);
        assert_eq!(s.budget().bus_peak_w, 460.0);
    }

    #[test]
    fn unknown_field_names_nearest() {
        let e = parse_scenario("name = \"t\"\n[power.battery]\nmax_pwer_w = 3\n", "t.toml")
            .unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(e.reason.contains("did you mean `max_power_w`"), "{e}");
        assert!(e.path.contains("power.battery"), "{e}");
    }

    #[test]
    fn unrelated_unknown_field_gets_no_made_up_suggestion() {
        let e = parse_scenario("name = \"t\"\n[visuals]\ncolor = 1\n", "t.toml").unwrap_err();
        assert!(
            e.reason
                .starts_with("unknown field `visuals` (valid fields: "),
            "{e}"
        );
        assert!(!e.reason.contains("did you mean"), "{e}");
    }

    #[test]
    fn metrics_configs_are_validated_by_the_core_with_the_section_prefix() {
        let e = parse_scenario(
            "name = \"t\"\n[metrics.complexity]\nmin_speed_mps = -1.0\n",
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(e.path, "metrics.complexity.min_speed_mps", "{e}");
        let e = parse_scenario(
            "name = \"t\"\n[metrics.agility]\nsafety_reference_m = 1e9\n",
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(e.path, "metrics.agility.safety_reference_m", "{e}");
    }

    #[test]
    fn out_of_range_points_at_the_key() {
        let e = parse_scenario(
            "name = \"t\"\n\n[power.battery]\nmax_power_w = -5.0\n",
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.path.as_str()),
            (4, "power.battery.max_power_w"),
            "{e}"
        );
        assert!(e.reason.contains("-5"), "{e}");
    }

    #[test]
    fn derived_figures_follow_the_bus_and_a_given_value_wins() {
        use aeps_core::ems::PredictiveStrategy;
        let s = parse_scenario(
            "name = \"t\"\n[power.battery]\nmax_power_w = 100.0\n",
            "t.toml",
        )
        .unwrap();
        assert_eq!(s.budget().p_max_w, 130.0);
        assert_eq!(s.budget().bus_peak_w, 430.0);
        let bus = aeps_core::bus::PowerBus::new(&s.power, 0.0)
            .unwrap()
            .state(0.01);
        let derived = PredictiveStrategy::new(s.ems.predictive).unwrap();
        assert_eq!(derived.precharge_power_w(&bus), 130.0, "all of P_max");
        assert_eq!(s.metrics.agility.power_reference(s.budget()), 430.0);
        let given = parse_scenario(
            "name = \"t\"\n[power.battery]\nmax_power_w = 100.0\n[ems.predictive]\nprecharge_power_w = 50.0\n[metrics.agility]\npower_reference_w = 460.0\n",
            "t.toml",
        )
        .unwrap();
        let strategy = PredictiveStrategy::new(given.ems.predictive).unwrap();
        assert_eq!(strategy.precharge_power_w(&bus), 50.0);
        assert_eq!(given.metrics.agility.power_reference(given.budget()), 460.0);
        let e = parse_scenario(
            "name = \"t\"\n[ems.predictive]\nprecharge_power_w = -1.0\n",
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.path.as_str()),
            (3, "ems.predictive.precharge_power_w"),
            "{e}"
        );
    }

    #[test]
    fn a_capacitor_part_sets_its_values_and_the_flown_mass() {
        use aeps_core::propulsion::PowerModel;
        use aeps_core::ultracapacitor::CapacitorPart;
        let s = parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\npart = \"maxwell-bcap0025\"\nparallel_cells = 8\n",
            "t.toml",
        )
        .unwrap();
        let c = &s.power.ultracapacitor;
        assert_eq!(c.part, CapacitorPart::MaxwellBcap0025);
        assert!((c.capacitance_f - 200.0).abs() < 1e-12 && (c.max_current_a - 36.0).abs() < 1e-12);
        // The file's airframe is the total with the shipped part (95 g); 8 x 7.5 g fly.
        assert_eq!(s.airframe, AirframeConfig::default());
        assert!((s.model().mass_kg() - (0.9 - 0.095 + 0.060)).abs() < 1e-12);
        let flown = flown_mass(s.flown_airframe());
        assert!((flown - s.model().mass_kg()).abs() < 1e-12);
        // Written out and read back, it is the same scenario (no second mass change).
        let text = toml::to_string(s.file()).unwrap();
        let back = parse_scenario(&text, "back.toml").unwrap();
        assert_eq!(back, s);
        // The shipped part changes nothing; custom is as written.
        let shipped = parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\npart = \"aeps-paper-lic-1000f\"\n",
            "t.toml",
        )
        .unwrap();
        assert_eq!(shipped.model().mass_kg(), 0.9);
        let default = parse_scenario("name = \"t\"\n", "t.toml").unwrap();
        assert_eq!(
            shipped.power.ultracapacitor,
            aeps_core::ultracapacitor::UltracapacitorConfig {
                part: CapacitorPart::AepsPaperLic1000F,
                ..default.power.ultracapacitor
            }
        );
    }

    fn flown_mass(a: &AirframeConfig) -> f64 {
        use aeps_core::propulsion::PowerModel;
        AnyPowerModel::new(&a.power_model).unwrap().mass_kg()
    }

    #[test]
    fn a_field_that_disagrees_with_its_part_and_an_unknown_part_are_refused() {
        let e = parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\npart = \"maxwell-bcap0310\"\ncapacitance_f = 300.0\n",
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.path.as_str()),
            (4, "power.ultracapacitor.capacitance_f"),
            "{e}"
        );
        assert!(
            e.reason
                .contains("`capacitance_f = 300` disagrees with `part = \"maxwell-bcap0310\"`")
                && e.reason.contains("set `part = \"custom\"`"),
            "{e}"
        );
        // The part's own value may be repeated (a written-out scenario reads back).
        parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\npart = \"maxwell-bcap0310\"\ncapacitance_f = 310.0\n",
            "t.toml",
        )
        .unwrap();
        let e = parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\npart = \"bcap0310\"\n",
            "t.toml",
        )
        .unwrap_err();
        assert!(e.reason.contains("maxwell-bcap0310"), "{e}");
        assert_eq!(e.line, 3, "{e}");
        let e = parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\nseries_cells = 2\n",
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.path.as_str()),
            (3, "power.ultracapacitor.series_cells"),
            "{e}"
        );
        // A part too heavy to hover is refused, naming the part.
        let e = parse_scenario(
            "name = \"t\"\n[power.ultracapacitor]\npart = \"maxwell-bcap1200\"\nparallel_cells = 20\n",
            "t.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("hover"), "{e}");
    }

    #[test]
    fn names_that_are_not_folder_names_are_refused() {
        for bad in ["../../etc", "a/b", "", ".hidden", "-x", "with space", "é"] {
            let src = format!("name = {bad:?}\n");
            let e = parse_scenario(&src, "t.toml").unwrap_err();
            assert_eq!((e.line, e.path.as_str()), (1, "name"), "{bad:?}: {e}");
            assert!(e.reason.contains("names the run folder"), "{bad:?}: {e}");
        }
        for good in ["high", "paper-literal", "a.b_c-1", "X"] {
            parse_scenario(&format!("name = {good:?}\n"), "t.toml").unwrap();
        }
    }
}
