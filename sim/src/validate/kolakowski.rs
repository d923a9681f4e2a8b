//! Kolakowski's furnished-flat ranges (DW1000, EVK1000): NLOS and no-direct-path (NDP) excess over LOS,
//! against the simulated channel in the flat transcribed from the data set's floor plan.
//!
//! Data (`kolakowski-uwb-cirs-2018/kolakowski_ranges_extracted.csv`, CC BY 4.0, M. Kolakowski,
//! doi:10.5281/zenodo.4742391; labels from Kolakowski & Modelski, MIKON 2018): ranges of 36 anchor–tag
//! placements labelled LOS, NLOS or NDP NLOS. Heights are unknown, so absolute biases are not comparable
//! (the data set's own note); the comparison is the median excess of each NLOS label over the LOS
//! median, measured and simulated on the same placements. The measured ranges are DecaRanging's
//! `DistRaw`: its `Dist` adds a range-bias correction looked up from the range (5–11 cm here, the
//! Decawave driver's range-indexed tables), while the simulation, like the DW1000 itself, reports the
//! uncorrected range.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Point3;

use super::DataError;
use crate::channel::{Channel, Devices, LinkPoses};
use crate::rng::stream_rng;
use crate::scenario::Scenario;
use crate::world::World;

/// The flat, transcribed from the data set's Fig. 1.
pub const FLAT: &str = include_str!("../../../worlds/validation/kolakowski_flat.toml");
/// Antenna height assumed for anchors and tags, m (not given by the data set).
pub const HEIGHT_M: f64 = 1.2;

/// Median excess over LOS of one label, m.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LabelFigures {
    /// Label as in the data set.
    pub label: String,
    /// Placements with this label.
    pub placements: usize,
    /// Ranges measured.
    pub ranges: usize,
    /// Measured median error minus the measured LOS median.
    pub measured_excess_m: f64,
    /// Simulated median error minus the simulated LOS median.
    pub simulated_excess_m: f64,
}

struct Placement {
    label: String,
    anchor: [f64; 2],
    tag: [f64; 2],
    errors: Vec<f64>,
}

fn median(v: &mut [f64]) -> f64 {
    uwb_localize::math::median(v).unwrap_or(f64::NAN)
}

/// `results/NAME` under `dir`: its path and its text.
fn read_results(dir: &Path, name: &str) -> Result<(std::path::PathBuf, String), DataError> {
    let f = dir.join("results").join(name);
    let t = std::fs::read_to_string(&f).map_err(|source| DataError::Read {
        file: f.clone(),
        source,
    })?;
    Ok((f, t))
}

/// `location,x,y` rows of `results/NAME` under `dir`.
fn read_locations(dir: &Path, name: &str) -> Result<BTreeMap<String, [f64; 2]>, DataError> {
    let (f, t) = read_results(dir, name)?;
    t.lines()
        .enumerate()
        .skip(1)
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let c: Vec<&str> = l.split(',').collect();
            let num = |k: usize| c.get(k).and_then(|v| v.trim().parse::<f64>().ok());
            match (c.first(), num(1), num(2)) {
                (Some(id), Some(x), Some(y)) => Ok((id.trim().to_string(), [x, y])),
                _ => Err(DataError::Format {
                    file: f.clone(),
                    line: i + 1,
                    reason: "expected location,x,y".into(),
                }),
            }
        })
        .collect()
}

