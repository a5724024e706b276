//! # aeps-cli: the command-line front end of the AEPS engine
//!
//! A thin binary over the libraries: it parses arguments into validated options, runs
//! paired missions in parallel ([`run`]), aggregates them ([`stats`]) and writes MCAP
//! logs ([`mcap_log`]). It owns no physics.
pub mod args;
pub mod columns;
pub mod csv;
pub mod mcap_log;
pub mod merge;
pub mod options;
pub mod report;
pub mod run;
pub mod run_folder;
pub mod schema;
pub mod stats;
pub mod summary;
pub mod sweep;
pub mod train;
