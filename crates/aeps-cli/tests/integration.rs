//! The integration tests of aeps-cli, one module per file beside this one, built as
//! one test binary: one link of the dependencies instead of one per file, so
//! `cargo test --workspace` builds in a fraction of the time (the Speed issue, item
//! 3). Run one file's tests with `cargo test -p aeps-cli --test integration NAME::`.

mod cli_outputs;
mod columns_reference;
mod common;
mod foxglove_layout;
mod interrupt_resume;
mod ladder_folder;
mod mcap_mission_log;
mod mcap_schemas_true;
mod merge_shards;
mod model_provenance;
mod module_order;
mod report_run_folder;
mod safe_run_folders;
mod schema_scenarios;
mod seed_override;
mod sweep_grid;
mod sweep_report;
mod sweep_shards;
mod thread_count_determinism;
