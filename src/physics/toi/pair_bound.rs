//! The per-pair safe step of conservative advancement for a proxy that moves rigidly
//! with body 1 (the box, the mesh): each pair of tree boxes, and then of triangles,
//! gets its own safe time along its own separating direction, with a second-order term
//! for the turning (the idea of C2A, Tang, Kim and Manocha 2009).

use crate::math::{Aabb, DVec3};
use crate::primitives::triangle_distance;
use crate::spatial::Bvh;

use crate::physics::body::Body;
use crate::physics::distance::{LEAF_CHUNK, TrianglePairSeed, map_leaf, triangle_box};
use crate::physics::motion::Pose;

/// One body's motion at an instant, as the step bound of conservative advancement
/// needs it: the pivot, its velocity, the angular velocity (all in one frame), the
/// fixed rotation axis when there is one ([`BodyMotion::body_axis`]), the acceleration
/// bound α of [`BodyMotion::acceleration_bound`] and the all-time angular speed bound
/// (`spin`).
///
/// [`BodyMotion::body_axis`]: super::BodyMotion::body_axis
/// [`BodyMotion::acceleration_bound`]: super::BodyMotion::acceleration_bound
#[derive(Debug, Clone, Copy)]
pub(super) struct Kinematics {
    pub(super) pivot: DVec3,
    pub(super) velocity: DVec3,
    pub(super) omega: DVec3,
    pub(super) axis: Option<DVec3>,
    pub(super) accel: f64,
    pub(super) spin: f64,
}

impl Kinematics {
    /// Body `body`'s kinematics at `t` (where its pose is `pose`), in the frame whose
    /// inverse pose (frame from world) is `to_frame`.
    pub(super) fn of(body: &Body, t: f64, pose: &Pose, to_frame: &Pose) -> Self {
        let pivot_world = pose.apply(body.motion.pivot());
        let to_frame_rotation = to_frame.rotation;
        Self {
            pivot: to_frame.apply(pivot_world),
            velocity: to_frame_rotation * body.motion.pivot_velocity(),
            omega: to_frame_rotation * body.motion.world_angular_velocity(t),
            axis: body
                .motion
                .body_axis()
                .map(|a| to_frame_rotation * (pose.rotation * a)),
            accel: body.motion.acceleration_bound(),
            spin: body.motion.angular_speed_bound(),
        }
    }

    /// `n · v(x)`: the velocity of point `x` along `n`. Affine in `x`:
    /// `n·U + (x − pivot)·(n × ω)`.
    pub(super) fn along(&self, n: DVec3, x: DVec3) -> f64 {
        n.dot(self.velocity) + (x - self.pivot).dot(n.cross(self.omega))
    }

    /// How far point `x` is from what the body turns about (its axis, else its
    /// pivot): its speed is at most `|U| + spin·reach`, its acceleration at most
    /// `accel·reach`, for all time.
    pub(super) fn reach(&self, x: DVec3) -> f64 {
        let r = x - self.pivot;
        match self.axis {
            Some(a) => (r - a * r.dot(a)).length(),
            None => r.length(),
        }
    }
}

/// The time for which a pair of convex pieces, `gap` apart along a fixed unit
/// direction n, is certain not to touch: the gap along n closes at most as
/// `gap − v·τ − ½·a·τ²`, with v the largest approach speed along n over the pair's
/// points now and a the bound on their relative acceleration, so its first positive
/// root is safe. Written without cancellation: `2·gap / (v + √(v² + 2·a·gap))` while
/// v ≥ 0, `(|v| + √(v² + 2·a·gap)) / a` while the pair separates (v < 0). Infinite when
/// the pair never closes (v ≤ 0 and a = 0); zero when the pieces already meet along n.
pub(super) fn safe_time(gap: f64, approach: f64, accel: f64) -> f64 {
    if gap <= 0.0 {
        return 0.0;
    }
    let root = (approach * approach + 2.0 * accel * gap).sqrt();
    if approach >= 0.0 {
        if approach + root > 0.0 {
            2.0 * gap / (approach + root)
        } else {
            f64::INFINITY
        }
    } else if accel > 0.0 {
        (root - approach) / accel
    } else {
        f64::INFINITY
    }
}

