//! Paths from one point to another around opaque obstacles, bending at their edges (the geometry of
//! diffraction; its loss is the channel's). Each is a taut string: around either side of the
//! obstacles' footprints, or over or under their section in the vertical plane through both points;
//! then shortened to the shortest path through the same edges, each bend sliding along its edge.
//!
//! Around the sides the bends slide on the footprint's vertical edges, so for obstacles standing
//! upright (boxes turned about z, upright cylinders) the result is the shortest path around them; over
//! the top the bends slide on the edges the vertical plane cuts, which makes it the shortest path
//! over a box's top edges whatever the angle it crosses them at.

use nalgebra::{Point2, Point3};

use super::edge_shortening::{Edge, polyline_into, shortest_into};
use super::outline::Outline;
use super::planar_hull::{convex_hull_into, cross};
use super::{ObjectId, World, isometry};

/// A path under an obstacle must pass at least this far above the floor, m.
const FLOOR_CLEARANCE_M: f64 = 0.01;

/// A path around obstacles, as points: the start, the bends, the end.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct EdgePath {
    /// The shortest path through the taut string's edges. Its bends may slide off the footprint or
    /// out of the vertical plane, so a leg between bends on different obstacles can cut a corner of
    /// a third one of the set: the caller checks.
    pub shortest: Vec<Point3<f64>>,
    /// The taut string as found: around the footprints (heights interpolated) or in the vertical
    /// plane over the sections. It never enters an obstacle of the set.
    pub taut: Vec<Point3<f64>>,
}

/// The paths [`World::edge_paths`] found, and the space it works in, kept from one call to the next
/// so that, once warm, a search around static obstacles allocates nothing. Between calls it holds
/// only the last call's paths and spare capacity.
#[derive(Debug, Clone, Default)]
pub(crate) struct EdgePaths {
    paths: Vec<EdgePath>,
    found: usize,
    scratch: Scratch,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Moving obstacles' outlines, placed at their poses.
    placed: Vec<Outline>,
    /// The points the hull is taken of, in the plane searched, and the edge each stands for.
    flat: Vec<Point2<f64>>,
    edges: Vec<Edge>,
    order: Vec<usize>,
    hull: Vec<usize>,
    chain: Vec<usize>,
    chain_edges: Vec<Edge>,
    lengths: Vec<f64>,
    bends: Vec<Point3<f64>>,
}

impl EdgePaths {
    /// The paths of the last call.
    pub fn as_slice(&self) -> &[EdgePath] {
        &self.paths[..self.found]
    }

    /// Adds the path from `a` to `b` through the scratch's `chain_edges`, started from its `bends`:
    /// its taut string as started and its shortened form.
    fn push(&mut self, a: &Point3<f64>, b: &Point3<f64>) {
        if self.found == self.paths.len() {
            self.paths.push(EdgePath::default());
        }
        let path = &mut self.paths[self.found];
        self.found += 1;
        let s = &mut self.scratch;
        polyline_into(a, b, s.bends.iter().copied(), &mut path.taut);
        shortest_into(a, b, &s.chain_edges, &mut s.bends, &mut path.shortest);
    }
}

impl World {
    /// The paths from `a` to `b` around the opaque objects `objects` (those with an outline), each as
    /// its points: `a`, the bends, `b`; `out` holds them ([`EdgePaths::as_slice`]) until the next
    /// call. Whether a path is clear of anything else is the caller's to trace.
    pub(crate) fn edge_paths(
        &self,
        objects: &[ObjectId],
        a: &Point3<f64>,
        b: &Point3<f64>,
        out: &mut EdgePaths,
    ) {
        out.found = 0;
        out.scratch.placed.clear();
        let mut any = false;
        for outline in objects.iter().filter_map(|&o| self.outline(o)) {
            any = true;
            if let Some(m) = outline.mover {
                let placed = outline.placed(&isometry(&self.movers[m].pose));
                out.scratch.placed.push(placed);
            }
        }
        if !any {
            return;
        }
        let placed = std::mem::take(&mut out.scratch.placed);
        let outlines = self.outlines_of(objects, &placed);
        around_sides(outlines.clone(), a, b, out);
        over_and_under(outlines, a, b, out);
        out.scratch.placed = placed;
    }

    /// Object `object`'s outline, as built (a moving one about its own pose), if it has one.
    fn outline(&self, object: ObjectId) -> Option<&Outline> {
        self.outlines.get(object as usize)?.as_ref()
    }

    /// The outlines of `objects` that have one, moving ones as `placed` holds them: placed in the
    /// same order, by the same [`World::outline`] filter.
    fn outlines_of<'w>(
        &'w self,
        objects: &'w [ObjectId],
        placed: &'w [Outline],
    ) -> impl Iterator<Item = &'w Outline> + Clone + 'w {
        let mut moving = placed.iter();
        objects.iter().filter_map(move |&o| {
            let outline = self.outline(o)?;
            match outline.mover {
                None => Some(outline),
                Some(_) => moving.next(),
            }
        })
    }
}

