//! The ray–box overlap test of BVH traversals, with the ray's reciprocal direction computed once.
//!
//! parry's `Aabb::intersects_local_ray` (the slab method: Kay and Kajiya, "Ray tracing complex scenes",
//! SIGGRAPH 1986) divides by each direction component at every node it tests; a link's ray casts test
//! hundreds of nodes. [`RaySlab`] does the same arithmetic, in the same order, with the reciprocals
//! taken once per ray, so it accepts and rejects exactly the boxes parry does, for a few instructions.

use nalgebra::{Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::Ray;

/// A segment `from → to` as the world's casts take it: a ray with a unit direction, its length, and
/// its slab for the BVH walks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segment {
    /// From `from`, along the unit direction.
    pub ray: Ray,
    /// The unit direction `from → to`.
    pub dir: Vector3<f64>,
    /// |to − from|, the casts' maximum time of impact.
    pub length: f64,
    /// [`RaySlab`] of `ray` up to `length`.
    pub slab: RaySlab,
}

impl Segment {
    /// `from → to`, or `None` when its ends coincide (within 1 pm): such a segment crosses nothing.
    pub(crate) fn between(from: &Point3<f64>, to: &Point3<f64>) -> Option<Self> {
        let delta = to - from;
        let length = delta.norm();
        if !(length > 1e-12) {
            return None;
        }
        let dir = delta / length;
        let ray = Ray::new(super::vector(from.coords), super::vector(dir));
        Some(Self {
            ray,
            dir,
            length,
            slab: RaySlab::new(&ray, length),
        })
    }
}

/// One ray, ready to be tested against many boxes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RaySlab {
    origin: [f64; 3],
    /// 1 / direction, per axis (unused where the direction component is zero).
    inverse: [f64; 3],
    /// Axes along which the ray does not advance.
    flat: [bool; 3],
    /// Axes along which it goes backwards: there the slab is entered at the box's maximum.
    backwards: [bool; 3],
    /// True if the ray does not advance along some axis, or has an infinite reciprocal along one (a
    /// subnormal direction component, where the slab distances can be NaN): [`RaySlab::hits`] then
    /// takes parry's own sequence of steps.
    literal: bool,
    max_time_of_impact: f64,
}

impl RaySlab {
    /// The ray `ray` up to `max_time_of_impact` (in units of its direction's length).
    pub(crate) fn new(ray: &Ray, max_time_of_impact: f64) -> Self {
        let (o, d) = (ray.origin, ray.dir);
        let (o, d) = ([o.x, o.y, o.z], [d.x, d.y, d.z]);
        let inverse = d.map(|c| 1.0 / c);
        let flat = d.map(|c| c == 0.0);
        Self {
            origin: o,
            inverse,
            flat,
            backwards: d.map(|c| c < 0.0),
            literal: (0..3).any(|i| flat[i] || !inverse[i].is_finite()),
            max_time_of_impact,
        }
    }

    /// True if the ray meets `aabb` within its length: parry's `intersects_local_ray` (a solid cast),
    /// bit for bit.
    ///
    /// parry orders each axis's two slab distances by comparing them and returns as soon as the
    /// interval is empty; here the direction's sign orders them, and one comparison at the end
    /// decides (the interval only shrinks, so it is empty at the end iff it was empty after some
    /// axis). Both agree whenever no slab distance is NaN: with finite box bounds and finite non-zero
    /// reciprocals none can be (a finite difference times a finite non-zero number), and rays with a
    /// zero direction component or an infinite reciprocal take parry's steps
    /// ([`RaySlab::hits_literally`]). Without NaN, `if near > tmin` and `if far < tmax` keep what
    /// `f64::max` and `f64::min` keep, up to the sign of a zero, which no comparison sees. The
    /// early returns parry takes are branches a BVH walk cannot predict; this has none.
    #[inline(always)]
    pub(crate) fn hits(&self, aabb: &Aabb) -> bool {
        if self.literal {
            return self.hits_literally(aabb);
        }
        let (mins, maxs) = (aabb.mins, aabb.maxs);
        let (mins, maxs) = ([mins.x, mins.y, mins.z], [maxs.x, maxs.y, maxs.z]);
        let mut tmin: f64 = 0.0;
        let mut tmax = self.max_time_of_impact;
        for i in 0..3 {
            let o = self.origin[i];
            let (enter, leave) = if self.backwards[i] {
                (maxs[i], mins[i])
            } else {
                (mins[i], maxs[i])
            };
            let near = (enter - o) * self.inverse[i];
            let far = (leave - o) * self.inverse[i];
            if near > tmin {
                tmin = near;
            }
            if far < tmax {
                tmax = far;
            }
        }
        !(tmin > tmax)
    }

