//! Signed distance to a triangle mesh, negative inside. Exact point–triangle distance
//! after Ericson, *Real-Time Collision Detection* §5.1.5, by brute force or over a BVH;
//! the lab's nearest-vertex distance over a kd-tree; and the sign methods of [`Sign`].

mod experiment;
mod field;
mod plane;
mod queries;
mod sign;

use crate::platform::Instant;
use std::sync::OnceLock;

use rayon::prelude::*;

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::primitives::closest_point_triangle;
use crate::spatial::{Bvh, QueryScratch, VertexKdTree, morton_order};

pub use crate::primitives::{ClosestPoint, Feature};
pub use experiment::{
    REFERENCE, TimedField, TimingRow, TimingSettings, reference_distances, timing_table,
};
pub use field::{DistanceField, ExactField};
pub use plane::{heights_mesh, zero_contour};
pub use queries::{
    MAX_COORDINATE, QUERY_BYTES, QueryError, box_queries, check_query_memory, grid_queries,
    near_surface_queries, plane_queries, read_points_csv,
};
pub use sign::{FAST_WINDING_BETA, PARITY_RAY, Sign, Signer};

crate::id_enum! {
    /// How the unsigned distance is found.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    pub enum SdfMethod {
        /// Every triangle, exactly (the oracle; parallel over queries).
        BruteForce = "brute",
        /// Distance to the nearest *vertex* by kd-tree (the lab's method; not the distance
        /// to the surface: too large by up to the triangles' circumradius).
        NearestVertexKdTree = "kdtree",
        /// Exact, over a bounding volume hierarchy of the triangles.
        Bvh = "bvh",
    }
}

/// One query's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SdfSample {
    /// Signed distance (negative inside; unsigned with [`Sign::None`]).
    pub sdf: f64,
    /// The closest point found (a vertex for the kd-tree method).
    pub closest: DVec3,
    /// The feature it lies on (always a vertex for the kd-tree method).
    pub feature: Feature,
    /// The face (exact methods) or the vertex (kd-tree) it belongs to.
    pub index: u32,
}

/// Where the time went, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SdfTimings {
    /// Building the kd-tree or BVH and the sign data.
    pub build_secs: f64,
    /// Unsigned distances.
    pub distance_secs: f64,
    /// Signs.
    pub sign_secs: f64,
}

impl SdfTimings {
    /// The sum.
    pub fn total_secs(&self) -> f64 {
        self.build_secs + self.distance_secs + self.sign_secs
    }
}

/// Triangle tests that the O(F)-per-query parts of a run need: brute-force distance,
/// and the parity, vote and exact winding signs (the BVH, kd-tree, pseudonormal and fast
/// winding parts are not counted).
pub fn brute_work(queries: usize, faces: usize, method: SdfMethod, sign: Sign) -> f64 {
    let per_query = f64::from(u8::from(method == SdfMethod::BruteForce))
        + match sign {
            Sign::RayParity | Sign::WindingNumber => 1.0,
            Sign::RayVote => 3.0,
            _ => 0.0,
        };
    per_query * queries as f64 * faces as f64
}

/// The most O(F) triangle tests one run may ask for (minutes of work on 2 cores).
pub const MAX_BRUTE_WORK: f64 = 2e10;

/// Queries per parallel task.
const CHUNK: usize = 256;

/// The exact closest point on the whole mesh by checking every face.
pub fn closest_brute_force(mesh: &TriMesh, p: DVec3) -> (u32, ClosestPoint) {
    let mut best = (0u32, closest_point_triangle(p, mesh.triangle(0)));
    for f in 1..mesh.face_count() {
        let c = closest_point_triangle(p, mesh.triangle(f));
        if c.distance_squared < best.1.distance_squared {
            best = (f as u32, c);
        }
    }
    best
}

/// Signed distance of every point of `queries` to `mesh`, in query order, with the time
/// of each phase. Uses rayon's current thread pool.
pub fn signed_distance(
    mesh: &TriMesh,
    queries: &[DVec3],
    method: SdfMethod,
    sign: Sign,
) -> (Vec<SdfSample>, SdfTimings) {
    signed_distance_with(mesh, queries, method, sign, &OnceLock::new())
}

