//! The result columns, declared once.
//!
//! [`COLUMNS`] lists every column of `trials.csv` with its unit, its meaning and where
//! its value comes from: a field of the mission's [`MissionResult`], or a fact of the
//! run ([`RowContext`]: the MCAP path, the ablation, the scenario). From that one list
//! come the writer ([`trials_csv`]), the reader ([`parse_trials_csv`], for `merge`,
//! `run --resume` and `report`), the numbers that `summary.json` aggregates
//! ([`summary_metrics`]) and the reference `docs/trials-columns.md` ([`markdown`]; a
//! test fails when the committed file differs).
//!
//! Writing and reading are exact: a float is written by `serde_json` in its shortest
//! round-trip form (NaN as an empty cell) and read back to the same bits, so a folder's
//! rows, read back, write the same bytes again.

use crate::csv;
use aeps_sim::mission::{MissionResult, Outcome};
use aeps_sim::plan::Case;
use anyhow::{Result, bail};
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::sync::LazyLock;

/// What a row holds besides the mission's result: facts of the run.
#[derive(Clone, Copy, Debug)]
pub struct RowContext<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// True when the run writes an MCAP log per mission.
    pub mcap: bool,
}

/// One column of trials.csv.
#[derive(Clone, Copy)]
pub struct Column {
    /// Header name.
    pub name: &'static str,
    /// Unit (`-` when there is none).
    pub unit: &'static str,
    /// What the value is.
    pub meaning: &'static str,
    /// True for a number (a metric can be made of it).
    pub numeric: bool,
    source: Source,
}

#[derive(Clone, Copy)]
enum Source {
    /// A field of the mission's result.
    Result {
        write: fn(&MissionResult) -> String,
        number: fn(&MissionResult) -> Option<f64>,
    },
    /// A fact of the run.
    Run(fn(&MissionResult, &RowContext<'_>) -> String),
}

impl std::fmt::Debug for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Column")
            .field("name", &self.name)
            .field("unit", &self.unit)
            .finish_non_exhaustive()
    }
}

impl Column {
    /// The cell of this column in the row of `r`, as trials.csv writes it.
    #[must_use]
    pub fn cell(&self, r: &MissionResult, ctx: &RowContext<'_>) -> String {
        match self.source {
            Source::Result { write, .. } => write(r),
            Source::Run(write) => write(r, ctx),
        }
    }

    /// The value as a number, for statistics and plots; `None` for a text column.
    #[must_use]
    pub fn number(&self, r: &MissionResult) -> Option<f64> {
        match self.source {
            Source::Result { number, .. } => number(r),
            Source::Run(_) => None,
        }
    }
}

/// A value of a result field as a trials.csv cell.
trait CellValue: Sized {
    /// True for numbers.
    const NUMERIC: bool;
    fn write(&self) -> String;
    /// The value of a cell; the error says what the text is not.
    fn read(text: &str) -> Result<Self, String>;
    fn number(&self) -> Option<f64> {
        None
    }
}

impl CellValue for f64 {
    const NUMERIC: bool = true;
    fn write(&self) -> String {
        // serde_json writes the shortest text that reads back to the same bits; NaN
        // (JSON null) is an empty cell.
        if self.is_finite() {
            serde_json::to_string(self).unwrap_or_default()
        } else {
            String::new()
        }
    }
    fn read(text: &str) -> Result<Self, String> {
        if text.is_empty() {
            return Ok(f64::NAN);
        }
        text.parse().map_err(|_| "a number".to_string())
    }
    fn number(&self) -> Option<f64> {
        Some(*self)
    }
}

macro_rules! whole_number {
    ($($t:ty),*) => {$(
        impl CellValue for $t {
            const NUMERIC: bool = true;
            fn write(&self) -> String {
                self.to_string()
            }
            fn read(text: &str) -> Result<Self, String> {
                text.parse().map_err(|_| "a whole number".to_string())
            }
            fn number(&self) -> Option<f64> {
                Some(*self as f64)
            }
        }
    )*};
}
whole_number!(u32, u64);

impl CellValue for String {
    const NUMERIC: bool = false;
    fn write(&self) -> String {
        csv::field(self)
    }
    fn read(text: &str) -> Result<Self, String> {
        Ok(text.to_string())
    }
}

