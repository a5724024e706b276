//! docs/trials-columns.md and docs/decision-columns.md are the column references
//! generated from the one declaration of each file's columns (`aeps_cli::columns`,
//! `aeps_cli::decisions`): this test fails when a committed file differs, and rewrites
//! them when run with `UPDATE_DOCS=1`.

use std::path::Path;

fn check(doc: &str, want: &str, declared_in: &str, names: &[&str]) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs")
        .join(doc);
    if std::env::var_os("UPDATE_DOCS").is_some_and(|v| v == "1") {
        std::fs::write(&path, want).unwrap();
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "{} differs from the column declaration in {declared_in}; \
         regenerate it with `UPDATE_DOCS=1 cargo test -p aeps-cli --test integration columns_reference::`",
        path.display()
    );
    // Every column of the header is documented.
    for n in names {
        assert!(have.contains(&format!("| `{n}` |")), "{n}");
    }
}

#[test]
fn docs_trials_columns_md_is_generated_from_the_declaration() {
    let names: Vec<&str> = aeps_cli::columns::COLUMNS.iter().map(|c| c.name).collect();
    check(
        "trials-columns.md",
        &aeps_cli::columns::markdown(),
        "crates/aeps-cli/src/columns.rs",
        &names,
    );
}

#[test]
fn docs_decision_columns_md_is_generated_from_the_declaration() {
    let mut names: Vec<&str> = aeps_cli::decisions::DECISION_COLUMNS
        .iter()
        .map(|c| c.name)
        .collect();
    names.extend(
        aeps_cli::decisions::CANDIDATE_COLUMNS
            .iter()
            .map(|c| c.name),
    );
    names.extend(
        aeps_cli::decisions::ENCOUNTER_COLUMNS
            .iter()
            .map(|c| c.name),
    );
    check(
        "decision-columns.md",
        &aeps_cli::decisions::markdown(),
        "crates/aeps-cli/src/decisions.rs",
        &names,
    );
}
