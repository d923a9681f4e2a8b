//! Building materials as the radio sees them: permittivity and conductivity, hence penetration delay,
//! penetration loss and reflection loss.
//!
//! Built-in values follow ITU-R P.2040-1 (2015), "Effects of building materials and structures on
//! radiowave propagation above about 100 MHz", Table 3: εr' = a·f^b and σ = c·f^d with f in GHz, valid
//! 1–100 GHz (1–10 GHz for some entries), which covers the DW1000 channels (3.5–6.5 GHz).

use serde::Deserialize;

use super::fresnel;
use nalgebra::Vector3;

/// Name of the material the robot chassis is made of when the scenario does not say.
pub const ROBOT_MATERIAL: &str = "metal";

/// A material entry of a scenario's `[materials.NAME]` table. Either give the ITU-R P.2040 form
/// (`itu = [a, b, c, d]`), or `permittivity` (and optionally `attenuation_db_per_m`), or `opaque = true`.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Relative permittivity εr' (real part), dimensionless, ≥ 1.
    #[serde(default)]
    pub permittivity: Option<f64>,
    /// Power attenuation inside the material, dB per metre, ≥ 0 (default: from the conductivity, or 0).
    #[serde(default)]
    pub attenuation_db_per_m: Option<f64>,
    /// ITU-R P.2040 coefficients [a, b, c, d]: εr' = a·f^b, σ = c·f^d (f in GHz, σ in S/m).
    #[serde(default)]
    pub itu: Option<[f64; 4]>,
    /// True for a material no UWB first path goes through (metal): links crossing it are hard NLOS.
    #[serde(default)]
    pub opaque: bool,
    /// Display colour in recordings, RGBA 0–1 (default grey).
    #[serde(default)]
    pub color: Option<[f32; 4]>,
}

/// A material resolved at the channel's centre frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name, as in the scenario.
    pub name: String,
    /// Relative permittivity εr'.
    pub permittivity: f64,
    /// Its imaginary part εr'' = σ/(ω ε0) at the channel's frequency (from the ITU conductivity, or
    /// from `attenuation_db_per_m` inverting the low-loss relation): what keeps a reflection at the
    /// Brewster angle above zero.
    pub permittivity_imag: f64,
    /// Power attenuation inside the material, dB/m.
    pub attenuation_db_per_m: f64,
    /// No first path goes through.
    pub opaque: bool,
    /// RGBA display colour.
    pub color: [f32; 4],
}

/// Index of a material in a [`MaterialTable`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MaterialId(pub u32);

/// The ITU-R P.2040-1 coefficients [a, b, c, d] of built-in material `name` (εr' = a·f^b,
/// σ = c·f^d, f in GHz).
pub fn itu_coefficients(name: &str) -> Option<[f64; 4]> {
    ITU_P2040.iter().find(|m| m.0 == name).map(|m| m.1)
}

/// ITU-R P.2040-1 Table 3 rows used as built-ins: (name, a, b, c, d, opaque, colour).
const ITU_P2040: [(&str, [f64; 4], bool, [f32; 4]); 9] = [
    (
        "concrete",
        [5.24, 0.0, 0.0462, 0.7822],
        false,
        [0.6, 0.6, 0.6, 1.0],
    ),
    (
        "brick",
        [3.91, 0.0, 0.0238, 0.16],
        false,
        [0.7, 0.35, 0.25, 1.0],
    ),
    (
        "drywall",
        [2.73, 0.0, 0.0085, 0.9395],
        false,
        [0.9, 0.9, 0.85, 1.0],
    ), // "plasterboard"
    (
        "wood",
        [1.99, 0.0, 0.0047, 1.0718],
        false,
        [0.6, 0.45, 0.25, 1.0],
    ),
    (
        "glass",
        [6.31, 0.0, 0.0036, 1.3394],
        false,
        [0.6, 0.8, 0.9, 0.4],
    ),
    (
        "chipboard",
        [2.58, 0.0, 0.0217, 0.78],
        false,
        [0.75, 0.6, 0.4, 1.0],
    ),
    (
        "floorboard",
        [3.66, 0.0, 0.0044, 1.3515],
        false,
        [0.55, 0.4, 0.3, 1.0],
    ),
    (
        "ceiling_board",
        [1.48, 0.0, 0.0011, 1.075],
        false,
        [0.95, 0.95, 0.95, 1.0],
    ),
    ("metal", [1.0, 0.0, 1e7, 0.0], true, [0.5, 0.55, 0.6, 1.0]),
];

