//! The measures a smoothing lesson tracks per iteration.

use crate::math::{Aabb, DVec3};
use crate::mesh::{area_of, centroid_of, volume_of};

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
}

/// The measures of `faces` over `positions` (#V).
pub fn measures(positions: &[DVec3], faces: &[[u32; 3]]) -> Measures {
    Measures {
        volume: volume_of(positions, faces),
        area: area_of(positions, faces),
        centroid: centroid_of(positions, faces),
        bbox_diagonal: Aabb::from_points(positions).diagonal(),
    }
}
