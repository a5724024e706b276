//! aeps-nn
