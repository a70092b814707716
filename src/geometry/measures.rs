//! The measures a smoothing lesson tracks per iteration.

use crate::math::{Aabb, DVec3};
use crate::mesh::face_area;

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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{area_of, centroid_of, procedural, volume_of};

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
