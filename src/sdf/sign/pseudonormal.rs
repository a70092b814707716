//! Angle-weighted pseudonormals [Bærentzen & Aanæs 2005]: at the closest feature of a
//! closed, manifold, consistently oriented mesh, `(p − closest) · n < 0` exactly when
//! `p` is inside. One normal per face, per edge (the sum of its faces' normals) and per
//! vertex (its faces' normals weighted by the corner angles).

use std::collections::HashMap;

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::primitives::Feature;

/// The pseudonormals of one mesh (none normalised).
#[derive(Debug, Clone)]
pub(super) struct Pseudonormals {
    /// One per face (#F), unit (zero for a degenerate face).
    face: Vec<DVec3>,
    /// Edge k of face f at `3·f + k`: the sum of the unit normals of its faces.
    edge: Vec<DVec3>,
    /// One per vertex (#V): Σ angle · unit face normal over its corners.
    vertex: Vec<DVec3>,
}

impl Pseudonormals {
    /// Computes every pseudonormal (O(F)).
    pub(super) fn new(mesh: &TriMesh) -> Self {
        let mut face = Vec::with_capacity(mesh.face_count());
        let mut vertex = vec![DVec3::ZERO; mesh.vertex_count()];
        let mut edge_sums: HashMap<(u32, u32), DVec3> =
            HashMap::with_capacity(mesh.face_count() * 2);
        for (f, &corners) in mesh.faces().iter().enumerate() {
            let t = mesh.triangle(f);
            let normal = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            face.push(normal);
            for k in 0..3 {
                let (u, v) = (corners[k], corners[(k + 1) % 3]);
                *edge_sums.entry((u.min(v), u.max(v))).or_default() += normal;
                // Angle at corner k, for the angle-weighted vertex normal.
                let (p, q, r) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let angle = (q - p).angle_between(r - p);
                if angle.is_finite() {
                    vertex[corners[k] as usize] += normal * angle;
                }
            }
        }
        let edge = mesh
            .faces()
            .iter()
            .flat_map(|corners| {
                (0..3).map(|k| {
                    let (u, v) = (corners[k], corners[(k + 1) % 3]);
                    edge_sums
                        .get(&(u.min(v), u.max(v)))
                        .copied()
                        .unwrap_or_default()
                })
            })
            .collect();
        Self { face, edge, vertex }
    }

    /// The pseudonormal at `feature` of face `face` of `mesh`.
    pub(super) fn at(&self, mesh: &TriMesh, face: u32, feature: Feature) -> DVec3 {
        let f = face as usize;
        match feature {
            Feature::Face => self.face[f],
            Feature::Edge(k) => self.edge[3 * f + k as usize],
            Feature::Vertex(k) => self.vertex[mesh.faces()[f][k as usize] as usize],
        }
    }

    /// The angle-weighted normal of vertex `v`.
    pub(super) fn vertex(&self, v: u32) -> DVec3 {
        self.vertex[v as usize]
    }
}
