//! The first-path search of one exchange: the direct path (through soft materials and around bodies)
//! unless an opaque obstacle blocks it or it arrives too weak, else the earliest detected first-order
//! reflection; and what follows from the path before the clocks run (its power, the reported levels,
//! the antennas' group delays, the level bias).

use super::cir::{Accumulator, CirConfig, CirRecord};
use super::components::PathDelays;
use super::diffraction::EquivalentEdge;
use super::fresnel;
use super::levels::{self, Arrival};
use super::materials::MaterialId;
use super::outcome::LinkClass;
use super::reflections::{Reflection, ReflectionSearch};
use super::twr::SPEED_OF_LIGHT;
use crate::scenario::channel::ChannelParams;
use crate::world::{Blocker, Crossing, EdgePaths, ObjectId, ObjectKind, World};
use nalgebra::{Isometry3, Point2, Point3, Vector3};
use rand::RngCore;
use uwb_localize::SignalLevels;

use super::links::LinkPoses;

/// A candidate first path.
#[derive(Debug, Clone)]
struct Candidate {
    class: LinkClass,
    length_m: f64,
    penetration_m: f64,
    /// Body excess, m: creeping detour and drawn tail.
    body_m: f64,
    /// The creeping detour alone (deterministic), m.
    detour_m: f64,
    loss_db: f64,
    /// The carrier phase the path adds beyond its electrical length (a reflection's, a diffracting
    /// edge's), rad.
    phase_rad: f64,
    /// Direction leaving the anchor, world frame.
    at_anchor: Vector3<f64>,
    /// Direction leaving the tag towards the path, world frame.
    at_tag: Vector3<f64>,
    crossed: Vec<(MaterialId, f64)>,
}

impl Candidate {
    /// Arrival as the detector sees it: geometry plus every delay along the path, m.
    fn arrival_m(&self) -> f64 {
        self.length_m + self.penetration_m + self.body_m
    }

    /// Arrival without the body's drawn tail, m: what the power sum of the reported levels sorts by
    /// (a path's energy arrives along its geometric detour).
    fn mean_arrival_m(&self) -> f64 {
        self.length_m + self.penetration_m + self.detour_m
    }
}

/// The first path of an exchange and what follows from it before the clocks run.
#[derive(Debug, Clone)]
pub(super) struct FirstPath {
    pub class: LinkClass,
    pub delays: PathDelays,
    /// Received power of the path, dBm.
    pub power_dbm: f64,
    /// What the receiver reports beside the range.
    pub levels: SignalLevels,
    /// Materials crossed along the path, with their thicknesses.
    pub crossed: Vec<(MaterialId, f64)>,
    /// The accumulator and its diagnostics, where the CIR is on.
    pub cir: Option<CirRecord>,
}

/// Why no path was detected: the strongest candidate's power (−∞ if every path was opaque-blocked)
/// and what it crossed.
#[derive(Debug, Clone)]
pub(super) struct Lost {
    pub power_dbm: f64,
    pub crossed: Vec<(MaterialId, f64)>,
}

/// The search's scratch space and the caches it keeps between exchanges; no physics of its own.
#[derive(Debug, Clone, Default)]
pub(super) struct FirstPathSearch {
    crossings: Vec<Crossing>,
    reflections: ReflectionSearch,
    /// The paths of the current exchange for its reported levels.
    arrivals: Vec<Arrival>,
    /// Per anchor, what blocked the direct path at the last exchange (a cache).
    direct_blockers: Vec<Blocker>,
    /// True when `crossings` were not traced for the current exchange (its direct path was known to be
    /// blocked without them).
    crossings_untraced: bool,
    /// The paths around edges of the current exchange, their candidates and their arrivals.
    edge_paths: EdgePaths,
    diffracted: Vec<(Candidate, f64)>,
    edge_arrivals: Vec<Arrival>,
    /// A leg's crossings, and those of them that count.
    leg_crossings: Vec<Crossing>,
    kept_crossings: Vec<Crossing>,
    /// Where the CIR is on: every path found with its power, and the accumulator.
    specular: Vec<(Candidate, f64)>,
    accumulator: Accumulator,
}

