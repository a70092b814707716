//! The generalized winding number [Jacobson et al. 2013]: the sum of the solid angles
//! of every triangle seen from the query, over 4π. It is 1 inside and 0 outside a closed
//! outward mesh, and degrades gracefully on meshes with holes; inside when w > ½. Exact
//! and O(F) per query.

use std::f64::consts::PI;

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::primitives::half_solid_angle_parts;

/// Exact generalized winding number of `mesh` at `p`.
pub(super) fn winding_number(mesh: &TriMesh, p: DVec3) -> f64 {
    let mut half_angles = AngleSum::ZERO;
    for f in 0..mesh.face_count() {
        let (y, x) = half_solid_angle_parts(p, mesh.triangle(f));
        half_angles.add(y, x);
    }
    half_angles.total() / (2.0 * PI)
}

/// A sum of many `atan2(y_k, x_k)` with a single `atan2`: the running product of the
/// complex numbers `x_k + i·y_k` carries the sum of their angles modulo 2π, and the
/// whole turns are counted as the product crosses the negative real axis. (An atan2
/// costs several times a complex product; the near field of the fast winding number
/// and the exact winding number each add up thousands of them.)
#[derive(Debug, Clone, Copy)]
pub(super) struct AngleSum {
    /// The running product, rescaled now and then (only its angle matters).
    x: f64,
    y: f64,
    turns: i64,
    steps: u32,
}

impl AngleSum {
    pub(super) const ZERO: Self = Self {
        x: 1.0,
        y: 0.0,
        turns: 0,
        steps: 0,
    };

    /// Adds `atan2(y, x)` (a zero pair, whose angle is undefined, adds 0).
    #[inline]
    pub(super) fn add(&mut self, y: f64, x: f64) {
        // Only the angle matters: scale to a magnitude of 1 to √2 so that the product
        // stays in range (dividing: a subnormal norm has no finite reciprocal).
        let norm = x.abs().max(y.abs());
        if !(norm > 0.0 && norm.is_finite()) {
            return;
        }
        let (x, y) = (x / norm, y / norm);
        let (zx, zy) = (self.x, self.y);
        let (nx, ny) = (zx * x - zy * y, zx * y + zy * x);
        // Angles in [0, π] (sign bit of y clear) or [−π, 0) (set), as atan2 reads ±0.
        let upper = !zy.is_sign_negative();
        if upper != y.is_sign_negative() {
            // Both in the same half: the sum may have left (−π, π]. Near the positive
            // real axis, the sum is near 0 unless both angles are beyond ±π/2; elsewhere
            // the half the product lands in tells.
            let wrapped = if nx > 0.0 {
                zx < 0.0 && x < 0.0
            } else {
                ny.is_sign_negative() == upper
            };
            if wrapped {
                self.turns += if upper { 1 } else { -1 };
            }
        }
        self.x = nx;
        self.y = ny;
        self.steps += 1;
        if self.steps.is_multiple_of(256) {
            // 1 ≤ |x + iy| ≤ √2 per factor: rescale long before it could overflow.
            let m = nx.abs() + ny.abs();
            self.x = nx / m;
            self.y = ny / m;
        }
    }

    /// The sum of the angles added.
    pub(super) fn total(&self) -> f64 {
        self.y.atan2(self.x) + std::f64::consts::TAU * self.turns as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_atan2_sums_many_angles() {
        // Angles all over (−π, π], including runs that wind many times either way, the
        // axes, and signed zeros.
        let mut seed = 11u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for bias in [-2.5, -0.3, 0.0, 0.3, 2.9] {
            let mut sum = AngleSum::ZERO;
            let mut expected = 0.0;
            for _ in 0..5000 {
                let angle: f64 = (bias + (next() - 0.5) * 2.0).clamp(1e-5 - PI, PI - 1e-5);
                let scale = 10f64.powf(next() * 8.0 - 4.0);
                let (y, x) = (angle.sin() * scale, angle.cos() * scale);
                sum.add(y, x);
                expected += y.atan2(x);
            }
            for (y, x) in [
                (0.0, 1.0),
                (1.0, 0.0),
                (-0.0, 2.0),
                (0.0, 0.0),
                (-1.0, -0.0),
            ] {
                sum.add(y, x);
                expected += if x == 0.0 && y == 0.0 {
                    0.0
                } else {
                    f64::atan2(y, x)
                };
            }
            assert!(
                (sum.total() - expected).abs() < 1e-9 * expected.abs().max(1.0),
                "bias {bias}: {} vs {expected}",
                sum.total()
            );
        }
    }
}
