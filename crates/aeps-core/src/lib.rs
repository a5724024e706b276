//! # aeps-core: the physics of power for agile multirotor UAVs
//!
//! The embeddable heart of the AEPS engine (Agility-Enhanced Power Supply, after Liu,
//! Chen, Du & Liu, *Smart Power Supply for UAV Agility Enhancement Using Deep Neural
//! Networks*). Everything here is plain physics and bookkeeping that a flight
//! controller can link: no simulator, no ML framework, no allocation in the per-step
//! path. Built with `default-features = false` the crate is `#![no_std]` (math via
//! `libm`).
//!
//! - [`propulsion`]: electrical power of a multirotor from its velocity, acceleration
//!   and climb rate ([`propulsion::ZengModel`], [`propulsion::LiuModel`]).
//! - [`power_motion`]: the power-motion relation: the largest acceleration an
//!   available electrical power can buy, and the power a commanded acceleration needs.
//! - [`fuel_cell`], [`battery`], [`ultracapacitor`]: the three sources of the hybrid
//!   bus; [`bus::PowerBus`] steps them with converter efficiencies.
//! - [`ems`]: energy-management strategies (the paper's rule-based flowchart and the
//!   AEPS predictive pre-charge).
//! - [`predictor`]: the [`predictor::PowerPredictor`] trait, trajectory features, a
//!   physics predictor and an oracle.
//! - [`metrics`]: safety, trajectory complexity (Menger curvature) and agility.
//! - [`wind`]: seeded wind fields of time and position.
//! - [`feasibility`]: can this bus hover this airframe?
//!
//! ```
//! use aeps_core::prelude::*;
//!
//! // A 0.9 kg quadrotor on the x10-scaled AEPS bus (30 W fuel cell, 130 W battery,
//! // 300 W capacitor), run by the paper's rule-based strategy.
//! let model = LiuModel::iris_plus(0.9);
//! let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
//! let mut ems = RuleBasedStrategy::new(RuleBasedConfig::default());
//! let hover_w = model.power_w(&FlightState::hover());
//! assert!((hover_w - 81.9).abs() < 0.1);
//! let mut delivered = 0.0;
//! for _ in 0..100 {
//!     let step = bus.step(hover_w, 0.01, &mut ems);
//!     delivered += step.to_load_w * 0.01;
//! }
//! assert!((delivered - hover_w).abs() < 1e-6 * hover_w);
//! // The largest upward acceleration the cells alone (P_max = 160 W) can buy:
//! let pm = PowerMotion::new(&model);
//! let a = pm.max_acceleration(160.0, &FlightState::hover(), Vec3::Z).unwrap();
//! assert!(a > 3.0 && a < 6.0);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

pub mod battery;
pub mod bus;
pub mod ems;
pub mod error;
pub mod feasibility;
pub mod fuel_cell;
pub mod math;
pub mod metrics;
pub mod power_motion;
pub mod predictor;
pub mod propulsion;
pub mod sample;
pub mod ultracapacitor;
pub mod wind;

pub use error::CoreError;
pub use math::Vec3;

/// Gravity (m/s^2). 9.81, the value behind the published figures this crate is
/// tested against (Liu et al. give W = 8.829 N for 0.9 kg).
pub const G: f64 = 9.81;

/// The types most users need, in one import.
pub mod prelude {
    pub use crate::G;
    pub use crate::battery::{Battery, BatteryConfig};
    pub use crate::bus::{BusState, BusStep, PowerBus, PowerSystemConfig};
    pub use crate::ems::{
        Allocation, EnergyStrategy, PredictiveConfig, PredictiveStrategy, RuleBasedConfig,
        RuleBasedStrategy,
    };
    pub use crate::error::CoreError;
    pub use crate::feasibility::check_hover_feasible;
    pub use crate::fuel_cell::{FuelCell, FuelCellConfig};
    pub use crate::math::Vec3;
    pub use crate::metrics::{AgilityConfig, ComplexityAccumulator, MissionMetrics};
    pub use crate::power_motion::PowerMotion;
    pub use crate::predictor::{
        Knot, OraclePredictor, PhysicsPredictor, PowerEstimate, PowerPredictor, PredictionSummary,
    };
    pub use crate::propulsion::{FlightState, LiuModel, PowerModel, ZengModel};
    pub use crate::ultracapacitor::{Ultracapacitor, UltracapacitorConfig};
    pub use crate::wind::{NoWind, TurbulentWind, WindConfig, WindField};
}
