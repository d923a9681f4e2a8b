//! The recording's topics and the JSON messages it writes, with their JSON Schemas.
//!
//! JSON topics are shaped for Foxglove's panels: `/uwb/ranges.anchors[0].range_m` plots a range,
//! `/uwb/ranges.anchors[0].class` feeds the State Transitions panel, `/metrics/error.methods.ls.error_m`
//! plots an estimator's error.

use std::borrow::Cow;
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::channel::{ErrorComponents, LinkClass};

/// foxglove.FrameTransforms: world→base_link, base_link→anchor_i, world→person, world→tag.
pub const TF: &str = "/tf";
/// foxglove.SceneUpdate, once at t = 0: the static obstacles.
pub const SCENE_STATIC: &str = "/scene/static";
/// foxglove.SceneUpdate, every update: robot, person, pedestrians.
pub const SCENE_DYNAMIC: &str = "/scene/dynamic";
/// foxglove.SceneUpdate, every update: one line per anchor→tag link, coloured by class.
pub const SCENE_LINKS: &str = "/scene/links";
/// foxglove.SceneUpdate in base_link, every update with a covariance: each estimate's 95 % ellipse.
pub const SCENE_UNCERTAINTY: &str = "/scene/uncertainty";
/// foxglove.PoseInFrame in base_link, every update: the true tag position.
pub const TRUTH_TAG: &str = "/truth/tag";
/// JSON, every update: each anchor's range, truth, class and error split.
pub const RANGES: &str = "/uwb/ranges";
/// JSON, every update: each estimator's error.
pub const ERRORS: &str = "/metrics/error";
/// JSON, every update of a run: the robot's measured motion the estimators were given.
pub const ODOMETRY: &str = "/robot/odometry";

/// One `/robot/odometry` message: the robot's pose at `t_s` seen from its pose at `t0_s`, as its
/// odometry measured it (noise included).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometryMessage {
    /// End of the interval (the update's time), s.
    pub t_s: f64,
    /// Start of the interval, s.
    pub t0_s: f64,
    /// Forward translation, m.
    pub dx_m: f64,
    /// Leftward translation, m.
    pub dy_m: f64,
    /// Rotation about z, rad.
    pub dyaw_rad: f64,
}

/// The JSON Schema of [`OdometryMessage`].
pub fn odometry_schema() -> serde_json::Value {
    let n = |d: &str| json!({ "type": "number", "description": d });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "uwbsim.Odometry",
        "description": "The robot's measured motion over one update, in its frame at the interval's start.",
        "type": "object",
        "required": ["t_s", "t0_s", "dx_m", "dy_m", "dyaw_rad"],
        "additionalProperties": false,
        "properties": {
            "t_s": n("end of the interval, s"),
            "t0_s": n("start of the interval, s"),
            "dx_m": n("forward translation, m"),
            "dy_m": n("leftward translation, m"),
            "dyaw_rad": n("rotation about z, rad")
        }
    })
}

/// JSON, every update of a run with the CIR on: each anchor's accumulator window and the chip's
/// diagnostics.
pub const CIR: &str = "/uwb/cir";

/// One anchor's CIR in a `/uwb/cir` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CirAnchorMessage {
    /// Anchor index.
    pub anchor: usize,
    /// Time of the exchange, s.
    pub t_s: f64,
    /// Link class.
    pub class: String,
    /// FP_INDEX, accumulator taps.
    pub fp_index: f64,
    /// FP_AMPL1..3.
    pub fp_ampl: [f64; 3],
    /// CIR_PWR.
    pub cir_power: f64,
    /// RXPACC.
    pub rxpacc: u32,
    /// STD_NOISE.
    pub std_noise: f64,
    /// RX and first-path levels, dBm.
    pub rx_dbm: f64,
    /// First-path level, dBm.
    pub fp_dbm: f64,
    /// Accumulator index of `magnitude[0]`.
    pub first_tap: usize,
    /// |h| per tap from `first_tap`.
    pub magnitude: Vec<f32>,
}

