//! Every avoidance decision and every encounter on record: `decisions.csv` (one row
//! per threat replan), `candidates.csv` (one row per candidate mode weighed, keyed by
//! the decision) and `encounters.csv` (one row per moving obstacle that threatened
//! the route, from ground truth: [`aeps_sim::mission::EncounterRecord`]), their
//! columns declared once ([`DECISION_COLUMNS`], [`CANDIDATE_COLUMNS`],
//! [`ENCOUNTER_COLUMNS`]) with the reference `docs/decision-columns.md` generated
//! from them ([`markdown`]).
//!
//! Each mission writes its own three files once, atomically, when it ends
//! (`decisions/<mission>.csv`, `candidates/<mission>.csv`, `encounters/<mission>.csv`),
//! before its row reaches trials.csv; a finished run (and `merge`) concatenates them
//! in (trial, case) order into the folder's `decisions.csv`, `candidates.csv` and
//! `encounters.csv` ([`concatenate`]).

use crate::columns::mission_id;
use crate::run_folder::write_atomic;
pub use crate::run_folder::{
    CANDIDATES_CSV, CANDIDATES_DIR, DECISIONS_CSV, DECISIONS_DIR, ENCOUNTERS_CSV, ENCOUNTERS_DIR,
    RECORD_DIRS,
};
use aeps_sim::mission::{DecisionRecord, EncounterRecord, MissionResult};
use aeps_sim::plan::{Candidate, Case, PowerCheck};
use anyhow::{Context, Result, bail};
use std::path::Path;

/// The mission a record belongs to.
#[derive(Clone, Copy, Debug)]
pub struct MissionKey {
    /// Trial.
    pub trial: u64,
    /// Case.
    pub case: Case,
}

/// One column of decisions.csv.
pub struct DecisionColumn {
    /// Header name.
    pub name: &'static str,
    /// Unit (`-` when there is none).
    pub unit: &'static str,
    /// What the value is.
    pub meaning: &'static str,
    cell: fn(&MissionKey, &DecisionRecord) -> String,
}

/// One column of candidates.csv: a candidate (with its index in the decision).
pub struct CandidateColumn {
    /// Header name.
    pub name: &'static str,
    /// Unit (`-` when there is none).
    pub unit: &'static str,
    /// What the value is.
    pub meaning: &'static str,
    cell: fn(&MissionKey, &DecisionRecord, usize, &Candidate) -> String,
}

/// One column of encounters.csv.
pub struct EncounterColumn {
    /// Header name.
    pub name: &'static str,
    /// Unit (`-` when there is none).
    pub unit: &'static str,
    /// What the value is.
    pub meaning: &'static str,
    cell: fn(&MissionKey, &EncounterRecord) -> String,
}

/// A float in its shortest round-trip form; NaN and infinities as an empty cell.
fn num(x: f64) -> String {
    if x.is_finite() {
        serde_json::to_string(&x).unwrap_or_default()
    } else {
        String::new()
    }
}

fn flag(b: bool) -> String {
    u8::from(b).to_string()
}

fn index(i: Option<usize>) -> String {
    i.map_or(String::new(), |i| i.to_string())
}

fn power(c: &Candidate, f: fn(&PowerCheck) -> String) -> String {
    c.power.as_ref().map_or(String::new(), f)
}

macro_rules! record_columns {
    ($name:ident, $t:ident, [$( ($col:literal, $unit:literal, $meaning:literal, $cell:expr) ),* $(,)?]) => {
        /// The columns, in file order.
        pub static $name: &[$t] = &[
            $($t { name: $col, unit: $unit, meaning: $meaning, cell: $cell },)*
        ];
    };
}

