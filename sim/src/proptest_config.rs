//! The property tests' configuration: seeded and file-free, so every run on every machine tries the
//! same cases (a failure found once is found again, and CI does not pass or fail by chance).

use proptest::test_runner::{Config, RngSeed};

/// `cases` cases from a fixed seed, with no failure files written.
pub fn seeded(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5EED_5117),
        failure_persistence: None,
        ..Config::default()
    }
}
