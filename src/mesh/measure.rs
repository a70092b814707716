//! Measures of a mesh: signed volume by the divergence theorem, area, area centroid.

use crate::math::DVec3;

use super::TriMesh;

/// The mean of `points` (the origin for none): the lab's "centre" of a body, and the
/// centre of the covariance that principal axes come from.
pub fn vertex_mean(points: &[DVec3]) -> DVec3 {
    if points.is_empty() {
        return DVec3::ZERO;
    }
    points.iter().copied().sum::<DVec3>() / points.len() as f64
}

/// Signed volume enclosed by the mesh, `Σ_f p0 · (p1 × p2) / 6` over the faces
/// (divergence theorem; each term is the signed volume of the tetrahedron of the face
/// with the origin). Positive for a closed mesh with outward (CCW) faces, and then
/// independent of where the origin is; for an open mesh it depends on the origin.
///
/// ```
/// # use geolab::mesh::{procedural, signed_volume};
/// // The [-1, 1]³ cube: 2 × 2 × 2 = 8.
/// let cube = procedural::cube();
/// assert!((signed_volume(&cube) - 8.0).abs() < 1e-12);
/// ```
pub fn signed_volume(mesh: &TriMesh) -> f64 {
    volume_of(mesh.positions(), mesh.faces())
}

/// [`signed_volume`] of the faces over other positions (#V), for smoothing loops that
/// keep the connectivity and move the vertices.
pub fn volume_of(positions: &[DVec3], faces: &[[u32; 3]]) -> f64 {
    faces
        .iter()
        .map(|&[a, b, c]| {
            let (p0, p1, p2) = (
                positions[a as usize],
                positions[b as usize],
                positions[c as usize],
            );
            p0.dot(p1.cross(p2))
        })
        .sum::<f64>()
        / 6.0
}

/// Area of one triangle, ‖(p1 − p0) × (p2 − p0)‖ / 2.
pub fn face_area(p: [DVec3; 3]) -> f64 {
    (p[1] - p[0]).cross(p[2] - p[0]).length() * 0.5
}

/// Total surface area of the faces over `positions` (#V).
pub fn area_of(positions: &[DVec3], faces: &[[u32; 3]]) -> f64 {
    faces
        .iter()
        .map(|&[a, b, c]| {
            face_area([
                positions[a as usize],
                positions[b as usize],
                positions[c as usize],
            ])
        })
        .sum()
}

/// Total surface area.
pub fn area(mesh: &TriMesh) -> f64 {
    area_of(mesh.positions(), mesh.faces())
}

/// Area-weighted centroid of the surface, `Σ A_f c_f / Σ A_f` with `c_f` the face's
/// centroid (the vertex mean if the area is zero).
pub fn centroid(mesh: &TriMesh) -> DVec3 {
    centroid_of(mesh.positions(), mesh.faces())
}

/// [`centroid`] of the faces over other positions (#V).
pub fn centroid_of(positions: &[DVec3], faces: &[[u32; 3]]) -> DVec3 {
    let (weighted, total) = faces.iter().fold((DVec3::ZERO, 0.0), |(s, t), &[a, b, c]| {
        let p = [
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        ];
        let area = face_area(p);
        (s + (p[0] + p[1] + p[2]) * (area / 3.0), t + area)
    });
    if total > 0.0 {
        weighted / total
    } else {
        positions.iter().copied().sum::<DVec3>() / positions.len().max(1) as f64
    }
}

/// Mean length of the mesh's unique edges (0 for a mesh whose faces are all
/// degenerate to points).
pub fn mean_edge_length(mesh: &TriMesh) -> f64 {
    let topo = super::Topology::new(mesh);
    let p = mesh.positions();
    topo.edges
        .iter()
        .map(|&[a, b]| p[a as usize].distance(p[b as usize]))
        .sum::<f64>()
        / topo.edges.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn cube_volume_area_centroid() {
        let cube = procedural::cube();
        assert!((signed_volume(&cube) - 8.0).abs() < 1e-12);
        assert!((area(&cube) - 24.0).abs() < 1e-12);
        assert!(centroid(&cube).length() < 1e-12);
    }

    #[test]
    fn mean_edge_of_the_cube() {
        // 2 × 2 grid per side: 48 unit edges and 24 face diagonals of √2 … the mean of
        // the 72 unique edges is (48 + 24√2) / 72.
        let expected = (48.0 + 24.0 * 2f64.sqrt()) / 72.0;
        assert!((mean_edge_length(&procedural::cube()) - expected).abs() < 1e-12);
    }

    #[test]
    fn closed_volume_is_translation_invariant() {
        let torus = procedural::torus();
        let shifted: Vec<DVec3> = torus
            .positions()
            .iter()
            .map(|p| *p + DVec3::new(10.0, -3.0, 7.5))
            .collect();
        let a = signed_volume(&torus);
        let b = volume_of(&shifted, torus.faces());
        assert!((a - b).abs() < 1e-9 * a.abs());
    }
}
