//! The lab's sign test: the parity of one ray's crossings (odd = inside), and a vote of
//! three such rays. Both are O(F) per query and fail on rays that graze an edge or a
//! vertex and on meshes with holes.

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::primitives::ray_crosses_triangle;

/// Ray directions: irrational-looking so they rarely graze an edge or vertex exactly.
pub(super) const RAYS: [DVec3; 3] = [
    DVec3::new(0.863_721_0, 0.391_322_4, 0.317_828_1),
    DVec3::new(-0.271_828_2, 0.857_142_9, -0.437_593_1),
    DVec3::new(0.123_456_7, -0.577_215_7, 0.807_412_3),
];

/// The ray of `RayParity`, for tools that show its crossings.
pub const PARITY_RAY: DVec3 = RAYS[0];

/// Crossings of the ray from `p` along `dir` with the mesh (brute force over every
/// face).
pub(super) fn crossings(mesh: &TriMesh, p: DVec3, dir: DVec3) -> usize {
    (0..mesh.face_count())
        .filter(|&f| ray_crosses_triangle(p, dir, mesh.triangle(f)))
        .count()
}

/// Inside by the parity of the crossings of [`PARITY_RAY`].
pub(super) fn inside_by_parity(mesh: &TriMesh, p: DVec3) -> bool {
    crossings(mesh, p, PARITY_RAY) % 2 == 1
}

/// Inside by a majority of the parities of three rays.
pub(super) fn inside_by_vote(mesh: &TriMesh, p: DVec3) -> bool {
    RAYS.iter()
        .filter(|d| crossings(mesh, p, **d) % 2 == 1)
        .count()
        >= 2
}
