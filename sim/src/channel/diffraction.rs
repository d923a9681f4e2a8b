//! Diffraction loss of a path that bends around obstacles' edges: ITU-R P.526-16 §4.1's single
//! knife-edge, J(ν) of Eq. (31), applied to Bullington's equivalent edge (§4.5.1) where the path
//! bends at several edges.
//!
//! The path is the taut string from the anchor to the tag over the obstacles (see
//! `world::edge_paths`). Bullington replaces its edges by one: where the path's first leg (the
//! steepest ray from the anchor that clears them) meets its last (the steepest from the tag). A single
//! edge is its own equivalent edge, so then the loss is exactly the knife-edge formula.

use nalgebra::{Point3, Vector2};

/// Below this ν the edge is far enough below the line of sight to cost nothing (ITU-R P.526 Eq. 31
/// holds for ν > −0.78).
const NU_MIN: f64 = -0.78;

/// Paths that turn by more than this in total do not have a Bullington edge in front of both ends
/// (their first and last legs diverge); they are not diffraction candidates, rad.
const MAX_TOTAL_TURN_RAD: f64 = 0.95 * std::f64::consts::PI;

/// The carrier phase a knife edge adds beyond the path's excess length, rad, for an edge `nu` ≥ 0
/// into the line of sight (the shadow, where every diffracted path lies; 0 for an edge below it). The knife-edge field is
/// F(ν) = (1 + j)/2 ∫_ν^∞ e^(−jπt²/2) dt = (1 + j)/2 · (g(ν) − j f(ν)) · e^(−jπν²/2), with f and g the
/// Fresnel integrals' auxiliary functions, and e^(−jπν²/2) is the excess length λν²/4; what remains is
/// π/4 + arg(g − jf): 0 at grazing, tending to −π/4 deep in the shadow. f and g by Abramowitz & Stegun
/// 7.3.32–33 (error under 2·10⁻³).
pub fn shadow_phase_rad(nu: f64) -> f64 {
    if nu <= 0.0 {
        return 0.0;
    }
    let f = (1.0 + 0.926 * nu) / (2.0 + 1.792 * nu + 3.104 * nu * nu);
    let g = 1.0 / (2.0 + 4.142 * nu + 3.492 * nu * nu + 6.670 * nu * nu * nu);
    std::f64::consts::FRAC_PI_4 + (-f).atan2(g)
}

/// Knife-edge loss J(ν), dB, relative to free space (ITU-R P.526-16 Eq. 31):
/// 6.9 + 20 log10(√((ν − 0.1)² + 1) + ν − 0.1) for ν > −0.78, else 0.
pub fn knife_edge_loss_db(nu: f64) -> f64 {
    if nu <= NU_MIN {
        return 0.0;
    }
    let v = nu - 0.1;
    6.9 + 20.0 * ((v * v + 1.0).sqrt() + v).log10()
}

/// The diffraction parameter ν of an edge `h` above the line of sight (negative below it), `d1` and
/// `d2` from its ends along it, at wavelength `wavelength_m` (ITU-R P.526-16 Eq. 26):
/// ν = h √(2/λ · (1/d1 + 1/d2)).
pub fn nu(h_m: f64, d1_m: f64, d2_m: f64, wavelength_m: f64) -> f64 {
    h_m * (2.0 / wavelength_m * (1.0 / d1_m + 1.0 / d2_m)).sqrt()
}

/// The equivalent edge of a bent path: its height above the line between the path's ends and its
/// distances from them along that line, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquivalentEdge {
    /// Height above the line between the ends.
    pub h_m: f64,
    /// From the start, along the line.
    pub d1_m: f64,
    /// From the end, along the line.
    pub d2_m: f64,
}

