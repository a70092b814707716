//! The validated triangle mesh that every algorithm takes.

use crate::math::{Aabb, DVec3};

use super::MeshError;

/// A triangle mesh: f64 positions and `[u32; 3]` faces, validated once on construction
/// (every index in range, every coordinate finite, at least one face).
///
/// Vertex `i` is the `i`-th `v` line of the OBJ it came from; vertices that no face uses
/// are kept. Faces are counter-clockwise seen from outside. Repeated indices in a face
/// are allowed (they make a degenerate face, which the health report counts).
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    positions: Vec<DVec3>,
    faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds a mesh, checking that there is a face, that indices are in range and that
    /// coordinates are finite.
    ///
    /// `positions`: one per vertex (#V). `faces`: one per triangle (#F), 0-based indices.
    pub fn new(positions: Vec<DVec3>, faces: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if u32::try_from(positions.len()).is_err() {
            return Err(MeshError::TooManyVertices {
                vertices: positions.len(),
            });
        }
        if faces.is_empty() {
            return Err(MeshError::NoFaces {
                path: "<memory>".into(),
                vertices: positions.len(),
            });
        }
        if let Some((vertex, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(MeshError::NonFinite {
                vertex,
                value: p.to_array(),
            });
        }
        for (face, f) in faces.iter().enumerate() {
            if let Some(&index) = f.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(MeshError::IndexOutOfRange {
                    face,
                    index,
                    vertices: positions.len(),
                });
            }
        }
        Ok(Self { positions, faces })
    }

    /// Vertex positions, one per vertex (#V).
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }

    /// Triangles as 0-based vertex indices, one per face (#F).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Number of vertices, referenced or not.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// The same connectivity with new positions (#V of them, finite).
    pub fn with_positions(&self, positions: Vec<DVec3>) -> Result<Self, MeshError> {
        if positions.len() != self.positions.len() {
            return Err(MeshError::VertexCountMismatch {
                expected: self.positions.len(),
                got: positions.len(),
            });
        }
        Self::new(positions, self.faces.clone())
    }

    /// The three corner positions of face `f`.
    pub fn triangle(&self, f: usize) -> [DVec3; 3] {
        let [a, b, c] = self.faces[f];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Bounding box of all vertices (referenced or not).
    pub fn bounding_box(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_construction() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
        assert!(TriMesh::new(p.clone(), vec![[0, 1, 2]]).is_ok());
        assert!(matches!(
            TriMesh::new(p.clone(), vec![[0, 1, 3]]),
            Err(MeshError::IndexOutOfRange { index: 3, .. })
        ));
        assert!(matches!(
            TriMesh::new(p.clone(), vec![]),
            Err(MeshError::NoFaces { .. })
        ));
        let mut bad = p;
        bad[1].y = f64::NAN;
        assert!(matches!(
            TriMesh::new(bad, vec![[0, 1, 2]]),
            Err(MeshError::NonFinite { vertex: 1, .. })
        ));
    }
}
