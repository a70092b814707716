//! The spectrum of the row-normalised Laplacian, for small meshes.
//!
//! `L = I − D⁻¹W` is not symmetric, but it is similar to the symmetric
//! `S = I − D^{-1/2} W D^{-1/2}` (`S = D^{1/2} L D^{-1/2}`), so its eigenvalues are real
//! and S gives them with a symmetric solver. With positive weights they lie in [0, 2];
//! 0 has one eigenvector per connected component (the constants).

use nalgebra::DMatrix;

use super::{GeometryError, Laplacian};

/// The largest mesh whose spectrum is computed: a dense #V × #V eigen-solve, whose
/// time grows as #V³ (seconds at a few thousand vertices; a3's runs time it).
pub const MAX_SPECTRUM_VERTICES: usize = 3000;

/// The eigenvalues of L, ascending (#V). Vertices with no neighbours give eigenvalue 0.
pub fn symmetric_spectrum(laplacian: &Laplacian) -> Result<Vec<f64>, GeometryError> {
    let n = laplacian.vertex_count();
    if n > MAX_SPECTRUM_VERTICES {
        return Err(GeometryError::TooLarge {
            what: "the spectrum of L",
            vertices: n,
            limit: MAX_SPECTRUM_VERTICES,
        });
    }
    let mut inv_sqrt = vec![0.0; n];
    let mut rows = Vec::with_capacity(n);
    for (i, slot) in inv_sqrt.iter_mut().enumerate() {
        let (row, sum) = laplacian.raw_row(i);
        if !row.is_empty() {
            if !(sum > 0.0 && sum.is_finite()) {
                return Err(GeometryError::NotSymmetrizable { vertex: i, sum });
            }
            *slot = 1.0 / sum.sqrt();
        }
        rows.push(row);
    }
    let mut s = DMatrix::<f64>::zeros(n, n);
    for (i, row) in rows.iter().enumerate() {
        if row.is_empty() {
            continue;
        }
        s[(i, i)] = 1.0;
        for (&j, &w) in laplacian.row_neighbors(i).iter().zip(row) {
            let j = j as usize;
            s[(i, j)] = -w * inv_sqrt[i] * inv_sqrt[j];
        }
    }
    let mut eigenvalues: Vec<f64> = s.symmetric_eigenvalues().iter().copied().collect();
    eigenvalues.sort_by(f64::total_cmp);
    Ok(eigenvalues)
}

/// The largest frequency k_max of L that a filter must stay stable at: 2 for uniform
/// weights (a bound: the eigenvalues of I − D⁻¹A lie in [0, 2]); for cotangent weights,
/// whose spectrum can leave [0, 2] on obtuse triangles, an estimate by `iterations`
/// power iterations on three deterministic start vectors (hashes of the vertex index
/// with three different keys): the largest growth ‖L x‖ / ‖x‖ of the last iteration,
/// an estimate of the largest |eigenvalue| (not a bound: L is not symmetric, so a
/// growth in the plain norm can also overshoot it a little).
pub fn largest_frequency(laplacian: &Laplacian, iterations: usize) -> f64 {
    use crate::math::DVec3;
    if laplacian.weights() == super::Weights::Uniform {
        return 2.0;
    }
    let n = laplacian.vertex_count();
    if n == 0 {
        return 0.0;
    }
    // Three start vectors in one DVec3 per vertex, deterministic and without symmetry
    // (a hash of the index), so that no top mode is missed by orthogonality.
    let mut x: Vec<DVec3> = (0..n)
        .map(|i| {
            let h = |k: u64| {
                let v = (i as u64)
                    .wrapping_add(k.wrapping_mul(0xD1B5_4A32_D192_ED03))
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let v = v ^ (v >> 29);
                ((v >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            };
            DVec3::new(h(1), h(2), h(3))
        })
        .collect();
    let norms = |v: &[DVec3]| {
        let s = v.iter().fold(DVec3::ZERO, |s, p| s + *p * *p);
        DVec3::new(s.x.sqrt(), s.y.sqrt(), s.z.sqrt())
    };
    let mut estimate = 0.0f64;
    for _ in 0..iterations {
        let before = norms(&x);
        let y: Vec<DVec3> = (0..n).map(|i| laplacian.apply_row(i, &x)).collect();
        let after = norms(&y);
        let ratio = after / before.max(DVec3::splat(1e-300));
        estimate = ratio.max_element();
        let scale = DVec3::ONE / after.max(DVec3::splat(1e-300));
        x = y.into_iter().map(|p| p * scale).collect();
    }
    estimate
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Weights;
    use crate::mesh::procedural;

    #[test]
    fn spectrum_is_real_in_zero_two_and_matches_the_unsymmetric_l() {
        let mesh = procedural::icosphere(2);
        let lap = Laplacian::new(&mesh, Weights::Uniform);
        let spectrum = symmetric_spectrum(&lap).unwrap();
        assert_eq!(spectrum.len(), 162);
        assert!(
            spectrum[0].abs() < 1e-10,
            "one component → one zero eigenvalue"
        );
        assert!(spectrum[1] > 1e-3);
        assert!(
            spectrum
                .iter()
                .all(|&k| (-1e-12..=2.0 + 1e-12).contains(&k))
        );
        // Independent oracle on the unsymmetric L itself: Σk = tr(L), Σk² = tr(L²).
        let l = DMatrix::from(&lap.matrix());
        let sum: f64 = spectrum.iter().sum();
        let sum_sq: f64 = spectrum.iter().map(|k| k * k).sum();
        assert!((sum - l.trace()).abs() < 1e-9, "{sum} vs {}", l.trace());
        assert!((sum_sq - (&l * &l).trace()).abs() < 1e-9);
        // And k is an eigenvalue of L: L − kI is singular (smallest singular value ~ 0).
        for &k in &[spectrum[5], spectrum[80], spectrum[161]] {
            let shifted = &l - DMatrix::identity(162, 162) * k;
            let smallest = shifted.singular_values().min();
            assert!(smallest < 1e-9, "{k}: {smallest}");
        }
    }

    #[test]
    fn too_large_is_refused() {
        let lap = Laplacian::new(&procedural::icosphere(5), Weights::Uniform);
        assert!(matches!(
            symmetric_spectrum(&lap),
            Err(GeometryError::TooLarge { .. })
        ));
    }
}