/// [`signed_distance`] with a BVH slot shared across calls on the same mesh: the tree
/// is built there the first time a method needs it (and timed in `build_secs`), and
/// taken from there by later calls, which then build nothing.
pub fn signed_distance_with(
    mesh: &TriMesh,
    queries: &[DVec3],
    method: SdfMethod,
    sign: Sign,
    tree: &OnceLock<Bvh>,
) -> (Vec<SdfSample>, SdfTimings) {
    let mut timings = SdfTimings::default();
    let start = Instant::now();
    let bvh = (method == SdfMethod::Bvh || sign == Sign::FastWinding)
        .then(|| tree.get_or_init(|| Bvh::new(mesh)));
    let kdtree = (method == SdfMethod::NearestVertexKdTree).then(|| VertexKdTree::new(mesh));
    let signer = (sign != Sign::None).then(|| Signer::new(mesh, bvh));
    timings.build_secs = start.elapsed().as_secs_f64();

    // The tree methods answer in Morton order (see `morton_order`); the sign pass then
    // visits the same triangles in the same order, and one last pass puts the answers
    // back in query order.
    let start = Instant::now();
    let order = match (method, &bvh, &kdtree) {
        (SdfMethod::Bvh, Some(_), _) | (SdfMethod::NearestVertexKdTree, _, Some(_)) => {
            Some(morton_order(queries))
        }
        _ => None,
    };
    // The queries themselves in that order: the passes then read them in sequence.
    let sorted: Option<Vec<DVec3>> = order
        .as_ref()
        .map(|order| order.par_iter().map(|&i| queries[i as usize]).collect());
    let points: &[DVec3] = sorted.as_deref().unwrap_or(queries);
    let unsigned: Vec<SdfSample> = match (method, &bvh, &kdtree, &sorted) {
        (SdfMethod::Bvh, Some(bvh), _, Some(sorted)) => bvh_distances(bvh, sorted),
        (SdfMethod::NearestVertexKdTree, _, Some(tree), Some(sorted)) => {
            kdtree_distances(tree, sorted)
        }
        _ => queries
            .par_chunks(CHUNK)
            .flat_map_iter(|chunk| {
                chunk.iter().map(|&p| {
                    let (face, c) = closest_brute_force(mesh, p);
                    sample(c, face)
                })
            })
            .collect(),
    };
    let Some(signer) = signer else {
        let unsigned = in_query_order(unsigned, order.as_deref());
        timings.distance_secs = start.elapsed().as_secs_f64();
        return (unsigned, timings);
    };
    timings.distance_secs = start.elapsed().as_secs_f64();

    let start = Instant::now();
    // In place: a fresh vector would cost its page faults again (milliseconds here).
    let mut signed = unsigned;
    signed
        .par_iter_mut()
        .with_min_len(CHUNK)
        .with_max_len(CHUNK)
        .enumerate()
        .for_each(|(k, s)| {
            let p = points[k];
            let inside = match (sign, method) {
                (Sign::Pseudonormal, SdfMethod::NearestVertexKdTree) => {
                    (p - s.closest).dot(signer.vertex_normal(s.index)) < 0.0
                }
                _ => signer.is_inside(sign, p, Some((s.index, s.feature, s.closest))),
            };
            if inside {
                s.sdf = -s.sdf;
            }
        });
    let signed = in_query_order(signed, order.as_deref());
    timings.sign_secs = start.elapsed().as_secs_f64();
    (signed, timings)
}

/// Answers listed in `order` (answer k is for query `order[k]`) put back in query
/// order; unchanged without an order.
fn in_query_order(samples: Vec<SdfSample>, order: Option<&[u32]>) -> Vec<SdfSample> {
    let Some(order) = order else {
        return samples;
    };
    // Gather through the inverse permutation: parallel, and no placeholder values.
    let mut position = vec![0u32; order.len()];
    for (k, &i) in order.iter().enumerate() {
        position[i as usize] = k as u32;
    }
    position.par_iter().map(|&k| samples[k as usize]).collect()
}

/// Runs `answer(query, state)` over the (Morton-ordered) `points`, in parallel runs that
/// each carry a `state` from one query to the next; answers come back in that order.
fn in_order<S: Default>(
    points: &[DVec3],
    answer: impl Fn(DVec3, &mut S) -> SdfSample + Sync,
) -> Vec<SdfSample> {
    // Each rayon job takes a run of CHUNK to 2·CHUNK − 1 consecutive queries, with one
    // state. The upper bound matters as much as the lower: left to itself rayon splits
    // the work into a few runs per thread only, and as queries near the surface cost
    // several times the others, one thread could be left with a quarter of the work.
    points
        .par_iter()
        .with_min_len(CHUNK)
        .with_max_len(CHUNK)
        .map_init(S::default, |state, &p| answer(p, state))
        .collect()
}

/// Exact distances over the BVH, in `order` (Morton), each query starting from the
/// previous query's closest triangle, which bounds the search tightly from the start.
fn bvh_distances(bvh: &Bvh, points: &[DVec3]) -> Vec<SdfSample> {
    in_order(
        points,
        |p, (seed, scratch): &mut (Option<u32>, QueryScratch)| match bvh
            .closest_with(p, *seed, scratch)
        {
            Some(h) => {
                *seed = Some(h.leaf_index);
                sample(h.closest, h.face)
            }
            None => unreachable!("a TriMesh has at least one face"),
        },
    )
}

