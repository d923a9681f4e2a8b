//! `[channel]`: the radio channel as a named preset plus optional overrides.

use serde::Deserialize;

use crate::channel::antenna::AntennaModel;
use crate::channel::body::BodyModel;
use crate::channel::cir::CirConfig;
use crate::channel::levels::Room;
use crate::channel::link_budget::{LinkBudget, Prf, RangeBiasTable, UwbChannel, dw1000_range_bias};
use crate::channel::twr::{ClockParams, DW1000_TICK_S};

/// A named channel preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChannelPreset {
    /// The paper's simulation (Sec. 3.1.1, Table 1): per-anchor Gaussian range error only (means −10,
    /// −180, 56, −29 mm, SD 50 mm), ideal clocks, isotropic antennas, no level-dependent bias, no
    /// drop-outs. Geometry still applies: obstacles and bodies still delay or block links.
    Ideal,
    /// A DW1000/DWM1001 on channel 5, 16 MHz PRF, DS-TWR: APS011 range bias from a log-distance link
    /// budget, DWM1000 antenna patterns, ±20 ppm crystals, timestamp quantisation and a leading-edge
    /// jitter fitted to the Hanyang static LOS measurements (`uwbsim validate`).
    #[default]
    Dw1000,
}

/// Leading-edge detection noise: the SD of the range noise grows as the signal weakens, as the
/// first-path SNR falls (σ ∝ 1/amplitude, i.e. 10^(−P/20)), between a floor and a ceiling.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseModel {
    /// Range noise SD at and above `reference_power_dbm`, m.
    pub sd_m: f64,
    /// Received power at which the SD is `sd_m`, dBm.
    pub reference_power_dbm: f64,
    /// Largest SD, m.
    pub max_sd_m: f64,
}

impl Default for NoiseModel {
    /// 2.8 cm at and above −93 dBm: the Hanyang static LOS ranges scatter by 2.3–3.2 cm in every
    /// distance band from 2 to 60 m (down to about −88 dBm in the fitted budget) with no growth at long
    /// range; below −93 dBm (the DW1000 sensitivity at 6.8 Mbps), where no measurement constrains it, the
    /// SD grows as 1/amplitude up to 15 cm.
    fn default() -> Self {
        Self {
            sd_m: 0.028,
            reference_power_dbm: -93.0,
            max_sd_m: 0.15,
        }
    }
}

impl NoiseModel {
    /// Range noise SD at received power `p_dbm`, m.
    pub fn sd_at(&self, p_dbm: f64) -> f64 {
        (self.sd_m * 10f64.powf((self.reference_power_dbm - p_dbm) / 20.0))
            .clamp(self.sd_m, self.max_sd_m.max(self.sd_m))
    }
}

/// A fixed bias and extra Gaussian noise per anchor–tag pair (the paper's Table 1 is one such table).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PairError {
    /// Bias common to every pair, m: the antenna-delay setting of the firmware against the true one
    /// (default 0; the dw1000 preset's is fitted to the Hanyang data).
    pub common_bias_m: f64,
    /// Bias per anchor, m (empty: none).
    pub bias_m: Vec<f64>,
    /// Noise SD per anchor, m (empty: none).
    pub sd_m: Vec<f64>,
}

/// The `[channel]` table: a preset, and any of its parts replaced.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelConfig {
    /// "dw1000" (default) or "ideal".
    pub preset: ChannelPreset,
    /// Transmit power, path loss and sensitivity.
    pub link_budget: Option<LinkBudget>,
    /// Antenna of the anchors.
    pub anchor_antenna: Option<AntennaModel>,
    /// Antenna of the tag.
    pub tag_antenna: Option<AntennaModel>,
    /// Crystals and antenna-delay calibration.
    pub clock: Option<ClockParams>,
    /// Timestamp resolution, s (0: none).
    pub timestamp_tick_s: Option<f64>,
    /// Leading-edge noise.
    pub noise: Option<NoiseModel>,
    /// Per-pair bias and noise.
    pub pair_error: Option<PairError>,
    /// Body shadowing.
    pub body: Option<BodyModel>,
    /// Apply the APS011 received-level bias (true for dw1000).
    pub level_bias: Option<bool>,
    /// Search first-order reflections when the direct path is blocked or too weak (default true).
    pub reflections: Option<bool>,
    /// Let the first path bend around the edges of opaque obstacles on the direct path (default
    /// true).
    pub diffraction: Option<bool>,
    /// Longest extra path of a reflection (or of a path around edges) considered, m (default 6: a
    /// first-order reflection in a room or
    /// an aisle is a few metres longer than the direct path at most; longer ones arrive too weak).
    pub max_reflection_excess_m: Option<f64>,
    /// The closed room the links are in, for the diffuse part of the reported levels (none: open
    /// space, no diffuse field).
    pub room: Option<Room>,
    /// The channel impulse response per exchange, and the first path detected from it (none: the
    /// first path is the earliest one above the sensitivity, and no CIR is made).
    pub cir: Option<CirConfig>,
}

