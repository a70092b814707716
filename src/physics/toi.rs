//! Time of impact of body 1 (through its proxy) and body 2 moving rigidly: the lab's
//! two methods, kept to show why they fail, and conservative advancement.
//!
//! - `fixed-step`: step t by dt and stop at the first step where a vertex of one is
//!   inside the other. Misses edge–edge contacts and thin parts between steps.
//! - `sdf`: the lab's adaptive step `|min_sdf| / (8 |U1 − U2|)`, then bisection once
//!   the sign flips. It ignores rotation, so it is not conservative (`conservative:
//!   false`), and tests vertices only.
//! - `ca`: conservative advancement [Mirtich 1996; the FCL and parry implementations]:
//!   no contact can happen within a step, so the time found is never after the first
//!   contact; it stops when the distance is under the tolerance. For the sphere and
//!   the AABB proxies the step is the global one: the distance d between the proxy
//!   and body 2 (a simultaneous BVH–BVH walk with exact triangle–triangle distances)
//!   over μ, a true bound on how fast any two points approach
//!   ([`Proxy::approach_speed_bound`]). For a proxy that moves rigidly with body 1
//!   (the box, the mesh) each pair of tree boxes, and then of triangles, gets its own
//!   safe time along its own separating direction, with a second-order term for the
//!   turning (`pairwise_safe_step`; the idea of C2A, Tang, Kim and Manocha 2009): far
//!   longer steps, as most pairs move across the gap rather than into it, or turn
//!   slower than the fastest points. The walk measures the distance of the triangle
//!   pairs it reaches, and the search stops once one of them is under the tolerance
//!   (the exact distance query then gives the contact).

use serde::Serialize;

use crate::math::{Aabb, DVec3};
use crate::mesh::MeshError;
use crate::primitives::triangle_distance;
use crate::sdf::Signer;
use crate::spatial::Bvh;

use super::body::Body;
use super::motion::Pose;
use super::proxy::{Proxy, ProxyKind, body_signed_distance};

/// The relative error of conservative advancement's distance query while the bodies
/// are far apart (the global step of the sphere and AABB proxies, and of the per-pair
/// search when its walk measured no pair): the walk leaves unopened the pairs within
/// a factor 2 of the best found, and the step uses the least bound of what it left
/// ([`Separation::lower`]), so the step loses far less than the factor (measured on
/// `builtin:lab` with `armadillo_low_low` and the global step: 0.25 took 121
/// iterations of 0.31 ms, 1.0 took 160 of 0.11 ms).
const CA_RELATIVE_ERROR: f64 = 1.0;

/// Below this many tolerances the distance query of conservative advancement is
/// exact (and decides the contact); above, within a factor `1 + CA_RELATIVE_ERROR`.
const NEAR_TOLERANCES: f64 = 8.0;

/// The per-pair walk's step is within a factor `1 + PAIRWISE_SLACK` of the best its
/// cover of pairs gives: it leaves unopened the pairs whose safe time is within that
/// factor of the least found. Measured on `builtin:lab` with `armadillo_low_low`
/// (before the slabs): 0.25 took 36 iterations in 11.5 ms, 0.5 took 41 in 6.9 ms,
/// 1 took 49 in 6.1 ms, 2 took 62 in 6.2 ms.
const PAIRWISE_SLACK: f64 = 1.0;

/// Conservative advancement's global step from the distance query `sep`: the lower
/// bound of the distance over μ, keeping half the tolerance in hand, so that a
/// motion the bound describes exactly (a pure translation) stops just before the
/// contact, not on it, where rounding could put it past. (A lower bound under the
/// margin would give no step: half of it is taken then. It does not happen here, as
/// the search goes on only while the distance is over the tolerance, and a query to
/// a relative error only far above it.)
fn global_step(sep: &Separation, mu: f64, tolerance: f64) -> f64 {
    let margin = 0.5 * tolerance;
    (sep.lower - margin).max(0.5 * sep.lower) / mu
}

/// The time-of-impact methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ToiMethod {
    /// The lab's fixed step with a vertex-inside test.
    FixedStep,
    /// The lab's SDF-driven step with bisection (not conservative).
    Sdf,
    /// Conservative advancement with the exact distance.
    Ca,
}

impl ToiMethod {
    /// Every method.
    pub const ALL: [Self; 3] = [Self::FixedStep, Self::Sdf, Self::Ca];

    /// The CLI name.
    pub fn id(self) -> &'static str {
        match self {
            Self::FixedStep => "fixed-step",
            Self::Sdf => "sdf",
            Self::Ca => "ca",
        }
    }

    /// The method named `id`.
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.id() == id)
    }
}

