//! A four-wide copy of the binary [`Bvh`](super::Bvh) for closest-triangle queries: each
//! node holds its four children's boxes side by side in `f32` (structure of arrays), so
//! one visit measures four boxes with a handful of SIMD instructions, and each leaf holds
//! its triangles' own boxes the same way, so most triangles are rejected before the exact
//! (f64) point–triangle test.
//!
//! The `f32` boxes are *conservative*: every box is grown by a pad and rounded outward,
//! and the computed squared distances are shrunk by a relative margin before they are
//! compared with the best squared distance so far. A box is therefore only skipped when
//! its true distance is at least the best distance, and the distance found is the same,
//! to the bit, as the binary tree's (the test `the_wide_tree_gives_the_binary_trees_answers`
//! in `bvh.rs` checks it, also for a mesh 1e7 from the origin). Queries or meshes with
//! coordinates beyond [`F32_SAFE`] (where `f32` could overflow) take the binary tree
//! instead.
//!
//! [`WideSlot`] shows the four-wide topology to other sums over the hierarchy: the fast
//! winding number walks it too.

use crate::math::{Aabb, DVec3};
use crate::sdf::{ClosestPoint, closest_point_regular, closest_point_triangle, is_degenerate};

use super::bvh::{BvhNode, surface_area};

/// Coordinates (of the mesh and of a query) up to this magnitude keep every squared
/// distance below `f32::MAX`; beyond it the `f64` binary tree answers.
pub(crate) const F32_SAFE: f64 = 1e18;

/// Relative margin that covers the rounding of the `f32` distance computation (a few
/// units of 2⁻²⁴), with room to spare.
const SHRINK: f64 = 1.0 - 1.0 / 262_144.0;

/// Marks a child slot that is a leaf (the rest of the value is the leaf's index).
const LEAF_BIT: u32 = 1 << 31;
/// An unused child slot.
const EMPTY: u32 = u32::MAX;

/// Four boxes, structure of arrays: `min[axis][slot]`, `max[axis][slot]`. Unused slots
/// are empty boxes (min = +∞, max = −∞), whose distance is +∞.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Boxes4 {
    min: [[f32; 4]; 3],
    max: [[f32; 4]; 3],
}

impl Boxes4 {
    const EMPTY: Self = Self {
        min: [[f32::INFINITY; 4]; 3],
        max: [[f32::NEG_INFINITY; 4]; 3],
    };

    /// Sets slot `k` to the box `[min, max]` grown by `pad` and rounded outward to f32.
    fn set(&mut self, k: usize, min: DVec3, max: DVec3, pad: f64) {
        for axis in 0..3 {
            self.min[axis][k] = round_down(min[axis] - pad);
            self.max[axis][k] = round_up(max[axis] + pad);
        }
    }

    /// Squared distances from `p` to the four boxes, in f32 (0 inside, +∞ for unused
    /// slots). Written lane by lane with plain comparisons so that it compiles to
    /// packed `maxps` / `mulps`.
    #[inline(always)]
    #[expect(
        clippy::needless_range_loop,
        reason = "indexing by lane is what lets the loop compile to packed instructions"
    )]
    fn distances_squared(&self, p: [f32; 3]) -> [f32; 4] {
        let mut d2 = [0.0f32; 4];
        for axis in 0..3 {
            for k in 0..4 {
                let below = self.min[axis][k] - p[axis];
                let above = p[axis] - self.max[axis][k];
                let gap = max0(if below > above { below } else { above });
                d2[k] += gap * gap;
            }
        }
        d2
    }
}

#[inline(always)]
fn max0(x: f32) -> f32 {
    if x > 0.0 { x } else { 0.0 }
}

/// The largest f32 not above `x`.
fn round_down(x: f64) -> f32 {
    let v = x as f32;
    if f64::from(v) > x { v.next_down() } else { v }
}

/// The smallest f32 not below `x`.
fn round_up(x: f64) -> f32 {
    let v = x as f32;
    if f64::from(v) < x { v.next_up() } else { v }
}

/// An inner node: up to four children (inner nodes, leaves, or [`EMPTY`]).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node4 {
    boxes: Boxes4,
    child: [u32; 4],
    /// The binary node each slot stands for (`EMPTY` for unused slots).
    binary: [u32; 4],
}

