//! summary.json: a run's results aggregated per case in the paper's terms, AEPS
//! against normal over paired trials, and the table `run` prints.
//!
//! [`summarize`] needs only the [`RunHeader`] (what was run) and the results: `run`
//! builds it from its options, `merge` and `report` from a folder's summary.json, so
//! the same rows give the same bytes whoever writes them.

use crate::columns::{RowContext, summary_metrics};
use crate::stats::{Estimate, Rate, RelativeChange, estimate, paired_relative_change, wilson};
use aeps_sim::mission::{Ablation, MissionResult, Outcome};
use aeps_sim::plan::Case;
use aeps_sim::seeds::Seeds;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// Version of the summary.json layout.
pub const SUMMARY_SCHEMA_VERSION: u32 = 1;

/// Resamples of the paired bootstrap.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// What a run is, as the head of its summary.json says: enough to summarize its
/// results and to write its trials.csv.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunHeader {
    /// Scenario name.
    pub scenario: String,
    /// Master seed.
    pub master_seed: u64,
    /// Trials asked for (of the whole run, not of the shard).
    pub trials_requested: u64,
    /// Shard `(k, n)`, 1-based k.
    pub shard: (u64, u64),
    /// Cases flown, in [`Case`] order.
    pub cases: Vec<Case>,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// Predictor of the AEPS case, as the summary names it.
    pub predictor: String,
}

impl RunHeader {
    /// The `(trial, case)` missions of the run's shard, in order (trial `i` belongs to
    /// shard `i mod n + 1`).
    #[must_use]
    pub fn missions(&self) -> Vec<(u64, Case)> {
        let (k, n) = self.shard;
        (0..self.trials_requested)
            .filter(|t| t % n == k - 1)
            .flat_map(|t| self.cases.iter().map(move |c| (t, *c)))
            .collect()
    }

    /// What trials.csv writes besides the results, for a run with or without MCAP logs.
    #[must_use]
    pub fn row_context(&self, mcap: bool) -> RowContext<'_> {
        RowContext {
            scenario: &self.scenario,
            ablation: self.ablation,
            mcap,
        }
    }
}

/// Per-case aggregate.
#[derive(Clone, Debug, Serialize)]
pub struct CaseSummary {
    /// Missions finished.
    pub missions: usize,
    /// Success rate.
    pub success: Rate,
    /// Outcome counts.
    pub outcomes: BTreeMap<String, usize>,
    /// Per metric.
    pub metrics: BTreeMap<String, Estimate>,
}

/// The paper's published comparison.
#[derive(Clone, Debug, Serialize)]
pub struct PaperFigures {
    /// Safety, average increase.
    pub safety_change: f64,
    /// Trajectory complexity, average increase.
    pub complexity_change: f64,
    /// Agility, average increase.
    pub agility_change: f64,
    /// Mission duration change for this scenario (low: -10.45 %, high: -9.05 %), if known.
    pub duration_change: Option<f64>,
}

/// summary.json.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Layout version.
    pub schema_version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Master seed.
    pub master_seed: u64,
    /// Trials asked for.
    pub trials_requested: u64,
    /// Shard `k/n`.
    pub shard: String,
    /// Missions finished.
    pub missions_done: usize,
    /// Missions planned.
    pub missions_planned: usize,
    /// True while missions are missing.
    pub partial: bool,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// Predictor of the AEPS case.
    pub predictor: String,
    /// Per case.
    pub cases: BTreeMap<String, CaseSummary>,
    /// AEPS vs normal, `mean(aeps) / mean(normal) - 1`, paired bootstrap 95 % interval.
    pub relative_change: BTreeMap<String, RelativeChange>,
    /// The paper's figures.
    pub paper: PaperFigures,
}

/// Parse a shard `K/N` (1 <= K <= N), as `--shard` takes it and summary.json writes
/// it. The error says what is wrong, for the caller to name the text.
pub fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| "expected K/N, e.g. 1/4".to_string())?;
    let k: u64 = k
        .trim()
        .parse()
        .map_err(|_| "K must be a whole number".to_string())?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| "N must be a whole number".to_string())?;
    if n == 0 || k == 0 || k > n {
        return Err("need 1 <= K <= N".into());
    }
    Ok((k, n))
}

