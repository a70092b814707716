//! The validated triangle mesh that every algorithm takes.

use crate::math::{Aabb, DVec3};

use super::MeshError;

/// The largest coordinate magnitude a mesh may have: its cube (volumes) stays finite
/// with room to spare, and so do squared distances to points within ±1e150. A guard
/// on every mesh geolab builds (the meshes lessons derive included); what a user gives
/// is held to the tighter [`MAX_INPUT_COORDINATE`].
pub const MAX_COORDINATE: f64 = 1e100;

/// The largest coordinate magnitude a mesh that a user gives may have (an OBJ file, a
/// scenario body after its `scale`). Every computation survives it with room for the
/// meshes lessons derive from it (a few × larger): moments of inertia grow as
/// density × x⁵ (≤ 1e12 × 1e100 here), angular momentum as that × ω (≤ 1e12), and
/// squares of those (1e248) stay finite, where a limit of 1e100 let a cube at 1e78
/// report an infinite area and NaN moments.
pub const MAX_INPUT_COORDINATE: f64 = 1e20;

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
        if let Some((vertex, p)) = positions
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.is_finite() && p.abs().max_element() <= MAX_COORDINATE))
        {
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

    /// A 64-bit FNV-1a hash of the positions (their f64 bits) and the faces, in order:
    /// equal for the same mesh read twice, different after any change to a coordinate
    /// or a face (with overwhelming odds). Not cryptographic: it identifies a mesh in
    /// exports and saved models.
    pub fn content_hash(&self) -> u64 {
        const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = OFFSET;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h = (h ^ u64::from(b)).wrapping_mul(PRIME);
            }
        };
        eat(&(self.positions.len() as u64).to_le_bytes());
        for p in &self.positions {
            for c in p.to_array() {
                eat(&c.to_bits().to_le_bytes());
            }
        }
        eat(&(self.faces.len() as u64).to_le_bytes());
        for f in &self.faces {
            for v in f {
                eat(&v.to_le_bytes());
            }
        }
        h
    }

    /// [`TriMesh::content_hash`] as 16 hex digits (`fnv1a64:0123456789abcdef`).
    pub fn content_hash_hex(&self) -> String {
        format!("fnv1a64:{:016x}", self.content_hash())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_hash_tells_meshes_apart() {
        let tri = |z: f64| {
            TriMesh::new(
                vec![DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1.0, z)],
                vec![[0, 1, 2]],
            )
            .unwrap()
        };
        assert_eq!(tri(0.0).content_hash(), tri(0.0).content_hash());
        assert_ne!(tri(0.0).content_hash(), tri(1e-300).content_hash());
        // The empty input of FNV-1a is its offset; anything else moves it.
        assert_ne!(tri(0.0).content_hash(), 0xcbf2_9ce4_8422_2325);
        assert!(tri(0.0).content_hash_hex().starts_with("fnv1a64:"));
        assert_eq!(tri(0.0).content_hash_hex().len(), 8 + 16);
    }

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
