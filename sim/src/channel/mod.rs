//! The UWB channel: what one anchor–tag exchange measures, evaluated on the world at that instant.
//!
//! For each exchange the first detected path is found geometrically (direct, through soft materials,
//! around a body, around an opaque obstacle's edges, or reflected once), and every error it carries is
//! computed by a small model of its own, each citing its source:
//!
//! | component | model | file |
//! |---|---|---|
//! | penetration delay and loss | refracted: t·(√(εr − sin²θ) − cos θ); ITU-R P.2040 absorption + Fresnel | [`materials`], [`fresnel`] |
//! | body shadowing | creeping path around a cylinder + exponential tail | [`body`] |
//! | reflection excess | first-order image method; Fresnel TE/TM loss | [`crate::world::Reflector`], [`fresnel`] |
//! | diffraction excess and loss | taut string around the edges; knife-edge J(ν) at Bullington's edge (ITU-R P.526) | [`diffraction`] |
//! | antenna group delay and gain | smooth pattern in each antenna's own frame | [`antenna`] |
//! | received-level bias, drop-outs | log-distance link budget, APS011 table, sensitivity | [`link_budget`] |
//! | clock drift, antenna-delay error, quantisation, jitter | simulated SS/DS-TWR timestamps | [`twr`] |
//! | per-pair bias and noise | a table (the paper's Table 1 is one) | [`crate::scenario::channel`] |
//! | channel impulse response, DW1000 diagnostics, leading-edge detection (on demand) | traced paths + IEEE 802.15.4a tail (Molisch et al. 2006); DW1000 user manual §4.7 | [`cir`] |

pub mod antenna;
mod averaged_report;
pub mod body;
pub mod cir;
mod components;
pub mod diffraction;
mod first_path;
pub mod fresnel;
mod index_hasher;
pub mod levels;
pub mod link_budget;
mod links;
pub mod materials;
mod outcome;
mod reflections;
mod still;
pub mod twr;

pub use links::{Channel, Devices, LinkPoses};
pub use outcome::{ErrorComponents, LinkClass, LinkOutcome};
