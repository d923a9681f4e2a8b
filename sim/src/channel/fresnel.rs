//! Plane-wave reflection and transmission at a flat interface between air and a material of complex
//! relative permittivity η = ε' − jε'', per angle of incidence and polarisation, and the delay of a
//! first path refracted through a slab.
//!
//! Fresnel coefficients as ITU-R P.2040-1 (2015) §2.2, Eqs. (31a, b), for incidence θ from air:
//!
//! ```text
//! Γ_TE = (cos θ − √(η − sin²θ)) / (cos θ + √(η − sin²θ))          E normal to the plane of incidence
//! Γ_TM = (η cos θ − √(η − sin²θ)) / (η cos θ + √(η − sin²θ))      E in the plane of incidence
//! ```
//!
//! The power transmitted through one interface is 1 − |Γ|² (exact without loss; the small part a lossy
//! material absorbs at the face is counted in its attenuation per metre). Through a slab of thickness
//! t the first path bends at both faces by Snell's law, sin θ = √ε' sin θt, and its delay beyond the
//! straight line through the slab is t·(√(ε' − sin²θ) − cos θ) (the optical path inside less the air
//! path it replaces; Born & Wolf, *Principles of Optics*, §1.6), its length inside t / cos θt.
//!
//! With upright antennas on a horizontal link a wall is met in TE and the floor in TM, near whose
//! Brewster angle a reflection almost vanishes.

use nalgebra::{Complex, Vector3};

/// The E-field direction of the links' waves: the anchors' antennas stand upright (their E-plane
/// vertical); a tag tilted from upright is taken as upright here.
pub const ANTENNA_POLARISATION: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// ε'' of a material of conductivity σ (S/m) at `frequency_hz`: σ / (ω ε0).
pub fn imaginary_permittivity(conductivity: f64, frequency_hz: f64) -> f64 {
    const EPSILON_0: f64 = 8.854_187_812_8e-12;
    conductivity / (std::f64::consts::TAU * frequency_hz * EPSILON_0)
}

/// (Γ_TE, Γ_TM) at incidence cos θ = `cos_i` (clamped to [0, 1]) on a material of permittivity
/// ε' − jε'' = (`re`, `im`).
pub fn reflection(cos_i: f64, re: f64, im: f64) -> (Complex<f64>, Complex<f64>) {
    let c = cos_i.clamp(0.0, 1.0);
    let s2 = 1.0 - c * c;
    let eta = Complex::new(re, -im);
    let root = (eta - s2).sqrt();
    let te = (c - root) / (c + root);
    let tm = (eta * c - root) / (eta * c + root);
    (te, tm)
}

/// Power reflectivity for a wave whose E-field is `te_fraction` TE by power: f|Γ_TE|² + (1−f)|Γ_TM|².
pub fn reflectivity(cos_i: f64, re: f64, im: f64, te_fraction: f64) -> f64 {
    let (te, tm) = reflection(cos_i, re, im);
    let f = te_fraction.clamp(0.0, 1.0);
    f * te.norm_sqr() + (1.0 - f) * tm.norm_sqr()
}

/// The co-polar reflection coefficient of a wave travelling along `direction` onto a face of normal
/// `normal`, sent and received by antennas polarised along `polarisation` (each projected onto its
/// wave's front), given the face's (Γ_TE, Γ_TM): the reflected field Γ_TE(e·s)s + Γ_TM(e·p)p′
/// projected on the receiving polarisation. s is normal to the plane of incidence; p = s × k and
/// p′ = s × k′ are the TM reference directions of the incident and reflected waves, the convention of
/// Eq. (31b) (their magnetic fields alike). Near grazing p′ ≈ p and both coefficients tend to −1, so
/// the bounce cancels the direct wave (a ground bounce's two-ray nulls); head on, p′ = −p and either
/// polarisation gives Γ_TE. Polarisation along the direction couples nothing: 0.
pub fn co_polar(
    direction: &Vector3<f64>,
    normal: &Vector3<f64>,
    polarisation: &Vector3<f64>,
    (gamma_te, gamma_tm): (Complex<f64>, Complex<f64>),
) -> Complex<f64> {
    let k = direction.normalize();
    let n = normal.normalize();
    let reflected = k - n * (2.0 * k.dot(&n));
    let front = |k: &Vector3<f64>| (polarisation - k * polarisation.dot(k)).try_normalize(1e-9);
    let (Some(sent), Some(received)) = (front(&k), front(&reflected)) else {
        return Complex::new(0.0, 0.0);
    };
    // Head on there is no plane of incidence: any s normal to k does, the sent field's own.
    let s = k.cross(&n).try_normalize(1e-9).unwrap_or(sent);
    let (p, p_reflected) = (s.cross(&k), s.cross(&reflected));
    gamma_te * (sent.dot(&s) * received.dot(&s))
        + gamma_tm * (sent.dot(&p) * received.dot(&p_reflected))
}

