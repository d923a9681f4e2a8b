//! The shortest path from one point to another bending once on each of a chain of edges in turn:
//! each bend slides on its edge segment. The length is a convex function of where the bends sit on
//! their edges, so a projected Newton method (a tridiagonal Hessian: each bend couples only to its
//! neighbours) finds it in a few steps; where the Newton step is undefined (two bends meeting, a leg
//! along an edge) or fails to shorten the path, coordinate descent takes over: each bend in turn
//! moves to the point of its edge nearest the straight line between its neighbours unfolded about
//! the edge, which always shortens the path but converges only linearly where bends crowd on edges a
//! few centimetres apart.

use nalgebra::{Point3, Vector3};

/// A bend lies on the segment `[from, to]` of an obstacle's edge.
pub(crate) type Edge = [Point3<f64>; 2];

/// Newton steps at most before coordinate descent takes over.
const MAX_NEWTON_STEPS: usize = 12;

/// Halvings of a Newton step at most before it counts as failed.
const MAX_HALVINGS: usize = 20;

/// Coordinate-descent sweeps at most. Each moves every bend to its best place between its neighbours;
/// where that converges slowly the length hardly changes as the bends slide together, so stopping
/// early costs micrometres of length.
const MAX_SWEEPS: usize = 16;

/// The search stops once no bend moves farther than this in a step or a sweep, m.
const TOLERANCE_M: f64 = 1e-7;

/// Most bends the Newton step takes (its scratch lives on the stack); longer chains descend by
/// coordinates.
const MAX_NEWTON_BENDS: usize = 8;

/// Legs shorter than this, m, make the Newton step undefined (the Hessian grows as 1/length).
const SHORTEST_LEG_M: f64 = 1e-9;

/// [`shortest_into`] from `start`, as a new polyline.
#[cfg(test)]
pub(crate) fn shortest(
    a: &Point3<f64>,
    b: &Point3<f64>,
    edges: &[Edge],
    start: Vec<Point3<f64>>,
) -> Vec<Point3<f64>> {
    let (mut bends, mut out) = (start, Vec::new());
    shortest_into(a, b, edges, &mut bends, &mut out);
    out
}

/// The shortest path from `a` to `b` bending once on each of `edges` in turn, started from the
/// bends `bends` (one per edge, on it; left at the shortest path's): into `out`, `a`, the bends, `b`,
/// without repeated points.
pub(crate) fn shortest_into(
    a: &Point3<f64>,
    b: &Point3<f64>,
    edges: &[Edge],
    bends: &mut [Point3<f64>],
    out: &mut Vec<Point3<f64>>,
) {
    // A path already at its shortest (around upright sides the start is) costs one sweep.
    if sweep(a, b, edges, bends) >= TOLERANCE_M
        && !(bends.len() <= MAX_NEWTON_BENDS && newton(a, b, edges, bends))
    {
        coordinate_descent(a, b, edges, bends);
    }
    polyline_into(a, b, bends.iter().copied(), out);
}

/// `a`, the bends, `b`, without repeated points, into `points` (cleared first).
pub(crate) fn polyline_into(
    a: &Point3<f64>,
    b: &Point3<f64>,
    bends: impl IntoIterator<Item = Point3<f64>>,
    points: &mut Vec<Point3<f64>>,
) {
    points.clear();
    points.push(*a);
    for p in bends.into_iter().chain([*b]) {
        if (p - points[points.len() - 1]).norm() > 1e-9 {
            points.push(p);
        }
    }
}

/// Length of `a`, the bends, `b`, m.
fn length(a: &Point3<f64>, b: &Point3<f64>, bends: &[Point3<f64>]) -> f64 {
    let mut from = *a;
    let mut total = 0.0;
    for p in bends.iter().chain([b]) {
        total += (p - from).norm();
        from = *p;
    }
    total
}