/// A slab that holds a node's triangles, in its body's frame: `lo ≤ normal·x ≤ hi`
/// for every point x of them, the normal their area-weighted mean. For a nearly flat
/// patch it is thin, and a far better separating direction than the node's box: a
/// surface seen at a slant fills its box with empty space.
#[derive(Debug, Clone, Copy)]
pub(super) struct Slab {
    pub(super) normal: DVec3,
    pub(super) lo: f64,
    pub(super) hi: f64,
}

/// Nodes with more triangles than this get no slab (a large patch is curved, its
/// slab thick, and the box does as well).
pub(super) const SLAB_TRIANGLES: usize = 64;

/// The slab of each node of `tree` (None for large or degenerate ones).
pub(super) fn node_slabs(tree: &Bvh) -> Vec<Option<Slab>> {
    tree.node_triangles()
        .into_iter()
        .map(|ts| {
            if ts.len() > SLAB_TRIANGLES {
                return None;
            }
            let normal = ts
                .iter()
                .map(|t| (t[1] - t[0]).cross(t[2] - t[0]))
                .sum::<DVec3>()
                .try_normalize()?;
            let (lo, hi) = ts
                .iter()
                .flatten()
                .fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                    let d = normal.dot(*p);
                    (lo.min(d), hi.max(d))
                });
            Some(Slab { normal, lo, hi })
        })
        .collect()
}

/// What the per-pair walk keeps per node of a tree, all fixed in its body's frame:
/// a bound on the reach ([`BodyMotion::reach`]) of the node's points, so that the
/// walk reads it rather than working it out per pair, and the node's slab.
///
/// [`BodyMotion::reach`]: super::BodyMotion::reach
#[derive(Debug, Default)]
pub(super) struct NodeData {
    pub(super) reach: Vec<f64>,
    pub(super) slab: Vec<Option<Slab>>,
}

impl NodeData {
    /// `radius` bounds the reach of every point of the tree (the largest reach of its
    /// vertices, or of the box proxy's corners: the reach is convex).
    pub(super) fn new(tree: &Bvh, body: &Body, radius: f64) -> Self {
        Self {
            // The box's bound, or the whole body's when that is smaller (a node far
            // from the axis with a large box).
            reach: tree
                .node_boxes()
                .map(|b| {
                    (body.motion.reach(b.center()) + (b.max - b.min).length() * 0.5).min(radius)
                })
                .collect(),
            slab: node_slabs(tree),
        }
    }
}