/// One `/uwb/cir` message: the exchanges of one update that carry a CIR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CirMessage {
    /// The update's time, s.
    pub t_s: f64,
    /// One entry per anchor, in order; class "lost" or "none" (no exchange this update) and an empty
    /// `magnitude` and zero diagnostics where there is no CIR.
    pub anchors: Vec<CirAnchorMessage>,
}

/// The JSON Schema of [`CirMessage`].
pub fn cir_schema() -> serde_json::Value {
    let n = |d: &str| json!({ "type": "number", "description": d });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "uwbsim.Cir",
        "description": "The DW1000 accumulator window and diagnostics of each anchor's exchange at one update.",
        "type": "object",
        "required": ["t_s", "anchors"],
        "additionalProperties": false,
        "properties": {
            "t_s": n("the update's time, s"),
            "anchors": {
                "type": "array",
                "items": {
                    "type": "object",
                    "required": ["anchor", "t_s", "class", "fp_index", "fp_ampl", "cir_power", "rxpacc", "std_noise", "rx_dbm", "fp_dbm", "first_tap", "magnitude"],
                    "additionalProperties": false,
                    "properties": {
                        "anchor": { "type": "integer", "minimum": 0, "description": "anchor index" },
                        "t_s": n("time of the exchange, s"),
                        "class": { "type": "string", "description": "link class" },
                        "fp_index": n("FP_INDEX, accumulator taps"),
                        "fp_ampl": { "type": "array", "items": { "type": "number" }, "description": "FP_AMPL1..3" },
                        "cir_power": n("CIR_PWR"),
                        "rxpacc": { "type": "integer", "minimum": 0, "description": "RXPACC" },
                        "std_noise": n("STD_NOISE"),
                        "rx_dbm": n("RX level, dBm"),
                        "fp_dbm": n("first-path level, dBm"),
                        "first_tap": { "type": "integer", "minimum": 0, "description": "accumulator index of magnitude[0]" },
                        "magnitude": { "type": "array", "items": { "type": "number" }, "description": "|h| per tap from first_tap" }
                    }
                }
            }
        }
    })
}

/// foxglove.PoseInFrame in base_link, every update of a following robot: the set-point.
pub const FOLLOW_SETPOINT: &str = "/follow/setpoint";
/// foxglove.PoseInFrame in world, every update of a following robot: where it is (its trail).
pub const FOLLOW_ROBOT: &str = "/follow/robot";
/// JSON, every update of a following robot: the command in force.
pub const FOLLOW_COMMAND: &str = "/follow/command";
/// JSON, every update of a following robot: how it follows.
pub const FOLLOW_METRICS: &str = "/follow/metrics";

/// One `/follow/command` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowCommandMessage {
    /// The update's time, s.
    pub t_s: f64,
    /// Forward speed commanded, m/s.
    pub v_mps: f64,
    /// Yaw rate commanded, rad/s.
    pub w_radps: f64,
}

/// One `/follow/metrics` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowMetricsMessage {
    /// The update's time, s.
    pub t_s: f64,
    /// True range to the tag minus the set-point, m.
    pub distance_error_m: f64,
    /// True bearing of the tag minus the set-point, degrees.
    pub bearing_error_deg: f64,
    /// The target is lost (no estimate, or too far from the set-point).
    pub lost: bool,
    /// Contacts with obstacles or people so far.
    pub contacts: u64,
    /// Distance driven so far, m.
    pub path_length_m: f64,
}

/// The JSON Schema of [`FollowCommandMessage`].
pub fn follow_command_schema() -> serde_json::Value {
    let n = |d: &str| json!({ "type": "number", "description": d });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "uwbsim.FollowCommand",
        "description": "The velocity command of a following robot's base.",
        "type": "object",
        "required": ["t_s", "v_mps", "w_radps"],
        "additionalProperties": false,
        "properties": {
            "t_s": n("the update's time, s"),
            "v_mps": n("forward speed, m/s"),
            "w_radps": n("yaw rate, rad/s, + counter-clockwise")
        }
    })
}