record_columns!(
    DECISION_COLUMNS,
    DecisionColumn,
    [
        ("trial", "-", "Trial index (as in trials.csv)", |m, _r| m
            .trial
            .to_string()),
        ("case", "-", "Case (as in trials.csv)", |m, _r| m
            .case
            .name()
            .to_string()),
        (
            "decision",
            "-",
            "Index of the decision in its mission, from 0: the key of its candidates in candidates.csv",
            |_m, r| r.id.to_string()
        ),
        ("t_s", "s", "Decision time (simulation time)", |_m, r| num(
            r.decision.t_s
        )),
        ("track", "-", "Lidar track id of the threat", |_m, r| r
            .decision
            .track
            .to_string()),
        (
            "threat_class",
            "-",
            "Ground truth, for metrics only: the class of the obstacle nearest the track at decision time (`vehicle`, `falling_object`, `uav`; empty when none within 10 m)",
            |_m, r| r
                .obstacle
                .map_or(String::new(), |(_, c)| c.name().to_string())
        ),
        (
            "obstacle",
            "-",
            "Ground truth: that obstacle's id",
            |_m, r| r.obstacle.map_or(String::new(), |(id, _)| id.to_string())
        ),
        (
            "time_to_conflict_s",
            "s",
            "Predicted time from the decision to the conflict with the nominal plan",
            |_m, r| num(r.decision.time_to_conflict_s)
        ),
        (
            "first_tracked_s",
            "s",
            "When the threat's track was first seen",
            |_m, r| num(r.first_tracked_s)
        ),
        (
            "released_s",
            "s",
            "When the obstacle was released (falling objects; empty otherwise)",
            |_m, r| num(r.released_s)
        ),
        (
            "closest_approach_s",
            "s",
            "When the obstacle came closest to the UAV over the rest of the mission",
            |_m, r| num(r.closest_approach_s)
        ),
        (
            "closest_approach_m",
            "m",
            "Its least surface distance from the UAV's centre then",
            |_m, r| num(r.closest_approach_m)
        ),
        (
            "warning_s",
            "s",
            "Warning time: closest approach minus the later of first track and release",
            |_m, r| num(r.warning_s())
        ),
        (
            "lead_s",
            "s",
            "Lead time: from the decision to the first knot of the adopted plan whose still-air power exceeds P_max, the time the bus had to prepare (empty when none does)",
            |_m, r| num(r.lead_s)
        ),
        (
            "capacitor_energy_j",
            "J",
            "Capacitor usable energy at the decision",
            |_m, r| num(r.capacitor_energy_j)
        ),
        (
            "capacitor_energy_at_manoeuvre_j",
            "J",
            "Capacitor energy when the flown load first exceeded P_max after the decision, before the next one (empty when it did not)",
            |_m, r| num(r.capacitor_energy_at_manoeuvre_j)
        ),
        (
            "candidates",
            "count",
            "Candidate modes weighed (rows in candidates.csv; 0 for the fixed normal mode alone)",
            |_m, r| r.decision.candidates.len().to_string()
        ),
        (
            "chosen",
            "-",
            "Index of the chosen candidate (empty: the fixed normal mode was flown)",
            |_m, r| index(r.decision.chosen)
        ),
        (
            "chosen_no_precharge",
            "-",
            "The candidate the gate would have chosen with the no-pre-charge projection at the same state (empty: the fixed mode)",
            |_m, r| index(r.decision.chosen_no_precharge)
        ),
        (
            "energy_gate_bound",
            "0/1",
            "1 when the energy test rejected a candidate that passed margin, curvature and peak",
            |_m, r| flag(r.decision.energy_gate_bound())
        ),
        (
            "precharge_changed_choice",
            "0/1",
            "1 when chosen and chosen_no_precharge differ",
            |_m, r| flag(r.decision.precharge_changed_choice())
        ),
        (
            "kind",
            "-",
            "The plan adopted: `avoid`, `avoid-fallback` (a mode-table case flew the fixed mode) or `safe-stop`",
            |_m, r| r.kind.name().to_string()
        ),
        (
            "clearance_m",
            "m",
            "Clearance of the mode flown",
            |_m, r| num(r.mode.clearance_m)
        ),
        ("speed_mps", "m/s", "Speed of the mode flown", |_m, r| num(
            r.mode.speed_mps
        )),
        (
            "family",
            "-",
            "How the flown plan avoids: sidestep, climb, descend or brake (planner.avoidance_families)",
            |_m, r| r.family.name().to_string()
        ),
        (
            "accel_limit_mps2",
            "m/s^2",
            "Acceleration limit of the mode flown",
            |_m, r| num(r.mode.accel_limit_mps2)
        ),
        (
            "start_delay_s",
            "s",
            "Start of the flown avoidance after the decision (0: at once; the fixed mode always starts at once)",
            |_m, r| num(r
                .decision
                .chosen
                .and_then(|i| r.decision.candidates.get(i))
                .map_or(0.0, |c| c.start_delay_s))
        ),
        (
            "flown_peak_w",
            "W",
            "Peak load flown from the decision to the next decision or the return to patrol",
            |_m, r| num(r.flown_peak_w)
        ),
        (
            "flown_min_clearance_m",
            "m",
            "Least clearance to any collider flown over the same span",
            |_m, r| num(r.flown_min_clearance_m)
        ),
    ]
);

