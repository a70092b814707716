//! How good a trained field is: its errors against the exact signed distance (BVH +
//! pseudonormal) on validation sets, in mesh units.

use crate::mesh::TriMesh;
use crate::sdf::{SdfMethod, Sign, box_queries, near_surface_queries, signed_distance};

use super::NeuralError;
use super::model::Siren;

/// The validation band: points within ± this fraction of the bounding-box diagonal
/// about the surface (`mae_near`).
pub const NEAR_BAND: f64 = 0.02;

/// Errors of a field against the exact one (distances in mesh units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validation {
    /// Mean |f − d| on the near-surface set.
    pub mae_near: f64,
    /// Mean |f − d| on the set uniform in the box grown by 10 %.
    pub mae_box: f64,
    /// The largest |f − d| on either set.
    pub max_error: f64,
    /// The fraction of the box set where f and d have different signs.
    pub sign_error_rate: f64,
    /// The fraction of the box set inside the solid (d < 0).
    pub inside_rate: f64,
    /// Of the box set's points inside the solid, the fraction the network puts
    /// outside (f ≥ 0); NaN when none is inside.
    pub inside_sign_error_rate: f64,
    /// Mean | |∇f| − 1 | on the box set (0 for a true distance field).
    pub eikonal_residual: f64,
    /// The bounding box's diagonal, to read the errors against.
    pub diagonal: f64,
    /// Points in each set.
    pub points: usize,
}

/// Errors of `model` on `n` near-surface and `n` box points of `mesh` (seeded).
pub fn validate(
    model: &Siren,
    mesh: &TriMesh,
    n: usize,
    seed: u64,
) -> Result<Validation, NeuralError> {
    let near = near_surface_queries(mesh, n, NEAR_BAND, seed ^ 0x7661_6c31);
    let in_box = box_queries(&mesh.bounding_box(), n, seed ^ 0x7661_6c32);
    let exact = |q| -> Vec<f64> {
        signed_distance(mesh, q, SdfMethod::Bvh, Sign::Pseudonormal)
            .0
            .into_iter()
            .map(|s| s.sdf)
            .collect()
    };
    let (exact_near, exact_box) = (exact(&near), exact(&in_box));
    let net_near = model.try_distances(&near)?;
    let net_box = model.distances_and_gradients(&in_box)?;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let err_near: Vec<f64> = net_near
        .iter()
        .zip(&exact_near)
        .map(|(a, b)| (a - b).abs())
        .collect();
    let err_box: Vec<f64> = net_box
        .iter()
        .zip(&exact_box)
        .map(|((a, _), b)| (a - b).abs())
        .collect();
    let sign_errors = net_box
        .iter()
        .zip(&exact_box)
        .filter(|((a, _), b)| (*a < 0.0) != (**b < 0.0))
        .count();
    let inside = exact_box.iter().filter(|d| **d < 0.0).count();
    let inside_errors = net_box
        .iter()
        .zip(&exact_box)
        .filter(|((a, _), b)| **b < 0.0 && *a >= 0.0)
        .count();
    let eikonal: Vec<f64> = net_box
        .iter()
        .map(|(_, g)| (g.length() - 1.0).abs())
        .collect();
    Ok(Validation {
        mae_near: mean(&err_near),
        mae_box: mean(&err_box),
        max_error: err_near.iter().chain(&err_box).copied().fold(0.0, f64::max),
        sign_error_rate: sign_errors as f64 / n.max(1) as f64,
        inside_rate: inside as f64 / n.max(1) as f64,
        inside_sign_error_rate: if inside > 0 {
            inside_errors as f64 / inside as f64
        } else {
            f64::NAN
        },
        eikonal_residual: mean(&eikonal),
        diagonal: mesh.bounding_box().diagonal(),
        points: n,
    })
}