/// What bounds the search for paths around edges: the longest path considered, the wavelength, and
/// the link's power and detection.
struct EdgeLimits<'a> {
    longest_m: f64,
    wavelength_m: f64,
    power: &'a dyn Fn(&Candidate) -> f64,
    detected: &'a dyn Fn(f64) -> bool,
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

/// Keeps `c` (of power `p`) in `best` if it is better: detected beats undetected, then the earlier
/// arrival among detected ones, the stronger among undetected ones. Returns the best detected
/// arrival.
fn keep_better(
    best: &mut Option<(Candidate, f64)>,
    c: Candidate,
    p: f64,
    detected: &dyn Fn(f64) -> bool,
) -> Option<f64> {
    let better = match &*best {
        None => true,
        Some((b, bp)) => match (detected(p), detected(*bp)) {
            (true, false) => true,
            (true, true) => c.arrival_m() < b.arrival_m(),
            (false, false) => p > *bp,
            (false, true) => false,
        },
    };
    if better {
        *best = Some((c, p));
    }
    best.as_ref()
        .filter(|(_, bp)| detected(*bp))
        .map(|(b, _)| b.arrival_m())
}

impl FirstPathSearch {
    /// The first detected path of anchor `anchor`'s exchange, or why none was detected. A body's
    /// stochastic tail is drawn from `rng`.
    pub(super) fn find(
        &mut self,
        params: &ChannelParams,
        world: &World,
        anchor: usize,
        poses: &LinkPoses,
        rng: &mut dyn RngCore,
    ) -> Result<FirstPath, Lost> {
        let a = &Point3::from(poses.anchor.translation.vector);
        let tag = &Point3::from(poses.tag.translation.vector);
        let direct = self.direct_path(params, world, anchor, a, tag, rng);
        let (budget, dropouts) = (params.link_budget, params.dropouts);
        let (anchor_antenna, tag_antenna) = (params.anchor_antenna, params.tag_antenna);
        let candidate_power = |c: &Candidate| {
            let g_anchor =
                anchor_antenna.gain_dbi(&(poses.anchor.rotation.inverse() * c.at_anchor));
            let g_tag = tag_antenna.gain_dbi(&(poses.tag.rotation.inverse() * c.at_tag));
            budget.received_power_dbm(c.length_m, g_anchor, g_tag, c.loss_db)
        };
        // The search keeps the paths a packet could be received over (at or above the sensitivity).
        // With the CIR on it offers the CIR those, the direct path and every reflection whatever
        // their power, and the CIR's leading edge decides; paths around edges weaker than the
        // sensitivity are not traced.
        let cir = params.cir;
        let detected = |p: f64| !dropouts || budget.is_detected(p);
        let mut specular = std::mem::take(&mut self.specular);
        specular.clear();
        let wavelength_m = SPEED_OF_LIGHT / budget.channel.centre_frequency_hz();

        let mut best: Option<(Candidate, f64)> = direct.map(|c| {
            let p = candidate_power(&c);
            (c, p)
        });
        if cir.is_some()
            && let Some((c, p)) = &best
        {
            specular.push((c.clone(), *p));
        }
        let direct_arrival = best.as_ref().map(|(c, p)| Arrival {
            length_m: c.mean_arrival_m(),
            power_dbm: *p,
        });
        // The paths around the edges of what blocks the direct path, and their energy for the
        // reported levels (nothing along them is drawn but a body's tail, which the levels leave out).
        let mut edge_arrivals = std::mem::take(&mut self.edge_arrivals);
        edge_arrivals.clear();
        let longest_m = (tag - a).norm() + params.max_reflection_excess_m;
        if best.is_none() && params.diffraction {
            let mut diffracted = std::mem::take(&mut self.diffracted);
            let limits = EdgeLimits {
                longest_m,
                wavelength_m,
                power: &candidate_power,
                detected: &detected,
            };
            self.diffracted_paths(params, world, a, tag, &limits, rng, &mut diffracted);
            for (c, p) in diffracted.drain(..) {
                edge_arrivals.push(Arrival {
                    length_m: c.mean_arrival_m(),
                    power_dbm: p,
                });
                if cir.is_some() {
                    specular.push((c.clone(), p));
                }
                keep_better(&mut best, c, p, &detected);
            }
            self.diffracted = diffracted;
        }
        let direct_usable = best
            .as_ref()
            .is_some_and(|(c, p)| c.class != LinkClass::Diffracted && detected(*p));
        if !direct_usable && params.reflections {
            // Candidates come shortest first; the search stops once a detected path arrives no later
            // than the next candidate's bare geometric length (excesses only add).
            let known_m = best
                .as_ref()
                .filter(|(_, p)| detected(*p))
                .map(|(c, _)| c.arrival_m());
            let mut bound = known_m;
            self.reflections.each(
                world,
                anchor,
                a,
                tag,
                longest_m,
                known_m,
                &mut |r: &Reflection<'_>| {
                    let Some(first) =
                        path_effects(world, params, r.legs[0], a, &r.near_anchor, Some(&mut *rng))
                    else {
                        return bound;
                    };
                    let Some(second) =
                        path_effects(world, params, r.legs[1], &r.near_tag, tag, Some(&mut *rng))
                    else {
                        return bound;
                    };
                    let c = reflected(r, first, second, cir.is_some());
                    let p = candidate_power(&c);
                    bound = keep_better(&mut best, c, p, &detected);
                    bound
                },
            );
        }