/// An enum by its serde name (the name `name()` gives).
fn read_name<T: DeserializeOwned>(text: &str) -> Result<T, String> {
    T::deserialize(serde::de::value::StrDeserializer::<serde::de::value::Error>::new(text))
        .map_err(|e| e.to_string())
}

/// Enums written by `name()` and read by their serde name (the same spelling).
macro_rules! by_name {
    ($($t:ty),*) => {$(
        impl CellValue for $t {
            const NUMERIC: bool = false;
            fn write(&self) -> String {
                self.name().to_string()
            }
            fn read(text: &str) -> Result<Self, String> {
                read_name(text)
            }
        }
    )*};
}
by_name!(Case, Outcome);

/// [`CellValue::NUMERIC`] of the field `field` reads.
const fn numeric<T: CellValue>(_field: fn(&MissionResult) -> &T) -> bool {
    T::NUMERIC
}

fn read_cell<T: CellValue>(cell: Option<(&Column, &String)>) -> Result<T, String> {
    let Some((c, text)) = cell else {
        return Err("a row ends early".into());
    };
    T::read(text).map_err(|what| {
        if what.starts_with('a') {
            format!("column {}: {text:?} is not {what}", c.name)
        } else {
            format!("column {}: {what}", c.name)
        }
    })
}

/// Declares [`COLUMNS`] and the reader of a row's result from one list: the result's
/// fields (`name, unit, meaning;`), then, after `---`, the run's columns
/// (`name, unit, meaning, writer;`). A field of [`MissionResult`] missing from the
/// list does not compile.
macro_rules! trials_columns {
    (
        $( $field:ident, $unit:literal, $meaning:literal; )*
        ---
        $( $run:ident, $run_unit:literal, $run_meaning:literal, $write:expr; )*
    ) => {
        /// Every column of trials.csv, in file order: the mission's result, then the
        /// facts of the run.
        pub static COLUMNS: &[Column] = &[
            $(Column {
                name: stringify!($field),
                unit: $unit,
                meaning: $meaning,
                numeric: numeric(|r| &r.$field),
                source: Source::Result {
                    write: |r| CellValue::write(&r.$field),
                    number: |r| CellValue::number(&r.$field),
                },
            },)*
            $(Column {
                name: stringify!($run),
                unit: $run_unit,
                meaning: $run_meaning,
                numeric: false,
                source: Source::Run($write),
            },)*
        ];

        /// The result a row's cells were written from (cells in [`COLUMNS`] order).
        fn read_result(cells: &[String]) -> Result<MissionResult, String> {
            let mut cells = COLUMNS.iter().zip(cells);
            Ok(MissionResult {
                $($field: read_cell(cells.next())?,)*
                // Decisions are not in trials.csv: they are in decisions.csv.
                decisions: Vec::new(),
                encounter_records: Vec::new(),
            })
        }
    };
}