/// Power attenuation of a plane wave in a low-loss dielectric, dB/m: α = 8.686 · σ/2 · √(μ0/(ε0 εr')),
/// i.e. ≈ 1636 σ/√εr' (ITU-R P.2040-1 Eq. 27 in the low-loss limit σ ≪ ω ε0 εr').
pub fn low_loss_attenuation_db_per_m(permittivity: f64, conductivity: f64) -> f64 {
    const FREE_SPACE_IMPEDANCE: f64 = 376.730_313;
    8.685_889_638 * conductivity / 2.0 * FREE_SPACE_IMPEDANCE / permittivity.sqrt()
}

/// Why a material entry was refused; the caller adds file and field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// A value is out of its physical range.
    #[error("material {name}: {reason}")]
    Invalid {
        /// Material name.
        name: String,
        /// Why.
        reason: String,
    },
}

impl Material {
    /// Resolves a scenario entry at `frequency_hz`.
    pub fn resolve(
        name: &str,
        config: &MaterialConfig,
        frequency_hz: f64,
    ) -> Result<Self, MaterialError> {
        let invalid = |reason: &str| MaterialError::Invalid {
            name: name.to_string(),
            reason: reason.to_string(),
        };
        let f_ghz = frequency_hz / 1e9;
        let (permittivity, from_itu_attenuation) = match (config.itu, config.permittivity) {
            (Some(_), Some(_)) => {
                return Err(invalid("give either `itu` or `permittivity`, not both"));
            }
            (Some([a, b, c, d]), None) => {
                let eps = a * f_ghz.powf(b);
                let sigma = c * f_ghz.powf(d);
                (eps, Some(low_loss_attenuation_db_per_m(eps, sigma)))
            }
            (None, Some(eps)) => (eps, None),
            (None, None) if config.opaque => (1.0, None),
            (None, None) => return Err(invalid("needs `itu`, `permittivity` or `opaque = true`")),
        };
        if !(permittivity >= 1.0) || !permittivity.is_finite() {
            return Err(invalid("permittivity must be finite and ≥ 1"));
        }
        let attenuation = config
            .attenuation_db_per_m
            .or(from_itu_attenuation)
            .unwrap_or(0.0);
        if !(attenuation >= 0.0) || !attenuation.is_finite() {
            return Err(invalid("attenuation_db_per_m must be finite and ≥ 0"));
        }
        let color = config.color.unwrap_or([0.6, 0.6, 0.6, 1.0]);
        if color.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid("color components must be in 0..1"));
        }
        // Metal (σ = 1e7 S/m) is opaque in the ITU table's sense too; keep the flag explicit.
        let opaque = config.opaque || config.itu.is_some_and(|itu| itu[2] >= 1e5);
        let conductivity = match config.itu {
            Some([_, _, c, d]) if !opaque => c * f_ghz.powf(d),
            _ => attenuation / low_loss_attenuation_db_per_m(permittivity, 1.0),
        };
        Ok(Self {
            name: name.to_string(),
            permittivity,
            permittivity_imag: if opaque {
                0.0
            } else {
                fresnel::imaginary_permittivity(conductivity, frequency_hz)
            },
            attenuation_db_per_m: attenuation,
            opaque,
            color,
        })
    }

    /// Excess one-way path of a first path that crosses this material along a chord of `chord_m` at
    /// incidence cos θ = `cos_incidence` on its entry face, metres: the slab of normal thickness
    /// chord·cos θ, refracted at both faces ([`fresnel::slab_excess_m`]).
    pub fn penetration_excess_m(&self, chord_m: f64, cos_incidence: f64) -> f64 {
        fresnel::slab_excess_m(chord_m * cos_incidence, cos_incidence, self.permittivity)
    }

    /// Power lost crossing it along `chord_m` at incidence cos θ = `cos_incidence`, dB: absorption
    /// along the refracted path inside (normal thickness / cos θt), plus the two faces' Fresnel
    /// transmission loss −10·log10(1 − |Γ|²) each, with `te_fraction` of the power TE.
    pub fn penetration_loss_db(&self, chord_m: f64, cos_incidence: f64, te_fraction: f64) -> f64 {
        let thickness = chord_m * cos_incidence;
        let inside = thickness / fresnel::cos_refracted(cos_incidence, self.permittivity).max(1e-6);
        let reflected = fresnel::reflectivity(
            cos_incidence,
            self.permittivity,
            self.permittivity_imag,
            te_fraction,
        );
        self.attenuation_db_per_m * inside + 2.0 * -10.0 * (1.0 - reflected).max(1e-12).log10()
    }

    /// Power lost on reflection at incidence cos θ = `cos_incidence` with `te_fraction` of the power
    /// TE, dB: −10·log10(f|Γ_TE|² + (1 − f)|Γ_TM|²); metal reflects fully (0 dB).
    pub fn reflection_loss_db(&self, cos_incidence: f64, te_fraction: f64) -> f64 {
        if self.opaque {
            return 0.0;
        }
        let r = fresnel::reflectivity(
            cos_incidence,
            self.permittivity,
            self.permittivity_imag,
            te_fraction,
        );
        -10.0 * r.max(1e-12).log10()
    }

    /// The carrier phase a reflection adds to a wave travelling along `direction` onto a face of
    /// normal `normal`, between antennas polarised along `polarisation`, rad: the argument of the
    /// co-polar coefficient ([`fresnel::co_polar`]; a perfect conductor's for metal). Near grazing it
    /// is ≈ π for every dielectric.
    pub fn reflection_phase_rad(
        &self,
        direction: &Vector3<f64>,
        normal: &Vector3<f64>,
        polarisation: &Vector3<f64>,
    ) -> f64 {
        let gammas = if self.opaque {
            fresnel::CONDUCTOR
        } else {
            let cos = direction.normalize().dot(&normal.normalize()).abs();
            fresnel::reflection(cos, self.permittivity, self.permittivity_imag)
        };
        fresnel::co_polar(direction, normal, polarisation, gammas).arg()
    }
}

