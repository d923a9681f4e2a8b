//! What a straight leg of a path adds to it: the delays and losses of the bodies and the penetrable
//! obstacles it crosses (or that an opaque one blocks it), and what its walls cost the diffuse field.

use nalgebra::{Isometry3, Point2, Point3, Vector3};
use rand::RngCore;

use super::Candidate;
use crate::channel::fresnel;
use crate::channel::materials::MaterialId;
use crate::channel::outcome::LinkClass;
use crate::channel::reflections::Reflection;
use crate::scenario::channel::ChannelParams;
use crate::world::{Crossing, ObjectKind, World};

/// A reflection's candidate path from the effects along its two legs, with the phase the reflection
/// adds where `phased` (the channel impulse response is on).
pub(super) fn reflected(
    r: &Reflection<'_>,
    first: Along,
    second: Along,
    phased: bool,
) -> Candidate {
    let mut along = first;
    along.add(second);
    Candidate {
        class: LinkClass::HardNlos,
        length_m: r.length_m,
        penetration_m: along.penetration_m,
        body_m: along.body_m,
        detour_m: along.detour_m,
        loss_db: along.loss_db + r.loss_db,
        phase_rad: if phased { r.phase_rad() } else { 0.0 },
        at_anchor: r.at_anchor,
        at_tag: r.at_tag,
        crossed: along.crossed,
    }
}

/// What the stretches of one straight leg add up to.
#[derive(Debug, Default)]
pub(super) struct Along {
    pub penetration_m: f64,
    /// Creeping detours and drawn tails.
    pub body_m: f64,
    /// The creeping detours alone.
    pub detour_m: f64,
    pub loss_db: f64,
    soft: bool,
    body: bool,
    pub crossed: Vec<(MaterialId, f64)>,
}

impl Along {
    /// Adds the effects of the next stretch.
    pub fn add(&mut self, next: Along) {
        self.penetration_m += next.penetration_m;
        self.body_m += next.body_m;
        self.detour_m += next.detour_m;
        self.loss_db += next.loss_db;
        self.soft |= next.soft;
        self.body |= next.body;
        self.crossed.extend(next.crossed);
    }

    /// The class of a path with these effects, `clear` where it crossed nothing.
    pub fn class(&self, clear: LinkClass) -> LinkClass {
        if self.body {
            LinkClass::BodyBlocked
        } else if self.soft {
            LinkClass::SoftNlos
        } else {
            clear
        }
    }
}

/// Effects of the crossings of the segment `a → b`; `None` if an opaque obstacle blocks it. A body's
/// stochastic tail is drawn from `rng`, or left out without one.
pub(super) fn path_effects(
    world: &World,
    params: &ChannelParams,
    crossings: &[Crossing],
    a: &Point3<f64>,
    b: &Point3<f64>,
    mut rng: Option<&mut dyn RngCore>,
) -> Option<Along> {
    let mut along = Along::default();
    for c in crossings {
        let info = &world.objects()[c.object as usize];
        if info.kind.is_human() {
            let axis = body_axis(world, info.kind);
            let r = info.body_radius_m;
            let effect = match rng.as_deref_mut() {
                Some(rng) => params.body.effect(a, b, axis, r, &mut &mut *rng),
                None => params.body.shadow(a, b, axis, r).0,
            };
            along.body_m += effect.detour_m + effect.tail_m;
            along.detour_m += effect.detour_m;
            along.loss_db += effect.loss_db;
            along.body = true;
            continue;
        }
        let material = world.material(info.material);
        if material.opaque {
            return None;
        }
        let t = c.thickness_m();
        let (cos, te) = incidence(c, &(b - a));
        along.penetration_m += material.penetration_excess_m(t, cos);
        along.loss_db += material.penetration_loss_db(t, cos, te);
        along.soft = true;
        along.crossed.push((info.material, t));
    }
    Some(along)
}

/// What the penetrable obstacles among `crossings` of the segment `a → b` cost a wave crossing them
/// at normal incidence (through their thickness along their normal), dB: the diffuse field crosses a
/// wall at every angle, and its best way through is head on. People and opaque obstacles cost
/// nothing (the room's scattered energy goes round them). Every penetrable obstacle counts as a wall:
/// the world does not say which divide rooms (furniture within one room would leave the room's
/// scattered energy as it is).
pub(super) fn wall_loss_db(
    world: &World,
    crossings: &[Crossing],
    a: &Point3<f64>,
    b: &Point3<f64>,
) -> f64 {
    crossings
        .iter()
        .filter_map(|c| {
            let info = &world.objects()[c.object as usize];
            let material = world.material(info.material);
            (!info.kind.is_human() && !material.opaque).then(|| {
                let (cos, te) = incidence(c, &(b - a));
                material.penetration_loss_db(c.thickness_m() * cos, 1.0, te)
            })
        })
        .sum()
}

/// |cos| of the incidence of a wave along `dir` on the entry face of `c`, and its TE share with
/// the antennas' polarisation.
fn incidence(c: &Crossing, dir: &Vector3<f64>) -> (f64, f64) {
    let te = fresnel::te_fraction(dir, &c.entry_normal, &fresnel::ANTENNA_POLARISATION);
    (c.cos_incidence(dir), te)
}

fn body_axis(world: &World, kind: ObjectKind) -> Point2<f64> {
    let pose = match kind {
        ObjectKind::Person => world.world_from_person(),
        ObjectKind::Pedestrian(i) => world
            .world_from_pedestrian(i)
            .unwrap_or_else(Isometry3::identity),
        _ => Isometry3::identity(),
    };
    Point2::new(pose.translation.x, pose.translation.y)
}
