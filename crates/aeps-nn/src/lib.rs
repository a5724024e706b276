//! # aeps-nn: learned power predictors of planned trajectories
//!
//! burn (`=0.22.1`, pure-Rust `flex` CPU backend) models that predict the electrical
//! power of each knot of a planned trajectory with a standard deviation, behind
//! aeps-core's [`PowerPredictor`] trait (DESIGN.md section 6). No burn type appears in
//! this crate's public API.
//!
//! - [`dataset`]: labelled knots ([`PowerSample`]), their stable CSV format, grouping
//!   by trajectory and a seeded split; [`Label`] picks the training target.
//! - [`synthetic`]: seeded random plans labelled with the Liu physics power and a
//!   simulated power of known bias and noise (test and bench data).
//! - [`bnn`]: the Bayesian MLP (Bayes by Backprop, learned noise variance), predicted
//!   with Monte Carlo weight sets drawn once and a hand-written forward pass.
//! - [`gnn`]: a GraphSAGE-like network over the trajectory's chain of waypoints.
//! - [`model_file`]: one versioned JSON file per model.
//! - [`eval`]: MAE, RMSE, max error, NLL and 95 % coverage against the simulated power.
//! - [`study`]: the predictor study's per-plan sums, deficits and bootstrap intervals.
//! - [`reliability`]: reliability diagrams of the predicted intervals (stored in model
//!   files by `aeps-cli train`, drawn by `aeps-cli report`).
//!
//! Determinism: every random draw takes a ChaCha stream derived from the config's
//! seed (never burn's global RNG); burn is built without its `rayon` feature and
//! every burn call runs on a dedicated one-thread rayon pool, so the order of
//! floating-point sums does not depend on the thread count; inference is a plain
//! single-threaded loop. Training twice on the same data gives bit-identical weights.
//! (burn-flex's matrix products and this crate's inference kernel pick SIMD code for
//! the CPU at run time: results are reproducible on one machine, and may differ in
//! the last bits between CPU types.)
//!
//! Speed: inference does not use burn. The Monte Carlo weight sets (BNN) and the
//! weights (GNN) are plain f32 arrays run by a hand-written forward pass over blocks
//! of eight knots (AVX2 + FMA through `pulp` when the CPU has them, a portable loop
//! otherwise); tests check it against burn's forward pass to 1e-5.
//!
//! A limit of the feature schema: the per-knot features (speed, |acceleration|,
//! climb rate, |curvature|, length, mean |curvature|) do not say whether the UAV
//! speeds up or brakes, nor its vertical acceleration, though the physics power
//! depends strongly on both. The BNN, which sees one knot at a time, cannot learn
//! them; the GNN reads them off its neighbours through typed chain edges.
//!
//! ```no_run
//! use aeps_nn::{BnnTrainConfig, SyntheticConfig, evaluate, train_bnn};
//!
//! let data = SyntheticConfig::default().generate()?;
//! let (bnn, report) = train_bnn(&data, &BnnTrainConfig::default())?;
//! println!("stopped after {} epochs", report.epochs);
//! bnn.save("bnn.json")?;
//! let m = evaluate(&bnn, &data)?;
//! println!("MAE {:.2} W", m.mae_w);
//! # Ok::<(), aeps_nn::NnError>(())
//! ```
//!
//! [`PowerPredictor`]: aeps_core::predictor::PowerPredictor
//! [`PowerSample`]: aeps_core::sample::PowerSample

pub mod bnn;
pub mod dataset;
mod error;
pub mod eval;
pub mod gnn;
mod kernel;
mod layout;
pub mod model_file;
mod normalization;
pub mod reliability;
mod rng;
pub mod study;
pub mod synthetic;
mod training;

pub use bnn::{BnnPredictor, BnnTrainConfig, train_bnn, train_bnn_with_validation};
pub use dataset::{Dataset, DatasetSplit, Label, SplitConfig, SplitUnit, reconstruct_knots};
pub use error::{NnError, REBUILD_COMMAND};
pub use eval::{
    ConstantPredictor, EvalMetrics, PaperComparison, comparison_table, evaluate,
    evaluate_stored_physics, paper_comparison,
};
pub use gnn::{GnnPredictor, GnnTrainConfig, train_gnn, train_gnn_with_validation};
pub use model_file::{
    ModelKind, Provenance, load_predictor, model_kind, read_provenance, read_reliability,
};
pub use reliability::{Reliability, ReliabilityCurve};
pub use synthetic::SyntheticConfig;
pub use training::TrainReport;
