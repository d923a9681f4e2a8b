//! A range calibration bound to a layout, removing each range's bias: by where the tag is, and by the
//! levels the range reports.

use super::table::AnchorBias;
use crate::gap_bias::GapBias;
use crate::level_bias::RangeBiasTable;
use crate::math::{Point3, Real};
use crate::{RangeFrame, SignalLevels};

/// A [`super::RangeCalibration`] bound to a layout: one bias model per anchor, in the layout's order, per
/// relative heading.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeCorrection {
    /// (relative heading, rad, ascending; the layout's anchors' biases).
    pub(super) tables: Vec<(Real, Vec<AnchorBias>)>,
    /// The index of the table facing away (heading 0).
    pub(super) facing_away: usize,
    /// The tag's place on the person, (forward, left) m.
    pub(super) tag_offset: [Real; 2],
    /// The chip's bias against the first-path level, removed by each range's own level.
    pub(super) level_bias: Option<RangeBiasTable>,
    /// The excess against the RX − FP gap, removed by each range's own gap.
    pub(super) gap_bias: Option<GapBias>,
}

/// The excess `curve` gives a range of levels `levels` (0 without either).
pub(super) fn gap_bias_m(curve: Option<&GapBias>, levels: Option<&SignalLevels>) -> Real {
    match (curve, levels) {
        (Some(c), Some(l)) => c.bias_m(l.gap_db()),
        _ => 0.0,
    }
}

/// The bias `table` gives a range of first-path level `fp_dbm` (0 without either).
pub(super) fn level_bias_m(table: Option<&RangeBiasTable>, fp_dbm: Option<Real>) -> Real {
    match (table, fp_dbm) {
        (Some(t), Some(fp)) if fp.is_finite() => t.bias_m(fp),
        _ => 0.0,
    }
}

impl RangeCorrection {
    /// The part of a range's bias its levels tell, m: the chip's bias at its first-path level when
    /// the calibration removes it, and the excess its RX − FP gap tells when the calibration holds
    /// that curve (0 otherwise, or without levels). Add it to [`Self::bias`] or
    /// [`Self::bias_facing`], which depend on where the tag is.
    pub fn level_bias(&self, levels: Option<&SignalLevels>) -> Real {
        level_bias_m(self.level_bias.as_ref(), levels.map(|l| l.fp_dbm))
            + gap_bias_m(self.gap_bias.as_ref(), levels)
    }

    /// True when the correction removes each range's excess against its RX − FP gap.
    pub fn corrects_gap(&self) -> bool {
        self.gap_bias.is_some()
    }

    /// The bias of anchor `i`'s range to a tag at `tag` (robot frame), m, the person facing away.
    pub fn bias(&self, i: usize, tag: &Point3) -> Real {
        self.tables[self.facing_away].1[i].bias_at(tag)
    }

    /// The bias with the person facing `facing` (rad in the robot frame: the way they walk), or
    /// facing away from the robot when that is not known.
    pub fn bias_facing(&self, i: usize, tag: &Point3, facing: Option<Real>) -> Real {
        match facing.filter(|f| f.is_finite() && self.tables.len() > 1) {
            Some(phi) => self.bias_turned(i, tag, phi),
            None => self.bias(i, tag),
        }
    }

    /// The bias with the person facing `phi` (rad, robot frame): the relative heading is `phi` less
    /// the bearing of the person's centre (the tag less its offset on the person); linear between the
    /// two tables around it, the outermost table beyond them.
    fn bias_turned(&self, i: usize, tag: &Point3, phi: Real) -> Real {
        let (c, s) = (phi.cos(), phi.sin());
        let [f, l] = self.tag_offset;
        let (bx, by) = (tag.x - (c * f - s * l), tag.y - (s * f + c * l));
        let h = ((phi - by.atan2(bx)) + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let last = self.tables.len() - 1;
        let k = self.tables.partition_point(|t| t.0 <= h);
        if k == 0 {
            return self.tables[0].1[i].bias_at(tag);
        }
        if k > last {
            return self.tables[last].1[i].bias_at(tag);
        }
        let ((h0, a), (h1, b)) = (&self.tables[k - 1], &self.tables[k]);
        let w = (h - h0) / (h1 - h0);
        (1.0 - w) * a[i].bias_at(tag) + w * b[i].bias_at(tag)
    }

    /// `frame`'s ranges less their biases at the tag position `guess` and at their levels, into `out`
    /// (whose buffers are reused); a range that would turn negative is clamped at zero.
    pub fn correct_into(&self, frame: &RangeFrame, guess: &Point3, out: &mut RangeFrame) {
        // Field by field: a derived `clone_from` would allocate anew.
        out.t = frame.t;
        out.times.clone_from(&frame.times);
        out.levels.clone_from(&frame.levels);
        out.ranges.clear();
        out.ranges
            .extend(frame.ranges.iter().enumerate().map(|(i, r)| {
                r.map(|v| match self.tables[self.facing_away].1.get(i) {
                    Some(b) => {
                        (v - b.bias_at(guess) - self.level_bias(frame.levels_of(i).as_ref()))
                            .max(0.0)
                    }
                    None => v,
                })
            }));
    }
}