record_columns!(
    CANDIDATE_COLUMNS,
    CandidateColumn,
    [
        ("trial", "-", "Trial index", |m, _r, _i, _c| m
            .trial
            .to_string()),
        ("case", "-", "Case", |m, _r, _i, _c| m
            .case
            .name()
            .to_string()),
        (
            "decision",
            "-",
            "The decision (decisions.csv) it was weighed in",
            |_m, r, _i, _c| r.id.to_string()
        ),
        (
            "candidate",
            "-",
            "Index in the decision's evaluation order (most aggressive first)",
            |_m, _r, i, _c| i.to_string()
        ),
        (
            "clearance_m",
            "m",
            "The mode's clearance",
            |_m, _r, _i, c| num(c.mode.clearance_m)
        ),
        ("speed_mps", "m/s", "The mode's speed", |_m, _r, _i, c| num(
            c.mode.speed_mps
        )),
        (
            "family",
            "-",
            "How it avoids: sidestep, climb, descend or brake",
            |_m, _r, _i, c| c.family.name().to_string()
        ),
        (
            "accel_limit_mps2",
            "m/s^2",
            "The mode's acceleration limit",
            |_m, _r, _i, c| num(c.mode.accel_limit_mps2)
        ),
        (
            "margin_m",
            "m",
            "Least predicted distance from the threat (track radius and hull off)",
            |_m, _r, _i, c| num(c.margin_m)
        ),
        (
            "building_margin_m",
            "m",
            "Least distance from the building map (hull off); below planner.building_clearance_m the margin test fails",
            |_m, _r, _i, c| num(c.building_margin_m)
        ),
        (
            "start_delay_s",
            "s",
            "Start of the avoidance after the decision: 0, or a delayed start tried because the immediate one failed the energy test (planner.aeps.max_start_delay_s)",
            |_m, _r, _i, c| num(c.start_delay_s)
        ),
        (
            "margin_ok",
            "0/1",
            "The margin is at least 0.8 of the mode's clearance",
            |_m, _r, _i, c| flag(c.margin_ok)
        ),
        (
            "curvature_ok",
            "0/1",
            "The mean curvature is within the mode table's limit",
            |_m, _r, _i, c| flag(c.curvature_ok)
        ),
        (
            "gated",
            "0/1",
            "The power gate was evaluated (power-gated cases, after margin and curvature passed)",
            |_m, _r, _i, c| flag(c.power.is_some())
        ),
        (
            "peak_mean_w",
            "W",
            "Largest predicted mean power",
            |_m, _r, _i, c| power(c, |p| num(p.peak_mean_w))
        ),
        (
            "peak_w",
            "W",
            "Largest predicted mean plus reserve_sigma standard deviations",
            |_m, _r, _i, c| power(c, |p| num(p.peak_w))
        ),
        (
            "deficit_j",
            "J",
            "Energy of the predicted load above P_max at reserve_sigma, through the capacitor's converter",
            |_m, _r, _i, c| power(c, |p| num(p.deficit_j))
        ),
        (
            "deficit_mean_j",
            "J",
            "Energy of the predicted mean load above P_max",
            |_m, _r, _i, c| power(c, |p| num(p.deficit_mean_j))
        ),
        (
            "reserve_sigma",
            "-",
            "Standard deviations of the strategy's reserve",
            |_m, _r, _i, c| power(c, |p| num(p.reserve_sigma))
        ),
        (
            "reserve_j",
            "J",
            "Energy reserve required above the deficit",
            |_m, _r, _i, c| power(c, |p| num(p.reserve_j))
        ),
        (
            "lead_s",
            "s",
            "Time to the first predicted deficit (0 when none)",
            |_m, _r, _i, c| power(c, |p| num(p.lead_s))
        ),
        (
            "projected_j",
            "J",
            "Capacitor energy the strategy projects at the first deficit",
            |_m, _r, _i, c| power(c, |p| num(p.projected_j))
        ),
        (
            "projected_no_precharge_j",
            "J",
            "The same projection without pre-charge",
            |_m, _r, _i, c| power(c, |p| num(p.projected_no_precharge_j))
        ),
        (
            "capacitor_w",
            "W",
            "Power the capacitor can deliver at projected_j (its current limit at that voltage, capped by its rating; bus side)",
            |_m, _r, _i, c| power(c, |p| num(p.capacitor_w))
        ),
        (
            "capacitor_no_precharge_w",
            "W",
            "The same at projected_no_precharge_j",
            |_m, _r, _i, c| power(c, |p| num(p.capacitor_no_precharge_w))
        ),
        (
            "peak_ok",
            "0/1",
            "peak_w within P_max + capacitor_w",
            |_m, _r, _i, c| power(c, |p| flag(p.peak_ok))
        ),
        (
            "peak_ok_no_precharge",
            "0/1",
            "peak_w within P_max + capacitor_no_precharge_w",
            |_m, _r, _i, c| power(c, |p| flag(p.peak_ok_no_precharge))
        ),
        (
            "energy_ok",
            "0/1",
            "projected_j covers deficit_j + reserve_j (1 without a deficit)",
            |_m, _r, _i, c| power(c, |p| flag(p.energy_ok))
        ),
        (
            "energy_ok_no_precharge",
            "0/1",
            "The same with projected_no_precharge_j",
            |_m, _r, _i, c| power(c, |p| flag(p.energy_ok_no_precharge))
        ),
        (
            "energy_j",
            "J",
            "Predicted mean energy of the whole plan",
            |_m, _r, _i, c| power(c, |p| num(p.energy_j))
        ),
        (
            "progress_m",
            "m",
            "Route progress over the plan (arc of the last knot's nearest route point less the first's)",
            |_m, _r, _i, c| power(c, |p| num(p.progress_m))
        ),
        (
            "energy_per_m_j",
            "J/m",
            "The power-aware score: energy_j per metre of progress_m (at least 1 m); a power-gated case flies the accepted candidate of the first clearance with any that scores lowest",
            |_m, _r, _i, c| power(c, |p| num(p.energy_per_m_j))
        ),
        (
            "accepted",
            "0/1",
            "Passed every test",
            |_m, _r, _i, c| flag(c.accepted())
        ),
        ("chosen", "0/1", "The candidate flown", |_m, r, i, _c| flag(
            r.decision.chosen == Some(i)
        )),
    ]
);