trials_columns! {
    trial, "-", "Trial index, from 0; trial i of both cases flies the same world (paired trials)";
    seed, "-", "Trial seed, derived from the master seed and the trial index: every random draw of the trial is keyed by it";
    case, "-", "The case flown: a rung of the ladder (`passive`, `normal`, `normal-geometry`, `greedy`, `aeps`, `oracle`) or an AEPS variant (`aeps:no-precharge`, `aeps:no-reserve`, `aeps:physics`, `aeps:reactive-max`); README, \"Cases\"";
    outcome, "-", "How the mission ended: `success` (route completed), `collision`, `timeout`, `energy_depleted` or `numerical_fault`";
    duration_s, "s", "Mission duration, in simulation time";
    route_length_m, "m", "Length of the patrol route";
    route_done_m, "m", "Arc length of the route completed";
    safety_min_m, "m", "Safety S: the smallest distance between the UAV hull and any collider (the ground included) over the mission; 0 after a collision";
    safety_static_m, "m", "Smallest distance to a building";
    safety_vehicle_m, "m", "Smallest distance to a vehicle";
    safety_falling_m, "m", "Smallest distance to a falling object";
    safety_uav_m, "m", "Smallest distance to another UAV";
    safety_dynamic_m, "m", "Smallest distance to any dynamic obstacle (vehicle, falling object, other UAV)";
    curvature_mean_per_m, "1/m", "Mean Menger curvature of the flown path, resampled every 0.5 m of arc length, samples slower than 1.5 m/s skipped (`metrics.complexity`)";
    curvature_var, "1/m^2", "Variance of that curvature: the paper's trajectory complexity C";
    curvature_max_per_m, "1/m", "Largest curvature of the flown path";
    power_mean_w, "W", "Mean electrical power drawn at the bus";
    power_peak_w, "W", "Peak electrical power drawn at the bus";
    agility, "-", "Agility A = P_peak / P_ref + C_max / C_ref + max(S_min, 0) / S_ref, the references from `metrics.agility` (defaults: the bus peak power, 1 1/m, 3 m; DESIGN.md section 5)";
    energy_fuel_cell_j, "J", "Energy the fuel cell delivered to the bus";
    energy_battery_j, "J", "Energy the battery delivered to the bus (net of charging)";
    energy_capacitor_j, "J", "Energy the capacitor delivered to the bus (net; negative when it ended fuller)";
    hydrogen_g, "g", "Hydrogen the fuel cell used";
    losses_j, "J", "Energy lost in the converters and the sources' internal resistance: with hydrogen_g and battery_used_mah, what preparing the bus costs";
    battery_used_mah, "mAh", "Battery charge used: initial minus final state of charge times capacity (negative when it ended fuller)";
    unmet_energy_j, "J", "Load energy the bus could not serve";
    time_above_p_max_s, "s", "Time with the load above P_max (fuel cell and battery peak): the capacitor had to help";
    cap_soc_at_manoeuvre, "0..1", "Mean capacitor state of charge when an avoidance started (empty when none started)";
    cap_soc_end, "0..1", "Capacitor state of charge at the end";
    encounters, "count", "Dynamic obstacles that came within lidar range";
    avoidances, "count", "Avoidance plans started";
    fallbacks, "count", "Avoidances of a mode-table case (normal-geometry, greedy, aeps and variants, oracle) that found no candidate passing its tests and flew the fixed normal mode";
    replans, "count", "Replans";
    mode_clearance_mean_m, "m", "Mean clearance of the avoidance modes chosen (empty when none)";
    mode_speed_mean_mps, "m/s", "Mean speed of the avoidance modes chosen (empty when none)";
    power_bound_steps, "count", "Control steps in which the power the bus could deliver bound the acceleration";
    tilt_bound_steps, "count", "Control steps in which the tilt limit bound the acceleration";
    smoother_solved, "count", "Avoidance plans the QP smoother solved";
    smoother_failed, "count", "Avoidance plans the smoother did not solve (the geometric plan was flown, or a safe stop when that was predicted to hit)";
    smoother_fallbacks, "count", "Smoother solves that fell back from the structured solver to Clarabel (counted in smoother_solved or smoother_failed by Clarabel's outcome)";
    safe_stops, "count", "Replans that fell back to the safe stop (brake and climb)";
    infeasible_plans, "count", "Plans whose knot accelerations exceed their mode's limit; zero by construction, counted to prove it";
    predictor_mae_w, "W", "Mean absolute error of the plan's predicted power against the power flown (empty without a prediction)";
    predictor_errors, "count", "Predictions that failed (a candidate whose prediction fails is rejected by the gate; a plan whose prediction fails carries none)";
    smoother_problem_errors, "count", "Avoidance QPs that could not be built from the plan (the geometric plan was flown; also counted in smoother_failed)";
    threat_replans, "count", "Threat replans, each a row of decisions.csv";
    energy_gate_bound, "count", "Threat replans at which the energy test rejected a candidate that passed margin, curvature and peak";
    precharge_changed_choice, "count", "Threat replans at which the gate with the no-pre-charge projection, at the same state, would have chosen another mode";
    planner_miss, "0/1", "1 when the collision that ended the mission was a planner miss: the obstacle hit (the dynamic obstacle of the touched class nearest the UAV) had been first tracked at least 2 s before (a track is associated, at its first sight, with the dynamic obstacle whose centre is nearest, within its bounding radius plus 2 m: ground truth, for this metric only; an obstacle's first track is the earliest first sight of any of its tracks), no later than the adoption of the plan being flown, and that plan was predicted clear of it: a patrol plan (the planner judged no track a threat), or an avoidance, fallback or safe stop whose predicted margin (the planner's: centre distance less track and hull radii, the track's motion predicted as the planner predicts it) to every track of that obstacle handed to the planner was at least 0 (none handed over counts as clear)";
    planner_miss_class, "-", "Class of the obstacle of a planner miss: `vehicle`, `falling_object` or `uav` (empty without a miss)";
    miss_warning_s, "s", "Time from the first track of a planner miss's obstacle to the collision (empty without a miss)";
    detail, "-", "What happened, for collisions and faults (empty otherwise)";
    ---
    mcap, "-", "The mission's MCAP log, relative to the run folder (`mcap/trial-NNNNN-<case>.mcap`, `:` of a variant's name as `-`); empty when the run was `--no-mcap`",
        |r, ctx| if ctx.mcap { mcap_name(r.trial, r.case) } else { String::new() };
    scenario, "-", "The scenario's name",
        |_, ctx| csv::field(ctx.scenario);
}