/// One child slot of a node of the four-wide tree, seen from outside (see
/// [`Bvh::wide_slots`](super::Bvh::wide_slots)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WideSlot {
    /// Unused.
    Empty,
    /// Another wide node (by index) that stands for binary node `binary`.
    Node {
        /// Index of the wide node.
        wide: u32,
        /// The binary node it stands for.
        binary: u32,
    },
    /// A run of leaf-ordered triangles, binary node `binary`'s.
    Triangles {
        /// First leaf-ordered triangle.
        first: u32,
        /// How many (1 to 4).
        count: u32,
        /// The binary node they are the triangles of.
        binary: u32,
    },
}

/// A leaf: up to four consecutive leaf-ordered triangles and their own boxes.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Leaf4 {
    boxes: Boxes4,
    first: u32,
    count: u32,
    /// Bit k: triangle k is degenerate (takes the careful point–triangle path).
    degenerate: u32,
}

/// The four-wide tree. Triangles are those of the binary tree, in its leaf order.
#[derive(Debug, Clone, Default)]
pub(crate) struct WideBvh {
    nodes: Vec<Node4>,
    leaves: Vec<Leaf4>,
    /// The stack depth a query can need: 3 per level, plus the root.
    max_stack: usize,
}

/// Surface area of a binary node's box (to pick which child to open when collapsing).
fn area(n: &BvhNode) -> f64 {
    surface_area(&Aabb {
        min: n.min,
        max: n.max,
    })
}

impl WideBvh {
    /// Collapses the binary tree `nodes` (root first, left child next to its parent)
    /// over the leaf-ordered `triangles`. `pad` grows every box (see the module docs).
    pub(crate) fn new(nodes: &[BvhNode], triangles: &[[DVec3; 3]], pad: f64) -> Self {
        let mut wide = Self::default();
        if nodes.is_empty() {
            return wide;
        }
        let depth = wide.collapse(nodes, triangles, 0, pad);
        wide.max_stack = 3 * depth + 1;
        wide
    }

    /// Number of wide nodes (0 when not built); node 0 stands for the binary root's
    /// children.
    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The four child slots of wide node `i`.
    pub(crate) fn slots(&self, i: usize) -> [WideSlot; 4] {
        let node = &self.nodes[i];
        std::array::from_fn(|k| {
            let (child, binary) = (node.child[k], node.binary[k]);
            if child == EMPTY {
                WideSlot::Empty
            } else if child & LEAF_BIT != 0 {
                let leaf = &self.leaves[(child & !LEAF_BIT) as usize];
                WideSlot::Triangles {
                    first: leaf.first,
                    count: leaf.count,
                    binary,
                }
            } else {
                WideSlot::Node {
                    wide: child,
                    binary,
                }
            }
        })
    }

    /// Whether the tree has been built (it is left empty for meshes beyond `f32`).
    pub(crate) fn is_built(&self) -> bool {
        !self.nodes.is_empty()
    }

