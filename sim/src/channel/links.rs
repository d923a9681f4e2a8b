//! One exchange: find the first detected path (or take a still link's from the cache), run the
//! clocks through the TWR exchange on its delay, and assemble the reported range and its errors.

use super::averaged_report::Window;
use super::components::{self, PairError};
use super::first_path::{FirstPath, FirstPathSearch, Lost};
use super::outcome::{ErrorComponents, LinkClass, LinkOutcome};
use super::still::{StillLinks, WatchedRng};
use super::twr::{self, DeviceClock, SPEED_OF_LIGHT, TwrScheme, TwrTiming};
use crate::scenario::channel::ChannelParams;
use crate::world::World;
use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Antenna poses of one exchange: world_from_antenna for both ends. Antenna frame: x boresight, z along
/// the module's long axis (see [`super::antenna`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPoses {
    /// world_from_anchor_antenna.
    pub anchor: Isometry3<f64>,
    /// world_from_tag_antenna.
    pub tag: Isometry3<f64>,
}

impl LinkPoses {
    /// Both antennas upright at `anchor` and `tag` (world frame), boresights facing each other along the
    /// link's horizontal direction: how test ranges are usually taken.
    pub fn facing(anchor: Point3<f64>, tag: Point3<f64>) -> Self {
        let yaw = (tag.y - anchor.y).atan2(tag.x - anchor.x);
        let at = |p: Point3<f64>, yaw: f64| {
            Isometry3::from_parts(
                p.coords.into(),
                nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            )
        };
        Self {
            anchor: at(anchor, yaw),
            tag: at(tag, yaw + std::f64::consts::PI),
        }
    }
}

/// Clocks of the devices: one per anchor and the tag, each with its last update time; and per anchor
/// the window of the firmware's averaged report.
#[derive(Debug, Clone)]
pub struct Devices {
    anchors: Vec<(DeviceClock, f64)>,
    tag: (DeviceClock, f64),
    reports: Vec<Window>,
}

impl Devices {
    /// Forgets anchor `anchor`'s last exchange in its averaged report: the exchange was lost after
    /// the channel (interference, collisions), so the firmware never received it.
    pub(crate) fn forget_last_report(&mut self, anchor: usize) {
        if let Some(w) = self.reports.get_mut(anchor) {
            w.forget_last();
        }
    }

    /// Draws the devices of a run.
    pub fn draw(params: &ChannelParams, anchors: usize, rng: &mut impl Rng) -> Self {
        Self {
            anchors: (0..anchors)
                .map(|_| (DeviceClock::draw(&params.clock, rng), 0.0))
                .collect(),
            tag: (DeviceClock::draw(&params.clock, rng), 0.0),
            reports: vec![Window::default(); anchors],
        }
    }
}

/// The channel of a run: its parameters, the first-path search and the still-link cache.
#[derive(Debug, Clone)]
pub struct Channel {
    params: ChannelParams,
    timing: TwrTiming,
    /// Exchanges each reported range is the mean of (1: its own).
    average_of: usize,
    search: FirstPathSearch,
    still: StillLinks,
}

impl Channel {
    /// A channel with `params` and TWR timing from the ranging configuration.
    pub fn new(
        params: ChannelParams,
        scheme: TwrScheme,
        reply_time_s: f64,
        final_reply_time_s: f64,
    ) -> Self {
        let timing = TwrTiming {
            scheme,
            reply_time_s,
            final_reply_time_s,
            tick_s: params.timestamp_tick_s,
        };
        Self {
            params,
            timing,
            average_of: 1,
            search: FirstPathSearch::default(),
            still: StillLinks::default(),
        }
    }

    /// The channel a scenario describes: its `[channel]` resolved, with its `[ranging]` timing.
    pub fn for_scenario(config: &crate::scenario::ScenarioConfig) -> Self {
        let r = &config.ranging;
        Self::new(
            config.channel.resolve(),
            r.scheme,
            r.reply_time_s,
            r.final_reply_time_s,
        )
        .averaging(r.average_of)
    }

    /// The same channel reporting each range as the mean of its pair's last `n` exchanges (see
    /// [`super::averaged_report`]); 0 or 1 reports each exchange's own.
    pub fn averaging(mut self, n: usize) -> Self {
        self.average_of = n.max(1);
        self
    }

