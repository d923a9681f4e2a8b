//! First-order specular reflections of one link (image method on the world's reflectors), offered
//! shortest first with the crossings of both legs; the scratch space and blocked-leg caches the search
//! reuses from one exchange to the next.

use super::fresnel;
use super::index_hasher::BuildIndexHasher;
use super::materials::Material;
use crate::world::{Blocker, Crossing, World};
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;

/// Legs stop this short of the face, so the reflecting object itself is not "crossed", m.
const FACE_CLEARANCE_M: f64 = 1e-3;

/// One reflection whose legs are free of opaque obstacles.
pub(super) struct Reflection<'s> {
    /// Geometric length, anchor → face → tag, m.
    pub length_m: f64,
    /// Direction leaving the anchor, world frame.
    pub at_anchor: Vector3<f64>,
    /// Direction leaving the tag towards the face, world frame.
    pub at_tag: Vector3<f64>,
    /// The leg ends at the face (each [`FACE_CLEARANCE_M`] short of it): anchor side, tag side.
    pub near_anchor: Point3<f64>,
    pub near_tag: Point3<f64>,
    /// Crossings of the anchor-side and tag-side legs.
    pub legs: [&'s [Crossing]; 2],
    /// Reflection loss of the face's material at this incidence and polarisation, dB.
    pub loss_db: f64,
    /// The face's material and normal, for the phase the reflection adds.
    material: &'s Material,
    normal: Vector3<f64>,
}

impl Reflection<'_> {
    /// The carrier phase the reflection adds, rad (only the channel impulse response needs it).
    pub fn phase_rad(&self) -> f64 {
        self.material.reflection_phase_rad(
            &self.at_anchor,
            &self.normal,
            &fresnel::ANTENNA_POLARISATION,
        )
    }
}

/// Scratch space and caches of the reflection search; holds no physics of its own.
#[derive(Debug, Clone, Default)]
pub(super) struct ReflectionSearch {
    leg: Vec<Crossing>,
    /// The tag-side leg's crossings (`leg` holds the anchor side's).
    other_leg: Vec<Crossing>,
    near: Vec<(u32, Point3<f64>)>,
    geometric: Vec<(f64, u32, Point3<f64>)>,
    /// Per anchor, per reflector: what blocked the legs (anchor side, tag side) of its reflection at
    /// the last exchange (a cache: see [`World::blocked_remembering`]).
    blockers: Vec<HashMap<u32, [Blocker; 2], BuildIndexHasher>>,
}

impl ReflectionSearch {
    /// Offers every reflection of anchor `anchor`'s link `a → t` no longer than `longest_m` whose
    /// legs are free of opaque obstacles to `visit`, shortest first. `visit` returns the arrival of
    /// the best path found so far (if any), and the search stops once no remaining reflection can
    /// arrive earlier (delays only add to the geometric length); returning `None` sees them all.
    /// `known_m` is the arrival of a path found before the search, if any.
    #[allow(clippy::too_many_arguments)]
    pub fn each(
        &mut self,
        world: &World,
        anchor: usize,
        a: &Point3<f64>,
        t: &Point3<f64>,
        longest_m: f64,
        known_m: Option<f64>,
        visit: &mut dyn FnMut(&Reflection<'_>) -> Option<f64>,
    ) {
        let Self {
            leg,
            other_leg,
            near,
            geometric,
            blockers,
        } = self;
        world.reflection_points_near_link(anchor, a, t, longest_m, near);
        geometric.clear();
        for &(index, p) in near.iter() {
            let (la, lt) = ((p - a).norm(), (t - p).norm());
            if la >= 2.0 * FACE_CLEARANCE_M && lt >= 2.0 * FACE_CLEARANCE_M && la + lt <= longest_m
            {
                geometric.push((la + lt, index, p));
            }
        }
        geometric.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        if blockers.len() <= anchor {
            blockers.resize_with(anchor + 1, Default::default);
        }
        let blockers = &mut blockers[anchor];
        let mut best_arrival: Option<f64> = known_m;
        for &(length, index, p) in geometric.iter() {
            if best_arrival.is_some_and(|b| b <= length) {
                break;
            }
            let reflector = &world.reflectors()[index as usize];
            let (la, lt) = ((p - a).norm(), (t - p).norm());
            let (ua, ut) = ((p - a) / la, (t - p) / lt);
            let near_a = p - ua * FACE_CLEARANCE_M;
            let near_t = p + ut * FACE_CLEARANCE_M;
            // Most candidates are blocked. A leg remembered as blocked is tested first with a
            // first-hit search from its blocker (most stay blocked); a leg that was free is traced
            // at once, the trace answering the blocked test from the same walk (a free leg's search
            // walks everything the trace walks).
            let [at_anchor, at_tag] = blockers.entry(index).or_default();
            let searched = [!at_anchor.is_empty(), !at_tag.is_empty()];
            let mut ends = [(a, &near_a, at_anchor), (&near_t, t, at_tag)];
            let blocked = ends
                .iter_mut()
                .zip(searched)
                .any(|((from, to, blocker), searched)| {
                    searched && world.blocked_remembering(from, to, blocker)
                });
            if blocked {
                continue;
            }
            // Both legs are traced before `visit` sees either: a candidate with a blocked leg is
            // never offered, as when the blocked test alone rejected it.
            let mut blocked = false;
            for (((from, to, blocker), searched), out) in ends
                .iter_mut()
                .zip(searched)
                .zip([&mut *leg, &mut *other_leg])
            {
                if searched {
                    world.trace(from, to, out);
                } else if world.trace_blocked(from, to, out, blocker) {
                    blocked = true;
                    break;
                }
            }
            if blocked {
                continue;
            }
            let material = match reflector.object {
                Some(o) => world.material(world.objects()[o as usize].material),
                None => world.floor_material(),
            };
            let normal = reflector.normal.into_inner();
            let loss_db = material.reflection_loss_db(
                ua.dot(&normal).abs(),
                fresnel::te_fraction(&ua, &normal, &fresnel::ANTENNA_POLARISATION),
            );
            best_arrival = visit(&Reflection {
                length_m: la + lt,
                at_anchor: ua,
                at_tag: -ut,
                near_anchor: near_a,
                near_tag: near_t,
                legs: [leg.as_slice(), other_leg.as_slice()],
                loss_db,
                material,
                normal,
            });
        }
    }
}
