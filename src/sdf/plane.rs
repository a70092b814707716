//! What a plane of samples shows besides its colours: the zero level set by marching
//! squares, and the values as heights of a grid mesh (the lab's "heights" view). The
//! grid is `origin + (i/(nu−1))·u + (j/(nv−1))·v`, values row-major
//! (`values[j·nu + i]`), as [`super::plane_queries`] makes it.

use crate::math::DVec3;
use crate::mesh::{MeshError, TriMesh};

/// The grid point at fractional indices `(x, y)`.
fn grid_point(origin: DVec3, u: DVec3, v: DVec3, [nu, nv]: [usize; 2], x: f64, y: f64) -> DVec3 {
    origin + u * (x / (nu - 1) as f64) + v * (y / (nv - 1) as f64)
}

/// Marching squares: the segments of the zero level set of `values` over the grid,
/// each end linearly interpolated on a cell edge whose ends differ in sign (negative
/// against non-negative). A saddle cell (signs alternating around it) is split by its
/// centre value, the mean of its corners: the corners that share the centre's sign are
/// joined through the cell. Cells with a non-finite corner are skipped on that edge.
/// Needs `nu, nv ≥ 2` (no segment otherwise).
pub fn zero_contour(
    values: &[f64],
    resolution: [usize; 2],
    origin: DVec3,
    u: DVec3,
    v: DVec3,
) -> Vec<[DVec3; 2]> {
    let [nu, nv] = resolution;
    let mut segments = Vec::new();
    if nu < 2 || nv < 2 || values.len() < nu * nv {
        return segments;
    }
    let at = |i: usize, j: usize| values[j * nu + i];
    for j in 0..nv - 1 {
        for i in 0..nu - 1 {
            // Corners counter-clockwise; edge k runs from corner k to corner k + 1.
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let value = corners.map(|(a, b)| at(a, b));
            let mut crossing: [Option<DVec3>; 4] = [None; 4];
            for k in 0..4 {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                let (va, vb) = (value[k], value[(k + 1) % 4]);
                if (va < 0.0) != (vb < 0.0) && va.is_finite() && vb.is_finite() {
                    let t = va / (va - vb);
                    let x = a.0 as f64 + (b.0 as f64 - a.0 as f64) * t;
                    let y = a.1 as f64 + (b.1 as f64 - a.1 as f64) * t;
                    crossing[k] = Some(grid_point(origin, u, v, resolution, x, y));
                }
            }
            let found: Vec<(usize, DVec3)> = crossing
                .iter()
                .enumerate()
                .filter_map(|(k, c)| c.map(|c| (k, c)))
                .collect();
            match found.as_slice() {
                [(_, a), (_, b)] => segments.push([*a, *b]),
                [_, _, _, _] => {
                    // A saddle. Edges 0 and 1 meet at corner 1, edges 2 and 3 at
                    // corner 3: pairing them cuts corners 1 and 3 off, which joins
                    // corners 0 and 2 through the centre. Do that when the centre has
                    // corner 0's sign, else cut corners 0 and 2 off.
                    let centre = value.iter().sum::<f64>() / 4.0;
                    let c = |k: usize| found[k].1;
                    if (centre < 0.0) == (value[0] < 0.0) {
                        segments.push([c(0), c(1)]);
                        segments.push([c(2), c(3)]);
                    } else {
                        segments.push([c(3), c(0)]);
                        segments.push([c(1), c(2)]);
                    }
                }
                // Zero or one crossing (an edge skipped for a non-finite corner).
                _ => {}
            }
        }
    }
    segments
}

