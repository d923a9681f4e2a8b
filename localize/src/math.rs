//! The math types of the crate, named once (after parry's `math` module).
//!
//! All lengths are metres. Positions are in the robot frame: origin at the robot centre, x forward,
//! y left, z up, as in the paper's Fig. 6.

/// Scalar type of every computation.
pub type Real = f64;
/// A point in the robot frame.
pub type Point3 = nalgebra::Point3<Real>;
/// A displacement in the robot frame.
pub type Vector3 = nalgebra::Vector3<Real>;
/// A point in the anchors' plane (x, y of the robot frame).
pub type Point2 = nalgebra::Point2<Real>;
/// A displacement in the anchors' plane.
pub type Vector2 = nalgebra::Vector2<Real>;
/// A 2 × 2 matrix (covariances in the anchors' plane).
pub type Matrix2 = nalgebra::Matrix2<Real>;

/// The median of `values` (reordered in place; the mean of the middle two for an even count), `None`
/// for none.
pub fn median(values: &mut [Real]) -> Option<Real> {
    values.sort_by(Real::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}