/// Everything the channel model needs, presets resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelParams {
    /// Preset the parameters started from.
    pub preset: ChannelPreset,
    /// Link budget.
    pub link_budget: LinkBudget,
    /// Drop-outs below sensitivity (false for the ideal channel).
    pub dropouts: bool,
    /// Anchor antenna.
    pub anchor_antenna: AntennaModel,
    /// Tag antenna.
    pub tag_antenna: AntennaModel,
    /// Crystals.
    pub clock: ClockParams,
    /// Timestamp resolution, s.
    pub timestamp_tick_s: f64,
    /// Leading-edge noise (None: none).
    pub noise: Option<NoiseModel>,
    /// Per-pair error.
    pub pair_error: PairError,
    /// Body shadowing.
    pub body: BodyModel,
    /// Received-level bias table (None: off).
    pub level_bias: Option<RangeBiasTable>,
    /// Reflection search.
    pub reflections: bool,
    /// Paths around opaque obstacles' edges.
    pub diffraction: bool,
    /// Longest extra path of a reflection considered, m: faces farther off the link are not searched.
    pub max_reflection_excess_m: f64,
    /// The room's diffuse field (None: open space).
    pub room: Option<Room>,
    /// The channel impulse response (None: off).
    pub cir: Option<CirConfig>,
}

/// Constant range offset of the dw1000 preset, m: fitted to the Hanyang static LOS data (DWM1001 with
/// its firmware's default antenna delay), see `uwbsim validate`.
pub const DW1000_FITTED_OFFSET_M: f64 = 0.21;

/// Received level at 1 m at boresight (both antennas at their −2 dBi peak) and path-loss exponent of
/// the dw1000 preset, fitted to the Hanyang static LOS range error against distance through the APS011
/// 16 MHz-PRF bias curve: the level and exponent that keep every 8 m distance band's mean within 2.5 cm
/// of the data (2.4 cm at worst, 22–30 m; `uwbsim validate` prints the comparison). The data: DWM1001,
/// channel 5, outdoors, 2–60 m. The fit is in-sample: those bands are what it was fitted to.
pub const DW1000_FITTED_POWER_AT_1M_DBM: f64 = -54.0;
/// Path-loss exponent of the dw1000 preset (see [`DW1000_FITTED_POWER_AT_1M_DBM`]); below free space's
/// 2, as the ground reflection of an outdoor link adds power within the pulse.
pub const DW1000_FITTED_EXPONENT: f64 = 1.9;

/// The dw1000 preset's link budget: channel 5, free-space loss at 1 m, the fitted exponent, and a
/// transmit power that gives the fitted level at 1 m through two −2 dBi antennas.
pub fn dw1000_fitted_link_budget() -> LinkBudget {
    dw1000_link_budget(DW1000_FITTED_POWER_AT_1M_DBM, DW1000_FITTED_EXPONENT)
}

/// A DW1000 link budget (channel 5, 16 MHz PRF, free-space loss at 1 m) with path-loss exponent
/// `exponent` and the transmit power that gives `power_at_1m_dbm` at 1 m through two DWM1000
/// antennas at their peak.
pub fn dw1000_link_budget(power_at_1m_dbm: f64, exponent: f64) -> LinkBudget {
    let mut budget = LinkBudget::dw1000(UwbChannel::Ch5, Prf::Mhz16);
    budget.los_path_loss.exponent = exponent;
    let antenna_peak = AntennaModel::dwm1000().peak_gain_dbi;
    budget.tx_power_dbm =
        power_at_1m_dbm + budget.los_path_loss.reference_loss_db - 2.0 * antenna_peak;
    budget
}

/// The paper's Table 1, metres.
pub const TABLE1_BIAS_M: [f64; 4] = [-0.010, -0.180, 0.056, -0.029];
/// The paper's Table 1 SD, metres.
pub const TABLE1_SD_M: f64 = 0.050;

impl ChannelConfig {
    /// The channel's link budget (preset or override).
    fn link_budget(&self) -> LinkBudget {
        self.link_budget.unwrap_or_else(dw1000_fitted_link_budget)
    }

    /// Centre frequency of the channel, Hz (materials are evaluated there).
    pub fn centre_frequency_hz(&self) -> f64 {
        self.link_budget().channel.centre_frequency_hz()
    }

