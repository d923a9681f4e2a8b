//! `[ranging]`: when the exchanges happen and how they are timed.

use serde::Deserialize;

use crate::channel::twr::TwrScheme;

/// Most exchanges a reported range can be the mean of: the simulation takes the mean as centred on
/// the exchange (see the channel's averaged report), which holds while the window spans a fraction
/// of a second at the usual rates.
pub const MAX_AVERAGE_OF: usize = 16;

/// The exchange schedule: one update polls every anchor in turn, the exchanges evenly spaced over the
/// update period, so the person moves between the exchanges of one update (DESIGN §4: 6–10 Hz).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangingConfig {
    /// Position updates per second, Hz (default 10; the paper's hardware gave 6–7 Hz).
    pub update_rate_hz: f64,
    /// Two-way-ranging scheme, "ds-twr" (default) or "ss-twr".
    pub scheme: TwrScheme,
    /// Responder reply delay, seconds in its own clock (default 300 µs).
    pub reply_time_s: f64,
    /// DS-TWR: initiator's delay before the final message, seconds (default 300 µs).
    pub final_reply_time_s: f64,
    /// Probability that an exchange is lost for reasons the channel does not model (interference,
    /// collisions), 0–1 (default 0).
    pub dropout_probability: f64,
    /// Exchanges each reported range is the mean of, per anchor (default 1: each exchange's own).
    /// Some firmware averages its last few ranges before reporting; see the channel's averaged
    /// report for what the simulation averages.
    pub average_of: usize,
}

impl Default for RangingConfig {
    fn default() -> Self {
        Self {
            update_rate_hz: 10.0,
            scheme: TwrScheme::DsTwr,
            reply_time_s: crate::channel::twr::DEFAULT_REPLY_TIME_S,
            final_reply_time_s: crate::channel::twr::DEFAULT_REPLY_TIME_S,
            dropout_probability: 0.0,
            average_of: 1,
        }
    }
}

impl RangingConfig {
    /// Checks the values against a layout of `anchors` anchors; the error names the field.
    pub fn validate(&self, anchors: usize) -> Result<(), super::FieldError> {
        let err = |f: &str, r: &str| Err(super::FieldError::new(f, r));
        if !(self.update_rate_hz.is_finite() && self.update_rate_hz > 0.0) {
            return err("update_rate_hz", "must be > 0 Hz");
        }
        // All exchanges of an update must fit in its period.
        let slot = self.slot_s(anchors);
        if !(self.reply_time_s.is_finite() && self.reply_time_s > 0.0 && self.reply_time_s < slot) {
            return err(
                "reply_time_s",
                "must be > 0 and shorter than one exchange slot",
            );
        }
        if !(self.final_reply_time_s.is_finite()
            && self.final_reply_time_s > 0.0
            && self.final_reply_time_s < slot)
        {
            return err(
                "final_reply_time_s",
                "must be > 0 and shorter than one exchange slot",
            );
        }
        if !(0.0..=1.0).contains(&self.dropout_probability) {
            return err("dropout_probability", "must be within 0..1");
        }
        if !(1..=MAX_AVERAGE_OF).contains(&self.average_of) {
            return err(
                "average_of",
                &format!("must be 1–{MAX_AVERAGE_OF} exchanges"),
            );
        }
        Ok(())
    }

    /// Time between two exchanges, seconds.
    pub fn slot_s(&self, anchors: usize) -> f64 {
        1.0 / (self.update_rate_hz * anchors.max(1) as f64)
    }
}
