//! Link budget of a DW1000 UWB link: channel plan, log-distance path loss, transmit power, receiver
//! sensitivity, and the DW1000 range bias versus received signal level (RSL).
//!
//! Sources (each item below cites the one it uses):
//! - Channel plan: the IEEE 802.15.4-2011 HRP UWB channels the DW1000 supports, centre and bandwidth as
//!   listed in the `dw1000` crate (repository jkelleyrtp/dw1000-rs, `dw1000/src/configs.rs`).
//! - Transmit power: the −41.3 dBm/MHz EIRP mask of FCC 47 CFR §15.519(c) (3.1–10.6 GHz); DWM1000
//!   datasheet v1.7 §2.1.2: "For most regions this is -41.3 dBm/MHz".
//! - Path loss: Friis; A. F. Molisch et al., "IEEE 802.15.4a channel model – final report"
//!   (IEEE 802.15-04-0662), PL(d) = PL0 + 10·n·log10(d/d0), d0 = 1 m.
//! - Sensitivity: DWM1000 datasheet v1.7, Table 8 (p. 12).
//! - Range bias: Decawave APS011 v1.0 (2014), "Sources of error in DW1000 based two-way ranging (TWR)
//!   schemes", §3, Table 2.

use serde::{Deserialize, Serialize};

use super::twr::SPEED_OF_LIGHT;
pub use uwb_localize::level_bias::RangeBiasTable;

/// Regulatory UWB EIRP spectral density limit, dBm/MHz (FCC 47 CFR §15.519(c); ETSI likewise).
pub const REGULATORY_PSD_DBM_PER_MHZ: f64 = -41.3;

/// DWM1000 sensitivity, channel 5, 16 MHz PRF, 6.8 Mb/s, 1 % PER, 20-byte payload, dBm/500 MHz
/// (DWM1000 datasheet v1.7, Table 8; at 10 % PER it is −94 dBm).
pub const SENSITIVITY_CH5_6M8_DBM: f64 = -93.0;

/// DWM1000 sensitivity, channel 5, 16 MHz PRF, 110 kb/s, 1 % PER, dBm (same table; −106 dBm at 10 % PER).
pub const SENSITIVITY_CH5_110K_DBM: f64 = -102.0;

/// Sensitivity loss of the 4 GHz channels against channel 5, dB: "Channel 2 is approximately 1 dB less
/// sensitive" (DWM1000 datasheet v1.7, note to Table 8).
pub const LOW_BAND_SENSITIVITY_PENALTY_DB: f64 = 1.0;

/// Why a link-budget value was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkBudgetError {
    /// Not a DW1000 channel number.
    #[error("the DW1000 has no UWB channel {0} (supported: 1, 2, 3, 4, 5, 7)")]
    UnknownChannel(u8),
    /// Not a DW1000 pulse repetition frequency.
    #[error("PRF must be 16 or 64 (MHz), got {0}")]
    UnknownPrf(u8),
    /// A number outside its range: non-finite, or a path-loss exponent ≤ 0.
    #[error("{what} = {value} is out of range (finite; path-loss exponent > 0)")]
    Invalid {
        /// Field name.
        what: &'static str,
        /// Offending value.
        value: f64,
    },
}

/// DW1000 RF channel. Serialised as its channel number (`channel = 5`), which is how the DW1000 user
/// manual and IEEE 802.15.4-2011 name channels; deserialising any other number fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum UwbChannel {
    /// Channel 1: 3494.4 MHz, 499.2 MHz bandwidth.
    Ch1,
    /// Channel 2: 3993.6 MHz, 499.2 MHz bandwidth.
    Ch2,
    /// Channel 3: 4492.8 MHz, 499.2 MHz bandwidth.
    Ch3,
    /// Channel 4: 3993.6 MHz, 1331.2 MHz bandwidth (DW1000 "wide band", 900 MHz receiver setting).
    Ch4,
    /// Channel 5: 6489.6 MHz, 499.2 MHz bandwidth.
    Ch5,
    /// Channel 7: 6489.6 MHz, 1081.6 MHz bandwidth (DW1000 "wide band", 900 MHz receiver setting).
    Ch7,
}

/// The channel plan: (number, centre frequency Hz, nominal bandwidth Hz), in [`UwbChannel`] order.
#[rustfmt::skip]
const CHANNEL_PLAN: [(u8, f64, f64); 6] = [
    (1, 3494.4e6, 499.2e6), (2, 3993.6e6, 499.2e6), (3, 4492.8e6, 499.2e6),
    (4, 3993.6e6, 1331.2e6), (5, 6489.6e6, 499.2e6), (7, 6489.6e6, 1081.6e6),
];
const CHANNELS: [UwbChannel; 6] = {
    use UwbChannel::*;
    [Ch1, Ch2, Ch3, Ch4, Ch5, Ch7]
};

