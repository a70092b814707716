//! Differential coordinates `δ = L·V` and their inverse: recovering V from δ and a few
//! anchor vertices by sparse least squares [Lipman, Sorkine et al., "Differential
//! coordinates for interactive mesh editing", 2004].

use std::collections::VecDeque;

use nalgebra::DMatrix;
use nalgebra_sparse::factorization::CscCholesky;
use nalgebra_sparse::{CooMatrix, CscMatrix, CsrMatrix};

use crate::math::DVec3;
use crate::mesh::TriMesh;

use super::{GeometryError, Laplacian};

/// `δ = L·V`: one differential coordinate per vertex (#V), computed as a sparse
/// matrix–dense matrix product with nalgebra-sparse.
pub fn differential_coordinates(laplacian: &Laplacian, positions: &[DVec3]) -> Vec<DVec3> {
    let l = laplacian.matrix();
    let v = DMatrix::from_fn(positions.len(), 3, |i, k| positions[i][k]);
    let delta = &l * &v;
    (0..positions.len())
        .map(|i| DVec3::new(delta[(i, 0)], delta[(i, 1)], delta[(i, 2)]))
        .collect()
}

/// The result of [`reconstruct`].
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// Recovered positions (#V).
    pub positions: Vec<DVec3>,
    /// The anchors actually used: the requested ones plus every vertex with no
    /// neighbours (its row of L is zero, so δ says nothing about it).
    pub anchors: Vec<usize>,
}

/// Recovers positions from differential coordinates `delta` (#V) and anchors:
/// minimises `‖L X − δ‖² + w² Σ_a ‖x_a − target_a‖²` through the normal equations
/// `(LᵀL + w² Σ e_a e_aᵀ) X = Lᵀδ + w² Σ e_a target_aᵀ`, solved by sparse Cholesky
/// after a reverse Cuthill–McKee ordering (which keeps the factor's fill small).
///
/// `targets` (#V) gives the anchor positions (only the anchored rows are read); `w`
/// is 1. With `delta = L·V` and `targets = V`, the result is V up to rounding. Each
/// connected component needs at least one anchor ([`farthest_point_anchors`] ensures
/// it), otherwise the system is singular and an error is returned.
pub fn reconstruct(
    laplacian: &Laplacian,
    delta: &[DVec3],
    targets: &[DVec3],
    anchors: &[usize],
) -> Result<Reconstruction, GeometryError> {
    let n = laplacian.vertex_count();
    if anchors.is_empty() {
        return Err(GeometryError::NoAnchors);
    }
    if delta.len() != n || targets.len() != n {
        return Err(GeometryError::LengthMismatch {
            vertices: n,
            delta: delta.len(),
            targets: targets.len(),
        });
    }
    if let Some(&index) = anchors.iter().find(|&&a| a >= n) {
        return Err(GeometryError::AnchorOutOfRange { index, vertices: n });
    }
    let mut anchored = vec![false; n];
    for &a in anchors {
        anchored[a] = true;
    }
    for (i, flag) in anchored.iter_mut().enumerate() {
        if laplacian.row_neighbors(i).is_empty() {
            *flag = true;
        }
    }
    let used: Vec<usize> = (0..n).filter(|&i| anchored[i]).collect();

    let l = laplacian.matrix();
    let lt = l.transpose();
    let mut normal: CsrMatrix<f64> = &lt * &l;
    let d = DMatrix::from_fn(n, 3, |i, k| delta[i][k]);
    let mut rhs = &lt * &d;
    for &a in &used {
        for k in 0..3 {
            rhs[(a, k)] += targets[a][k];
        }
    }
    // Add the anchor terms on the diagonal (present in LᵀL for every vertex with a
    // neighbour; isolated vertices get an explicit entry below).
    let mut isolated = Vec::new();
    for &a in &used {
        match normal.get_entry_mut(a, a) {
            Some(nalgebra_sparse::SparseEntryMut::NonZero(v)) => *v += 1.0,
            _ => isolated.push(a),
        }
    }
    if !isolated.is_empty() {
        let mut extra = CooMatrix::new(n, n);
        for a in isolated {
            extra.push(a, a, 1.0);
        }
        normal = &normal + &CsrMatrix::from(&extra);
    }

    let order = reverse_cuthill_mckee(&normal);
    let mut position_of = vec![0usize; n];
    for (new, &old) in order.iter().enumerate() {
        position_of[old] = new;
    }
    let mut permuted = CooMatrix::new(n, n);
    for (i, j, &v) in normal.triplet_iter() {
        permuted.push(position_of[i], position_of[j], v);
    }
    let permuted = CscMatrix::from(&permuted);
    let factor = CscCholesky::factor(&permuted)
        .map_err(|e| GeometryError::NotPositiveDefinite(e.to_string()))?;
    let b = DMatrix::from_fn(n, 3, |new, k| rhs[(order[new], k)]);
    let y = factor.solve(&b);
    let positions = (0..n)
        .map(|i| {
            let r = position_of[i];
            DVec3::new(y[(r, 0)], y[(r, 1)], y[(r, 2)])
        })
        .collect();
    Ok(Reconstruction {
        positions,
        anchors: used,
    })
}

