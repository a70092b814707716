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