/// The safe time of a pair of boxes, both given in body 1's frame: `a` axis-aligned
/// (centre `ca`, half extents `ha`), `b` with centre `cb`, its own half extents `hb`
/// along the rows of `rt` (b's axes in a's frame, transposed once per walk; `abs_r`
/// = |rtᵀ|). The direction n is the one between the closest points of `a` and `b`'s
/// axis-aligned hull (a true separating direction when they are apart), else the
/// centres'; the gap along n uses `b`'s own box, less `margin`. `radii` are the
/// boxes' largest reaches (distance from what each body turns about), which bound
/// their points' speed and acceleration. Once the first-order bound reaches `limit`
/// (all that the walk asks) it is returned without the second-order one.
#[expect(
    clippy::too_many_arguments,
    reason = "two boxes and both bodies' motions, on the hot path of the pair walk"
)]
pub(super) fn box_pair_safe_time(
    ca: DVec3,
    ha: DVec3,
    cb: DVec3,
    hb: DVec3,
    rt: &crate::math::DMat3,
    abs_r: &crate::math::DMat3,
    k1: &Kinematics,
    k2: &Kinematics,
    (r1, r2): (f64, f64),
    (slab_a, slab_b): (Option<&Slab>, Option<Slab>),
    margin: f64,
    limit: f64,
) -> f64 {
    let dc = cb - ca;
    let hull = *abs_r * hb;
    let g = (dc.abs() - ha - hull).max(DVec3::ZERO);
    // The direction between the closest points of a and b's hull; when the hull
    // meets a (b turned, its hull up to √3 times larger), the centres' direction,
    // along which b's own box may still be apart.
    let Some(n) = (g * dc.signum())
        .try_normalize()
        .or_else(|| dc.try_normalize())
    else {
        return 0.0;
    };
    let mut best = (n, n.dot(dc) - n.abs().dot(ha) - (*rt * n).abs().dot(hb));
    // Either node's slab normal, when its gap is larger: b's box against a's slab,
    // a's box against b's slab (both in a's frame), on whichever side they lie.
    if let Some(s) = slab_a {
        let (c, w) = (s.normal.dot(cb), (*rt * s.normal).abs().dot(hb));
        for (dir, gap) in [(s.normal, c - w - s.hi), (-s.normal, s.lo - c - w)] {
            if gap > best.1 {
                best = (dir, gap);
            }
        }
    }
    if let Some(s) = slab_b {
        let (c, w) = (s.normal.dot(ca), s.normal.abs().dot(ha));
        for (dir, gap) in [(s.normal, s.lo - c - w), (-s.normal, c - w - s.hi)] {
            if gap > best.1 {
                best = (dir, gap);
            }
        }
    }
    let (n, gap) = (best.0, best.1 - margin);
    if gap <= 0.0 {
        return 0.0;
    }
    // The first-order bound: no point moves along n faster than its speed bound.
    let speed = n.dot(k1.velocity - k2.velocity).abs() + k1.spin * r1 + k2.spin * r2;
    let first = gap / speed;
    if first >= limit {
        // Enough for the walk: the second-order bound could only add to it.
        return first;
    }
    // The second-order bound, better for short steps: the largest n·v1 over box a
    // minus the least n·v2 over box b now (each an affine function of the point, so
    // its extreme over a box is the centre's value plus the support of the linear
    // part), with the acceleration bound.
    let a1 = n.cross(k1.omega);
    let a2 = n.cross(k2.omega);
    let approach = k1.along(n, ca) + a1.abs().dot(ha) - k2.along(n, cb) + (*rt * a2).abs().dot(hb);
    let accel = k1.accel * r1 + k2.accel * r2;
    safe_time(gap, approach, accel).max(first)
}

/// What the per-pair walk ([`pairwise_safe_step`]) finds.
#[derive(Debug, Clone, Copy)]
pub(super) struct PairStep {
    /// A safe step: no pair comes within the margin before it.
    pub(super) step: f64,
    /// The least exact triangle–triangle distance the walk measured (infinite when it
    /// measured none): the distance of a real pair, so at least the true distance;
    /// near contact the closing pairs have the least safe times, so the walk measures
    /// them and this is close to the true distance.
    pub(super) closest: f64,
    /// The measured triangle pair with the least safe time (each in its tree's
    /// frame): the next walk starts from it.
    pub(super) binding: Option<TrianglePairSeed>,
}

/// The safe time of triangle `s` (body 1's frame) and triangle `t` (b's, mapped into
/// body 1's frame), with their exact distance: the larger of the bound on their boxes
/// and the bound along their closest pair's direction.
/// `boxed` is a safe time the caller has already (of their boxes, or along their
/// planes), kept when larger.
pub(super) fn triangle_pair_safe_time(
    s: &[DVec3; 3],
    t: &[DVec3; 3],
    k1: &Kinematics,
    k2: &Kinematics,
    margin: f64,
    boxed: Option<f64>,
) -> (f64, f64) {
    let boxed = boxed.unwrap_or_else(|| {
        aabb_pair_safe_time(
            triangle_box(s),
            triangle_box(t),
            k1,
            k2,
            margin,
            f64::INFINITY,
        )
    });
    let pair = triangle_distance(*s, *t);
    let along = match (pair.on_second - pair.on_first).try_normalize() {
        Some(n) if pair.distance > 0.0 => {
            let fast1 = s.iter().map(|x| k1.along(n, *x)).fold(f64::MIN, f64::max);
            let slow2 = t.iter().map(|y| k2.along(n, *y)).fold(f64::MAX, f64::min);
            // The reach is convex: a triangle's largest is at a corner.
            let r1 = s.iter().map(|x| k1.reach(*x)).fold(0.0, f64::max);
            let r2 = t.iter().map(|y| k2.reach(*y)).fold(0.0, f64::max);
            safe_time(
                pair.distance - margin,
                fast1 - slow2,
                k1.accel * r1 + k2.accel * r2,
            )
        }
        _ => 0.0,
    };
    // Both bounds hold for this pair: keep the larger.
    (along.max(boxed), pair.distance)
}