    /// The same channel without the still-link cache: every exchange searches.
    #[cfg(test)]
    pub(super) fn uncached(mut self) -> Self {
        self.still = StillLinks::disabled();
        self
    }

    /// The resolved parameters.
    pub fn params(&self) -> &ChannelParams {
        &self.params
    }

    /// Evaluates one exchange of anchor `anchor` at time `t` on the world as it is now.
    ///
    /// `anchor` indexes `devices` (and the per-pair error table); it must be below the number of anchors
    /// the devices were drawn for, which the callers derive from the same layout.
    pub fn exchange(
        &mut self,
        world: &World,
        anchor: usize,
        poses: &LinkPoses,
        t: f64,
        devices: &mut Devices,
        rng: &mut impl Rng,
    ) -> LinkOutcome {
        let a = Point3::from(poses.anchor.translation.vector);
        let tag = Point3::from(poses.tag.translation.vector);
        let true_range_m = (tag - a).norm();
        let lost = |lost: Lost| LinkOutcome {
            anchor,
            t,
            range_m: None,
            true_range_m,
            class: LinkClass::Lost,
            components: ErrorComponents::default(),
            first_path_power_dbm: lost.power_dbm,
            levels: None,
            crossed: lost.crossed,
            path_length_m: 0.0,
            cir: None,
        };
        let key = self.still.key(anchor, world, poses);
        let first = match self.still.get(anchor, &key) {
            Some(first) => first,
            None => {
                let mut watched = WatchedRng::new(rng);
                let found = self
                    .search
                    .find(&self.params, world, anchor, poses, &mut watched);
                let drew = watched.drew();
                match found {
                    Ok(first) => {
                        self.still.remember(anchor, key, Some(&first), drew);
                        first
                    }
                    Err(why) => {
                        self.still.remember(anchor, key, None, drew);
                        return lost(why);
                    }
                }
            }
        };
        let FirstPath {
            class,
            delays,
            power_dbm,
            levels,
            crossed,
            cir,
        } = first;

        // Clocks advance by the time since each device's last exchange, then the exchange is simulated
        // through its timestamps; the tag initiates, the anchor responds (DWM1001 TWR).
        let clock = self.params.clock;
        let (anchor_clock, anchor_t) = &mut devices.anchors[anchor];
        anchor_clock.advance(t - *anchor_t, &clock, rng);
        *anchor_t = t;
        let (tag_clock, tag_t) = &mut devices.tag;
        tag_clock.advance(t - *tag_t, &clock, rng);
        *tag_t = t;
        let jitter: [f64; 3] = match self.jitter_per_reception_s(power_dbm) {
            Some(sd) => std::array::from_fn(|_| {
                let z: f64 = StandardNormal.sample(rng);
                z * sd
            }),
            None => [0.0; 3],
        };
        let outcome = twr::exchange(
            &self.timing,
            &devices.tag.0,
            &devices.anchors[anchor].0,
            delays.one_way_m() / SPEED_OF_LIGHT,
            &jitter[..self.timing.scheme.receptions()],
        );
        let Ok(mut outcome) = outcome else {
            // Only non-finite or negative delays fail, which the geometry cannot produce; treat as lost.
            return lost(Lost { power_dbm, crossed });
        };

        let table = &self.params.pair_error;
        let mut pair = PairError {
            bias_m: table.common_bias_m + table.bias_m.get(anchor).copied().unwrap_or(0.0),
            noise_m: table.sd_m.get(anchor).map_or(0.0, |sd| {
                let z: f64 = StandardNormal.sample(rng);
                z * sd
            }),
        };
        if self.average_of > 1 {
            devices.reports[anchor].average(&mut outcome, &mut pair, self.average_of);
        }
        let (range, components) = components::assemble(true_range_m, &delays, &outcome, pair);
        LinkOutcome {
            anchor,
            t,
            range_m: Some(range),
            true_range_m,
            class,
            components,
            first_path_power_dbm: power_dbm,
            levels: Some(levels),
            crossed,
            path_length_m: delays.length_m,
            cir: cir.map(Box::new),
        }
    }

