//! The fast winding number [Barill et al. 2018]: far from a BVH node, its triangles'
//! solid angles are replaced by one dipole (area-weighted normal at the area-weighted
//! centre, first order); near nodes are summed exactly. The walk is the BVH's own
//! ([`Bvh::visit_wide`]) with the dipoles as its node test.

use std::f64::consts::PI;

use crate::math::{Aabb, DVec3};
use crate::primitives::half_solid_angle_parts;
use crate::spatial::{Bvh, NodeValues, WideValues};

use super::winding::AngleSum;

/// Accuracy parameter β of the fast winding number: a node is used as one dipole when
/// the query is farther than β times its radius.
pub const FAST_WINDING_BETA: f64 = 2.0;

/// A node's dipole.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Dipole {
    /// Σ area · unit normal of the node's triangles (= ½ Σ e1 × e2).
    normal: DVec3,
    /// Area-weighted centre.
    center: DVec3,
    /// (β · radius)², where the radius around `center` holds every corner of the node's
    /// triangles: beyond it, the node counts as one dipole.
    far2: f64,
}

impl Dipole {
    /// The dipole term `n · r / |r|³` at `p` when `p` is far (None when near).
    #[inline]
    fn far_term(&self, p: DVec3) -> Option<f64> {
        let r = self.center - p;
        let dist2 = r.length_squared();
        (dist2 > self.far2).then(|| self.normal.dot(r) / (dist2 * dist2.sqrt()))
    }
}

/// The sums a dipole is made of, bottom-up: Σ ½ e1 × e2, Σ area · centroid, Σ area.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    area_normal: DVec3,
    weighted_center: DVec3,
    area: f64,
    bounds: Option<Aabb>,
}

impl Moments {
    fn of_triangles(bounds: &Aabb, triangles: &[[DVec3; 3]]) -> Self {
        let mut m = Self {
            bounds: Some(*bounds),
            ..Self::default()
        };
        for t in triangles {
            let cross = (t[1] - t[0]).cross(t[2] - t[0]);
            let a = cross.length() * 0.5;
            m.area_normal += cross * 0.5;
            m.weighted_center += (t[0] + t[1] + t[2]) / 3.0 * a;
            m.area += a;
        }
        m
    }

    fn merged(bounds: &Aabb, l: &Self, r: &Self) -> Self {
        Self {
            area_normal: l.area_normal + r.area_normal,
            weighted_center: l.weighted_center + r.weighted_center,
            area: l.area + r.area,
            bounds: Some(*bounds),
        }
    }

    fn dipole(&self) -> Dipole {
        let b = self.bounds.unwrap_or(Aabb::EMPTY);
        let center = if self.area > 0.0 {
            self.weighted_center / self.area
        } else {
            b.center()
        };
        // The box's farthest corner from the centre bounds every triangle corner.
        // (A radius over the corners themselves is tighter, and about 7 % faster
        // near the surface, but with β = 2 it flips 34 more samples of the open
        // cube's plane in lesson B1 against the exact winding number.)
        let far = (center - b.min).abs().max((b.max - center).abs());
        Dipole {
            normal: self.area_normal,
            center,
            far2: FAST_WINDING_BETA * FAST_WINDING_BETA * far.length_squared(),
        }
    }
}

/// The dipoles of a four-wide node's children, structure of arrays (lane = slot), so
/// that the far test and the dipole term of four children are computed together.
/// Unused slots have `far2 = +∞` (never far) and are never opened by the walk.
#[derive(Debug, Clone, Copy)]
pub(super) struct Dipoles4 {
    normal: [[f64; 4]; 3],
    center: [[f64; 4]; 3],
    far2: [f64; 4],
}

impl Dipoles4 {
    fn new(children: [Option<&Dipole>; 4]) -> Self {
        let mut out = Self {
            normal: [[0.0; 4]; 3],
            center: [[0.0; 4]; 3],
            far2: [f64::INFINITY; 4],
        };
        for (k, d) in children.iter().enumerate() {
            let Some(d) = d else { continue };
            for axis in 0..3 {
                out.normal[axis][k] = d.normal[axis];
                out.center[axis][k] = d.center[axis];
            }
            out.far2[k] = d.far2;
        }
        out
    }

