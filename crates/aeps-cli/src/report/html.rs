//! `report.html`: one self-contained page.

use super::plots::Rendered;
use crate::columns::summary_metrics;
use crate::stats::Estimate;
use crate::summary::{Summary, pct, table};

/// Standard base64 with padding (RFC 4648), for `data:` URIs.
#[must_use]
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(A[((n >> (18 - 6 * i)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Escape text for HTML.
#[must_use]
pub fn html_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A number for the table: three decimals, or three significant digits when tiny.
fn num(x: f64) -> String {
    if x != 0.0 && x.abs() < 5e-4 {
        format!("{x:.2e}")
    } else {
        format!("{x:.3}")
    }
}

fn est_cell(e: Option<&Estimate>) -> String {
    match e {
        None => "-".into(),
        Some(e) if e.n == 0 => "n/a".into(),
        Some(e) if e.n == 1 => format!("{} (n = 1)", num(e.mean)),
        Some(e) => format!("{} [{}, {}]", num(e.mean), num(e.ci_low), num(e.ci_high)),
    }
}

fn summary_table_html(s: &Summary) -> String {
    // The paper's figure only beside the quantity the paper defines.
    let paper = |m: &str| s.paper.iter().find(|p| p.metric == m).map(|p| p.change);
    // In ladder order, as in the printed table.
    let mut cases: Vec<&String> = s.cases.keys().collect();
    cases.sort_by_key(|c| c.parse::<aeps_sim::plan::Case>().ok());
    let mut o = String::from("<table>\n<thead><tr><th>metric</th>");
    for c in &cases {
        o.push_str(&format!("<th>{} mean [95 % CI]</th>", html_escape(c)));
    }
    o.push_str("<th>AEPS vs normal [95 % CI]</th><th>paper</th></tr></thead>\n<tbody>\n");
    for m in summary_metrics().iter().map(|m| m.name) {
        o.push_str(&format!("<tr><td>{m}</td>"));
        for c in &cases {
            o.push_str(&format!(
                "<td>{}</td>",
                est_cell(s.cases.get(*c).and_then(|x| x.metrics.get(m)))
            ));
        }
        let rc = s.change_text(m);
        o.push_str(&format!(
            "<td>{rc}</td><td>{}</td></tr>\n",
            paper(m).map_or("-".into(), pct)
        ));
    }
    o.push_str("<tr><td>success (Wilson 95 %)</td>");
    for c in &cases {
        o.push_str(&format!("<td>{}</td>", s.cases[*c].success_text()));
    }
    o.push_str("<td></td><td></td></tr>\n<tr><td>outcomes</td>");
    for c in &cases {
        o.push_str(&format!(
            "<td>{}</td>",
            html_escape(&s.cases[*c].outcomes_text())
        ));
    }
    o.push_str("<td></td><td></td></tr>\n</tbody>\n</table>\n");
    o
}

/// The page's head (title, style) and its `<h1>`.
fn head(title: &str) -> String {
    let mut o = String::new();
    o.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    o.push_str(&format!("<title>{}</title>\n", html_escape(title)));
    o.push_str(
        "<style>\nbody{font-family:sans-serif;margin:2em auto;max-width:1250px;color:#222}\n\
         table{border-collapse:collapse;font-size:0.9em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}\n\
         td:first-child,th:first-child{text-align:left}figure{margin:2em 0}img{max-width:100%;border:1px solid #ddd}\n\
         figcaption{font-size:0.9em;color:#444}pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:0.8em}\n\
         .note{background:#fff6dd;border-left:4px solid #e0a800;padding:0.5em 1em}\n</style>\n</head>\n<body>\n",
    );
    o.push_str(&format!("<h1>{}</h1>\n", html_escape(title)));
    o
}

/// Each figure as a `data:` URI with its caption and file names.
fn push_figures(o: &mut String, figures: &[Rendered]) {
    for f in figures {
        o.push_str(&format!(
            "<figure id=\"{0}\">\n<img alt=\"{0}\" src=\"data:image/png;base64,{1}\">\n<figcaption>{2} Files: <code>{0}.png</code>, <code>{0}.svg</code>.</figcaption>\n</figure>\n",
            html_escape(&f.stem),
            base64(&f.png),
            html_escape(&f.caption)
        ));
    }
}

/// A model's report page: its figures and notes, no run summary.
pub(super) fn model_html(model: &str, figures: &[Rendered], notes: &[String]) -> String {
    let mut o = head(&format!("AEPS model report: {model}"));
    for n in notes {
        o.push_str(&format!("<p class=\"note\">{}</p>\n", html_escape(n)));
    }
    push_figures(&mut o, figures);
    o.push_str("</body>\n</html>\n");
    o
}

/// The report page: the summary table, the figures as `data:` URIs, the notes and
/// the printed table; no external resources.
pub(super) fn html(s: &Summary, figures: &[Rendered], notes: &[String]) -> String {
    let mut o = head(&format!("AEPS run report: scenario {}", s.scenario));
    let partial = if s.partial {
        " <strong>(PARTIAL)</strong>"
    } else {
        ""
    };
    o.push_str(&format!(
        "<p>master seed {}, {} trials requested, shard {}, missions {}/{}{partial}, cases {}, predictor {}.</p>\n",
        s.master_seed,
        s.trials_requested,
        html_escape(&s.shard),
        s.missions_done,
        s.missions_planned,
        html_escape(&s.cases.keys().cloned().collect::<Vec<_>>().join(", ")),
        html_escape(&s.predictor)
    ));
    for n in notes {
        o.push_str(&format!("<p class=\"note\">{}</p>\n", html_escape(n)));
    }
    o.push_str("<h2>Summary</h2>\n");
    o.push_str(&summary_table_html(s));
    o.push_str("<p>Relative change is mean(AEPS) / mean(normal) - 1 over paired trials, 95 % paired bootstrap (2000 resamples).</p>\n");
    o.push_str("<h2>Figures</h2>\n");
    push_figures(&mut o, figures);
    o.push_str("<h2>The printed table</h2>\n<pre>");
    o.push_str(&html_escape(&table(s)));
    o.push_str("</pre>\n</body>\n</html>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }
}
