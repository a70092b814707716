//! Whether a ray crosses a triangle: Möller & Trumbore, "Fast, minimum storage
//! ray/triangle intersection" (1997).

use crate::math::DVec3;

/// Whether the ray `origin + t·dir`, t > 0, crosses triangle `[a, b, c]` (either side).
/// A ray parallel to the plane (|det| ≤ 1e-14 of the edge lengths, `dir` unit) does not
/// cross; a ray through an edge or corner may count for both triangles that share it,
/// which is why the lab's parity test needs rays that graze nothing.
pub fn ray_crosses_triangle(origin: DVec3, dir: DVec3, [a, b, c]: [DVec3; 3]) -> bool {
    let e1 = b - a;
    let e2 = c - a;
    let h = dir.cross(e2);
    let det = e1.dot(h);
    // Parallel to the plane, relative to the triangle's scale (dir is unit).
    if det.abs() <= 1e-14 * e1.length() * e2.length() {
        return false;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = inv * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = inv * dir.dot(q);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    inv * e2.dot(q) > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_in_front_only() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let inside = DVec3::new(0.2, 0.2, -1.0);
        assert!(ray_crosses_triangle(inside, DVec3::Z, t));
        // Behind the origin, beside the triangle, parallel to it: no crossing.
        assert!(!ray_crosses_triangle(inside, -DVec3::Z, t));
        assert!(!ray_crosses_triangle(
            DVec3::new(0.8, 0.8, -1.0),
            DVec3::Z,
            t
        ));
        assert!(!ray_crosses_triangle(
            DVec3::new(0.2, 0.2, 0.0),
            DVec3::X,
            t
        ));
    }
}
