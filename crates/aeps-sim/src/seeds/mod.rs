//! Seeds: every random draw of a mission comes from here.
pub mod noise;
