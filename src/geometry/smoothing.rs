//! Laplacian and Taubin λ|μ smoothing with a cached operator, and Taubin's transfer
//! function.
//!
//! One pass with factor `s` is `p ← p − s L p = p + s Δp` (towards the neighbours' mean
//! for `s > 0`). Laplacian smoothing repeats a λ pass; one Taubin iteration is a λ pass
//! (λ > 0, shrink) then a μ pass (μ < −λ < 0, inflate) [G. Taubin, "Curve and surface
//! smoothing without shrinkage", ICCV 1995]. For an eigenvector of L with eigenvalue
//! (frequency) k, one iteration scales it by `f(k) = (1 − λk)(1 − μk)`; f = 1 at the
//! pass-band frequency `k_PB = 1/λ + 1/μ`, f > 1 below it, f < 1 above it; the filter
//! is stable while f(2) = (1 − 2λ)(1 − 2μ) ≥ −1 (k ≤ 2 for positive weights).

use rayon::prelude::*;

use crate::math::DVec3;
use crate::mesh::TriMesh;

use super::{Laplacian, Weights};

/// Rows per parallel task: large enough to amortise scheduling, small enough to
/// balance two cores.
const ROWS_PER_TASK: usize = 8192;

/// A smoothing operator built once and applied many times (the GUI and long runs keep
/// one; [`laplacian_smooth`] and [`taubin_smooth`] are the one-off forms).
#[derive(Debug, Clone)]
pub struct Smoother {
    laplacian: Laplacian,
    scratch: Vec<DVec3>,
}

impl Smoother {
    /// Builds the Laplacian of `mesh` with `weights`.
    pub fn new(mesh: &TriMesh, weights: Weights) -> Self {
        Self::from_laplacian(Laplacian::new(mesh, weights))
    }

    /// Wraps an existing Laplacian.
    pub fn from_laplacian(laplacian: Laplacian) -> Self {
        Self {
            scratch: vec![DVec3::ZERO; laplacian.vertex_count()],
            laplacian,
        }
    }

    /// The operator.
    pub fn laplacian(&self) -> &Laplacian {
        &self.laplacian
    }

    /// One pass `p ← p − factor · L p` over all vertices (#V positions), in parallel.
    ///
    /// # Panics
    /// If `positions` does not have one entry per vertex of the operator.
    pub fn pass(&mut self, positions: &mut Vec<DVec3>, factor: f64) {
        self.pass_with_reach(positions, factor);
    }

    /// [`Smoother::pass`], returning the largest coordinate magnitude of the new
    /// positions (+∞ when any is not finite): a divergence check at no extra pass.
    ///
    /// # Panics
    /// If `positions` does not have one entry per vertex of the operator.
    pub fn pass_with_reach(&mut self, positions: &mut Vec<DVec3>, factor: f64) -> f64 {
        let laplacian = &self.laplacian;
        assert_eq!(
            positions.len(),
            laplacian.vertex_count(),
            "one position per vertex"
        );
        let source: &[DVec3] = positions;
        self.scratch.resize(source.len(), DVec3::ZERO);
        let reach = self
            .scratch
            .par_chunks_mut(ROWS_PER_TASK)
            .enumerate()
            .map(|(task, out)| {
                let first = task * ROWS_PER_TASK;
                let mut reach = 0.0f64;
                for (k, o) in out.iter_mut().enumerate() {
                    let i = first + k;
                    let p = source[i];
                    *o = p + (laplacian.neighbor_mean(i, source) - p) * factor;
                    // A NaN or infinite coordinate makes the reach infinite.
                    let m = if o.is_finite() {
                        o.abs().max_element()
                    } else {
                        f64::INFINITY
                    };
                    reach = reach.max(m);
                }
                reach
            })
            .reduce(|| 0.0, f64::max);
        std::mem::swap(positions, &mut self.scratch);
        reach
    }

    /// One Taubin iteration: a λ pass, then a μ pass.
    pub fn taubin_iteration(&mut self, positions: &mut Vec<DVec3>, lambda: f64, mu: f64) {
        self.pass(positions, lambda);
        self.pass(positions, mu);
    }
}

