//! Per-anchor range calibration: each anchor's range bias as a function of the bearing at which it
//! sees the tag and of the distance, fitted from ranges taken with the tag at known places (a
//! calibration walk around the robot, or any log with a truth track), and removed from later ranges.
//!
//! The paper's calibration (Eq. 10) corrects the *fix* by one bias vector per metre, seen at four points
//! 1 m away; it cannot see that anchors half a metre apart disagree by decimetres depending on where the
//! tag is (mostly the antennas' group-delay pattern, which depends on the bearing), which a small array
//! turns into bearing error. This model is per anchor i, with θ the bearing of the tag's horizontal
//! position seen from the anchor (robot frame) and d the anchor–tag distance:
//!
//! ```text
//! b_i(θ, d) = bilinear interpolation of a table over K bearings × D distances   corrected = r − b_i
//! ```
//!
//! The bearings are K equally spaced nodes around the anchor (default 16, 22.5° apart; periodic); the
//! distances are up to [`MAX_DISTANCE_NODES`] nodes at quantiles of the samples' distances, at least
//! [`MIN_DISTANCE_SPACING_M`] apart, and the table is held constant beyond the first and last. Distance
//! matters beside bearing: the received level (and with it the leading-edge bias), the body's shadow and
//! the clock terms change with it, not in proportion. The fit is a penalised least-squares spline in
//! two dimensions (Eilers & Marx, "Flexible smoothing with B-splines and penalties", Statistical
//! Science 11(2), 1996): the data term plus second-difference roughness penalties around each ring and
//! along each distance column, so table cells without samples are interpolated from their neighbours
//! instead of left free. It is robust: samples further than `outlier_sigma` robust SDs (1.4826 × MAD) from the fit
//! are dropped and the fit is repeated, so gross outliers (a blocked first path, a mis-detected leading
//! edge) do not bend it.
//!
//! Where the body shadows the links, the bias also depends on how the person stands: a calibration may
//! hold, beside the table of the person facing away from the robot (the walk's default and the table
//! used when nothing better is known), tables fitted with the person turned by other angles from that
//! (the *relative heading*: 0 facing away, + turned counter-clockwise); an estimator that knows which
//! way the person walks (a tracking filter, from its velocity) interpolates between them linearly in
//! that angle, held at the outermost tables beyond them.
//!
//! A calibration is keyed by anchor *position*, not by index: applied to a layout, each anchor takes the
//! calibrated anchor at its position (within [`POSITION_TOLERANCE_M`]), so a log that numbers the same
//! anchors differently is still corrected right, and a layout it was not fitted for is refused.

use crate::gap_bias::GapBias;
use crate::level_bias::RangeBiasTable;
use crate::math::{Point3, Real, median};
use crate::{AnchorLayout, LocalizeError, RangeFrame, SignalLevels};

/// Most distance nodes of a table.
pub const MAX_DISTANCE_NODES: usize = 6;
/// Distance nodes closer than this (m) are merged.
pub const MIN_DISTANCE_SPACING_M: Real = 0.5;
/// A calibrated anchor matches a layout's anchor within this distance, m.
pub const POSITION_TOLERANCE_M: Real = 0.02;
/// Fewest inlier samples per anchor for a fit.
pub const MIN_SAMPLES: usize = 20;
/// Largest bias a calibration may hold, m: more is not a bias but a wrong layout or truth.
pub const MAX_BIAS_M: Real = 5.0;
/// Farthest a tag may sit from the person's centre, m.
pub const MAX_TAG_OFFSET_M: Real = 2.0;
/// Robust passes of the fit (fit, drop outliers, refit).
const ROBUST_PASSES: usize = 3;
/// Residuals under this are never outliers, m: a sample set with tiny scatter must not reject most of
/// its own samples.
const MIN_OUTLIER_THRESHOLD_M: Real = 0.05;

/// One range taken with the tag at a known position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeSample {
    /// Index of the anchor in the layout.
    pub anchor: usize,
    /// True tag position, robot frame, m.
    pub tag: Point3,
    /// Measured range, m.
    pub range: Real,
    /// The levels the chip reported with the range (RX and first-path), where the source has them:
    /// with [`FitOptions::level_bias`] the first-path level's bias is removed before the fit.
    pub levels: Option<SignalLevels>,
}