/// The JSON Schema of [`FollowMetricsMessage`].
pub fn follow_metrics_schema() -> serde_json::Value {
    let n = |d: &str| json!({ "type": "number", "description": d });
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "uwbsim.FollowMetrics",
        "description": "How a following robot follows, at one update.",
        "type": "object",
        "required": ["t_s", "distance_error_m", "bearing_error_deg", "lost", "contacts", "path_length_m"],
        "additionalProperties": false,
        "properties": {
            "t_s": n("the update's time, s"),
            "distance_error_m": n("true range to the tag minus the set-point, m"),
            "bearing_error_deg": n("true bearing of the tag minus the set-point, degrees"),
            "lost": { "type": "boolean", "description": "no estimate, or the tag too far from the set-point" },
            "contacts": { "type": "integer", "minimum": 0, "description": "contacts so far" },
            "path_length_m": n("distance driven so far, m")
        }
    })
}

/// foxglove.PoseInFrame in base_link, every update the method gave an estimate.
pub fn estimate(method: &str) -> String {
    format!("/estimate/{method}")
}

/// Frame names.
pub mod frames {
    /// The fixed frame.
    pub const WORLD: &str = "world";
    /// The robot.
    pub const BASE_LINK: &str = "base_link";
    /// The followed person (origin on the floor, x forward).
    pub const PERSON: &str = "person";
    /// The tag's antenna.
    pub const TAG: &str = "tag";

    /// Pedestrian `i` (origin on the floor, x forward).
    pub fn pedestrian(i: usize) -> String {
        format!("pedestrian_{i}")
    }

    /// Anchor `i`'s antenna.
    pub fn anchor(i: usize) -> String {
        format!("anchor_{i}")
    }
}

/// MCAP metadata record names.
pub mod metadata {
    /// How the recording was made: version, command line, seed, world file and its text.
    pub const RUN: &str = "uwbsim";
    /// What the estimators were given: anchors, tag height, calibration.
    pub const LOCALIZER: &str = "uwbsim.localizer";
    /// Written last: whether the run completed, and how far it got.
    pub const END: &str = "uwbsim.end";
}

/// One `/uwb/ranges` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangesMessage<'a> {
    /// Update time (its last exchange), s.
    pub t_s: f64,
    /// One entry per anchor, in anchor order.
    #[serde(borrow)]
    pub anchors: Vec<AnchorRange<'a>>,
}

/// One anchor's exchange of an update.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnchorRange<'a> {
    /// Anchor index.
    pub anchor: usize,
    /// Exchange time, s.
    pub t_s: f64,
    /// Reported range, m (absent when lost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_m: Option<f64>,
    /// Straight-line antenna distance, m.
    pub true_range_m: f64,
    /// Link class.
    #[serde(borrow)]
    pub class: Cow<'a, str>,
    /// range − true range, m (absent when lost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_m: Option<f64>,
    /// The error split into its causes, m, at 1 µm resolution.
    pub components: ErrorComponents,
    /// First-path power estimate, dBm (absent when not finite).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_path_power_dbm: Option<f64>,
    /// Received level the DW1000 reports (RX_POWER), dBm (absent when lost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rx_level_dbm: Option<f64>,
    /// First-path level the DW1000 reports (FP_POWER), dBm (absent when lost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fp_level_dbm: Option<f64>,
    /// Geometric length of the first path, m.
    pub path_length_m: f64,
    /// Materials the first path crossed.
    #[serde(borrow)]
    pub crossed: Vec<Crossed<'a>>,
}

/// A crossed material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Crossed<'a> {
    /// Material name.
    #[serde(borrow)]
    pub material: Cow<'a, str>,
    /// Thickness crossed, m.
    pub thickness_m: f64,
}

/// One `/metrics/error` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorMessage<'a> {
    /// Update time, s.
    pub t_s: f64,
    /// True tag position in base_link, m.
    pub truth_m: Xyz,
    /// "all_los", "any_nlos" or "other" (some lost, none NLOS).
    #[serde(borrow)]
    pub group: Cow<'a, str>,
    /// Per estimator.
    #[serde(borrow)]
    pub methods: BTreeMap<Cow<'a, str>, MethodError>,
}

