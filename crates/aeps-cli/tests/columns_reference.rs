//! docs/trials-columns.md is the column reference generated from the one declaration
//! of the result columns (`aeps_cli::columns`): this test fails when the committed
//! file differs, and rewrites it when run with `UPDATE_DOCS=1`.

use std::path::Path;

#[test]
fn docs_trials_columns_md_is_generated_from_the_declaration() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/trials-columns.md");
    let want = aeps_cli::columns::markdown();
    if std::env::var_os("UPDATE_DOCS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &want).unwrap();
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "{} differs from the column declaration in crates/aeps-cli/src/columns.rs; \
         regenerate it with `UPDATE_DOCS=1 cargo test -p aeps-cli --test columns_reference`",
        path.display()
    );
    // Every column of the header is documented.
    for c in aeps_cli::columns::COLUMNS {
        assert!(have.contains(&format!("| `{}` |", c.name)), "{}", c.name);
    }
}
