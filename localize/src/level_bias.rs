//! The DW1000's range bias against the received level (Decawave APS011 v1.0, 2014, "Sources of error
//! in DW1000 based two-way ranging (TWR) schemes", §3, Table 2): the leading edge of a weak pulse
//! crosses the detection threshold later than that of a strong one, so weak links read long and strong
//! ones short, by up to ±0.3 m. A DW1000 reports its ranges uncorrected; drivers remove the bias with
//! this table. The simulated channel adds it by each link's first-path power; the range calibration
//! ([`crate::range_calibration`]) removes it by each range's reported first-path level
//! ([`crate::SignalLevels::fp_dbm`]), which follows the bias as a body or a wall weakens the first
//! path, where a table over the tag's place cannot.

use crate::LocalizeError;

fn bad_table(reason: &'static str) -> LocalizeError {
    LocalizeError::invalid("range bias table", reason)
}

/// APS011 Table 2, 500 MHz bandwidth (channels 1, 2, 3, 5), range bias in cm from −93 dBm upwards in
/// 2 dB steps to −61 dBm: 16 MHz PRF then 64 MHz PRF. Transcribed as in the `dw1000` crate 0.6
/// (jkelleyrtp/dw1000-rs, `dw1000/src/range_bias.rs`: "The first index is at -93 RSL(dBm) and every
/// next index is 2 dBm higher ... The output is the bias in centimeters"); the same values, in mm and
/// ordered from −61 dBm, are `BIAS_500_16`/`BIAS_500_64` of thotro/arduino-dw1000 `src/DW1000.h`.
#[rustfmt::skip]
const APS011_500_MHZ_CM: [[f64; 17]; 2] = [
    [11.0, 10.6, 9.7, 8.4, 6.5, 3.6, 0.0, -3.1, -5.9, -8.4, -10.9, -12.7, -14.3, -16.3, -17.9, -18.7, -19.8],
    [8.1, 7.6, 7.1, 6.2, 4.9, 4.2, 3.5, 2.1, 0.0, -2.7, -5.1, -6.9, -8.2, -9.3, -10.0, -10.5, -11.0],
];
/// APS011 Table 2, 900 MHz bandwidth (channels 4, 7), cm, −95 dBm to −61 dBm in 2 dB steps, 16 then
/// 64 MHz PRF (same two transcriptions; arduino-dw1000 stores these in 2 mm units).
#[rustfmt::skip]
const APS011_900_MHZ_CM: [[f64; 18]; 2] = [
    [39.4, 35.6, 33.9, 32.1, 29.4, 25.4, 21.0, 15.8, 9.7, 4.2, 0.0, -5.1, -9.5, -13.8, -17.6, -21.0, -24.4, -27.5],
    [28.4, 26.4, 24.5, 23.3, 19.7, 17.5, 15.3, 12.7, 9.1, 4.9, 0.0, -5.8, -10.0, -15.0, -19.9, -23.5, -26.6, -29.5],
];

/// DW1000 range bias versus received signal level (Decawave APS011 §3, Table 2). Positive bias = range
/// reported too long: bias = measured − true, so the true range is measured − bias. Weak signals cross
/// the leading-edge threshold later and read long; strong ones read short. Serialised as a list of
/// `[rsl_dbm, bias_m]` pairs, validated on load.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "Vec<(f64, f64)>", into = "Vec<(f64, f64)>")
)]
pub struct RangeBiasTable {
    /// (RSL dBm, bias m), strictly increasing in RSL, at least one point.
    points: Vec<(f64, f64)>,
}

impl RangeBiasTable {
    /// A table from (RSL dBm, bias m) points; they must be finite, non-empty and strictly increasing
    /// in RSL.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self, LocalizeError> {
        if points.is_empty() {
            return Err(bad_table("no points"));
        }
        if points
            .iter()
            .any(|&(r, b)| !r.is_finite() || !b.is_finite())
        {
            return Err(bad_table("non-finite value"));
        }
        if points.windows(2).any(|w| !(w[0].0 < w[1].0)) {
            return Err(bad_table("RSL not strictly increasing"));
        }
        Ok(Self { points })
    }

    /// APS011 Table 2 for a receiver bandwidth of 900 MHz (`wide_band`: channels 4 and 7) or 500 MHz
    /// (channels 1, 2, 3, 5) and a PRF of 64 MHz (`prf_64`) or 16 MHz, converted from cm to m.
    /// Its sign convention is the drivers': Decawave's `dwt_getrangebias()` users compute
    /// `distance - dwt_getrangebias(...)`, arduino-dw1000 `correctTimestamp()` does
    /// `timestamp -= adjustmentTime` with the table value; so the table holds measured − true.
    /// (Decawave's driver tables, `range25cm16PRFnb` etc. in `deca_range_tables.c`, are indexed by the
    /// measured range in 25 cm units, not by RSL; through Friis at −14.3 dBm they match this table to
    /// about 1 cm: `uwb_sim`'s link-budget tests check it.)
    pub fn aps011(wide_band: bool, prf_64: bool) -> Self {
        let column = usize::from(prf_64);
        let (first_dbm, cm): (f64, &[f64]) = if wide_band {
            (-95.0, &APS011_900_MHZ_CM[column])
        } else {
            (-93.0, &APS011_500_MHZ_CM[column])
        };
        let points = cm
            .iter()
            .enumerate()
            .map(|(i, &c)| (first_dbm + 2.0 * i as f64, c / 100.0));
        Self {
            points: points.collect(),
        }
    }

    /// The (RSL dBm, bias m) points, increasing in RSL.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Bias at a received level, metres, linear interpolation, clamped at the table ends
    /// (`received_power_dbm` in dBm; −∞ gives the weak end; NaN gives NaN).
    pub fn bias_m(&self, received_power_dbm: f64) -> f64 {
        let p = received_power_dbm;
        let (Some(&(x0, y0)), Some(&(xn, yn))) = (self.points.first(), self.points.last()) else {
            return 0.0;
        };
        if p.is_nan() {
            return f64::NAN;
        }
        if p <= x0 {
            return y0;
        }
        if p >= xn {
            return yn;
        }
        let i = self.points.partition_point(|&(x, _)| x <= p);
        match (self.points.get(i.wrapping_sub(1)), self.points.get(i)) {
            (Some(&(xa, ya)), Some(&(xb, yb))) => ya + (p - xa) / (xb - xa) * (yb - ya),
            _ => yn,
        }
    }
}

