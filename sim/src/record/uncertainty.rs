//! `/scene/uncertainty`: each estimate's horizontal covariance as its 95 % ellipse, a closed line in
//! base_link at the estimate's height, coloured like the estimator in the shipped layout.

use foxglove::messages as fg;
use nalgebra::{Isometry3, Matrix2, Point3};

use super::encode::{Stamp, color, pose, xyz};
use super::topics::frames;
use super::wire::Proto;

/// The ellipse holds 95 % of a 2-D Gaussian: √χ²₂(0.95) = √(−2 ln 0.05) standard deviations.
pub const SIGMAS_95: f64 = 2.447_746_830_680_816;
/// Points of an outline.
const POINTS: usize = 48;
/// Line width, m.
const THICKNESS_M: f64 = 0.015;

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
    fg::Color { r, g, b, a: 1.0 }
}

/// The outline of the 95 % ellipse of `covariance` around `centre`: centre + k L (cos φ, sin φ) with
/// L Lᵀ = covariance (Cholesky); `None` for a covariance that is not positive definite or finite.
pub fn outline(centre: &Point3<f64>, covariance: &Matrix2<f64>) -> Option<[Point3<f64>; POINTS]> {
    let l = covariance.cholesky()?.l();
    if !l.iter().all(|v| v.is_finite()) {
        return None;
    }
    Some(std::array::from_fn(|k| {
        let phi = std::f64::consts::TAU * k as f64 / POINTS as f64;
        let d = l * nalgebra::Vector2::new(phi.cos(), phi.sin()) * SIGMAS_95;
        Point3::new(centre.x + d.x, centre.y + d.y, centre.z)
    }))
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
    /// id = 3, lines = 11 } per estimate with a usable covariance, its foxglove.LinePrimitive
    /// { type = 1 (LINE_LOOP), pose = 2, thickness = 3, points = 5, color = 6 }.
    pub fn encode(
        &mut self,
        out: &mut Vec<u8>,
        stamp: &Stamp,
        estimates: &[Option<Point3<f64>>],
        covariances: &[Option<Matrix2<f64>>],
    ) {
        let p = &mut Proto(out);
        let outlines: Vec<Option<[Point3<f64>; POINTS]>> = estimates
            .iter()
            .zip(covariances)
            .map(|(e, c)| e.as_ref().zip(c.as_ref()).and_then(|(e, c)| outline(e, c)))
            .collect();
        for ((id, shown), o) in self.ids.iter().zip(&self.shown).zip(&outlines) {
            if *shown && o.is_none() {
                p.message(1, |p| {
                    stamp.write(p, 1);
                    p.enumeration(2, fg::scene_entity_deletion::Type::MatchingId as u32);
                    p.string(3, id);
                });
            }
        }
        for (i, (id, o)) in self.ids.iter().zip(&outlines).enumerate() {
            let Some(points) = o else { continue };
            p.message(2, |p| {
                stamp.write(p, 1);
                p.string(2, frames::BASE_LINK);
                p.string(3, id);
                p.message(11, |p| {
                    p.enumeration(1, fg::line_primitive::Type::LineLoop as u32);
                    pose(p, 2, &Isometry3::identity());
                    p.double(3, THICKNESS_M);
                    for q in points {
                        xyz(p, 5, q.x, q.y, q.z);
                    }
                    color(p, 6, &color_of(i));
                });
            });
        }
        for (shown, o) in self.shown.iter_mut().zip(&outlines) {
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
    fn the_outline_is_the_95_percent_contour() {
        // A covariance with SDs 0.3 m and 0.1 m, turned by 30°: every outline point has Mahalanobis
        // distance √χ²₂(0.95), and the extreme along the major axis is 2.448 × 0.3 m from the centre.
        let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        let r = Matrix2::new(c, -s, s, c);
        let cov = r * Matrix2::new(0.09, 0.0, 0.0, 0.01) * r.transpose();
        let centre = Point3::new(2.0, -1.0, 0.6);
        let points = outline(&centre, &cov).unwrap();
        let inv = cov.try_inverse().unwrap();
        let mut reach: f64 = 0.0;
        for q in &points {
            let d = nalgebra::Vector2::new(q.x - centre.x, q.y - centre.y);
            assert!(((d.transpose() * inv * d)[0] - 5.991_464_547).abs() < 1e-6);
            assert_eq!(q.z, centre.z);
            reach = reach.max(d.norm());
        }
        assert!((reach - SIGMAS_95 * 0.3).abs() < 0.01, "{reach}");
        assert!(outline(&centre, &Matrix2::new(1.0, 2.0, 2.0, 1.0)).is_none());
        assert!(outline(&centre, &Matrix2::new(f64::NAN, 0.0, 0.0, 1.0)).is_none());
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
        let entity = |i: usize, t: f64, c: &Matrix2<f64>| fg::SceneEntity {
            timestamp: Some(timestamp(t)),
            frame_id: frames::BASE_LINK.into(),
            id: format!("uncertainty/{}", methods[i]),
            lines: vec![fg::LinePrimitive {
                r#type: fg::line_primitive::Type::LineLoop as i32,
                pose: Some(fg_pose(&Isometry3::identity())),
                thickness: THICKNESS_M,
                scale_invariant: false,
                points: outline(&estimates[i].unwrap(), c)
                    .unwrap()
                    .iter()
                    .map(crate::record::convert::point)
                    .collect(),
                color: Some(color_of(i)),
                colors: Vec::new(),
                indices: Vec::new(),
            }],
            ..Default::default()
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
