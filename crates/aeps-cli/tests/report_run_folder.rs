//! `report` writes the expected PNG and SVG plots and a self-contained report.html from
//! a run folder, byte-identically on a second run, into `--out` when given; every image
//! report.html references decodes and is not blank; it skips time series (saying so) for
//! a `--no-mcap` run, and fails with clear errors on a missing folder, missing files or
//! an unknown mission.

use aeps_cli::report::{ReportOptions, base64, read_power_series, report};
use aeps_cli::run::{RunOptions, run};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common;
use common::low_short as short_scenario;

fn scratch(name: &str) -> PathBuf {
    common::scratch("report-test", name)
}

fn fly(out: &Path, trials: u64, mcap: bool) {
    let sc = short_scenario();
    let opts = RunOptions {
        trials,
        threads: 2,
        mcap,
        force: true,
        ..RunOptions::new(&sc, "low-short.toml", out)
    };
    run(&sc, &opts).unwrap();
}

fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

#[test]
fn report_with_mcap_is_complete_self_contained_and_deterministic() {
    let dir = scratch("mcap");
    fly(&dir, 2, true);
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
        ..ReportOptions::default()
    })
    .unwrap();
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let expect = [
        "power-trial-00000-normal",
        "power-trial-00000-aeps",
        "predictor-trial-00000-aeps",
        "predictor-scatter",
        "trajectory-trial-00000-normal",
        "trajectory-trial-00000-aeps",
        "dist-duration_s",
        "dist-safety_min_m",
    ];
    let first = snapshot(&dir.join("report"));
    for stem in expect {
        for ext in ["png", "svg"] {
            let name = format!("{stem}.{ext}");
            let b = first.get(&name).unwrap_or_else(|| {
                panic!(
                    "{name} not written; have {:?}",
                    first.keys().collect::<Vec<_>>()
                )
            });
            match ext {
                "png" => assert!(
                    b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 5000,
                    "{name}"
                ),
                _ => assert!(
                    b.starts_with(b"<svg") && std::str::from_utf8(b).unwrap().contains("<polyline"),
                    "{name}"
                ),
            }
        }
    }
    assert!(
        !first.contains_key("power-trial-00001-aeps.png"),
        "only trial 0 by default"
    );
    assert!(
        !first.keys().any(|k| k.starts_with('.')),
        "no temporary files left"
    );

    let html = String::from_utf8(first["report.html"].clone()).unwrap();
    // Self-contained: every image is a data URI, nothing is fetched.
    assert!(
        !html.contains("http://")
            && !html.contains("https://")
            && !html.contains("<link")
            && !html.contains("<script")
    );
    assert_eq!(
        html.matches("<img ").count(),
        html.matches("src=\"data:image/png;base64,").count()
    );
    assert!(
        html.contains(&base64(&first["power-trial-00000-aeps.png"])),
        "the PNG itself is embedded"
    );
    assert!(
        html.contains("<table>")
            && html.contains("safety_min_m")
            && html.contains("AEPS vs normal")
    );

    // Same inputs, same bytes.
    let again = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
        ..ReportOptions::default()
    })
    .unwrap();
    assert_eq!(again.files, r.files);
    assert!(
        snapshot(&dir.join("report")) == first,
        "a second report differs"
    );

    // The power series read back from the MCAP agree with trials.csv.
    let s = read_power_series(&dir.join("mcap/trial-00000-aeps.mcap")).unwrap();
    assert!(s.t_s.len() > 100 && s.t_s.windows(2).all(|w| w[0] <= w[1]));
    assert!(
        s.predicted_w.iter().any(|p| p.is_finite()),
        "the AEPS case logs a prediction"
    );
    let n = read_power_series(&dir.join("mcap/trial-00000-normal.mcap")).unwrap();
    assert!(
        n.predicted_w.iter().all(|p| p.is_nan()),
        "the normal case has no predictor"
    );

    // Choosing missions replaces the earlier choice (stale plots removed).
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec!["trial-00001-normal".into()],
        ..ReportOptions::default()
    })
    .unwrap();
    let names = snapshot(&dir.join("report"));
    assert!(
        names.contains_key("power-trial-00001-normal.png")
            && !names.contains_key("power-trial-00000-aeps.png"),
        "{:?}",
        r.files
    );
    assert!(
        !names.contains_key("predictor-trial-00001-normal.png"),
        "predictor plots are for AEPS missions"
    );

    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec!["trial-00007-aeps".into()],
            ..ReportOptions::default()
        })
        .unwrap_err()
    );
    assert!(
        e.contains("trial-00007-aeps is not in") && e.contains("trial-00000-normal"),
        "{e}"
    );
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec!["seven".into()],
            ..ReportOptions::default()
        })
        .unwrap_err()
    );
    assert!(e.contains("not a mission name"), "{e}");

    // A listed MCAP that is gone is an error naming it.
    std::fs::remove_file(dir.join("mcap/trial-00000-aeps.mcap")).unwrap();
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec![],
            ..ReportOptions::default()
        })
        .unwrap_err()
    );
    assert!(e.contains("trial-00000-aeps.mcap is missing"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_without_mcap_skips_time_series_and_says_so() {
    let dir = scratch("nomcap");
    fly(&dir, 1, false);
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        missions: vec![],
        ..ReportOptions::default()
    })
    .unwrap();
    assert!(
        r.notes.iter().any(|n| n.contains("--no-mcap")),
        "{:?}",
        r.notes
    );
    assert!(
        r.files
            .iter()
            .all(|f| !f.starts_with("power-") && !f.starts_with("predictor-")),
        "{:?}",
        r.files
    );
    assert!(
        r.files.contains(&"dist-duration_s.png".to_string())
            && r.files.contains(&"report.html".to_string())
    );
    let html = std::fs::read_to_string(dir.join("report/report.html")).unwrap();
    assert!(html.contains("--no-mcap"));

    // Missing files and folders.
    std::fs::remove_file(dir.join("trials.csv")).unwrap();
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.clone(),
            missions: vec![],
            ..ReportOptions::default()
        })
        .unwrap_err()
    );
    assert!(e.contains("trials.csv is missing"), "{e}");
    let e = format!(
        "{:#}",
        report(&ReportOptions {
            run_dir: dir.join("nope"),
            missions: vec![],
            ..ReportOptions::default()
        })
        .unwrap_err()
    );
    assert!(e.contains("does not exist"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Standard base64 (RFC 4648) back to bytes.
fn unbase64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| *c != b'=').collect();
    let mut out = Vec::new();
    for chunk in bytes.chunks(4) {
        let mut n = 0u32;
        for (i, c) in chunk.iter().enumerate() {
            n |= u32::from(val(*c)) << (18 - 6 * i);
        }
        for i in 0..chunk.len() - 1 {
            out.push((n >> (16 - 8 * i)) as u8);
        }
    }
    out
}