impl TryFrom<Vec<(f64, f64)>> for RangeBiasTable {
    type Error = LocalizeError;
    fn try_from(points: Vec<(f64, f64)>) -> Result<Self, Self::Error> {
        Self::new(points)
    }
}

impl From<RangeBiasTable> for Vec<(f64, f64)> {
    fn from(table: RangeBiasTable) -> Self {
        table.points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// APS011 Table 2 as printed (cm), an independent copy: first RSL (dBm), values every +2 dB.
    #[rustfmt::skip]
    fn printed(wide: bool, prf_64: bool) -> (f64, &'static [f64]) {
        match (wide, prf_64) {
            (false, false) => (-93.0, &[11.0, 10.6, 9.7, 8.4, 6.5, 3.6, 0.0, -3.1, -5.9, -8.4, -10.9, -12.7, -14.3, -16.3, -17.9, -18.7, -19.8]),
            (false, true) => (-93.0, &[8.1, 7.6, 7.1, 6.2, 4.9, 4.2, 3.5, 2.1, 0.0, -2.7, -5.1, -6.9, -8.2, -9.3, -10.0, -10.5, -11.0]),
            (true, false) => (-95.0, &[39.4, 35.6, 33.9, 32.1, 29.4, 25.4, 21.0, 15.8, 9.7, 4.2, 0.0, -5.1, -9.5, -13.8, -17.6, -21.0, -24.4, -27.5]),
            (true, true) => (-95.0, &[28.4, 26.4, 24.5, 23.3, 19.7, 17.5, 15.3, 12.7, 9.1, 4.9, 0.0, -5.8, -10.0, -15.0, -19.9, -23.5, -26.6, -29.5]),
        }
    }

    #[test]
    fn bias_table_reproduces_aps011_interpolates_clamps_and_is_monotone() {
        for (wide, prf) in [(false, false), (false, true), (true, false), (true, true)] {
            let t = RangeBiasTable::aps011(wide, prf);
            let (first, cm) = printed(wide, prf);
            assert_eq!(t.points().len(), cm.len());
            for (i, pair) in cm.windows(2).enumerate() {
                let rsl = first + 2.0 * i as f64;
                assert_eq!(t.bias_m(rsl), pair[0] / 100.0, "{wide} {prf} {rsl}");
                assert_eq!(t.bias_m(rsl + 2.0), pair[1] / 100.0);
                for f in [0.25, 0.5, 0.75] {
                    let lin = (pair[0] + f * (pair[1] - pair[0])) / 100.0;
                    assert!((t.bias_m(rsl + 2.0 * f) - lin).abs() < 1e-12);
                }
            }
            let (weak, strong) = (cm[0] / 100.0, cm[cm.len() - 1] / 100.0);
            assert_eq!(
                (t.bias_m(-300.0), t.bias_m(f64::NEG_INFINITY), t.bias_m(0.0)),
                (weak, weak, strong)
            );
            assert!(t.bias_m(f64::NAN).is_nan());
            // APS011 is monotone over its whole span: the stronger the signal, the shorter the reading.
            let sweep: Vec<f64> = (0..=4000)
                .map(|k| t.bias_m(-100.0 + 0.01 * f64::from(k)))
                .collect();
            assert!(sweep.windows(2).all(|w| w[1] <= w[0]));
        }
        // 500 MHz, 16 MHz PRF: +11 cm at −93 dBm, 0 at −81 dBm, ≈ −20 cm at −61 dBm.
        let t = RangeBiasTable::aps011(false, false);
        assert!((t.bias_m(-93.0) - 0.11).abs() < 1e-12 && t.bias_m(-81.0) == 0.0);
        assert!((t.bias_m(-61.0) - (-0.20)).abs() < 0.005);
    }

    #[test]
    fn custom_tables_are_validated() {
        assert!(RangeBiasTable::new(vec![]).is_err());
        assert!(RangeBiasTable::new(vec![(-80.0, 0.1), (-80.0, 0.0)]).is_err());
        assert!(RangeBiasTable::new(vec![(-70.0, 0.1), (-80.0, 0.0)]).is_err());
        assert!(RangeBiasTable::new(vec![(f64::NAN, 0.1)]).is_err());
        let one = RangeBiasTable::new(vec![(-80.0, 0.05)]).unwrap();
        assert!([-90.0, -80.0, -10.0].iter().all(|&p| one.bias_m(p) == 0.05));
        let two: RangeBiasTable = vec![(-90.0, 0.1), (-70.0, -0.1)].try_into().unwrap();
        assert_eq!(two.bias_m(-80.0), 0.0);
        assert_eq!(Vec::from(two), vec![(-90.0, 0.1), (-70.0, -0.1)]);
    }
}