impl World {
    /// How deep `p` lies inside object `object`'s collider, m (0 outside, on its surface, or for an
    /// object without an outline).
    pub(crate) fn depth_inside(&self, object: ObjectId, p: &Point3<f64>) -> f64 {
        let Some(Some(o)) = self.outlines.get(object as usize) else {
            return 0.0;
        };
        match o.mover {
            None => o.depth_m(p),
            Some(m) => o.depth_m(&isometry(&self.movers[m].pose).inverse_transform_point(p)),
        }
    }
}

/// The two paths around the sides of the footprints.
fn around_sides<'o>(
    outlines: impl Iterator<Item = &'o Outline>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    out: &mut EdgePaths,
) {
    let s = &mut out.scratch;
    s.flat.clear();
    s.edges.clear();
    s.flat.extend([a.xy(), b.xy()]);
    s.edges.extend([[*a, *a], [*b, *b]]);
    for c in outlines.flat_map(|o| &o.footprint) {
        s.flat.push(c.xy);
        s.edges.push([
            Point3::new(c.xy.x, c.xy.y, c.z[0]),
            Point3::new(c.xy.x, c.xy.y, c.z[1]),
        ]);
    }
    convex_hull_into(&s.flat, &mut s.order, &mut s.hull);
    for side in [Side::Forward, Side::Back] {
        let s = &mut out.scratch;
        if !chain(&s.hull, side, &mut s.chain) {
            continue;
        }
        s.chain_edges.clear();
        s.chain_edges.extend(s.chain.iter().map(|&i| s.edges[i]));
        // Start from the straight line on the unrolled wall, heights clamped to each edge.
        let mut along = (a.xy() - s.flat[s.chain[0]]).norm();
        s.lengths.clear();
        for w in s.chain.windows(2) {
            s.lengths.push(along);
            along += (s.flat[w[1]] - s.flat[w[0]]).norm();
        }
        s.lengths.push(along);
        let last = *s.chain.last().unwrap_or(&0);
        let total = along + (b.xy() - s.flat[last]).norm();
        s.bends.clear();
        s.bends
            .extend(s.chain_edges.iter().zip(&s.lengths).map(|(e, l)| {
                let z = a.z + (b.z - a.z) * l / total;
                Point3::new(e[0].x, e[0].y, z.clamp(e[0].z, e[1].z))
            }));
        out.push(a, b);
    }
}

/// The paths over and under the obstacles' section in the vertical plane through `a` and `b`.
fn over_and_under<'o>(
    outlines: impl Iterator<Item = &'o Outline>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    out: &mut EdgePaths,
) {
    let run = b.xy() - a.xy();
    let length = run.norm();
    if length < 1e-9 {
        return;
    }
    let along = run / length;
    let normal = nalgebra::Vector2::new(-along.y, along.x);
    let s = &mut out.scratch;
    s.flat.clear();
    s.edges.clear();
    s.flat
        .extend([Point2::new(0.0, a.z), Point2::new(length, b.z)]);
    s.edges.extend([[*a, *a], [*b, *b]]);
    let (flat, edges) = (&mut s.flat, &mut s.edges);
    let mut cut = |p: &Point3<f64>, edge: Edge| {
        flat.push(Point2::new((p.xy() - a.xy()).dot(&along), p.z));
        edges.push(edge);
    };
    for &[p, q] in outlines.flat_map(|o| &o.edges) {
        let (dp, dq) = (
            (p.xy() - a.xy()).dot(&normal),
            (q.xy() - a.xy()).dot(&normal),
        );
        if dp == 0.0 && dq == 0.0 {
            cut(&p, [p, q]);
            cut(&q, [p, q]);
        } else if (dp <= 0.0) != (dq <= 0.0) || dp == 0.0 || dq == 0.0 {
            let x = p + (q - p) * (dp / (dp - dq));
            cut(&x, [p, q]);
        }
    }
    convex_hull_into(&s.flat, &mut s.order, &mut s.hull);
    for side in [Side::Forward, Side::Back] {
        let s = &mut out.scratch;
        if !chain(&s.hull, side, &mut s.chain) {
            continue;
        }
        let under = cross(&s.flat[0], &s.flat[1], &s.flat[s.chain[0]]) < 0.0;
        if under && s.chain.iter().any(|&i| s.flat[i].y < FLOOR_CLEARANCE_M) {
            continue;
        }
        s.chain_edges.clear();
        s.chain_edges.extend(s.chain.iter().map(|&i| s.edges[i]));
        s.bends.clear();
        s.bends.extend(s.chain.iter().map(|&i| {
            let f = s.flat[i];
            Point3::new(a.x + along.x * f.x, a.y + along.y * f.x, f.y)
        }));
        out.push(a, b);
    }
}