/// A position, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Xyz {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// One estimator's result in an update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodError {
    /// Horizontal error, m (absent without an estimate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_m: Option<f64>,
    /// Estimate x in base_link, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    /// Estimate y in base_link, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_m: Option<f64>,
}

/// A number left out when absent: Foxglove's schema loader wants one type per field, so absence is a
/// missing key rather than `null`.
fn optional_number(description: &str) -> serde_json::Value {
    json!({ "type": "number", "description": description })
}

/// JSON Schema of `/uwb/ranges`.
pub fn ranges_schema() -> serde_json::Value {
    let classes: Vec<&str> = LinkClass::ALL.iter().map(|c| c.name()).collect();
    let components: serde_json::Map<String, serde_json::Value> = ErrorComponents::default()
        .fields()
        .iter()
        .map(|(name, _)| (name.to_string(), json!({ "type": "number" })))
        .collect();
    let component_names: Vec<&str> = ErrorComponents::default()
        .fields()
        .iter()
        .map(|(n, _)| *n)
        .collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "uwbsim.Ranges",
        "description": "One update of UWB ranges: per anchor the reported and true range, the link class and the error split into its causes (metres).",
        "type": "object",
        "required": ["t_s", "anchors"],
        "additionalProperties": false,
        "properties": {
            "t_s": { "type": "number", "description": "update time, s" },
            "anchors": {
                "type": "array",
                "items": {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["anchor", "t_s", "true_range_m", "class",
                                 "components", "path_length_m", "crossed"],
                    "properties": {
                        "anchor": { "type": "integer", "minimum": 0 },
                        "t_s": { "type": "number", "description": "exchange time, s" },
                        "range_m": optional_number("reported range, m; absent when lost"),
                        "true_range_m": { "type": "number" },
                        "class": { "type": "string", "enum": classes },
                        "error_m": optional_number("range - true range, m; absent when lost"),
                        "components": {
                            "type": "object",
                            "additionalProperties": false,
                            "required": component_names,
                            "properties": components
                        },
                        "first_path_power_dbm": optional_number("first-path power, dBm"),
                        "rx_level_dbm": optional_number("received level RX_POWER, dBm; absent when lost"),
                        "fp_level_dbm": optional_number("first-path level FP_POWER, dBm; absent when lost"),
                        "path_length_m": { "type": "number" },
                        "crossed": {
                            "type": "array",
                            "items": {
                                "type": "object",
                                "additionalProperties": false,
                                "required": ["material", "thickness_m"],
                                "properties": {
                                    "material": { "type": "string" },
                                    "thickness_m": { "type": "number" }
                                }
                            }
                        }
                    }
                }
            }
        }
    })
}

/// JSON Schema of `/metrics/error`.
pub fn errors_schema<S: AsRef<str>>(methods: &[S]) -> serde_json::Value {
    let names: Vec<&str> = methods.iter().map(AsRef::as_ref).collect();
    let method = json!({
        "type": "object",
        "additionalProperties": false,
        "required": [],
        "properties": {
            "error_m": optional_number("horizontal error, m; absent without an estimate"),
            "x_m": optional_number("estimate x in base_link, m"),
            "y_m": optional_number("estimate y in base_link, m")
        }
    });
    let properties: serde_json::Map<String, serde_json::Value> = methods
        .iter()
        .map(|m| (m.as_ref().to_string(), method.clone()))
        .collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "uwbsim.Errors",
        "description": "One update: the true tag position in base_link and each estimator's horizontal error (metres).",
        "type": "object",
        "required": ["t_s", "truth_m", "group", "methods"],
        "additionalProperties": false,
        "properties": {
            "t_s": { "type": "number" },
            "truth_m": {
                "type": "object",
                "additionalProperties": false,
                "required": ["x", "y", "z"],
                "properties": {
                    "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" }
                }
            },
            "group": { "type": "string", "enum": ["all_los", "any_nlos", "other"] },
            "methods": {
                "type": "object",
                "additionalProperties": false,
                "required": names,
                "properties": properties
            }
        }
    })
}