    /// Per-reception timestamp jitter SD, seconds, scaled so the range noise has the SD of the noise
    /// model: SS-TWR averages 2 receptions (range noise c·(j0 + j1)/2), DS-TWR ≈ c·(j0 + 2j1 + j2)/4
    /// (factors derived in [`twr`]). `None` without a noise model (nothing is drawn then).
    fn jitter_per_reception_s(&self, power_dbm: f64) -> Option<f64> {
        let noise = self.params.noise.as_ref()?;
        let range_sd = noise.sd_at(power_dbm);
        Some(
            match self.timing.scheme {
                TwrScheme::SsTwr => range_sd * std::f64::consts::SQRT_2,
                TwrScheme::DsTwr => range_sd * 4.0 / 6f64.sqrt(),
            } / SPEED_OF_LIGHT,
        )
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    use super::*;
    use crate::rng::stream_rng;
    use crate::scenario::Scenario;

    /// The still-link cache is only a cache: along a run of each world, with links held still for
    /// several exchanges in a row (where it answers), every outcome and the random stream after it
    /// are those of a channel that searches every time. Among the paths it answers with are
    /// reflections and LOS paths; body-blocked ones (which draw) are searched every time.
    #[test]
    fn still_links_give_the_outcomes_of_a_fresh_search() {
        let mut classes_answered = std::collections::BTreeMap::new();
        for name in ["office", "warehouse", "hall_follow"] {
            let path = format!("{}/../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
            let scenario = Scenario::load(path.as_ref()).unwrap();
            let mut world = World::build(&scenario).unwrap();
            let mut cached = Channel::for_scenario(&scenario.config);
            let mut fresh = Channel::for_scenario(&scenario.config).uncached();
            let anchors = [[0.25, 0.2], [0.25, -0.2], [-0.25, 0.2], [-0.25, -0.2]];
            let mut draw = stream_rng(7, 0, 0);
            let mut devices_c = Devices::draw(cached.params(), anchors.len(), &mut draw);
            let mut devices_f = devices_c.clone();
            let (mut rng_c, mut rng_f) = (stream_rng(7, 0, 1), stream_rng(7, 0, 1));
            let duration = &scenario.config.duration_s.min(30.0);
            for step in 0..(duration / 0.5) as usize {
                let t = step as f64 * 0.5;
                world.advance_to(t);
                let robot = world.world_from_robot();
                let person = world.world_from_person();
                let tag = person * Point3::new(0.25, 0.1, 1.0);
                for rep in 0..4 {
                    for (i, [x, y]) in anchors.iter().enumerate() {
                        let a = robot * Point3::new(*x, *y, 0.6);
                        let yaw = (tag.y - a.y).atan2(tag.x - a.x);
                        let poses = LinkPoses {
                            anchor: Isometry3::from_parts(
                                Translation3::from(a.coords),
                                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
                            ),
                            tag: Isometry3::from_parts(
                                Translation3::from(tag.coords),
                                person.rotation,
                            ),
                        };
                        let key = cached.still.key(i, &world, &poses);
                        let answered = cached.still.get(i, &key).is_some();
                        let te = t + 0.01 * rep as f64;
                        let c = cached.exchange(&world, i, &poses, te, &mut devices_c, &mut rng_c);
                        let f = fresh.exchange(&world, i, &poses, te, &mut devices_f, &mut rng_f);
                        assert_eq!(c, f, "{name}: t {te}, anchor {i}");
                        if answered {
                            *classes_answered.entry(c.class).or_insert(0) += 1;
                        }
                    }
                }
                assert_eq!(
                    rng_c.random::<u64>(),
                    rng_f.random::<u64>(),
                    "{name}: t {t}"
                );
            }
        }
        assert!(
            classes_answered.get(&LinkClass::Los).copied().unwrap_or(0) > 50
                && classes_answered
                    .get(&LinkClass::HardNlos)
                    .copied()
                    .unwrap_or(0)
                    > 0
                && !classes_answered.contains_key(&LinkClass::BodyBlocked),
            "the cache should answer LOS and reflected paths, never body-blocked ones: {classes_answered:?}"
        );
    }
}
