//! What an exchange reports: its link class, its range with the error split by cause, and the first
//! path's power and materials.

use serde::Serialize;
use uwb_localize::SignalLevels;

use super::materials::MaterialId;

/// The closed set of link conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum LinkClass {
    /// Nothing between anchor and tag.
    Los,
    /// The direct path crosses soft materials (walls, glass, wood) and is delayed by them.
    SoftNlos,
    /// A person's body is in the way: the first path creeps around it.
    BodyBlocked,
    /// An opaque obstacle blocks the direct path: the first detected path bends around its edges.
    Diffracted,
    /// An opaque obstacle blocks the direct path (or it is too weak): the first detected path is a
    /// reflection.
    HardNlos,
    /// No path is strong enough: the exchange fails.
    Lost,
}

impl LinkClass {
    /// Name as in CSV files and recordings.
    pub fn name(self) -> &'static str {
        match self {
            Self::Los => "los",
            Self::SoftNlos => "soft_nlos",
            Self::BodyBlocked => "body_blocked",
            Self::Diffracted => "diffracted",
            Self::HardNlos => "hard_nlos",
            Self::Lost => "lost",
        }
    }

    /// True for the NLOS classes: soft NLOS, body-blocked, diffracted and hard NLOS (not LOS, not
    /// lost).
    pub fn is_nlos(self) -> bool {
        matches!(
            self,
            Self::SoftNlos | Self::BodyBlocked | Self::Diffracted | Self::HardNlos
        )
    }

    /// The class named `name` (as [`LinkClass::name`] writes it).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Every class, in order.
    pub const ALL: [LinkClass; 6] = [
        Self::Los,
        Self::SoftNlos,
        Self::BodyBlocked,
        Self::Diffracted,
        Self::HardNlos,
        Self::Lost,
    ];
}

/// The error of a range split into its causes, metres. Their sum is range − true range.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorComponents {
    /// Slower propagation through soft materials.
    pub penetration_m: f64,
    /// Creeping around bodies (geometric detour plus stochastic tail).
    pub body_m: f64,
    /// Extra length of a reflected first path.
    pub reflection_m: f64,
    /// Extra length of a first path bent around obstacles' edges (absent from recordings made before
    /// diffraction was modelled: 0).
    #[serde(default)]
    pub diffraction_m: f64,
    /// Antenna group delays of both ends towards the path.
    pub antenna_m: f64,
    /// Received-level bias of leading-edge detection (APS011).
    pub level_bias_m: f64,
    /// Crystal offsets under the TWR scheme.
    pub clock_m: f64,
    /// Antenna-delay calibration errors.
    pub antenna_delay_m: f64,
    /// Timestamp quantisation.
    pub quantisation_m: f64,
    /// Leading-edge jitter.
    pub jitter_m: f64,
    /// Fixed per-pair bias.
    pub pair_bias_m: f64,
    /// Per-pair extra noise.
    pub pair_noise_m: f64,
}

impl ErrorComponents {
    /// Sum of the components, m.
    pub fn total(&self) -> f64 {
        self.penetration_m
            + self.body_m
            + self.reflection_m
            + self.diffraction_m
            + self.antenna_m
            + self.level_bias_m
            + self.clock_m
            + self.antenna_delay_m
            + self.quantisation_m
            + self.jitter_m
            + self.pair_bias_m
            + self.pair_noise_m
    }

    /// Every component through `f` (e.g. rounded for a recording).
    pub fn map(&self, f: impl Fn(f64) -> f64) -> Self {
        Self {
            penetration_m: f(self.penetration_m),
            body_m: f(self.body_m),
            reflection_m: f(self.reflection_m),
            diffraction_m: f(self.diffraction_m),
            antenna_m: f(self.antenna_m),
            level_bias_m: f(self.level_bias_m),
            clock_m: f(self.clock_m),
            antenna_delay_m: f(self.antenna_delay_m),
            quantisation_m: f(self.quantisation_m),
            jitter_m: f(self.jitter_m),
            pair_bias_m: f(self.pair_bias_m),
            pair_noise_m: f(self.pair_noise_m),
        }
    }

    /// Names and values in CSV order.
    pub fn fields(&self) -> [(&'static str, f64); 12] {
        [
            ("penetration_m", self.penetration_m),
            ("body_m", self.body_m),
            ("reflection_m", self.reflection_m),
            ("diffraction_m", self.diffraction_m),
            ("antenna_m", self.antenna_m),
            ("level_bias_m", self.level_bias_m),
            ("clock_m", self.clock_m),
            ("antenna_delay_m", self.antenna_delay_m),
            ("quantisation_m", self.quantisation_m),
            ("jitter_m", self.jitter_m),
            ("pair_bias_m", self.pair_bias_m),
            ("pair_noise_m", self.pair_noise_m),
        ]
    }
}

/// What one exchange measured, with the truth behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkOutcome {
    /// Anchor index.
    pub anchor: usize,
    /// Time of the exchange, s.
    pub t: f64,
    /// Reported range, m; `None` when lost.
    pub range_m: Option<f64>,
    /// Straight-line distance between the antennas, m.
    pub true_range_m: f64,
    /// Link condition.
    pub class: LinkClass,
    /// Error split (zero when lost).
    pub components: ErrorComponents,
    /// Estimated received power of the first detected path, dBm (of the best path when lost).
    pub first_path_power_dbm: f64,
    /// What the receiver reports beside the range: received level RX_POWER and first-path level
    /// FP_POWER (see [`super::levels`]); `None` when nothing was received.
    pub levels: Option<SignalLevels>,
    /// Materials the first path crossed (soft ones, and the opaque ones that blocked the direct path),
    /// with thickness, m.
    pub crossed: Vec<(MaterialId, f64)>,
    /// Geometric length of the first path, m.
    pub path_length_m: f64,
    /// The accumulator window and the chip's diagnostics, where the CIR is on.
    pub cir: Option<Box<super::cir::CirRecord>>,
}
