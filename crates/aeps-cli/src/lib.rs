//! aeps-cli