    /// For each slot: whether `p` is far from it, and then its dipole term
    /// `n · r / |r|³` (0 otherwise). Lane by lane, so that it compiles to packed
    /// instructions; the same arithmetic as the binary walk's, term for term.
    #[inline(always)]
    fn far_terms(&self, p: DVec3) -> ([bool; 4], f64) {
        let mut far = [false; 4];
        let mut terms = [0.0; 4];
        for k in 0..4 {
            let r = [
                self.center[0][k] - p.x,
                self.center[1][k] - p.y,
                self.center[2][k] - p.z,
            ];
            let dist2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let dot =
                self.normal[0][k] * r[0] + self.normal[1][k] * r[1] + self.normal[2][k] * r[2];
            let term = dot / (dist2 * dist2.sqrt());
            far[k] = dist2 > self.far2[k];
            terms[k] = if far[k] { term } else { 0.0 };
        }
        (far, (terms[0] + terms[1]) + (terms[2] + terms[3]))
    }
}

/// The dipoles of every node of one BVH, binary and four-wide.
#[derive(Debug, Clone)]
pub(super) struct FastWinding {
    dipoles: NodeValues<Dipole>,
    /// The dipoles again, four children side by side, along the BVH's four-wide copy
    /// (empty when the BVH has no wide copy).
    wide: WideValues<Dipoles4>,
}

impl FastWinding {
    /// Dipoles for every node of `bvh`, children before parents.
    pub(super) fn new(bvh: &Bvh) -> Self {
        let dipoles = bvh
            .fold_up(Moments::of_triangles, Moments::merged)
            .map(Moments::dipole);
        let wide = bvh.wide_values(&dipoles, Dipoles4::new);
        Self { dipoles, wide }
    }

    /// Whether the four-wide dipoles exist (the BVH has its wide copy).
    #[cfg(test)]
    pub(super) fn has_wide(&self) -> bool {
        !self.wide.is_empty()
    }

    /// Winding number at `p` by dipoles: far nodes as one dipole, near leaves exactly.
    pub(super) fn winding_number(&self, bvh: &Bvh, p: DVec3) -> f64 {
        let Some(root) = self.dipoles.root() else {
            return 0.0;
        };
        if let Some(term) = root.far_term(p) {
            return term / (4.0 * PI);
        }
        if self.wide.is_empty() {
            return self.winding_number_binary(bvh, p);
        }
        // Four children's far tests and dipole terms at once, half as many nodes to
        // walk as the binary tree. (A binary node that the wide copy collapsed away is
        // never used as a dipole itself: its children are, so the sum is never coarser
        // than the binary walk's.)
        let (mut half_angles, mut dipole) = (AngleSum::ZERO, 0.0);
        bvh.visit_wide(
            &self.wide,
            |node| {
                let (far, terms) = node.far_terms(p);
                dipole += terms;
                far.map(|f| !f)
            },
            |&t| {
                let (y, x) = half_solid_angle_parts(p, t);
                half_angles.add(y, x);
            },
        );
        half_angles.total() / (2.0 * PI) + dipole / (4.0 * PI)
    }

    /// The same sum over the binary tree (for meshes without the wide copy, and as the
    /// wide walk's reference in tests).
    pub(super) fn winding_number_binary(&self, bvh: &Bvh, p: DVec3) -> f64 {
        // Half solid angles of the near triangles, and dipole terms (divided by 4π
        // once at the end).
        let (mut half_angles, mut dipole) = (AngleSum::ZERO, 0.0);
        bvh.visit(
            &self.dipoles,
            |d| match d.far_term(p) {
                Some(term) => {
                    dipole += term;
                    false
                }
                None => true,
            },
            |&t| {
                let (y, x) = half_solid_angle_parts(p, t);
                half_angles.add(y, x);
            },
        );
        half_angles.total() / (2.0 * PI) + dipole / (4.0 * PI)
    }
}
