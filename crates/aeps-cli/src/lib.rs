//! aeps-cli
pub mod mcap_log;