/// The column named `name`.
#[must_use]
pub fn column(name: &str) -> Option<&'static Column> {
    COLUMNS.iter().find(|c| c.name == name)
}

/// The header line of trials.csv (without the newline).
#[must_use]
pub fn header_line() -> String {
    COLUMNS.iter().map(|c| c.name).collect::<Vec<_>>().join(",")
}

/// The name of a mission: its MCAP file name without folder and extension,
/// `trial-00000-aeps` (`trial-00000-aeps-no-precharge` for `aeps:no-precharge`).
#[must_use]
pub fn mission_id(trial: u64, case: Case) -> String {
    format!("trial-{trial:05}-{}", case.file_stem())
}

/// MCAP file name of a mission, relative to the run folder (the `mcap` column).
#[must_use]
pub fn mcap_name(trial: u64, case: Case) -> String {
    format!("mcap/{}.mcap", mission_id(trial, case))
}

/// trials.csv text: the header and one row per result, in key order.
#[must_use]
pub fn trials_csv(ctx: &RowContext<'_>, results: &BTreeMap<(u64, Case), MissionResult>) -> String {
    let mut out = header_line();
    out.push('\n');
    for r in results.values() {
        let row: Vec<String> = COLUMNS.iter().map(|c| c.cell(r, ctx)).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// One row of trials.csv: the mission's result and its MCAP path (relative to the
/// run folder, empty when the run wrote no MCAP).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRow {
    /// The result the row was written from.
    pub result: MissionResult,
    /// `mcap` column: `mcap/trial-NNNNN-<case>.mcap`, or empty.
    pub mcap: String,
}

/// Parse trials.csv text back into rows. The header must be exactly [`COLUMNS`]; an
/// empty number cell is NaN (the writer leaves NaN empty). `file` names the text in
/// errors. The run's columns other than `mcap` are not read: [`trials_csv`] of the
/// rows, with the run's [`RowContext`], tells whether they agree.
pub fn parse_trials_csv(text: &str, file: &str) -> Result<Vec<TrialRow>> {
    let records = csv::records(text, file)?;
    let Some((_, header)) = records.first() else {
        bail!(
            "{file}: empty file (expected the header line {})",
            header_line()
        );
    };
    if header
        .iter()
        .map(String::as_str)
        .ne(COLUMNS.iter().map(|c| c.name))
    {
        bail!(
            "{file}: header is not the trials.csv layout of this aeps-cli\n  found:    {}\n  expected: {}",
            header.join(","),
            header_line()
        );
    }
    let mcap = COLUMNS.iter().position(|c| c.name == "mcap");
    records
        .iter()
        .skip(1)
        .map(|(line, rec)| {
            if rec.len() != COLUMNS.len() {
                bail!(
                    "{file}:{line}: {} fields, expected {}",
                    rec.len(),
                    COLUMNS.len()
                );
            }
            let result = read_result(rec).map_err(|e| anyhow::anyhow!("{file}:{line}: {e}"))?;
            Ok(TrialRow {
                result,
                mcap: mcap.map(|i| rec[i].clone()).unwrap_or_default(),
            })
        })
        .collect()
}

/// A per-mission number that summary.json aggregates per case.
#[derive(Clone, Copy, Debug)]
pub struct Metric {
    /// Name (a trials.csv column, or a derived metric).
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub meaning: &'static str,
    value: MetricValue,
}

#[derive(Clone, Copy)]
enum MetricValue {
    Column(&'static Column),
    Derived(fn(&MissionResult) -> f64),
}

impl std::fmt::Debug for MetricValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Column(c) => write!(f, "Column({})", c.name),
            Self::Derived(_) => f.write_str("Derived"),
        }
    }
}

