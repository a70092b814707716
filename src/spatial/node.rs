//! The node of the binary BVH ([`super::Bvh`]) and the box measure its build uses,
//! apart from the tree so that its four-wide copy ([`super::wide`]) builds from them
//! without depending on the tree's module.

use crate::math::{Aabb, DVec3};

/// One node: a box, and either two children or a run of triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct BvhNode {
    /// Box corners.
    pub(super) min: DVec3,
    /// Box corners.
    pub(super) max: DVec3,
    /// Leaf: first triangle (into the leaf-ordered arrays). Inner: right child index
    /// (the left child is the next node).
    pub(super) start_or_right: u32,
    /// Leaf: number of triangles (> 0). Inner: 0.
    pub(super) count: u32,
}

impl BvhNode {
    /// Whether the node is a leaf.
    pub(super) fn is_leaf(&self) -> bool {
        self.count > 0
    }

    /// Squared distance from `p` to the box (0 inside).
    #[inline]
    pub(super) fn distance_squared(&self, p: DVec3) -> f64 {
        let d = (self.min - p).max(p - self.max).max(DVec3::ZERO);
        d.length_squared()
    }
}

/// Surface area of a box (0 for the empty box).
pub(super) fn surface_area(b: &Aabb) -> f64 {
    if b.is_empty() {
        return 0.0;
    }
    let d = b.max - b.min;
    2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
}
