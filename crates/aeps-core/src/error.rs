//! The crate's error type.

/// Everything that can be wrong with a configuration or an input handed to aeps-core.
///
/// Messages name the parameter, its value and what it must be, so that a user can
/// act on them.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    /// A parameter is outside its valid range.
    #[error("{field} must be {expected}, got {value}")]
    OutOfRange {
        /// Field path, e.g. `power.battery.max_power_w`.
        field: &'static str,
        /// What a valid value looks like, e.g. `> 0`.
        expected: &'static str,
        /// The value given.
        value: f64,
    },
    /// A table is malformed.
    #[error("{field}: {reason}")]
    BadTable {
        /// Field path.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The cells of the power system cannot sustain hover of the airframe.
    #[error(
        "infeasible power system: fuel cell + battery peak (P_max) is {p_max_w:.1} W but hovering the {mass_kg} kg airframe needs {hover_w:.1} W (short by {shortfall_w:.1} W); sustained hover must not depend on the ultracapacitor: raise power.fuel_cell.max_power_w and/or power.battery.max_power_w (the x10-scaled AEPS bus has 30 W + 130 W = 160 W)"
    )]
    CannotHover {
        /// Airframe mass.
        mass_kg: f64,
        /// Hover power of the airframe (W).
        hover_w: f64,
        /// Fuel cell + battery peak power (W).
        p_max_w: f64,
        /// hover_w - p_max_w.
        shortfall_w: f64,
    },
    /// A buffer handed in does not match the input length.
    #[error("output buffer holds {got} entries but {expected} knots were given")]
    BufferLength {
        /// Knots given.
        expected: usize,
        /// Buffer length.
        got: usize,
    },
    /// An input contains NaN or infinity.
    #[error("non-finite input: {what}")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
}

/// Check `value > 0` and finite.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CoreError::OutOfRange {
            field,
            expected: "a finite number > 0",
            value,
        })
    }
}

/// Check `value >= 0` and finite.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(CoreError::OutOfRange {
            field,
            expected: "a finite number >= 0",
            value,
        })
    }
}

/// Check `lo <= value <= hi`.
pub(crate) fn within(
    field: &'static str,
    expected: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
) -> Result<(), CoreError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(CoreError::OutOfRange {
            field,
            expected,
            value,
        })
    }
}
