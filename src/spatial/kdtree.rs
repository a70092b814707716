//! A kd-tree over mesh vertices (kiddo): the lab's "nearest vertex" distance, kept so
//! its error against the exact point–triangle distance can be measured.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::math::DVec3;
use crate::mesh::TriMesh;

/// Nearest-vertex queries over the referenced vertices of a mesh.
pub struct VertexKdTree {
    tree: Option<ImmutableKdTree<f64, 3>>,
    /// Mesh vertex index of each tree entry.
    vertices: Vec<u32>,
    positions: Vec<DVec3>,
}

impl std::fmt::Debug for VertexKdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VertexKdTree")
            .field("vertices", &self.vertices.len())
            .finish_non_exhaustive()
    }
}

impl VertexKdTree {
    /// Builds the tree over the vertices that some face uses.
    pub fn new(mesh: &TriMesh) -> Self {
        let mut used = vec![false; mesh.vertex_count()];
        for f in mesh.faces() {
            for &v in f {
                used[v as usize] = true;
            }
        }
        let vertices: Vec<u32> = (0..mesh.vertex_count() as u32)
            .filter(|&v| used[v as usize])
            .collect();
        let positions: Vec<DVec3> = vertices
            .iter()
            .map(|&v| mesh.positions()[v as usize])
            .collect();
        let entries: Vec<[f64; 3]> = positions.iter().map(|p| p.to_array()).collect();
        let tree = ImmutableKdTree::new_from_slice(&entries).ok();
        Self {
            tree,
            vertices,
            positions,
        }
    }

    /// The nearest vertex to `p`: (mesh vertex index, its position, squared distance).
    pub fn nearest(&self, p: DVec3) -> Option<(u32, DVec3, f64)> {
        let tree = self.tree.as_ref()?;
        let hit = tree
            .query(&p.to_array())
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        let i = usize::try_from(hit.item).ok()?;
        Some((self.vertices[i], self.positions[i], hit.distance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn nearest_vertex_matches_brute_force() {
        // An unreferenced vertex right at the queries' centre must never be returned.
        let bumpy = procedural::bumpy();
        let mut positions = bumpy.positions().to_vec();
        positions.push(DVec3::ZERO);
        let mesh = TriMesh::new(positions, bumpy.faces().to_vec()).unwrap();
        let tree = VertexKdTree::new(&mesh);
        for k in 0..200 {
            let t = k as f64 * 0.37;
            let p = DVec3::new(t.sin() * 1.3, (t * 1.7).cos() * 1.2, (t * 0.3).sin());
            let (v, _, d2) = tree.nearest(p).unwrap();
            let brute = bumpy
                .positions()
                .iter()
                .map(|q| q.distance_squared(p))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d2, brute);
            assert_eq!(mesh.positions()[v as usize].distance_squared(p), brute);
        }
    }
}
