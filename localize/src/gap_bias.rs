//! A range's excess against the gap between its received and first-path levels (RX − FP): where the
//! first path is weakened (a body or a wall on it), the chip's leading edge lands on a later, detoured
//! or penetrated path, and the weaker the first path against the whole response, the later. NLOS
//! mitigation by regressing the range error on the response's features is S. Maranò, W. M. Gifford,
//! H. Wymeersch, M. Z. Win, "NLOS identification and mitigation for localization based on UWB
//! experimental data", IEEE JSAC 28(7), 2010; here the one feature every DW1000 reports beside the
//! range, fitted with the per-anchor tables of a range calibration ([`crate::range_calibration`]).
//!
//! The model is a curve shared by the anchors, zero up to Decawave's mark of likely line of sight
//! (APS006 Part 2: a gap under 6 dB), piecewise linear over nodes every [`NODE_SPACING_DB`] above it up
//! to the gaps the calibration saw, and held at its last node beyond them (no extrapolation past the
//! data). It is fitted jointly with the tables, as one penalised least-squares problem (second
//! differences along the curve, as along the tables), robust to outliers as they are: the tables
//! keep what depends on where the tag is, the curve what the gap tells beyond it.

use crate::LocalizeError;
use crate::math::Real;
use crate::range_calibration::MAX_BIAS_M;

/// Gap up to which a range counts as line of sight and is not corrected, dB (APS006 Part 2).
pub const LOS_MARK_DB: Real = 6.0;
/// Spacing of the curve's nodes, dB.
pub const NODE_SPACING_DB: Real = 2.0;
/// Most nodes of a curve (6 to 40 dB).
pub const MAX_NODES: usize = 18;
/// Fewest samples above the mark for a curve: fewer and no curve is fitted.
pub const MIN_SAMPLES: usize = 20;
/// The quantile of the samples' gaps the last node covers: a few extreme gaps do not stretch the
/// curve.
const LAST_NODE_QUANTILE: Real = 0.98;

/// The excess of a range against its RX − FP gap (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GapBias {
    /// The nodes' gaps, dB: [`LOS_MARK_DB`] and on every [`NODE_SPACING_DB`] above it.
    pub nodes_db: Vec<Real>,
    /// The excess at each node, m; 0 at the first.
    pub bias_m: Vec<Real>,
}

impl GapBias {
    /// The excess of a range whose levels differ by `gap_db` (RX − FP), m: 0 at or under the mark or
    /// for a non-finite gap, the last node's beyond it.
    pub fn bias_m(&self, gap_db: Real) -> Real {
        Self::weights(&self.nodes_db, gap_db)
            .iter()
            .map(|&(j, w)| w * self.bias_m[j])
            .sum()
    }

    /// The two nodes of `nodes` around `gap_db` with their interpolation weights: all weight on the
    /// first node at or under it (or for a non-finite gap), on the last beyond it.
    pub(crate) fn weights(nodes: &[Real], gap_db: Real) -> [(usize, Real); 2] {
        let n = nodes.len();
        if !(gap_db > nodes[0]) {
            return [(0, 1.0), (0, 0.0)];
        }
        if gap_db >= nodes[n - 1] {
            return [(n - 1, 1.0), (n - 1, 0.0)];
        }
        let j = nodes.partition_point(|g| *g <= gap_db) - 1;
        let w = (gap_db - nodes[j]) / (nodes[j + 1] - nodes[j]);
        [(j, 1.0 - w), (j + 1, w)]
    }

    /// The nodes of a curve for samples of these gaps (dB): from the mark on every
    /// [`NODE_SPACING_DB`] up to the 98th percentile of those above it; `None` when fewer than
    /// [`MIN_SAMPLES`] lie above the mark.
    pub(crate) fn nodes_for(gaps: &[Real]) -> Option<Vec<Real>> {
        let mut above: Vec<Real> = gaps
            .iter()
            .copied()
            .filter(|g| g.is_finite() && *g > LOS_MARK_DB)
            .collect();
        if above.len() < MIN_SAMPLES {
            return None;
        }
        above.sort_by(Real::total_cmp);
        let last = above[((above.len() - 1) as Real * LAST_NODE_QUANTILE) as usize];
        let count =
            (((last - LOS_MARK_DB) / NODE_SPACING_DB).ceil() as usize + 1).clamp(2, MAX_NODES);
        Some(
            (0..count)
                .map(|k| LOS_MARK_DB + k as Real * NODE_SPACING_DB)
                .collect(),
        )
    }

    /// Checks a curve read from a file.
    pub fn validate(&self) -> Result<(), LocalizeError> {
        let bad = |reason: String| LocalizeError::invalid("range calibration gap_bias", reason);
        let n = self.nodes_db.len();
        if !(2..=MAX_NODES).contains(&n) || self.bias_m.len() != n {
            return Err(bad(format!(
                "{n} nodes and {} biases: 2 to {MAX_NODES} of each are needed",
                self.bias_m.len()
            )));
        }
        if !self.nodes_db.iter().all(|g| g.is_finite())
            || self.nodes_db.windows(2).any(|w| !(w[1] > w[0]))
        {
            return Err(bad("nodes_db must be finite and increasing".into()));
        }
        if self.bias_m[0] != 0.0 {
            return Err(bad(format!(
                "the first node's bias must be 0 (the curve starts at the line-of-sight mark), not {}",
                self.bias_m[0]
            )));
        }
        if !self
            .bias_m
            .iter()
            .all(|b| b.is_finite() && b.abs() <= MAX_BIAS_M)
        {
            return Err(bad(format!(
                "a bias is not finite or beyond ±{MAX_BIAS_M} m"
            )));
        }
        Ok(())
    }
}
