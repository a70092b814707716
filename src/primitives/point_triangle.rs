//! Exact closest point on a triangle, with the feature it lies on, after Ericson,
//! *Real-Time Collision Detection* §5.1.5 (Voronoi regions of the vertices, edges and
//! face). Degenerate triangles (zero area, needles, repeated corners) fall back to the
//! closest of the three edges, so the result is never NaN for finite input.

use crate::math::DVec3;

/// Where on a triangle `[a, b, c]` the closest point lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Feature {
    /// Strictly inside the face.
    Face,
    /// On edge k: 0 = a–b, 1 = b–c, 2 = c–a.
    Edge(u8),
    /// At corner k: 0 = a, 1 = b, 2 = c.
    Vertex(u8),
}

impl Feature {
    /// `face`, `edge` or `vertex`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Face => "face",
            Self::Edge(_) => "edge",
            Self::Vertex(_) => "vertex",
        }
    }
}

/// The closest point and its feature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The point on the triangle.
    pub point: DVec3,
    /// The feature it lies on.
    pub feature: Feature,
    /// ‖p − point‖².
    pub distance_squared: f64,
}

/// Closest point to `p` on segment `a`–`b` as a parameter in [0, 1] (0 for a
/// zero-length segment).
fn segment_parameter(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

fn result(p: DVec3, point: DVec3, feature: Feature) -> ClosestPoint {
    ClosestPoint {
        point,
        feature,
        distance_squared: p.distance_squared(point),
    }
}

/// The closest of the three edges (for degenerate triangles).
fn closest_on_edges(p: DVec3, corners: [DVec3; 3]) -> ClosestPoint {
    let mut best: Option<ClosestPoint> = None;
    for k in 0..3u8 {
        let (a, b) = (corners[k as usize], corners[(k as usize + 1) % 3]);
        let t = segment_parameter(p, a, b);
        let feature = if t <= 0.0 {
            Feature::Vertex(k)
        } else if t >= 1.0 {
            Feature::Vertex((k + 1) % 3)
        } else {
            Feature::Edge(k)
        };
        let candidate = result(p, a + (b - a) * t, feature);
        if best.is_none_or(|b| candidate.distance_squared < b.distance_squared) {
            best = Some(candidate);
        }
    }
    best.unwrap_or_else(|| result(p, corners[0], Feature::Vertex(0)))
}

/// The exact closest point to `p` on triangle `[a, b, c]`.
///
/// ```
/// # use geolab::math::DVec3;
/// # use geolab::primitives::{closest_point_triangle, Feature};
/// // Above the middle of the unit right triangle: the foot of the perpendicular.
/// let c = closest_point_triangle(DVec3::new(0.25, 0.25, 2.0), [DVec3::ZERO, DVec3::X, DVec3::Y]);
/// assert_eq!(c.point, DVec3::new(0.25, 0.25, 0.0));
/// assert_eq!(c.feature, Feature::Face);
/// assert_eq!(c.distance_squared, 4.0);
/// ```
#[inline]
pub fn closest_point_triangle(p: DVec3, triangle: [DVec3; 3]) -> ClosestPoint {
    match shape(triangle) {
        Shape::Regular => closest_point_regular(p, triangle),
        Shape::Thin => closest_point_thin(p, triangle),
        Shape::Degenerate => closest_on_edges(p, triangle),
    }
}

/// Height over the longest edge below which a triangle is [degenerate](is_degenerate).
const DEGENERATE_RATIO: f64 = 1e-8;
/// Height over the longest edge below which a triangle is [thin](is_thin).
const THIN_RATIO: f64 = 0.05;

/// Which point–triangle path a triangle takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// Ericson's Voronoi tests.
    Regular,
    /// [`closest_point_thin`].
    Thin,
    /// The closest of the edges.
    Degenerate,
}

/// The triangle's [`Shape`] from its height over its longest edge, compared squared
/// and without a division: |ab × ac|² = (height · longest)² against (ratio ·
/// longest²)². NaN corners make it degenerate.
#[inline]
fn shape([a, b, c]: [DVec3; 3]) -> Shape {
    let ab = b - a;
    let ac = c - a;
    let normal2 = ab.cross(ac).length_squared();
    let scale2 = ab
        .length_squared()
        .max(ac.length_squared())
        .max((c - b).length_squared());
    let scale4 = scale2 * scale2;
    if normal2 >= THIN_RATIO * THIN_RATIO * scale4 {
        Shape::Regular
    } else if normal2 > DEGENERATE_RATIO * DEGENERATE_RATIO * scale4 {
        Shape::Thin
    } else {
        Shape::Degenerate
    }
}

/// Whether the triangle is thinner than 1 : 20 (height over longest edge), where
/// [`closest_point_regular`] could lose more than 400 ε of its size; [`closest_point_triangle`]
/// then takes [`closest_point_thin`] (or the edges, when degenerate). Degenerate
/// triangles are thin too.
pub fn is_thin(triangle: [DVec3; 3]) -> bool {
    shape(triangle) != Shape::Regular
}

