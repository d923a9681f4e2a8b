//! Estimators by name: one name for each method, used by every table, topic, option and file, and a
//! registry that builds a named estimator with its parameters.
//!
//! A world or study file lists its estimators as names (`"ekf"`) or as tables that name a variant of a
//! built-in kind with parameters (`{ name = "ekf_bias", kind = "ekf", bias_states = true }`). Unknown
//! kinds, unknown parameters and values out of range are refused with the name and the reason. Library
//! users add estimators of their own beside these (see `uwb_sim::run::Simulation::set_estimators`).

use std::collections::BTreeMap;

use crate::corrected::RangeCorrected;
use crate::math::Real;
use crate::nlls::{NllsParams, NonlinearLs};
use crate::range_calibration::{RangeCalibration, RangeCorrection};
use crate::tracking::{EkfParams, RangeEkf, RtsSmoother, Smoother};
use crate::{
    AnchorLayout, Calibration, ComponentWise, Estimator, LeastSquares, LocalizeError,
    ModifiedHyperbolic, ResidualWeighted, Triple,
};

/// A parameter's value in an estimator's table.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(untagged))]
pub enum ParamValue {
    /// A number.
    Number(Real),
    /// A switch.
    Bool(bool),
}

/// One estimator to build: its name (unique in a run), the built-in kind it is, and its parameters.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct EstimatorSpec {
    /// The name in tables, topics (`/estimate/<name>`) and options.
    pub name: String,
    /// The built-in kind ([`KINDS`]).
    pub kind: String,
    /// Parameters of the kind, by name; absent ones take their documented defaults.
    pub params: BTreeMap<String, ParamValue>,
}

impl EstimatorSpec {
    /// The built-in kind `kind` under its own name with default parameters.
    pub fn named(kind: &str) -> Self {
        Self {
            name: kind.to_string(),
            kind: kind.to_string(),
            params: BTreeMap::new(),
        }
    }

    /// Whether the kind is offline (needs the whole log): unknown kinds are not.
    pub fn is_offline(&self) -> bool {
        kind(&self.kind).is_some_and(|k| k.offline)
    }
}

/// A built-in kind of estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kind {
    /// Its name.
    pub name: &'static str,
    /// What it is, for listings.
    pub summary: &'static str,
    /// True for the paper's four methods; false for those beyond the paper.
    pub paper: bool,
    /// True when it needs the whole log (a smoother): replay only, marked offline in tables.
    pub offline: bool,
    /// Its parameters.
    pub params: &'static [&'static str],
}

/// The switch every kind takes: remove each range's per-anchor bias with the run's
/// [`RangeCalibration`] (see [`crate::range_calibration`]). On by default for the kinds beyond the
/// paper, off for the paper's four (whose calibration is Eq. 10).
pub const RANGE_CALIBRATION: &str = "range_calibration";

const PAPER_PARAMS: &[&str] = &[RANGE_CALIBRATION];

const NLLS_PARAMS: &[&str] = &["range_sd_m", "max_dop", "max_iterations", RANGE_CALIBRATION];

const EKF_PARAMS: &[&str] = &[
    "accel_psd",
    "slow_accel_psd",
    "slow_sojourn_s",
    "steady_accel_psd",
    "steady_sojourn_s",
    "manoeuvre_sojourn_s",
    "range_sd_m",
    "gate_sigma",
    "huber_k",
    "bias_states",
    "bias_sd_m",
    "bias_walk",
    "nlos_gap_db",
    "nlos_scale_db",
    "nlos_excess_m",
    "reset_after",
    "max_coast_s",
    "max_position_sd_m",
    "initial_speed_sd",
    "odometry_speed_sd",
    "odometry_yaw_rate_sd",
    RANGE_CALIBRATION,
];

/// Every built-in kind, in report order.
pub const KINDS: &[Kind] = &[
    Kind {
        name: "ls",
        summary: "linear least squares, paper Eq. (4)",
        paper: true,
        offline: false,
        params: PAPER_PARAMS,
    },
    Kind {
        name: "rwls",
        summary: "residual-weighted LS over anchor subsets (paper ref. 27)",
        paper: true,
        offline: false,
        params: PAPER_PARAMS,
    },
    Kind {
        name: "mhb",
        summary: "modified hyperbolic positioning (paper ref. 28)",
        paper: true,
        offline: false,
        params: PAPER_PARAMS,
    },
    Kind {
        name: "proposed",
        summary: "the paper's component-wise method: calibration, radial correction, ICF",
        paper: true,
        offline: false,
        params: PAPER_PARAMS,
    },
    Kind {
        name: "nlls",
        summary: "nonlinear least squares on the ranges (Levenberg-Marquardt), with DOP and covariance",
        paper: false,
        offline: false,
        params: NLLS_PARAMS,
    },
    Kind {
        name: "ekf",
        summary: "constant-velocity EKF, one gated robust update per range at its own time",
        paper: false,
        offline: false,
        params: EKF_PARAMS,
    },
    Kind {
        name: "rts",
        summary: "Rauch-Tung-Striebel smoother over the EKF (offline: replay only)",
        paper: false,
        offline: true,
        params: EKF_PARAMS,
    },
];