/// `iterations` Laplacian passes with factor `lambda` (0 < λ ≤ 1 for stability).
pub fn laplacian_smooth(
    mesh: &TriMesh,
    weights: Weights,
    lambda: f64,
    iterations: usize,
) -> Vec<DVec3> {
    let mut smoother = Smoother::new(mesh, weights);
    let mut p = mesh.positions().to_vec();
    for _ in 0..iterations {
        smoother.pass(&mut p, lambda);
    }
    p
}

/// `iterations` Taubin λ|μ iterations (each a λ pass and a μ pass).
pub fn taubin_smooth(
    mesh: &TriMesh,
    weights: Weights,
    lambda: f64,
    mu: f64,
    iterations: usize,
) -> Vec<DVec3> {
    let mut smoother = Smoother::new(mesh, weights);
    let mut p = mesh.positions().to_vec();
    for _ in 0..iterations {
        smoother.taubin_iteration(&mut p, lambda, mu);
    }
    p
}

/// Taubin's transfer function of one iteration at frequency k: `(1 − λk)(1 − μk)`.
/// Laplacian smoothing is the case μ = 0.
pub fn transfer_function(lambda: f64, mu: f64, k: f64) -> f64 {
    (1.0 - lambda * k) * (1.0 - mu * k)
}

/// The pass-band frequency `k_PB = 1/λ + 1/μ`, where the transfer function is 1.
///
/// ```
/// // A common choice, λ = 0.33, μ = −0.34: k_PB = 3.0303 − 2.9412 = 0.0891.
/// let k = geolab::geometry::pass_band(0.33, -0.34);
/// assert!((k - 0.089_126_559_714_795).abs() < 1e-12);
/// assert!((geolab::geometry::transfer_function(0.33, -0.34, k) - 1.0).abs() < 1e-12);
/// ```
pub fn pass_band(lambda: f64, mu: f64) -> f64 {
    1.0 / lambda + 1.0 / mu
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;
    use nalgebra::DMatrix;

    /// Dense reference: P ← (I − s L) P with L from the sparse matrix, densified.
    fn dense_pass(l: &DMatrix<f64>, p: &DMatrix<f64>, s: f64) -> DMatrix<f64> {
        p - l * p * s
    }

    #[test]
    fn fast_passes_match_the_dense_matrix_form() {
        let mesh = procedural::bumpy();
        for weights in [Weights::Uniform, Weights::Cotangent] {
            let lap = Laplacian::new(&mesh, weights);
            let l = DMatrix::from(&lap.matrix());
            let n = mesh.vertex_count();
            let mut reference = DMatrix::from_fn(n, 3, |i, k| mesh.positions()[i][k]);
            for _ in 0..5 {
                reference = dense_pass(&l, &reference, 0.33);
                reference = dense_pass(&l, &reference, -0.34);
            }
            let fast = taubin_smooth(&mesh, weights, 0.33, -0.34, 5);
            let scale = reference.amax();
            for i in 0..n {
                for k in 0..3 {
                    let err = (fast[i][k] - reference[(i, k)]).abs();
                    assert!(err <= 1e-12 * scale, "{weights:?} vertex {i}: {err}");
                }
            }
        }
    }

    #[test]
    fn pass_band_is_where_the_transfer_is_one() {
        for (l, m) in [(0.33, -0.34), (0.29, -0.30), (0.08, -0.0815)] {
            let k = pass_band(l, m);
            assert!(k > 0.0);
            assert!((transfer_function(l, m, k) - 1.0).abs() < 1e-12);
            assert!(transfer_function(l, m, k / 2.0) > 1.0);
            assert!(transfer_function(l, m, 1.0) < 1.0);
        }
        assert!((transfer_function(0.5, 0.0, 2.0) - 0.0).abs() < 1e-15);
    }

    #[test]
    fn laplacian_smoothing_shrinks_a_sphere_and_taubin_does_not() {
        let mesh = procedural::icosphere(3);
        let v0 = crate::mesh::signed_volume(&mesh);
        let lap = laplacian_smooth(&mesh, Weights::Uniform, 0.5, 50);
        let tau = taubin_smooth(&mesh, Weights::Uniform, 0.33, -0.34, 50);
        let v_lap = crate::mesh::volume_of(&lap, mesh.faces());
        let v_tau = crate::mesh::volume_of(&tau, mesh.faces());
        assert!(v_lap < 0.5 * v0, "{v_lap} vs {v0}");
        assert!((v_tau / v0 - 1.0).abs() < 0.05, "{v_tau} vs {v0}");
    }
}