    /// Adds the wide node for binary node `index` and its subtree; returns the
    /// subtree's depth in wide nodes.
    fn collapse(
        &mut self,
        nodes: &[BvhNode],
        triangles: &[[DVec3; 3]],
        index: usize,
        pad: f64,
    ) -> usize {
        // Open the largest inner child until there are four children (a binary leaf
        // at the root stays a single child).
        let mut children: Vec<usize> = vec![index];
        while children.len() < 4 {
            let Some(open) = children
                .iter()
                .enumerate()
                .filter(|(_, c)| !nodes[**c].is_leaf())
                .max_by(|a, b| area(&nodes[*a.1]).total_cmp(&area(&nodes[*b.1])))
                .map(|(i, _)| i)
            else {
                break;
            };
            let c = children.swap_remove(open);
            children.push(c + 1);
            children.push(nodes[c].start_or_right as usize);
        }
        let me = self.nodes.len();
        self.nodes.push(Node4 {
            boxes: Boxes4::EMPTY,
            child: [EMPTY; 4],
            binary: [EMPTY; 4],
        });
        let mut depth = 0;
        for (k, &c) in children.iter().enumerate() {
            let node = &nodes[c];
            let slot = if node.is_leaf() {
                let first = node.start_or_right as usize;
                let mut boxes = Boxes4::EMPTY;
                let mut degenerate = 0;
                for (j, t) in triangles[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    boxes.set(j, t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]), pad);
                    degenerate |= u32::from(is_degenerate(*t)) << j;
                }
                self.leaves.push(Leaf4 {
                    boxes,
                    first: node.start_or_right,
                    count: node.count,
                    degenerate,
                });
                (self.leaves.len() - 1) as u32 | LEAF_BIT
            } else {
                let child = self.nodes.len() as u32;
                depth = depth.max(self.collapse(nodes, triangles, c, pad));
                child
            };
            let wide = &mut self.nodes[me];
            wide.boxes.set(k, node.min, node.max, pad);
            wide.child[k] = slot;
            wide.binary[k] = c as u32;
        }
        depth + 1
    }

    /// The closest leaf-ordered triangle to `p`, starting from the bound `best`
    /// (leaf index, closest point) when given. Same answer as the binary tree's.
    /// Returns `(leaf index, closest point)`; `None` only for an empty tree.
    ///
    /// The stack holds `(f32 squared distance bits << 32) | entry`: positive floats
    /// order like their bits, so children sort as plain integers, without branches.
    pub(crate) fn closest(
        &self,
        triangles: &[[DVec3; 3]],
        p: DVec3,
        mut best: Option<(u32, ClosestPoint)>,
        stack: &mut Vec<u64>,
    ) -> Option<(u32, ClosestPoint)> {
        if self.nodes.is_empty() {
            return best;
        }
        let q = [p.x as f32, p.y as f32, p.z as f32];
        let mut best2 = best.map_or(f64::INFINITY, |b| b.1.distance_squared);
        let mut limit = open_below(best2);
        if stack.len() < self.max_stack + 4 {
            stack.resize(self.max_stack + 4, 0);
        }
        // `key` is the entry being visited: the nearest open child of the last inner
        // node goes straight on (no trip through the stack), the rest wait there.
        let mut key = 0u64;
        let mut top = 0;
        loop {
            let entry = key as u32;
            if entry & LEAF_BIT != 0 {
                let leaf = &self.leaves[(entry & !LEAF_BIT) as usize];
                let d = leaf.boxes.distances_squared(q);
                for (k, &dk) in d.iter().enumerate().take(leaf.count as usize) {
                    if dk < limit {
                        let i = leaf.first + k as u32;
                        let t = triangles[i as usize];
                        let c = if leaf.degenerate & (1 << k) == 0 {
                            closest_point_regular(p, t)
                        } else {
                            closest_point_triangle(p, t)
                        };
                        if c.distance_squared < best2 {
                            best2 = c.distance_squared;
                            limit = open_below(best2);
                            best = Some((i, c));
                        }
                    }
                }
            } else {
                let node = &self.nodes[entry as usize];
                let d = node.boxes.distances_squared(q);
                // Children worth opening get their key, the others 0 (which sorts
                // last: no real child is entry 0, the root).
                let mut keys = [0u64; 4];
                let mut open = 0;
                for k in 0..4 {
                    let is_open = d[k] < limit;
                    open += usize::from(is_open);
                    let key = (u64::from(d[k].to_bits()) << 32) | u64::from(node.child[k]);
                    keys[k] = if is_open { key } else { 0 };
                }
                // Largest first: the nearest child is the last open one.
                sort4(&mut keys);
                if open > 0 {
                    stack[top..top + 4].copy_from_slice(&keys);
                    top += open - 1;
                    key = keys[open - 1];
                    continue;
                }
            }
            // Next: the nearest waiting entry that may still hold something closer.
            loop {
                if top == 0 {
                    return best;
                }
                top -= 1;
                key = stack[top];
                if f32::from_bits((key >> 32) as u32) < limit {
                    break;
                }
            }
        }
    }
}

/// Sorts four keys, largest first, without branches (a sorting network).
#[inline(always)]
fn sort4(keys: &mut [u64; 4]) {
    for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
        let (x, y) = (keys[a], keys[b]);
        keys[a] = x.max(y);
        keys[b] = x.min(y);
    }
}

/// The f32 threshold below which a computed squared box distance may hide something
/// closer than `best2`: `best2 / SHRINK`, rounded up (opening too much is safe).
#[inline]
fn open_below(best2: f64) -> f32 {
    round_up(best2 / SHRINK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_outward() {
        for x in [0.1, -0.1, 1e-30, -3.3e17, 7.0, 0.0] {
            assert!(f64::from(round_down(x)) <= x);
            assert!(f64::from(round_up(x)) >= x);
        }
    }

    #[test]
    fn empty_slots_are_infinitely_far() {
        let mut b = Boxes4::EMPTY;
        b.set(1, DVec3::ZERO, DVec3::ONE, 0.0);
        let d = b.distances_squared([2.0, 0.5, 0.5]);
        assert_eq!(d[1], 1.0);
        assert!(d[0].is_infinite() && d[2].is_infinite() && d[3].is_infinite());
        assert_eq!(b.distances_squared([0.5, 0.5, 0.5])[1], 0.0);
    }
}