/// A perfect conductor's (Γ_TE, Γ_TM): −1 (the tangential field vanishes) and +1 (the normal field
/// doubles).
pub const CONDUCTOR: (Complex<f64>, Complex<f64>) =
    (Complex::new(-1.0, 0.0), Complex::new(1.0, 0.0));

/// The TE share of power of a wave travelling along `direction` with its E-field along
/// `polarisation` (projected normal to the direction), meeting a face of normal `normal`. At normal
/// incidence (no plane of incidence) or with the E-field along the direction, ½: TE and TM agree there.
pub fn te_fraction(
    direction: &Vector3<f64>,
    normal: &Vector3<f64>,
    polarisation: &Vector3<f64>,
) -> f64 {
    let d = direction.normalize();
    let s = d.cross(normal);
    let e = polarisation - d * polarisation.dot(&d);
    match (s.try_normalize(1e-9), e.try_normalize(1e-9)) {
        (Some(s), Some(e)) => e.dot(&s).powi(2),
        _ => 0.5,
    }
}

/// cos θt inside a material of real permittivity `re` for incidence cos θ = `cos_i` (Snell).
pub fn cos_refracted(cos_i: f64, re: f64) -> f64 {
    let c = cos_i.clamp(0.0, 1.0);
    (1.0 - (1.0 - c * c) / re).max(0.0).sqrt()
}

