//! The error assembly: from the first path found and the simulated TWR exchange to the range a
//! DW1000 reports and its error split by cause. Pure: nothing is drawn or traced here.

use super::outcome::ErrorComponents;
use super::twr::TwrOutcome;

/// The delays of an exchange's first path before the clocks run, m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct PathDelays {
    /// Geometric length of the path (the straight link, a reflection's two legs, or the legs around
    /// edges).
    pub length_m: f64,
    /// True when the path bends around edges (its extra length is diffraction's, not reflection's).
    pub diffracted: bool,
    /// Slower propagation through soft materials.
    pub penetration_m: f64,
    /// Creeping around bodies, detour and drawn tail.
    pub body_m: f64,
    /// Group delays of both antennas towards the path.
    pub antenna_m: f64,
    /// Leading-edge bias at the path's received level.
    pub level_bias_m: f64,
}

impl PathDelays {
    /// c × the one-way delay the clocks time, m.
    pub fn one_way_m(&self) -> f64 {
        self.length_m + self.penetration_m + self.body_m + self.antenna_m + self.level_bias_m
    }
}

/// The per-pair error of one exchange, m: the table's fixed bias and this exchange's noise draw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct PairError {
    pub bias_m: f64,
    pub noise_m: f64,
}

/// The reported range and its error components, for a link of true length `true_range_m` whose first
/// path has `delays`, timed by `twr` (run on `delays.one_way_m()`) and offset by the pair's error.
///
/// Away from zero the components add up to the error: `range − true_range = components.total()`.
/// A DW1000 never reports a negative distance, so a range that would be negative is 0.
pub(super) fn assemble(
    true_range_m: f64,
    delays: &PathDelays,
    twr: &TwrOutcome,
    pair: PairError,
) -> (f64, ErrorComponents) {
    let components = ErrorComponents {
        penetration_m: delays.penetration_m,
        body_m: delays.body_m,
        reflection_m: if delays.diffracted {
            0.0
        } else {
            delays.length_m - true_range_m
        },
        diffraction_m: if delays.diffracted {
            delays.length_m - true_range_m
        } else {
            0.0
        },
        antenna_m: delays.antenna_m,
        level_bias_m: delays.level_bias_m,
        clock_m: twr.clock_m,
        antenna_delay_m: twr.antenna_delay_m,
        quantisation_m: twr.quantisation_m,
        jitter_m: twr.jitter_m,
        pair_bias_m: pair.bias_m,
        pair_noise_m: pair.noise_m,
    };
    let range_m = (twr.range_m + pair.bias_m + pair.noise_m).max(0.0);
    (range_m, components)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::channel::twr::{self, DeviceClock, SPEED_OF_LIGHT, TwrScheme, TwrTiming};

    fn timing(scheme: TwrScheme, tick_s: f64) -> TwrTiming {
        TwrTiming {
            scheme,
            reply_time_s: 290e-6,
            final_reply_time_s: 290e-6,
            tick_s,
        }
    }

    /// A reflected path through a wall, by hand: a 5 m link whose first path is a 6.2 m wall bounce
    /// crossing 0.1 m of εr = 4 glass (0.1 m of delay), with perfect clocks on a continuous timebase.
    #[test]
    fn a_hand_computed_reflection_through_glass() {
        let delays = PathDelays {
            length_m: 6.2,
            diffracted: false,
            penetration_m: 0.1 * (4f64.sqrt() - 1.0),
            body_m: 0.0,
            antenna_m: 0.012,
            level_bias_m: -0.03,
        };
        let out = twr::exchange(
            &timing(TwrScheme::DsTwr, 0.0),
            &DeviceClock::ideal(),
            &DeviceClock::ideal(),
            delays.one_way_m() / SPEED_OF_LIGHT,
            &[0.0; 3],
        )
        .unwrap();
        let pair = PairError {
            bias_m: 0.05,
            noise_m: -0.01,
        };
        let (range, c) = assemble(5.0, &delays, &out, pair);
        assert!((c.reflection_m - 1.2).abs() < 1e-12);
        assert!((c.penetration_m - 0.1).abs() < 1e-12);
        assert!(c.clock_m.abs() < 1e-9 && c.quantisation_m.abs() < 1e-9);
        assert!((range - (6.2 + 0.1 + 0.012 - 0.03 + 0.05 - 0.01)).abs() < 1e-9);
    }

    #[test]
    fn a_range_that_would_be_negative_is_zero() {
        let delays = PathDelays {
            length_m: 0.05,
            ..PathDelays::default()
        };
        let out = twr::exchange(
            &timing(TwrScheme::SsTwr, 0.0),
            &DeviceClock::ideal(),
            &DeviceClock::ideal(),
            delays.one_way_m() / SPEED_OF_LIGHT,
            &[0.0; 2],
        )
        .unwrap();
        let pair = PairError {
            bias_m: -0.3,
            noise_m: 0.0,
        };
        assert_eq!(assemble(0.05, &delays, &out, pair).0, 0.0);
    }

    proptest! {
        #![proptest_config(crate::proptest_config::seeded(2000))]
        /// Away from zero the components account for the whole error, whatever the clocks, jitter,
        /// tick and scheme: nothing is lost or counted twice between the path and the firmware. (A
        /// short SS-TWR range with clocks 40 ppm apart reads up to 1.8 m short and is clamped at
        /// zero, which `a_range_that_would_be_negative_is_zero` covers.)
        #[test]
        fn the_components_add_up_to_the_error(
            true_range in 0.5f64..80.0,
            excess in 0.0f64..3.0,
            penetration in 0.0f64..0.4,
            body in 0.0f64..0.5,
            antenna in -0.05f64..0.05,
            level in -0.3f64..0.3,
            offsets in (-20e-6f64..20e-6, -20e-6f64..20e-6),
            delay_errors in (-1e-9f64..1e-9, -1e-9f64..1e-9),
            jitter in proptest::array::uniform3(-2e-10f64..2e-10),
            ds in any::<bool>(),
            tick in prop_oneof![Just(0.0), Just(15.65e-12)],
            pair in (-0.2f64..0.2, -0.1f64..0.1),
            diffracted in any::<bool>(),
        ) {
            let delays = PathDelays {
                length_m: true_range + excess,
                diffracted,
                penetration_m: penetration,
                body_m: body,
                antenna_m: antenna,
                level_bias_m: level,
            };
            let scheme = if ds { TwrScheme::DsTwr } else { TwrScheme::SsTwr };
            let out = twr::exchange(
                &timing(scheme, tick),
                &DeviceClock::new(offsets.0, delay_errors.0),
                &DeviceClock::new(offsets.1, delay_errors.1),
                delays.one_way_m() / SPEED_OF_LIGHT,
                &jitter[..scheme.receptions()],
            )
            .unwrap();
            let pair = PairError { bias_m: pair.0, noise_m: pair.1 };
            let (range, c) = assemble(true_range, &delays, &out, pair);
            prop_assume!(range > 0.0);
            prop_assert!((range - true_range - c.total()).abs() < 1e-9,
                "range {range}, true {true_range}, components {}", c.total());
            // The path's extra length is the reflection's or the diffraction's, never both.
            let (mine, other) = if diffracted {
                (c.diffraction_m, c.reflection_m)
            } else {
                (c.reflection_m, c.diffraction_m)
            };
            prop_assert!((mine - excess).abs() < 1e-9 && other == 0.0);
        }
    }
}