/// An edge's origin, unit direction and length (`None` for a point).
fn frame(edge: &Edge) -> Option<(Point3<f64>, Vector3<f64>, f64)> {
    let run = edge[1] - edge[0];
    let length = run.norm();
    (length >= 1e-12).then(|| (edge[0], run / length, length))
}

/// Projected Newton on the bends' places along their edges, from `bends`. Returns true if it
/// converged (`bends` then hold the shortest path's), false if coordinate descent should go on from
/// `bends` (which then hold a path no longer than the one they started as).
fn newton(a: &Point3<f64>, b: &Point3<f64>, edges: &[Edge], bends: &mut [Point3<f64>]) -> bool {
    const N: usize = MAX_NEWTON_BENDS;
    let n = bends.len();
    let mut frames = [None; N];
    for (f, e) in frames.iter_mut().zip(edges) {
        *f = frame(e);
    }
    let frames = &frames[..n];
    // Each bend's place along its edge, m from its origin (fixed bends: those on point edges).
    let mut s = [0.0; N];
    for ((si, p), f) in s.iter_mut().zip(bends.iter()).zip(frames) {
        *si = f.map_or(0.0, |(o, u, l)| (p - o).dot(&u).clamp(0.0, l));
    }
    let s = &mut s[..n];
    let place = |s: &[f64], bends: &mut [Point3<f64>]| {
        for ((p, f), &si) in bends.iter_mut().zip(frames).zip(s) {
            if let Some((o, u, _)) = f {
                *p = o + u * si;
            }
        }
    };
    place(s, bends);
    let mut current = length(a, b, bends);
    let (mut g, mut diag, mut off, mut step) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    let mut held = [false; N];
    let mut trial = [Point3::origin(); N];
    let trial = &mut trial[..n];
    trial.copy_from_slice(bends);
    let mut trial_s = [0.0; N];
    for _ in 0..MAX_NEWTON_STEPS {
        // Legs k = 0..=n: leg k ends at bend k (or b), starts at bend k − 1 (or a).
        let point = |k: usize, bends: &[Point3<f64>]| -> Point3<f64> {
            if k == 0 {
                *a
            } else if k > n {
                *b
            } else {
                bends[k - 1]
            }
        };
        let mut legs = [(Vector3::zeros(), 0.0); N + 1];
        for (k, leg) in legs.iter_mut().enumerate().take(n + 1) {
            let d = point(k + 1, bends) - point(k, bends);
            let l = d.norm();
            if l < SHORTEST_LEG_M {
                return false;
            }
            *leg = (d / l, l);
        }
        // Bend i ends leg i and starts leg i + 1. With M_k = (I − e_k e_kᵀ) / l_k:
        // gradient g_i = u_i·(e_i − e_{i+1}), Hessian H_ii = u_iᵀ(M_i + M_{i+1})u_i,
        // H_{i,i+1} = −u_iᵀ M_{i+1} u_{i+1}.
        let m_dot = |k: usize, x: &Vector3<f64>, y: &Vector3<f64>| {
            let (e, l) = legs[k];
            (x.dot(y) - x.dot(&e) * y.dot(&e)) / l
        };
        for i in 0..n {
            held[i] = match frames[i] {
                None => true,
                Some((_, u, l)) => {
                    g[i] = u.dot(&(legs[i].0 - legs[i + 1].0));
                    // A bend pushed against an end of its edge stays there this step.
                    (s[i] <= 0.0 && g[i] > 0.0) || (s[i] >= l && g[i] < 0.0)
                }
            };
        }
        for i in 0..n {
            diag[i] = 0.0;
            off[i] = 0.0;
            let Some((_, u, _)) = frames[i].filter(|_| !held[i]) else {
                g[i] = 0.0;
                continue;
            };
            diag[i] = m_dot(i, &u, &u) + m_dot(i + 1, &u, &u);
            if let Some(Some((_, v, _))) = frames.get(i + 1).filter(|_| !held[i + 1]) {
                off[i] = -m_dot(i + 1, &u, v);
            }
        }
        // Solve H δ = −g over the free bends (Thomas algorithm; held and fixed bends have a zero
        // row, so δ = 0 there).
        if !solve_tridiagonal(&diag[..n], &off[..n], &g[..n], &mut step[..n]) {
            return false;
        }
        // Shorten along the step, halving it until the path is no longer.
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            let mut moved = 0.0_f64;
            for i in 0..n {
                trial_s[i] = match frames[i] {
                    Some((_, _, l)) => (s[i] - scale * step[i]).clamp(0.0, l),
                    None => s[i],
                };
                moved = moved.max((trial_s[i] - s[i]).abs());
            }
            place(&trial_s[..n], trial);
            let len = length(a, b, trial);
            if len <= current {
                accepted = Some((len, moved));
                break;
            }
            scale *= 0.5;
        }
        let Some((len, moved)) = accepted else {
            return false;
        };
        s.copy_from_slice(&trial_s[..n]);
        bends.copy_from_slice(trial);
        current = len;
        if moved < TOLERANCE_M {
            return true;
        }
    }
    false
}