impl Metric {
    /// The metric's value in a result (NaN when it is not measured).
    #[must_use]
    pub fn value(&self, r: &MissionResult) -> f64 {
        match self.value {
            MetricValue::Column(c) => c.number(r).unwrap_or(f64::NAN),
            MetricValue::Derived(f) => f(r),
        }
    }
}

/// The value of a per-class clearance column for a mission that succeeded; NaN for
/// the others, and when the class was never near (the column is -1 then).
fn success_clearance(r: &MissionResult, m: f64) -> f64 {
    if r.outcome == Outcome::Success && m >= 0.0 {
        m
    } else {
        f64::NAN
    }
}

/// The least of two clearances that were measured (-1: never near).
fn least_measured(a: f64, b: f64) -> f64 {
    match (a >= 0.0, b >= 0.0) {
        (true, true) => a.min(b),
        (true, false) => a,
        (false, true) => b,
        (false, false) => -1.0,
    }
}

/// Metrics that are no column of trials.csv.
static DERIVED_METRICS: [Metric; 7] = [
    Metric {
        name: "duration_success_s",
        unit: "s",
        meaning: "duration_s of the missions that succeeded (not measured for the others, so that a crash does not shorten the mean); the paper's mission duration",
        value: MetricValue::Derived(|r| {
            if r.outcome == Outcome::Success {
                r.duration_s
            } else {
                f64::NAN
            }
        }),
    },
    Metric {
        name: "success",
        unit: "0/1",
        meaning: "1 when the mission completed its route without collision",
        value: MetricValue::Derived(|r| f64::from(u8::from(r.outcome == Outcome::Success))),
    },
    Metric {
        name: "collided",
        unit: "0/1",
        meaning: "1 when the mission ended in a collision (collisions are their own row, not zeros folded into safety)",
        value: MetricValue::Derived(|r| f64::from(u8::from(r.outcome == Outcome::Collision))),
    },
    Metric {
        name: "safety_success_m",
        unit: "m",
        meaning: "Safety S of the missions that succeeded: the smallest hull distance to any collider; the paper's safety",
        value: MetricValue::Derived(|r| success_clearance(r, r.safety_min_m)),
    },
    Metric {
        name: "safety_moving_success_m",
        unit: "m",
        meaning: "Smallest distance to a moving obstacle (vehicle or other UAV) of the missions that succeeded and met one (the paper's Fig. 6, avoiding moving objects)",
        value: MetricValue::Derived(|r| {
            success_clearance(r, least_measured(r.safety_vehicle_m, r.safety_uav_m))
        }),
    },
    Metric {
        name: "safety_static_success_m",
        unit: "m",
        meaning: "Smallest distance to a building of the missions that succeeded (Fig. 6, static objects)",
        value: MetricValue::Derived(|r| success_clearance(r, r.safety_static_m)),
    },
    Metric {
        name: "safety_falling_success_m",
        unit: "m",
        meaning: "Smallest distance to a falling object of the missions that succeeded and met one (Fig. 6, falling objects)",
        value: MetricValue::Derived(|r| success_clearance(r, r.safety_falling_m)),
    },
];

/// The metrics summary.json aggregates per case, in summary order. Each bootstrap
/// is seeded from the master seed and the names it compares, so adding a case or a
/// metric changes no other interval.
pub const SUMMARY_METRICS: [&str; 29] = [
    "success",
    "collided",
    "safety_success_m",
    "safety_moving_success_m",
    "safety_static_success_m",
    "safety_falling_success_m",
    "safety_min_m",
    "curvature_var",
    "curvature_mean_per_m",
    "curvature_max_per_m",
    "power_mean_w",
    "power_peak_w",
    "agility",
    "duration_success_s",
    "duration_s",
    "time_above_p_max_s",
    "unmet_energy_j",
    "cap_soc_at_manoeuvre",
    "energy_battery_j",
    "energy_capacitor_j",
    "hydrogen_g",
    "losses_j",
    "battery_used_mah",
    "encounters",
    "avoidances",
    "mode_clearance_mean_m",
    "mode_speed_mean_mps",
    "threat_replans",
    "energy_gate_bound",
];