fn paper_figures(name: &str) -> PaperFigures {
    let duration_change = if name.contains("low") {
        Some(-0.1045)
    } else if name.contains("high") {
        Some(-0.0905)
    } else {
        None
    };
    PaperFigures {
        safety_change: 0.5816,
        complexity_change: 0.8486,
        agility_change: 0.4025,
        duration_change,
    }
}

fn case_summary(rs: &[&MissionResult]) -> CaseSummary {
    let k = rs.iter().filter(|r| r.outcome == Outcome::Success).count();
    let mut outcomes = BTreeMap::new();
    for r in rs {
        *outcomes.entry(r.outcome.name().to_string()).or_insert(0) += 1;
    }
    let metrics = summary_metrics()
        .iter()
        .map(|m| {
            (
                m.name.to_string(),
                estimate(&rs.iter().map(|r| m.value(r)).collect::<Vec<_>>()),
            )
        })
        .collect();
    CaseSummary {
        missions: rs.len(),
        success: wilson(k, rs.len()),
        outcomes,
        metrics,
    }
}

/// AEPS against normal per metric, over the trials that have both; metric `i`'s
/// bootstrap is seeded with `Seeds::bootstrap(i)`.
fn relative_changes(
    seeds: Seeds,
    results: &BTreeMap<(u64, Case), MissionResult>,
) -> BTreeMap<String, RelativeChange> {
    let trials: BTreeSet<u64> = results.keys().map(|(t, _)| *t).collect();
    let pairs: Vec<(&MissionResult, &MissionResult)> = trials
        .iter()
        .filter_map(|t| {
            Some((
                results.get(&(*t, Case::Normal))?,
                results.get(&(*t, Case::Aeps))?,
            ))
        })
        .collect();
    summary_metrics()
        .iter()
        .zip(0u64..)
        .map(|(m, i)| {
            let a: Vec<f64> = pairs.iter().map(|(n, _)| m.value(n)).collect();
            let b: Vec<f64> = pairs.iter().map(|(_, x)| m.value(x)).collect();
            let change = paired_relative_change(&a, &b, BOOTSTRAP_RESAMPLES, seeds.bootstrap(i));
            (m.name.to_string(), change)
        })
        .collect()
}

/// The summary of the results finished so far of the run `h`, which plans `planned`
/// missions.
#[must_use]
pub fn summarize(
    h: &RunHeader,
    results: &BTreeMap<(u64, Case), MissionResult>,
    planned: usize,
) -> Summary {
    let cases = h
        .cases
        .iter()
        .map(|case| {
            let rs: Vec<&MissionResult> = results.values().filter(|r| r.case == *case).collect();
            (case.name().to_string(), case_summary(&rs))
        })
        .collect();
    let relative_change = if h.cases.contains(&Case::Normal) && h.cases.contains(&Case::Aeps) {
        relative_changes(Seeds::new(h.master_seed), results)
    } else {
        BTreeMap::new()
    };
    Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        scenario: h.scenario.clone(),
        master_seed: h.master_seed,
        trials_requested: h.trials_requested,
        shard: format!("{}/{}", h.shard.0, h.shard.1),
        missions_done: results.len(),
        missions_planned: planned,
        partial: results.len() < planned,
        ablation: h.ablation,
        predictor: h.predictor.clone(),
        cases,
        relative_change,
        paper: paper_figures(&h.scenario),
    }
}

/// summary.json text: pretty JSON and a final newline.
pub fn summary_json(s: &Summary) -> serde_json::Result<String> {
    let mut json = serde_json::to_string_pretty(s)?;
    json.push('\n');
    Ok(json)
}

/// A relative change in percent, `+1.2 %`; `n/a` when not finite.
#[must_use]
pub fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1} %", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// A relative change with its interval, `+1.2 % [-0.4 %, +2.9 %]`.
#[must_use]
pub fn change_text(r: &RelativeChange) -> String {
    format!("{} [{}, {}]", pct(r.change), pct(r.ci_low), pct(r.ci_high))
}

impl Summary {
    /// AEPS against normal for metric `m` ([`change_text`]); `-` when not compared.
    #[must_use]
    pub fn change_text(&self, m: &str) -> String {
        self.relative_change
            .get(m)
            .map_or("-".to_string(), change_text)
    }
}

impl CaseSummary {
    /// Successes with their Wilson interval, `9/10 [0.60, 0.98]`.
    #[must_use]
    pub fn success_text(&self) -> String {
        let x = &self.success;
        format!("{}/{} [{:.2}, {:.2}]", x.k, x.n, x.ci_low, x.ci_high)
    }

