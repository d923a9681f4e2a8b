//! The robust penalised least-squares fit of every anchor's table, jointly with the gap curve where
//! one is asked for.

use super::table::{AnchorBias, Cell};
use super::{
    FitOptions, MAX_DISTANCE_NODES, MIN_DISTANCE_SPACING_M, MIN_OUTLIER_THRESHOLD_M, MIN_SAMPLES,
    ROBUST_PASSES,
};
use crate::LocalizeError;
use crate::gap_bias::GapBias;
use crate::math::{Point3, Real, median};

/// The distance nodes for samples at `distances` (sorted): quantiles, merged when too close.
fn distance_nodes(distances: &[Real]) -> Vec<Real> {
    let n = distances.len();
    let mut nodes: Vec<Real> = Vec::with_capacity(MAX_DISTANCE_NODES);
    for q in 0..MAX_DISTANCE_NODES {
        let d = distances[(q * (n - 1)) / (MAX_DISTANCE_NODES - 1)];
        let kept = nodes.len();
        match nodes.last_mut() {
            Some(last) if d - *last < MIN_DISTANCE_SPACING_M => {
                // Keep the farthest distance as the last node, unless that leaves only one.
                if q == MAX_DISTANCE_NODES - 1 && kept > 1 {
                    *last = d;
                }
            }
            _ => nodes.push(d),
        }
    }
    nodes
}

/// A sample of a fit: its table cell, its range less the distance, and its weights on the gap curve's
/// nodes.
type Row = (Cell, Real, [(usize, Real); 2]);

/// One anchor's share of a fit: its distance nodes, its samples, and which are in use.
struct AnchorRows {
    index: usize,
    anchor: Point3,
    distances: Vec<Real>,
    rows: Vec<Row>,
    used: Vec<bool>,
}

impl AnchorRows {
    fn unknowns(&self, k: usize) -> usize {
        k * self.distances.len()
    }

    fn table_bias(&self, c: &nalgebra::DVector<Real>, cell: &Cell, k: usize) -> Real {
        cell.weights()
            .iter()
            .map(|&((j, b), w)| w * c[j * k + b])
            .sum()
    }

    /// The penalised table's normal equations over the samples in use, their coupling to the curve's
    /// unknowns (`curve` of them), and the right-hand side.
    fn system(
        &self,
        k: usize,
        curve: usize,
        smoothing: Real,
    ) -> (
        nalgebra::DMatrix<Real>,
        nalgebra::DMatrix<Real>,
        nalgebra::DVector<Real>,
    ) {
        let unknowns = self.unknowns(k);
        let rows_d = self.distances.len();
        let index_of = |(j, b): (usize, usize)| j * k + b;
        let n_used = self.used.iter().filter(|u| **u).count();
        let mut normal = nalgebra::DMatrix::<Real>::zeros(unknowns, unknowns);
        let mut coupling = nalgebra::DMatrix::<Real>::zeros(unknowns, curve);
        let mut rhs = nalgebra::DVector::<Real>::zeros(unknowns);
        for ((cell, y, g), _) in self.rows.iter().zip(&self.used).filter(|(_, u)| **u) {
            let w = cell.weights();
            for &(a, wa) in &w {
                rhs[index_of(a)] += wa * y;
                for &(b, wb) in &w {
                    normal[(index_of(a), index_of(b))] += wa * wb;
                }
                for &(c, wc) in g {
                    if c > 0 && wc != 0.0 {
                        coupling[(index_of(a), c - 1)] += wa * wc;
                    }
                }
            }
        }
        // Roughness: λ Σ (second differences)², around each ring and along each distance column, λ
        // scaled to a node's share of the data.
        let lambda = smoothing * n_used as Real / unknowns as Real;
        let mut penalise = |idx: [usize; 3], coef: [Real; 3]| {
            for a in 0..3 {
                for b in 0..3 {
                    normal[(idx[a], idx[b])] += lambda * coef[a] * coef[b];
                }
            }
        };
        for j in 0..rows_d {
            for b in 0..k {
                penalise(
                    [
                        index_of((j, (b + k - 1) % k)),
                        index_of((j, b)),
                        index_of((j, (b + 1) % k)),
                    ],
                    [1.0, -2.0, 1.0],
                );
            }
        }
        // Along distance the nodes are unevenly spaced: the divided second difference, scaled to
        // (1, −2, 1) for even spacing, so a bias linear in distance costs nothing.
        let distances = &self.distances;
        for j in 1..rows_d.saturating_sub(1) {
            let (h1, h2) = (
                distances[j] - distances[j - 1],
                distances[j + 1] - distances[j],
            );
            let m = 0.5 * (h1 + h2);
            for b in 0..k {
                penalise(
                    [index_of((j - 1, b)), index_of((j, b)), index_of((j + 1, b))],
                    [h2 / m, -(h1 + h2) / m, h1 / m],
                );
            }
        }
        // A faint pull towards zero keeps a column with neither samples nor neighbours determined.
        for i in 0..unknowns {
            normal[(i, i)] += 1e-9 * lambda.max(1.0);
        }
        (normal, coupling, rhs)
    }
}