impl UwbChannel {
    /// Centre frequency, Hz.
    pub fn centre_frequency_hz(self) -> f64 {
        CHANNEL_PLAN[self as usize].1
    }

    /// Nominal channel bandwidth, Hz.
    pub fn bandwidth_hz(self) -> f64 {
        CHANNEL_PLAN[self as usize].2
    }

    /// Channel number (1, 2, 3, 4, 5 or 7).
    pub fn number(self) -> u8 {
        CHANNEL_PLAN[self as usize].0
    }

    /// True for channels 4 and 7, which the DW1000 receives with its 900 MHz bandwidth setting (the
    /// "900 MHz" columns of APS011 Table 2); false for the 500 MHz channels 1, 2, 3, 5.
    pub fn is_wide_band(self) -> bool {
        matches!(self, Self::Ch4 | Self::Ch7)
    }
}

impl TryFrom<u8> for UwbChannel {
    type Error = LinkBudgetError;
    fn try_from(number: u8) -> Result<Self, Self::Error> {
        let found = CHANNELS.into_iter().find(|ch| ch.number() == number);
        found.ok_or(LinkBudgetError::UnknownChannel(number))
    }
}

impl From<UwbChannel> for u8 {
    fn from(channel: UwbChannel) -> u8 {
        channel.number()
    }
}

/// DW1000 pulse repetition frequency. Serialised as the number of MHz (`prf = 64`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum Prf {
    /// 16 MHz mean PRF.
    Mhz16,
    /// 64 MHz mean PRF.
    Mhz64,
}

impl TryFrom<u8> for Prf {
    type Error = LinkBudgetError;
    fn try_from(mhz: u8) -> Result<Self, Self::Error> {
        match mhz {
            16 => Ok(Self::Mhz16),
            64 => Ok(Self::Mhz64),
            other => Err(LinkBudgetError::UnknownPrf(other)),
        }
    }
}

impl From<Prf> for u8 {
    fn from(prf: Prf) -> u8 {
        match prf {
            Prf::Mhz16 => 16,
            Prf::Mhz64 => 64,
        }
    }
}

/// Log-distance path loss with a 1 m reference (IEEE 802.15.4a channel model final report, Molisch et
/// al. 2004/2006): PL(d) = PL0 + 10·n·log10(d / 1 m), in dB.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathLoss {
    /// PL0: loss at the 1 m reference distance, dB.
    pub reference_loss_db: f64,
    /// n: path-loss exponent, dimensionless (2 in free space).
    pub exponent: f64,
}

impl PathLoss {
    /// Distances below this, m, are evaluated at it (see [`PathLoss::loss_db`]).
    pub const MIN_DISTANCE_M: f64 = 0.1;

    /// PL0 `reference_loss_db` (dB at 1 m) and exponent n.
    pub const fn new(reference_loss_db: f64, exponent: f64) -> Self {
        Self {
            reference_loss_db,
            exponent,
        }
    }

    /// Free space at the channel centre: Friis PL0 = 20·log10(4π·f/c) at 1 m (44.5 dB on channel 2,
    /// 48.7 dB on channel 5), n = 2.
    pub fn free_space(channel: UwbChannel) -> Self {
        let k = 4.0 * std::f64::consts::PI * channel.centre_frequency_hz() / SPEED_OF_LIGHT;
        Self::new(20.0 * k.log10(), 2.0)
    }

    /// IEEE 802.15.4a CM1, residential LOS (2–10 GHz): PL0 = 43.9 dB, n = 1.79, as transcribed from
    /// the final report in MiXiM (repository omnetpp-models/mixim,
    /// `src/modules/analogueModel/UWBIRIEEE802154APathlossModel.cc`, CM1: "0.000040738, 1.79", "// -43.9
    /// dB"). The report's frequency term κ and antenna attenuation term are not applied here.
    pub fn ieee802154a_residential_los() -> Self {
        Self::new(43.9, 1.79)
    }

    /// IEEE 802.15.4a CM2, residential NLOS: PL0 = 48.7 dB, n = 4.58 (same file, CM2: "0.00001349,
    /// 4.58"; 10·log10(1.349e-5) = −48.7 dB).
    pub fn ieee802154a_residential_nlos() -> Self {
        Self::new(48.7, 4.58)
    }