impl EquivalentEdge {
    /// Bullington's edge of the path `points` (start, the bends, end): the path is unrolled into a
    /// plane keeping each leg's length and each bend's angle, all bends one way (a taut string around
    /// convex obstacles turns one way), and the edge is where the first leg's line meets the last's.
    /// `None` for a straight path, a degenerate one, or one that turns too far to have such an edge.
    pub fn of(points: &[Point3<f64>]) -> Option<Self> {
        if points.len() < 3 {
            return None;
        }
        // The unrolled path: legs of the same lengths, turning left by each bend's angle.
        let mut heading = 0.0_f64;
        let mut at = Vector2::zeros();
        let mut first = None;
        let mut last = Vector2::zeros();
        for (i, w) in points.windows(2).enumerate() {
            let leg = w[1] - w[0];
            let length = leg.norm();
            if length < 1e-12 {
                return None;
            }
            if i > 0 {
                let before = w[0] - points[i - 1];
                let cos = (before.dot(&leg) / (before.norm() * length)).clamp(-1.0, 1.0);
                heading += cos.acos();
            }
            let dir = Vector2::new(heading.cos(), heading.sin());
            first.get_or_insert(dir);
            last = dir;
            at += dir * length;
        }
        if heading <= 1e-12 || heading > MAX_TOTAL_TURN_RAD {
            return None;
        }
        let first = first?;
        // Apex: s·first = at − u·last for s, u > 0 (both legs run into it).
        let det = first.x * (-last.y) - first.y * (-last.x);
        if det.abs() < 1e-15 {
            return None;
        }
        let s = (at.x * (-last.y) - at.y * (-last.x)) / det;
        let apex = first * s;
        let chord = at.norm();
        let along = at / chord;
        let d1 = apex.dot(&along);
        let d2 = chord - d1;
        // The path turns left, so its bends and the apex lie right of the chord.
        let h = along.y * apex.x - along.x * apex.y;
        (s > 0.0 && d1 > 0.0 && d2 > 0.0).then_some(Self {
            h_m: h,
            d1_m: d1,
            d2_m: d2,
        })
    }

    /// The knife-edge loss of this edge at `wavelength_m`, dB.
    pub fn loss_db(&self, wavelength_m: f64) -> f64 {
        knife_edge_loss_db(nu(self.h_m, self.d1_m, self.d2_m, wavelength_m))
    }