/// The estimators a run feeds when its world names none: every causal kind, in [`KINDS`] order.
pub const DEFAULT_ESTIMATORS: &[&str] = &["ls", "rwls", "mhb", "proposed", "nlls", "ekf"];

/// The name of the extra row: the proposed method on ranges with their per-anchor bias removed.
pub const PROPOSED_RANGE_CALIBRATED: &str = "proposed_rcal";

/// The estimators a run feeds when its world names none: [`DEFAULT_ESTIMATORS`], and with a range
/// calibration also [`PROPOSED_RANGE_CALIBRATED`] after `proposed`.
pub fn default_specs(range_calibrated: bool) -> Vec<EstimatorSpec> {
    specs_of_kinds(DEFAULT_ESTIMATORS.iter().copied(), range_calibrated)
}

/// Every built-in kind, the offline smoother included (what a log replays through by default), with
/// [`PROPOSED_RANGE_CALIBRATED`] as in [`default_specs`].
pub fn all_specs(range_calibrated: bool) -> Vec<EstimatorSpec> {
    specs_of_kinds(KINDS.iter().map(|k| k.name), range_calibrated)
}

fn specs_of_kinds<'a>(
    kinds: impl Iterator<Item = &'a str>,
    range_calibrated: bool,
) -> Vec<EstimatorSpec> {
    let mut specs = Vec::new();
    for name in kinds {
        specs.push(EstimatorSpec::named(name));
        if range_calibrated && name == "proposed" {
            specs.push(proposed_range_calibrated());
        }
    }
    specs
}

/// The spec of [`PROPOSED_RANGE_CALIBRATED`].
pub fn proposed_range_calibrated() -> EstimatorSpec {
    EstimatorSpec {
        name: PROPOSED_RANGE_CALIBRATED.to_string(),
        kind: "proposed".to_string(),
        params: BTreeMap::from([(RANGE_CALIBRATION.to_string(), ParamValue::Bool(true))]),
    }
}

/// The kind called `name`.
pub fn kind(name: &str) -> Option<&'static Kind> {
    KINDS.iter().find(|k| k.name == name)
}

/// The names of [`KINDS`], comma-separated, for messages.
pub fn kind_names() -> String {
    KINDS.iter().map(|k| k.name).collect::<Vec<_>>().join(", ")
}

/// Longest estimator name: it becomes part of topic names and table columns.
pub const MAX_NAME_LEN: usize = 32;

/// Checks an estimator's name: 1–32 characters of `a–z 0–9 _ -`, starting with a letter.
pub fn check_name(name: &str) -> Result<(), LocalizeError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME_LEN
        && name.starts_with(|c: char| c.is_ascii_lowercase())
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(LocalizeError::invalid(
            "estimator name",
            format!(
                "{name:?}: 1-{MAX_NAME_LEN} characters of a-z, 0-9, '_' and '-', starting with a letter"
            ),
        ))
    }
}

/// What an estimator is built for.
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    /// The anchors.
    pub layout: &'a AnchorLayout,
    /// Tag height the 2-D methods assume, m.
    pub tag_height: Real,
    /// The initial bias calibration (the component-wise method's).
    pub calibration: &'a Calibration,
    /// Per-anchor range biases, where the run or log has them.
    pub range_calibration: Option<&'a RangeCalibration>,
}

/// A built estimator: causal (frame by frame) or offline (the whole log at once).
pub enum Built {
    /// Frame by frame.
    Causal(Box<dyn Estimator>),
    /// Whole log.
    Offline(Box<dyn Smoother>),
}

impl std::fmt::Debug for Built {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Causal(_) => "Built::Causal",
            Self::Offline(_) => "Built::Offline",
        })
    }
}

/// Reads a kind's parameters, refusing any it does not know.
struct ParamReader<'a> {
    spec: &'a EstimatorSpec,
    left: BTreeMap<&'a str, ParamValue>,
}

