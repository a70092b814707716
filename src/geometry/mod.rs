//! Discrete differential geometry on [`TriMesh`](crate::mesh::TriMesh): Laplacians,
//! differential coordinates and their inverse, smoothing (Laplacian, Taubin λ|μ, the
//! transfer function), the spectrum of L, and per-iteration measures.
//!
//! Convention: the umbrella Laplacian `Δp_i = Σ_j w_ij p_j / Σ_j w_ij − p_i` and
//! `L = I − D⁻¹W = −Δ`, so `δ = L·V` points from the neighbours' mean to the vertex and
//! smoothing is `p ← p − λ L p`.

mod differential;
mod error;
mod laplacian;
mod measures;
mod normals;
mod smoothing;
mod spectrum;

pub use differential::{
    Reconstruction, differential_coordinates, farthest_point_anchors, reconstruct,
};
pub use error::GeometryError;
pub use laplacian::{Laplacian, Weights, cotangent_weight_matrix};
pub use measures::{Measures, measures, principal_spreads, scatter, symmetric_eigen};
pub use normals::{NormalWeights, vertex_normals};
pub use smoothing::{Smoother, laplacian_smooth, pass_band, taubin_smooth, transfer_function};
pub use spectrum::{MAX_SPECTRUM_VERTICES, largest_frequency, symmetric_spectrum};
