//! Paths around the edges of the opaque obstacles that block the direct path: the taut strings the
//! world finds, each with Bullington's equivalent knife edge (ITU-R P.526) and what its legs cross.

use nalgebra::Point3;
use rand::RngCore;

use super::along::{Along, path_effects};
use super::{Candidate, FirstPathSearch};
use crate::channel::diffraction::EquivalentEdge;
use crate::channel::outcome::LinkClass;
use crate::scenario::channel::ChannelParams;
use crate::world::{ObjectId, World};

/// What bounds the search for paths around edges: the longest path considered, the wavelength, and
/// the link's power and detection.
pub(super) struct EdgeLimits<'a> {
    pub longest_m: f64,
    pub wavelength_m: f64,
    pub power: &'a dyn Fn(&Candidate) -> f64,
    pub detected: &'a dyn Fn(f64) -> bool,
}

/// A path around edges to try: its length, its points, and the path to fall back on if it cuts into
/// an obstacle it bends around.
type Attempt<'a> = (f64, &'a Vec<Point3<f64>>, Option<&'a Vec<Point3<f64>>>);

/// Why a path around edges is not one.
enum Leg {
    /// Another opaque obstacle is in the way.
    Blocked(ObjectId),
    /// It cuts into an obstacle it bends around.
    Clipped,
    /// Something else stops it.
    Unusable,
}

/// How far a path may run inside an obstacle it bends around, m: it touches them at its bends and
/// runs along their faces, which a ray cast sees as crossings of no thickness.
const GRAZING_M: f64 = 1e-6;

/// How many times the set of obstacles a path must bend around grows when every path around the
/// current set is blocked by another opaque obstacle.
const MAX_BLOCKER_GROWTH: usize = 3;

impl FirstPathSearch {
    /// The candidates bending around the edges of the opaque obstacles on the direct path `a → t`
    /// (traced now if the direct path's search did not), with their powers, into `out`. A path blocked
    /// by another opaque obstacle makes the paths go around it too, up to [`MAX_BLOCKER_GROWTH`]
    /// times. Paths are tried shortest first; those longer than `limits.longest_m`, those too weak to
    /// be detected before anything along them is counted, and those no earlier than a detected one
    /// already found are not traced.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn diffracted_paths(
        &mut self,
        params: &ChannelParams,
        world: &World,
        a: &Point3<f64>,
        t: &Point3<f64>,
        limits: &EdgeLimits<'_>,
        rng: &mut dyn RngCore,
        out: &mut Vec<(Candidate, f64)>,
    ) {
        let mut blockers: Vec<ObjectId> = self
            .direct_crossings(world, a, t)
            .iter()
            .filter(|c| world.is_opaque(c.object))
            .map(|c| c.object)
            .collect();
        let length =
            |p: &[Point3<f64>]| -> f64 { p.windows(2).map(|w| (w[1] - w[0]).norm()).sum() };
        for _ in 0..=MAX_BLOCKER_GROWTH {
            blockers.sort_unstable();
            blockers.dedup();
            let mut paths = std::mem::take(&mut self.edge_paths);
            world.edge_paths(&blockers, a, t, &mut paths);
            let mut more = Vec::new();
            let mut earliest_m = f64::INFINITY;
            // Each path shortened, or as found where the shortened one cuts into an obstacle it
            // bends around; tried shortest first.
            let mut tried: Vec<Attempt<'_>> = paths
                .as_slice()
                .iter()
                .map(|p| (length(&p.shortest), &p.shortest, Some(&p.taut)))
                .collect();
            let mut k = 0;
            while k < tried.len() {
                tried[k..].sort_by(|p, q| p.0.total_cmp(&q.0));
                let (length_m, path, fallback) = tried[k];
                k += 1;
                if length_m > limits.longest_m || length_m >= earliest_m {
                    break;
                }
                let Some(edge) = EquivalentEdge::of(path) else {
                    continue;
                };
                let n = path.len();
                let bare = Candidate {
                    class: LinkClass::Diffracted,
                    length_m,
                    penetration_m: 0.0,
                    body_m: 0.0,
                    detour_m: 0.0,
                    loss_db: edge.loss_db(limits.wavelength_m),
                    phase_rad: if params.cir.is_some() {
                        edge.phase_rad(limits.wavelength_m)
                    } else {
                        0.0
                    },
                    at_anchor: (path[1] - path[0]).normalize(),
                    at_tag: (path[n - 2] - path[n - 1]).normalize(),
                    crossed: Vec::new(),
                };
                if !(limits.detected)((limits.power)(&bare)) {
                    continue;
                }
                match self.along_path(world, params, path, &blockers, &mut *rng) {
                    Ok(along) => {
                        let c = Candidate {
                            penetration_m: along.penetration_m,
                            body_m: along.body_m,
                            detour_m: along.detour_m,
                            loss_db: bare.loss_db + along.loss_db,
                            crossed: along.crossed,
                            ..bare
                        };
                        let p = (limits.power)(&c);
                        if (limits.detected)(p) {
                            earliest_m = earliest_m.min(c.arrival_m());
                        }
                        out.push((c, p));
                    }
                    Err(Leg::Blocked(other)) => more.push(other),
                    Err(Leg::Clipped) => {
                        if let Some(taut) = fallback {
                            tried.push((length(taut), taut, None));
                        }
                    }
                    Err(Leg::Unusable) => {}
                }
            }
            self.edge_paths = paths;
            if !out.is_empty() || more.is_empty() {
                return;
            }
            blockers.extend(more);
        }
    }

    /// The effects along every leg of `path`, leaving out the obstacles it bends around (it touches
    /// them at its bends and runs along their faces between), or why the path is not one.
    fn along_path(
        &mut self,
        world: &World,
        params: &ChannelParams,
        path: &[Point3<f64>],
        around: &[ObjectId],
        rng: &mut dyn RngCore,
    ) -> Result<Along, Leg> {
        let mut total = Along::default();
        for w in path.windows(2) {
            world.trace(&w[0], &w[1], &mut self.leg_crossings);
            self.kept_crossings.clear();
            for c in &self.leg_crossings {
                if around.binary_search(&c.object).is_err() {
                    self.kept_crossings.push(*c);
                } else if c.thickness_m() > GRAZING_M {
                    // A stretch along a face is seen as a crossing too; one through the body has
                    // its middle inside.
                    let middle = w[0] + (w[1] - w[0]).normalize() * ((c.entry_m + c.exit_m) / 2.0);
                    if world.depth_inside(c.object, &middle) > GRAZING_M {
                        return Err(Leg::Clipped);
                    }
                }
            }
            if let Some(c) = self
                .kept_crossings
                .iter()
                .find(|c| world.is_opaque(c.object))
            {
                return Err(Leg::Blocked(c.object));
            }
            let leg = path_effects(
                world,
                params,
                &self.kept_crossings,
                &w[0],
                &w[1],
                Some(&mut *rng),
            )
            .ok_or(Leg::Unusable)?;
            total.add(leg);
        }
        Ok(total)
    }
}
