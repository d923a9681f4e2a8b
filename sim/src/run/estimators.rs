//! The estimators a run feeds: built from specs through the registry, or given by a library user.

use uwb_localize::registry::{self, Built, EstimatorSpec, Setup};
use uwb_localize::{Estimator, LocalizeError};

/// An estimator with the name it has in tables and topics.
pub struct NamedEstimator {
    /// The name (`/estimate/<name>`, table rows, plot legends).
    pub name: String,
    /// The estimator.
    pub estimator: Box<dyn Estimator>,
}

impl NamedEstimator {
    /// `estimator` under `name`.
    pub fn new(name: impl Into<String>, estimator: Box<dyn Estimator>) -> Self {
        Self {
            name: name.into(),
            estimator,
        }
    }
}

impl std::fmt::Debug for NamedEstimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NamedEstimator")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// Builds the causal estimators of `specs`; an offline one (a smoother) is refused, since a run
/// estimates as it goes.
pub fn build_causal(
    specs: &[EstimatorSpec],
    setup: &Setup<'_>,
) -> Result<Vec<NamedEstimator>, LocalizeError> {
    registry::check_specs(specs)?;
    specs
        .iter()
        .map(|spec| match registry::build(spec, setup)? {
            Built::Causal(estimator) => Ok(NamedEstimator {
                name: spec.name.clone(),
                estimator,
            }),
            Built::Offline(_) => Err(LocalizeError::InvalidParameter {
                name: "estimators",
                reason: format!(
                    "{} ({}) is offline: it smooths a whole log, so it runs in `uwbsim replay` only",
                    spec.name, spec.kind
                ),
            }),
        })
        .collect()
}

/// The specs called `names` (all of `available` when `names` is empty), in the order of `names`.
/// A name is looked up in `available` first (a world's own variants), then among the built-in kinds.
pub fn select_specs(
    available: &[EstimatorSpec],
    names: &[String],
) -> Result<Vec<EstimatorSpec>, String> {
    if names.is_empty() {
        return Ok(available.to_vec());
    }
    let mut out: Vec<EstimatorSpec> = Vec::with_capacity(names.len());
    for name in names {
        let spec = available
            .iter()
            .find(|s| &s.name == name)
            .cloned()
            .or_else(|| registry::kind(name).map(|k| EstimatorSpec::named(k.name)));
        let Some(spec) = spec else {
            let mut known: Vec<&str> = available.iter().map(|s| s.name.as_str()).collect();
            for k in registry::KINDS {
                if !known.contains(&k.name) {
                    known.push(k.name);
                }
            }
            return Err(format!(
                "unknown estimator {name:?} (known: {})",
                known.join(", ")
            ));
        };
        if out.iter().any(|s| s.name == spec.name) {
            return Err(format!("estimator {name:?} is named twice"));
        }
        out.push(spec);
    }
    Ok(out)
}