    /// Path loss at `distance_m` metres, dB. Distances below [`PathLoss::MIN_DISTANCE_M`] (and NaN or
    /// negative ones) are held at 0.1 m: the log law diverges as d → 0 and is not physical there — the
    /// antennas sit in each other's reactive near field (λ/2π ≈ 7–14 mm on these channels, modules a
    /// few centimetres long) and the receiver is deep in saturation (APS011 Table 2 stops at −61 dBm).
    pub fn loss_db(&self, distance_m: f64) -> f64 {
        let d = distance_m.max(Self::MIN_DISTANCE_M);
        self.reference_loss_db + 10.0 * self.exponent * d.log10()
    }
}

/// Default sensitivity, dBm: 6.8 Mb/s, 1 % PER (DWM1000 datasheet v1.7, Table 8), 1 dB worse on the
/// 4 GHz channels. Assumption: the table gives 16 MHz PRF only; the same figure is used at 64 MHz
/// PRF and for the wide-band channels 4 and 7.
fn dw1000_sensitivity_dbm(channel: UwbChannel) -> f64 {
    match channel {
        UwbChannel::Ch5 | UwbChannel::Ch7 => SENSITIVITY_CH5_6M8_DBM,
        _ => SENSITIVITY_CH5_6M8_DBM + LOW_BAND_SENSITIVITY_PENALTY_DB,
    }
}

/// Transmit power and detection limits of a DW1000 link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkBudget {
    /// RF channel.
    pub channel: UwbChannel,
    /// Pulse repetition frequency.
    pub prf: Prf,
    /// Total transmit power over the channel, dBm, fed to a 0 dBi reference antenna. Default: the
    /// −41.3 dBm/MHz mask over the nominal bandwidth, −41.3 + 10·log10(499.2) = −14.3 dBm on the
    /// 500 MHz channels (assumption: a flat spectrum exactly at the mask); antenna gains come on top.
    pub tx_power_dbm: f64,
    /// Line-of-sight path loss. Default: free space at the channel centre, because APS011 §3.4 derives
    /// its RSL from Friis and the DW1000 driver's range-indexed bias tables agree with APS011 Table 2
    /// through Friis at −14.3 dBm to within about 1 cm (see the tests).
    pub los_path_loss: PathLoss,
    /// Received power below which the exchange is lost, dBm. Default: see [`SENSITIVITY_CH5_6M8_DBM`]
    /// (−93 dBm on channels 5 and 7, −92 dBm on the 4 GHz channels).
    pub sensitivity_dbm: f64,
}

impl LinkBudget {
    /// Default DW1000 link on `channel` at `prf` (values and sources in the field docs).
    pub fn dw1000(channel: UwbChannel, prf: Prf) -> Self {
        Self {
            channel,
            prf,
            tx_power_dbm: REGULATORY_PSD_DBM_PER_MHZ
                + 10.0 * (channel.bandwidth_hz() / 1e6).log10(),
            los_path_loss: PathLoss::free_space(channel),
            sensitivity_dbm: dw1000_sensitivity_dbm(channel),
        }
    }

    /// Received power: tx + gains − PL(d) − extra losses (penetration, body), dBm. Gains in dBi,
    /// `extra_loss_db` in dB (positive = loss), `distance_m` in metres (clamped as in [`PathLoss::loss_db`]).
    pub fn received_power_dbm(
        &self,
        distance_m: f64,
        tx_gain_dbi: f64,
        rx_gain_dbi: f64,
        extra_loss_db: f64,
    ) -> f64 {
        self.tx_power_dbm + tx_gain_dbi + rx_gain_dbi
            - self.los_path_loss.loss_db(distance_m)
            - extra_loss_db
    }

    /// True when `received_power_dbm` (dBm) is at or above the sensitivity; false below it and for NaN.
    pub fn is_detected(&self, received_power_dbm: f64) -> bool {
        received_power_dbm >= self.sensitivity_dbm
    }

    /// Checks that every number is finite and the path-loss exponent positive.
    pub fn validate(&self) -> Result<(), LinkBudgetError> {
        let pl = self.los_path_loss;
        let bad = |what, value| Err(LinkBudgetError::Invalid { what, value });
        #[rustfmt::skip]
        let finite = [("tx_power_dbm", self.tx_power_dbm), ("sensitivity_dbm", self.sensitivity_dbm), ("los_path_loss.reference_loss_db", pl.reference_loss_db)];
        if let Some((what, value)) = finite.into_iter().find(|(_, v)| !v.is_finite()) {
            return bad(what, value);
        }
        if !(pl.exponent > 0.0 && pl.exponent.is_finite()) {
            return bad("los_path_loss.exponent", pl.exponent);
        }
        Ok(())
    }
}

