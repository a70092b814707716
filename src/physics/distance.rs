//! The distance between two bodies' surfaces: a simultaneous walk of their triangle
//! trees (boxes of one mapped into the other's frame) with exact triangle–triangle
//! distances, exact or to a relative error, warm-started from the last closest pair.
//! Conservative advancement ([`super::toi`]) asks it at every step.

use crate::math::{Aabb, DVec3};
use crate::primitives::triangle_distance;
use crate::spatial::Bvh;

use super::motion::Pose;

/// The closest pair between two bodies' surfaces (world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// The distance (0 when they touch or cross).
    pub distance: f64,
    /// A lower bound of the true distance: `distance` itself for an exact query; for
    /// one to a relative error, the least bound of what it left unmeasured (at least
    /// `distance / (1 + relative_error)`, often near `distance`).
    pub lower: f64,
    /// The closest point on body 1's proxy.
    pub on_1: DVec3,
    /// The closest point on body 2.
    pub on_2: DVec3,
}

impl Separation {
    /// The unit direction from body 1 towards body 2 along the pair, when the pair is
    /// apart.
    pub fn normal(&self) -> Option<DVec3> {
        (self.on_2 - self.on_1).try_normalize()
    }
}

/// The exact distance between triangle trees `a` (at pose `pa`) and `b` (at `pb`),
/// with the closest pair in world coordinates. Boxes of `b` are mapped into `a`'s frame
/// as the axis-aligned box of the rotated box (centre mapped, half extents by |R|).
pub fn tree_distance(a: &Bvh, pa: &Pose, b: &Bvh, pb: &Pose) -> Option<Separation> {
    tree_distance_within(a, pa, b, pb, 0.0)
}

/// [`tree_distance`] to a relative error: node pairs whose box gap is within a factor
/// `1 + relative_error` of the best pair found are not opened, so the distance
/// returned, d, lies in [d_true, (1 + relative_error)·d_true] and the pair is a real
/// pair at distance d. A lower bound of the true distance — all that a conservative
/// step needs, at a fraction of the cost while the bodies are far apart — comes with
/// it ([`Separation::lower`]): at least `d / (1 + relative_error)`.
pub fn tree_distance_within(
    a: &Bvh,
    pa: &Pose,
    b: &Bvh,
    pb: &Pose,
    relative_error: f64,
) -> Option<Separation> {
    tree_distance_seeded(a, pa, b, pb, relative_error, None).map(|(s, _)| s)
}

/// A pair of triangles, each in its own tree's frame: the closest pair of one query,
/// the warm start of the next.
pub(super) type TrianglePairSeed = ([DVec3; 3], [DVec3; 3]);

/// [`tree_distance_within`] that starts from the distance of `seed` (the closest pair
/// of a nearby pose: an upper bound that prunes from the first node), and returns the
/// closest pair as the next seed.
pub(super) fn tree_distance_seeded(
    a: &Bvh,
    pa: &Pose,
    b: &Bvh,
    pb: &Pose,
    relative_error: f64,
    seed: Option<TrianglePairSeed>,
) -> Option<(Separation, TrianglePairSeed)> {
    let shrink = 1.0 / (1.0 + relative_error.max(0.0));
    let rel = pa.inverse().then_after(pb);
    let r = rel.rotation;
    let abs_r = r.abs();
    let mut best: Option<(f64, DVec3, DVec3)> = None;
    let mut best_pair: Option<TrianglePairSeed> = None;
    if let Some((s, t)) = seed {
        let pair = triangle_distance(s, t.map(|p| rel.apply(p)));
        best = Some((pair.distance, pair.on_first, pair.on_second));
        best_pair = Some((s, t));
    }
    let start = best.map_or(f64::INFINITY, |(d, _, _)| d * shrink);
    // Two lower bounds of the gap, the larger kept: the boxes (b's box rotated into
    // a's frame grows by |R|, up to √3 for 45°), and the boxes' bounding spheres (which
    // do not grow under rotation).
    let bound = |x: &Aabb, y: &Aabb, _: [u32; 2]| {
        let cy = rel.apply(y.center());
        let (hx, hy0) = ((x.max - x.min) * 0.5, (y.max - y.min) * 0.5);
        let hy = abs_r * hy0;
        let gap = ((x.center() - cy).abs() - hx - hy).max(DVec3::ZERO);
        let spheres = x.center().distance(cy) - hx.length() - hy0.length();
        gap.length().max(spheres)
    };
    // The least box gap of the triangle pairs skipped: with the walk's floor, a lower
    // bound of the distance that the query did not measure.
    let mut skipped = f64::INFINITY;
    let walk = a.visit_pairs(b, start, bound, |ss, ts, mut limit| {
        for chunk in ts.chunks(LEAF_CHUNK) {
            let (moved, boxes) = map_leaf(chunk, &rel);
            for s in ss {
                let (lo, hi) = triangle_box(s);
                for (k, t) in chunk.iter().enumerate() {
                    // The gap between the two triangles' boxes first: far cheaper
                    // than the exact test, and most pairs of a leaf pair end there.
                    let (lo2, hi2) = boxes[k];
                    let gap2 = (lo - hi2).max(lo2 - hi).max(DVec3::ZERO).length_squared();
                    if gap2 >= limit * limit {
                        skipped = skipped.min(gap2.sqrt());
                        continue;
                    }
                    let pair = triangle_distance(*s, moved[k]);
                    if best.is_none_or(|(d, _, _)| pair.distance < d) {
                        best = Some((pair.distance, pair.on_first, pair.on_second));
                        best_pair = Some((*s, *t));
                        limit = pair.distance * shrink;
                    }
                }
            }
        }
        limit
    });
    let (distance, p, q) = best?;
    Some((
        Separation {
            distance,
            lower: distance.min(walk.floor).min(skipped),
            on_1: pa.apply(p),
            on_2: pa.apply(q),
        },
        best_pair?,
    ))
}

/// Triangles of a tree leaf mapped at a time (the trees' leaves hold at most four; a
/// larger leaf is taken in several chunks).
pub(super) const LEAF_CHUNK: usize = 8;

/// The axis-aligned box of a triangle: (min, max).
#[inline]
pub(super) fn triangle_box(t: &[DVec3; 3]) -> (DVec3, DVec3) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// A chunk of b's leaf triangles (at most [`LEAF_CHUNK`]) mapped by `rel` into a's
/// frame, with their boxes: once per leaf pair, for both pair walks.
#[inline]
pub(super) fn map_leaf(
    chunk: &[[DVec3; 3]],
    rel: &Pose,
) -> ([[DVec3; 3]; LEAF_CHUNK], [(DVec3, DVec3); LEAF_CHUNK]) {
    let mut moved = [[DVec3::ZERO; 3]; LEAF_CHUNK];
    let mut boxes = [(DVec3::ZERO, DVec3::ZERO); LEAF_CHUNK];
    for (k, t) in chunk.iter().enumerate() {
        moved[k] = t.map(|p| rel.apply(p));
        boxes[k] = triangle_box(&moved[k]);
    }
    (moved, boxes)
}