/// Solves the symmetric tridiagonal system with diagonal `diag` and off-diagonal `off` (`off[i]`
/// couples rows i and i + 1) for `rhs` into `x`; rows with a zero diagonal and zero right-hand side
/// are decoupled and get 0. False if a pivot is not positive (the Hessian of a convex length is
/// positive semi-definite; a zero pivot means a flat direction Newton cannot step along).
fn solve_tridiagonal(diag: &[f64], off: &[f64], rhs: &[f64], x: &mut [f64]) -> bool {
    let n = diag.len();
    let (mut c, mut d) = ([0.0; MAX_NEWTON_BENDS], [0.0; MAX_NEWTON_BENDS]);
    for i in 0..n {
        let below = if i > 0 { off[i - 1] } else { 0.0 };
        if diag[i] == 0.0 && rhs[i] == 0.0 && below == 0.0 && off[i] == 0.0 {
            c[i] = 0.0;
            d[i] = 0.0;
            continue;
        }
        let pivot = diag[i] - if i > 0 { below * c[i - 1] } else { 0.0 };
        if !(pivot > 1e-15) {
            return false;
        }
        c[i] = off[i] / pivot;
        d[i] = (rhs[i] - if i > 0 { below * d[i - 1] } else { 0.0 }) / pivot;
    }
    for i in (0..n).rev() {
        x[i] = d[i] - if i + 1 < n { c[i] * x[i + 1] } else { 0.0 };
    }
    true
}

/// Coordinate descent from `bends`: each bend in turn moves to the point of its edge nearest the
/// straight line between its neighbours unfolded about the edge, until none moves.
fn coordinate_descent(a: &Point3<f64>, b: &Point3<f64>, edges: &[Edge], bends: &mut [Point3<f64>]) {
    for _ in 0..MAX_SWEEPS {
        if sweep(a, b, edges, bends) < TOLERANCE_M {
            break;
        }
    }
}

