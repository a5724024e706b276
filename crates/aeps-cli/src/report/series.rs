//! The time series a report plots: the `/power` topic of a mission's MCAP log.

use crate::mcap_log::{McapLogError, TOPIC_POWER, read_records};
use anyhow::{Result, bail};
use mcap::records::Record;
use serde::Deserialize;
use std::path::Path;

/// One `/power` series of a mission, in time order (NaN where a value was null).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PowerSeries {
    /// Simulation time (s).
    pub t_s: Vec<f64>,
    /// Load demanded by the propulsion (W).
    pub load_w: Vec<f64>,
    /// Fuel cell output (W).
    pub fuel_cell_w: Vec<f64>,
    /// Battery output (W, < 0 charging).
    pub battery_w: Vec<f64>,
    /// Capacitor output (W, < 0 charging).
    pub capacitor_w: Vec<f64>,
    /// Load not served (W).
    pub unmet_w: Vec<f64>,
    /// Battery state of charge.
    pub battery_soc: Vec<f64>,
    /// Capacitor state of charge.
    pub capacitor_soc: Vec<f64>,
    /// Predicted power for now from the current plan (W; NaN without a prediction).
    pub predicted_w: Vec<f64>,
}

/// A `/power` message as far as the report reads it.
#[derive(Deserialize)]
struct PowerMessage {
    t_s: f64,
    load_w: Option<f64>,
    fuel_cell_w: Option<f64>,
    battery_w: Option<f64>,
    capacitor_w: Option<f64>,
    unmet_w: Option<f64>,
    battery_soc: Option<f64>,
    capacitor_soc: Option<f64>,
    predicted_w: Option<f64>,
}

/// Read the `/power` topic of an MCAP file written by [`crate::mcap_log::McapLogger`],
/// CRCs checked.
pub fn read_power_series(path: &Path) -> Result<PowerSeries> {
    let mut power_channels = Vec::new();
    let mut messages: Vec<(u64, PowerMessage)> = Vec::new();
    let inconsistent = |reason: String| McapLogError::Inconsistent {
        path: path.to_path_buf(),
        reason,
    };
    read_records(path, |record| {
        match record {
            Record::Channel(c) if c.topic == TOPIC_POWER => {
                if c.message_encoding != "json" {
                    return Err(inconsistent(format!(
                        "{TOPIC_POWER} is {} encoded, expected json",
                        c.message_encoding
                    )));
                }
                power_channels.push(c.id);
            }
            Record::Message { header, data } if power_channels.contains(&header.channel_id) => {
                let m: PowerMessage = serde_json::from_slice(&data)
                    .map_err(|e| inconsistent(format!("bad {TOPIC_POWER} message: {e}")))?;
                messages.push((header.log_time, m));
            }
            _ => {}
        }
        Ok(())
    })?;
    if power_channels.is_empty() {
        bail!("{}: no {TOPIC_POWER} channel", path.display());
    }
    messages.sort_by_key(|(t, _)| *t);
    let mut s = PowerSeries::default();
    let v = |x: Option<f64>| x.unwrap_or(f64::NAN);
    for (_, m) in messages {
        s.t_s.push(m.t_s);
        s.load_w.push(v(m.load_w));
        s.fuel_cell_w.push(v(m.fuel_cell_w));
        s.battery_w.push(v(m.battery_w));
        s.capacitor_w.push(v(m.capacitor_w));
        s.unmet_w.push(v(m.unmet_w));
        s.battery_soc.push(v(m.battery_soc));
        s.capacitor_soc.push(v(m.capacitor_soc));
        s.predicted_w.push(v(m.predicted_w));
    }
    Ok(s)
}

/// Mean absolute error of `predicted - load` over samples where both are finite.
/// `(MAE, samples)`.
pub(super) fn mae(s: &PowerSeries) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0usize);
    for (p, l) in s.predicted_w.iter().zip(&s.load_w) {
        if p.is_finite() && l.is_finite() {
            sum += (p - l).abs();
            n += 1;
        }
    }
    (if n > 0 { sum / n as f64 } else { f64::NAN }, n)
}