/// How a calibration is fitted; the defaults are documented per field.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Bearing nodes around each anchor. Default 16 (22.5°): the antenna pattern varies over tens of
    /// degrees, and a walk in 8–16 directions fills them.
    pub nodes: usize,
    /// Weight of the roughness penalty per node relative to a node's share of the data. Default 1: a
    /// second difference costs as much as a residual of its size on a node's worth of samples, which
    /// keeps the table smooth where samples are few (a real walk covers bearings and distances
    /// unevenly) and flattens only structure finer than about three nodes.
    pub smoothing: Real,
    /// Samples further than this many robust SDs from the fit are outliers. Default 3.
    pub outlier_sigma: Real,
    /// The ranging chip's bias against the first-path level ([`crate::level_bias`]), when its ranges
    /// come uncorrected: removed from every sample that has a level before the fit, kept in the
    /// calibration and removed from every later range by its own level. Default none.
    pub level_bias: Option<RangeBiasTable>,
    /// Fit, with the tables, the excess of a range against its RX − FP level gap
    /// ([`crate::gap_bias`]) from the samples that have levels, and remove it from every later range
    /// by its own gap. Default false.
    pub gap_bias: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            nodes: 16,
            smoothing: 1.0,
            outlier_sigma: 3.0,
            level_bias: None,
            gap_bias: false,
        }
    }
}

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
    fn anchor(&self) -> Point3 {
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

    fn validate(&self, index: usize) -> Result<(), LocalizeError> {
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
struct Cell {
    bearing: [(usize, Real); 2],
    distance: [(usize, Real); 2],
}

impl Cell {
    fn at(theta: Real, d: Real, bearings: usize, distances: &[Real]) -> Self {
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
    fn weights(&self) -> [((usize, usize), Real); 4] {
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

/// Per-anchor range biases (see the module documentation). Saved as JSON like [`crate::Calibration`];
/// loading validates every value.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(deny_unknown_fields, try_from = "RangeCalibrationFile")
)]
pub struct RangeCalibration {
    /// What it was fitted from (free text, for reports).
    pub source: String,
    /// One entry per calibrated anchor: the person facing away from the robot.
    pub anchors: Vec<AnchorBias>,
    /// Tables with the person turned from facing away, by relative heading (may be empty).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub turned: Vec<TurnedTable>,
    /// Where the tag sits on the person, (forward, left) m in the person's frame: the relative heading
    /// is the facing against the bearing of the person's centre, which is this far from the tag.
    #[cfg_attr(feature = "serde", serde(default))]
    pub tag_offset_m: [Real; 2],
    /// The chip's bias against the first-path level that was removed from the samples before the fit
    /// and is removed from every corrected range by its own level (none: the tables hold all of it).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub level_bias: Option<RangeBiasTable>,
    /// The excess against the RX − FP gap that was fitted with the tables and is removed from every
    /// corrected range by its own gap (none: the tables hold all of it).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub gap_bias: Option<GapBias>,
}

/// The anchors' biases with the person turned by `relative_heading_deg` from facing away.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct TurnedTable {
    /// Relative heading, degrees in (−180, 180], not 0 (counter-clockwise positive).
    pub relative_heading_deg: Real,
    /// One entry per calibrated anchor, at the positions of [`RangeCalibration::anchors`].
    pub anchors: Vec<AnchorBias>,
}

/// The unvalidated shape of a range calibration file.
#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeCalibrationFile {
    source: String,
    anchors: Vec<AnchorBias>,
    #[serde(default)]
    turned: Vec<TurnedTable>,
    #[serde(default)]
    tag_offset_m: [Real; 2],
    #[serde(default)]
    level_bias: Option<RangeBiasTable>,
    #[serde(default)]
    gap_bias: Option<GapBias>,
}

#[cfg(feature = "serde")]
impl TryFrom<RangeCalibrationFile> for RangeCalibration {
    type Error = LocalizeError;
    fn try_from(file: RangeCalibrationFile) -> Result<Self, Self::Error> {
        let c = Self {
            source: file.source,
            anchors: file.anchors,
            turned: file.turned,
            tag_offset_m: file.tag_offset_m,
            level_bias: file.level_bias,
            gap_bias: file.gap_bias,
        };
        c.validate()?;
        Ok(c)
    }
}

impl RangeCalibration {
    /// Fits every anchor of `layout` from `samples`. Refused: a sample of an anchor the layout does
    /// not have, a non-finite value, an anchor with fewer than [`MIN_SAMPLES`] usable samples.
    pub fn fit(
        layout: &AnchorLayout,
        samples: &[RangeSample],
        options: &FitOptions,
        source: impl Into<String>,
    ) -> Result<Self, LocalizeError> {
        Self::fit_turned(layout, samples, &[], [0.0; 2], options, source)
    }

    /// [`RangeCalibration::fit`] of the person facing away from `samples`, and a turned table from
    /// each (relative heading in degrees, samples) of `turned`, with the tag at `tag_offset_m` on the
    /// person.
    pub fn fit_turned(
        layout: &AnchorLayout,
        samples: &[RangeSample],
        turned: &[(Real, Vec<RangeSample>)],
        tag_offset_m: [Real; 2],
        options: &FitOptions,
        source: impl Into<String>,
    ) -> Result<Self, LocalizeError> {
        let (anchors, gap_bias) = Self::fit_anchors(layout, samples, options, None)?;
        let turned = turned
            .iter()
            .map(|(heading, samples)| {
                Ok(TurnedTable {
                    relative_heading_deg: *heading,
                    anchors: Self::fit_anchors(layout, samples, options, gap_bias.as_ref())?.0,
                })
            })
            .collect::<Result<Vec<_>, LocalizeError>>()?;
        let c = Self {
            source: source.into(),
            anchors,
            turned,
            tag_offset_m,
            level_bias: options.level_bias.clone(),
            gap_bias,
        };
        c.validate()?;
        Ok(c)
    }

    /// The tables of `layout`'s anchors from `samples`, less the part `gap` gives each; without
    /// `gap` and with [`FitOptions::gap_bias`], fitted jointly with a gap curve (returned, where the
    /// samples have enough gaps above the mark for one).
    fn fit_anchors(
        layout: &AnchorLayout,
        samples: &[RangeSample],
        options: &FitOptions,
        gap: Option<&GapBias>,
    ) -> Result<(Vec<AnchorBias>, Option<GapBias>), LocalizeError> {
        let usable = (4..=360).contains(&options.nodes)
            && options.smoothing > 0.0
            && options.smoothing.is_finite()
            && options.outlier_sigma > 0.0;
        if !usable {
            return Err(LocalizeError::invalid(
                "fit options",
                "nodes 4 to 360, smoothing > 0 and outlier_sigma > 0 are needed",
            ));
        }
        for (j, s) in samples.iter().enumerate() {
            if s.anchor >= layout.len() {
                return Err(LocalizeError::invalid(
                    "range samples",
                    format!(
                        "sample {j} is of anchor {}, the layout has {}",
                        s.anchor,
                        layout.len()
                    ),
                ));
            }
            if !(s.range.is_finite()
                && s.tag.coords.iter().all(|v| v.is_finite())
                && s.levels
                    .is_none_or(|l| l.fp_dbm.is_finite() && l.rx_dbm.is_finite()))
            {
                return Err(LocalizeError::invalid(
                    "range samples",
                    format!("sample {j} has a non-finite range, position or level"),
                ));
            }
        }
        let nodes = match gap {
            None if options.gap_bias => GapBias::nodes_for(
                &samples
                    .iter()
                    .filter_map(|s| s.levels.map(|l| l.gap_db()))
                    .collect::<Vec<_>>(),
            ),
            _ => None,
        };
        let own: Vec<Vec<(Point3, Real, Option<Real>)>> = (0..layout.len())
            .map(|i| {
                samples
                    .iter()
                    .filter(|s| s.anchor == i)
                    .map(|s| {
                        let range = s.range
                            - level_bias_m(options.level_bias.as_ref(), s.levels.map(|l| l.fp_dbm))
                            - gap_bias_m(gap, s.levels.as_ref());
                        (s.tag, range, s.levels.map(|l| l.gap_db()))
                    })
                    .collect()
            })
            .collect();
        let (anchors, values) = fit_tables(layout.anchors(), &own, options, nodes.as_deref())?;
        let curve = nodes.zip(values).map(|(nodes_db, v)| GapBias {
            nodes_db,
            bias_m: std::iter::once(0.0).chain(v).collect(),
        });
        Ok((anchors, curve))
    }

    fn validate(&self) -> Result<(), LocalizeError> {
        if self.anchors.is_empty() {
            return Err(LocalizeError::invalid("range calibration", "no anchors"));
        }
        if let Some(g) = &self.gap_bias {
            g.validate()?;
        }
        for (i, a) in self.anchors.iter().enumerate() {
            a.validate(i)?;
            if self.anchors[..i]
                .iter()
                .any(|b| (b.anchor() - a.anchor()).norm() <= POSITION_TOLERANCE_M)
            {
                return Err(LocalizeError::invalid(
                    "range calibration",
                    format!("anchor {i} is at the position of an earlier one"),
                ));
            }
        }
        if !self
            .tag_offset_m
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_TAG_OFFSET_M)
        {
            return Err(LocalizeError::invalid(
                "range calibration",
                format!("tag_offset_m must be finite and within ±{MAX_TAG_OFFSET_M} m"),
            ));
        }
        for (k, table) in self.turned.iter().enumerate() {
            let bad = |reason: String| {
                LocalizeError::invalid("range calibration", format!("turned table {k}: {reason}"))
            };
            let h = table.relative_heading_deg;
            if !(h.is_finite() && h > -180.0 && h <= 180.0 && h != 0.0) {
                return Err(bad(format!(
                    "relative_heading_deg {h} must be in (−180, 180] and not 0"
                )));
            }
            if self.turned[..k].iter().any(|t| t.relative_heading_deg == h) {
                return Err(bad(format!("a second table at {h}°")));
            }
            if table.anchors.len() != self.anchors.len()
                || table
                    .anchors
                    .iter()
                    .zip(&self.anchors)
                    .any(|(a, b)| (a.anchor() - b.anchor()).norm() > POSITION_TOLERANCE_M)
            {
                return Err(bad("its anchors are not those of the calibration".into()));
            }
            for (i, a) in table.anchors.iter().enumerate() {
                a.validate(i)?;
            }
        }
        Ok(())
    }

    /// The correction for `layout`'s anchors, in its order; refused when an anchor of the layout has no
    /// calibrated anchor at its position.
    pub fn for_layout(&self, layout: &AnchorLayout) -> Result<RangeCorrection, LocalizeError> {
        // Per layout anchor, the index of its calibrated anchor (the same in every table).
        let order = layout
            .anchors()
            .iter()
            .enumerate()
            .map(|(i, a)| {
                self.anchors
                    .iter()
                    .position(|b| (b.anchor() - a).norm() <= POSITION_TOLERANCE_M)
                    .ok_or_else(|| {
                        LocalizeError::invalid(
                            "range calibration",
                            format!(
                                "anchor {i} at ({:.3}, {:.3}, {:.3}) m is not in the calibration ({})",
                                a.x, a.y, a.z, self.source
                            ),
                        )
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let pick = |anchors: &[AnchorBias]| order.iter().map(|&j| anchors[j].clone()).collect();
        let mut tables: Vec<(Real, Vec<AnchorBias>)> = std::iter::once((0.0, pick(&self.anchors)))
            .chain(
                self.turned
                    .iter()
                    .map(|t| (t.relative_heading_deg.to_radians(), pick(&t.anchors))),
            )
            .collect();
        tables.sort_by(|a, b| a.0.total_cmp(&b.0));
        let facing_away = tables.iter().position(|t| t.0 == 0.0).unwrap_or(0);
        Ok(RangeCorrection {
            tables,
            facing_away,
            tag_offset: self.tag_offset_m,
            level_bias: self.level_bias.clone(),
            gap_bias: self.gap_bias.clone(),
        })
    }
}

/// The distance nodes for samples at `distances` (sorted): quantiles, merged when too close.
fn distance_nodes(distances: &[Real]) -> Vec<Real> {
    let n = distances.len();
    let mut nodes: Vec<Real> = Vec::with_capacity(MAX_DISTANCE_NODES);
    for q in 0..MAX_DISTANCE_NODES {
        let d = distances[(q * (n - 1)) / (MAX_DISTANCE_NODES - 1)];
        let kept = nodes.len();
        match nodes.last_mut() {
            Some(last) if d - *last < MIN_DISTANCE_SPACING_M => {
                // Keep the farthest distance as the last node, unless that leaves only one.
                if q == MAX_DISTANCE_NODES - 1 && kept > 1 {
                    *last = d;
                }
            }
            _ => nodes.push(d),
        }
    }
    nodes
}

/// A sample of a fit: its table cell, its range less the distance, and its weights on the gap curve's
/// nodes.
type Row = (Cell, Real, [(usize, Real); 2]);

/// One anchor's share of a fit: its distance nodes, its samples, and which are in use.
struct AnchorRows {
    index: usize,
    anchor: Point3,
    distances: Vec<Real>,
    rows: Vec<Row>,
    used: Vec<bool>,
}

impl AnchorRows {
    fn unknowns(&self, k: usize) -> usize {
        k * self.distances.len()
    }

    fn table_bias(&self, c: &nalgebra::DVector<Real>, cell: &Cell, k: usize) -> Real {
        cell.weights()
            .iter()
            .map(|&((j, b), w)| w * c[j * k + b])
            .sum()
    }

    /// The penalised table's normal equations over the samples in use, their coupling to the curve's
    /// unknowns (`curve` of them), and the right-hand side.
    fn system(
        &self,
        k: usize,
        curve: usize,
        smoothing: Real,
    ) -> (
        nalgebra::DMatrix<Real>,
        nalgebra::DMatrix<Real>,
        nalgebra::DVector<Real>,
    ) {
        let unknowns = self.unknowns(k);
        let rows_d = self.distances.len();
        let index_of = |(j, b): (usize, usize)| j * k + b;
        let n_used = self.used.iter().filter(|u| **u).count();
        let mut normal = nalgebra::DMatrix::<Real>::zeros(unknowns, unknowns);
        let mut coupling = nalgebra::DMatrix::<Real>::zeros(unknowns, curve);
        let mut rhs = nalgebra::DVector::<Real>::zeros(unknowns);
        for ((cell, y, g), _) in self.rows.iter().zip(&self.used).filter(|(_, u)| **u) {
            let w = cell.weights();
            for &(a, wa) in &w {
                rhs[index_of(a)] += wa * y;
                for &(b, wb) in &w {
                    normal[(index_of(a), index_of(b))] += wa * wb;
                }
                for &(c, wc) in g {
                    if c > 0 && wc != 0.0 {
                        coupling[(index_of(a), c - 1)] += wa * wc;
                    }
                }
            }
        }
        // Roughness: λ Σ (second differences)², around each ring and along each distance column, λ
        // scaled to a node's share of the data.
        let lambda = smoothing * n_used as Real / unknowns as Real;
        let mut penalise = |idx: [usize; 3], coef: [Real; 3]| {
            for a in 0..3 {
                for b in 0..3 {
                    normal[(idx[a], idx[b])] += lambda * coef[a] * coef[b];
                }
            }
        };
        for j in 0..rows_d {
            for b in 0..k {
                penalise(
                    [
                        index_of((j, (b + k - 1) % k)),
                        index_of((j, b)),
                        index_of((j, (b + 1) % k)),
                    ],
                    [1.0, -2.0, 1.0],
                );
            }
        }
        // Along distance the nodes are unevenly spaced: the divided second difference, scaled to
        // (1, −2, 1) for even spacing, so a bias linear in distance costs nothing.
        let distances = &self.distances;
        for j in 1..rows_d.saturating_sub(1) {
            let (h1, h2) = (
                distances[j] - distances[j - 1],
                distances[j + 1] - distances[j],
            );
            let m = 0.5 * (h1 + h2);
            for b in 0..k {
                penalise(
                    [index_of((j - 1, b)), index_of((j, b)), index_of((j + 1, b))],
                    [h2 / m, -(h1 + h2) / m, h1 / m],
                );
            }
        }
        // A faint pull towards zero keeps a column with neither samples nor neighbours determined.
        for i in 0..unknowns {
            normal[(i, i)] += 1e-9 * lambda.max(1.0);
        }
        (normal, coupling, rhs)
    }
}

/// The curve's value at a sample of weights `g` (node 0 held at 0).
fn curve_at(v: &[Real], g: &[(usize, Real); 2]) -> Real {
    g.iter()
        .filter(|(c, _)| *c > 0)
        .map(|&(c, w)| w * v[c - 1])
        .sum()
}

/// Solves the penalised fit of every anchor's table over its samples (true tag position, range less
/// the level's bias, RX − FP gap where known), robustly; with `gap_nodes`, jointly with the curve of
/// the excess against the gap on those nodes, shared by the anchors (its values returned, 0 at the
/// first node). The joint system couples the tables only through the curve, so it is solved by the
/// curve's Schur complement: each table's own factorisation, then the few curve unknowns.
fn fit_tables(
    anchors: &[Point3],
    samples: &[Vec<(Point3, Real, Option<Real>)>],
    options: &FitOptions,
    gap_nodes: Option<&[Real]>,
) -> Result<(Vec<AnchorBias>, Option<Vec<Real>>), LocalizeError> {
    let k = options.nodes;
    let curve = gap_nodes.map_or(0, |n| n.len() - 1);
    let mut fits = Vec::with_capacity(anchors.len());
    for (index, (anchor, own)) in anchors.iter().zip(samples).enumerate() {
        if own.len() < MIN_SAMPLES {
            return Err(too_few(index, own.len()));
        }
        let mut sorted: Vec<Real> = own.iter().map(|(t, _, _)| (t - anchor).norm()).collect();
        sorted.sort_by(Real::total_cmp);
        let distances = distance_nodes(&sorted);
        let rows = own
            .iter()
            .map(|(tag, range, gap)| {
                let (dx, dy) = (tag.x - anchor.x, tag.y - anchor.y);
                let d = (tag - anchor).norm();
                let g = match (gap_nodes, gap) {
                    (Some(nodes), Some(gap)) => GapBias::weights(nodes, *gap),
                    _ => [(0, 0.0), (0, 0.0)],
                };
                (Cell::at(dy.atan2(dx), d, k, &distances), range - d, g)
            })
            .collect::<Vec<_>>();
        fits.push(AnchorRows {
            index,
            anchor: *anchor,
            distances,
            used: vec![true; rows.len()],
            rows,
        });
    }
    let mut tables: Vec<nalgebra::DVector<Real>> = Vec::new();
    let mut values = vec![0.0; curve];
    for pass in 0..ROBUST_PASSES {
        tables.clear();
        let mut schur = nalgebra::DMatrix::<Real>::zeros(curve, curve);
        let mut reduced = nalgebra::DVector::<Real>::zeros(curve);
        let mut solved = Vec::with_capacity(fits.len());
        let mut curve_used = 0usize;
        for f in &fits {
            let n_used = f.used.iter().filter(|u| **u).count();
            if n_used < MIN_SAMPLES {
                return Err(too_few(f.index, n_used));
            }
            let (normal, coupling, rhs) = f.system(k, curve, options.smoothing);
            let chol = normal.cholesky().ok_or_else(|| {
                LocalizeError::invalid(
                    "range samples",
                    format!("anchor {}: the fit is singular", f.index),
                )
            })?;
            let table_rhs = chol.solve(&rhs);
            if curve > 0 {
                let table_coupling = chol.solve(&coupling);
                schur -= coupling.transpose() * &table_coupling;
                reduced -= coupling.transpose() * &table_rhs;
                for ((_, y, g), _) in f.rows.iter().zip(&f.used).filter(|(_, u)| **u) {
                    for &(a, wa) in g {
                        if a == 0 || wa == 0.0 {
                            continue;
                        }
                        reduced[a - 1] += wa * y;
                        for &(b, wb) in g {
                            if b > 0 {
                                schur[(a - 1, b - 1)] += wa * wb;
                            }
                        }
                    }
                    curve_used += usize::from(g.iter().any(|(c, w)| *c > 0 && *w != 0.0));
                }
                solved.push((table_rhs, Some(table_coupling)));
            } else {
                solved.push((table_rhs, None));
            }
        }
        if curve > 0 {
            // The curve's roughness, as the tables': second differences over its nodes, the first
            // held at 0.
            let lambda = options.smoothing * curve_used.max(1) as Real / (curve + 1) as Real;
            for j in 1..curve {
                let idx = [j - 1, j, j + 1];
                let coef = [1.0, -2.0, 1.0];
                for a in 0..3 {
                    for b in 0..3 {
                        if idx[a] > 0 && idx[b] > 0 {
                            schur[(idx[a] - 1, idx[b] - 1)] += lambda * coef[a] * coef[b];
                        }
                    }
                }
            }
            for i in 0..curve {
                schur[(i, i)] += 1e-9 * lambda.max(1.0);
            }
            let v = schur.cholesky().map(|c| c.solve(&reduced)).ok_or_else(|| {
                LocalizeError::invalid("range samples", "the gap curve's fit is singular")
            })?;
            values = v.iter().copied().collect();
        }
        let v = nalgebra::DVector::from_column_slice(&values);
        for (table_rhs, table_coupling) in solved {
            tables.push(match table_coupling {
                Some(c) => table_rhs - c * &v,
                None => table_rhs,
            });
        }
        if pass + 1 == ROBUST_PASSES {
            break;
        }
        // Outliers against the current fit, per anchor, from the samples used so far.
        for (f, t) in fits.iter_mut().zip(&tables) {
            let residuals: Vec<Real> = f
                .rows
                .iter()
                .map(|(cell, y, g)| y - f.table_bias(t, cell, k) - curve_at(&values, g))
                .collect();
            let mut inliers: Vec<Real> = residuals
                .iter()
                .zip(&f.used)
                .filter(|(_, u)| **u)
                .map(|(r, _)| *r)
                .collect();
            let centre = median(&mut inliers).unwrap_or(0.0);
            let mut deviations: Vec<Real> = inliers.iter().map(|r| (r - centre).abs()).collect();
            let sd = 1.4826 * median(&mut deviations).unwrap_or(0.0);
            let threshold = (options.outlier_sigma * sd).max(MIN_OUTLIER_THRESHOLD_M);
            for (u, r) in f.used.iter_mut().zip(&residuals) {
                *u = (r - centre).abs() <= threshold;
            }
        }
    }
    let biases = fits
        .iter()
        .zip(&tables)
        .map(|(f, t)| {
            let (mut raw, mut residual, mut n) = (0.0, 0.0, 0usize);
            for ((cell, y, g), u) in f.rows.iter().zip(&f.used) {
                if *u {
                    let left = y - f.table_bias(t, cell, k) - curve_at(&values, g);
                    raw += y * y;
                    residual += left * left;
                    n += 1;
                }
            }
            let rows_d = f.distances.len();
            AnchorBias {
                position: [f.anchor.x, f.anchor.y, f.anchor.z],
                distances_m: f.distances.clone(),
                nodes_m: (0..rows_d)
                    .map(|j| (0..k).map(|b| t[j * k + b]).collect())
                    .collect(),
                samples: n,
                rejected: f.rows.len() - n,
                raw_rms_m: (raw / n as Real).sqrt(),
                residual_rms_m: (residual / n as Real).sqrt(),
            }
        })
        .collect();
    Ok((biases, gap_nodes.map(|_| values)))
}

fn too_few(index: usize, n: usize) -> LocalizeError {
    LocalizeError::invalid(
        "range samples",
        format!("anchor {index} has {n} usable samples, at least {MIN_SAMPLES} are needed"),
    )
}

/// A [`RangeCalibration`] bound to a layout: one bias model per anchor, in the layout's order, per
/// relative heading.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeCorrection {
    /// (relative heading, rad, ascending; the layout's anchors' biases).
    tables: Vec<(Real, Vec<AnchorBias>)>,
    /// The index of the table facing away (heading 0).
    facing_away: usize,
    /// The tag's place on the person, (forward, left) m.
    tag_offset: [Real; 2],
    /// The chip's bias against the first-path level, removed by each range's own level.
    level_bias: Option<RangeBiasTable>,
    /// The excess against the RX − FP gap, removed by each range's own gap.
    gap_bias: Option<GapBias>,
}

/// The excess `curve` gives a range of levels `levels` (0 without either).
fn gap_bias_m(curve: Option<&GapBias>, levels: Option<&SignalLevels>) -> Real {
    match (curve, levels) {
        (Some(c), Some(l)) => c.bias_m(l.gap_db()),
        _ => 0.0,
    }
}

/// The bias `table` gives a range of first-path level `fp_dbm` (0 without either).
fn level_bias_m(table: Option<&RangeBiasTable>, fp_dbm: Option<Real>) -> Real {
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
