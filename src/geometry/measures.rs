//! The measures a smoothing lesson tracks per iteration, and the small numerics that
//! principal axes need (one scatter matrix, one bounded symmetric eigen solver), which
//! the physics layer's boxes and inertia tensors share.

use nalgebra::{Matrix3, SymmetricEigen, U3};

use crate::math::{Aabb, DVec3};
use crate::mesh::{face_area, vertex_mean};

/// The most QR sweeps [`symmetric_eigen`] takes: a 3×3 converges in a handful.
const EIGEN_MAX_ITERATIONS: usize = 1000;

/// The eigen-decomposition of a symmetric 3×3, with a bound on the iterations
/// (nalgebra's `SymmetricEigen::new` has none, and known inputs on which it never
/// ends): None when it does not converge within them. Where it converges, the result
/// is the unbounded solve's, to the bit.
pub fn symmetric_eigen(m: Matrix3<f64>) -> Option<SymmetricEigen<f64, U3>> {
    SymmetricEigen::try_new(m, f64::EPSILON, EIGEN_MAX_ITERATIONS)
}

/// The scatter matrix `Σ (p − mean)(p − mean)ᵀ` of `points` (#P times their
/// covariance about `mean`).
pub fn scatter(points: &[DVec3], mean: DVec3) -> Matrix3<f64> {
    let mut c = Matrix3::<f64>::zeros();
    for p in points {
        let d = *p - mean;
        let d = nalgebra::Vector3::new(d.x, d.y, d.z);
        c += d * d.transpose();
    }
    c
}

/// Volume, area, centroid and bounding-box diagonal of one state of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    /// Signed volume (divergence theorem; positive for closed outward meshes).
    pub volume: f64,
    /// Surface area.
    pub area: f64,
    /// Area-weighted surface centroid.
    pub centroid: DVec3,
    /// Length of the bounding-box diagonal of all vertices.
    pub bbox_diagonal: f64,
    /// The principal spreads of the vertices: the standard deviations along the
    /// principal axes of their covariance, largest first (all vertices, unweighted).
    /// A shape that flattens shows one of them falling to zero first.
    pub spreads: [f64; 3],
}

/// The principal spreads of `positions` (see [`Measures::spreads`]).
pub fn principal_spreads(positions: &[DVec3]) -> [f64; 3] {
    let n = positions.len().max(1) as f64;
    let c = scatter(positions, vertex_mean(positions));
    // A covariance that does not converge reports NaN spreads, never hangs.
    let Some(eigen) = symmetric_eigen(c / n) else {
        return [f64::NAN; 3];
    };
    let mut s = [0.0; 3];
    for (k, v) in eigen.eigenvalues.iter().enumerate() {
        s[k] = v.max(0.0).sqrt();
    }
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// The measures of `faces` over `positions` (#V), in one pass over the faces (this runs
/// after every smoothing iteration, so the three face sums share their loads). The terms
/// and their order are those of `mesh::{volume_of, area_of, centroid_of}`, so the results
/// are the same to the bit.
pub fn measures(positions: &[DVec3], faces: &[[u32; 3]]) -> Measures {
    let (mut volume6, mut area, mut weighted) = (0.0, 0.0, DVec3::ZERO);
    for &[a, b, c] in faces {
        let p = [
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        ];
        volume6 += p[0].dot(p[1].cross(p[2]));
        let face = face_area(p);
        area += face;
        weighted += (p[0] + p[1] + p[2]) * (face / 3.0);
    }
    let centroid = if area > 0.0 {
        weighted / area
    } else {
        positions.iter().copied().sum::<DVec3>() / positions.len().max(1) as f64
    };
    Measures {
        volume: volume6 / 6.0,
        area,
        centroid,
        bbox_diagonal: Aabb::from_points(positions).diagonal(),
        spreads: principal_spreads(positions),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{area_of, centroid_of, procedural, volume_of};

    #[test]
    fn principal_spreads_of_a_box_of_points() {
        // The corners of a 6 × 4 × 2 box: spreads are the half-sides 3, 2, 1, in
        // any orientation.
        let rotation = crate::math::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.7);
        let corners: Vec<DVec3> = (0..8)
            .map(|k| {
                let s = |bit: u32| if k >> bit & 1 == 1 { 1.0 } else { -1.0 };
                rotation * DVec3::new(3.0 * s(0), 2.0 * s(1), s(2))
            })
            .collect();
        let s = principal_spreads(&corners);
        for (got, want) in s.iter().zip([3.0, 2.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{s:?}");
        }
    }

    #[test]
    fn one_pass_equals_the_separate_measures() {
        for mesh in [
            procedural::bumpy(),
            procedural::torus(),
            procedural::skittle(),
        ] {
            let (p, f) = (mesh.positions(), mesh.faces());
            let m = measures(p, f);
            assert_eq!(m.volume, volume_of(p, f));
            assert_eq!(m.area, area_of(p, f));
            assert_eq!(m.centroid, centroid_of(p, f));
        }
    }
}
