//! `/scene/uncertainty`: each estimate's horizontal covariance as its 95 % ellipse, drawn as RViz
//! draws a covariance: a flat translucent ellipsoid in base_link at the estimate's height, its axes
//! those of the covariance, coloured like the estimator in the shipped layout. One sphere primitive
//! per estimate keeps the topic to about a hundred bytes per estimator and update.

use foxglove::messages as fg;
use nalgebra::{Isometry3, Matrix2, Point3, Translation3, UnitQuaternion, Vector3};

use super::encode::{Stamp, color, pose, xyz};
use super::topics::frames;
use super::wire::Proto;

/// The ellipse holds 95 % of a 2-D Gaussian: √χ²₂(0.95) = √(−2 ln 0.05) standard deviations.
pub const SIGMAS_95: f64 = 2.447_746_830_680_816;
/// Thickness of the flat ellipsoid, m.
const THICKNESS_M: f64 = 0.01;
/// Opacity: the ellipse must not hide the estimate's arrow or the truth beneath it.
const ALPHA: f64 = 0.35;

/// The estimators' colours, in list order (the shipped layout's `/estimate/<name>` colours for the
/// default list; then again from the start).
const PALETTE: [(f64, f64, f64); 8] = [
    (0.306, 0.596, 0.886),
    (0.961, 0.467, 0.302),
    (0.627, 0.831, 0.408),
    (0.929, 0.333, 0.396),
    (0.675, 0.573, 0.925),
    (1.0, 0.808, 0.329),
    (0.282, 0.812, 0.678),
    (0.925, 0.529, 0.753),
];

/// The colour of the `i`-th estimator.
pub fn color_of(i: usize) -> fg::Color {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    fg::Color { r, g, b, a: ALPHA }
}

/// The 95 % ellipse of `covariance` around `centre`: its pose (centre, turned about z to the major
/// axis) and its full axis lengths 2 k √λ for the covariance's eigenvalues λ (closed form of the
/// symmetric 2 × 2 eigenproblem); `None` for a covariance that is not positive definite or finite.
pub fn ellipse(
    centre: &Point3<f64>,
    covariance: &Matrix2<f64>,
) -> Option<(Isometry3<f64>, [f64; 2])> {
    let (a, b, c) = (
        covariance[(0, 0)],
        0.5 * (covariance[(0, 1)] + covariance[(1, 0)]),
        covariance[(1, 1)],
    );
    let mean = 0.5 * (a + c);
    let spread = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (major, minor) = (mean + spread, mean - spread);
    if !(minor > 0.0 && major.is_finite() && centre.coords.iter().all(|v| v.is_finite())) {
        return None;
    }
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let at = Isometry3::from_parts(
        Translation3::from(centre.coords),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle),
    );
    Some((
        at,
        [
            2.0 * SIGMAS_95 * major.sqrt(),
            2.0 * SIGMAS_95 * minor.sqrt(),
        ],
    ))
}

/// Encodes the ellipses of a run's estimators update by update; remembers which it showed, so an
/// estimator that stops giving a covariance has its ellipse deleted, not left on screen.
#[derive(Debug, Clone)]
pub struct UncertaintyEncoder {
    /// `uncertainty/<name>`, in estimator order.
    ids: Vec<String>,
    shown: Vec<bool>,
}

impl UncertaintyEncoder {
    /// For the estimators `methods`, in the order of their estimates.
    pub fn new(methods: &[String]) -> Self {
        Self {
            ids: methods.iter().map(|m| format!("uncertainty/{m}")).collect(),
            shown: vec![false; methods.len()],
        }
    }

    /// Whether this update has anything to say: an ellipse to draw or one to delete.
    pub fn has_news(&self, covariances: &[Option<Matrix2<f64>>]) -> bool {
        covariances
            .iter()
            .zip(&self.shown)
            .any(|(c, shown)| c.is_some() || *shown)
    }

