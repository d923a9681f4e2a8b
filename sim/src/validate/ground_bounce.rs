//! The RX-level dips of the Hanyang static LOS files against the simulated channel impulse
//! response's. Over open ground the floor bounce arrives within the direct path's pulse and, reflected
//! near grazing with Γ ≈ −1, cancels it where the two paths differ by whole wavelengths: the two-ray
//! nulls, at d ≈ 2·h_a·h_t/(nλ) for antennas h_a and h_t high (Rappaport, *Wireless Communications*,
//! §4.6). The chip's RX level drops there, and a deep enough null loses packets.
//!
//! A dip is a file whose median RX level lies at least [`DIP_DB`] under the median of the files
//! within [`TREND_FILES`] of it on either side (a running median, which a dip two or three files wide
//! does not move, and which follows the chip's compression of strong levels at short range), and no
//! higher than either neighbour's. A simulated file where nothing was received is a dip of its own,
//! lower than any level: it stays out of the running medians, and the files beside it are not dips.
//! Measured and simulated levels are judged alike.

use std::path::Path;

use super::hanyang::{self, FILE_STEP_M, HEIGHTS_M, TAG_HEIGHT_M, distances_m};
use super::{DataError, read_column};
use crate::channel::twr::SPEED_OF_LIGHT;
use crate::scenario::channel::ChannelConfig;

/// How far under its running median a file's level must lie to count as a dip, dB.
pub const DIP_DB: f64 = 3.0;
/// Files on either side of a file that its running median spans.
pub const TREND_FILES: usize = 4;
/// Exchanges simulated per file and device set.
const EXCHANGES_PER_FILE: usize = 40;
/// How many files apart two nulls must lie for the files to tell them apart.
const RESOLVED_FILES: u32 = 2;

/// One dip of the RX level.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Dip {
    /// Horizontal distance, m.
    pub distance_m: u32,
    /// Median RX level under its running median, dB (negative); −∞ where nothing was received.
    pub depth_db: f64,
    /// Share of the simulated exchanges received there (the logs hold received ranges only).
    pub received_share: Option<f64>,
}

/// The dips at one anchor height.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HeightDips {
    /// Anchor height, m.
    pub height_m: f64,
    /// In the logs.
    pub measured: Vec<Dip>,
    /// In the simulated channel impulse response.
    pub simulated: Vec<Dip>,
    /// Two-ray nulls 2·h_a·h_t/(nλ) the files can resolve ([`resolved_nulls`]), m, nearest first.
    pub nulls_m: Vec<f64>,
}

/// Per file of one height, by distance: distance (m), median RX level (dBm; NaN where nothing was
/// received), and the share of exchanges received where known.
pub type Levels = Vec<(u32, f64, Option<f64>)>;

/// The dips of `levels` (ordered by distance).
pub fn dips(levels: &Levels) -> Vec<Dip> {
    let median = |v: &mut Vec<f64>| uwb_localize::math::median(v).unwrap_or(f64::NAN);
    // A file with nothing received is lower than any level.
    let level = |i: usize| {
        let l = levels[i].1;
        if l.is_finite() { l } else { f64::NEG_INFINITY }
    };
    let residual: Vec<f64> = (0..levels.len())
        .map(|i| {
            if !level(i).is_finite() {
                return f64::NEG_INFINITY;
            }
            let span = i.saturating_sub(TREND_FILES)..(i + TREND_FILES + 1).min(levels.len());
            let mut trend: Vec<f64> = span.map(level).filter(|l| l.is_finite()).collect();
            level(i) - median(&mut trend)
        })
        .collect();
    (0..levels.len())
        .filter(|&i| {
            residual[i] <= -DIP_DB
                && [i.wrapping_sub(1), i + 1]
                    .iter()
                    .filter_map(|&j| residual.get(j))
                    .all(|&r| residual[i] <= r)
        })
        .map(|i| Dip {
            distance_m: levels[i].0,
            depth_db: residual[i],
            received_share: levels[i].2,
        })
        .collect()
}

