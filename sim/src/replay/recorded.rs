//! An uwbsim recording as replay input: the ranges, link classes and truth of every update, and what
//! the estimators were given (anchors, tag height, calibration) from the recording's own metadata.

use std::path::Path;

use nalgebra::Point3;
use uwb_localize::registry::EstimatorSpec;
use uwb_localize::{AnchorLayout, Calibration, Odometry, RangeCalibration, SignalLevels};

use crate::channel::{ErrorComponents, LinkClass, LinkOutcome};
use crate::record::read::{ReadError, Recording};
use crate::record::topics::{self, ErrorMessage, OdometryMessage, RangesMessage};

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum RecordedError {
    /// The file could not be read as MCAP.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Something replay needs is missing or malformed.
    #[error("{path}: {what}: {reason}")]
    Content {
        /// The file.
        path: String,
        /// Which record or message.
        what: String,
        /// Why.
        reason: String,
    },
}

/// One recorded update.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedUpdate {
    /// Update time, s.
    pub t_s: f64,
    /// Each anchor's exchange (range, truth, class; components and materials are not needed).
    pub links: Vec<LinkOutcome>,
    /// True tag position in base_link.
    pub truth_in_robot: Point3<f64>,
    /// The robot's measured motion the run's estimators were given before this update.
    pub odometry: Option<Odometry>,
}

/// A recording ready to replay.
#[derive(Debug, Clone)]
pub struct RecordedRun {
    /// The estimators' anchor layout.
    pub layout: AnchorLayout,
    /// Their tag height, m.
    pub tag_height_m: f64,
    /// The component-wise method's calibration.
    pub calibration: Calibration,
    /// The run's per-anchor range calibration, if it had one.
    pub range_calibration: Option<RangeCalibration>,
    /// The run's estimators (those a replay reproduces by default).
    pub estimators: Vec<EstimatorSpec>,
    /// Updates in time order.
    pub updates: Vec<RecordedUpdate>,
    /// Why the file ended early, for a recording whose run was killed.
    pub truncated: Option<String>,
    /// The world file the run used.
    pub world_file: String,
}

