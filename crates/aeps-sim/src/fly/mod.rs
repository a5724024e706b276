//! Flight: the UAV model and its controller ([`uav`]), limited by the power the bus
//! delivers.
pub mod step;
pub mod uav;

pub use step::FlightStep;