/// A grid mesh over the plane with each vertex moved along the plane's unit normal
/// `u × v / |u × v|` by its value (non-finite values stay on the plane): #V = nu·nv,
/// #F = 2·(nu−1)·(nv−1), vertex `j·nu + i` for sample (i, j).
pub fn heights_mesh(
    origin: DVec3,
    u: DVec3,
    v: DVec3,
    resolution: [usize; 2],
    values: &[f64],
) -> Result<TriMesh, MeshError> {
    let [nu, nv] = resolution;
    let normal = u.cross(v).normalize_or_zero();
    let positions = (0..nv)
        .flat_map(|j| (0..nu).map(move |i| (i, j)))
        .map(|(i, j)| {
            let h = values.get(j * nu + i).copied().unwrap_or(0.0);
            grid_point(origin, u, v, resolution, i as f64, j as f64)
                + normal * if h.is_finite() { h } else { 0.0 }
        })
        .collect();
    let mut faces = Vec::with_capacity(2 * nu.saturating_sub(1) * nv.saturating_sub(1));
    for j in 0..nv.saturating_sub(1) {
        for i in 0..nu.saturating_sub(1) {
            let a = (j * nu + i) as u32;
            let (b, c, d) = (a + 1, a + 1 + nu as u32, a + nu as u32);
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    TriMesh::new(positions, faces)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The signed distance of a circle of radius `r` about the origin, on a square
    /// grid over [−1, 1]² in the xy plane.
    fn circle_grid(r: f64, n: usize) -> (Vec<f64>, DVec3, DVec3, DVec3) {
        let (origin, u, v) = (DVec3::new(-1.0, -1.0, 0.0), 2.0 * DVec3::X, 2.0 * DVec3::Y);
        let values = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .map(|(i, j)| {
                let p = grid_point(origin, u, v, [n, n], i as f64, j as f64);
                p.length() - r
            })
            .collect();
        (values, origin, u, v)
    }

    #[test]
    fn the_zero_contour_of_a_circle_lies_on_it() {
        let r = 0.6;
        let (values, origin, u, v) = circle_grid(r, 120);
        let segments = zero_contour(&values, [120, 120], origin, u, v);
        assert!(segments.len() > 100, "{}", segments.len());
        for s in &segments {
            for p in s {
                assert!((p.length() - r).abs() < 1e-3, "{p} is off the circle");
            }
        }
        let length: f64 = segments.iter().map(|[a, b]| a.distance(*b)).sum();
        let expected = 2.0 * std::f64::consts::PI * r;
        assert!(
            (length - expected).abs() < 0.01 * expected,
            "{length} vs {expected}"
        );
    }

    #[test]
    fn saddle_cells_are_split_by_their_centre() {
        // One cell, corners counter-clockwise from (0, 0): + − + − (row-major values:
        // (0, 0), (1, 0), (0, 1), (1, 1)).
        let (origin, u, v) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        // Centre (mean) positive, like corner 0: corners 0 and 2 joined, so the two
        // segments cut off corners 1 (at (1, 0)) and 3 (at (0, 1)).
        let joined = zero_contour(&[1.0, -0.5, -0.5, 1.0], [2, 2], origin, u, v);
        assert_eq!(joined.len(), 2);
        let near = |s: &[DVec3; 2], corner: DVec3| s.iter().all(|p| p.distance(corner) < 0.5);
        assert!(joined.iter().any(|s| near(s, DVec3::X)), "{joined:?}");
        assert!(joined.iter().any(|s| near(s, DVec3::Y)), "{joined:?}");
        // Centre negative: corners 1 and 3 joined; the segments cut off 0 and 2.
        let cut = zero_contour(&[0.5, -1.0, -1.0, 0.5], [2, 2], origin, u, v);
        assert_eq!(cut.len(), 2);
        assert!(cut.iter().any(|s| near(s, DVec3::ZERO)), "{cut:?}");
        assert!(
            cut.iter().any(|s| near(s, DVec3::new(1.0, 1.0, 0.0))),
            "{cut:?}"
        );
        // Every end on an edge at the interpolated zero.
        for s in joined.iter().chain(&cut) {
            for p in s {
                let on_edge = [p.x, p.y].iter().any(|c| *c == 0.0 || *c == 1.0);
                assert!(on_edge, "{p}");
            }
        }
        // No crossing, no segment; a NaN corner drops its edges.
        assert!(zero_contour(&[1.0; 4], [2, 2], origin, u, v).is_empty());
        let with_nan = zero_contour(&[f64::NAN, -1.0, -1.0, 1.0], [2, 2], origin, u, v);
        assert_eq!(with_nan.len(), 1);
    }

    #[test]
    fn heights_lift_the_grid_along_the_normal() {
        let (origin, u, v) = (DVec3::ZERO, DVec3::X, DVec3::Z);
        // u × v = X × Z = −Y: heights go down.
        let mesh =
            heights_mesh(origin, u, v, [3, 2], &[0.0, 1.0, 2.0, f64::NAN, 0.5, -1.0]).unwrap();
        assert_eq!(mesh.vertex_count(), 6);
        assert_eq!(mesh.face_count(), 4);
        let p = mesh.positions();
        assert_eq!(p[1], DVec3::new(0.5, -1.0, 0.0));
        assert_eq!(p[3], DVec3::new(0.0, 0.0, 1.0), "NaN stays on the plane");
        assert_eq!(p[5], DVec3::new(1.0, 1.0, 1.0));
    }
}
