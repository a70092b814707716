//! The exact distance between two triangles, and the closest points of two segments.
//!
//! Two triangles that do not intersect have their closest pair either between two
//! edges (nine segment–segment tests) or between a corner of one and the face of the
//! other (six point–triangle tests) [Ericson, *Real-Time Collision Detection*, 2005,
//! §5.1.9 and §5.2.7; PQP's `TriDist` reduces the same cases]. Triangles that
//! intersect are at distance 0: then an edge of one pierces the other (or, coplanar,
//! two edges cross or one triangle holds a corner of the other), which the
//! segment–triangle test below and the fifteen tests above find.

use super::point_triangle::closest_point_triangle;
use crate::math::DVec3;

/// The closest pair of two triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrianglePair {
    /// The distance (0 when they touch or intersect).
    pub distance: f64,
    /// The point on the first triangle.
    pub on_first: DVec3,
    /// The point on the second triangle.
    pub on_second: DVec3,
}

/// Closest points of segments `p1`–`q1` and `p2`–`q2` (Ericson §5.1.9): the parameters
/// (s, t) in [0, 1]² and the points `p1 + s(q1 − p1)`, `p2 + t(q2 − p2)`. Degenerate
/// segments (points) are handled.
pub fn closest_points_segments(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> (DVec3, DVec3) {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    // Relative to the segments' scale: a zero-length segment is a point.
    let tiny = 1e-30 * (a + e).max(f64::MIN_POSITIVE);
    let (s, t) = if a <= tiny && e <= tiny {
        (0.0, 0.0)
    } else if a <= tiny {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= tiny {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            // Parallel segments (denom 0): any s works; take 0 and clamp t.
            let mut s = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p1 + d1 * s, p2 + d2 * t)
}

/// Where segment `p`–`q` crosses triangle `[a, b, c]`, if it does (touching counts).
/// A segment in the triangle's plane returns None: the edge tests handle that case.
fn segment_hits_triangle(p: DVec3, q: DVec3, [a, b, c]: [DVec3; 3]) -> Option<DVec3> {
    let n = (b - a).cross(c - a);
    let dp = n.dot(p - a);
    let dq = n.dot(q - a);
    if dp * dq > 0.0 || dp == dq {
        return None;
    }
    let x = p + (q - p) * (dp / (dp - dq));
    // Inside test by the signs of the three sub-triangle normals along n.
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|&(u, v)| (v - u).cross(x - u).dot(n) >= 0.0);
    inside.then_some(x)
}

/// The exact distance between triangles `s` and `t`, with the closest pair.
pub fn triangle_distance(s: [DVec3; 3], t: [DVec3; 3]) -> TrianglePair {
    for (tri, other) in [(s, t), (t, s)] {
        for i in 0..3 {
            if let Some(x) = segment_hits_triangle(other[i], other[(i + 1) % 3], tri) {
                return TrianglePair {
                    distance: 0.0,
                    on_first: x,
                    on_second: x,
                };
            }
        }
    }
    let mut best = TrianglePair {
        distance: f64::INFINITY,
        on_first: s[0],
        on_second: t[0],
    };
    let mut consider = |on_first: DVec3, on_second: DVec3| {
        let d2 = on_first.distance_squared(on_second);
        if d2 < best.distance {
            best = TrianglePair {
                distance: d2,
                on_first,
                on_second,
            };
        }
    };
    for i in 0..3 {
        for j in 0..3 {
            let (a, b) = closest_points_segments(s[i], s[(i + 1) % 3], t[j], t[(j + 1) % 3]);
            consider(a, b);
        }
    }
    for &p in &s {
        consider(p, closest_point_triangle(p, t).point);
    }
    for &p in &t {
        consider(closest_point_triangle(p, s).point, p);
    }
    best.distance = best.distance.sqrt();
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::UnitRandom;

    /// The distance by dense sampling of both triangles (barycentric grids): an upper
    /// bound that converges to the exact distance.
    fn sampled_distance(s: [DVec3; 3], t: [DVec3; 3], n: usize) -> f64 {
        let points = |tri: [DVec3; 3]| {
            let mut out = Vec::new();
            for i in 0..=n {
                for j in 0..=n - i {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    out.push(tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v);
                }
            }
            out
        };
        let (ps, pt) = (points(s), points(t));
        let mut best = f64::INFINITY;
        for a in &ps {
            for b in &pt {
                best = best.min(a.distance(*b));
            }
        }
        best
    }

    fn check(s: [DVec3; 3], t: [DVec3; 3], what: &str) {
        let exact = triangle_distance(s, t);
        let sampled = sampled_distance(s, t, 60);
        // Sampling overestimates by at most the grid spacing (edges ≤ ~3 here).
        assert!(
            exact.distance <= sampled + 1e-12 && sampled - exact.distance < 0.06,
            "{what}: exact {} sampled {sampled}",
            exact.distance
        );
        assert!(
            (exact.on_first.distance(exact.on_second) - exact.distance).abs() < 1e-12,
            "{what}"
        );
        let swapped = triangle_distance(t, s);
        assert!((swapped.distance - exact.distance).abs() < 1e-12, "{what}");
    }

    fn v(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z)
    }

    #[test]
    fn parallel_crossing_touching_and_degenerate_pairs_match_sampling() {
        let base = [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
        // Parallel planes, overlapping in projection: the plane gap.
        let parallel = [v(0.2, 0.2, 0.5), v(1.2, 0.2, 0.5), v(0.2, 1.2, 0.5)];
        assert!((triangle_distance(base, parallel).distance - 0.5).abs() < 1e-15);
        check(base, parallel, "parallel");
        // Crossing: the second pierces the first.
        let crossing = [v(0.2, 0.2, -1.0), v(0.3, 0.2, 1.0), v(0.2, 0.4, 1.0)];
        assert_eq!(triangle_distance(base, crossing).distance, 0.0);
        check(base, crossing, "crossing");
        // Touching at a corner.
        let touching = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(1.0, 0.0, 1.0)];
        assert!(triangle_distance(base, touching).distance < 1e-15);
        // Edge against edge, skew: closest points inside both edges.
        let skew = [v(0.5, -1.0, 0.3), v(0.5, 1.0, 0.3), v(0.5, 0.0, 2.0)];
        check(base, skew, "skew edges");
        // Degenerate: a needle and a point-like triangle.
        let needle = [v(2.0, 2.0, 0.0), v(3.0, 3.0, 0.0), v(2.5, 2.5, 0.0)];
        check(base, needle, "needle");
        let point = [v(0.3, 0.3, 0.7); 3];
        assert!((triangle_distance(base, point).distance - 0.7).abs() < 1e-15);
        // Coplanar, disjoint and overlapping.
        let coplanar = [v(1.0, 1.0, 0.0), v(2.0, 1.0, 0.0), v(1.0, 2.0, 0.0)];
        check(base, coplanar, "coplanar apart");
        let overlapping = [v(0.1, 0.1, 0.0), v(2.0, 0.1, 0.0), v(0.1, 2.0, 0.0)];
        assert!(triangle_distance(base, overlapping).distance < 1e-15);
    }

    #[test]
    fn random_pairs_match_sampling() {
        let mut rng = UnitRandom::new(7);
        let mut p = || {
            v(
                rng.next_f64() * 2.0,
                rng.next_f64() * 2.0,
                rng.next_f64() * 2.0,
            )
        };
        for i in 0..150 {
            let s = [p(), p(), p()];
            let t = [p() + v(0.5, 0.0, 0.0), p(), p()];
            check(s, t, &format!("random pair {i}"));
        }
    }

    #[test]
    fn segments_closest_points() {
        let (a, b) = closest_points_segments(
            v(0.0, 0.0, 0.0),
            v(2.0, 0.0, 0.0),
            v(1.0, -1.0, 1.0),
            v(1.0, 1.0, 1.0),
        );
        assert!(a.distance(v(1.0, 0.0, 0.0)) < 1e-15);
        assert!(b.distance(v(1.0, 0.0, 1.0)) < 1e-15);
        // Parallel, overlapping: any pair at the gap.
        let (a, b) = closest_points_segments(
            v(0.0, 0.0, 0.0),
            v(2.0, 0.0, 0.0),
            v(1.0, 1.0, 0.0),
            v(3.0, 1.0, 0.0),
        );
        assert!((a.distance(b) - 1.0).abs() < 1e-15);
    }
}