/// Reads `path` for replay.
pub fn read_recorded(path: &Path) -> Result<RecordedRun, RecordedError> {
    let recording = Recording::open(path)?;
    let file = path.display().to_string();
    let content = |what: &str, reason: String| RecordedError::Content {
        path: file.clone(),
        what: what.to_string(),
        reason,
    };
    let meta = |key: &str| {
        recording
            .meta(topics::metadata::LOCALIZER, key)
            .ok_or_else(|| {
                content(
                    &format!("metadata {}", topics::metadata::LOCALIZER),
                    format!("no `{key}` (not an uwbsim recording?)"),
                )
            })
    };
    let anchors: Vec<[f64; 3]> = serde_json::from_str(meta("anchors_json")?)
        .map_err(|e| content("metadata anchors_json", e.to_string()))?;
    let layout = AnchorLayout::new(
        anchors
            .iter()
            .map(|a| Point3::new(a[0], a[1], a[2]))
            .collect(),
    )
    .map_err(|e| content("metadata anchors_json", e.to_string()))?;
    let tag_height_m: f64 = meta("tag_height_m")?
        .parse()
        .map_err(|e| content("metadata tag_height_m", format!("{e}")))?;
    let calibration: Calibration = serde_json::from_str(meta("calibration_json")?)
        .map_err(|e| content("metadata calibration_json", e.to_string()))?;

    let range_calibration: Option<RangeCalibration> =
        match recording.meta(topics::metadata::LOCALIZER, "range_calibration_json") {
            Some(json) if !json.is_empty() => Some(
                serde_json::from_str(json)
                    .map_err(|e| content("metadata range_calibration_json", e.to_string()))?,
            ),
            _ => None,
        };

    // Recordings that list their estimators' specs replay them with their parameters; else by name.
    let estimators: Vec<EstimatorSpec> =
        match recording.meta(topics::metadata::LOCALIZER, "estimators_json") {
            Some(json) if !json.is_empty() => serde_json::from_str(json)
                .map_err(|e| content("metadata estimators_json", e.to_string()))?,
            _ => meta("estimators")?
                .split(',')
                .filter(|n| !n.is_empty())
                .map(EstimatorSpec::named)
                .collect(),
        };
    let mut odometry = std::collections::BTreeMap::new();
    for (k, m) in recording.on_topic(topics::ODOMETRY).enumerate() {
        let o: OdometryMessage = serde_json::from_slice(&m.data)
            .map_err(|x| content(&format!("{} message {k}", topics::ODOMETRY), x.to_string()))?;
        odometry.insert(
            o.t_s.to_bits(),
            Odometry {
                t0: o.t0_s,
                t1: o.t_s,
                dx: o.dx_m,
                dy: o.dy_m,
                dyaw: o.dyaw_rad,
            },
        );
    }
    let ranges: Vec<_> = recording.on_topic(topics::RANGES).collect();
    let errors: Vec<_> = recording.on_topic(topics::ERRORS).collect();
    // A killed run can end between an update's two JSON messages: replay the updates that have both.
    let n = ranges.len().min(errors.len());
    let mut updates = Vec::with_capacity(n);
    for (k, (r, e)) in ranges.iter().zip(&errors).take(n).enumerate() {
        let what = |topic: &str| format!("{topic} message {k}");
        let r: RangesMessage<'_> = serde_json::from_slice(&r.data)
            .map_err(|x| content(&what(topics::RANGES), x.to_string()))?;
        let e: ErrorMessage<'_> = serde_json::from_slice(&e.data)
            .map_err(|x| content(&what(topics::ERRORS), x.to_string()))?;
        if r.t_s != e.t_s {
            return Err(content(
                &what(topics::ERRORS),
                format!(
                    "time {} s does not match {} at {} s",
                    e.t_s,
                    topics::RANGES,
                    r.t_s
                ),
            ));
        }
        if r.anchors.len() != layout.len() {
            return Err(content(
                &what(topics::RANGES),
                format!(
                    "{} anchors, the layout has {}",
                    r.anchors.len(),
                    layout.len()
                ),
            ));
        }
        let mut links = Vec::with_capacity(r.anchors.len());
        for (i, a) in r.anchors.iter().enumerate() {
            let class = LinkClass::from_name(&a.class).ok_or_else(|| {
                content(
                    &what(topics::RANGES),
                    format!("unknown link class {:?}", a.class),
                )
            })?;
            if a.anchor != i {
                return Err(content(
                    &what(topics::RANGES),
                    format!("entry {i} is anchor {}", a.anchor),
                ));
            }
            if let Some(range) = a.range_m.filter(|x| !x.is_finite() || *x < 0.0) {
                return Err(content(
                    &what(topics::RANGES),
                    format!("anchor {i}: range {range}"),
                ));
            }
            // Both levels or neither, finite (the RX−FP gap needs the pair).
            let levels = match (a.rx_level_dbm, a.fp_level_dbm) {
                (None, None) => None,
                (Some(rx_dbm), Some(fp_dbm)) if rx_dbm.is_finite() && fp_dbm.is_finite() => {
                    Some(SignalLevels { rx_dbm, fp_dbm })
                }
                (rx, fp) => {
                    return Err(content(
                        &what(topics::RANGES),
                        format!(
                            "anchor {i}: levels rx {rx:?} and fp {fp:?} do not come as a finite pair"
                        ),
                    ));
                }
            };
            links.push(LinkOutcome {
                anchor: a.anchor,
                t: a.t_s,
                range_m: a.range_m,
                true_range_m: a.true_range_m,
                class,
                components: ErrorComponents::default(),
                first_path_power_dbm: a.first_path_power_dbm.unwrap_or(f64::NEG_INFINITY),
                levels,
                crossed: Vec::new(),
                path_length_m: a.path_length_m,
                cir: None,
            });
        }
        updates.push(RecordedUpdate {
            t_s: r.t_s,
            links,
            truth_in_robot: Point3::new(e.truth_m.x, e.truth_m.y, e.truth_m.z),
            odometry: odometry.get(&r.t_s.to_bits()).copied(),
        });
    }
    Ok(RecordedRun {
        layout,
        tag_height_m,
        calibration,
        range_calibration,
        estimators,
        updates,
        truncated: recording.truncated.clone(),
        world_file: recording
            .meta(topics::metadata::RUN, "world_file")
            .unwrap_or("?")
            .to_string(),
    })
}
