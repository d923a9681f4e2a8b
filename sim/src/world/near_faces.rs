//! The reflector faces near a link, remembered from one exchange of the link to the next.
//!
//! The candidate faces of a first-order reflection are those whose bounds reach into the ellipsoid
//! |AP| + |PT| ≤ B around the link's ends ([`super::World::reflectors_near`]). The ends move a few
//! centimetres between exchanges, so the faces are collected once for a wider ellipsoid, B + slack,
//! and each exchange then tests only those. This changes no result: moving the ends by δa and δt
//! changes |A − box| + |T − box| by at most δa + δt, so while B + δa + δt stays within the wider
//! budget every face of the exact set is among those remembered, and the exact test on each
//! remembered face keeps exactly the exact set (a face passes the BVH walk iff its own box passes,
//! since the boxes of its ancestors contain it).
//!
//! Only faces that can reflect are kept: those facing both ends ([`Reflector::faces`]). A face is
//! remembered unless an end is more than [`SLACK_M`] behind its plane: the height of an end above a
//! plane changes by at most the end's movement, which stays within [`SLACK_M`] while the faces are
//! used, so a face left out cannot come to face both ends.
//!
//! Each exchange then looks for the reflection point on every face remembered. That test needs no
//! box test first: a reflection point P on a face, with |AP| + |PT| within the budget, lies in the
//! face's box, so the box reaches the ellipsoid.

use nalgebra::Point3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector;
use parry3d_f64::partitioning::Bvh;

use super::Reflector;
use super::reflectors::Plane;

/// How much wider the remembered ellipsoid is than the exact one, m (in |AP| + |PT|), and how far
/// behind a face an end may be for the face to be remembered. A tag walking at 1–2 m/s moves 0.1–0.2 m
/// between exchanges of one anchor, so the faces serve ten to twenty of them. In the warehouse 2 m
/// costs least: 1 m collects twice as often, 3 m keeps too many faces to test at each exchange.
const SLACK_M: f64 = 2.0;

/// Room left for rounding in the validity test, m.
const ROUNDING_M: f64 = 1e-6;

/// True if a box can hold a point P with |AP| + |PT| ≤ `budget`: |A − box| + |T − box| bounds
/// |AP| + |PT| from below for any P in the box.
pub(super) fn reaches(b: &Aabb, a: Vector, t: Vector, budget: f64) -> bool {
    let distance = |p: Vector| (p.clamp(b.mins, b.maxs) - p).length();
    distance(a) + distance(t) <= budget
}

/// What one link remembers.
#[derive(Debug, Clone, Default)]
pub(super) struct NearFaces {
    /// The ends and budget `faces` were collected for; `faces` is valid only if `budget_m > 0`.
    a: Point3<f64>,
    t: Point3<f64>,
    budget_m: f64,
    /// Indices into the reflector BVH's leaves, with their faces' planes (screened at every exchange:
    /// kept here, they are read from contiguous memory).
    faces: Vec<(u32, Plane)>,
}

impl NearFaces {
    /// The leaves of `bvh` (indexing `faces`) that may carry a reflection of `a → t` no longer than
    /// `budget`: a superset, in the BVH's traversal order, of those whose box reaches the ellipsoid of
    /// `a`, `t` and `budget` and whose face faces both ends. The caller tests each exactly (the
    /// reflection point itself: [`Reflector::reflection_point_within`] makes the facing test and
    /// bounds the length, which a face whose box misses the ellipsoid cannot meet).
    pub(super) fn candidates(
        &mut self,
        bvh: &Bvh,
        faces: &[Reflector],
        a: &Point3<f64>,
        t: &Point3<f64>,
        budget: f64,
    ) -> &[(u32, Plane)] {
        let drift = (a - self.a).norm() + (t - self.t).norm();
        let remembered = self.budget_m > 0.0
            && budget + drift + ROUNDING_M <= self.budget_m
            && drift + ROUNDING_M <= SLACK_M;
        if !remembered {
            self.budget_m = 0.0;
            self.faces.clear();
            // Collected wide even when the ends jumped since the link's last reflected exchange (it
            // was clear in between): its exchanges in the shadow of a rack come in runs, and collecting
            // the exact set first cost more than it saved.
            let wide = budget + SLACK_M;
            let (av, tv) = (super::vector(a.coords), super::vector(t.coords));
            self.faces.extend(
                bvh.leaves(|node| reaches(&node.aabb(), av, tv, wide))
                    .filter_map(|i| {
                        let f = faces.get(i as usize)?;
                        f.faces(a, t, SLACK_M).then(|| (i, f.plane()))
                    }),
            );
            (self.a, self.t, self.budget_m) = (*a, *t, wide);
        }
        &self.faces
    }
}
