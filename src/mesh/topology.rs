//! Connectivity and health: edges and their face counts, one-rings, boundary loops,
//! non-manifold edges, duplicate and degenerate faces, components, orientation, Euler
//! characteristic and genus.
//!
//! Definitions (the tests rely on them):
//! - an undirected edge is *boundary* when exactly one face side uses it,
//!   *non-manifold* when three or more do (duplicate faces count, and so does each side
//!   of a degenerate face);
//! - two faces are *duplicates* when they have the same three vertices in any order;
//!   the report counts every face that repeats an earlier one;
//! - a *boundary loop* is a connected component of the boundary edges;
//! - a vertex is *unreferenced* when no face uses it; components count referenced
//!   vertices connected through edges;
//! - the mesh is *oriented* when no directed edge `a → b` is used by two faces
//!   (neighbouring faces traverse their shared edge in opposite directions);
//! - a referenced vertex is *non-manifold* when its incident faces do not form one fan
//!   (its link — the edges opposite it — is not connected), e.g. two spheres touching at
//!   a vertex;
//! - χ = V − E + F over referenced vertices; for a closed mesh (no boundary and no
//!   non-manifold edge) with c components, `genus = (2c − χ) / 2`, reported only when
//!   the mesh is also oriented and every vertex is manifold (otherwise the formula
//!   does not describe a surface's handles).

use serde::Serialize;

use super::{TriMesh, area, signed_volume};

/// Undirected edges, their face counts and the vertex one-rings of a mesh.
#[derive(Debug, Clone)]
pub struct Topology {
    /// Unique undirected edges `[a, b]` with `a < b`, sorted (#E). Self-loops from
    /// faces with a repeated index are left out.
    pub edges: Vec<[u32; 2]>,
    /// How many faces use each edge (#E).
    pub edge_face_counts: Vec<u32>,
    /// One-ring offsets: the neighbours of vertex `i` are
    /// `neighbors[offsets[i]..offsets[i + 1]]` (#V + 1).
    pub offsets: Vec<u32>,
    /// Concatenated sorted one-rings (2 · #E).
    pub neighbors: Vec<u32>,
}