    /// Resolves the preset and the overrides.
    pub fn resolve(&self) -> ChannelParams {
        let budget = self.link_budget();
        let mut p = match self.preset {
            ChannelPreset::Ideal => ChannelParams {
                preset: self.preset,
                link_budget: budget,
                dropouts: false,
                anchor_antenna: AntennaModel::isotropic(),
                tag_antenna: AntennaModel::isotropic(),
                clock: ClockParams {
                    crystal_tolerance_ppm: 0.0,
                    drift_ppm_per_sqrt_s: 0.0,
                    antenna_delay_error_sd_s: 0.0,
                },
                timestamp_tick_s: 0.0,
                noise: None,
                pair_error: PairError {
                    common_bias_m: 0.0,
                    bias_m: TABLE1_BIAS_M.to_vec(),
                    sd_m: vec![TABLE1_SD_M; 4],
                },
                body: BodyModel::default(),
                level_bias: None,
                reflections: true,
                diffraction: true,
                max_reflection_excess_m: 6.0,
                room: self.room,
                cir: self.cir.filter(|c| c.enabled),
            },
            ChannelPreset::Dw1000 => ChannelParams {
                preset: self.preset,
                link_budget: budget,

                dropouts: true,
                anchor_antenna: AntennaModel::dwm1000(),
                tag_antenna: AntennaModel::dwm1000(),
                clock: ClockParams::default(),
                timestamp_tick_s: DW1000_TICK_S,
                noise: Some(NoiseModel::default()),
                pair_error: PairError {
                    common_bias_m: DW1000_FITTED_OFFSET_M,
                    ..PairError::default()
                },
                body: BodyModel::default(),
                level_bias: Some(dw1000_range_bias(budget.channel, budget.prf)),
                reflections: true,
                diffraction: true,
                max_reflection_excess_m: 6.0,
                room: self.room,
                cir: self.cir.filter(|c| c.enabled),
            },
        };
        if let Some(a) = self.anchor_antenna {
            p.anchor_antenna = a;
        }
        if let Some(a) = self.tag_antenna {
            p.tag_antenna = a;
        }
        if let Some(c) = self.clock {
            p.clock = c;
        }
        if let Some(t) = self.timestamp_tick_s {
            p.timestamp_tick_s = t;
        }
        if let Some(n) = self.noise {
            p.noise = Some(n);
        }
        if let Some(e) = &self.pair_error {
            p.pair_error = e.clone();
        }
        if let Some(b) = self.body {
            p.body = b;
        }
        if let Some(on) = self.level_bias {
            p.level_bias = on.then(|| dw1000_range_bias(budget.channel, budget.prf));
        }
        if let Some(on) = self.reflections {
            p.reflections = on;
        }
        if let Some(on) = self.diffraction {
            p.diffraction = on;
        }
        if let Some(e) = self.max_reflection_excess_m {
            p.max_reflection_excess_m = e;
        }
        p
    }

    /// Turns the channel impulse response on, with the world's `[channel.cir]` settings or their
    /// defaults.
    pub fn enable_cir(&mut self) {
        self.cir.get_or_insert_with(Default::default).enabled = true;
    }

    /// Checks the values; the error names the field (relative to `channel`).
    pub fn validate(&self) -> Result<(), super::FieldError> {
        let err = |f: &str, r: String| Err(super::FieldError::new(f, r));
        if let Some(b) = &self.link_budget
            && let Err(e) = b.validate()
        {
            return err("link_budget", e.to_string());
        }
        for (name, a) in [
            ("anchor_antenna", &self.anchor_antenna),
            ("tag_antenna", &self.tag_antenna),
        ] {
            if let Some(a) = a
                && let Err(e) = a.validate()
            {
                return err(name, e.to_string());
            }
        }
        if let Some(c) = &self.clock {
            let ok = [
                c.crystal_tolerance_ppm,
                c.drift_ppm_per_sqrt_s,
                c.antenna_delay_error_sd_s,
            ]
            .iter()
            .all(|v| v.is_finite() && *v >= 0.0)
                && c.crystal_tolerance_ppm < 1e5;
            if !ok {
                return err(
                    "clock",
                    "values must be finite and ≥ 0 (tolerance below 1e5 ppm)".into(),
                );
            }
        }
        if let Some(t) = self.timestamp_tick_s
            && !(t.is_finite() && (0.0..1e-6).contains(&t))
        {
            return err("timestamp_tick_s", "must be within 0..1 µs".into());
        }
        if let Some(n) = &self.noise
            && !(n.sd_m.is_finite()
                && n.sd_m >= 0.0
                && n.max_sd_m.is_finite()
                && n.max_sd_m >= n.sd_m
                && n.reference_power_dbm.is_finite())
        {
            return err("noise", "sd_m ≥ 0, max_sd_m ≥ sd_m, all finite".into());
        }
        if let Some(e) = &self.pair_error
            && (!e.common_bias_m.is_finite()
                || e.bias_m.iter().any(|v| !v.is_finite())
                || e.sd_m.iter().any(|v| !(v.is_finite() && *v >= 0.0)))
        {
            return err("pair_error", "biases must be finite and SDs ≥ 0".into());
        }
        if let Some(e) = self.max_reflection_excess_m
            && !(e.is_finite() && e >= 0.0)
        {
            return err("max_reflection_excess_m", "must be finite and ≥ 0 m".into());
        }
        if let Some(r) = &self.room
            && let Err(e) = r.validate()
        {
            return err("room", e);
        }
        if let Some(c) = &self.cir
            && let Err(e) = c.validate()
        {
            return err("cir", e);
        }
        if let Some(b) = &self.body
            && ![b.tail_mean_m, b.grazing_loss_db, b.axial_loss_db]
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0)
        {
            return err("body", "values must be finite and ≥ 0".into());
        }
        Ok(())
    }
}