/// Delay, as excess length (m), of the first path refracted through a slab of normal thickness
/// `thickness_m` and real permittivity `re` at incidence cos θ = `cos_i`, beyond the straight line.
pub fn slab_excess_m(thickness_m: f64, cos_i: f64, re: f64) -> f64 {
    let c = cos_i.clamp(0.0, 1.0);
    thickness_m * ((re - (1.0 - c * c)).max(0.0).sqrt() - c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |Γ|² at normal incidence: ((1 − n)/(1 + n))², n = √εr, for both polarisations.
    #[test]
    fn normal_incidence_is_the_textbook_value() {
        for eps in [1.5, 4.0, 5.24, 6.31] {
            let n: f64 = f64::sqrt(eps);
            let expected = ((1.0 - n) / (1.0 + n)).powi(2);
            let (te, tm) = reflection(1.0, eps, 0.0);
            assert!((te.norm_sqr() - expected).abs() < 1e-12);
            assert!((tm.norm_sqr() - expected).abs() < 1e-12);
        }
    }

    /// TM vanishes at Brewster's angle tan θB = n (lossless), TE does not; concrete (εr 5.24) at 45°
    /// reflects TE at −20 log10|Γ| = 5.85 dB, worked by hand: cos 45° = 0.7071,
    /// √(5.24 − 0.5) = 2.1772, Γ = (0.7071 − 2.1772)/(0.7071 + 2.1772) = −0.5097.
    #[test]
    fn brewster_and_a_hand_worked_wall() {
        let eps: f64 = 5.24;
        let brewster = eps.sqrt().atan();
        let (te, tm) = reflection(brewster.cos(), eps, 0.0);
        assert!(tm.norm() < 1e-12 && te.norm() > 0.5);
        let (te, _) = reflection(45f64.to_radians().cos(), eps, 0.0);
        assert!(
            (-20.0 * te.norm().log10() - 5.855).abs() < 0.01,
            "{}",
            te.norm()
        );
        // Loss keeps the TM minimum above zero.
        let (_, tm) = reflection(brewster.cos(), eps, 0.4);
        assert!(tm.norm() > 1e-3);
    }

    /// Without loss, what is not reflected is transmitted: the power transmitted across the face,
    /// n cos θt / cos θ · |τ|² with Fresnel's τ_TE = 1 + Γ_TE, τ_TM = (1 + Γ_TM)/n, equals 1 − |Γ|².
    #[test]
    fn energy_is_conserved_at_a_lossless_face() {
        let eps: f64 = 4.0;
        let n = eps.sqrt();
        for deg in [0.0f64, 20.0, 45.0, 70.0, 85.0] {
            let c = deg.to_radians().cos();
            let ct = cos_refracted(c, eps);
            let (te, tm) = reflection(c, eps, 0.0);
            let t_te = n * ct / c * (Complex::new(1.0, 0.0) + te).norm_sqr();
            let t_tm = n * ct / c * ((Complex::new(1.0, 0.0) + tm) / n).norm_sqr();
            assert!((t_te + te.norm_sqr() - 1.0).abs() < 1e-12, "{deg}° TE");
            assert!((t_tm + tm.norm_sqr() - 1.0).abs() < 1e-12, "{deg}° TM");
        }
    }

    /// The slab's excess against Fermat: the fastest path from a point far before a slab to a point
    /// far behind it on a line at θ to its normal, found by golden-section searches over where it
    /// enters and leaves, less the straight line. (Between near points the ray also shifts sideways:
    /// with both 1 m from the slab the least time is 0.7 mm longer at 30°, negligible beside the
    /// slab's own 0.21 m.)
    #[test]
    fn slab_excess_is_fermats_least_time_path() {
        let (eps, t) = (4.0f64, 0.2);
        let n = eps.sqrt();
        for deg in [0.0f64, 30.0, 45.0, 60.0, 75.0] {
            let th = deg.to_radians();
            // Endpoints on a line at θ to the normal: A before the slab, B beyond it.
            let (d0, d1) = (1e4, 1e4);
            let a = (-d0 * th.sin(), -d0 * th.cos());
            let along = (d0 + d1) + t / th.cos();
            let b = (a.0 + along * th.sin(), a.1 + along * th.cos());
            // Optical length through entry x0 (at y = 0) and exit x1 (at y = t), the exit optimised too.
            let optical = |x0: f64, x1: f64| {
                ((x0 - a.0).powi(2) + a.1.powi(2)).sqrt()
                    + n * ((x1 - x0).powi(2) + t * t).sqrt()
                    + ((b.0 - x1).powi(2) + (b.1 - t).powi(2)).sqrt()
            };
            let golden = |f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64| {
                let g = (5f64.sqrt() - 1.0) / 2.0;
                for _ in 0..200 {
                    let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
                    if f(m1) < f(m2) {
                        hi = m2;
                    } else {
                        lo = m1;
                    }
                }
                (lo + hi) / 2.0
            };
            let best_exit = |x0: f64| golden(&|x1| optical(x0, x1), x0 - 1.0, x0 + 1.0);
            // The entry lies within a metre of where the straight line meets the slab.
            let x0 = golden(&|x0| optical(x0, best_exit(x0)), -1.0, 1.0);
            let fermat = optical(x0, best_exit(x0)) - along;
            let formula = slab_excess_m(t, th.cos(), eps);
            assert!(
                (fermat - formula).abs() < 1e-6,
                "{deg}°: {fermat} vs {formula}"
            );
        }
        // Head on it is t(√εr − 1); at 45° the straight-chord model t/cos θ·(√εr − 1) is 21 % high.
        assert!((slab_excess_m(t, 1.0, eps) - t * (n - 1.0)).abs() < 1e-15);
        let c45 = 45f64.to_radians().cos();
        let chord = t / c45 * (n - 1.0);
        assert!((chord / slab_excess_m(t, c45, eps) - 1.21).abs() < 0.01);
    }

    /// Upright antennas: at grazing incidence a dielectric floor or wall reflects with Γ → −1 (cos θ → 0
    /// in Eqs. 31a, b leaves −√(η − 1)/√(η − 1)), a conducting floor with +1 (the image of an upright
    /// dipole stands upright) and a conducting wall with −1; head on a wall, (1 − n)/(1 + n).
    #[test]
    fn co_polar_coefficients_at_grazing_and_head_on() {
        let z = Vector3::z();
        let grazing_floor = Vector3::new(1.0, 0.0, -1e-4);
        let grazing_wall = Vector3::new(1.0, 1e-4, 0.0);
        for (d, normal) in [(grazing_floor, z), (grazing_wall, Vector3::y())] {
            let g = co_polar(&d, &normal, &z, reflection(1e-4, 5.24, 0.55));
            assert!((g - Complex::new(-1.0, 0.0)).norm() < 1e-3, "{d:?}: {g}");
        }
        let metal_floor = co_polar(&grazing_floor, &z, &z, CONDUCTOR);
        assert!(
            (metal_floor - Complex::new(1.0, 0.0)).norm() < 1e-6,
            "{metal_floor}"
        );
        let metal_wall = co_polar(&grazing_wall, &Vector3::y(), &z, CONDUCTOR);
        assert!(
            (metal_wall - Complex::new(-1.0, 0.0)).norm() < 1e-6,
            "{metal_wall}"
        );
        let n = 2.0;
        for normal in [Vector3::x(), -Vector3::x()] {
            let head_on = co_polar(&Vector3::x(), &normal, &z, reflection(1.0, 4.0, 0.0));
            assert!((head_on - Complex::new((1.0 - n) / (1.0 + n), 0.0)).norm() < 1e-12);
        }
        // A wave travelling along the antennas' axis couples nothing.
        assert_eq!(
            co_polar(&z, &Vector3::x(), &z, CONDUCTOR),
            Complex::new(0.0, 0.0)
        );
    }

    #[test]
    fn polarisation_of_upright_antennas() {
        let z = Vector3::z();
        // A horizontal link on a wall (horizontal normal): TE; on the floor (vertical normal): TM.
        let d = Vector3::new(1.0, 1.0, 0.0);
        assert!((te_fraction(&d, &Vector3::x(), &z) - 1.0).abs() < 1e-12);
        let down = Vector3::new(1.0, 0.0, -0.5);
        assert!(te_fraction(&down, &Vector3::z(), &z) < 1e-12);
        // Head on: no plane of incidence.
        assert_eq!(te_fraction(&Vector3::x(), &Vector3::x(), &z), 0.5);
    }
}