/// Which way round the hull a chain runs from point 0 to point 1.
#[derive(Debug, Clone, Copy)]
enum Side {
    Forward,
    Back,
}

/// The chain of `hull` (corner indices, counter-clockwise) from point 0 to point 1 on `side`, without
/// its ends, into `out`: false (and `out` empty) unless both are corners of the hull with a corner
/// between them on that side.
fn chain(hull: &[usize], side: Side, out: &mut Vec<usize>) -> bool {
    out.clear();
    let (Some(from), Some(to)) = (
        hull.iter().position(|&i| i == 0),
        hull.iter().position(|&i| i == 1),
    ) else {
        return false;
    };
    let n = hull.len();
    let step = match side {
        Side::Forward => 1,
        Side::Back => n - 1,
    };
    let mut k = (from + step) % n;
    while k != to {
        out.push(hull[k]);
        k = (k + step) % n;
    }
    !out.is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Vector3};
    use proptest::prelude::*;
    use rapier3d_f64::prelude::{Cuboid, Vector};

    fn length(points: &[Point3<f64>]) -> f64 {
        points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    /// A box of half extents `h` at `centre`, turned by `yaw` about z.
    fn block(h: [f64; 3], centre: [f64; 3], yaw: f64) -> Outline {
        Outline::of(
            &Cuboid::new(Vector::new(h[0], h[1], h[2])),
            &Isometry3::new(Vector3::from(centre), Vector3::z() * yaw),
            None,
        )
        .unwrap()
    }

    fn paths(outline: Outline, a: Point3<f64>, b: Point3<f64>) -> Vec<Vec<Point3<f64>>> {
        let mut out = EdgePaths::default();
        around_sides([&outline].into_iter(), &a, &b, &mut out);
        over_and_under([&outline].into_iter(), &a, &b, &mut out);
        out.as_slice().iter().map(|p| p.shortest.clone()).collect()
    }

    #[test]
    fn around_a_thin_plates_edge_the_path_is_the_two_straight_legs_to_it() {
        // A plate x ∈ [2.99, 3.01], y ∈ [−2, 0.2], z ∈ [0, 3]; a link along y = 0 at 1 m height
        // passes 0.2 m inside its edge: the path around it bends at (3 ± 0.01, 0.2, 1).
        let plate = block([0.01, 1.1, 1.5], [3.0, -0.9, 1.5], 0.0);
        let (a, b) = (Point3::new(0.0, 0.0, 1.0), Point3::new(6.0, 0.0, 1.0));
        let best = paths(plate, a, b)
            .into_iter()
            .map(|p| length(&p))
            .fold(f64::INFINITY, f64::min);
        let expected = 2.0 * (2.99f64.powi(2) + 0.04).sqrt() + 0.02;
        assert!((best - expected).abs() < 1e-9, "{best} vs {expected}");
    }

    #[test]
    fn over_a_blocks_top_the_path_unfolds_into_a_straight_line() {
        // A block 1 m deep along x, 2 m wide, 1.5 m high; ends at different heights and offsets, so the
        // path crosses the top edges at an angle. Unfolded about the two parallel top edges (along y),
        // it is a straight line: √((d_a + 1 + d_b)² + Δy²), d the ends' distances to their edge lines.
        let top = block([0.5, 1.0, 0.75], [3.0, 0.0, 0.75], 0.0);
        let (a, b) = (Point3::new(0.0, -0.3, 1.0), Point3::new(6.0, 0.4, 1.2));
        let d_a = (2.5f64.powi(2) + 0.5f64.powi(2)).sqrt();
        let d_b = (2.5f64.powi(2) + 0.3f64.powi(2)).sqrt();
        let expected = ((d_a + 1.0 + d_b).powi(2) + 0.7f64.powi(2)).sqrt();
        let over = paths(top, a, b)
            .into_iter()
            .filter(|p| p.iter().all(|q| q.z >= 1.0))
            .map(|p| length(&p))
            .fold(f64::INFINITY, f64::min);
        assert!((over - expected).abs() < 1e-9, "{over} vs {expected}");
    }

    #[test]
    fn no_path_goes_under_a_block_on_the_floor_nor_around_one_holding_an_end() {
        let floor_block = block([0.5, 0.5, 0.5], [3.0, 0.0, 0.5], 0.0);
        let (a, b) = (Point3::new(0.0, 0.0, 0.5), Point3::new(6.0, 0.0, 0.5));
        assert_eq!(paths(floor_block, a, b).len(), 3, "two sides and over");
        let holding = block([0.5, 0.5, 0.5], [0.0, 0.0, 0.5], 0.0);
        assert!(paths(holding, a, b).is_empty());
    }

    proptest! {
        #![proptest_config(crate::proptest_config::seeded(256))]
        /// Around one to three boxes at random (turned about z, on the floor or floating), between ends
        /// at random heights on either side: every taut string runs from one end to the other and never
        /// passes inside any of the boxes, and its shortened path is no longer than it and no shorter
        /// than the straight line.
        #[test]
        fn paths_go_around_never_through(
            boxes in prop::collection::vec(
                (2.0..4.0f64, -1.0..1.0f64, 0.0..1.5f64, 0.1..1.0f64, 0.1..1.5f64, 0.1..1.0f64, 0.0..std::f64::consts::PI),
                1..4,
            ),
            ya in -0.5..0.5f64, yb in -0.5..0.5f64, za in 0.1..2.0f64, zb in 0.1..2.0f64,
        ) {
            let placed: Vec<(Isometry3<f64>, [f64; 3])> = boxes
                .iter()
                .map(|&(x, y, lift, hx, hy, hz, yaw)| {
                    (Isometry3::new(Vector3::new(x, y, lift + hz), Vector3::z() * yaw), [hx, hy, hz])
                })
                .collect();
            let outlines: Vec<Outline> = placed
                .iter()
                .map(|(pose, h)| {
                    Outline::of(&Cuboid::new(Vector::new(h[0], h[1], h[2])), pose, None).unwrap()
                })
                .collect();
            let (a, b) = (Point3::new(0.0, ya, za), Point3::new(6.0, yb, zb));
            let mut out = EdgePaths::default();
            around_sides(outlines.iter(), &a, &b, &mut out);
            over_and_under(outlines.iter(), &a, &b, &mut out);
            // Buffers kept from another search (here the same boxes between other ends) give the
            // paths a fresh search gives.
            let mut reused = EdgePaths::default();
            let (c, d) = (Point3::new(6.0, yb, zb), Point3::new(0.0, ya, za));
            around_sides(outlines.iter(), &c, &d, &mut reused);
            over_and_under(outlines.iter(), &c, &d, &mut reused);
            reused.found = 0;
            around_sides(outlines.iter(), &a, &b, &mut reused);
            over_and_under(outlines.iter(), &a, &b, &mut reused);
            prop_assert_eq!(reused.as_slice(), out.as_slice());
            let inside = |p: &Point3<f64>| {
                placed.iter().any(|(pose, h)| {
                    let l = pose.inverse_transform_point(p);
                    l.x.abs() < h[0] - 1e-6 && l.y.abs() < h[1] - 1e-6 && l.z.abs() < h[2] - 1e-6
                })
            };
            for EdgePath { shortest, taut } in out.as_slice() {
                prop_assert!(length(shortest) <= length(taut) + 1e-9);
                let p = taut;
                prop_assert_eq!(p[0], a);
                prop_assert_eq!(p[p.len() - 1], b);
                prop_assert!(length(shortest) >= (b - a).norm() - 1e-9);
                for w in p.windows(2) {
                    for k in 0..=20 {
                        let q = w[0] + (w[1] - w[0]) * (f64::from(k) / 20.0);
                        prop_assert!(!inside(&q), "{q:?} on {p:?} is inside a box");
                    }
                }
            }
        }

        /// Around an upright box turned at random, with ends at random heights on either side, the
        /// side paths are the shortest around it: the straight line on the box's unrolled sides,
        /// √(L² + Δz²) with L the string's length on the floor, unless the box is too low for it.
        #[test]
        fn side_paths_are_straight_on_the_unrolled_sides(
            yaw in 0.0..std::f64::consts::PI, w in 0.2..2.0f64, d in 0.2..2.0f64,
            za in 0.1..1.4f64, zb in 0.1..1.4f64, ya in -0.5..0.5f64, yb in -0.5..0.5f64,
        ) {
            let outline = block([d / 2.0, w / 2.0, 1.0], [3.0, 0.0, 1.0], yaw);
            let (a, b) = (Point3::new(0.0, ya, za), Point3::new(6.0, yb, zb));
            let mut out = EdgePaths::default();
            around_sides([&outline].into_iter(), &a, &b, &mut out);
            for p in out.as_slice().iter().map(|p| &p.shortest) {
                let planar: f64 = p.windows(2).map(|s| (s[1].xy() - s[0].xy()).norm()).sum();
                let expected = (planar * planar + (zb - za).powi(2)).sqrt();
                prop_assert!((length(p) - expected).abs() < 1e-9, "{} vs {expected}", length(p));
                // Every bend is on a corner of the footprint.
                for q in &p[1..p.len() - 1] {
                    prop_assert!(outline.footprint.iter().any(|c| (c.xy - q.xy()).norm() < 1e-9));
                }
            }
        }
    }
}
