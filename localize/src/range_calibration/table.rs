//! One anchor's table of range biases over bearing × distance, and where a tag falls in it.

use super::{MAX_BIAS_M, MAX_DISTANCE_NODES};
use crate::LocalizeError;
use crate::math::{Point3, Real};

/// One anchor's fitted bias, with what it was fitted from.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AnchorBias {
    /// The anchor's position in the robot frame, m.
    pub position: [Real; 3],
    /// The distance nodes, ascending, m.
    pub distances_m: Vec<Real>,
    /// The bias at each distance node (outer) and bearing k · 360°/K, k = 0 … K−1 (inner; 0° = the
    /// robot's +x), m.
    pub nodes_m: Vec<Vec<Real>>,
    /// Samples used.
    pub samples: usize,
    /// Samples dropped as outliers.
    pub rejected: usize,
    /// RMS of (range − true distance) over the samples used, before correction, m.
    pub raw_rms_m: Real,
    /// RMS residual after correction over the samples used, m.
    pub residual_rms_m: Real,
}

impl AnchorBias {
    pub(super) fn anchor(&self) -> Point3 {
        Point3::new(self.position[0], self.position[1], self.position[2])
    }

    /// The bias of a range to a tag at `tag` (robot frame), m.
    pub fn bias_at(&self, tag: &Point3) -> Real {
        let a = self.anchor();
        let (dx, dy, dz) = (tag.x - a.x, tag.y - a.y, tag.z - a.z);
        let d = (dx * dx + dy * dy + dz * dz).sqrt();
        let k = self.nodes_m[0].len();
        Cell::at(dy.atan2(dx), d, k, &self.distances_m)
            .weights()
            .iter()
            .map(|&((j, b), w)| w * self.nodes_m[j][b])
            .sum()
    }

    pub(super) fn validate(&self, index: usize) -> Result<(), LocalizeError> {
        let bad = |reason: String| {
            LocalizeError::invalid("range calibration", format!("anchor {index}: {reason}"))
        };
        if !self.position.iter().all(|v| v.is_finite()) {
            return Err(bad("position is not finite".into()));
        }
        let d = &self.distances_m;
        if d.is_empty()
            || d.len() > MAX_DISTANCE_NODES
            || !d.iter().all(|v| v.is_finite() && *v >= 0.0)
            || d.windows(2).any(|w| !(w[1] > w[0]))
        {
            return Err(bad(format!(
                "distances_m must be 1 to {MAX_DISTANCE_NODES} finite, non-negative, increasing values"
            )));
        }
        if self.nodes_m.len() != d.len() {
            return Err(bad(format!(
                "{} rows of nodes for {} distances",
                self.nodes_m.len(),
                d.len()
            )));
        }
        let k = self.nodes_m[0].len();
        if !(4..=360).contains(&k) || self.nodes_m.iter().any(|row| row.len() != k) {
            return Err(bad(
                "every row needs the same number of bearing nodes, 4 to 360".into(),
            ));
        }
        if !self
            .nodes_m
            .iter()
            .flatten()
            .all(|v| v.is_finite() && v.abs() <= MAX_BIAS_M)
        {
            return Err(bad(format!(
                "a node is not finite or beyond ±{MAX_BIAS_M} m"
            )));
        }
        if !(self.raw_rms_m.is_finite() && self.residual_rms_m.is_finite()) {
            return Err(bad("RMS values must be finite".into()));
        }
        Ok(())
    }
}

/// Where a (bearing, distance) falls in a table: the two bearing nodes and two distance nodes around
/// it, with their weights.
#[derive(Debug, Clone, Copy)]
pub(super) struct Cell {
    bearing: [(usize, Real); 2],
    distance: [(usize, Real); 2],
}

impl Cell {
    pub(super) fn at(theta: Real, d: Real, bearings: usize, distances: &[Real]) -> Self {
        let k = bearings as Real;
        let u = (theta / std::f64::consts::TAU * k).rem_euclid(k);
        // `rem_euclid` can return exactly k for a tiny negative input.
        let b0 = (u.floor() as usize) % bearings;
        let wb = (u - u.floor()).clamp(0.0, 1.0);
        let last = distances.len() - 1;
        let j = distances
            .partition_point(|x| *x <= d)
            .saturating_sub(1)
            .min(last);
        let distance = if j == last {
            [(last, 1.0), (last, 0.0)]
        } else {
            let w = ((d - distances[j]) / (distances[j + 1] - distances[j])).clamp(0.0, 1.0);
            [(j, 1.0 - w), (j + 1, w)]
        };
        Self {
            bearing: [(b0, 1.0 - wb), ((b0 + 1) % bearings, wb)],
            distance,
        }
    }

    /// The four ((distance node, bearing node), weight) of the bilinear interpolation.
    pub(super) fn weights(&self) -> [((usize, usize), Real); 4] {
        let [(j0, v0), (j1, v1)] = self.distance;
        let [(b0, w0), (b1, w1)] = self.bearing;
        [
            ((j0, b0), v0 * w0),
            ((j0, b1), v0 * w1),
            ((j1, b0), v1 * w0),
            ((j1, b1), v1 * w1),
        ]
    }
}
