//! The sweep table: each variant's run folder read back and checked, one row per
//! variant in `DIR/sweep.csv` and the printed table.

use super::{Manifest, read_manifest};
use crate::csv;
use crate::run_folder::{read_run_folder, write_atomic};
use crate::summary::Summary;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// The metrics of the sweep table and CSV, with their short names.
pub const TABLE_METRICS: [(&str, &str); 7] = [
    ("safety", "safety_success_m"),
    ("moving safety", "safety_moving_success_m"),
    ("complexity", "curvature_var"),
    ("agility", "agility"),
    ("power peak", "power_peak_w"),
    ("duration", "duration_s"),
    ("duration ok", "duration_success_s"),
];

/// The sweep-level table.
#[derive(Clone, Debug)]
pub struct SweepTable {
    /// sweep.json.
    pub manifest: Manifest,
    /// Each variant's summary, in grid order.
    pub summaries: Vec<Summary>,
    /// sweep.csv.
    pub csv: String,
    /// The printed table.
    pub text: String,
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1}%", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// sweep.csv of the summaries: one row per variant.
#[must_use]
pub fn sweep_csv(m: &Manifest, summaries: &[Summary]) -> String {
    let mut head: Vec<String> = vec!["variant".into(), "dir".into()];
    head.extend(m.sets.iter().map(|s| s.field.clone()));
    head.extend(["trials".into(), "missions".into()]);
    for c in ["normal", "aeps"] {
        head.push(format!("{c}_success_rate"));
    }
    for (_, metric) in TABLE_METRICS {
        head.push(format!("normal_{metric}"));
        head.push(format!("aeps_{metric}"));
        head.push(format!("change_{metric}"));
        head.push(format!("change_{metric}_ci_low"));
        head.push(format!("change_{metric}_ci_high"));
    }
    let mut out = head
        .iter()
        .map(|h| csv::field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for (v, s) in m.variants.iter().zip(summaries) {
        let mut row = vec![v.index.to_string(), csv::field(&v.label)];
        row.extend(v.set.iter().map(|(_, val)| csv::field(val)));
        row.push(s.trials_requested.to_string());
        row.push(s.missions_done.to_string());
        for c in ["normal", "aeps"] {
            row.push(
                s.cases
                    .get(c)
                    .map_or(String::new(), |x| num(x.success.rate)),
            );
        }
        for (_, metric) in TABLE_METRICS {
            for c in ["normal", "aeps"] {
                row.push(
                    s.cases
                        .get(c)
                        .and_then(|x| x.metrics.get(metric))
                        .map_or(String::new(), |e| num(e.mean)),
                );
            }
            match s.relative_change.get(metric) {
                Some(r) => row.extend([num(r.change), num(r.ci_low), num(r.ci_high)]),
                None => row.extend([String::new(), String::new(), String::new()]),
            }
        }
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// The printed sweep table.
#[must_use]
pub fn sweep_text(m: &Manifest, summaries: &[Summary], dir: &Path) -> String {
    let shown = [
        "safety_success_m",
        "curvature_var",
        "agility",
        "duration_success_s",
    ];
    let mut head: Vec<String> = vec!["#".into()];
    head.extend(m.sets.iter().map(|s| s.field.clone()));
    head.extend(["success N".into(), "success A".into()]);
    for metric in shown {
        let short = TABLE_METRICS
            .iter()
            .find(|(_, x)| *x == metric)
            .map_or(metric, |(s, _)| s);
        head.push(format!("{short} A vs N [95% CI]"));
    }
    let mut rows = vec![head];
    for (v, s) in m.variants.iter().zip(summaries) {
        let mut row = vec![v.index.to_string()];
        row.extend(v.set.iter().map(|(_, val)| val.clone()));
        for c in ["normal", "aeps"] {
            row.push(
                s.cases
                    .get(c)
                    .map_or("-".into(), |x| format!("{}/{}", x.success.k, x.success.n)),
            );
        }
        for metric in shown {
            row.push(s.relative_change.get(metric).map_or("-".into(), |r| {
                format!("{} [{}, {}]", pct(r.change), pct(r.ci_low), pct(r.ci_high))
            }));
        }
        rows.push(row);
    }
    let cols = rows.first().map_or(0, Vec::len);
    let widths: Vec<usize> = (0..cols)
        .map(|i| {
            rows.iter()
                .map(|r| r.get(i).map_or(0, |c| c.chars().count()))
                .max()
                .unwrap_or(0)
        })
        .collect();
    let predictor = summaries.first().map_or("-", |s| s.predictor.as_str());
    let mut o = format!(
        "sweep of {} ({}): {} variants x {} paired trials, master seed {}, predictor {}\n\n",
        m.base_scenario,
        m.scenario,
        m.variants.len(),
        m.trials,
        m.master_seed,
        predictor
    );
    for r in &rows {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (c, w))| {
                if i == 0 {
                    format!("{c:>w$}")
                } else {
                    format!("{c:<w$}")
                }
            })
            .collect();
        o.push_str(line.join("  ").trim_end());
        o.push('\n');
    }
    o.push_str(&format!(
        "\nA vs N: mean(AEPS) / mean(normal) - 1 over each variant's paired trials, 95 % paired bootstrap.\nPer-case means and more metrics: {}; each variant's own table: aeps-cli report {}/<variant>.\n",
        dir.join("sweep.csv").display(),
        dir.display()
    ));
    o
}

/// Build the sweep table from the variants' run folders (written by [`run_local`](super::run_local), or
/// by `aeps-cli merge` of their shards), write `DIR/sweep.csv` and return it.
/// Every run folder is read back and checked by [`read_run_folder`].
pub fn collect(dir: &Path) -> Result<SweepTable> {
    let manifest = read_manifest(dir)?;
    let mut summaries = Vec::new();
    for v in &manifest.variants {
        let run_dir = dir.join(&v.label);
        if !run_dir.join("summary.json").is_file() {
            bail!(
                "variant {} has no results in {}: run the sweep (or, after --emit slurm, `aeps-cli merge {} {}/shards/{}/*`) first",
                v.label,
                run_dir.display(),
                run_dir.display(),
                dir.display(),
                v.label
            );
        }
        let f = read_run_folder(&run_dir).with_context(|| format!("variant {}", v.label))?;
        let h = &f.header;
        if h.partial {
            bail!(
                "variant {}: {} is partial ({} of {} missions)",
                v.label,
                run_dir.display(),
                h.missions_done,
                h.missions_planned
            );
        }
        if h.run.shard != (1, 1) {
            bail!(
                "variant {}: {} holds shard {}/{} only: merge the shards of {}/shards/{} into it first",
                v.label,
                run_dir.display(),
                h.run.shard.0,
                h.run.shard.1,
                dir.display(),
                v.label
            );
        }
        if h.run.trials_requested != manifest.trials || h.run.master_seed != manifest.master_seed {
            bail!(
                "variant {}: {} ran {} trials with master seed {}, but sweep.json says {} and {}",
                v.label,
                run_dir.display(),
                h.run.trials_requested,
                h.run.master_seed,
                manifest.trials,
                manifest.master_seed
            );
        }
        summaries.push(f.summary());
    }
    let csv = sweep_csv(&manifest, &summaries);
    write_atomic(&dir.join("sweep.csv"), csv.as_bytes())?;
    let text = sweep_text(&manifest, &summaries, dir);
    Ok(SweepTable {
        manifest,
        summaries,
        csv,
        text,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::columns::SUMMARY_METRICS;

    #[test]
    fn the_table_shows_metrics_of_the_summary() {
        for (_, m) in TABLE_METRICS {
            assert!(SUMMARY_METRICS.contains(&m), "{m} is no summary metric");
        }
    }
}
