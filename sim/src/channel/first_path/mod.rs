//! The first-path search of one exchange: the direct path (through soft materials and around bodies)
//! unless an opaque obstacle blocks it or it arrives too weak, else the earliest detected first-order
//! reflection; and what follows from the path before the clocks run (its power, the reported levels,
//! the antennas' group delays, the level bias).

mod along;
mod diffracted;

use along::{path_effects, reflected};
use diffracted::EdgeLimits;

use super::cir::{Accumulator, CirConfig, CirRecord};
use super::components::PathDelays;
use super::levels::{self, Arrival};
use super::materials::MaterialId;
use super::outcome::LinkClass;
use super::reflections::{Reflection, ReflectionSearch};
use super::twr::SPEED_OF_LIGHT;
use crate::scenario::channel::ChannelParams;
use crate::world::{Blocker, Crossing, EdgePaths, World};
use nalgebra::{Point3, Vector3};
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
                let crossings = self.direct_crossings(world, a, tag);
                let walls_dbm =
                    candidate_power(&unobstructed) - along::wall_loss_db(world, crossings, a, tag);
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

    /// The crossings of the direct path `a → t`, traced now if the direct path's search did not.
    fn direct_crossings(&mut self, world: &World, a: &Point3<f64>, t: &Point3<f64>) -> &[Crossing] {
        if self.crossings_untraced {
            world.trace(a, t, &mut self.crossings);
            self.crossings_untraced = false;
        }
        &self.crossings
    }

    /// Materials of the objects on the direct path `a → t` (for a lost link's record).
    fn opaque_crossed(
        &mut self,
        world: &World,
        a: &Point3<f64>,
        t: &Point3<f64>,
    ) -> Vec<(MaterialId, f64)> {
        self.direct_crossings(world, a, t)
            .iter()
            .map(|c| (world.objects()[c.object as usize].material, c.thickness_m()))
            .collect()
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
