//! `estimators = [...]`: which estimators a world's runs feed, as built-in names or tables naming a
//! variant of a built-in kind with parameters.

use std::collections::BTreeMap;

use serde::Deserialize;
use uwb_localize::registry::{self, EstimatorSpec, ParamValue};

/// One entry of `estimators`: `"ekf"`, or `{ name = "ekf_bias", kind = "ekf", bias_states = true }`
/// (`kind` defaults to `name`; every other key is a parameter of the kind).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(untagged)]
pub enum EstimatorEntry {
    /// A built-in kind under its own name.
    Name(String),
    /// A named variant with parameters.
    Table(BTreeMap<String, toml::Value>),
}

impl EstimatorEntry {
    /// The spec, or why the entry is not one (the reason names the key at fault).
    pub fn spec(&self) -> Result<EstimatorSpec, String> {
        let spec = match self {
            Self::Name(name) => EstimatorSpec::named(name),
            Self::Table(table) => {
                let text = |key: &str| match table.get(key) {
                    None => Ok(None),
                    Some(toml::Value::String(s)) => Ok(Some(s.clone())),
                    Some(v) => Err(format!("{key}: {v} is not a string")),
                };
                let name = text("name")?.ok_or("a table needs `name`")?;
                let kind = text("kind")?.unwrap_or_else(|| name.clone());
                let mut params = BTreeMap::new();
                for (key, value) in table {
                    if key == "name" || key == "kind" {
                        continue;
                    }
                    let v = match value {
                        toml::Value::Float(f) => ParamValue::Number(*f),
                        toml::Value::Integer(i) => ParamValue::Number(*i as f64),
                        toml::Value::Boolean(b) => ParamValue::Bool(*b),
                        other => {
                            return Err(format!("{key}: {other} is not a number or a boolean"));
                        }
                    };
                    params.insert(key.clone(), v);
                }
                EstimatorSpec { name, kind, params }
            }
        };
        Ok(spec)
    }
}

/// The specs of `entries`, checked (names, kinds, parameters): the index of the entry at fault and why.
pub fn specs_of(entries: &[EstimatorEntry]) -> Result<Vec<EstimatorSpec>, (Option<usize>, String)> {
    let specs = entries
        .iter()
        .enumerate()
        .map(|(i, e)| e.spec().map_err(|r| (Some(i), r)))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, s) in specs.iter().enumerate() {
        registry::check_specs(std::slice::from_ref(s)).map_err(|e| (Some(i), e.to_string()))?;
        if specs[..i].iter().any(|o| o.name == s.name) {
            return Err((Some(i), format!("{:?} is named twice", s.name)));
        }
    }
    if specs.is_empty() {
        return Err((None, "name at least one estimator".into()));
    }
    Ok(specs)
}

/// One estimator written as a world's `estimators` entry is: a built-in name, or an inline table
/// (`{ name = "ekf_slow", kind = "ekf", slow_accel_psd = 0.01 }`), checked like one; why not, if it
/// is not one.
pub fn spec_from_text(text: &str) -> Result<EstimatorSpec, String> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct One {
        estimator: EstimatorEntry,
    }
    let text = text.trim();
    let entry = if text.starts_with('{') {
        let one: One = toml::from_str(&format!("estimator = {text}")).map_err(|e| {
            format!(
                "{text:?} is not an inline table such as {{ name = \"ekf_slow\", kind = \"ekf\", slow_accel_psd = 0.01 }}: {}",
                e.message()
            )
        })?;
        one.estimator
    } else {
        EstimatorEntry::Name(text.to_string())
    };
    let spec = entry.spec()?;
    registry::check_specs(std::slice::from_ref(&spec)).map_err(|e| e.to_string())?;
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_is_read_as_a_world_entry_is() {
        let s = spec_from_text(r#"{ name = "ekf_slow", kind = "ekf", slow_accel_psd = 0.01 }"#)
            .unwrap();
        assert_eq!((s.name.as_str(), s.kind.as_str()), ("ekf_slow", "ekf"));
        assert_eq!(s.params["slow_accel_psd"], ParamValue::Number(0.01));
        assert_eq!(
            spec_from_text("nlls").unwrap(),
            EstimatorSpec::named("nlls")
        );
        for (bad, says) in [
            (
                r#"{ name = "e", kind = "ekf", slow_psd = 0.01 }"#,
                "slow_psd",
            ),
            (
                r#"{ name = "e", kind = "ekf", range_sd_m = -1 }"#,
                "range_sd_m",
            ),
            (r#"{ name = "e", kind = "kalman" }"#, "kalman"),
            ("{ name = ", "inline table"),
            ("ekf\nname = 1", "estimator name"),
        ] {
            let e = spec_from_text(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }
}