    /// parry's slab test step for step.
    fn hits_literally(&self, aabb: &Aabb) -> bool {
        let (mins, maxs) = (aabb.mins, aabb.maxs);
        let (mins, maxs) = ([mins.x, mins.y, mins.z], [maxs.x, maxs.y, maxs.z]);
        let mut tmin: f64 = 0.0;
        let mut tmax = self.max_time_of_impact;
        for i in 0..3 {
            let o = self.origin[i];
            if self.flat[i] {
                if o < mins[i] || o > maxs[i] {
                    return false;
                }
            } else {
                let mut near = (mins[i] - o) * self.inverse[i];
                let mut far = (maxs[i] - o) * self.inverse[i];
                if near > far {
                    std::mem::swap(&mut near, &mut far);
                }
                tmin = tmin.max(near);
                tmax = tmax.min(far);
                if tmin > tmax {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::math::Vector;
    use parry3d_f64::query::RayCast;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn agrees_with_parry_on_random_rays_and_boxes() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut coordinate = |rng: &mut ChaCha8Rng| {
            // Some exact zeros and shared values, so flat axes and touching faces are exercised.
            match rng.random_range(0..6) {
                0 => 0.0,
                1 => 1.0,
                _ => rng.random_range(-3.0..3.0),
            }
        };
        let mut agreed = [0usize; 2];
        for _ in 0..20_000 {
            let v = |rng: &mut ChaCha8Rng, c: &mut dyn FnMut(&mut ChaCha8Rng) -> f64| {
                Vector::new(c(rng), c(rng), c(rng))
            };
            let (a, b) = (v(&mut rng, &mut coordinate), v(&mut rng, &mut coordinate));
            let aabb = Aabb::new(a.min(b), a.max(b));
            let ray = Ray::new(v(&mut rng, &mut coordinate), v(&mut rng, &mut coordinate));
            let max = rng.random_range(0.0..4.0);
            let want = aabb.intersects_local_ray(&ray, max);
            assert_eq!(
                RaySlab::new(&ray, max).hits(&aabb),
                want,
                "{ray:?} {aabb:?} {max}"
            );
            agreed[want as usize] += 1;
        }
        // Both outcomes were exercised.
        assert!(agreed[0] > 1000 && agreed[1] > 1000, "{agreed:?}");
    }

    /// A direction component so small that its reciprocal is infinite: slab distances of
    /// 0 · ∞ = NaN, where only parry's own steps are sure to agree.
    #[test]
    fn agrees_with_parry_when_a_reciprocal_is_infinite() {
        let tiny: f64 = 1e-310; // subnormal: 1 / tiny overflows
        assert!((1.0 / tiny).is_infinite());
        let aabb = Aabb::new(Vector::new(0.0, -1.0, -1.0), Vector::new(2.0, 1.0, 1.0));
        let mut answers = [0usize; 2];
        for origin_x in [-1.0, 0.0, 1.0, 2.0, 3.0] {
            for dir in [
                Vector::new(tiny, 0.2, 1.0),
                Vector::new(-tiny, 0.3, 1.0),
                Vector::new(tiny, 1.0, 0.0),
            ] {
                // On the box's x faces exactly (0 and 2) the slab distance is 0 · ∞.
                let ray = Ray::new(Vector::new(origin_x, -0.5, -2.0), dir);
                let want = aabb.intersects_local_ray(&ray, 10.0);
                assert_eq!(RaySlab::new(&ray, 10.0).hits(&aabb), want, "{ray:?}");
                answers[want as usize] += 1;
            }
        }
        assert!(answers[0] > 0 && answers[1] > 0, "{answers:?}");
    }
}
