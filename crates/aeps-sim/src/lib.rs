//! aeps-sim
