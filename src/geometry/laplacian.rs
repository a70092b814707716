//! Uniform and cotangent Laplacians, row-normalised, as one cached operator.
//!
//! Row i of `L = I − D⁻¹W`: `L_ii = 1`, `L_ij = −w_ij / Σ_k w_ik` for j in the one-ring.
//! Uniform: `w_ij = 1` (so `L = I − D⁻¹A`). Cotangent: `w_ij = (cot α_ij + cot β_ij) / 2`,
//! α and β the angles opposite edge ij (one of them on a boundary edge) [Pinkall &
//! Polthier 1993; Meyer et al. 2003; libigl `cotmatrix`], used row-normalised so both
//! weightings give differential coordinates of the same kind (a vector from the
//! weighted neighbour mean to the vertex).
//!
//! Every row sums to zero (`L·1 = 0`). A vertex with no neighbours has an all-zero row.
//! A cotangent row whose weights sum to ≤ 0 or to a non-finite value (obtuse fans,
//! degenerate triangles) falls back to uniform weights; [`Laplacian::fallback_rows`]
//! counts them.

use nalgebra_sparse::{CooMatrix, CsrMatrix};

use crate::math::DVec3;
use crate::mesh::{Topology, TriMesh};

crate::id_enum! {
    /// Which edge weights the Laplacian uses.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    pub enum Weights {
        /// `w_ij = 1`: the umbrella operator of the lab report.
        Uniform = "uniform",
        /// `w_ij = (cot α + cot β) / 2`: the discrete Laplace–Beltrami operator.
        Cotangent = "cotangent",
    }
}

/// A row-normalised Laplacian `L = I − D⁻¹W` (#V × #V), stored as the one-rings with
/// u32 indices so that applying it streams as little memory as possible.
#[derive(Debug, Clone)]
pub struct Laplacian {
    weights: Weights,
    /// Row offsets into `neighbors` (#V + 1).
    offsets: Vec<u32>,
    /// Column indices of the off-diagonal entries, sorted within each row.
    neighbors: Vec<u32>,
    /// Symmetric raw weights `w_ij` aligned with `neighbors` (cotangent only; uniform
    /// weights are all 1 and not stored).
    raw: Option<Vec<f64>>,
    /// Normalised weights `w_ij / Σ_k w_ik` aligned with `neighbors` (cotangent only;
    /// uniform rows use `inv_row_sum`).
    normalized: Option<Vec<f64>>,
    /// `1 / Σ_k w_ik` per row, 0 for a vertex with no neighbours (#V).
    inv_row_sum: Vec<f64>,
    fallback_rows: usize,
}

impl Laplacian {
    /// Builds the Laplacian of `mesh` with the given weights.
    pub fn new(mesh: &TriMesh, weights: Weights) -> Self {
        Self::from_topology(mesh, &Topology::new(mesh), weights)
    }

    /// Builds it from an already computed topology of the same mesh.
    pub fn from_topology(mesh: &TriMesh, topo: &Topology, weights: Weights) -> Self {
        let n = mesh.vertex_count();
        let offsets = topo.offsets.clone();
        let neighbors = topo.neighbors.clone();
        let degree_inverse = |i: usize| {
            let d = topo.degree(i);
            if d == 0 { 0.0 } else { 1.0 / d as f64 }
        };
        match weights {
            Weights::Uniform => Self {
                weights,
                offsets,
                neighbors,
                raw: None,
                normalized: None,
                inv_row_sum: (0..n).map(degree_inverse).collect(),
                fallback_rows: 0,
            },
            Weights::Cotangent => {
                let raw = cotangent_weights(mesh, topo);
                let mut normalized = raw.clone();
                let mut inv_row_sum = vec![0.0; n];
                let mut fallback_rows = 0;
                for i in 0..n {
                    let range = offsets[i] as usize..offsets[i + 1] as usize;
                    if range.is_empty() {
                        continue;
                    }
                    let sum: f64 = raw[range.clone()].iter().sum();
                    if sum > 0.0 && sum.is_finite() {
                        inv_row_sum[i] = 1.0 / sum;
                        for w in &mut normalized[range] {
                            *w /= sum;
                        }
                    } else {
                        fallback_rows += 1;
                        inv_row_sum[i] = degree_inverse(i);
                        normalized[range].fill(degree_inverse(i));
                    }
                }
                Self {
                    weights,
                    offsets,
                    neighbors,
                    raw: Some(raw),
                    normalized: Some(normalized),
                    inv_row_sum,
                    fallback_rows,
                }
            }
        }
    }

