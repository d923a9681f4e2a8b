//! The convex hull of points in a plane (Andrew's monotone chain), for the paths around obstacles.

use nalgebra::Point2;

/// Twice the signed area of o, a, b: positive when o → a → b turns left.
pub(super) fn cross(o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Indices of the hull's corners, counter-clockwise, starting from the lowest-x (then lowest-y)
/// point; points on an edge and repeated points are left out. Fewer than three corners when the points
/// are collinear.
pub(super) fn convex_hull(points: &[Point2<f64>]) -> Vec<usize> {
    let (mut order, mut hull) = (Vec::new(), Vec::new());
    convex_hull_into(points, &mut order, &mut hull);
    hull
}

/// [`convex_hull`] into `hull`, with `order` as scratch space (both cleared first).
pub(super) fn convex_hull_into(
    points: &[Point2<f64>],
    order: &mut Vec<usize>,
    hull: &mut Vec<usize>,
) {
    order.clear();
    hull.clear();
    order.extend((0..points.len()).filter(|&i| points[i].x.is_finite() && points[i].y.is_finite()));
    order.sort_by(|&i, &j| {
        points[i]
            .x
            .total_cmp(&points[j].x)
            .then(points[i].y.total_cmp(&points[j].y))
            .then(i.cmp(&j))
    });
    order.dedup_by(|i, j| points[*i] == points[*j]);
    if order.len() < 3 {
        hull.extend_from_slice(order);
        return;
    }
    // A turn this close to straight (relative to the points' spread) counts as straight.
    let spread = order
        .iter()
        .map(|&i| points[i].coords.norm())
        .fold(1.0_f64, f64::max);
    let eps = 1e-12 * spread * spread;
    let chain = |hull: &mut Vec<usize>, i: usize, floor: usize| {
        while hull.len() >= floor + 2
            && cross(
                &points[hull[hull.len() - 2]],
                &points[hull[hull.len() - 1]],
                &points[i],
            ) <= eps
        {
            hull.pop();
        }
        hull.push(i);
    };
    for &i in order.iter() {
        chain(hull, i, 0);
    }
    let lower = hull.len() - 1;
    for &i in order.iter().rev().skip(1) {
        chain(hull, i, lower);
    }
    hull.pop();
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_square_with_inner_edge_and_repeated_points() {
        let p = [
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(0.5, 0.0),
            Point2::new(0.0, 1.0),
            Point2::new(0.5, 0.5),
            Point2::new(1.0, 1.0),
        ];
        assert_eq!(convex_hull(&p), vec![1, 2, 0, 4]);
    }

    proptest! {
        #![proptest_config(crate::proptest_config::seeded(256))]
        /// Every point lies inside or on the hull, and the hull turns left at every corner.
        #[test]
        fn the_hull_contains_every_point(raw in prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64), 3..40)) {
            let p: Vec<Point2<f64>> = raw.iter().map(|&(x, y)| Point2::new(x, y)).collect();
            let h = convex_hull(&p);
            prop_assume!(h.len() >= 3);
            for k in 0..h.len() {
                let (o, a) = (&p[h[k]], &p[h[(k + 1) % h.len()]]);
                prop_assert!(cross(o, a, &p[h[(k + 2) % h.len()]]) > 0.0);
                for q in &p {
                    prop_assert!(cross(o, a, q) >= -1e-9);
                }
            }
        }
    }
}
