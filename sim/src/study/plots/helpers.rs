//! Pure helpers of the plots: ECDFs, quantiles, thinning, axis steps and ranges, number formats.

use super::*;

/// Empirical CDF of the finite values: the distinct values in increasing order, each with the
/// fraction of values ≤ it. Non-finite values are skipped (they count neither in nor against).
pub(super) fn ecdf(values: &[f64]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as f64;
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (i, &v) in sorted.iter().enumerate() {
        let y = (i + 1) as f64 / n;
        match out.last_mut() {
            // -0.0 and 0.0 are one value here.
            Some(last) if last.0 == v => last.1 = y,
            _ => out.push((v, y)),
        }
    }
    out
}

/// Quantile `q` (0..=1) of sorted finite values by linear interpolation between order statistics
/// (R's type 7); `None` when there are none.
pub(super) fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let h = q.clamp(0.0, 1.0) * last as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(last);
    let (a, b) = (sorted[lo], sorted[hi]);
    Some(a + (h - lo as f64) * (b - a))
}

pub(super) fn finite_sorted(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v
}

pub(super) fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// At most `max` of `items`, evenly spaced, always keeping the first and the last.
pub(super) fn thin<T: Copy>(items: &[T], max: usize) -> Vec<T> {
    if items.len() <= max || max < 2 {
        return items.to_vec();
    }
    let last = items.len() - 1;
    (0..max)
        .map(|k| items[(k * last + (max - 1) / 2) / (max - 1)])
        .collect()
}

/// The smallest step of the 1-2-2.5-5 series (times a power of ten) that is at least `raw`.
pub(super) fn nice_step(raw: f64) -> f64 {
    if !(raw > 0.0) || !raw.is_finite() {
        return 0.5;
    }
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .find(|s| *s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

/// Distance bin width: the nice step that cuts `[lo, hi]` into at most 25 bins, 0.5 m for a single
/// distance, never below 1 mm.
pub(super) fn bin_width(lo: f64, hi: f64) -> f64 {
    let range = hi - lo;
    if !(range > 0.0) || !range.is_finite() {
        return 0.5;
    }
    nice_step(range / 25.0).max(1e-3)
}

/// Axes end within ±this (a distance or error in metres never comes near it): spans, padding and
/// pixel positions stay finite and within plotters' `i32` pixels whatever the data.
pub(super) const AXIS_LIMIT: f64 = 1e12;

/// `v` within ±[`AXIS_LIMIT`].
pub(super) fn limited(v: f64) -> f64 {
    v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
}

/// A plottable `[lo, hi]`: finite, within ±[`AXIS_LIMIT`], `lo < hi`, padded by `pad` of its span (a
/// single value gets a span of its own).
pub(super) fn axis_range(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = if lo.is_finite() && hi.is_finite() && lo <= hi {
        (limited(lo), limited(hi))
    } else {
        (0.0, 1.0)
    };
    if hi - lo <= 1e-9 * lo.abs().max(hi.abs()).max(1.0) {
        let half = (lo.abs() * 0.1).max(0.5);
        lo -= half;
        hi += half;
    }
    let span = hi - lo;
    (lo - pad * span, hi + pad * span)
}

/// `p` moved onto the nearest edge of the axes when it lies outside them. The figures choose their
/// axes to hold their data, so this only acts on values beyond [`AXIS_LIMIT`] (plotters would overflow
/// its pixel arithmetic on them) and on the ECDF's far left.
pub(super) fn clamp_point((px, py): (f64, f64), x: (f64, f64), y: (f64, f64)) -> (f64, f64) {
    (px.clamp(x.0, x.1), py.clamp(y.0, y.1))
}

pub(super) fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

pub(super) fn fmt_m(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// `stem` with `.ext` appended (not replacing an extension: a stem may contain dots).
pub(super) fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}
