//! uwbsim: a physics-based UWB ranging simulator and localization workbench for robots that follow a
//! person.
//!
//! A [`scenario::Scenario`] (a world file, validated on load) becomes a rapier3d [`world::World`]; for
//! every anchor–tag exchange the [`channel`] finds the first detected path with parry ray casts and
//! adds each physical error (penetration, body shadowing, diffraction, reflections, antenna pattern,
//! clock drift under two-way ranging, received-level bias), reporting what a DW1000 reports beside the
//! range (its received and first-path levels). A [`run::Simulation`] feeds the ranges to the
//! estimators of [`uwb_localize`] (built-in ones by name, or your own `impl Estimator`), and tells an
//! [`run::Observer`] of every exchange and update: [`run::RunReport`] collects error statistics,
//! `record::Recorder` writes MCAP for Foxglove (and, with the `live` feature, streams it live).
//! `replay` re-estimates recordings and real logs, `study` runs seeded parameter sweeps in
//! parallel, `paper` reproduces Bae et al. (Sensors 2022), and `validate` compares the channel
//! with measured data.
//!
//! ```no_run
//! use uwb_sim::run::{RunReport, Simulation};
//! use uwb_sim::scenario::Scenario;
//!
//! let scenario = Scenario::load("worlds/hall_follow.toml".as_ref())?;
//! let mut sim = Simulation::new(&scenario, 1)?;
//! let mut report = RunReport::for_methods(sim.method_names());
//! sim.run(10.0, &mut report);
//! report.write_table(&mut std::io::stdout())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The crate's `examples/` (run by CI) simulate a world in code (`simulate_world`), add an estimator
//! of one's own (`custom_estimator`) and record, read back and replay a run (`read_recording`). Long
//! jobs take an [`interrupt::CancelToken`].
//!
//! Features. With `default-features = false` the crate is the simulator alone ([`scenario`],
//! [`world`], [`channel`], [`run`]), without clap, MCAP, rayon or the plotting stack. Each part of
//! the workbench is a feature, and the defaults (`cli`, `live`) turn them all on:
//!
//! | feature | adds |
//! |---|---|
//! | `record` | `record`: MCAP recordings with Foxglove's schemas, written and read |
//! | `live` | `record::live`: the run streamed to Foxglove over its WebSocket protocol |
//! | `replay` | `replay`: re-estimating recordings and real measured logs |
//! | `study` | `study`: seeded parameter studies in parallel, with tables and plots |
//! | `paper` | `paper` and `validate`: the paper's reproduction, the channel against measured data |
//! | `signals` | `interrupt::watch`: Ctrl-C and SIGTERM cancel a job's token |
//! | `cli` | `cli`: the `uwbsim` command line (all of the above but `live`) |

// The simulator: always built.
pub mod channel;
pub mod data;
pub mod follow;
pub mod interrupt;
pub mod output;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod stats;
pub mod world;

#[cfg(test)]
mod proptest_config;

// The workbench around it, one feature each (see the crate's Cargo.toml).
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "paper")]
pub mod paper;
#[cfg(feature = "record")]
pub mod record;
#[cfg(feature = "replay")]
pub mod replay;
#[cfg(feature = "study")]
pub mod study;
#[cfg(feature = "paper")]
pub mod validate;