/// The metric named `name`: a numeric column of trials.csv or a derived metric.
#[must_use]
pub fn metric(name: &str) -> Option<Metric> {
    if let Some(m) = DERIVED_METRICS.iter().find(|m| m.name == name) {
        return Some(*m);
    }
    let c = column(name).filter(|c| c.numeric)?;
    Some(Metric {
        name: c.name,
        unit: c.unit,
        meaning: c.meaning,
        value: MetricValue::Column(c),
    })
}

/// [`SUMMARY_METRICS`] as metrics.
#[must_use]
pub fn summary_metrics() -> &'static [Metric] {
    static METRICS: LazyLock<Vec<Metric>> = LazyLock::new(|| {
        SUMMARY_METRICS
            .iter()
            .map(|n| metric(n).unwrap_or_else(|| panic!("summary metric {n} is no metric")))
            .collect()
    });
    &METRICS
}

/// `docs/trials-columns.md`: the columns of trials.csv and the metrics of
/// summary.json, from [`COLUMNS`] and [`SUMMARY_METRICS`].
#[must_use]
pub fn markdown() -> String {
    let mut o = String::from(
        "# trials.csv columns\n\n\
         <!-- Generated from crates/aeps-cli/src/columns.rs; do not edit. Regenerate with\n\
         `UPDATE_DOCS=1 cargo test -p aeps-cli --test integration columns_reference::`. -->\n\n\
         `trials.csv` in a run folder has one row per finished mission, in (trial, case)\n\
         order, with these columns. An empty number is NaN: not measured (no avoidance\n\
         started, no prediction made). Text is quoted (RFC 4180) when it holds a comma, a\n\
         quote or a newline. Numbers are written in their shortest form that reads back to\n\
         the same bits, so `merge`, `run --resume` and `report` read exactly what was\n\
         written.\n\n\
         | column | unit | meaning |\n|---|---|---|\n",
    );
    markdown_rows(&mut o, COLUMNS.iter().map(|c| (c.name, c.unit, c.meaning)));
    o.push_str(
        "\n## summary.json metrics\n\n\
         `summary.json` aggregates these per case (`cases.<case>.metrics.<metric>`: values\n\
         used, mean, median, standard deviation, 95 % percentile-bootstrap interval of the\n\
         mean, which stays within the values' range) and compares cases over paired\n\
         trials (`comparisons[]`: each case against normal and against the rung below,\n\
         `relative_change.<metric>` = mean(case) / mean(other) - 1 and the success and\n\
         collision differences, with seeded paired bootstrap intervals;\n\
         `relative_change` at the top level is AEPS against normal).\n\n\
         | metric | unit | meaning |\n|---|---|---|\n",
    );
    markdown_rows(
        &mut o,
        summary_metrics()
            .iter()
            .map(|m| (m.name, m.unit, m.meaning)),
    );
    o
}