/// Whether the triangle has zero or nearly zero area: its height is at most 1e-8 of its
/// longest edge (NaN also counts). There the plane of [`closest_point_thin`] is
/// known to no better than the edges are: the closest of the three edges is within
/// that height of the exact answer.
pub fn is_degenerate(triangle: [DVec3; 3]) -> bool {
    shape(triangle) == Shape::Degenerate
}

/// The closest point on a [thin](is_thin) (but not degenerate) triangle, accurate where
/// [`closest_point_regular`]'s Voronoi tests are not.
///
/// The point is inside the face's prism when it is on the inner side of all three
/// edges, tested with the in-plane edge normals `N × e`: then the answer is its
/// projection on the plane. Otherwise it is the closest point of the edges it lies
/// outside of (the boundary of a convex polygon is nearest on an edge that faces the
/// point). `N` is taken at the largest angle, opposite the longest edge, where the
/// cross product loses least: its direction is good to about ε / sin of that angle,
/// so slivers keep an accurate answer. (Ericson's barycentric Voronoi tests lose
/// about ε / sin² instead, and on a sliver with sin 5e-9 put the closest point 0.05
/// off on a unit triangle.) About twice Ericson's cost.
#[inline(never)] // rare: kept out of the callers' hot loops
pub fn closest_point_thin(p: DVec3, [a, b, c]: [DVec3; 3]) -> ClosestPoint {
    let corners = [a, b, c];
    let edges = [b - a, c - b, a - c];
    let lengths = edges.map(DVec3::length_squared);
    // Edge k runs from corner k to corner k + 1; the angle at corner k is between
    // edge k and the reversed edge k − 1. The largest angle faces the longest edge.
    let normal = if lengths[1] >= lengths[0] && lengths[1] >= lengths[2] {
        edges[0].cross(-edges[2])
    } else if lengths[2] >= lengths[0] {
        edges[1].cross(-edges[0])
    } else {
        edges[2].cross(-edges[1])
    };
    let mut best: Option<ClosestPoint> = None;
    for k in 0..3u8 {
        let (from, to) = (corners[k as usize], corners[(k as usize + 1) % 3]);
        // The in-plane normal N × e points into the triangle.
        if normal.cross(edges[k as usize]).dot(p - from) >= 0.0 {
            continue;
        }
        let t = segment_parameter(p, from, to);
        let candidate = if t <= 0.0 {
            result(p, from, Feature::Vertex(k))
        } else if t >= 1.0 {
            result(p, to, Feature::Vertex((k + 1) % 3))
        } else {
            result(p, from + edges[k as usize] * t, Feature::Edge(k))
        };
        if best.is_none_or(|b| candidate.distance_squared < b.distance_squared) {
            best = Some(candidate);
        }
    }
    best.unwrap_or_else(|| {
        // Measured from the nearest corner: least rounding, and exactly 0 at a corner.
        let corner = corners
            .into_iter()
            .min_by(|x, y| p.distance_squared(*x).total_cmp(&p.distance_squared(*y)))
            .unwrap_or(a);
        let height = normal.dot(p - corner) / normal.length_squared();
        result(p, p - normal * height, Feature::Face)
    })
}