fn read_placements(dir: &Path) -> Result<Vec<Placement>, DataError> {
    let file = dir.join("kolakowski_ranges_extracted.csv");
    let text = std::fs::read_to_string(&file).map_err(|source| DataError::Read {
        file: file.clone(),
        source,
    })?;
    let anchors = read_locations(dir, "anchors.csv")?;
    let tags = read_locations(dir, "tags.csv")?;
    let mut by_file: BTreeMap<u32, Placement> = BTreeMap::new();
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = lines
        .next()
        .map(|(_, h)| h.split(',').collect())
        .unwrap_or_default();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| DataError::Format {
                file: file.clone(),
                line: 1,
                reason: format!("no column {name:?}"),
            })
    };
    let (c_file, c_label, c_anchor, c_tag, c_true, c_dist) = (
        col("file_id")?,
        col("label")?,
        col("anchor_location")?,
        col("tag_location")?,
        col("true_dist_2d_m")?,
        col("dist_raw_m")?,
    );
    for (i, line) in lines {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |reason: &str| DataError::Format {
            file: file.clone(),
            line: i + 1,
            reason: reason.to_string(),
        };
        let get = |k: usize| {
            f.get(k)
                .map(|s| s.trim())
                .ok_or_else(|| bad("too few columns"))
        };
        let id: u32 = get(c_file)?
            .parse()
            .map_err(|_| bad("file_id is not a number"))?;
        let truth: f64 = get(c_true)?
            .parse()
            .map_err(|_| bad("true_dist_2d_m is not a number"))?;
        let dist: f64 = get(c_dist)?
            .parse()
            .map_err(|_| bad("dist_m is not a number"))?;
        let (a, t) = (get(c_anchor)?, get(c_tag)?);
        let anchor = *anchors
            .get(a)
            .ok_or_else(|| bad("unknown anchor location"))?;
        let tag = *tags.get(t).ok_or_else(|| bad("unknown tag location"))?;
        let entry = by_file.entry(id).or_insert_with(|| Placement {
            label: String::new(),
            anchor,
            tag,
            errors: Vec::new(),
        });
        entry.label = get(c_label)?.to_string();
        entry.errors.push(dist - truth);
    }
    Ok(by_file.into_values().collect())
}

/// Anchor and tag positions (x, y) of each log file, by file number.
pub type LogPlacements = BTreeMap<u32, ([f64; 2], [f64; 2])>;

/// The placements of the log files, from `results/pairs.csv`, `anchors.csv` and `tags.csv` under
/// `dir`.
pub fn placements_by_file(dir: &Path) -> Result<LogPlacements, DataError> {
    let anchors = read_locations(dir, "anchors.csv")?;
    let tags = read_locations(dir, "tags.csv")?;
    let (f, t) = read_results(dir, "pairs.csv")?;
    t.lines()
        .enumerate()
        .skip(1)
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let c: Vec<&str> = l.split(',').map(str::trim).collect();
            let bad = |reason: &str| DataError::Format {
                file: f.clone(),
                line: i + 1,
                reason: reason.to_string(),
            };
            let id: u32 = c
                .first()
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| bad("expected file_number,anchor_location,tag_location"))?;
            let anchor = c
                .get(1)
                .and_then(|a| anchors.get(*a))
                .ok_or_else(|| bad("unknown anchor location"))?;
            let tag = c
                .get(2)
                .and_then(|t| tags.get(*t))
                .ok_or_else(|| bad("unknown tag location"))?;
            Ok((id, (*anchor, *tag)))
        })
        .collect()
}

/// Reads the data under `data_dir` and compares it with `seeds` simulated device sets in the flat.
pub fn compare(data_dir: &Path, seeds: u64) -> Result<Vec<LabelFigures>, DataError> {
    compare_flat(data_dir, FLAT, seeds)
}