/// The curve's value at a sample of weights `g` (node 0 held at 0).
fn curve_at(v: &[Real], g: &[(usize, Real); 2]) -> Real {
    g.iter()
        .filter(|(c, _)| *c > 0)
        .map(|&(c, w)| w * v[c - 1])
        .sum()
}

/// Solves the penalised fit of every anchor's table over its samples (true tag position, range less
/// the level's bias, RX − FP gap where known), robustly; with `gap_nodes`, jointly with the curve of
/// the excess against the gap on those nodes, shared by the anchors (its values returned, 0 at the
/// first node). The joint system couples the tables only through the curve, so it is solved by the
/// curve's Schur complement: each table's own factorisation, then the few curve unknowns.
pub(super) fn fit_tables(
    anchors: &[Point3],
    samples: &[Vec<(Point3, Real, Option<Real>)>],
    options: &FitOptions,
    gap_nodes: Option<&[Real]>,
) -> Result<(Vec<AnchorBias>, Option<Vec<Real>>), LocalizeError> {
    let k = options.nodes;
    let curve = gap_nodes.map_or(0, |n| n.len() - 1);
    let mut fits = Vec::with_capacity(anchors.len());
    for (index, (anchor, own)) in anchors.iter().zip(samples).enumerate() {
        if own.len() < MIN_SAMPLES {
            return Err(too_few(index, own.len()));
        }
        let mut sorted: Vec<Real> = own.iter().map(|(t, _, _)| (t - anchor).norm()).collect();
        sorted.sort_by(Real::total_cmp);
        let distances = distance_nodes(&sorted);
        let rows = own
            .iter()
            .map(|(tag, range, gap)| {
                let (dx, dy) = (tag.x - anchor.x, tag.y - anchor.y);
                let d = (tag - anchor).norm();
                let g = match (gap_nodes, gap) {
                    (Some(nodes), Some(gap)) => GapBias::weights(nodes, *gap),
                    _ => [(0, 0.0), (0, 0.0)],
                };
                (Cell::at(dy.atan2(dx), d, k, &distances), range - d, g)
            })
            .collect::<Vec<_>>();
        fits.push(AnchorRows {
            index,
            anchor: *anchor,
            distances,
            used: vec![true; rows.len()],
            rows,
        });
    }
    let mut tables: Vec<nalgebra::DVector<Real>> = Vec::new();
    let mut values = vec![0.0; curve];
    for pass in 0..ROBUST_PASSES {
        tables.clear();
        let mut schur = nalgebra::DMatrix::<Real>::zeros(curve, curve);
        let mut reduced = nalgebra::DVector::<Real>::zeros(curve);
        let mut solved = Vec::with_capacity(fits.len());
        let mut curve_used = 0usize;
        for f in &fits {
            let n_used = f.used.iter().filter(|u| **u).count();
            if n_used < MIN_SAMPLES {
                return Err(too_few(f.index, n_used));
            }
            let (normal, coupling, rhs) = f.system(k, curve, options.smoothing);
            let chol = normal.cholesky().ok_or_else(|| {
                LocalizeError::invalid(
                    "range samples",
                    format!("anchor {}: the fit is singular", f.index),
                )
            })?;
            let table_rhs = chol.solve(&rhs);
            if curve > 0 {
                let table_coupling = chol.solve(&coupling);
                schur -= coupling.transpose() * &table_coupling;
                reduced -= coupling.transpose() * &table_rhs;
                for ((_, y, g), _) in f.rows.iter().zip(&f.used).filter(|(_, u)| **u) {
                    for &(a, wa) in g {
                        if a == 0 || wa == 0.0 {
                            continue;
                        }
                        reduced[a - 1] += wa * y;
                        for &(b, wb) in g {
                            if b > 0 {
                                schur[(a - 1, b - 1)] += wa * wb;
                            }
                        }
                    }
                    curve_used += usize::from(g.iter().any(|(c, w)| *c > 0 && *w != 0.0));
                }
                solved.push((table_rhs, Some(table_coupling)));
            } else {
                solved.push((table_rhs, None));
            }
        }
        if curve > 0 {
            // The curve's roughness, as the tables': second differences over its nodes, the first
            // held at 0.
            let lambda = options.smoothing * curve_used.max(1) as Real / (curve + 1) as Real;
            for j in 1..curve {
                let idx = [j - 1, j, j + 1];
                let coef = [1.0, -2.0, 1.0];
                for a in 0..3 {
                    for b in 0..3 {
                        if idx[a] > 0 && idx[b] > 0 {
                            schur[(idx[a] - 1, idx[b] - 1)] += lambda * coef[a] * coef[b];
                        }
                    }
                }
            }
            for i in 0..curve {
                schur[(i, i)] += 1e-9 * lambda.max(1.0);
            }
            let v = schur.cholesky().map(|c| c.solve(&reduced)).ok_or_else(|| {
                LocalizeError::invalid("range samples", "the gap curve's fit is singular")
            })?;
            values = v.iter().copied().collect();
        }
        let v = nalgebra::DVector::from_column_slice(&values);
        for (table_rhs, table_coupling) in solved {
            tables.push(match table_coupling {
                Some(c) => table_rhs - c * &v,
                None => table_rhs,
            });
        }
        if pass + 1 == ROBUST_PASSES {
            break;
        }
        // Outliers against the current fit, per anchor, from the samples used so far.
        for (f, t) in fits.iter_mut().zip(&tables) {
            let residuals: Vec<Real> = f
                .rows
                .iter()
                .map(|(cell, y, g)| y - f.table_bias(t, cell, k) - curve_at(&values, g))
                .collect();
            let mut inliers: Vec<Real> = residuals
                .iter()
                .zip(&f.used)
                .filter(|(_, u)| **u)
                .map(|(r, _)| *r)
                .collect();
            let centre = median(&mut inliers).unwrap_or(0.0);
            let mut deviations: Vec<Real> = inliers.iter().map(|r| (r - centre).abs()).collect();
            let sd = 1.4826 * median(&mut deviations).unwrap_or(0.0);
            let threshold = (options.outlier_sigma * sd).max(MIN_OUTLIER_THRESHOLD_M);
            for (u, r) in f.used.iter_mut().zip(&residuals) {
                *u = (r - centre).abs() <= threshold;
            }
        }
    }
    let biases = fits
        .iter()
        .zip(&tables)
        .map(|(f, t)| {
            let (mut raw, mut residual, mut n) = (0.0, 0.0, 0usize);
            for ((cell, y, g), u) in f.rows.iter().zip(&f.used) {
                if *u {
                    let left = y - f.table_bias(t, cell, k) - curve_at(&values, g);
                    raw += y * y;
                    residual += left * left;
                    n += 1;
                }
            }
            let rows_d = f.distances.len();
            AnchorBias {
                position: [f.anchor.x, f.anchor.y, f.anchor.z],
                distances_m: f.distances.clone(),
                nodes_m: (0..rows_d)
                    .map(|j| (0..k).map(|b| t[j * k + b]).collect())
                    .collect(),
                samples: n,
                rejected: f.rows.len() - n,
                raw_rms_m: (raw / n as Real).sqrt(),
                residual_rms_m: (residual / n as Real).sqrt(),
            }
        })
        .collect();
    Ok((biases, gap_nodes.map(|_| values)))
}

fn too_few(index: usize, n: usize) -> LocalizeError {
    LocalizeError::invalid(
        "range samples",
        format!("anchor {index} has {n} usable samples, at least {MIN_SAMPLES} are needed"),
    )
}