impl<'a> ParamReader<'a> {
    fn new(spec: &'a EstimatorSpec) -> Self {
        Self {
            spec,
            left: spec.params.iter().map(|(k, v)| (k.as_str(), *v)).collect(),
        }
    }

    fn error(&self, key: &str, reason: String) -> LocalizeError {
        LocalizeError::invalid(
            "estimator parameter",
            format!("{} ({}) {key}: {reason}", self.spec.name, self.spec.kind),
        )
    }

    fn number(&mut self, key: &str, slot: &mut Real) -> Result<(), LocalizeError> {
        match self.left.remove(key) {
            None => Ok(()),
            Some(ParamValue::Number(v)) if v.is_finite() => {
                *slot = v;
                Ok(())
            }
            Some(v) => Err(self.error(key, format!("{v:?} is not a finite number"))),
        }
    }

    fn count(&mut self, key: &str, slot: &mut usize) -> Result<(), LocalizeError> {
        let mut v = *slot as Real;
        self.number(key, &mut v)?;
        if !(v >= 0.0 && v.fract() == 0.0 && v <= 1e6) {
            return Err(self.error(key, format!("{v} is not a whole number in 0..=1e6")));
        }
        *slot = v as usize;
        Ok(())
    }

    fn flag(&mut self, key: &str, slot: &mut bool) -> Result<(), LocalizeError> {
        match self.left.remove(key) {
            None => Ok(()),
            Some(ParamValue::Bool(b)) => {
                *slot = b;
                Ok(())
            }
            Some(v) => Err(self.error(key, format!("{v:?} is not true or false"))),
        }
    }