/// The larger gap between triangles `s` and `t` along either one's plane normal (0
/// when neither plane has the other triangle wholly on one side): a separating gap
/// along a fixed unit direction, so no closer than that before the pair's points have
/// closed it at the global speed bound. For surfaces that face each other it is far
/// larger than their boxes' gap, and it costs a few dot products against the exact
/// distance's dozen segment and point tests (on the spinning long body of the mixed
/// set the search took 1.0 ms with it against 1.25 ms without, the lab's 2.2 against
/// 2.9 ms).
pub(super) fn plane_gap(s: &[DVec3; 3], t: &[DVec3; 3]) -> f64 {
    let gap_along = |n: DVec3, a: &[DVec3; 3], b: &[DVec3; 3]| {
        let hi = a.iter().map(|x| n.dot(*x)).fold(f64::MIN, f64::max);
        let lo = b.iter().map(|y| n.dot(*y)).fold(f64::MAX, f64::min);
        lo - hi
    };
    let normal = |x: &[DVec3; 3]| (x[1] - x[0]).cross(x[2] - x[0]).try_normalize();
    let mut best = 0.0f64;
    for n in [normal(s), normal(t)].into_iter().flatten() {
        best = best.max(gap_along(n, s, t)).max(gap_along(-n, s, t));
    }
    best
}

/// The safe time of two axis-aligned boxes `(min, max)` in body 1's frame.
#[inline]
pub(super) fn aabb_pair_safe_time(
    (lo, hi): (DVec3, DVec3),
    (lo2, hi2): (DVec3, DVec3),
    k1: &Kinematics,
    k2: &Kinematics,
    margin: f64,
    limit: f64,
) -> f64 {
    let identity = crate::math::DMat3::IDENTITY;
    let (ca, ha, cb, hb) = (
        (lo + hi) * 0.5,
        (hi - lo) * 0.5,
        (lo2 + hi2) * 0.5,
        (hi2 - lo2) * 0.5,
    );
    let radii = (k1.reach(ca) + ha.length(), k2.reach(cb) + hb.length());
    box_pair_safe_time(
        ca,
        ha,
        cb,
        hb,
        &identity,
        &identity,
        k1,
        k2,
        radii,
        (None, None),
        margin,
        limit,
    )
}