record_columns!(
    ENCOUNTER_COLUMNS,
    EncounterColumn,
    [
        ("trial", "-", "Trial index", |m, _r| m.trial.to_string()),
        ("case", "-", "Case", |m, _r| m.case.name().to_string()),
        (
            "obstacle",
            "-",
            "Ground truth: the obstacle's id (as in decisions.csv)",
            |_m, r| r.obstacle.to_string()
        ),
        (
            "class",
            "-",
            "Its class: `vehicle`, `falling_object` or `uav`",
            |_m, r| r.class.name().to_string()
        ),
        (
            "start_s",
            "s",
            "When its predicted path (ground truth, its class's motion model) first came within the largest clearance plus the hull of the route-following path, within sensor range",
            |_m, r| num(r.start_s)
        ),
        (
            "released_s",
            "s",
            "When it was released (falling objects; empty otherwise or while parked)",
            |_m, r| num(r.released_s)
        ),
        (
            "first_tracked_s",
            "s",
            "When the UAV's tracker first saw it (empty: never)",
            |_m, r| num(r.first_tracked_s)
        ),
        (
            "closest_approach_s",
            "s",
            "When it came closest to the UAV while the encounter lasted (until it was beyond sensor range again)",
            |_m, r| num(r.closest_approach_s)
        ),
        (
            "closest_approach_m",
            "m",
            "Its least surface distance from the UAV's centre then",
            |_m, r| num(r.closest_approach_m)
        ),
        (
            "warning_s",
            "s",
            "Warning time: closest approach minus the later of start_s and released_s",
            |_m, r| num(r.warning_s())
        ),
        (
            "collided",
            "0/1",
            "1 when the mission ended in a collision with it during the encounter",
            |_m, r| flag(r.collided)
        ),
        (
            "decided",
            "0/1",
            "1 when a decision of the mission named it as its threat",
            |_m, r| flag(r.decided)
        ),
    ]
);

fn header(names: impl Iterator<Item = &'static str>) -> String {
    let mut h = names.collect::<Vec<_>>().join(",");
    h.push('\n');
    h
}

fn decision_header() -> String {
    header(DECISION_COLUMNS.iter().map(|c| c.name))
}

fn candidate_header() -> String {
    header(CANDIDATE_COLUMNS.iter().map(|c| c.name))
}

fn encounter_header() -> String {
    header(ENCOUNTER_COLUMNS.iter().map(|c| c.name))
}

/// The headers of a mission's record files, in [`mission_paths`] order.
fn headers() -> [String; 3] {
    [decision_header(), candidate_header(), encounter_header()]
}

fn push_line(cells: Vec<String>, out: &mut String) {
    out.push_str(&cells.join(","));
    out.push('\n');
}