    fn finish(self, known: &[&str]) -> Result<(), LocalizeError> {
        match self.left.keys().next() {
            None => Ok(()),
            Some(key) => Err(self.error(
                key,
                format!(
                    "unknown parameter (known: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ),
            )),
        }
    }
}

/// The [`EkfParams`] of an `ekf` (or `rts`) spec's parameters, the documented defaults for those it
/// leaves out, and whether it asks for the range calibration; refused as [`build`] refuses them.
pub fn ekf_params(spec: &EstimatorSpec) -> Result<(EkfParams, bool), LocalizeError> {
    let mut p = EkfParams::default();
    let mut r = ParamReader::new(spec);
    let mut corrected = true;
    r.flag(RANGE_CALIBRATION, &mut corrected)?;
    r.number("accel_psd", &mut p.accel_psd)?;
    r.number("slow_accel_psd", &mut p.slow_accel_psd)?;
    r.number("slow_sojourn_s", &mut p.slow_sojourn_s)?;
    r.number("steady_accel_psd", &mut p.steady_accel_psd)?;
    r.number("steady_sojourn_s", &mut p.steady_sojourn_s)?;
    r.number("manoeuvre_sojourn_s", &mut p.manoeuvre_sojourn_s)?;
    r.number("range_sd_m", &mut p.range_sd_m)?;
    r.number("gate_sigma", &mut p.gate_sigma)?;
    r.number("huber_k", &mut p.huber_k)?;
    r.flag("bias_states", &mut p.bias_states)?;
    r.number("bias_sd_m", &mut p.bias_sd_m)?;
    r.number("bias_walk", &mut p.bias_walk)?;
    r.number("nlos_gap_db", &mut p.nlos_gap_db)?;
    r.number("nlos_scale_db", &mut p.nlos_scale_db)?;
    r.number("nlos_excess_m", &mut p.nlos_excess_m)?;
    r.count("reset_after", &mut p.reset_after)?;
    r.number("max_coast_s", &mut p.max_coast_s)?;
    r.number("max_position_sd_m", &mut p.max_position_sd_m)?;
    r.number("initial_speed_sd", &mut p.initial_speed_sd)?;
    r.number("odometry_speed_sd", &mut p.odometry_speed_sd)?;
    r.number("odometry_yaw_rate_sd", &mut p.odometry_yaw_rate_sd)?;
    r.finish(EKF_PARAMS)?;
    p.validate()?;
    Ok((p, corrected))
}

fn nlls_params(spec: &EstimatorSpec) -> Result<(NllsParams, bool), LocalizeError> {
    let mut p = NllsParams::default();
    let mut r = ParamReader::new(spec);
    let mut corrected = true;
    r.flag(RANGE_CALIBRATION, &mut corrected)?;
    r.number("range_sd_m", &mut p.range_sd_m)?;
    r.number("max_dop", &mut p.max_dop)?;
    r.count("max_iterations", &mut p.max_iterations)?;
    r.finish(NLLS_PARAMS)?;
    p.validate()?;
    Ok((p, corrected))
}

/// A paper kind's only parameter, the range-calibration switch (off by default).
fn paper_params(spec: &EstimatorSpec) -> Result<bool, LocalizeError> {
    let mut r = ParamReader::new(spec);
    let mut corrected = false;
    r.flag(RANGE_CALIBRATION, &mut corrected)?;
    r.finish(PAPER_PARAMS)?;
    Ok(corrected)
}

/// M-HB's triple: the paper's (A3–A4, A1) on a four-anchor layout, else the first three anchors.
pub fn mhb_triple(layout: &AnchorLayout) -> Triple {
    if layout.len() == 4 {
        Triple::PAPER
    } else {
        Triple {
            first: 0,
            second: 1,
            arbiter: 2,
        }
    }
}

/// Builds `spec` for `setup`: an unknown kind, an unknown parameter or a value out of range is refused.
pub fn build(spec: &EstimatorSpec, setup: &Setup<'_>) -> Result<Built, LocalizeError> {
    check_name(&spec.name)?;
    let Some(kind) = kind(&spec.kind) else {
        return Err(LocalizeError::invalid(
            "estimator",
            format!(
                "{}: unknown kind {:?} (known: {})",
                spec.name,
                spec.kind,
                kind_names()
            ),
        ));
    };
    let layout = setup.layout.clone();
    let h = setup.tag_height;
    // The run's range calibration bound to this layout, when the spec asks for it and there is one.
    let correction = |wanted: bool| -> Result<Option<RangeCorrection>, LocalizeError> {
        match (wanted, setup.range_calibration) {
            (true, Some(c)) => c.for_layout(setup.layout).map(Some),
            _ => Ok(None),
        }
    };
    let paper =
        |estimator: Box<dyn Estimator>, spec: &EstimatorSpec| -> Result<Built, LocalizeError> {
            Ok(Built::Causal(match correction(paper_params(spec)?)? {
                Some(c) => Box::new(RangeCorrected::new(
                    estimator,
                    c,
                    LeastSquares::planar(layout.clone(), h)?,
                )),
                None => estimator,
            }))
        };
    Ok(match kind.name {
        "ls" => paper(Box::new(LeastSquares::planar(layout.clone(), h)?), spec)?,
        "rwls" => paper(Box::new(ResidualWeighted::new(layout.clone(), h)?), spec)?,
        "mhb" => {
            let triple = mhb_triple(&layout);
            paper(
                Box::new(ModifiedHyperbolic::new(layout.clone(), h, triple)?),
                spec,
            )?
        }
        "proposed" => paper(
            Box::new(ComponentWise::new(
                layout.clone(),
                h,
                setup.calibration.clone(),
            )?),
            spec,
        )?,
        "nlls" => {
            let (params, wanted) = nlls_params(spec)?;
            let mut e = NonlinearLs::planar(layout, h, params)?;
            if let Some(c) = correction(wanted)? {
                e = e.with_correction(c);
            }
            Built::Causal(Box::new(e))
        }
        "ekf" => {
            let (params, wanted) = ekf_params(spec)?;
            let mut e = RangeEkf::new(layout, h, params)?;
            if let Some(c) = correction(wanted)? {
                e = e.with_correction(c);
            }
            Built::Causal(Box::new(e))
        }
        "rts" => {
            let (params, wanted) = ekf_params(spec)?;
            let mut e = RtsSmoother::new(layout, h, params)?;
            if let Some(c) = correction(wanted)? {
                e = e.with_correction(c);
            }
            Built::Offline(Box::new(e))
        }
        other => {
            return Err(LocalizeError::invalid(
                "estimator",
                format!("{}: kind {other:?} has no builder", spec.name),
            ));
        }
    })
}

/// Checks a list of specs without building them: names valid and unique, kinds known, parameters
/// known and in range (built against a throw-away rectangle layout).
pub fn check_specs(specs: &[EstimatorSpec]) -> Result<(), LocalizeError> {
    if specs.is_empty() {
        return Err(LocalizeError::invalid(
            "estimators",
            "name at least one estimator",
        ));
    }
    let layout = AnchorLayout::rectangle(0.5, 0.5, 0.5)?;
    let calibration = Calibration::none();
    let setup = Setup {
        layout: &layout,
        tag_height: 1.0,
        calibration: &calibration,
        range_calibration: None,
    };
    for (i, s) in specs.iter().enumerate() {
        if specs[..i].iter().any(|o| o.name == s.name) {
            return Err(LocalizeError::invalid(
                "estimators",
                format!("{:?} is named twice", s.name),
            ));
        }
        build(s, &setup)?;
    }
    Ok(())
}
