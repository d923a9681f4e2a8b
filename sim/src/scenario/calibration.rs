//! `[calibration]`: the initial calibration of the component-wise method (paper Sec. 2.3.1, Fig. 3),
//! and `[calibration.ranges]`, the per-anchor range calibration walk the estimators beyond the paper use.

use serde::Deserialize;

/// How the simulated robot is calibrated before a run: the tag is held still at points around the
/// robot, in an empty room with the same devices, and LS samples are averaged (Eq. 10).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Distance of the points from the robot centre, m (default 1.0, as in the paper).
    pub distance_m: f64,
    /// Directions of the points in the robot frame, degrees (default 0, 90, 180, 270).
    pub directions_deg: Vec<f64>,
    /// Samples per point (default 600: a minute at 10 Hz).
    pub samples: usize,
    /// The range calibration walk.
    pub ranges: RangeWalkConfig,
}

/// `[calibration.ranges]`: before the run, in an empty room, the person stands at every bearing ×
/// distance around the robot's centre for `samples` cycles, wearing the tag as in the run and facing
/// away from the robot as a followed person does, and each anchor's range bias is fitted as a function
/// of bearing and distance (`uwb_localize::range_calibration`). The body's shadow on the links is then
/// part of what is calibrated, as it is when a real robot is calibrated by its user walking around it.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeWalkConfig {
    /// Whether to calibrate (default true).
    pub enabled: bool,
    /// Distances from the robot centre, m (default 1, 2, 3, 4, 5: the working range of a follower).
    pub distances_m: Vec<f64>,
    /// Bearings, equally spaced from 0° (default 16).
    pub bearings: usize,
    /// Cycles at each point (default 10: a second at 10 Hz).
    pub samples: usize,
    /// Relative headings, degrees, at which the walk is repeated with the person turned from facing
    /// away (counter-clockwise positive), each fitted as a table of its own for estimators that know
    /// which way the person walks (the EKF, from its velocity). Default none. Turned tables (e.g. ±45°,
    /// ±90°) correct the body's shadow in turns, where all links are body-blocked, but a walk straight
    /// ahead then pays for the noise of the walking direction: measured in the README.
    pub turned_deg: Vec<f64>,
    /// Whether the chip's range bias against its first-path level (APS011, the channel's
    /// `level_bias`) is removed by each range's reported first-path level, before the fit and from
    /// every range the calibrated estimators use (default true, as a DW1000 driver corrects its
    /// ranges). The tables then hold only what the levels do not tell: the antennas, the body's
    /// detour, the pair offsets.
    pub level_correction: bool,
    /// Whether the excess of a range against its RX − FP level gap (a body or a wall weakening the
    /// first path) is fitted with the tables, above APS006's 6 dB mark of likely line of sight, and
    /// removed from every range the calibrated estimators use by its own gap (default true; see
    /// `uwb_localize::gap_bias`). The tables then hold what depends on where the tag is, the curve
    /// what the gap tells beyond it; the EKF then adds no long-side NLOS excess of its own.
    pub gap_correction: bool,
}

impl Default for RangeWalkConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            distances_m: vec![1.0, 2.0, 3.0, 4.0, 5.0],
            bearings: 16,
            samples: 10,
            turned_deg: Vec::new(),
            level_correction: true,
            gap_correction: true,
        }
    }
}

/// Bounds of the walk: enough points for the fit, and few enough that calibrating never dominates.
const MAX_WALK_POINTS: usize = 100_000;
/// Most turned headings of the walk.
const MAX_TURNED: usize = 16;

impl RangeWalkConfig {
    /// The tag positions of the walk in the robot frame (x, y), bearing-major.
    pub fn points(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(self.bearings * self.distances_m.len());
        for k in 0..self.bearings {
            let a = std::f64::consts::TAU * k as f64 / self.bearings as f64;
            for d in &self.distances_m {
                out.push([d * a.cos(), d * a.sin()]);
            }
        }
        out
    }

    fn validate(&self) -> Result<(), super::FieldError> {
        if !self.enabled {
            return Ok(());
        }
        if self.distances_m.is_empty()
            || !self
                .distances_m
                .iter()
                .all(|d| d.is_finite() && *d > 0.0 && *d <= 100.0)
        {
            return Err(super::FieldError::new(
                "ranges.distances_m",
                "needs at least one distance in (0, 100] m",
            ));
        }
        if !(4..=360).contains(&self.bearings) {
            return Err(super::FieldError::new(
                "ranges.bearings",
                "must be 4 to 360",
            ));
        }
        if self.samples == 0 {
            return Err(super::FieldError::new("ranges.samples", "must be ≥ 1"));
        }
        for (k, h) in self.turned_deg.iter().enumerate() {
            if !(h.is_finite() && *h > -180.0 && *h <= 180.0 && *h != 0.0)
                || self.turned_deg[..k].contains(h)
            {
                return Err(super::FieldError::new(
                    "ranges.turned_deg",
                    "headings must be distinct, in (−180, 180] and not 0 (facing away is always walked)",
                ));
            }
        }
        if self.turned_deg.len() > MAX_TURNED {
            return Err(super::FieldError::new(
                "ranges.turned_deg",
                format!("at most {MAX_TURNED} headings"),
            ));
        }
        let points = self
            .bearings
            .checked_mul(self.distances_m.len())
            .and_then(|n| n.checked_mul(self.samples))
            .and_then(|n| n.checked_mul(1 + self.turned_deg.len()));
        if points.is_none_or(|n| n > MAX_WALK_POINTS) {
            return Err(super::FieldError::new(
                "ranges",
                format!(
                    "bearings × distances × samples × headings must be at most {MAX_WALK_POINTS}"
                ),
            ));
        }
        Ok(())
    }
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            distance_m: 1.0,
            directions_deg: vec![0.0, 90.0, 180.0, 270.0],
            samples: 600,
            ranges: RangeWalkConfig::default(),
        }
    }
}

impl CalibrationConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), super::FieldError> {
        if !(self.distance_m.is_finite() && self.distance_m > 0.0) {
            return Err(super::FieldError::new("distance_m", "must be > 0 m"));
        }
        if self.directions_deg.is_empty() || !self.directions_deg.iter().all(|d| d.is_finite()) {
            return Err(super::FieldError::new(
                "directions_deg",
                "needs at least one finite direction",
            ));
        }
        if self.samples == 0 {
            return Err(super::FieldError::new("samples", "must be ≥ 1"));
        }
        self.ranges.validate()
    }
}
