//! Flight: the UAV model and its controller ([`uav`]), limited by the power the bus
//! delivers.
pub mod uav;