/// [`closest_point_triangle`] for a triangle known not to be [thin](is_thin) (for
/// callers that checked once, ahead of many queries): Ericson's Voronoi-region tests.
/// Same result, to the bit. Their 2 × 2 determinants lose about ε / (height /
/// longest edge)² to cancellation: at most 400 ε of the triangle's size here.
#[inline]
pub fn closest_point_regular(p: DVec3, [a, b, c]: [DVec3; 3]) -> ClosestPoint {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return result(p, a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return result(p, b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return result(p, a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return result(p, c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return result(p, a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return result(p, b + (c - b) * w, Feature::Edge(1));
    }
    let denom = va + vb + vc;
    if denom.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return closest_on_edges(p, [a, b, c]);
    }
    let v = vb / denom;
    let w = vc / denom;
    result(p, a + ab * v + ac * w, Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: [DVec3; 3] = [DVec3::ZERO, DVec3::X, DVec3::Y];

    /// Brute-force oracle: the minimum over a fine barycentric grid.
    fn sampled(p: DVec3, [a, b, c]: [DVec3; 3]) -> f64 {
        let n = 300;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let q = a + (b - a) * u + (c - a) * v;
                best = best.min(p.distance_squared(q));
            }
        }
        best
    }

    #[test]
    fn every_region_gives_the_right_feature() {
        let cases = [
            (DVec3::new(-1.0, -1.0, 0.5), Feature::Vertex(0), DVec3::ZERO),
            (DVec3::new(2.0, -0.5, 0.0), Feature::Vertex(1), DVec3::X),
            (DVec3::new(-0.5, 2.0, 1.0), Feature::Vertex(2), DVec3::Y),
            (
                DVec3::new(0.5, -1.0, 0.0),
                Feature::Edge(0),
                DVec3::new(0.5, 0.0, 0.0),
            ),
            (
                DVec3::new(1.0, 1.0, 0.0),
                Feature::Edge(1),
                DVec3::new(0.5, 0.5, 0.0),
            ),
            (
                DVec3::new(-1.0, 0.5, 3.0),
                Feature::Edge(2),
                DVec3::new(0.0, 0.5, 0.0),
            ),
            (
                DVec3::new(0.2, 0.3, -1.0),
                Feature::Face,
                DVec3::new(0.2, 0.3, 0.0),
            ),
        ];
        for (p, feature, point) in cases {
            let c = closest_point_triangle(p, T);
            assert_eq!(c.feature, feature, "{p}");
            assert!((c.point - point).length() < 1e-15, "{p}: {}", c.point);
        }
    }

    #[test]
    fn agrees_with_sampling_on_random_points() {
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        let tri = [
            DVec3::new(0.1, 0.2, 0.0),
            DVec3::new(1.3, -0.2, 0.4),
            DVec3::new(0.4, 1.1, -0.3),
        ];
        for _ in 0..50 {
            let p = DVec3::new(next(), next(), next());
            let exact = closest_point_triangle(p, tri).distance_squared;
            let grid = sampled(p, tri);
            assert!(exact <= grid + 1e-12, "exact {exact} above sampled {grid}");
            assert!(grid - exact < 2e-4, "exact {exact}, sampled {grid}");
        }
    }

    #[test]
    fn slivers_and_needles_keep_an_accurate_answer() {
        // Built in a local frame where the answers are known (the plane z = 0, the
        // long edge on the x axis, height `sine` over it), then turned and moved.
        // Turning rounds the corners by about 1e-16, which tilts the plane by about
        // that over the height: the tolerance. (Ericson's barycentric tests failed
        // it, 9e-8 off already at sine 1e-5.)
        let mut random = crate::math::UnitRandom::new(99);
        let mut next = || random.next_f64() - 0.5;
        for round in 0..120 {
            // Regular (Ericson's path) and thin ones (the careful path).
            let sine = [0.2, 0.06, 0.04, 1e-3, 1e-5, 1e-7][round % 6];
            let tip = if round / 18 % 2 == 0 { 0.4 } else { 1.0 }; // sliver, needle
            let x = DVec3::new(next(), next(), next()).normalize();
            let y = x.cross(DVec3::new(next(), next(), next())).normalize();
            let z = x.cross(y);
            let origin = DVec3::new(next(), next(), next()) * 4.0;
            let world = |l: DVec3| origin + x * l.x + y * l.y + z * l.z;
            let local = [DVec3::ZERO, DVec3::X, DVec3::new(tip, sine, 0.0)];
            // Every labelling of the corners.
            let t = match round / 6 % 3 {
                0 => local.map(world),
                1 => [local[1], local[2], local[0]].map(world),
                _ => [local[2], local[0], local[1]].map(world),
            };
            let centroid = DVec3::new((1.0 + tip) / 3.0, sine / 3.0, 0.0);
            let cases = [
                (centroid + DVec3::Z * 0.3, 0.3),
                (centroid, 0.0),
                (DVec3::new(0.5, -0.2, 0.1), 0.05f64.sqrt()),
                (DVec3::new(-0.3, 0.0, 0.4), 0.5),
            ];
            let tolerance = 1e-14 / sine;
            for (q, expected) in cases {
                let got = closest_point_triangle(world(q), t).distance_squared.sqrt();
                assert!(
                    (got - expected).abs() <= tolerance,
                    "sine {sine:e}, labelling {}, local query {q}: {got} instead of {expected}",
                    round / 6 % 3
                );
            }
        }
    }

    #[test]
    fn degenerate_triangles_never_give_nan() {
        let p = DVec3::new(0.3, 0.7, -0.2);
        let needles = [
            [DVec3::ZERO, DVec3::X, DVec3::X * 2.0], // collinear
            [DVec3::ZERO, DVec3::ZERO, DVec3::Y],    // repeated corner
            [DVec3::ONE, DVec3::ONE, DVec3::ONE],    // a point
            [DVec3::ZERO, DVec3::X, DVec3::new(0.5, 1e-200, 0.0)], // sliver
        ];
        for t in needles {
            let c = closest_point_triangle(p, t);
            assert!(
                c.point.is_finite() && c.distance_squared.is_finite(),
                "{t:?}: {c:?}"
            );
        }
        let c = closest_point_triangle(p, needles[0]);
        assert!((c.point - DVec3::new(0.3, 0.0, 0.0)).length() < 1e-15);
        // A point exactly on the surface has distance 0.
        let on = closest_point_triangle(DVec3::new(0.25, 0.25, 0.0), T);
        assert_eq!(on.distance_squared, 0.0);
    }
}
