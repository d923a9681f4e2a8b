//! Study files (`worlds/studies/*.toml`): a base world, the parameters to sweep (addressed by their
//! path in the world file), replicas per point, the study seed, the estimators. Every sweep value is
//! applied to the base world and validated at load, so an unknown path or a bad value is an error
//! naming the study file's line before anything runs.

use std::path::{Path, PathBuf};

use rand::Rng;
use serde::Deserialize;

use super::apply::set_path;
use super::outputs::STATS;
use crate::rng::stream_rng;
use crate::run::select_specs;
use crate::scenario::calibration::CalibrationConfig;
use crate::scenario::estimators::{EstimatorEntry, specs_of};
use crate::scenario::spans::line_col;
use crate::scenario::{Scenario, ScenarioError};
use uwb_localize::EstimatorSpec;
use uwb_localize::registry;

/// Why a study file was refused. One line, naming the file and place.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Something in the file is wrong.
    #[error("{}:{line}:{column}: {reason}", file.display())]
    At {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Why.
        reason: String,
    },
    /// The base world is broken.
    #[error("{}: world: {source}", file.display())]
    World {
        /// The study file.
        file: PathBuf,
        /// The world's error.
        source: ScenarioError,
    },
}

/// A study file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyConfig {
    /// What the study asks (free text).
    #[serde(default)]
    description: String,
    /// The base world, relative to the study file.
    world: String,
    /// Study seed: every run's seed derives from (seed, point, replica).
    #[serde(default = "default_seed")]
    seed: u64,
    /// Runs per point (≥ 1).
    replicas: toml::Spanned<u64>,
    /// Simulated seconds per run (default: the world's `duration_s`).
    duration_s: Option<toml::Spanned<f64>>,
    /// Estimators to score (default: all).
    estimators: Option<toml::Spanned<Vec<EstimatorEntry>>>,
    /// Statistics to report of each run's errors: mean, sd, p50, p95, max (default: all).
    metrics: Option<toml::Spanned<Vec<String>>>,
    /// Parameters to sweep; points are their Cartesian product, the first sweep slowest.
    #[serde(default, rename = "sweep")]
    sweeps: Vec<toml::Spanned<SweepConfig>>,
    /// Published figures to print beside the study's own (e.g. the paper's tables).
    reference: Option<Reference>,
}

/// Published mean and SD of the error per method, m, to set beside a study without sweeps.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Where the figures come from.
    pub label: String,
    /// Per method: [mean, SD], m.
    pub methods: std::collections::BTreeMap<String, [f64; 2]>,
}

fn default_seed() -> u64 {
    1
}

/// One swept parameter.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepConfig {
    /// Path in the world file, e.g. `person.tag.mount` or `pedestrians[0].path.speed_mps`.
    path: Option<String>,
    /// Several paths set to the same value (e.g. both antennas).
    paths: Option<Vec<String>>,
    /// Display name of the parameter (default: the path).
    name: Option<String>,
    /// Grid values (any TOML value).
    values: Option<Vec<toml::Value>>,
    /// Labels of `values`, for tables and plots (default: the values as TOML).
    labels: Option<Vec<String>>,
    /// `{ from, to, step }`: from, from + step, … ≤ to.
    range: Option<RangeConfig>,
    /// `{ min, max, draws }`: uniform draws from the study seed.
    random: Option<RandomConfig>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeConfig {
    from: f64,
    to: f64,
    step: f64,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct RandomConfig {
    min: f64,
    max: f64,
    draws: usize,
}

/// A swept parameter, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Display name.
    pub name: String,
    /// World paths it sets.
    pub paths: Vec<String>,
    /// Its values.
    pub values: Vec<toml::Value>,
    /// Their labels.
    pub labels: Vec<String>,
    /// True when every value is a number (plots then use a numeric axis).
    pub numeric: bool,
}

/// One point of the sweep: a value index per sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Point {
    /// Point index (run index = point · replicas + replica).
    pub index: usize,
    /// Index into each sweep's values.
    pub choice: Vec<usize>,
}

