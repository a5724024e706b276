//! The integration tests of aeps-nn, one module per file beside this one, built as
//! one test binary: one link of the dependencies instead of one per file, so
//! `cargo test --workspace` builds in a fraction of the time (the Speed issue, item
//! 3). Run one file's tests with `cargo test -p aeps-nn --test integration NAME::`.

mod bad_model_files;
mod bnn_calibration;
mod common;
mod dataset_file_format;
mod forward_pass_matches_burn;
mod gnn_learns;
mod model_file_round_trip;
mod robust_training;
mod training_determinism;