/// The decisions, candidates and encounters files of one mission (header and rows),
/// in [`mission_paths`] order.
#[must_use]
pub fn mission_files(r: &MissionResult) -> [String; 3] {
    let [mut d, mut c, mut e] = headers();
    let key = MissionKey {
        trial: r.trial,
        case: r.case,
    };
    for record in &r.decisions {
        push_line(
            DECISION_COLUMNS
                .iter()
                .map(|col| (col.cell)(&key, record))
                .collect(),
            &mut d,
        );
        for (i, cand) in record.decision.candidates.iter().enumerate() {
            push_line(
                CANDIDATE_COLUMNS
                    .iter()
                    .map(|col| (col.cell)(&key, record, i, cand))
                    .collect(),
                &mut c,
            );
        }
    }
    for record in &r.encounter_records {
        push_line(
            ENCOUNTER_COLUMNS
                .iter()
                .map(|col| (col.cell)(&key, record))
                .collect(),
            &mut e,
        );
    }
    [d, c, e]
}

/// `decisions/<mission>.csv`, `candidates/<mission>.csv` and
/// `encounters/<mission>.csv`, relative to the run folder.
#[must_use]
pub fn mission_paths(trial: u64, case: Case) -> [String; 3] {
    let id = mission_id(trial, case);
    RECORD_DIRS.map(|d| format!("{d}/{id}.csv"))
}

/// Write a finished mission's decision, candidate and encounter files into run
/// folder `dir`, each atomically.
pub fn write_mission(dir: &Path, r: &MissionResult) -> Result<()> {
    for (rel, text) in mission_paths(r.trial, r.case)
        .into_iter()
        .zip(mission_files(r))
    {
        let path = dir.join(&rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        write_atomic(&path, text.as_bytes())?;
    }
    Ok(())
}

/// True when every record file of a mission is in `dir`.
#[must_use]
pub fn has_mission(dir: &Path, trial: u64, case: Case) -> bool {
    mission_paths(trial, case)
        .iter()
        .all(|rel| dir.join(rel).is_file())
}

/// Write `dir/decisions.csv`, `dir/candidates.csv` and `dir/encounters.csv`: the
/// header once and every mission's rows in `missions` order, from the per-mission
/// files.
pub fn concatenate(dir: &Path, missions: &[(u64, Case)]) -> Result<()> {
    let want = headers();
    let mut outs = headers();
    for &(trial, case) in missions {
        for ((rel, out), want) in mission_paths(trial, case)
            .iter()
            .zip(outs.iter_mut())
            .zip(&want)
        {
            let path = dir.join(rel);
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let Some(rows) = text.strip_prefix(want.as_str()) else {
                bail!(
                    "{}: not a record file of this aeps-cli (its header differs)",
                    path.display()
                );
            };
            out.push_str(rows);
        }
    }
    for (name, text) in [DECISIONS_CSV, CANDIDATES_CSV, ENCOUNTERS_CSV]
        .iter()
        .zip(&outs)
    {
        write_atomic(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// `docs/decision-columns.md`: the columns of decisions.csv and candidates.csv.
#[must_use]
pub fn markdown() -> String {
    let mut o = String::from(
        "# decisions.csv, candidates.csv and encounters.csv columns\n\n\
         <!-- Generated from crates/aeps-cli/src/decisions.rs; do not edit. Regenerate with\n\
         `UPDATE_DOCS=1 cargo test -p aeps-cli --test integration columns_reference::`. -->\n\n\
         A run folder holds every threat replan's decision: `decisions.csv` has one row per\n\
         decision, `candidates.csv` one row per candidate mode weighed in it, keyed by\n\
         `(trial, case, decision)`; `encounters.csv` has one row per encounter, every\n\
         moving obstacle that threatened the route whether or not the planner saw it\n\
         (ground truth; the definition is in `crates/aeps-sim/src/mission/encounters.rs`).\n\
         Each mission writes its own three files under `decisions/`, `candidates/` and\n\
         `encounters/` when it ends; the finished run concatenates them in (trial, case)\n\
         order. An empty number is not measured. Ground-truth columns are for metrics\n\
         only: the planner never sees them.\n\n\
         ## decisions.csv\n\n| column | unit | meaning |\n|---|---|---|\n",
    );
    crate::columns::markdown_rows(
        &mut o,
        DECISION_COLUMNS.iter().map(|c| (c.name, c.unit, c.meaning)),
    );
    o.push_str("\n## candidates.csv\n\n| column | unit | meaning |\n|---|---|---|\n");
    crate::columns::markdown_rows(
        &mut o,
        CANDIDATE_COLUMNS
            .iter()
            .map(|c| (c.name, c.unit, c.meaning)),
    );
    o.push_str("\n## encounters.csv\n\n| column | unit | meaning |\n|---|---|---|\n");
    crate::columns::markdown_rows(
        &mut o,
        ENCOUNTER_COLUMNS
            .iter()
            .map(|c| (c.name, c.unit, c.meaning)),
    );
    o
}