/// A loaded, validated study.
#[derive(Debug, Clone)]
pub struct Study {
    /// Name: the file stem.
    pub name: String,
    /// The study file.
    pub file: PathBuf,
    /// Its text (kept in outputs so a study is reproducible from them).
    pub text: String,
    /// Description.
    pub description: String,
    /// The base world's path and text.
    pub world_file: PathBuf,
    /// The base world's text.
    pub world_text: String,
    /// Study seed.
    pub seed: u64,
    /// Runs per point.
    pub replicas: usize,
    /// Simulated seconds per run.
    pub duration_s: f64,
    /// Estimators scored, by name, in the order of `estimator_specs`.
    pub estimators: Vec<String>,
    /// The estimators every run feeds (only these run).
    pub estimator_specs: Vec<EstimatorSpec>,
    /// Statistics reported, as indices into [`STATS`], in that order.
    pub metrics: Vec<usize>,
    /// The sweeps.
    pub sweeps: Vec<Sweep>,
    /// Every point.
    pub points: Vec<Point>,
    /// The world at each point (empty for a study rebuilt from a manifest: it can report, not run).
    pub scenarios: Vec<Scenario>,
    /// Published figures to compare with.
    pub reference: Option<Reference>,
}

impl Study {
    /// Number of runs.
    pub fn runs(&self) -> usize {
        self.points.len() * self.replicas
    }

    /// Reads and validates `file`.
    pub fn load(file: &Path) -> Result<Self, StudyError> {
        let text = std::fs::read_to_string(file).map_err(|source| StudyError::Read {
            file: file.to_path_buf(),
            source,
        })?;
        Self::from_text(text, file)
    }

    /// Validates study text as if it came from `file`: every sweep value on the base world.
    pub fn from_text(text: String, file: &Path) -> Result<Self, StudyError> {
        let directory = file.parent().unwrap_or(Path::new("."));
        let config = parse(&text, file)?;
        let world_file = directory.join(&config.world);
        let base = Scenario::load(&world_file).map_err(|source| StudyError::World {
            file: file.to_path_buf(),
            source,
        })?;
        // Where each sweep is written, for errors found while validating its values.
        let spans: Vec<std::ops::Range<usize>> = config.sweeps.iter().map(|s| s.span()).collect();
        let mut study = plan(text, file, config, world_file.clone(), base.text.clone())?;
        let base_table: toml::Table = base.text.parse().map_err(|e: toml::de::Error| {
            at(
                &study.text,
                file,
                0..0,
                format!("world {}: {}", world_file.display(), e.message()),
            )
        })?;
        // Every value must make a valid world on its own: errors point at its sweep.
        for ((i, sweep), span) in study.sweeps.iter().enumerate().zip(spans) {
            for (value, label) in sweep.values.iter().zip(&sweep.labels) {
                let mut table = base_table.clone();
                for p in &sweep.paths {
                    set_path(&mut table, p, value.clone()).map_err(|r| {
                        at(
                            &study.text,
                            file,
                            span.clone(),
                            format!("sweep {i}: {p}: {r}"),
                        )
                    })?;
                }
                world_of(&table, &world_file).map_err(|e| {
                    at(
                        &study.text,
                        file,
                        span.clone(),
                        format!("sweep {i}: {} = {label}: {}", sweep.name, reason_of(&e)),
                    )
                })?;
            }
        }
        for p in &study.points {
            let mut table = base_table.clone();
            for (s, &c) in study.sweeps.iter().zip(&p.choice) {
                for path in &s.paths {
                    set_path(&mut table, path, s.values[c].clone())
                        .map_err(|r| at(&study.text, file, 0..0, format!("{path}: {r}")))?;
                }
            }
            let scenario = world_of(&table, &world_file).map_err(|e| {
                at(
                    &study.text,
                    file,
                    0..0,
                    format!("point {}: {}", p.index, reason_of(&e)),
                )
            })?;
            study.scenarios.push(scenario);
        }
        Ok(study)
    }

    /// The study a manifest describes, for reporting (merging shards): its sweeps and points, no worlds.
    pub fn from_manifest(text: &str, world_text: &str, name: &str) -> Result<Self, StudyError> {
        let file = PathBuf::from(format!("{name}.toml"));
        let config = parse(text, &file)?;
        let world_file = PathBuf::from(&config.world);
        plan(
            text.to_string(),
            &file,
            config,
            world_file,
            world_text.to_string(),
        )
    }

    /// The seed of run `run` (from the study seed, its point and replica; independent of order,
    /// thread count and sharding).
    pub fn run_seed(&self, run: usize) -> u64 {
        stream_rng(self.seed, run as u64, 0x5eed).random()
    }