impl Topology {
    /// Builds edges and one-rings in O(F log F).
    pub fn new(mesh: &TriMesh) -> Self {
        let mut half: Vec<[u32; 2]> = Vec::with_capacity(mesh.face_count() * 3);
        for &[a, b, c] in mesh.faces() {
            for (u, v) in [(a, b), (b, c), (c, a)] {
                if u != v {
                    half.push([u.min(v), u.max(v)]);
                }
            }
        }
        half.sort_unstable();
        let mut edges: Vec<[u32; 2]> = Vec::with_capacity(half.len() / 2 + 1);
        let mut edge_face_counts: Vec<u32> = Vec::with_capacity(half.len() / 2 + 1);
        for e in half {
            if edges.last() == Some(&e) {
                if let Some(n) = edge_face_counts.last_mut() {
                    *n += 1;
                }
            } else {
                edges.push(e);
                edge_face_counts.push(1);
            }
        }
        let n = mesh.vertex_count();
        let mut degree = vec![0u32; n + 1];
        for &[a, b] in &edges {
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        }
        let mut offsets = vec![0u32; n + 1];
        for i in 0..n {
            offsets[i + 1] = offsets[i] + degree[i];
        }
        let mut fill: Vec<u32> = offsets[..n].to_vec();
        let mut neighbors = vec![0u32; edges.len() * 2];
        // Edges are sorted by (a, b), so each one-ring comes out sorted too: for vertex
        // v, the smaller neighbours arrive (as `a` of [a, v]) before the larger ones.
        for &[a, b] in &edges {
            neighbors[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }
        for &[a, b] in &edges {
            neighbors[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
        }
        Self {
            edges,
            edge_face_counts,
            offsets,
            neighbors,
        }
    }

    /// The sorted one-ring of vertex `i`.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.neighbors[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Number of neighbours of vertex `i`.
    pub fn degree(&self, i: usize) -> usize {
        (self.offsets[i + 1] - self.offsets[i]) as usize
    }

    /// Number of vertices (#V).
    pub fn vertex_count(&self) -> usize {
        self.offsets.len() - 1
    }
}

/// The mesh-health report of `geolab info` (its field names are the JSON keys).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HealthReport {
    /// Vertices, referenced or not.
    pub vertices: usize,
    /// Triangles.
    pub faces: usize,
    /// Edges used by exactly one face.
    pub boundary_edges: usize,
    /// Connected components of the boundary edges (holes).
    pub boundary_loops: usize,
    /// Edges used by three or more faces.
    pub non_manifold_edges: usize,
    /// Faces whose vertex set repeats an earlier face's.
    pub duplicate_faces: usize,
    /// Referenced vertices whose faces do not form a single fan.
    pub non_manifold_vertices: usize,
    /// Faces of zero area: a repeated index, or ‖e1 × e2‖ ≤ 1e-12 · (longest edge)².
    pub degenerate_faces: usize,
    /// Vertices no face uses.
    pub unreferenced_vertices: usize,
    /// Connected components of the referenced vertices.
    pub components: usize,
    /// No boundary edge and no non-manifold edge.
    pub is_closed: bool,
    /// No directed edge used twice.
    pub is_oriented: bool,
    /// χ = V − E + F over referenced vertices.
    pub euler_characteristic: i64,
    /// `(2c − χ) / 2`, only for closed, oriented meshes whose vertices are all manifold.
    pub genus: Option<i64>,
    /// Signed volume (divergence theorem).
    pub volume: f64,
    /// Surface area.
    pub area: f64,
    /// Smallest corner of the bounding box.
    pub bbox_min: [f64; 3],
    /// Largest corner of the bounding box.
    pub bbox_max: [f64; 3],
}

/// Union–find with path halving, for components and boundary loops.
struct DisjointSets(Vec<u32>);

impl DisjointSets {
    fn new(n: usize) -> Self {
        Self((0..n as u32).collect())
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let grand = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = grand;
            x = grand;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

/// Counts distinct roots among the vertices marked in `members`.
fn count_sets(sets: &mut DisjointSets, members: &[bool]) -> usize {
    (0..members.len() as u32)
        .filter(|&v| members[v as usize] && sets.find(v) == v)
        .count()
}

/// Whether a face has zero area: a repeated index, or a cross product tiny against
/// its longest edge (scale-free, so it works for millimetres and kilometres alike).
fn is_degenerate(mesh: &TriMesh, f: usize) -> bool {
    let [a, b, c] = mesh.faces()[f];
    if a == b || b == c || a == c {
        return true;
    }
    let [p0, p1, p2] = mesh.triangle(f);
    let longest = (p1 - p0)
        .length_squared()
        .max((p2 - p1).length_squared())
        .max((p0 - p2).length_squared());
    (p1 - p0).cross(p2 - p0).length() <= 1e-12 * longest
}

/// Counts referenced vertices whose link (the edges opposite them in their faces) is
/// not connected. Faces with a repeated index are left out.
fn count_non_manifold_vertices(mesh: &TriMesh) -> usize {
    let mut corners: Vec<[u32; 3]> = mesh
        .faces()
        .iter()
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .flat_map(|&[a, b, c]| [[a, b, c], [b, c, a], [c, a, b]])
        .collect();
    corners.sort_unstable_by_key(|c| c[0]);
    let mut count = 0;
    let mut local: Vec<u32> = Vec::new();
    for fan in corners.chunk_by(|x, y| x[0] == y[0]) {
        // Union–find over the link vertices of this one vertex.
        local.clear();
        local.extend(fan.iter().flat_map(|c| [c[1], c[2]]));
        local.sort_unstable();
        local.dedup();
        let mut sets = DisjointSets::new(local.len());
        let id = |v: u32| local.binary_search(&v).unwrap_or(0) as u32;
        for c in fan {
            sets.union(id(c[1]), id(c[2]));
        }
        let roots = (0..local.len() as u32)
            .filter(|&i| sets.find(i) == i)
            .count();
        if roots > 1 {
            count += 1;
        }
    }
    count
}

/// One vertex of each connected component of the faces (its lowest index), in
/// increasing order: where two closed surfaces do not cross, each component lies
/// wholly inside or wholly outside the other, so one vertex each says which.
pub fn component_roots(mesh: &TriMesh) -> Vec<u32> {
    let mut sets = DisjointSets::new(mesh.vertex_count());
    let mut referenced = vec![false; mesh.vertex_count()];
    for &[a, b, c] in mesh.faces() {
        for v in [a, b, c] {
            referenced[v as usize] = true;
        }
        sets.union(a, b);
        sets.union(b, c);
    }
    (0..mesh.vertex_count() as u32)
        .filter(|&v| referenced[v as usize] && sets.find(v) == v)
        .collect()
}

/// The full health report of a mesh.
pub fn health_report(mesh: &TriMesh) -> HealthReport {
    let topo = Topology::new(mesh);
    let n = mesh.vertex_count();

    let mut referenced = vec![false; n];
    let mut components = DisjointSets::new(n);
    for &[a, b, c] in mesh.faces() {
        for v in [a, b, c] {
            referenced[v as usize] = true;
        }
        components.union(a, b);
        components.union(b, c);
    }
    let referenced_count = referenced.iter().filter(|&&r| r).count();
    let component_count = count_sets(&mut components, &referenced);

    let mut boundary_sets = DisjointSets::new(n);
    let mut on_boundary = vec![false; n];
    let (mut boundary_edges, mut non_manifold_edges) = (0, 0);
    for (&[a, b], &count) in topo.edges.iter().zip(&topo.edge_face_counts) {
        if count == 1 {
            boundary_edges += 1;
            boundary_sets.union(a, b);
            on_boundary[a as usize] = true;
            on_boundary[b as usize] = true;
        } else if count >= 3 {
            non_manifold_edges += 1;
        }
    }
    let boundary_loops = count_sets(&mut boundary_sets, &on_boundary);

    let mut sorted_faces: Vec<[u32; 3]> = mesh
        .faces()
        .iter()
        .map(|f| {
            // The vertex *set*: [0, 0, 1] and [0, 1, 1] are both {0, 1}.
            let mut s = *f;
            s.sort_unstable();
            if s[1] == s[2] {
                s[2] = u32::MAX;
            }
            if s[0] == s[1] {
                s[1] = s[2];
                s[2] = u32::MAX;
            }
            s
        })
        .collect();
    sorted_faces.sort_unstable();
    let duplicate_faces = sorted_faces.windows(2).filter(|w| w[0] == w[1]).count();

    let mut directed: Vec<[u32; 2]> = mesh
        .faces()
        .iter()
        .flat_map(|&[a, b, c]| [[a, b], [b, c], [c, a]])
        .filter(|[u, v]| u != v)
        .collect();
    directed.sort_unstable();
    let is_oriented = directed.windows(2).all(|w| w[0] != w[1]);

    let degenerate_faces = (0..mesh.face_count())
        .filter(|&f| is_degenerate(mesh, f))
        .count();

    let non_manifold_vertices = count_non_manifold_vertices(mesh);

    let euler_characteristic =
        referenced_count as i64 - topo.edges.len() as i64 + mesh.face_count() as i64;
    let is_closed = boundary_edges == 0 && non_manifold_edges == 0;
    let twice_genus = 2 * component_count as i64 - euler_characteristic;
    let is_surface = is_closed && is_oriented && non_manifold_vertices == 0;
    let genus = (is_surface && twice_genus % 2 == 0).then_some(twice_genus / 2);
    let bbox = mesh.bounding_box();

    HealthReport {
        vertices: n,
        faces: mesh.face_count(),
        boundary_edges,
        boundary_loops,
        non_manifold_edges,
        duplicate_faces,
        non_manifold_vertices,
        degenerate_faces,
        unreferenced_vertices: n - referenced_count,
        components: component_count,
        is_closed,
        is_oriented,
        euler_characteristic,
        genus,
        volume: signed_volume(mesh),
        area: area(mesh),
        bbox_min: bbox.min.to_array(),
        bbox_max: bbox.max.to_array(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DVec3;
    use crate::mesh::procedural;

    fn tetra() -> TriMesh {
        TriMesh::new(
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        )
        .unwrap()
    }

    #[test]
    fn tetrahedron_is_a_closed_genus_zero_mesh() {
        let r = health_report(&tetra());
        assert_eq!((r.vertices, r.faces, r.boundary_edges), (4, 4, 0));
        assert!(r.is_closed && r.is_oriented);
        assert_eq!(
            (r.euler_characteristic, r.genus, r.components),
            (2, Some(0), 1)
        );
        assert!((r.volume - 1.0 / 6.0).abs() < 1e-15);
        let t = Topology::new(&tetra());
        assert_eq!(t.edges.len(), 6);
        assert_eq!(t.neighbors(0), &[1, 2, 3]);
    }

    #[test]
    fn open_duplicated_flipped_and_unreferenced_are_counted() {
        // Two triangles sharing edge 1–2, one of them flipped, a duplicate of the
        // first, a degenerate one, and an unreferenced vertex 4.
        let m = TriMesh::new(
            vec![
                DVec3::ZERO,
                DVec3::X,
                DVec3::Y,
                DVec3::ONE,
                DVec3::splat(9.0),
            ],
            vec![[0, 1, 2], [1, 2, 3], [2, 1, 0], [0, 0, 1]],
        )
        .unwrap();
        let r = health_report(&m);
        assert_eq!(r.duplicate_faces, 1);
        assert_eq!(r.degenerate_faces, 1);
        assert_eq!(r.unreferenced_vertices, 1);
        // 1–2 is used by faces 0, 1, 2; 0–1 by faces 0, 2 and twice by the degenerate
        // face 3 (each side of a face counts).
        assert_eq!(r.non_manifold_edges, 2);
        assert!(!r.is_oriented && !r.is_closed);
        assert_eq!(r.genus, None);
        assert_eq!(r.boundary_loops, 1);
    }

    #[test]
    fn builtins_have_the_expected_topology() {
        let torus = health_report(&procedural::torus());
        assert!(torus.is_closed && torus.is_oriented);
        assert_eq!(torus.genus, Some(1));
        let sphere = health_report(&procedural::icosphere(2));
        assert_eq!(sphere.genus, Some(0));
        assert_eq!(sphere.vertices, 162);
    }

    #[test]
    fn bowtie_vertex_is_non_manifold_and_has_no_genus() {
        // Two tetrahedra sharing vertex 0 only: closed, oriented, but not a surface.
        let mut positions = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        positions.extend([-DVec3::X, -DVec3::Y, -DVec3::Z]);
        let faces = vec![
            [0, 2, 1],
            [0, 1, 3],
            [1, 2, 3],
            [0, 3, 2],
            [0, 5, 4],
            [0, 4, 6],
            [4, 5, 6],
            [0, 6, 5],
        ];
        let r = health_report(&TriMesh::new(positions, faces).unwrap());
        assert!(r.is_closed);
        assert_eq!(r.non_manifold_vertices, 1);
        assert_eq!(r.components, 1);
        assert_eq!(r.genus, None);
        assert_eq!(health_report(&tetra()).non_manifold_vertices, 0);
    }

    #[test]
    fn duplicates_compare_vertex_sets() {
        let m = TriMesh::new(
            vec![DVec3::ZERO, DVec3::X, DVec3::Y],
            vec![[0, 1, 2], [2, 0, 1], [0, 0, 1], [0, 1, 1]],
        )
        .unwrap();
        assert_eq!(health_report(&m).duplicate_faces, 2);
    }

    #[test]
    fn two_holes_give_two_loops() {
        // A square strip ring (open cylinder): two boundary loops.
        let mut positions = Vec::new();
        let mut faces = Vec::new();
        let n = 8u32;
        for k in 0..n {
            let t = k as f64 / n as f64 * std::f64::consts::TAU;
            positions.push(DVec3::new(t.cos(), 0.0, t.sin()));
            positions.push(DVec3::new(t.cos(), 1.0, t.sin()));
        }
        for k in 0..n {
            let (a, b) = (2 * k, 2 * ((k + 1) % n));
            faces.push([a, b, a + 1]);
            faces.push([b, b + 1, a + 1]);
        }
        let r = health_report(&TriMesh::new(positions, faces).unwrap());
        assert_eq!((r.boundary_loops, r.boundary_edges), (2, 16));
        assert_eq!(r.euler_characteristic, 0);
        assert!(r.is_oriented && !r.is_closed);
    }
}