    /// The carrier phase this edge adds at `wavelength_m` beyond the path's length, rad: exact for a
    /// single edge, Bullington's approximation where the path bends at several.
    pub fn phase_rad(&self, wavelength_m: f64) -> f64 {
        shadow_phase_rad(nu(self.h_m, self.d1_m, self.d2_m, wavelength_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Fresnel integrals C(ν), S(ν) by Simpson's rule: the exact knife-edge field that Eq. (31)
    /// approximates.
    fn fresnel(nu: f64) -> (f64, f64) {
        let n = 20_000;
        let h = nu / n as f64;
        let (mut c, mut s) = (0.0, 0.0);
        for i in 0..=n {
            let t = i as f64 * h;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let phase = std::f64::consts::FRAC_PI_2 * t * t;
            c += w * phase.cos();
            s += w * phase.sin();
        }
        (c * h / 3.0, s * h / 3.0)
    }

    /// ITU-R P.526 Eq. (30): J(ν) = −20 log10(√((1 − C − S)² + (C − S)²) / 2).
    fn exact_loss_db(nu: f64) -> f64 {
        let (c, s) = fresnel(nu);
        -20.0 * (((1.0 - c - s).powi(2) + (c - s).powi(2)).sqrt() / 2.0).log10()
    }

    #[test]
    fn the_approximation_follows_the_fresnel_integrals() {
        // P.526 gives Eq. (31) as an approximation of Eq. (30); it holds to well under 1 dB.
        for i in 0..=60 {
            let nu = -0.7 + 0.1 * i as f64;
            let (approx, exact) = (knife_edge_loss_db(nu), exact_loss_db(nu));
            assert!((approx - exact).abs() < 0.6, "ν {nu}: {approx} vs {exact}");
        }
        // Grazing incidence halves the field: 6.02 dB.
        assert!((exact_loss_db(0.0) - 20.0 * 2f64.log10()).abs() < 1e-6);
        assert!((knife_edge_loss_db(0.0) - 6.02).abs() < 0.1);
        // Deep shadow: J → 13 + 20 log10 ν (P.526 §4.1's large-ν form).
        assert!((knife_edge_loss_db(10.0) - 33.0).abs() < 0.2);
        assert_eq!(knife_edge_loss_db(-1.0), 0.0);
    }

    /// The knife-edge field F(ν) = (1 + j)/2 · [(½ − C(ν)) − j(½ − S(ν))] from the Simpson integrals,
    /// turned back by the excess path's own phase e^(−jπν²/2), has the phase `shadow_phase_rad` gives:
    /// 0 at grazing, −π/4 deep in the shadow.
    #[test]
    fn the_shadow_phase_follows_the_fresnel_integrals() {
        for i in 0..=40 {
            let nu = 0.15 * i as f64;
            let (c, s) = fresnel(nu);
            let (a, b) = (0.5 - c, -(0.5 - s));
            // (1 + j)/2 · (a + jb), then turned by +πν²/2.
            let (re, im) = ((a - b) / 2.0, (a + b) / 2.0);
            let turn = std::f64::consts::FRAC_PI_2 * nu * nu;
            let (re, im) = (
                re * turn.cos() - im * turn.sin(),
                re * turn.sin() + im * turn.cos(),
            );
            let exact = im.atan2(re);
            assert!(
                (shadow_phase_rad(nu) - exact).abs() < 0.03,
                "ν {nu}: {} against {exact} rad",
                shadow_phase_rad(nu)
            );
        }
        assert_eq!(shadow_phase_rad(0.0), 0.0);
        assert!((shadow_phase_rad(50.0) + std::f64::consts::FRAC_PI_4).abs() < 0.01);
    }

    #[test]
    fn nu_agrees_with_p526s_angle_and_path_difference_forms() {
        // For small h, Eq. (26) agrees with Eq. (27), ν = θ √(2 / (λ (1/d1 + 1/d2))) with θ the
        // diffraction angle, and with ν = √(4 Δ / λ), Δ the excess path.
        let (h, d1, d2, lambda): (f64, f64, f64, f64) = (0.05, 2.0, 3.0, 0.0462);
        let theta = (h / d1).atan() + (h / d2).atan();
        let delta = (d1 * d1 + h * h).sqrt() + (d2 * d2 + h * h).sqrt() - d1 - d2;
        let v = nu(h, d1, d2, lambda);
        let by_angle = theta * (2.0 / (lambda * (1.0 / d1 + 1.0 / d2))).sqrt();
        assert!((v - by_angle).abs() / v < 1e-3, "{v} vs {by_angle}");
        assert!((v - (4.0 * delta / lambda).sqrt()).abs() / v < 1e-3);
    }

    #[test]
    fn a_single_edge_is_its_own_equivalent_edge() {
        let a = Point3::new(0.0, 0.0, 1.0);
        let edge = Point3::new(1.5, 0.3, 1.2);
        let t = Point3::new(4.0, 0.0, 0.8);
        let e = EquivalentEdge::of(&[a, edge, t]).unwrap();
        // The edge's distance from the line a–t and its foot's distances from the ends.
        let line = (t - a).normalize();
        let foot = (edge - a).dot(&line);
        let h = ((edge - a) - line * foot).norm();
        assert!((e.h_m - h).abs() < 1e-12, "{e:?} vs h {h}");
        assert!((e.d1_m - foot).abs() < 1e-12);
        assert!((e.d2_m - ((t - a).norm() - foot)).abs() < 1e-12);
    }

    #[test]
    fn two_edges_meet_where_the_outer_legs_do() {
        // A 1 m thick screen 1 m high between ends at 0 m, 2 m from it on either side, in one plane:
        // the legs from the ends to the top corners meet above the screen's middle at 1 + 2·(0.5/2).
        let a = Point3::new(0.0, 0.0, 0.0);
        let t = Point3::new(5.0, 0.0, 0.0);
        let path = [a, Point3::new(2.0, 0.0, 1.0), Point3::new(3.0, 0.0, 1.0), t];
        let e = EquivalentEdge::of(&path).unwrap();
        assert!((e.h_m - 1.25).abs() < 1e-12, "{e:?}");
        assert!((e.d1_m - 2.5).abs() < 1e-12 && (e.d2_m - 2.5).abs() < 1e-12);
        // A straight path has none; one doubling back has none.
        assert!(EquivalentEdge::of(&[a, Point3::new(1.0, 0.0, 0.0), t]).is_none());
        let back = [
            a,
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(-1.0, 1.0, 0.0),
            t,
        ];
        assert!(EquivalentEdge::of(&back).is_none());
    }
}