/// Nearest-vertex distances over the kd-tree, in `order` (Morton) for cache locality.
fn kdtree_distances(tree: &VertexKdTree, points: &[DVec3]) -> Vec<SdfSample> {
    in_order(points, |p, _: &mut ()| match tree.nearest(p) {
        Some((v, q, d2)) => SdfSample {
            sdf: d2.sqrt(),
            closest: q,
            feature: Feature::Vertex(0),
            index: v,
        },
        None => unreachable!("a TriMesh has at least one referenced vertex"),
    })
}

fn sample(c: ClosestPoint, face: u32) -> SdfSample {
    SdfSample {
        sdf: c.distance_squared.sqrt(),
        closest: c.point,
        feature: c.feature,
        index: face,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    fn box_points(mesh: &TriMesh, n: usize) -> Vec<DVec3> {
        let b = mesh.bounding_box();
        let mut random = crate::math::UnitRandom::new(99);
        let mut next = || random.next_f64();
        (0..n)
            .map(|_| {
                let t = DVec3::new(next(), next(), next()) * 1.2 - DVec3::splat(0.1);
                b.min + (b.max - b.min) * t
            })
            .collect()
    }

    #[test]
    fn bvh_agrees_with_brute_force_and_signs_agree_on_a_closed_mesh() {
        let mesh = procedural::bumpy();
        let q = box_points(&mesh, 400);
        let (brute, _) = signed_distance(&mesh, &q, SdfMethod::BruteForce, Sign::WindingNumber);
        let diag = mesh.bounding_box().diagonal();
        for sign in [
            Sign::Pseudonormal,
            Sign::WindingNumber,
            Sign::FastWinding,
            Sign::RayVote,
            Sign::RayParity,
        ] {
            let (bvh, _) = signed_distance(&mesh, &q, SdfMethod::Bvh, sign);
            for (a, b) in brute.iter().zip(&bvh) {
                assert!(
                    (a.sdf - b.sdf).abs() <= 1e-12 * diag,
                    "{sign:?}: {} vs {}",
                    a.sdf,
                    b.sdf
                );
            }
        }
    }

    #[test]
    fn analytic_sphere_and_cube() {
        let cube = procedural::cube();
        let q = [
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(0.5, 0.2, -0.1),
            DVec3::new(2.0, 2.0, 2.0),
        ];
        let (s, _) = signed_distance(&cube, &q, SdfMethod::Bvh, Sign::Pseudonormal);
        let expected = [-1.0, 1.0, -0.5, 3f64.sqrt()];
        for (got, want) in s.iter().zip(expected) {
            assert!((got.sdf - want).abs() < 1e-12, "{} vs {want}", got.sdf);
        }
        // On the surface: exactly 0, never NaN.
        let (s, _) = signed_distance(
            &cube,
            &[DVec3::new(1.0, 0.3, 0.2), DVec3::ONE],
            SdfMethod::Bvh,
            Sign::Pseudonormal,
        );
        assert!(s.iter().all(|x| x.sdf == 0.0), "{s:?}");
        let sphere = procedural::icosphere(5);
        let (s, _) = signed_distance(
            &sphere,
            &[DVec3::ZERO, DVec3::new(0.0, 3.0, 0.0)],
            SdfMethod::Bvh,
            Sign::WindingNumber,
        );
        assert!(
            (s[0].sdf + 1.0).abs() < 1e-3 && (s[1].sdf - 2.0).abs() < 1e-3,
            "{s:?}"
        );
    }

    #[test]
    fn nearest_vertex_overestimates_the_distance() {
        let mesh = procedural::torus();
        let q = box_points(&mesh, 300);
        let (exact, _) = signed_distance(&mesh, &q, SdfMethod::Bvh, Sign::None);
        let (vertex, _) = signed_distance(&mesh, &q, SdfMethod::NearestVertexKdTree, Sign::None);
        let mut worse = 0;
        for (e, v) in exact.iter().zip(&vertex) {
            assert!(v.sdf >= e.sdf - 1e-12);
            if v.sdf > e.sdf + 1e-6 {
                worse += 1;
            }
        }
        assert!(worse > 100, "{worse}");
    }

    #[test]
    fn winding_numbers_work_on_an_open_mesh() {
        // The cube without its bottom: points well inside are inside by winding number.
        let cube = procedural::cube();
        let faces: Vec<[u32; 3]> = cube
            .faces()
            .iter()
            .copied()
            .filter(|f| !f.iter().all(|&v| cube.positions()[v as usize].y == -1.0))
            .collect();
        assert_eq!(faces.len(), 40);
        let open = TriMesh::new(cube.positions().to_vec(), faces).unwrap();
        let signer = Signer::new(&open, None);
        let inside = DVec3::new(0.1, 0.3, -0.2);
        let w = signer.winding_number(inside);
        assert!(w > 0.5 && w < 1.0, "{w}");
        assert!(signer.winding_number(DVec3::new(3.0, 0.0, 0.0)).abs() < 0.05);
        let bvh = Bvh::new(&open);
        let fast = Signer::new(&open, Some(&bvh)).fast_winding_number(inside);
        assert!((fast - w).abs() < 0.05, "{fast} vs {w}");
    }
}