/// Per height, the measured files' median `RSSI(dBm)`.
fn measured(data_dir: &Path) -> Result<Vec<Levels>, DataError> {
    let root = data_dir.join("hanyang-outdoor-uwb/Static_measurements/LOS");
    HEIGHTS_M
        .iter()
        .map(|h| {
            distances_m()
                .map(|d| {
                    let file = root.join(format!("height_{:.1}cm/{d}m.csv", h * 100.0));
                    let (mut rx, _) = read_column(&file, "RSSI(dBm)")?;
                    let level =
                        uwb_localize::math::median(&mut rx).ok_or_else(|| DataError::Format {
                            file,
                            line: 2,
                            reason: "no usable RSSI(dBm) values".into(),
                        })?;
                    Ok((d, level, None))
                })
                .collect()
        })
        .collect()
}

/// Per height, the simulated files' median RX level and share of exchanges received, over the
/// site's open ground with `channel`: `seeds` device sets, [`EXCHANGES_PER_FILE`] exchanges each.
fn simulated(channel: ChannelConfig, seeds: u64) -> Result<Vec<Levels>, DataError> {
    let scenario = hanyang::outdoor(channel)?;
    let placements: Vec<hanyang::Placement> = HEIGHTS_M
        .iter()
        .flat_map(|&h| distances_m().map(move |d| (h, d, EXCHANGES_PER_FILE)))
        .collect();
    let mut levels = vec![Vec::new(); placements.len()];
    hanyang::exchanges(&scenario, seeds, 2, &placements, &mut |_, k, o| {
        levels[k].extend(o.levels.map(|l| l.rx_dbm));
    })?;
    let attempted = (seeds as usize * EXCHANGES_PER_FILE) as f64;
    Ok(levels
        .chunks_mut(distances_m().count())
        .map(|height| {
            height
                .iter_mut()
                .zip(distances_m())
                .map(|(rx, d)| {
                    let received = rx.len() as f64 / attempted;
                    let level = uwb_localize::math::median(rx).unwrap_or(f64::NAN);
                    (d, level, Some(received))
                })
                .collect()
        })
        .collect())
}

/// The two-ray nulls 2·h·h_t/(nλ) of an anchor `h` high within the files' distances that the files
/// can tell apart (at least [`RESOLVED_FILES`] files from the next null out), m, nearest first.
pub fn resolved_nulls(h: f64, wavelength_m: f64) -> Vec<f64> {
    let (first, last) = (
        f64::from(distances_m().min().unwrap_or(0)),
        f64::from(distances_m().max().unwrap_or(0)),
    );
    let apart = f64::from(RESOLVED_FILES * FILE_STEP_M);
    let null = |n: u32| 2.0 * h * TAG_HEIGHT_M / (f64::from(n) * wavelength_m);
    let mut nulls: Vec<f64> = (1..)
        .take_while(|&n| null(n) >= first && (n == 1 || null(n - 1) - null(n) >= apart))
        .map(null)
        .filter(|&d| d <= last)
        .collect();
    nulls.reverse();
    nulls
}

/// The dips of the Hanyang static LOS files under `data_dir` and of `seeds` simulated device sets
/// (the CIR on, over the site's open ground), per anchor height, with the two-ray nulls at the
/// simulated channel's wavelength.
pub fn compare(data_dir: &Path, seeds: u64) -> Result<Vec<HeightDips>, DataError> {
    let channel = hanyang::site_cir_channel();
    let wavelength_m = SPEED_OF_LIGHT / channel.centre_frequency_hz();
    let measured = measured(data_dir)?;
    let simulated = simulated(channel, seeds)?;
    Ok(HEIGHTS_M
        .iter()
        .zip(measured.iter().zip(&simulated))
        .map(|(&h, (m, s))| HeightDips {
            height_m: h,
            measured: dips(m),
            simulated: dips(s),
            nulls_m: resolved_nulls(h, wavelength_m),
        })
        .collect())
}

