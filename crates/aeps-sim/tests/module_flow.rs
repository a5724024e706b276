//! The modules of aeps-sim follow one mission step in order, as ARCHITECTURE.md's
//! stage table lists them: a module may use only its own stage and the stages before
//! it (so no import circle can form between stages), every top-level module of
//! `src/` is in the table, and the table is in lib.rs's order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `(stage number, module)` rows of ARCHITECTURE.md's aeps-sim stage table: lines
/// `| N | `module` | ... |`.
fn stages() -> BTreeMap<String, u32> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../ARCHITECTURE.md");
    let text = std::fs::read_to_string(&path).expect("ARCHITECTURE.md");
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 4 {
            continue;
        }
        let (Ok(n), Some(m)) = (
            cells[1].parse::<u32>(),
            cells[2].strip_prefix('`').and_then(|c| c.strip_suffix('`')),
        ) else {
            continue;
        };
        if let Some(m) = m.strip_prefix("aeps-sim/src/") {
            let m = m.trim_end_matches('/').trim_end_matches(".rs");
            assert!(
                out.insert(m.to_string(), n).is_none(),
                "{m} listed twice in ARCHITECTURE.md"
            );
        }
    }
    assert!(
        out.len() >= 5,
        "ARCHITECTURE.md has no aeps-sim stage table (rows `| N | `aeps-sim/src/module/` | ... |`)"
    );
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The top-level modules a file names through `crate::`: `use crate::a::...`,
/// `use crate::{a, b::c}`, and paths `crate::a::x` in code. Comments are skipped.
fn crate_refs(text: &str) -> Vec<String> {
    let mut refs = Vec::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            if let Some(group) = after.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let name: String = item
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        refs.push(name);
                    }
                }
            } else {
                let name: String = after
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    refs.push(name);
                }
            }
            rest = after;
        }
    }
    refs
}

/// What lib.rs re-exports at the crate root (`pub use error::{...}`): names that
/// belong to the `error` stage.
fn root_reexports(lib: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for line in lib.lines() {
        let Some(rest) = line.trim().strip_prefix("pub use ") else {
            continue;
        };
        let Some((module, items)) = rest.split_once("::") else {
            continue;
        };
        let items = items
            .trim_end_matches(';')
            .trim_matches(|c| c == '{' || c == '}');
        for item in items.split(',') {
            out.insert(item.trim().to_string(), module.trim().to_string());
        }
    }
    out
}

#[test]
fn modules_use_only_their_own_stage_or_earlier_ones() {
    let stages = stages();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("lib.rs");
    let reexports = root_reexports(&lib);
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut violations = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).expect("under src");
        let top = rel
            .components()
            .next()
            .and_then(|c| c.as_os_str().to_str())
            .unwrap_or("")
            .trim_end_matches(".rs")
            .to_string();
        if top == "lib" {
            continue;
        }
        let Some(&own) = stages.get(&top) else {
            violations.push(format!(
                "{}: module `{top}` is not in ARCHITECTURE.md's stage table",
                rel.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(f).expect("source");
        for r in crate_refs(&text) {
            let module = reexports.get(&r).cloned().unwrap_or(r.clone());
            match stages.get(&module) {
                Some(&theirs) if theirs > own => violations.push(format!(
                    "{}: `{top}` (stage {own}) uses `crate::{r}` (`{module}`, stage {theirs}), a later stage",
                    rel.display()
                )),
                Some(_) => {}
                None => violations.push(format!(
                    "{}: `crate::{r}` is no module of the stage table",
                    rel.display()
                )),
            }
        }
    }
    assert!(violations.is_empty(), "\n{}", violations.join("\n"));
}

#[test]
fn the_stage_table_lists_every_module_in_lib_order() {
    let stages = stages();
    let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs"))
        .expect("lib.rs");
    let declared: Vec<String> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').to_string())
        .collect();
    let mut listed: Vec<(u32, String)> = stages.iter().map(|(m, n)| (*n, m.clone())).collect();
    listed.sort();
    let mut in_table: Vec<&String> = listed.iter().map(|(_, m)| m).collect();
    let mut in_lib: Vec<&String> = declared.iter().collect();
    in_table.sort();
    in_lib.sort();
    assert_eq!(
        in_table, in_lib,
        "ARCHITECTURE.md's table and lib.rs's `pub mod`s name the same modules"
    );
    // lib.rs's crate documentation lists the stages in the table's order.
    let mut last = 0;
    for (n, m) in &listed {
        let at = lib
            .find(&format!("[`{m}`]"))
            .unwrap_or_else(|| panic!("lib.rs's documentation does not name [`{m}`]"));
        assert!(
            at >= last,
            "lib.rs documents `{m}` (stage {n}) before an earlier stage"
        );
        last = at;
    }
}
