//! The signed solid angle of a triangle seen from a point: Van Oosterom & Strackee,
//! "The solid angle of a plane triangle" (1983). Positive when the triangle's corners
//! run counter-clockwise seen from the point's side.

use crate::math::DVec3;

/// Solid angle of triangle `[a, b, c]` seen from `p`, in steradians, in (−2π, 2π),
/// signed by orientation: the angles of a closed outward mesh sum to 4π inside, 0
/// outside.
pub fn solid_angle(p: DVec3, triangle: [DVec3; 3]) -> f64 {
    let (numerator, denominator) = half_solid_angle_parts(p, triangle);
    2.0 * numerator.atan2(denominator)
}

/// The solid angle of `triangle` seen from `p` is `2 · atan2(numerator, denominator)`
/// of these (returned as `(numerator, denominator)`): a sum of many solid angles can
/// then take a single `atan2`.
pub fn half_solid_angle_parts(p: DVec3, [a, b, c]: [DVec3; 3]) -> (f64, f64) {
    let (a, b, c) = (a - p, b - p, c - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let numerator = a.dot(b.cross(c));
    let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    (numerator, denominator)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn an_octant_is_an_eighth_of_the_sphere() {
        // The triangle X, Y, Z seen from the origin covers one octant: 4π / 8.
        let t = [DVec3::X, DVec3::Y, DVec3::Z];
        assert!((solid_angle(DVec3::ZERO, t) - PI / 2.0).abs() < 1e-14);
        assert!((solid_angle(DVec3::ZERO, [t[0], t[2], t[1]]) + PI / 2.0).abs() < 1e-14);
    }
}
