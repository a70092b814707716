//! The distance-field interface: anything that answers signed distances (negative
//! inside, in mesh units) for a batch of points. The exact engine of this module is one
//! ([`ExactField`]); a trained network, from a layer above, is another. Lessons and
//! commands that compare fields take `&dyn DistanceField`.

use crate::math::DVec3;
use crate::mesh::TriMesh;

use super::{SdfMethod, Sign, signed_distance};

/// A signed distance field over 3D points.
pub trait DistanceField: Send + Sync {
    /// A short name for tables and CSV columns (`bvh+pseudonormal`).
    fn name(&self) -> String;
    /// The signed distance at each of `queries` (#Q values, in query order).
    fn distances(&self, queries: &[DVec3]) -> Vec<f64>;
}

/// The exact engine on one mesh with one method and sign (builds its trees per call).
#[derive(Debug, Clone, Copy)]
pub struct ExactField<'a> {
    /// The mesh.
    pub mesh: &'a TriMesh,
    /// How the unsigned distance is found.
    pub method: SdfMethod,
    /// How the sign is decided.
    pub sign: Sign,
}

impl DistanceField for ExactField<'_> {
    fn name(&self) -> String {
        format!("{}+{}", self.method.id(), self.sign.id())
    }

    fn distances(&self, queries: &[DVec3]) -> Vec<f64> {
        signed_distance(self.mesh, queries, self.method, self.sign)
            .0
            .into_iter()
            .map(|s| s.sdf)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_field_of_the_cube() {
        let cube = crate::mesh::procedural::cube();
        let field: &dyn DistanceField = &ExactField {
            mesh: &cube,
            method: SdfMethod::Bvh,
            sign: Sign::Pseudonormal,
        };
        assert_eq!(field.name(), "bvh+pseudonormal");
        let d = field.distances(&[DVec3::ZERO, DVec3::new(3.0, 0.0, 0.0)]);
        assert_eq!(d, vec![-1.0, 2.0]);
    }
}