    /// Outcome counts, `collision 1, success 9`.
    #[must_use]
    pub fn outcomes_text(&self) -> String {
        self.outcomes
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The printed table.
#[must_use]
pub fn table(s: &Summary) -> String {
    let mut o = String::new();
    let note = if s.partial { "  (PARTIAL)" } else { "" };
    o.push_str(&format!(
        "scenario {}  seed {}  missions {}/{}  ablation {}  predictor {}{note}\n\n",
        s.scenario, s.master_seed, s.missions_done, s.missions_planned, s.ablation, s.predictor
    ));
    let rows: [(&str, &str, Option<f64>); 9] = [
        (
            "safety S_min (m)",
            "safety_min_m",
            Some(s.paper.safety_change),
        ),
        (
            "curvature mean (1/m)",
            "curvature_mean_per_m",
            Some(s.paper.complexity_change),
        ),
        ("curvature var (1/m^2)", "curvature_var", None),
        ("power mean (W)", "power_mean_w", None),
        ("power peak (W)", "power_peak_w", None),
        ("agility A", "agility", Some(s.paper.agility_change)),
        ("duration (s)", "duration_s", None),
        (
            "duration, successes (s)",
            "duration_success_s",
            s.paper.duration_change,
        ),
        ("cap SOC at manoeuvre", "cap_soc_at_manoeuvre", None),
    ];
    o.push_str(&format!(
        "{:<24} {:>26} {:>26} {:>28} {:>9}\n",
        "metric", "normal mean [95% CI]", "aeps mean [95% CI]", "AEPS vs normal [95% CI]", "paper"
    ));
    let cell = |case: &str, m: &str| {
        s.cases
            .get(case)
            .and_then(|c| c.metrics.get(m))
            .map_or("-".to_string(), |e| {
                if e.n == 0 {
                    "n/a".into()
                } else {
                    format!("{:.3} [{:.3}, {:.3}]", e.mean, e.ci_low, e.ci_high)
                }
            })
    };
    for (label, m, paper) in rows {
        let rc = s.change_text(m);
        o.push_str(&format!(
            "{label:<24} {:>26} {:>26} {:>28} {:>9}\n",
            cell("normal", m),
            cell("aeps", m),
            rc,
            paper.map_or("-".into(), pct)
        ));
    }
    let mut per_case = |label: &str, text: &dyn Fn(&CaseSummary) -> String| {
        let [n, a] = ["normal", "aeps"].map(|c| s.cases.get(c).map_or("-".into(), text));
        o.push_str(&format!("{label:<24} {n:>26} {a:>26}\n"));
    };
    per_case("duration median (s)", &|x| {
        x.metrics
            .get("duration_s")
            .map_or("-".into(), |e| format!("{:.2}", e.median))
    });
    per_case("success (Wilson 95%)", &CaseSummary::success_text);
    per_case("outcomes", &CaseSummary::outcomes_text);
    o.push_str("\nRelative change is mean(AEPS) / mean(normal) - 1 over paired trials, 95 % paired bootstrap (2000 resamples).\n");
    o.push_str("The paper's own percentages do not all follow from its printed means (3.18 vs 2.95 safety is +7.8 %, printed +9.84 %).\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards() {
        assert_eq!(parse_shard("2/4"), Ok((2, 4)));
        assert_eq!(parse_shard(" 1 / 1 "), Ok((1, 1)));
        assert!(parse_shard("0/4").unwrap_err().contains("1 <= K <= N"));
        assert!(parse_shard("5/4").is_err());
        assert!(parse_shard("4").unwrap_err().contains("K/N"));
        assert!(parse_shard("a/4").unwrap_err().contains("K must"));
        assert!(parse_shard("1/b").unwrap_err().contains("N must"));
    }

    #[test]
    fn shard_missions() {
        let h = RunHeader {
            scenario: "x".into(),
            master_seed: 1,
            trials_requested: 5,
            shard: (2, 2),
            cases: vec![Case::Normal, Case::Aeps],
            ablation: Ablation::None,
            predictor: "physics".into(),
        };
        let trials: Vec<u64> = h.missions().iter().map(|(t, _)| *t).collect();
        assert_eq!(trials, [1, 1, 3, 3]);
    }
}
