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
/// # use geolab::sdf::{closest_point_triangle, Feature};
/// // Above the middle of the unit right triangle: the foot of the perpendicular.
/// let c = closest_point_triangle(DVec3::new(0.25, 0.25, 2.0), [DVec3::ZERO, DVec3::X, DVec3::Y]);
/// assert_eq!(c.point, DVec3::new(0.25, 0.25, 0.0));
/// assert_eq!(c.feature, Feature::Face);
/// assert_eq!(c.distance_squared, 4.0);
/// ```
pub fn closest_point_triangle(p: DVec3, triangle: [DVec3; 3]) -> ClosestPoint {
    if is_degenerate(triangle) {
        return closest_on_edges(p, triangle);
    }
    closest_point_regular(p, triangle)
}

/// Whether the triangle has zero or nearly zero area, where the Voronoi tests of
/// [`closest_point_regular`] would divide by about 0 (NaN also counts as degenerate).
pub fn is_degenerate([a, b, c]: [DVec3; 3]) -> bool {
    let ab = b - a;
    let ac = c - a;
    let normal2 = ab.cross(ac).length_squared();
    let scale2 = ab
        .length_squared()
        .max(ac.length_squared())
        .max((c - b).length_squared());
    normal2.partial_cmp(&(1e-24 * scale2 * scale2)) != Some(std::cmp::Ordering::Greater)
}

/// [`closest_point_triangle`] for a triangle known not to be [degenerate](is_degenerate)
/// (for callers that checked once, ahead of many queries). Same result, to the bit.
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