/// As [`compare`], in the flat described by `flat` (a scenario's text).
pub fn compare_flat(
    data_dir: &Path,
    flat: &str,
    seeds: u64,
) -> Result<Vec<LabelFigures>, DataError> {
    let placements = read_placements(&data_dir.join("kolakowski-uwb-cirs-2018"))?;
    let scenario = Scenario::from_text(
        flat.to_string(),
        Path::new("worlds/validation/kolakowski_flat.toml"),
    )
    .map_err(|e| DataError::Simulation(e.to_string()))?;
    let world = World::build(&scenario).map_err(|e| DataError::Simulation(e.to_string()))?;
    let config = &scenario.config;
    let mut simulated: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for seed in 0..seeds {
        let mut channel = Channel::for_scenario(config);
        let mut rng = stream_rng(seed, 1, 0);
        let mut devices = Devices::draw(channel.params(), 4, &mut rng);
        let mut t = 0.0;
        for p in &placements {
            let poses = LinkPoses::facing(
                Point3::new(p.anchor[0], p.anchor[1], HEIGHT_M),
                Point3::new(p.tag[0], p.tag[1], HEIGHT_M),
            );
            for _ in 0..p.errors.len() {
                t += 0.1;
                let o = channel.exchange(&world, 0, &poses, t, &mut devices, &mut rng);
                if let Some(r) = o.range_m {
                    simulated
                        .entry(p.label.as_str())
                        .or_default()
                        .push(r - o.true_range_m);
                }
            }
        }
    }
    let mut measured: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for p in &placements {
        measured
            .entry(p.label.as_str())
            .or_default()
            .extend(&p.errors);
    }
    let mut measured_median: BTreeMap<&str, f64> =
        measured.iter_mut().map(|(k, v)| (*k, median(v))).collect();
    let simulated_median: BTreeMap<&str, f64> =
        simulated.iter_mut().map(|(k, v)| (*k, median(v))).collect();
    let los_measured = measured_median.remove("LOS").unwrap_or(f64::NAN);
    let los_simulated = simulated_median.get("LOS").copied().unwrap_or(f64::NAN);
    Ok(measured_median
        .iter()
        .map(|(label, m)| LabelFigures {
            label: label.to_string(),
            placements: placements.iter().filter(|p| p.label == *label).count(),
            ranges: measured.get(label).map_or(0, Vec::len),
            measured_excess_m: m - los_measured,
            simulated_excess_m: simulated_median.get(label).copied().unwrap_or(f64::NAN)
                - los_simulated,
        })
        .collect())
}

/// The comparison as a Markdown table, cm.
pub fn markdown(rows: &[LabelFigures]) -> String {
    let mut s = String::from(
        "| label | placements | ranges | measured median excess over LOS | simulated | Δ |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {:+.1} cm | {:+.1} cm | {:+.0} % |\n",
            r.label,
            r.placements,
            r.ranges,
            r.measured_excess_m * 100.0,
            r.simulated_excess_m * 100.0,
            100.0 * (r.simulated_excess_m - r.measured_excess_m) / r.measured_excess_m
        );
    }
    s
}

/// The flat with furniture material `material`'s excess permittivity (εr − 1) and loss scaled by
/// `factor`: a world material's attenuation per metre, a built-in ITU-R P.2040 material's conductivity
/// (its coefficients a − 1 and c; the loss per metre follows σ/√εr).
pub fn with_scaled_material(flat: &str, material: &str, factor: f64) -> Result<String, DataError> {
    let bad = |reason: String| DataError::Simulation(format!("kolakowski flat: {reason}"));
    let mut table: toml::Table = flat.parse().map_err(|e| bad(format!("{e}")))?;
    let materials = table
        .entry("materials")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .ok_or_else(|| bad("materials is not a table".into()))?;
    match materials.get_mut(material).and_then(|m| m.as_table_mut()) {
        Some(m) => {
            let get = |m: &toml::Table, k: &str| {
                m.get(k)
                    .and_then(|v| v.as_float())
                    .ok_or_else(|| bad(format!("{material}.{k}")))
            };
            let (eps, att) = (get(m, "permittivity")?, get(m, "attenuation_db_per_m")?);
            m.insert("permittivity".into(), (1.0 + (eps - 1.0) * factor).into());
            m.insert("attenuation_db_per_m".into(), (att * factor).into());
        }
        None => {
            let [a, b, c, d] = crate::channel::materials::itu_coefficients(material)
                .ok_or_else(|| bad(format!("no material {material}")))?;
            let mut m = toml::Table::new();
            let itu = [1.0 + (a - 1.0) * factor, b, c * factor, d];
            m.insert(
                "itu".into(),
                toml::Value::Array(itu.map(toml::Value::from).to_vec()),
            );
            materials.insert(material.into(), toml::Value::Table(m));
        }
    }
    toml::to_string(&table).map_err(|e| bad(format!("{e}")))
}