/// The motion step of conservative advancement, by per-pair bounds (the idea of
/// C2A, Tang, Kim and Manocha 2009, with a second-order bound): a τ (at most `cap`)
/// for which no triangle of `a` (body 1's tree, pose `pa`, motion `k1`) can touch one of
/// `b` (pose `pb`, motion `k2`), both kinematics in `a`'s frame. Each pair of boxes
/// or triangles gets its own safe time along its own separating direction, from the
/// approach speed of its own points now and the acceleration bound; the walk opens
/// only pairs whose safe time is below the least found shrunk by `1 + slack`, so the
/// step — the least safe time found or left unopened, over a cover of all pairs — is
/// within that factor of the best this cover gives, at a fraction of the walk. It
/// starts from the safe time of `seed` (the binding pair of the last walk, which
/// binds again while the motion is smooth), so that it prunes from the first node.
/// Every gap is taken less `margin`, so the step keeps the pieces that far apart.
#[expect(
    clippy::too_many_arguments,
    reason = "both trees with their poses and motions, the cap, the margin, the slack and the seed"
)]
pub(super) fn pairwise_safe_step(
    a: &Bvh,
    pa: &Pose,
    k1: &Kinematics,
    b: &Bvh,
    pb: &Pose,
    k2: &Kinematics,
    cap: f64,
    margin: f64,
    slack: f64,
    speed: f64,
    nodes: (&NodeData, &NodeData),
    seed: Option<TrianglePairSeed>,
) -> PairStep {
    let shrink = 1.0 / (1.0 + slack.max(0.0));
    let rel = pa.inverse().then_after(pb);
    let rt = rel.rotation.transpose();
    let abs_r = rel.rotation.abs();
    // The walk's limit, mirrored for the bound: a pair whose plain gap over the
    // global speed bound already reaches it needs no finer bound, and most pairs the
    // walk prunes end there. Both bounds hold, so the larger is returned.
    let current = std::cell::Cell::new(cap);
    let bound = |x: &Aabb, y: &Aabb, [i, j]: [u32; 2]| {
        let (cb, hb) = (rel.apply(y.center()), (y.max - y.min) * 0.5);
        let (ca, ha) = (x.center(), (x.max - x.min) * 0.5);
        let gap = ((cb - ca).abs() - ha - abs_r * hb)
            .max(DVec3::ZERO)
            .length();
        let plain = (gap - margin) / speed;
        if plain >= current.get() {
            return plain;
        }
        let (i, j) = (i as usize, j as usize);
        let radii = (nodes.0.reach[i], nodes.1.reach[j]);
        let slab_b = nodes.1.slab[j].map(|s| {
            let normal = rel.rotation * s.normal;
            let offset = normal.dot(rel.translation);
            Slab {
                normal,
                lo: s.lo + offset,
                hi: s.hi + offset,
            }
        });
        box_pair_safe_time(
            ca,
            ha,
            cb,
            hb,
            &rt,
            &abs_r,
            k1,
            k2,
            radii,
            (nodes.0.slab[i].as_ref(), slab_b),
            margin,
            current.get(),
        )
        .max(plain)
    };
    // The least safe time found, and the least of the triangle pairs whose boxes
    // already gave one not worth the exact test: with the walk's floor they cover
    // every pair.
    let (mut best, mut skipped, mut closest) = (cap, f64::INFINITY, f64::INFINITY);
    let mut binding = None;
    if let Some((s, t)) = seed {
        let (time, distance) =
            triangle_pair_safe_time(&s, &t.map(|p| rel.apply(p)), k1, k2, margin, None);
        closest = distance;
        if time < best {
            best = time;
            binding = Some((s, t));
        }
    }
    current.set(best * shrink);
    let walk = a.visit_pairs(b, best * shrink, &bound, |ss, ts, mut limit| {
        for chunk in ts.chunks(LEAF_CHUNK) {
            let (moved, boxes) = map_leaf(chunk, &rel);
            for s in ss {
                let (lo, hi) = triangle_box(s);
                for (k, moved) in moved.iter().enumerate().take(chunk.len()) {
                    // The plain gap of the triangles' boxes first, then the finer
                    // bound on them: both far cheaper than the exact distance.
                    let (lo2, hi2) = boxes[k];
                    let gap = (lo - hi2).max(lo2 - hi).max(DVec3::ZERO).length();
                    let plain = (gap - margin) / speed;
                    if plain >= limit {
                        skipped = skipped.min(plain);
                        continue;
                    }
                    let boxed =
                        aabb_pair_safe_time((lo, hi), (lo2, hi2), k1, k2, margin, limit).max(plain);
                    if boxed >= limit {
                        skipped = skipped.min(boxed);
                        continue;
                    }
                    // Then the gap along either triangle's plane over the global
                    // speed bound, before the exact distance.
                    let planar = ((plane_gap(s, moved) - margin) / speed).max(boxed);
                    if planar >= limit {
                        skipped = skipped.min(planar);
                        continue;
                    }
                    let (time, distance) =
                        triangle_pair_safe_time(s, moved, k1, k2, margin, Some(planar));
                    closest = closest.min(distance);
                    if time < best {
                        best = time;
                        binding = Some((*s, chunk[k]));
                        limit = limit.min(best * shrink);
                        current.set(limit);
                    }
                }
            }
        }
        limit
    });
    PairStep {
        step: best.min(walk.floor).min(skipped),
        closest,
        binding,
    }
}