/// How a search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToiSettings {
    /// The method.
    pub method: ToiMethod,
    /// Seconds searched from t = 0.
    pub horizon: f64,
    /// Contact distance (mesh units).
    pub tolerance: f64,
    /// The fixed step (seconds), for `fixed-step`.
    pub dt: f64,
    /// Iterations at most (the search gives up with no result past it).
    pub max_iterations: usize,
}

/// One iteration of a search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TraceRow {
    /// The time tested.
    pub t: f64,
    /// The distance there: for `ca`, the proxy–body distance (exact near the
    /// tolerance, within a factor 2 far) for the sphere and AABB proxies, and the
    /// least distance of the triangle pairs the walk measured for the mesh and the box
    /// (a real pair's, so never under the true distance); the least SDF over
    /// the tested vertices for `sdf` and `fixed-step` (for `fixed-step` the gap between
    /// bounding spheres while they are apart, a lower bound, as the vertex test is
    /// skipped then).
    pub distance: f64,
    /// The step taken from there (0 at the last row).
    pub step: f64,
}

/// The answer of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct Impact {
    /// The method used.
    pub method: ToiMethod,
    /// The proxy used for body 1.
    pub proxy: ProxyKind,
    /// The time of impact, or None when there is no contact within the horizon (or the
    /// iterations ran out: see `gave_up`).
    pub toi: Option<f64>,
    /// The contact point (world, at the TOI).
    pub contact_point: Option<DVec3>,
    /// The unit contact normal, from body 1 towards body 2.
    pub contact_normal: Option<DVec3>,
    /// The distance (or least SDF) at the TOI.
    pub distance_at_toi: Option<f64>,
    /// Iterations (distance queries, per-pair walks or vertex tests: one per trace row).
    pub iterations: usize,
    /// Whether the method's steps are guaranteed not to pass the first contact.
    pub conservative: bool,
    /// Whether the search stopped at `max_iterations` before reaching the horizon.
    pub gave_up: bool,
    /// Every iteration.
    pub trace: Vec<TraceRow>,
}

/// A search's failure.
#[derive(Debug, thiserror::Error)]
pub enum ToiError {
    /// A proxy could not be built.
    #[error("the proxy of body 1 could not be built: {0}")]
    Proxy(#[from] MeshError),
    /// Invalid settings.
    #[error("{0}")]
    Settings(String),
    /// Body 1 is not a solid, so it cannot be its own proxy (its SDF sign and its
    /// mass mean nothing).
    #[error(
        "body 1 ({mesh}) cannot be its own proxy: {why}; use the sphere, aabb or obb proxy, or repair the mesh"
    )]
    NotSolid {
        /// Body 1's mesh.
        mesh: String,
        /// Why it is not a solid.
        why: String,
    },
    /// Stopped by the caller's stop test ([`Query::with_stop`]).
    #[error("cancelled")]
    Cancelled,
}

/// The most steps a fixed-step search may take over its horizon (each may test every
/// vertex of both bodies).
pub const MAX_FIXED_STEPS: f64 = 100_000.0;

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
type TrianglePairSeed = ([DVec3; 3], [DVec3; 3]);