/// `dips` as a list: each dip's distance, depth and share received, files next to each other with
/// nothing received as one.
fn list(dips: &[Dip]) -> String {
    if dips.is_empty() {
        return "none".to_string();
    }
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < dips.len() {
        let d = dips[i];
        if d.depth_db.is_finite() {
            parts.push(match d.received_share {
                Some(share) => format!(
                    "{} m ({:+.1} dB, {:.0} % received)",
                    d.distance_m,
                    d.depth_db,
                    100.0 * share
                ),
                None => format!("{} m ({:+.1} dB)", d.distance_m, d.depth_db),
            });
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < dips.len()
            && !dips[j + 1].depth_db.is_finite()
            && dips[j + 1].distance_m == dips[j].distance_m + FILE_STEP_M
        {
            j += 1;
        }
        parts.push(if j > i {
            format!(
                "{}–{} m (nothing received)",
                d.distance_m, dips[j].distance_m
            )
        } else {
            format!("{} m (nothing received)", d.distance_m)
        });
        i = j + 1;
    }
    parts.join(", ")
}

/// The dips as a Markdown table.
pub fn markdown(heights: &[HeightDips]) -> String {
    let mut s = String::from(
        "| anchor height | measured dips | simulated dips (CIR) | two-ray nulls 2·h_a·h_t/(nλ) |\n|---|---|---|---|\n",
    );
    for h in heights {
        let nulls: Vec<String> = h.nulls_m.iter().map(|d| format!("{d:.1}")).collect();
        s += &format!(
            "| {:.1} m | {} | {} | {} m |\n",
            h.height_m,
            list(&h.measured),
            list(&h.simulated),
            nulls.join(", ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level falling as −20 log10 d with one file 5 dB down and one 2 dB down: the first is a dip,
    /// the second is not.
    #[test]
    fn a_dip_is_a_file_well_under_its_running_median() {
        let levels: Levels = distances_m()
            .map(|d| {
                let dip = match d {
                    20 => -5.0,
                    40 => -2.0,
                    _ => 0.0,
                };
                (d, -60.0 - 20.0 * f64::from(d).log10() + dip, Some(0.9))
            })
            .collect();
        let found = dips(&levels);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].distance_m, 20);
        // With the dipped file the lowest of the nine, their median is the next file out's level:
        // −5 + 20 log10(22/20) = −4.172 dB.
        assert!(
            (found[0].depth_db - (-5.0 + 20.0 * 1.1f64.log10())).abs() < 1e-9,
            "{found:?}"
        );
        assert_eq!(found[0].received_share, Some(0.9));
    }

    /// Files with nothing received are dips, listed as one run; the files beside them, however low,
    /// are not dips of their own.
    #[test]
    fn files_with_nothing_received_are_one_dip_and_their_neighbours_none() {
        let levels: Levels = distances_m()
            .map(|d| match d {
                42..=46 => (d, f64::NAN, Some(0.0)),
                40 | 48 => (d, -90.0, Some(1.0)),
                _ => (d, -82.0, Some(1.0)),
            })
            .collect();
        let found = dips(&levels);
        let at: Vec<u32> = found.iter().map(|d| d.distance_m).collect();
        assert_eq!(at, [42, 44, 46], "{found:?}");
        assert_eq!(list(&found), "42–46 m (nothing received)");
    }

    /// λ = c / 6.4896 GHz = 46.196 mm: for an anchor at 0.5 m under a tag at 1.0 m the nulls fall at
    /// 1/(nλ) = 21.65, 10.82, 7.21 m, …; the grid of 2 m files resolves the first two (7.21 m lies
    /// within 4 m of 10.82 m).
    #[test]
    fn the_resolved_nulls_are_the_two_ray_formulas() {
        let lambda = 299_792_458.0 / 6.4896e9;
        let nulls = resolved_nulls(0.5, lambda);
        assert_eq!(nulls.len(), 2, "{nulls:?}");
        assert!((nulls[0] - 10.824).abs() < 0.01 && (nulls[1] - 21.647).abs() < 0.01);
    }
}