/// Reverse Cuthill–McKee ordering of a symmetric sparsity pattern: breadth-first from
/// a low-degree vertex of each component, neighbours by increasing degree, reversed.
/// Returns `order[new] = old`.
fn reverse_cuthill_mckee(matrix: &CsrMatrix<f64>) -> Vec<usize> {
    let n = matrix.nrows();
    let (offsets, columns, _) = matrix.csr_data();
    let degree = |i: usize| offsets[i + 1] - offsets[i];
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&i| degree(i));
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut queue = VecDeque::new();
    let mut ring: Vec<usize> = Vec::new();
    for &start in &by_degree {
        if visited[start] {
            continue;
        }
        visited[start] = true;
        queue.push_back(start);
        while let Some(v) = queue.pop_front() {
            order.push(v);
            ring.clear();
            ring.extend(
                columns[offsets[v]..offsets[v + 1]]
                    .iter()
                    .copied()
                    .filter(|&u| !visited[u]),
            );
            ring.sort_by_key(|&u| degree(u));
            for &u in &ring {
                visited[u] = true;
                queue.push_back(u);
            }
        }
    }
    order.reverse();
    order
}

/// `count` anchor vertices spread over the surface: one per connected component
/// first (its lowest-numbered vertex), then farthest-point sampling by Euclidean
/// distance, so every component is pinned. Unreferenced vertices are skipped.
/// Deterministic. Returns more than `count` when the mesh has more components, fewer
/// when it has fewer distinct vertex positions.
pub fn farthest_point_anchors(mesh: &TriMesh, count: usize) -> Vec<usize> {
    let n = mesh.vertex_count();
    let topo = crate::mesh::Topology::new(mesh);
    let mut component = vec![usize::MAX; n];
    let mut anchors = Vec::new();
    for start in 0..n {
        if component[start] != usize::MAX || topo.degree(start) == 0 {
            continue;
        }
        let id = anchors.len();
        anchors.push(start);
        component[start] = id;
        let mut stack = vec![start];
        while let Some(v) = stack.pop() {
            for &u in topo.neighbors(v) {
                if component[u as usize] == usize::MAX {
                    component[u as usize] = id;
                    stack.push(u as usize);
                }
            }
        }
    }
    let p = mesh.positions();
    let mut distance: Vec<f64> = (0..n)
        .map(|i| {
            if topo.degree(i) == 0 {
                f64::NEG_INFINITY
            } else {
                anchors
                    .iter()
                    .map(|&a| p[i].distance_squared(p[a]))
                    .fold(f64::INFINITY, f64::min)
            }
        })
        .collect();
    while anchors.len() < count {
        let Some((far, &d)) = distance
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
        else {
            break;
        };
        if d <= 0.0 {
            break;
        }
        anchors.push(far);
        for (i, di) in distance.iter_mut().enumerate() {
            *di = di.min(p[i].distance_squared(p[far]));
        }
    }
    anchors
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Weights;
    use crate::mesh::procedural;

    #[test]
    fn delta_matches_a_dense_reference() {
        let mesh = procedural::bumpy();
        let lap = Laplacian::new(&mesh, Weights::Uniform);
        let delta = differential_coordinates(&lap, mesh.positions());
        let topo = crate::mesh::Topology::new(&mesh);
        for (i, d) in delta.iter().enumerate() {
            let ring = topo.neighbors(i);
            let mean = ring
                .iter()
                .map(|&j| mesh.positions()[j as usize])
                .sum::<DVec3>()
                / ring.len() as f64;
            assert!((*d - (mesh.positions()[i] - mean)).length() < 1e-14);
        }
    }

    #[test]
    fn reconstruction_recovers_the_mesh() {
        let mesh = procedural::bumpy();
        for weights in [Weights::Uniform, Weights::Cotangent] {
            let lap = Laplacian::new(&mesh, weights);
            let delta = differential_coordinates(&lap, mesh.positions());
            let anchors = farthest_point_anchors(&mesh, 5);
            assert_eq!(anchors.len(), 5);
            let rec = reconstruct(&lap, &delta, mesh.positions(), &anchors).unwrap();
            let err = rec
                .positions
                .iter()
                .zip(mesh.positions())
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f64::max);
            assert!(err < 1e-8, "{weights:?}: {err}");
        }
    }

    #[test]
    fn a_moved_anchor_deforms_smoothly() {
        // Move one of two anchors: the least-squares solution keeps δ almost exactly,
        // so the surface follows the moved anchor and the far side stays put.
        let mesh = procedural::icosphere(3);
        let lap = Laplacian::new(&mesh, Weights::Uniform);
        let delta = differential_coordinates(&lap, mesh.positions());
        let anchors = farthest_point_anchors(&mesh, 2);
        let mut targets = mesh.positions().to_vec();
        let shift = DVec3::splat(0.3);
        targets[anchors[1]] += shift;
        let rec = reconstruct(&lap, &delta, &targets, &anchors).unwrap();
        let moved = |i: usize| rec.positions[i].distance(mesh.positions()[i]);
        let full = shift.length();
        // Measured: the anchor goes 99 % of the way, its neighbours follow, the far
        // anchor moves by 1 % of the shift: δ is kept, the surface deforms smoothly.
        assert!(moved(anchors[1]) > 0.9 * full && moved(anchors[1]) <= full);
        let near = lap.row_neighbors(anchors[1])[0] as usize;
        assert!(moved(near) > 0.8 * moved(anchors[1]));
        assert!(moved(anchors[0]) < 0.05 * full, "{}", moved(anchors[0]));
    }

    #[test]
    fn bad_anchors_are_errors() {
        let mesh = procedural::cube();
        let lap = Laplacian::new(&mesh, Weights::Uniform);
        let delta = differential_coordinates(&lap, mesh.positions());
        assert!(matches!(
            reconstruct(&lap, &delta, mesh.positions(), &[]),
            Err(GeometryError::NoAnchors)
        ));
        assert!(matches!(
            reconstruct(&lap, &delta, mesh.positions(), &[99]),
            Err(GeometryError::AnchorOutOfRange { index: 99, .. })
        ));
    }

    #[test]
    fn rcm_is_a_permutation_that_narrows_the_band() {
        // Shuffle the torus's vertices so its natural order is lost, then check that
        // RCM gives a permutation with a much smaller bandwidth.
        let torus = procedural::torus();
        let n = torus.vertex_count();
        let shuffle: Vec<u32> = (0..n as u64)
            .map(|i| ((i * 7919) % n as u64) as u32)
            .collect();
        let faces: Vec<[u32; 3]> = torus
            .faces()
            .iter()
            .map(|f| f.map(|v| shuffle[v as usize]))
            .collect();
        let mut positions = vec![DVec3::ZERO; n];
        for (old, &new) in shuffle.iter().enumerate() {
            positions[new as usize] = torus.positions()[old];
        }
        let mesh = TriMesh::new(positions, faces).unwrap();
        let m = Laplacian::new(&mesh, Weights::Uniform).matrix();
        let order = reverse_cuthill_mckee(&m);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().enumerate().all(|(i, &o)| i == o));
        let mut position_of = vec![0; n];
        for (new, &old) in order.iter().enumerate() {
            position_of[old] = new;
        }
        let bandwidth = |pos: &dyn Fn(usize) -> usize| {
            m.triplet_iter()
                .map(|(i, j, _)| pos(i).abs_diff(pos(j)))
                .max()
                .unwrap_or(0)
        };
        let before = bandwidth(&|i| i);
        let after = bandwidth(&|i| position_of[i]);
        assert!(after * 4 < before, "bandwidth {before} → {after}");
    }
}