    /// (point, replica) of run `run`.
    pub fn locate(&self, run: usize) -> (usize, usize) {
        (run / self.replicas, run % self.replicas)
    }
}

fn at(text: &str, file: &Path, span: std::ops::Range<usize>, reason: String) -> StudyError {
    let (line, column) = line_col(text, span.start);
    StudyError::At {
        file: file.to_path_buf(),
        line,
        column,
        reason,
    }
}

fn parse(text: &str, file: &Path) -> Result<StudyConfig, StudyError> {
    toml::from_str(text).map_err(|e| {
        let reason = e
            .message()
            .lines()
            .next()
            .unwrap_or("invalid TOML")
            .to_string();
        at(text, file, e.span().unwrap_or(0..0), reason)
    })
}

/// Sweeps and points of a parsed study (no worlds built).
fn plan(
    text: String,
    file: &Path,
    config: StudyConfig,
    world_file: PathBuf,
    world_text: String,
) -> Result<Study, StudyError> {
    let replicas = *config.replicas.get_ref();
    if replicas == 0 {
        return Err(at(
            &text,
            file,
            config.replicas.span(),
            "replicas must be ≥ 1".into(),
        ));
    }
    let world_duration = world_text
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("duration_s").and_then(number_of));
    let duration_s = match &config.duration_s {
        Some(d) if !(d.get_ref().is_finite() && *d.get_ref() > 0.0) => {
            return Err(at(&text, file, d.span(), "duration_s must be > 0".into()));
        }
        Some(d) => *d.get_ref(),
        None => world_duration
            .ok_or_else(|| at(&text, file, 0..0, "the world has no duration_s".into()))?,
    };
    // The base world's own list is the default, and the place its named variants come from; without
    // one, the built-in defaults for its `[calibration.ranges]`.
    let world_table = world_text.parse::<toml::Table>().ok();
    let range_calibrated = world_table
        .as_ref()
        .and_then(|t| t.get("calibration").cloned())
        .and_then(|v| v.try_into::<CalibrationConfig>().ok())
        .unwrap_or_default()
        .ranges
        .enabled;
    let world_specs = world_table
        .and_then(|t| t.get("estimators").cloned())
        .and_then(|v| v.try_into::<Vec<EstimatorEntry>>().ok())
        .and_then(|entries| specs_of(&entries).ok())
        .unwrap_or_else(|| registry::default_specs(range_calibrated));
    let estimator_specs = match &config.estimators {
        None => world_specs,
        Some(list) => {
            let fail =
                |reason: String| at(&text, file, list.span(), format!("estimators: {reason}"));
            let mut specs = Vec::new();
            for entry in list.get_ref() {
                let spec = match entry {
                    EstimatorEntry::Name(n) => select_specs(&world_specs, std::slice::from_ref(n))
                        .map_err(fail)?
                        .remove(0),
                    EstimatorEntry::Table(_) => entry.spec().map_err(fail)?,
                };
                if spec.is_offline() {
                    return Err(fail(format!(
                        "{} is offline (it smooths a whole log): replay only",
                        spec.name
                    )));
                }
                specs.push(spec);
            }
            uwb_localize::registry::check_specs(&specs).map_err(|e| fail(e.to_string()))?;
            specs
        }
    };
    let estimators: Vec<String> = estimator_specs.iter().map(|s| s.name.clone()).collect();
    let metrics = match &config.metrics {
        None => (0..STATS.len()).collect(),
        Some(list) => {
            if let Some(bad) = list.get_ref().iter().find(|n| !STATS.contains(&n.as_str())) {
                return Err(at(
                    &text,
                    file,
                    list.span(),
                    format!("unknown metric {bad:?} (known: {})", STATS.join(", ")),
                ));
            }
            if list.get_ref().is_empty() {
                return Err(at(
                    &text,
                    file,
                    list.span(),
                    "metrics: name at least one".into(),
                ));
            }
            (0..STATS.len())
                .filter(|&k| list.get_ref().iter().any(|n| n == STATS[k]))
                .collect()
        }
    };
    let mut sweeps = Vec::new();
    for (i, s) in config.sweeps.iter().enumerate() {
        sweeps.push(
            resolve(s.get_ref(), config.seed, i)
                .map_err(|r| at(&text, file, s.span(), format!("sweep {i}: {r}")))?,
        );
    }
    // Points: the Cartesian product, first sweep slowest.
    let counts: Vec<usize> = sweeps.iter().map(|s| s.values.len()).collect();
    let total: usize = counts.iter().product();
    if total.saturating_mul(replicas as usize) > 100_000_000 {
        return Err(at(
            &text,
            file,
            0..0,
            format!("{total} points × {replicas} replicas is too many runs"),
        ));
    }
    let points = (0..total)
        .map(|index| {
            let mut rest = index;
            let mut choice = vec![0; counts.len()];
            for (k, n) in counts.iter().enumerate().rev() {
                choice[k] = rest % n;
                rest /= n;
            }
            Point { index, choice }
        })
        .collect();
    Ok(Study {
        name: file
            .file_stem()
            .map_or_else(|| "study".into(), |s| s.to_string_lossy().to_string()),
        file: file.to_path_buf(),
        text,
        description: config.description,
        world_file,
        world_text,
        seed: config.seed,
        replicas: replicas as usize,
        duration_s,
        estimators,
        estimator_specs,
        metrics,
        sweeps,
        points,
        scenarios: Vec::new(),
        reference: config.reference,
    })
}