        let Some((path, power_dbm)) = best else {
            self.specular = specular;
            return Err(Lost {
                power_dbm: f64::NEG_INFINITY,
                crossed: self.opaque_crossed(world, a, tag),
            });
        };
        if !detected(power_dbm) && cir.is_none() {
            self.specular = specular;
            return Err(Lost {
                power_dbm,
                crossed: path.crossed,
            });
        }

        // Every path's energy for the reported levels: the direct one (if not opaque-blocked) and
        // each reflection, with their mean delays and losses (nothing drawn).
        let mut arrivals = std::mem::take(&mut self.arrivals);
        arrivals.clear();
        arrivals.extend(direct_arrival);
        arrivals.append(&mut edge_arrivals);
        self.edge_arrivals = edge_arrivals;
        if params.reflections {
            self.reflections.each(
                world,
                anchor,
                a,
                tag,
                longest_m,
                None,
                &mut |r: &Reflection<'_>| {
                    if let (Some(first), Some(second)) = (
                        path_effects(world, params, r.legs[0], a, &r.near_anchor, None),
                        path_effects(world, params, r.legs[1], &r.near_tag, tag, None),
                    ) {
                        let c = reflected(r, first, second, cir.is_some());
                        let p = candidate_power(&c);
                        arrivals.push(Arrival {
                            length_m: c.mean_arrival_m(),
                            power_dbm: p,
                        });
                        if cir.is_some() {
                            specular.push((c, p));
                        }
                    }
                    None
                },
            );
        }
        let diffuse = params
            .room
            .map(|room| room.tail(budget.tx_power_dbm, wavelength_m, (tag - a).norm()));
        let levels = levels::reported_levels(
            path.mean_arrival_m(),
            arrivals.iter().copied(),
            diffuse,
            levels::resolution_m(budget.channel.bandwidth_hz()),
        );
        self.arrivals = arrivals;

        // Where the CIR is on, the first path is the one its leading edge belongs to, and the levels
        // are the chip's.
        let (path, power_dbm, levels, cir_record) = match cir {
            None => {
                self.specular = specular;
                (path, power_dbm, levels, None)
            }
            Some(cfg) => {
                let dir = (tag - a).normalize();
                let unobstructed = Candidate {
                    class: LinkClass::Los,
                    length_m: (tag - a).norm(),
                    penetration_m: 0.0,
                    body_m: 0.0,
                    detour_m: 0.0,
                    loss_db: 0.0,
                    phase_rad: 0.0,
                    at_anchor: dir,
                    at_tag: -dir,
                    crossed: Vec::new(),
                };
                // A wall on the direct line stands between the receiver and the transmitter's
                // room: what reaches the receiver's side crosses it, scattered or not, so the
                // diffuse tail is referred to the unobstructed power less the walls' loss (a body or
                // an opaque obstacle, which the room's scattered energy goes round, costs it
                // nothing), and never below the strongest traced path, which brings its own share.
                let walls_dbm = candidate_power(&unobstructed) - self.wall_loss_db(world, a, tag);
                let reference_dbm = specular
                    .iter()
                    .filter(|(c, _)| {
                        c.class == LinkClass::HardNlos || c.class == LinkClass::Diffracted
                    })
                    .map(|(_, p)| *p)
                    .fold(walls_dbm, f64::max);
                let los = path.class == LinkClass::Los;
                let found = self.first_path_in_cir(
                    &cfg,
                    params,
                    &specular,
                    unobstructed,
                    reference_dbm,
                    los,
                    wavelength_m,
                    rng,
                );
                self.specular = specular;
                match found {
                    Ok((path, power_dbm, levels, record)) => {
                        (path, power_dbm, levels, Some(record))
                    }
                    Err(()) => {
                        return Err(Lost {
                            power_dbm,
                            crossed: path.crossed,
                        });
                    }
                }
            }
        };

        // Antenna group delays towards the path at both ends, each in its own frame.
        let antenna_m = anchor_antenna
            .group_delay_m(&(poses.anchor.rotation.inverse() * path.at_anchor))
            + tag_antenna.group_delay_m(&(poses.tag.rotation.inverse() * path.at_tag));
        let level_bias_m = params
            .level_bias
            .as_ref()
            .map_or(0.0, |t| t.bias_m(power_dbm));
        Ok(FirstPath {
            class: path.class,
            delays: PathDelays {
                length_m: path.length_m,
                diffracted: path.class == LinkClass::Diffracted,
                penetration_m: path.penetration_m,
                body_m: path.body_m,
                antenna_m,
                level_bias_m,
            },
            power_dbm,
            levels,
            crossed: path.crossed,
            cir: cir_record,
        })
    }

    /// The CIR of an exchange made of the paths `specular` (with their powers), the environment's
    /// tail scaled to `reference_dbm` (the direct path's power without a body's or an opaque
    /// obstacle's loss, with the walls'; see [`Accumulator::add_tail`]) (a line-of-sight tail where
    /// `los`), and noise; the path its leading edge belongs to with its power, the chip's levels and
    /// the record; `Err` when no edge reaches the threshold or the packet is too weak. An edge in the
    /// diffuse tail, at no geometric path, is a path of the tail's: `unobstructed`'s direction, its
    /// excess length where the edge's pulse peaks.
    #[allow(clippy::too_many_arguments)]
    fn first_path_in_cir(
        &mut self,
        cfg: &CirConfig,
        params: &ChannelParams,
        specular: &[(Candidate, f64)],
        unobstructed: Candidate,
        reference_dbm: f64,
        los: bool,
        wavelength_m: f64,
        rng: &mut dyn RngCore,
    ) -> Result<(Candidate, f64, SignalLevels, CirRecord), ()> {
        let budget = &params.link_budget;
        let acc = &mut self.accumulator;
        acc.start(budget.channel.bandwidth_hz(), budget.prf, cfg.rxpacc);
        let direct_m = unobstructed.length_m;
        // The accumulator's many draws come from a generator of their own, seeded from the exchange's
        // stream: one draw there, and the per-tap draws without its indirection.
        let mut draws = super::cir::cir_rng(rng);
        let sampling = super::cir::sampling_phase(&mut draws);
        let at = |c: &Candidate| Accumulator::position(sampling, c.arrival_m() - direct_m);
        for (c, p) in specular {
            // The carrier's phase over the path's electrical length, and what its reflection or
            // edge adds.
            let phase =
                -std::f64::consts::TAU * (c.arrival_m() / wavelength_m).fract() + c.phase_rad;
            acc.add_path(at(c), *p, phase);
        }
        let direct_at = Accumulator::position(sampling, 0.0);
        // Every path but the first-found direct one is multipath the tail's model already holds.
        let traced_mw: f64 = specular
            .iter()
            .filter(|(c, _)| c.class == LinkClass::HardNlos || c.class == LinkClass::Diffracted)
            .map(|(_, p)| 10f64.powf(p / 10.0))
            .sum();
        if let Some(tail) = cfg.environment.tail(los) {
            let tail = tail.time_scaled(cfg.tail_time_scale);
            acc.add_tail(&tail, direct_at, reference_dbm, traced_mw, &mut draws);
        }
        acc.add_noise(cfg.tap_noise_dbm(), &mut draws);
        let d = acc.diagnose(cfg, budget.prf).ok_or(())?;
        if params.dropouts && !budget.is_detected(d.levels.rx_dbm) {
            return Err(());
        }
        let taken = specular
            .iter()
            .filter(|(c, _)| d.is_edge_of(at(c)))
            .min_by(|x, y| x.0.arrival_m().total_cmp(&y.0.arrival_m()));
        let (path, power) = match taken {
            Some((c, p)) => (c.clone(), *p),
            None => {
                let excess_m = (d.peak_position() - direct_at).max(0.0)
                    * super::twr::SPEED_OF_LIGHT
                    * super::cir::TAP_S;
                let c = Candidate {
                    class: LinkClass::HardNlos,
                    length_m: direct_m + excess_m,
                    ..unobstructed
                };
                (c, d.levels.fp_dbm)
            }
        };
        let record = acc.record(d);
        Ok((path, power, d.levels, record))
    }

    /// Materials of the opaque objects on the direct path `a → t` (for a lost link's record).
    /// What the penetrable obstacles on the direct line `a → t` cost a wave crossing them at normal
    /// incidence (through their thickness along their normal), dB: the diffuse field crosses a wall
    /// at every angle, and its best way through is head on. Every penetrable obstacle counts as a
    /// wall: the world does not say which divide rooms (furniture within one room would leave the
    /// room's scattered energy as it is). Traced now if the direct path's search did not.
    fn wall_loss_db(&mut self, world: &World, a: &Point3<f64>, t: &Point3<f64>) -> f64 {
        if self.crossings_untraced {
            world.trace(a, t, &mut self.crossings);
            self.crossings_untraced = false;
        }
        let dir = t - a;
        self.crossings
            .iter()
            .filter_map(|c| {
                let info = &world.objects()[c.object as usize];
                let material = world.material(info.material);
                (!info.kind.is_human() && !material.opaque).then(|| {
                    let te =
                        fresnel::te_fraction(&dir, &c.entry_normal, &fresnel::ANTENNA_POLARISATION);
                    material.penetration_loss_db(c.thickness_m() * c.cos_incidence(&dir), 1.0, te)
                })
            })
            .sum()
    }

    fn opaque_crossed(
        &mut self,
        world: &World,
        a: &Point3<f64>,
        t: &Point3<f64>,
    ) -> Vec<(MaterialId, f64)> {
        if self.crossings_untraced {
            world.trace(a, t, &mut self.crossings);
            self.crossings_untraced = false;
        }
        self.crossings
            .iter()
            .map(|c| (world.objects()[c.object as usize].material, c.thickness_m()))
            .collect()
    }

    /// The candidates bending around the edges of the opaque obstacles on the direct path `a → t`
    /// (traced now if the direct path's search did not), with their powers, into `out`. A path blocked
    /// by another opaque obstacle makes the paths go around it too, up to [`MAX_BLOCKER_GROWTH`]
    /// times. Paths are tried shortest first; those longer than `limits.longest_m`, those too weak to
    /// be detected before anything along them is counted, and those no earlier than a detected one
    /// already found are not traced.
    #[allow(clippy::too_many_arguments)]
    fn diffracted_paths(
        &mut self,
        params: &ChannelParams,
        world: &World,
        a: &Point3<f64>,
        t: &Point3<f64>,
        limits: &EdgeLimits<'_>,
        rng: &mut dyn RngCore,
        out: &mut Vec<(Candidate, f64)>,
    ) {
        if self.crossings_untraced {
            world.trace(a, t, &mut self.crossings);
            self.crossings_untraced = false;
        }
        let mut blockers: Vec<ObjectId> = self
            .crossings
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

    /// The direct path of anchor `anchor`, unless an opaque obstacle blocks it.
    fn direct_path(
        &mut self,
        params: &ChannelParams,
        world: &World,
        anchor: usize,
        a: &Point3<f64>,
        t: &Point3<f64>,
        rng: &mut dyn RngCore,
    ) -> Option<Candidate> {
        if self.direct_blockers.len() <= anchor {
            self.direct_blockers
                .resize_with(anchor + 1, Default::default);
        }
        let blocker = &mut self.direct_blockers[anchor];
        // With no body on the path, an opaque crossing anywhere makes `path_effects` give up before it
        // draws anything: if the trace would list what blocked this link last time, the path is blocked
        // and the trace (a walk of every mesh it crosses) is not needed.
        self.crossings_untraced =
            world.trace_crosses(a, t, blocker) && !world.trace_crosses_a_person(a, t);
        if self.crossings_untraced {
            return None;
        }
        let mut crossings = std::mem::take(&mut self.crossings);
        world.trace(a, t, &mut crossings);
        let along = path_effects(world, params, &crossings, a, t, Some(rng));
        self.crossings = crossings;
        let Some(along) = along else {
            world.remember_blocker(a, t, blocker);
            return None;
        };
        *blocker = Blocker::default();
        let dir = (t - a).normalize();
        Some(Candidate {
            class: along.class(LinkClass::Los),
            length_m: (t - a).norm(),
            penetration_m: along.penetration_m,
            body_m: along.body_m,
            detour_m: along.detour_m,
            loss_db: along.loss_db,
            phase_rad: 0.0,
            at_anchor: dir,
            at_tag: -dir,
            crossed: along.crossed,
        })
    }
}