/// Decode a PNG; its size and how many distinct colours it holds.
fn decode_png(bytes: &[u8], what: &str) -> ((u32, u32), usize) {
    let mut d = png::Decoder::new(bytes)
        .read_info()
        .unwrap_or_else(|e| panic!("{what}: not a PNG: {e}"));
    let mut buf = vec![0; d.output_buffer_size()];
    let info = d
        .next_frame(&mut buf)
        .unwrap_or_else(|e| panic!("{what}: broken PNG: {e}"));
    let px = info.color_type.samples();
    let colours: std::collections::BTreeSet<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    ((info.width, info.height), colours.len())
}

#[test]
fn every_image_report_html_references_decodes_and_report_out_is_honoured() {
    let dir = scratch("images");
    fly(&dir, 1, true);
    let out = dir.join("elsewhere/report-copy");
    let r = report(&ReportOptions {
        run_dir: dir.clone(),
        out: Some(out.clone()),
        ..ReportOptions::default()
    })
    .unwrap();
    assert_eq!(r.dir, out);
    assert!(!dir.join("report").exists(), "--out writes nowhere else");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // The embedded images.
    let mut embedded = 0;
    for part in html.split("src=\"data:image/png;base64,").skip(1) {
        let b64 = part.split('"').next().unwrap();
        let ((w, h), colours) = decode_png(&unbase64(b64), "embedded image");
        assert!(
            w > 100 && h > 100 && colours > 3,
            "{w}x{h}, {colours} colours"
        );
        embedded += 1;
    }
    assert_eq!(embedded, html.matches("<img ").count());
    assert!(embedded >= 5, "{embedded} images");
    // The files the page names, each beside it.
    let mut named = 0;
    for part in html.split("<code>").skip(1) {
        let name = part.split("</code>").next().unwrap();
        let path = out.join(name);
        if name.ends_with(".png") {
            let ((w, h), colours) = decode_png(&std::fs::read(&path).unwrap(), name);
            assert!(w > 100 && h > 100 && colours > 3, "{name}");
            named += 1;
        } else if name.ends_with(".svg") {
            let svg = std::fs::read_to_string(&path).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{name}"
            );
            assert!(
                svg.contains("<polyline") || svg.contains("<circle"),
                "{name}"
            );
            named += 1;
        }
    }
    assert_eq!(named, 2 * embedded);
    assert!(
        html.contains("trajectory-trial-00000-normal.png"),
        "a top-down plot per case"
    );
    assert!(html.contains("trajectory-trial-00000-aeps.png"));
}