    /// One update's foxglove.SceneUpdate { deletions = 1, entities = 2 }: a
    /// foxglove.SceneEntityDeletion { timestamp = 1, type = 2 (MATCHING_ID), id = 3 } for each ellipse
    /// shown before and not now, and an entity `uncertainty/<name>` { timestamp = 1, frame_id = 2,
    /// id = 3, spheres = 9 } per estimate with a usable covariance, its foxglove.SpherePrimitive
    /// { pose = 1, size = 2, color = 3 }.
    pub fn encode(
        &mut self,
        out: &mut Vec<u8>,
        stamp: &Stamp,
        estimates: &[Option<Point3<f64>>],
        covariances: &[Option<Matrix2<f64>>],
    ) {
        let p = &mut Proto(out);
        let ellipses: Vec<Option<(Isometry3<f64>, [f64; 2])>> = estimates
            .iter()
            .zip(covariances)
            .map(|(e, c)| e.as_ref().zip(c.as_ref()).and_then(|(e, c)| ellipse(e, c)))
            .collect();
        for ((id, shown), o) in self.ids.iter().zip(&self.shown).zip(&ellipses) {
            if *shown && o.is_none() {
                p.message(1, |p| {
                    stamp.write(p, 1);
                    p.enumeration(2, fg::scene_entity_deletion::Type::MatchingId as u32);
                    p.string(3, id);
                });
            }
        }
        for (i, (id, o)) in self.ids.iter().zip(&ellipses).enumerate() {
            let Some((at, [major, minor])) = o else {
                continue;
            };
            p.message(2, |p| {
                stamp.write(p, 1);
                p.string(2, frames::BASE_LINK);
                p.string(3, id);
                p.message(9, |p| {
                    pose(p, 1, at);
                    xyz(p, 2, *major, *minor, THICKNESS_M);
                    color(p, 3, &color_of(i));
                });
            });
        }
        for (shown, o) in self.shown.iter_mut().zip(&ellipses) {
            *shown = o.is_some();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::convert::{pose as fg_pose, timestamp};
    use prost::Message;

    #[test]
    fn the_ellipse_is_the_95_percent_contour() {
        // SDs 0.3 m and 0.1 m, the major axis turned to 30°: full axes 2 × 2.448 × (0.3, 0.1) m, and
        // the ends of both axes at Mahalanobis distance √χ²₂(0.95) = √5.991.
        let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        let r = Matrix2::new(c, -s, s, c);
        let cov = r * Matrix2::new(0.09, 0.0, 0.0, 0.01) * r.transpose();
        let centre = Point3::new(2.0, -1.0, 0.6);
        let (at, [major, minor]) = ellipse(&centre, &cov).unwrap();
        assert!((major - 2.0 * 2.447_746_830_680_816 * 0.3).abs() < 1e-12);
        assert!((minor - 2.0 * 2.447_746_830_680_816 * 0.1).abs() < 1e-12);
        assert!((at.rotation.euler_angles().2 - 30f64.to_radians()).abs() < 1e-12);
        assert_eq!(at.translation.vector, centre.coords);
        let inv = cov.try_inverse().unwrap();
        for end in [
            at * Point3::new(major / 2.0, 0.0, 0.0),
            at * Point3::new(0.0, minor / 2.0, 0.0),
        ] {
            let d = nalgebra::Vector2::new(end.x - centre.x, end.y - centre.y);
            assert!(((d.transpose() * inv * d)[0] - 5.991_464_547_107_979).abs() < 1e-9);
        }
        assert!(ellipse(&centre, &Matrix2::new(1.0, 2.0, 2.0, 1.0)).is_none());
        assert!(ellipse(&centre, &Matrix2::new(f64::NAN, 0.0, 0.0, 1.0)).is_none());
    }

    #[test]
    fn the_encoding_is_prosts_and_a_vanished_ellipse_is_deleted() {
        let methods: Vec<String> = vec!["nlls".into(), "ls".into(), "ekf".into()];
        let mut encoder = UncertaintyEncoder::new(&methods);
        let estimates = [
            Some(Point3::new(1.0, 0.5, 0.6)),
            Some(Point3::new(2.0, 0.0, 0.6)),
            Some(Point3::new(1.5, -0.5, 0.6)),
        ];
        let first = [
            Some(Matrix2::new(0.04, 0.01, 0.01, 0.02)),
            None,
            Some(Matrix2::new(0.01, 0.0, 0.0, 0.01)),
        ];
        let entity = |i: usize, t: f64, c: &Matrix2<f64>| {
            let (at, [major, minor]) = ellipse(&estimates[i].unwrap(), c).unwrap();
            fg::SceneEntity {
                timestamp: Some(timestamp(t)),
                frame_id: frames::BASE_LINK.into(),
                id: format!("uncertainty/{}", methods[i]),
                spheres: vec![fg::SpherePrimitive {
                    pose: Some(fg_pose(&at)),
                    size: Some(fg::Vector3 {
                        x: major,
                        y: minor,
                        z: THICKNESS_M,
                    }),
                    color: Some(color_of(i)),
                }],
                ..Default::default()
            }
        };
        let mut ours = Vec::new();
        assert!(encoder.has_news(&first));
        encoder.encode(&mut ours, &Stamp::of(12.3), &estimates, &first);
        let reference = fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![
                entity(0, 12.3, &first[0].unwrap()),
                entity(2, 12.3, &first[2].unwrap()),
            ],
        };
        assert_eq!(ours, reference.encode_to_vec());

        // Next update: nlls gives none; its ellipse is deleted, ekf's replaced.
        let second = [None, None, first[2]];
        ours.clear();
        encoder.encode(&mut ours, &Stamp::of(12.4), &estimates, &second);
        let reference = fg::SceneUpdate {
            deletions: vec![fg::SceneEntityDeletion {
                timestamp: Some(timestamp(12.4)),
                r#type: fg::scene_entity_deletion::Type::MatchingId as i32,
                id: "uncertainty/nlls".into(),
            }],
            entities: vec![entity(2, 12.4, &first[2].unwrap())],
        };
        assert_eq!(ours, reference.encode_to_vec());
        ours.clear();
        encoder.encode(&mut ours, &Stamp::of(12.5), &estimates, &[None, None, None]);
        assert!(
            !encoder.has_news(&[None, None, None]),
            "nothing left to delete"
        );
    }
}
