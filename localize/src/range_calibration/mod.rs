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

mod correction;
mod fit;
mod table;

pub use correction::RangeCorrection;
pub use table::AnchorBias;

use crate::gap_bias::GapBias;
use crate::level_bias::RangeBiasTable;
use crate::math::{Point3, Real};
use crate::{AnchorLayout, LocalizeError, SignalLevels};
use correction::{gap_bias_m, level_bias_m};
use fit::fit_tables;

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