/// [`tree_distance_within`] that starts from the distance of `seed` (the closest pair
/// of a nearby pose: an upper bound that prunes from the first node), and returns the
/// closest pair as the next seed.
fn tree_distance_seeded(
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
const LEAF_CHUNK: usize = 8;

/// The axis-aligned box of a triangle: (min, max).
#[inline]
fn triangle_box(t: &[DVec3; 3]) -> (DVec3, DVec3) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// A chunk of b's leaf triangles (at most [`LEAF_CHUNK`]) mapped by `rel` into a's
/// frame, with their boxes: once per leaf pair, for both pair walks.
#[inline]
fn map_leaf(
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

/// One body's motion at an instant, as the step bound of conservative advancement
/// needs it: the pivot, its velocity, the angular velocity (all in one frame), the
/// fixed rotation axis when there is one ([`BodyMotion::body_axis`]), the acceleration
/// bound α of [`BodyMotion::acceleration_bound`] and the all-time angular speed bound
/// (`spin`).
///
/// [`BodyMotion::body_axis`]: super::BodyMotion::body_axis
/// [`BodyMotion::acceleration_bound`]: super::BodyMotion::acceleration_bound
#[derive(Debug, Clone, Copy)]
struct Kinematics {
    pivot: DVec3,
    velocity: DVec3,
    omega: DVec3,
    axis: Option<DVec3>,
    accel: f64,
    spin: f64,
}

impl Kinematics {
    /// Body `body`'s kinematics at `t` (where its pose is `pose`), in the frame whose
    /// inverse pose (frame from world) is `to_frame`.
    fn of(body: &Body, t: f64, pose: &Pose, to_frame: &Pose) -> Self {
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
    fn along(&self, n: DVec3, x: DVec3) -> f64 {
        n.dot(self.velocity) + (x - self.pivot).dot(n.cross(self.omega))
    }

    /// How far point `x` is from what the body turns about (its axis, else its
    /// pivot): its speed is at most `|U| + spin·reach`, its acceleration at most
    /// `accel·reach`, for all time.
    fn reach(&self, x: DVec3) -> f64 {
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
fn safe_time(gap: f64, approach: f64, accel: f64) -> f64 {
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
struct Slab {
    normal: DVec3,
    lo: f64,
    hi: f64,
}

/// Nodes with more triangles than this get no slab (a large patch is curved, its
/// slab thick, and the box does as well).
const SLAB_TRIANGLES: usize = 64;

/// The slab of each node of `tree` (None for large or degenerate ones).
fn node_slabs(tree: &Bvh) -> Vec<Option<Slab>> {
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
struct NodeData {
    reach: Vec<f64>,
    slab: Vec<Option<Slab>>,
}

impl NodeData {
    /// `radius` bounds the reach of every point of the tree (the largest reach of its
    /// vertices, or of the box proxy's corners: the reach is convex).
    fn new(tree: &Bvh, body: &Body, radius: f64) -> Self {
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
fn box_pair_safe_time(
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
struct PairStep {
    /// A safe step: no pair comes within the margin before it.
    step: f64,
    /// The least exact triangle–triangle distance the walk measured (infinite when it
    /// measured none): the distance of a real pair, so at least the true distance;
    /// near contact the closing pairs have the least safe times, so the walk measures
    /// them and this is close to the true distance.
    closest: f64,
    /// The measured triangle pair with the least safe time (each in its tree's
    /// frame): the next walk starts from it.
    binding: Option<TrianglePairSeed>,
}

/// The safe time of triangle `s` (body 1's frame) and triangle `t` (b's, mapped into
/// body 1's frame), with their exact distance: the larger of the bound on their boxes
/// and the bound along their closest pair's direction.
/// `boxed` is the safe time of their boxes when the caller has it already.
fn triangle_pair_safe_time(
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

/// The safe time of two axis-aligned boxes `(min, max)` in body 1's frame.
#[inline]
fn aabb_pair_safe_time(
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
fn pairwise_safe_step(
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
                    let (time, distance) =
                        triangle_pair_safe_time(s, moved, k1, k2, margin, Some(boxed));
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

/// A collision query between body 1 (through a proxy) and body 2.
pub struct Query<'a> {
    /// Body 1.
    pub body1: &'a Body,
    /// Body 2.
    pub body2: &'a Body,
    /// Body 1's proxy.
    pub proxy: Proxy,
    signer1: Signer<'a>,
    signer2: Signer<'a>,
    /// The closest triangle pair of the last tree query: the next one starts from it.
    seed: std::cell::Cell<Option<TrianglePairSeed>>,
    /// The binding triangle pair of the last per-pair walk: the next one starts from
    /// it.
    binding: std::cell::Cell<Option<TrianglePairSeed>>,
    /// What the per-pair walk keeps per node of the proxy's tree (when it moves
    /// rigidly with body 1) and of body 2's.
    nodes: [NodeData; 2],
    /// Asked once per iteration: true stops the search (a GUI's Cancel).
    stop: Option<&'a dyn Fn() -> bool>,
}

impl std::fmt::Debug for Query<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Query")
            .field("proxy", &self.proxy.kind())
            .finish_non_exhaustive()
    }
}

impl<'a> Query<'a> {
    /// Prepares a query (builds the proxy and the sign helpers). The mesh proxy needs
    /// body 1 to be a solid ([`ToiError::NotSolid`]).
    pub fn new(body1: &'a Body, body2: &'a Body, proxy: ProxyKind) -> Result<Self, ToiError> {
        if proxy == ProxyKind::Mesh
            && let Some(why) = &body1.solid_problem
        {
            return Err(ToiError::NotSolid {
                mesh: body1.mesh_name.clone(),
                why: why.clone(),
            });
        }
        let proxy = Proxy::new(proxy, body1)?;
        let nodes = match proxy.rigid_tree(body1) {
            Some(tree) => [
                NodeData::new(tree, body1, proxy.radius_of_turn(body1)),
                NodeData::new(&body2.bvh, body2, body2.radius_of_turn),
            ],
            None => [NodeData::default(), NodeData::default()],
        };
        Ok(Self {
            body1,
            body2,
            proxy,
            nodes,
            signer1: body1.signer(),
            signer2: body2.signer(),
            seed: std::cell::Cell::new(None),
            binding: std::cell::Cell::new(None),
            stop: None,
        })
    }

    /// The same query, stopped with [`ToiError::Cancelled`] when `stop()` turns true
    /// (it is asked once per iteration).
    #[must_use]
    pub fn with_stop(mut self, stop: &'a dyn Fn() -> bool) -> Self {
        self.stop = Some(stop);
        self
    }

    fn check_stop(&self) -> Result<(), ToiError> {
        if self.stop.is_some_and(|f| f()) {
            Err(ToiError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The exact distance between the proxy and body 2 at `t`.
    pub fn separation(&self, t: f64) -> Result<Separation, ToiError> {
        self.separation_within(t, 0.0)
    }

    /// The distance between the proxy and body 2 at `t` to a relative error (see
    /// [`tree_distance_within`]; the sphere proxy is always exact).
    pub fn separation_within(&self, t: f64, relative_error: f64) -> Result<Separation, ToiError> {
        let p2 = self.body2.pose(t);
        let p1 = self.body1.pose(t);
        let none = || Separation {
            distance: f64::INFINITY,
            lower: f64::INFINITY,
            on_1: DVec3::ZERO,
            on_2: DVec3::ZERO,
        };
        Ok(match &self.proxy {
            Proxy::Sphere { center, radius } => {
                let c = p1.apply(*center);
                let local = p2.inverse().apply(c);
                match self.body2.bvh.closest(local) {
                    Some(hit) => {
                        let q = p2.apply(hit.closest.point);
                        let d = hit.closest.distance_squared.sqrt();
                        let dir = (q - c).try_normalize().unwrap_or(DVec3::X);
                        Separation {
                            distance: (d - radius).max(0.0),
                            lower: (d - radius).max(0.0),
                            on_1: c + dir * radius.min(d),
                            on_2: q,
                        }
                    }
                    None => none(),
                }
            }
            Proxy::Aabb => {
                let shape = Proxy::world_aabb(self.body1, t);
                let bvh = Bvh::new(&shape.mesh()?);
                // The box changes with t: no seed from the last one.
                tree_distance_within(&bvh, &Pose::IDENTITY, &self.body2.bvh, &p2, relative_error)
                    .unwrap_or_else(none)
            }
            Proxy::Obb { bvh, .. } => self
                .seeded(bvh, &p1, &p2, relative_error)
                .unwrap_or_else(none),
            Proxy::Mesh => self
                .seeded(&self.body1.bvh, &p1, &p2, relative_error)
                .unwrap_or_else(none),
        })
    }

    /// The per-pair safe step from `t` ([`pairwise_safe_step`], at most `cap`, keeping
    /// every pair `margin` apart, within a factor `1 + slack` of the walk's best) for a
    /// proxy that moves rigidly with body 1 (the box and the mesh); None for the
    /// others.
    fn pairwise_step(&self, t: f64, cap: f64, margin: f64, slack: f64) -> Option<PairStep> {
        let tree = self.rigid_tree()?;
        let seed = self.binding.get();
        let (p1, p2) = (self.body1.pose(t), self.body2.pose(t));
        let to_1 = p1.inverse();
        let k1 = Kinematics::of(self.body1, t, &p1, &to_1);
        let k2 = Kinematics::of(self.body2, t, &p2, &to_1);
        Some(pairwise_safe_step(
            tree,
            &p1,
            &k1,
            &self.body2.bvh,
            &p2,
            &k2,
            cap,
            margin,
            slack,
            self.proxy.approach_speed_bound(self.body1, self.body2),
            (&self.nodes[0], &self.nodes[1]),
            seed,
        ))
        .inspect(|walk| self.binding.set(walk.binding.or(seed)))
    }

    /// The distance at `t` of the last per-pair walk's binding pair (infinite before
    /// the first walk).
    fn binding_distance(&self, t: f64) -> f64 {
        let Some((s, u)) = self.binding.get() else {
            return f64::INFINITY;
        };
        let rel = self.body1.pose(t).inverse().then_after(&self.body2.pose(t));
        triangle_distance(s, u.map(|p| rel.apply(p))).distance
    }

    /// The proxy's tree when the proxy moves rigidly with body 1 (the box, the mesh).
    fn rigid_tree(&self) -> Option<&Bvh> {
        self.proxy.rigid_tree(self.body1)
    }

    /// A tree query of `a` (body 1's or its box's) against body 2, warm-started from
    /// the last closest pair.
    fn seeded(&self, a: &Bvh, p1: &Pose, p2: &Pose, relative_error: f64) -> Option<Separation> {
        let (sep, pair) =
            tree_distance_seeded(a, p1, &self.body2.bvh, p2, relative_error, self.seed.get())?;
        self.seed.set(Some(pair));
        Some(sep)
    }

    /// The least signed distance at `t` over the lab's vertex tests: the proxy's
    /// points in body 2's SDF and body 2's vertices in the proxy's SDF. Returns it with
    /// the point that has it (world) and the unit normal from body 1 towards body 2
    /// there.
    pub fn least_vertex_sdf(&self, t: f64) -> (f64, DVec3, DVec3) {
        let p2 = self.body2.pose(t);
        let mut best = (f64::INFINITY, DVec3::ZERO, DVec3::X);
        for p in self.proxy.world_points(self.body1, t) {
            let (d, q) = body_signed_distance(self.body2, &self.signer2, &p2, p);
            if d < best.0 {
                // A body-1 point: towards body 2 is towards q outside, away inside.
                let n = if d >= 0.0 { q - p } else { p - q };
                best = (d, p, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        let placed = self.proxy.placed(self.body1, t);
        for p in self.body2.world_vertices(t) {
            let (d, q) = placed.signed_distance(&self.signer1, p);
            if d < best.0 {
                // A body-2 point: from body 1 towards it is from q to p outside.
                let n = if d >= 0.0 { p - q } else { q - p };
                best = (d, p, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        best
    }

    /// The gap between the bounding spheres of the proxy and body 2 at `t` (about
    /// the pivots): a lower bound of their distance.
    fn sphere_gap(&self, t: f64) -> f64 {
        let c1 = self.body1.pose(t).apply(self.body1.motion.pivot());
        let c2 = self.body2.pose(t).apply(self.body2.motion.pivot());
        c1.distance(c2) - self.proxy.radius_about_pivot(self.body1) - self.body2.radius_about_pivot
    }

    /// Runs `settings.method` from t = 0.
    pub fn time_of_impact(&self, settings: &ToiSettings) -> Result<Impact, ToiError> {
        check_settings(settings)?;
        let mut impact = Impact {
            method: settings.method,
            proxy: self.proxy.kind(),
            toi: None,
            contact_point: None,
            contact_normal: None,
            distance_at_toi: None,
            iterations: 0,
            conservative: settings.method == ToiMethod::Ca,
            gave_up: false,
            trace: Vec::new(),
        };
        match settings.method {
            ToiMethod::Ca => self.conservative_advancement(settings, &mut impact)?,
            ToiMethod::FixedStep => self.fixed_step(settings, &mut impact)?,
            ToiMethod::Sdf => self.sdf_step(settings, &mut impact)?,
        }
        impact.iterations = impact.trace.len();
        Ok(impact)
    }

    fn conservative_advancement(
        &self,
        settings: &ToiSettings,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
        let mu = self.proxy.approach_speed_bound(self.body1, self.body2);
        // Already overlapping at the start (one inside the other, surfaces apart):
        // contact at t = 0. Only possible when the bounding spheres overlap.
        let start = if self.sphere_gap(0.0) > 0.0 {
            (f64::INFINITY, DVec3::ZERO, DVec3::X)
        } else {
            self.least_vertex_sdf(0.0)
        };
        if start.0 < 0.0 {
            impact.trace.push(TraceRow {
                t: 0.0,
                distance: start.0,
                step: 0.0,
            });
            impact.toi = Some(0.0);
            impact.contact_point = Some(start.1);
            impact.contact_normal = Some(start.2);
            impact.distance_at_toi = Some(0.0);
            return Ok(());
        }
        if self.rigid_tree().is_some() {
            return self.pairwise_advancement(settings, mu, impact);
        }
        let mut t = 0.0;
        for _ in 0..settings.max_iterations {
            self.check_stop()?;
            let sep = self.advancement_distance(t, settings.tolerance)?;
            if sep.distance < settings.tolerance {
                self.record_contact(impact, t, &sep);
                return Ok(());
            }
            if mu <= 0.0 || !sep.distance.is_finite() {
                impact.trace.push(TraceRow {
                    t,
                    distance: sep.distance,
                    step: f64::INFINITY,
                });
                return Ok(());
            }
            let step = global_step(&sep, mu, settings.tolerance);
            impact.trace.push(TraceRow {
                t,
                distance: sep.distance,
                step,
            });
            t += step;
            if t > settings.horizon {
                return Ok(());
            }
        }
        impact.gave_up = true;
        Ok(())
    }

    /// Conservative advancement's distance query at `t`: far away a distance within
    /// a factor `1 + CA_RELATIVE_ERROR` is enough (its lower bound gives a safe
    /// step); below `NEAR_TOLERANCES` tolerances it is exact.
    fn advancement_distance(&self, t: f64, tolerance: f64) -> Result<Separation, ToiError> {
        let sep = self.separation_within(t, CA_RELATIVE_ERROR)?;
        if sep.distance < tolerance * NEAR_TOLERANCES {
            self.separation(t)
        } else {
            Ok(sep)
        }
    }

    /// Records the contact at `t`, where the exact separation `sep` is under the
    /// tolerance: the midpoint of the closest pair, the normal along it.
    fn record_contact(&self, impact: &mut Impact, t: f64, sep: &Separation) {
        impact.trace.push(TraceRow {
            t,
            distance: sep.distance,
            step: 0.0,
        });
        impact.toi = Some(t);
        impact.contact_point = Some((sep.on_1 + sep.on_2) * 0.5);
        impact.contact_normal = sep.normal().or_else(|| {
            // Touching: the lab's vertex normal at the contact.
            Some(self.least_vertex_sdf(t).2)
        });
        impact.distance_at_toi = Some(sep.distance);
    }

    /// Conservative advancement for a proxy that moves rigidly with body 1 (the box,
    /// the mesh), stepped by the per-pair walk alone ([`pairwise_safe_step`]): far
    /// longer steps than the global bound's, as most pairs' points move across the gap
    /// rather than into it, or turn slower than the fastest. It stops once a measured
    /// pair (the last walk's binding pair, tested first, or one the walk measures) is
    /// under the tolerance, and the exact query then gives the contact. Only when a
    /// walk measured no pair does it run the distance query, for the trace's distance
    /// and the global step, taken when longer.
    fn pairwise_advancement(
        &self,
        settings: &ToiSettings,
        mu: f64,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
        let margin = 0.5 * settings.tolerance;
        // A search starts afresh: a binding pair left by an earlier search on this
        // query would still give safe steps, but another count of iterations.
        self.binding.set(None);
        let mut t = 0.0;
        for _ in 0..settings.max_iterations {
            self.check_stop()?;
            let left = settings.horizon - t;
            if left <= 0.0 {
                // A step that landed on the horizon: nothing within it.
                return Ok(());
            }
            // Beyond the horizon nothing is asked: a step past it ends the search.
            let cap = 2.0 * left;
            // The last walk's binding pair first: near contact it is the one that
            // closes, and one exact triangle test may already find the contact.
            let walk = if self.binding_distance(t) < settings.tolerance {
                None
            } else {
                Some(
                    self.pairwise_step(t, cap, margin, PAIRWISE_SLACK)
                        .unwrap_or(PairStep {
                            step: 0.0,
                            closest: f64::INFINITY,
                            binding: None,
                        }),
                )
            };
            let Some(walk) = walk.filter(|w| w.closest >= settings.tolerance) else {
                // A measured pair is within the tolerance: a contact. The exact query
                // gives the closest pair for its point and normal; it starts from the
                // binding pair, which is near it.
                if let Some(pair) = self.binding.get() {
                    self.seed.set(Some(pair));
                }
                let sep = self.separation(t)?;
                self.record_contact(impact, t, &sep);
                return Ok(());
            };
            let (distance, step) = if walk.closest.is_finite() {
                (walk.closest, walk.step)
            } else {
                // The walk measured no pair (far from all, or a step capped by the
                // horizon): the distance query, for the trace and the global step.
                let sep = self.advancement_distance(t, settings.tolerance)?;
                if sep.distance < settings.tolerance {
                    self.record_contact(impact, t, &sep);
                    return Ok(());
                }
                let global = if mu > 0.0 && sep.distance.is_finite() {
                    global_step(&sep, mu, settings.tolerance)
                } else {
                    0.0
                };
                (sep.distance, walk.step.max(global))
            };
            impact.trace.push(TraceRow { t, distance, step });
            t += step;
            if t > settings.horizon {
                return Ok(());
            }
        }
        impact.gave_up = true;
        Ok(())
    }

    fn fixed_step(&self, settings: &ToiSettings, impact: &mut Impact) -> Result<(), ToiError> {
        let steps = (settings.horizon / settings.dt).floor() as usize;
        for k in 0..=steps.min(settings.max_iterations) {
            if k % 64 == 0 {
                self.check_stop()?;
            }
            let t = k as f64 * settings.dt;
            let gap = self.sphere_gap(t);
            if gap > 0.0 {
                impact.trace.push(TraceRow {
                    t,
                    distance: gap,
                    step: settings.dt,
                });
                continue;
            }
            let (d, p, n) = self.least_vertex_sdf(t);
            if d < 0.0 {
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: 0.0,
                });
                impact.toi = Some(t);
                impact.contact_point = Some(p);
                impact.contact_normal = Some(n);
                impact.distance_at_toi = Some(d);
                return Ok(());
            }
            impact.trace.push(TraceRow {
                t,
                distance: d,
                step: settings.dt,
            });
        }
        impact.gave_up = steps > settings.max_iterations;
        Ok(())
    }

    fn sdf_step(&self, settings: &ToiSettings, impact: &mut Impact) -> Result<(), ToiError> {
        let speed = (self.body1.motion.velocity - self.body2.motion.velocity).length();
        let min_step = 1e-9 * settings.horizon;
        let mut t = 0.0;
        let mut last_outside: Option<f64> = None;
        let record_hit = |impact: &mut Impact, t: f64, (d, p, n): (f64, DVec3, DVec3)| {
            impact.toi = Some(t);
            impact.contact_point = Some(p);
            impact.contact_normal = Some(n);
            impact.distance_at_toi = Some(d);
        };
        for _ in 0..settings.max_iterations {
            self.check_stop()?;
            let found = self.least_vertex_sdf(t);
            let d = found.0;
            if d >= 0.0 && d < settings.tolerance {
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: 0.0,
                });
                record_hit(impact, t, found);
                return Ok(());
            }
            if d < 0.0 {
                // Overshot: bisect between the last outside time and this one.
                let Some(mut lo) = last_outside else {
                    impact.trace.push(TraceRow {
                        t,
                        distance: d,
                        step: 0.0,
                    });
                    record_hit(impact, t, found);
                    return Ok(());
                };
                let mut hi = t;
                let mut mid = 0.5 * (lo + hi);
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: mid - t,
                });
                while impact.trace.len() < settings.max_iterations {
                    self.check_stop()?;
                    let f = self.least_vertex_sdf(mid);
                    if (f.0 >= 0.0 && f.0 < settings.tolerance) || hi - lo < min_step {
                        impact.trace.push(TraceRow {
                            t: mid,
                            distance: f.0,
                            step: 0.0,
                        });
                        record_hit(impact, mid, f);
                        return Ok(());
                    }
                    if f.0 < 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                    let next = 0.5 * (lo + hi);
                    impact.trace.push(TraceRow {
                        t: mid,
                        distance: f.0,
                        step: next - mid,
                    });
                    mid = next;
                }
                impact.gave_up = true;
                return Ok(());
            }
            if speed <= 0.0 {
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: f64::INFINITY,
                });
                return Ok(());
            }
            // The lab's step: it ignores rotation, so it may pass the contact.
            let step = (d.abs() / (8.0 * speed)).max(min_step);
            impact.trace.push(TraceRow {
                t,
                distance: d,
                step,
            });
            last_outside = Some(t);
            t += step;
            if t > settings.horizon {
                return Ok(());
            }
        }
        impact.gave_up = true;
        Ok(())
    }
}

fn check_settings(s: &ToiSettings) -> Result<(), ToiError> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ToiError::Settings(format!(
                "{name} must be a positive finite number, not {v}"
            )))
        }
    };
    positive("the horizon", s.horizon)?;
    positive("the tolerance", s.tolerance)?;
    positive("the fixed step dt", s.dt)?;
    let steps = s.horizon / s.dt;
    if s.method == ToiMethod::FixedStep && steps > MAX_FIXED_STEPS {
        return Err(ToiError::Settings(format!(
            "the fixed step dt = {} s gives {steps:.3e} steps over the horizon of {} s; at most {MAX_FIXED_STEPS} are taken: use a dt of at least {:.3e} s (or a shorter horizon)",
            s.dt,
            s.horizon,
            s.horizon / MAX_FIXED_STEPS
        )));
    }
    if s.max_iterations == 0 {
        return Err(ToiError::Settings(
            "at least one iteration is needed".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::mesh::procedural;
    use crate::physics::{BodyMotion, MotionModel, euler_xyz};

    fn body(spec: &str, scale: f64, model: MotionModel, x: f64, u: f64, omega: DVec3) -> Body {
        let mesh = procedural::builtin(spec).unwrap_or_else(|e| panic!("{e}"));
        let mesh = mesh
            .with_positions(mesh.positions().iter().map(|p| *p * scale).collect())
            .unwrap_or_else(|e| panic!("{e}"));
        let motion = BodyMotion {
            model,
            position: DVec3::new(x, 0.3, -0.1),
            orientation: euler_xyz(DVec3::new(0.3, 0.2, -0.1)),
            velocity: DVec3::new(u, 0.0, 0.0),
            angular_velocity: omega,
            center_of_mass: DVec3::ZERO,
            start_time: 0.0,
        };
        Body::new(Arc::new(mesh), spec.into(), 1.0, motion)
    }

    /// The safe time is the first root of `gap − v·τ − ½·a·τ²`, to rounding, also
    /// where the textbook form cancels (a separating pair, v < 0, with a tiny gap).
    #[test]
    fn the_safe_time_is_the_first_root_without_cancellation() {
        let mut checked = 0;
        for gap in [1e-14, 3e-13, 1e-6, 0.5, 4.0, 1e3] {
            for v in [-30.0, -1.0, -1e-9, 0.0, 1e-9, 1.0, 30.0] {
                for a in [0.0, 1e-3, 1.0, 47.0] {
                    let tau = safe_time(gap, v, a);
                    if a == 0.0 && v <= 0.0 {
                        assert_eq!(tau, f64::INFINITY);
                        continue;
                    }
                    assert!(tau.is_finite() && tau > 0.0, "{gap} {v} {a}: {tau}");
                    // At τ the closing equals the gap, to the rounding of its terms.
                    let closing = v * tau + 0.5 * a * tau * tau;
                    let scale = gap + (v * tau).abs() + 0.5 * a * tau * tau;
                    assert!(
                        (closing - gap).abs() <= 1e-12 * scale,
                        "{gap} {v} {a}: τ = {tau} closes {closing}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 6 * (7 * 4 - 4));
        assert_eq!(safe_time(0.0, 1.0, 1.0), 0.0);
    }

    /// The per-pair step is safe: from many start times, the exact distance stays
    /// above the margin at dense samples across the step, for two fast-turning bodies
    /// in both motion models and with body 2 turning about one fixed axis (the reach
    /// from the axis), with and without the walk's slack (a sign slip in the approach
    /// speed, a wrong slab side, or an acceleration bound too small lets the bodies
    /// come closer inside a step). And it is useful: on average the exact walk's step
    /// is longer than the global bound's step `(d − margin) / μ`, and the slack loses
    /// at most its factor of that.
    #[test]
    fn the_pairwise_step_is_safe_and_longer_than_the_global_one() {
        let margin = 0.02;
        let turning = [
            (MotionModel::Rigid, DVec3::new(0.0, 1.1, -0.4)),
            (MotionModel::LabEuler, DVec3::new(0.0, 1.1, -0.4)),
            (MotionModel::LabEuler, DVec3::new(0.0, 1.6, 0.0)),
        ];
        for ((model, omega), proxy, slack) in turning
            .into_iter()
            .flat_map(|m| [ProxyKind::Mesh, ProxyKind::Obb].map(|p| (m, p)))
            .flat_map(|(m, p)| [0.0, PAIRWISE_SLACK].map(|s| (m, p, s)))
        {
            let a = body("cube", 0.7, model, -3.0, 1.2, DVec3::new(1.5, -2.0, 0.7));
            let b = body("torus", 1.4, model, 1.5, -0.3, omega);
            let one_axis = (omega.x == 0.0 && omega.z == 0.0) || model == MotionModel::Rigid;
            assert_eq!(b.motion.body_axis().is_some(), one_axis);
            let q = Query::new(&a, &b, proxy).unwrap_or_else(|e| panic!("{e}"));
            let mu = q.proxy.approach_speed_bound(&a, &b);
            let (mut pairwise, mut global, mut samples) = (0.0, 0.0, 0);
            let mut t = 0.0;
            while samples < 400 {
                let d = q.separation(t).unwrap_or_else(|e| panic!("{e}")).distance;
                if d < 2.0 * margin {
                    break;
                }
                let step = q
                    .pairwise_step(t, f64::INFINITY, margin, slack)
                    .unwrap_or_else(|| panic!("no step"))
                    .step;
                assert!(step >= 0.0);
                for j in 1..32 {
                    let s = t + step.min(10.0) * j as f64 / 32.0;
                    let dj = q.separation(s).unwrap_or_else(|e| panic!("{e}")).distance;
                    assert!(
                        dj >= margin * (1.0 - 1e-9),
                        "{model:?} {omega} {proxy:?}: {dj} apart at {s}, inside the step {step} from {t}"
                    );
                    samples += 1;
                }
                pairwise += step;
                global += (d - margin) / mu;
                // Advance by less than the step, to test many start times.
                t += 0.5 * step.min(d / mu * 4.0);
            }
            assert!(
                samples >= 400,
                "{model:?} {omega} {proxy:?}: {samples} samples"
            );
            assert!(
                pairwise > 1.2 / (1.0 + slack) * global,
                "{model:?} {omega} {proxy:?} slack {slack}: pairwise {pairwise} against global {global}"
            );
        }
    }
}