/// One sweep of coordinate descent; how far the farthest bend moved, m.
fn sweep(a: &Point3<f64>, b: &Point3<f64>, edges: &[Edge], bends: &mut [Point3<f64>]) -> f64 {
    let mut moved = 0.0_f64;
    for i in 0..bends.len() {
        let prev = if i == 0 { *a } else { bends[i - 1] };
        let next = bends.get(i + 1).copied().unwrap_or(*b);
        let Some((o, u, length)) = frame(&edges[i]) else {
            continue;
        };
        let (s1, s2) = ((prev - o).dot(&u), (next - o).dot(&u));
        let (d1, d2) = (((prev - o) - u * s1).norm(), ((next - o) - u * s2).norm());
        let s = if d1 + d2 < 1e-15 {
            (s1 + s2) / 2.0
        } else {
            s1 + (s2 - s1) * d1 / (d1 + d2)
        };
        let p = o + u * s.clamp(0.0, length);
        moved = moved.max((p - bends[i]).norm());
        bends[i] = p;
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn total(points: &[Point3<f64>]) -> f64 {
        points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    #[test]
    fn two_parallel_edges_unfold_into_a_straight_line() {
        // Edges along y at x = 2 and x = 2.05 (a rack's frame, 5 cm apart), both at z = 1.5;
        // ends below them: unfolded about the edges the path is straight, and its length is
        // √((d_a + 0.05 + d_b)² + Δy²), d the ends' distances to their edge lines.
        let edges = [
            [Point3::new(2.0, -1.0, 1.5), Point3::new(2.0, 1.0, 1.5)],
            [Point3::new(2.05, -1.0, 1.5), Point3::new(2.05, 1.0, 1.5)],
        ];
        let (a, b) = (Point3::new(0.0, -0.4, 1.0), Point3::new(4.0, 0.3, 1.2));
        let d_a = (2.0f64.powi(2) + 0.5f64.powi(2)).sqrt();
        let d_b = (1.95f64.powi(2) + 0.3f64.powi(2)).sqrt();
        let expected = ((d_a + 0.05 + d_b).powi(2) + 0.7f64.powi(2)).sqrt();
        let start = vec![Point3::new(2.0, -0.9, 1.5), Point3::new(2.05, 0.9, 1.5)];
        let path = shortest(&a, &b, &edges, start);
        assert!(
            (total(&path) - expected).abs() < 1e-10,
            "{} vs {expected}",
            total(&path)
        );
    }

    proptest! {
        #![proptest_config(crate::proptest_config::seeded(256))]
        /// On random chains of one to four edges, the path found is no longer than what thousands
        /// of coordinate-descent sweeps reach from the same start (the length is convex, so both
        /// approach the one minimum), its bends lie on their edges, and it is no shorter than the
        /// straight line.
        #[test]
        fn newton_reaches_the_minimum_coordinate_descent_approaches(
            edges in prop::collection::vec(
                (0.5..5.0f64, -1.0..1.0f64, 0.0..2.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, 0.0..2.0f64),
                1..5,
            ),
            start_at in prop::collection::vec(0.0..1.0f64, 4),
            ya in -1.0..1.0f64, za in 0.0..2.0f64, yb in -1.0..1.0f64, zb in 0.0..2.0f64,
        ) {
            let mut edges: Vec<Edge> = edges
                .iter()
                .map(|&(x, y, z, dx, dy, dz, len)| {
                    let o = Point3::new(x, y, z);
                    let d = Vector3::new(dx, dy, dz);
                    let d = if d.norm() < 1e-3 { Vector3::z() } else { d.normalize() };
                    [o, o + d * len]
                })
                .collect();
            edges.sort_by(|p, q| p[0].x.total_cmp(&q[0].x));
            let (a, b) = (Point3::new(0.0, ya, za), Point3::new(6.0, yb, zb));
            let start: Vec<Point3<f64>> = edges
                .iter()
                .zip(&start_at)
                .map(|(e, &t)| e[0] + (e[1] - e[0]) * t)
                .collect();
            let found = shortest(&a, &b, &edges, start.clone());
            let mut reference = start;
            for _ in 0..300 {
                coordinate_descent(&a, &b, &edges, &mut reference);
            }
            let mut points = Vec::new();
            polyline_into(&a, &b, reference, &mut points);
            let reference = points;
            prop_assert!(total(&found) <= total(&reference) + 1e-9,
                "{} > {}", total(&found), total(&reference));
            prop_assert!(total(&found) >= (b - a).norm() - 1e-12);
            for p in &found[1..found.len() - 1] {
                let on_edge = edges.iter().any(|e| {
                    let run = e[1] - e[0];
                    let t = if run.norm_squared() > 0.0 {
                        ((p - e[0]).dot(&run) / run.norm_squared()).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    (e[0] + run * t - p).norm() < 1e-9
                });
                prop_assert!(on_edge, "{p:?} is on no edge");
            }
        }
    }
}