/// One row `| `name` | unit | meaning |` per column of a generated column reference
/// (`|` in a unit or meaning escaped).
pub(crate) fn markdown_rows<'a>(
    o: &mut String,
    rows: impl Iterator<Item = (&'a str, &'a str, &'a str)>,
) {
    let cell = |s: &str| s.replace('|', "\\|");
    for (name, unit, meaning) in rows {
        o.push_str(&format!(
            "| `{name}` | {} | {} |\n",
            cell(unit),
            cell(meaning)
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_every_summary_metric_is_a_number() {
        let mut names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), COLUMNS.len(), "a column is declared twice");
        assert_eq!(summary_metrics().len(), SUMMARY_METRICS.len());
        for n in ["case", "outcome", "detail", "mcap", "scenario"] {
            assert!(metric(n).is_none(), "{n} is no number");
        }
    }

    #[test]
    fn bad_header_is_refused() {
        let e = parse_trials_csv("trial,seed\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("header"), "{e}");
    }

    #[test]
    fn a_bad_cell_names_its_column() {
        let mut row: Vec<String> = COLUMNS
            .iter()
            .map(|c| match c.name {
                "case" => "aeps".into(),
                "outcome" => "success".into(),
                _ => "1".into(),
            })
            .collect();
        row[COLUMNS.iter().position(|c| c.name == "encounters").unwrap()] = "1.5".into();
        let text = format!("{}\n{}\n", header_line(), row.join(","));
        let e = parse_trials_csv(&text, "t.csv").unwrap_err().to_string();
        assert!(
            e.contains("t.csv:2: column encounters: \"1.5\" is not a whole number"),
            "{e}"
        );
        row[COLUMNS.iter().position(|c| c.name == "encounters").unwrap()] = "1".into();
        row[2] = "fast".into();
        let text = format!("{}\n{}\n", header_line(), row.join(","));
        let e = parse_trials_csv(&text, "t.csv").unwrap_err().to_string();
        assert!(e.contains("column case: unknown case \"fast\""), "{e}");
    }

    /// A row with every awkward value the writer can produce reads back into a result
    /// that is written back to the very same text.
    #[test]
    fn awkward_row_round_trips_through_trials_csv() {
        let awkward = [
            ("unmet_energy_j", "1.4221100030908914e-9"),
            ("energy_capacitor_j", "-0.0"),
            ("curvature_var", "1e+16"),
            ("power_mean_w", "92.11156832561642"),
            ("predictor_mae_w", ""),
        ];
        // Other numeric cells are whole numbers: an integer column keeps them, a float
        // column is written back as `N.0`; the second round must then be exact.
        let row: Vec<String> = COLUMNS
            .iter()
            .enumerate()
            .map(|(i, c)| match c.name {
                "trial" => "3".into(),
                "seed" => u64::MAX.to_string(),
                "case" => "aeps".into(),
                "outcome" => "collision".into(),
                "detail" => "\"hit \"\"vehicle 2\"\", at 3 m\nsecond line\"".into(),
                "mcap" => "mcap/trial-00003-aeps.mcap".into(),
                "ablation" => "none".into(),
                "scenario" => "low".into(),
                c => awkward
                    .iter()
                    .find(|(k, _)| *k == c)
                    .map_or_else(|| i.to_string(), |(_, v)| v.to_string()),
            })
            .collect();
        let ctx = RowContext {
            scenario: "low",
            mcap: true,
        };
        let round = |text: &str| {
            let rows = parse_trials_csv(text, "t.csv").unwrap();
            let results: BTreeMap<(u64, Case), MissionResult> = rows
                .iter()
                .map(|t| ((t.result.trial, t.result.case), t.result.clone()))
                .collect();
            (rows, trials_csv(&ctx, &results))
        };
        let (rows, once) = round(&format!("{}\n{}\n", header_line(), row.join(",")));
        let r = &rows[0].result;
        assert_eq!(r.detail, "hit \"vehicle 2\", at 3 m\nsecond line");
        assert_eq!((r.trial, r.seed, r.case), (3, u64::MAX, Case::AEPS));
        assert_eq!(rows[0].mcap, "mcap/trial-00003-aeps.mcap");
        assert!(
            r.predictor_mae_w.is_nan()
                && r.energy_capacitor_j == 0.0
                && r.energy_capacitor_j.is_sign_negative()
        );
        assert_eq!(
            r.unmet_energy_j.to_bits(),
            1.4221100030908914e-9f64.to_bits()
        );
        for (_, v) in &awkward[..4] {
            assert!(
                once.contains(&format!(",{v},")),
                "{v} written back as is: {once}"
            );
        }
        assert!(once.contains(",\"hit \"\"vehicle 2\"\", at 3 m\nsecond line\","));
        let (_, twice) = round(&once);
        assert_eq!(twice, once);
    }

    #[test]
    fn mission_names() {
        assert_eq!(mission_id(12, Case::AEPS), "trial-00012-aeps");
        assert_eq!(mcap_name(3, Case::Normal), "mcap/trial-00003-normal.mcap");
    }
}