/// The materials of a scenario: built-ins, overridden or extended by the scenario's own table.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialTable {
    materials: Vec<Material>,
}

impl MaterialTable {
    /// Built-ins of ITU-R P.2040-1 at `frequency_hz`, then the scenario's entries (same name replaces).
    pub fn new<'a>(
        frequency_hz: f64,
        custom: impl IntoIterator<Item = (&'a String, &'a MaterialConfig)>,
    ) -> Result<Self, MaterialError> {
        let mut materials = Vec::new();
        for (name, itu, opaque, color) in ITU_P2040 {
            let config = MaterialConfig {
                itu: Some(itu),
                opaque,
                color: Some(color),
                ..Default::default()
            };
            materials.push(Material::resolve(name, &config, frequency_hz)?);
        }
        // Human tissue (muscle at ~6 GHz: εr ≈ 48, σ ≈ 5 S/m; Gabriel et al., Phys. Med. Biol. 41, 1996).
        // Only for display and losses: links through people use the body model instead.
        materials.push(Material {
            name: "human".to_string(),
            permittivity: 48.0,
            permittivity_imag: fresnel::imaginary_permittivity(5.0, frequency_hz),
            attenuation_db_per_m: low_loss_attenuation_db_per_m(48.0, 5.0),
            opaque: false,
            color: [0.9, 0.7, 0.55, 1.0],
        });
        for (name, config) in custom {
            let m = Material::resolve(name, config, frequency_hz)?;
            match materials.iter_mut().find(|x| &x.name == name) {
                Some(slot) => *slot = m,
                None => materials.push(m),
            }
        }
        Ok(Self { materials })
    }

    /// The material called `name`.
    pub fn id(&self, name: &str) -> Option<MaterialId> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| MaterialId(i as u32))
    }

    /// The material with this id.
    pub fn get(&self, id: MaterialId) -> &Material {
        &self.materials[id.0 as usize]
    }

    /// Every material's name, for error messages.
    pub fn names(&self) -> Vec<&str> {
        self.materials.iter().map(|m| m.name.as_str()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CH5: f64 = 6.4896e9;

    fn table() -> MaterialTable {
        MaterialTable::new(CH5, std::iter::empty()).unwrap()
    }

    #[test]
    fn slab_delay_is_thickness_times_sqrt_eps_minus_one() {
        let t = table();
        let concrete = t.get(t.id("concrete").unwrap());
        assert_eq!(concrete.permittivity, 5.24);
        // 10 cm of concrete head on: 0.1 · (√5.24 − 1) = 0.12891 m
        assert!((concrete.penetration_excess_m(0.1, 1.0) - 0.12891).abs() < 1e-5);
        // At 60° the chord is 0.2 m, and 0.1 · (√(5.24 − 0.75) − 0.5) = 0.16190 m.
        let c60 = 60f64.to_radians().cos();
        assert!((concrete.penetration_excess_m(0.2, c60) - 0.16190).abs() < 1e-5);
    }

    #[test]
    fn concrete_loss_matches_itu_p2040() {
        // σ = 0.0462 · 6.4896^0.7822 = 0.1995 S/m; α = 1636.5 · σ / √5.24 = 142.6 dB/m
        let t = table();
        let c = t.get(t.id("concrete").unwrap());
        assert!(
            (c.attenuation_db_per_m - 142.6).abs() < 0.5,
            "{}",
            c.attenuation_db_per_m
        );
        // Fresnel head on: n = 2.2891, Γ = −0.39193, −10 log10(1 − Γ²) = 0.7243 dB per face (the
        // conductivity's ε'' = 0.553 moves it by under 0.01 dB)
        let interfaces = c.penetration_loss_db(0.0, 1.0, 0.5);
        assert!((interfaces - 2.0 * 0.7243).abs() < 0.02, "{interfaces}");
        // ε'' = σ / (2π f ε0) = 0.1995 / (2π · 6.4896e9 · 8.854e-12) = 0.5526
        assert!(
            (c.permittivity_imag - 0.5526).abs() < 1e-3,
            "{}",
            c.permittivity_imag
        );
        assert!(t.get(t.id("metal").unwrap()).opaque);
        assert_eq!(
            t.get(t.id("metal").unwrap()).reflection_loss_db(0.5, 0.5),
            0.0
        );
    }

    #[test]
    fn custom_entries_override_and_are_checked() {
        let mut custom = std::collections::BTreeMap::new();
        custom.insert(
            "concrete".to_string(),
            MaterialConfig {
                permittivity: Some(6.0),
                ..Default::default()
            },
        );
        custom.insert(
            "foam".to_string(),
            MaterialConfig {
                permittivity: Some(1.1),
                attenuation_db_per_m: Some(1.0),
                ..Default::default()
            },
        );
        let t = MaterialTable::new(CH5, &custom).unwrap();
        assert_eq!(t.get(t.id("concrete").unwrap()).permittivity, 6.0);
        assert!(t.id("foam").is_some());
        let mut bad = std::collections::BTreeMap::new();
        bad.insert(
            "x".to_string(),
            MaterialConfig {
                permittivity: Some(0.5),
                ..Default::default()
            },
        );
        assert!(MaterialTable::new(CH5, &bad).is_err());
        let mut empty = std::collections::BTreeMap::new();
        empty.insert("y".to_string(), MaterialConfig::default());
        assert!(MaterialTable::new(CH5, &empty).is_err());
    }
}