/// A reflection's candidate path from the effects along its two legs, with the phase the reflection
/// adds where `phased` (the channel impulse response is on).
fn reflected(r: &Reflection<'_>, first: Along, second: Along, phased: bool) -> Candidate {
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
struct Along {
    penetration_m: f64,
    /// Creeping detours and drawn tails.
    body_m: f64,
    /// The creeping detours alone.
    detour_m: f64,
    loss_db: f64,
    soft: bool,
    body: bool,
    crossed: Vec<(MaterialId, f64)>,
}

impl Along {
    /// Adds the effects of the next stretch.
    fn add(&mut self, next: Along) {
        self.penetration_m += next.penetration_m;
        self.body_m += next.body_m;
        self.detour_m += next.detour_m;
        self.loss_db += next.loss_db;
        self.soft |= next.soft;
        self.body |= next.body;
        self.crossed.extend(next.crossed);
    }

    fn class(&self, clear: LinkClass) -> LinkClass {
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
fn path_effects(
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
        let dir = b - a;
        let cos = c.cos_incidence(&dir);
        let te = fresnel::te_fraction(&dir, &c.entry_normal, &fresnel::ANTENNA_POLARISATION);
        along.penetration_m += material.penetration_excess_m(t, cos);
        along.loss_db += material.penetration_loss_db(t, cos, te);
        along.soft = true;
        along.crossed.push((info.material, t));
    }
    Some(along)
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