/// The DW1000's range bias for `channel` and `prf`: APS011 Table 2 for the channel's receiver
/// bandwidth (500 MHz for channels 1, 2, 3, 5; 900 MHz for 4, 7). It does not depend on the centre
/// frequency.
pub fn dw1000_range_bias(channel: UwbChannel, prf: Prf) -> RangeBiasTable {
    RangeBiasTable::aps011(channel.is_wide_band(), prf == Prf::Mhz64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::de::{IntoDeserializer, value::Error};

    const C: f64 = 299_792_458.0;
    #[rustfmt::skip]
    const ALL: [UwbChannel; 6] = [UwbChannel::Ch1, UwbChannel::Ch2, UwbChannel::Ch3, UwbChannel::Ch4, UwbChannel::Ch5, UwbChannel::Ch7];

    fn friis_db(f_hz: f64) -> f64 {
        20.0 * (4.0 * std::f64::consts::PI * f_hz / C).log10()
    }

    #[test]
    fn channel_plan_and_serde_names() {
        // (number, centre MHz, bandwidth MHz) as in dw1000-rs `dw1000/src/configs.rs`.
        #[rustfmt::skip]
        let plan = [(1, 3494.4, 499.2), (2, 3993.6, 499.2), (3, 4492.8, 499.2), (4, 3993.6, 1331.2), (5, 6489.6, 499.2), (7, 6489.6, 1081.6)];
        for (n, f, bw) in plan {
            let ch = UwbChannel::try_from(n).unwrap();
            assert_eq!(ch.number(), n);
            assert!((ch.centre_frequency_hz() - f * 1e6).abs() < 1e-3);
            assert!((ch.bandwidth_hz() - bw * 1e6).abs() < 1e-3);
            assert_eq!(
                UwbChannel::deserialize(n.into_deserializer()),
                Ok::<_, Error>(ch)
            );
        }
        assert!(
            UwbChannel::deserialize(6u8.into_deserializer())
                .map_err(|_: Error| ())
                .is_err()
        );
        assert_eq!(
            Prf::deserialize(64u8.into_deserializer()),
            Ok::<_, Error>(Prf::Mhz64)
        );
        assert!(Prf::try_from(32).is_err() && u8::from(Prf::Mhz16) == 16);
    }

    #[test]
    fn friis_at_one_metre_and_six_db_per_doubling() {
        let pl = PathLoss::free_space(UwbChannel::Ch5);
        assert!((pl.loss_db(1.0) - friis_db(6489.6e6)).abs() < 1e-9);
        assert!((pl.loss_db(1.0) - 48.7).abs() < 0.05);
        for d in [0.3, 1.0, 2.5, 7.0, 40.0] {
            assert!((pl.loss_db(2.0 * d) - pl.loss_db(d) - 6.0206).abs() < 1e-4);
        }
        let ch2 = PathLoss::free_space(UwbChannel::Ch2);
        assert!((ch2.loss_db(1.0) - friis_db(3993.6e6)).abs() < 1e-9);
        // Below 0.1 m (and for NaN or negative input) the loss is held at its 0.1 m value.
        for d in [0.0, 0.05, -3.0, f64::NAN] {
            assert_eq!(ch2.loss_db(d), ch2.loss_db(0.1));
        }
        assert!((ch2.loss_db(0.1) - (ch2.loss_db(1.0) - 20.0)).abs() < 1e-9);
        let nlos = PathLoss::ieee802154a_residential_nlos().loss_db(10.0);
        assert!((nlos - (48.7 + 45.8)).abs() < 1e-9);
    }

    #[test]
    fn tx_power_is_the_mask_over_the_bandwidth() {
        let lb = LinkBudget::dw1000(UwbChannel::Ch2, Prf::Mhz16);
        assert!((lb.tx_power_dbm - (-41.3 + 10.0 * 499.2f64.log10())).abs() < 1e-12);
        assert!((lb.tx_power_dbm - (-14.3)).abs() < 0.05);
        let ch4 = LinkBudget::dw1000(UwbChannel::Ch4, Prf::Mhz64).tx_power_dbm;
        assert!((ch4 - (-41.3 + 10.0 * 1331.2f64.log10())).abs() < 1e-12);
        for ch in ALL {
            LinkBudget::dw1000(ch, Prf::Mhz16).validate().unwrap();
        }
    }

    #[test]
    fn received_power_arithmetic_and_detection_boundary() {
        let mut lb = LinkBudget::dw1000(UwbChannel::Ch5, Prf::Mhz64);
        lb.tx_power_dbm = -14.3;
        lb.los_path_loss = PathLoss::new(40.0, 2.0);
        // −14.3 + 1.5 − 2.0 − (40 + 20·log10 4) − 3.0 = −69.8412 dBm
        let rx = lb.received_power_dbm(4.0, 1.5, -2.0, 3.0);
        assert!((rx - (-14.3 + 1.5 - 2.0 - (40.0 + 20.0 * 4f64.log10()) - 3.0)).abs() < 1e-12);
        assert!((rx - (-69.841_2)).abs() < 1e-3);
        assert_eq!(lb.sensitivity_dbm, -93.0); // DWM1000 DS Table 8, ch 5, 6.8 Mb/s, 1 % PER
        let ch2 = LinkBudget::dw1000(UwbChannel::Ch2, Prf::Mhz16).sensitivity_dbm;
        assert_eq!(ch2, -92.0); // "approximately 1 dB less sensitive"
        assert!(lb.is_detected(-93.0) && lb.is_detected(-50.0));
        assert!(!lb.is_detected(-93.000_001) && !lb.is_detected(f64::NAN));
        assert!(!lb.is_detected(f64::NEG_INFINITY));
        assert!((-106.0..=-93.0).contains(&SENSITIVITY_CH5_110K_DBM));
        lb.los_path_loss.exponent = 0.0;
        assert!(lb.validate().is_err());
        lb.los_path_loss = PathLoss::ieee802154a_residential_los();
        lb.validate().unwrap();
        lb.sensitivity_dbm = f64::NAN;
        assert!(lb.validate().is_err());
    }

    /// Decawave `deca_range_tables.c` (lab11/dw1000-driver): the correction to subtract, in cm, is
    /// `i + CM_OFFSET` for a measured range in (table[i-1], table[i]] × 25 cm. Each interval's mid-range
    /// through the default budget (Friis, −14.3 dBm, 0 dBi) must land on APS011 Table 2 within ≈ 1 cm
    /// wherever that RSL lies inside Table 2; this also pins the sign convention.
    #[test]
    fn driver_range_tables_agree_with_aps011_through_friis() {
        #[rustfmt::skip]
        let cases: [(UwbChannel, Prf, i32, &[u8]); 4] = [
            (UwbChannel::Ch2, Prf::Mhz16, -23, &[1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 15, 18, 20, 22, 24, 27, 29, 32, 35, 38, 41, 44, 47, 51, 55, 58, 62, 66, 71, 78, 85, 96, 111, 135, 194, 240, 255]),
            (UwbChannel::Ch5, Prf::Mhz16, -23, &[1, 1, 2, 3, 4, 5, 6, 6, 7, 8, 9, 11, 12, 14, 15, 16, 18, 20, 21, 23, 25, 27, 29, 31, 34, 36, 38, 41, 44, 48, 53, 59, 68, 83, 120, 148, 255]),
            (UwbChannel::Ch2, Prf::Mhz64, -17, &[1, 2, 2, 3, 4, 4, 6, 9, 12, 14, 17, 19, 21, 24, 26, 28, 31, 33, 37, 42, 49, 68, 89, 105, 138, 255]),
            (UwbChannel::Ch5, Prf::Mhz64, -17, &[1, 1, 1, 2, 2, 3, 4, 6, 7, 9, 10, 12, 13, 15, 16, 17, 19, 21, 23, 26, 30, 42, 55, 65, 85, 255]),
        ];
        for (ch, prf, offset, table) in cases {
            let (lb, bias) = (LinkBudget::dw1000(ch, prf), dw1000_range_bias(ch, prf));
            let mut compared = 0;
            for (i, w) in table.windows(2).enumerate().map(|(i, w)| (i + 1, w)) {
                let (lo, hi) = (f64::from(w[0]) * 0.25, f64::from(w[1]) * 0.25);
                let rsl = lb.received_power_dbm(0.5 * (lo + hi), 0.0, 0.0, 0.0);
                if !(hi > lo) || w[1] == 255 || !(-93.0..=-61.0).contains(&rsl) {
                    continue;
                }
                let diff = bias.bias_m(rsl) - f64::from(i as i32 + offset) / 100.0;
                assert!(
                    diff.abs() < 0.015,
                    "{ch:?} {prf:?} i={i} rsl={rsl:.1} diff={diff:.3}"
                );
                compared += 1;
            }
            assert!(compared >= 14, "{compared}");
        }
    }
}