    /// The weighting.
    pub fn weights(&self) -> Weights {
        self.weights
    }

    /// Number of rows (#V).
    pub fn vertex_count(&self) -> usize {
        self.inv_row_sum.len()
    }

    /// Number of stored off-diagonal entries (2 · #E).
    pub fn off_diagonal_count(&self) -> usize {
        self.neighbors.len()
    }

    /// Cotangent rows that fell back to uniform weights (always 0 for uniform).
    pub fn fallback_rows(&self) -> usize {
        self.fallback_rows
    }

    /// The off-diagonal columns of row `i`.
    pub fn row_neighbors(&self, i: usize) -> &[u32] {
        &self.neighbors[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// The symmetric raw weights `w_ij` of row `i` (all 1 for uniform), and the row sum.
    pub fn raw_row(&self, i: usize) -> (Vec<f64>, f64) {
        let range = self.offsets[i] as usize..self.offsets[i + 1] as usize;
        match &self.raw {
            Some(raw) => {
                let row = raw[range].to_vec();
                let sum = row.iter().sum();
                (row, sum)
            }
            None => (vec![1.0; range.len()], range.len() as f64),
        }
    }

    /// The weighted neighbour mean `Σ_j w_ij p_j / Σ_j w_ij` of vertex `i` (the vertex
    /// itself when it has no neighbours).
    #[inline]
    pub fn neighbor_mean(&self, i: usize, positions: &[DVec3]) -> DVec3 {
        let (start, end) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
        if start == end {
            return positions[i];
        }
        let columns = &self.neighbors[start..end];
        match &self.normalized {
            None => {
                let sum = columns
                    .iter()
                    .fold(DVec3::ZERO, |s, &j| s + positions[j as usize]);
                sum * self.inv_row_sum[i]
            }
            Some(w) => columns
                .iter()
                .zip(&w[start..end])
                .fold(DVec3::ZERO, |s, (&j, &wij)| s + positions[j as usize] * wij),
        }
    }

    /// `δ_i = (L p)_i = p_i − neighbour mean`, for one vertex.
    #[inline]
    pub fn apply_row(&self, i: usize, positions: &[DVec3]) -> DVec3 {
        positions[i] - self.neighbor_mean(i, positions)
    }

    /// L as a sparse matrix (#V × #V, CSR, f64).
    pub fn matrix(&self) -> CsrMatrix<f64> {
        let n = self.vertex_count();
        let mut coo = CooMatrix::new(n, n);
        for i in 0..n {
            let (start, end) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
            if start == end {
                continue;
            }
            coo.push(i, i, 1.0);
            for k in start..end {
                let w = match &self.normalized {
                    None => self.inv_row_sum[i],
                    Some(w) => w[k],
                };
                coo.push(i, self.neighbors[k] as usize, -w);
            }
        }
        CsrMatrix::from(&coo)
    }
}

/// The cotangent of the angle between `a` and `b`; 0 when they are parallel (a
/// degenerate corner contributes nothing rather than infinity).
fn cotangent(a: DVec3, b: DVec3) -> f64 {
    let sine = a.cross(b).length();
    if sine > 0.0 { a.dot(b) / sine } else { 0.0 }
}

/// The raw cotangent weights aligned with `topo.neighbors`.
fn cotangent_weights(mesh: &TriMesh, topo: &Topology) -> Vec<f64> {
    let mut weights = vec![0.0; topo.neighbors.len()];
    let slot = |i: u32, j: u32| -> Option<usize> {
        let start = topo.offsets[i as usize] as usize;
        topo.neighbors(i as usize)
            .binary_search(&j)
            .ok()
            .map(|k| start + k)
    };
    let p = mesh.positions();
    for &[a, b, c] in mesh.faces() {
        // The corner at `o` faces the edge (u, v).
        for (o, u, v) in [(a, b, c), (b, c, a), (c, a, b)] {
            if u == v || o == u || o == v {
                continue;
            }
            let po = p[o as usize];
            let half_cot = 0.5 * cotangent(p[u as usize] - po, p[v as usize] - po);
            if let (Some(uv), Some(vu)) = (slot(u, v), slot(v, u)) {
                weights[uv] += half_cot;
                weights[vu] += half_cot;
            }
        }
    }
    weights
}

/// The symmetric cotangent weight matrix W (#V × #V, `W_ij = (cot α + cot β)/2`, zero
/// diagonal), for tests and for users who want the unnormalised operator.
pub fn cotangent_weight_matrix(mesh: &TriMesh) -> CsrMatrix<f64> {
    let topo = Topology::new(mesh);
    let w = cotangent_weights(mesh, &topo);
    let n = mesh.vertex_count();
    let mut coo = CooMatrix::new(n, n);
    for i in 0..n {
        let start = topo.offsets[i] as usize;
        for (k, &j) in topo.neighbors(i).iter().enumerate() {
            coo.push(i, j as usize, w[start + k]);
        }
    }
    CsrMatrix::from(&coo)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn rows_sum_to_zero_and_diagonal_is_one() {
        for weights in [Weights::Uniform, Weights::Cotangent] {
            let l = Laplacian::new(&procedural::bumpy(), weights).matrix();
            for (i, row) in l.row_iter().enumerate() {
                let sum: f64 = row.values().iter().sum();
                assert!(sum.abs() < 1e-12, "{weights:?} row {i} sums to {sum}");
                assert_eq!(l.get_entry(i, i).map(|e| e.into_value()), Some(1.0));
            }
        }
    }

    #[test]
    fn cotangent_weights_of_a_right_isoceles_pair() {
        // Unit square split along 0–2: the diagonal is opposite two right angles
        // (cot 90° = 0), each side is opposite a 45° angle (cot = 1) once, so w = 1/2.
        let m = TriMesh::new(
            vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let w = cotangent_weight_matrix(&m);
        let at = |i, j| w.get_entry(i, j).map_or(0.0, |e| e.into_value());
        assert!(at(0, 2).abs() < 1e-15);
        assert!((at(0, 1) - 0.5).abs() < 1e-15);
        assert!((at(1, 0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn planar_interior_vertex_has_zero_cotangent_delta() {
        // A flat fan: the cotangent Laplacian of a planar interior vertex is exactly 0
        // (linear precision), the uniform one is not unless the fan is regular.
        let mut positions = vec![DVec3::new(0.1, 0.05, 0.0)];
        let n = 7;
        for k in 0..n {
            let a = std::f64::consts::TAU * f64::from(k) / f64::from(n);
            let r = 1.0 + 0.3 * f64::from(k % 2);
            positions.push(DVec3::new(r * a.cos(), r * a.sin(), 0.0));
        }
        let faces = (0..n).map(|k| [0, 1 + k, 1 + (k + 1) % n]).collect();
        let m = TriMesh::new(positions, faces).unwrap();
        let cot = Laplacian::new(&m, Weights::Cotangent);
        assert!(cot.apply_row(0, m.positions()).length() < 1e-12);
        let uni = Laplacian::new(&m, Weights::Uniform);
        assert!(uni.apply_row(0, m.positions()).length() > 1e-3);
    }
}
