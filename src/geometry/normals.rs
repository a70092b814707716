//! Vertex normals as weighted sums of the unit normals of the incident faces.
//!
//! `n_v ∝ Σ_f w_f n_f` over the faces f around v, then normalised. Weights: uniform
//! (w = 1), area (w = face area), angle (w = the corner angle θ at v; Thürmer &
//! Wüthrich 1998) and Max's (w = sin θ / (‖e1‖ ‖e2‖), e1 and e2 the two edges at v;
//! N. Max, "Weights for computing vertex normals from facet normals", 1999 — exact for
//! vertices on a sphere). Faces are CCW seen from outside, so normals point outward.

use crate::math::DVec3;
use crate::mesh::TriMesh;

crate::id_enum! {
    /// A normal weighting.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    pub enum NormalWeights {
        /// Every face counts the same.
        Uniform = "uniform",
        /// By face area.
        Area = "area",
        /// By the corner angle at the vertex.
        Angle = "angle",
        /// Max's sin θ / (‖e1‖ ‖e2‖), the lab's choice.
        Max = "max",
    }
}

/// Unit vertex normals (#V); zero for a vertex in no (non-degenerate) face.
pub fn vertex_normals(mesh: &TriMesh, weights: NormalWeights) -> Vec<DVec3> {
    let mut sums = vec![DVec3::ZERO; mesh.vertex_count()];
    for (f, face) in mesh.faces().iter().enumerate() {
        let t = mesh.triangle(f);
        let cross = (t[1] - t[0]).cross(t[2] - t[0]);
        let area2 = cross.length();
        if area2 == 0.0 {
            continue;
        }
        let n = cross / area2;
        for k in 0..3 {
            let (e1, e2) = (t[(k + 1) % 3] - t[k], t[(k + 2) % 3] - t[k]);
            let w = match weights {
                NormalWeights::Uniform => 1.0,
                NormalWeights::Area => 0.5 * area2,
                NormalWeights::Angle => e1.angle_between(e2),
                NormalWeights::Max => {
                    let (l1, l2) = (e1.length_squared(), e2.length_squared());
                    // sin θ / (|e1||e2|) = |e1 × e2| / (|e1|² |e2|²).
                    e1.cross(e2).length() / (l1 * l2)
                }
            };
            if w.is_finite() {
                sums[face[k] as usize] += n * w;
            }
        }
    }
    sums.iter().map(|s| s.normalize_or_zero()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn max_weights_are_exact_on_a_sphere_and_others_close() {
        let sphere = procedural::icosphere(3);
        for weights in NormalWeights::ALL {
            let normals = vertex_normals(&sphere, weights);
            let worst = sphere
                .positions()
                .iter()
                .zip(&normals)
                .map(|(p, n)| {
                    // sin of the angle (acos is too coarse near 0); both are unit.
                    assert!(n.dot(*p) > 0.0, "{weights:?} points inwards");
                    p.normalize().cross(*n).length()
                })
                .fold(0.0, f64::max);
            let limit = if weights == NormalWeights::Max {
                1e-12
            } else {
                0.05
            };
            assert!(worst < limit, "{weights:?}: {worst} rad");
        }
    }

    #[test]
    fn cube_corner_normals_depend_on_the_weighting() {
        let cube = procedural::cube();
        let corner = cube
            .positions()
            .iter()
            .position(|p| *p == DVec3::ONE)
            .unwrap();
        let angle = vertex_normals(&cube, NormalWeights::Angle)[corner];
        // Three right angles, one per face: the diagonal.
        assert!((angle - DVec3::ONE.normalize()).length() < 1e-12);
        // Two right-angled faces at vertex 0: a large one facing +z, a small one
        // facing +x. Uniform and angle weights split evenly; area leans to +z; Max's
        // 1/(|e1||e2|) favours the short edges of the small face: +x.
        let fan = TriMesh::new(
            vec![DVec3::ZERO, DVec3::X * 10.0, DVec3::Y * 10.0, DVec3::Z],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let n = |w| vertex_normals(&fan, w)[0];
        let even = DVec3::new(1.0, 0.0, 1.0).normalize();
        assert!((n(NormalWeights::Uniform) - even).length() < 1e-12);
        assert!((n(NormalWeights::Angle) - even).length() < 1e-12);
        assert!(n(NormalWeights::Area).z > 0.99);
        assert!(n(NormalWeights::Max).x > 0.99);
    }
}