/// The world a table describes, validated as if it were the base world's file.
fn world_of(table: &toml::Table, world_file: &Path) -> Result<Scenario, ScenarioError> {
    let text = toml::to_string(table).unwrap_or_default();
    let scenario = Scenario::from_text(text, world_file)?;
    // glTF files and paths are checked when the world is built: build it once here.
    crate::world::World::build(&scenario)
        .map_err(|e| scenario.invalid(Default::default(), e.to_string()))?;
    Ok(scenario)
}

/// The reason of a world error without its location (which is in the generated text, not the file).
fn reason_of(e: &ScenarioError) -> String {
    match e {
        ScenarioError::Parse { message, .. } => message.clone(),
        ScenarioError::Invalid { field, reason, .. } if field.0.is_empty() => reason.clone(),
        ScenarioError::Invalid { field, reason, .. } => format!("{field}: {reason}"),
        other => other.to_string(),
    }
}

fn resolve(s: &SweepConfig, seed: u64, index: usize) -> Result<Sweep, String> {
    let paths = match (&s.path, &s.paths) {
        (Some(p), None) => vec![p.clone()],
        (None, Some(ps)) if !ps.is_empty() => ps.clone(),
        (None, Some(_)) => return Err("paths is empty".into()),
        (Some(_), Some(_)) => return Err("give path or paths, not both".into()),
        (None, None) => return Err("needs a path".into()),
    };
    let values: Vec<toml::Value> = match (&s.values, s.range, s.random) {
        (Some(v), None, None) => v.clone(),
        (None, Some(r), None) => {
            if !(r.step > 0.0 && r.from.is_finite() && r.to.is_finite() && r.to >= r.from) {
                return Err("range needs finite from ≤ to and step > 0".into());
            }
            let n = ((r.to - r.from) / r.step + 1e-9).floor() as usize + 1;
            if n > 10_000 {
                return Err(format!("range gives {n} values (at most 10000)"));
            }
            (0..n)
                .map(|k| toml::Value::Float(r.from + k as f64 * r.step))
                .collect()
        }
        (None, None, Some(r)) => {
            if !(r.min.is_finite() && r.max.is_finite() && r.max >= r.min && r.draws > 0) {
                return Err("random needs finite min ≤ max and draws ≥ 1".into());
            }
            let mut rng = stream_rng(seed, index as u64, 0x5a3e);
            (0..r.draws)
                .map(|_| toml::Value::Float(rng.random_range(r.min..=r.max)))
                .collect()
        }
        _ => return Err("give exactly one of values, range or random".into()),
    };
    if values.is_empty() {
        return Err("no values".into());
    }
    let labels = match &s.labels {
        Some(l) if l.len() != values.len() => {
            return Err(format!("{} labels for {} values", l.len(), values.len()));
        }
        Some(l) => l.clone(),
        None => values.iter().map(label_of).collect(),
    };
    let numeric = values
        .iter()
        .all(|v| matches!(v, toml::Value::Float(_) | toml::Value::Integer(_)));
    Ok(Sweep {
        name: s.name.clone().unwrap_or_else(|| paths.join("+")),
        paths,
        values,
        labels,
        numeric,
    })
}

fn label_of(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        other => other.to_string(),
    }
}

/// A value as a number, for numeric axes.
pub fn number_of(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}
