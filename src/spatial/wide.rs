//! A four-wide copy of the binary [`Bvh`](super::Bvh) for closest-triangle queries: each
//! node holds its four children's boxes side by side in `f32` (structure of arrays), so
//! one visit measures four boxes with a handful of SIMD instructions, and each leaf holds
//! its triangles in `f32` the same way ([`Tri4`]), so one pass gives a near-exact
//! distance to all four and most triangles are rejected before the exact (f64)
//! point–triangle test.
//!
//! Both `f32` tests are *conservative*. Every box is grown by a pad and rounded outward,
//! and the computed squared distances are shrunk by a relative margin before they are
//! compared with the best squared distance so far: a box is only skipped when its true
//! distance is at least the best distance. A triangle is only skipped when its `f32`
//! distance exceeds the best by a slack (2⁻¹⁸ of the largest coordinate, and 2⁻¹⁶ of
//! the distance); the tests check that half of it covers the `f32` error on random,
//! sliver and needle triangles from 1e-3 to 1e6 in size. So the
//! distance found is the same, to the bit, as the binary tree's (the test
//! `the_wide_tree_gives_the_binary_trees_answers` in `bvh.rs` checks it, also for a mesh
//! 1e7 from the origin). Queries or meshes with coordinates beyond [`F32_SAFE`] (where
//! `f32` could overflow) take the binary tree instead.
//!
//! [`WideSlot`] shows the four-wide topology to other sums over the hierarchy: the fast
//! winding number walks it too.

use crate::math::{Aabb, DVec3};
use crate::primitives::{
    ClosestPoint, closest_point_regular, closest_point_triangle, is_degenerate,
};

use super::node::{BvhNode, surface_area};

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
/// [`Bvh::wide_values`](super::Bvh::wide_values)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum WideSlot {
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

/// A leaf: up to four consecutive leaf-ordered triangles (their f32 copy is the
/// [`Tri4`] of the same index).
#[derive(Debug, Clone, Copy)]
struct Leaf4 {
    first: u32,
    count: u32,
    /// Bit k: triangle k is [thin](crate::primitives::is_thin) (takes the careful
    /// point–triangle path).
    careful: u32,
    /// Bit k: triangle k is not in the leaf's [`Tri4`] (degenerate, or out of f32's
    /// comfortable range) and always takes the exact test.
    exact_only: u32,
}

/// A leaf's triangles in `f32`, structure of arrays, for a cheap near-exact distance
/// of all four at once ([`Tri4::distances_squared`]) that spares most exact tests.
/// Lane `k` holds corner `a` (the triangle's largest angle: corners are relabelled),
/// edges `e[0] = b − a`, `e[1] = c − b`, `e[2] = a − c`,
/// `inv[i] = 1 / |e[i]|²`, the unit normal `n`, and the dual vectors `u` that give the
/// barycentric coordinates `(v, w) = (u[0]·(p − a), u[1]·(p − a))` of p's projection
/// (p' = a + v·(b − a) + w·(c − a)). Unused lanes and lanes marked in
/// [`Leaf4::exact_only`] hold zeros (their results are never read).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Tri4 {
    a: [[f32; 4]; 3],
    e: [[[f32; 4]; 3]; 3],
    inv: [[f32; 4]; 3],
    n: [[f32; 4]; 3],
    u: [[[f32; 4]; 3]; 2],
}

impl Tri4 {
    const ZERO: Self = Self {
        a: [[0.0; 4]; 3],
        e: [[[0.0; 4]; 3]; 3],
        inv: [[0.0; 4]; 3],
        n: [[0.0; 4]; 3],
        u: [[[0.0; 4]; 3]; 2],
    };

    /// Sets lane `k` to the (non-[degenerate](crate::primitives::is_degenerate)) triangle
    /// `t`; returns `false` (lane left as it was) when a value does not fit `f32`
    /// comfortably (tiny or huge triangles): such a triangle always takes the exact
    /// test.
    ///
    /// The corners are relabelled (orientation kept) so that `a` is the largest
    /// angle, and the normal `ab × ac` and the dual vectors come from cross products:
    /// their directions are then good to about ε₆₄ / sin A. (The Gram determinant
    /// `|ab|²|ac|² − (ab·ac)²` at a tiny angle would lose ε₆₄ / sin² A: on a needle
    /// of sine 2e-12, degenerate now, that put the f32 distance 5.6 slacks off.) Where the inside test still errs, near an edge or on a very
    /// thin triangle, it costs at most the triangle's width there.
    fn set(&mut self, k: usize, [a, b, c]: [DVec3; 3]) -> bool {
        // The largest angle is opposite the longest edge.
        let opposite = [
            (b - c).length_squared(),
            (c - a).length_squared(),
            (a - b).length_squared(),
        ];
        let [a, b, c] = if opposite[1] > opposite[0] && opposite[1] >= opposite[2] {
            [b, c, a]
        } else if opposite[2] > opposite[0] && opposite[2] > opposite[1] {
            [c, a, b]
        } else {
            [a, b, c]
        };
        let edges = [b - a, c - b, a - c];
        let (ab, ac) = (b - a, c - a);
        let normal = ab.cross(ac);
        let normal2 = normal.length_squared();
        // u[0]·ab = 1, u[0]·ac = 0 and u[1]·ac = 1, u[1]·ab = 0, both in the plane:
        // (ac × N)·ab = (N × ab)·ac = |N|².
        let u = [ac.cross(normal) / normal2, normal.cross(ab) / normal2];
        let n = normal / normal2.sqrt();
        let inv = edges.map(|e| 1.0 / e.length_squared());
        let values = [a, n, u[0], u[1], edges[0], edges[1], edges[2]];
        let in_range = |x: f64| x.is_finite() && x.abs() <= 1e30 && (x == 0.0 || x.abs() >= 1e-30);
        if !(values
            .iter()
            .all(|v| v.to_array().into_iter().all(in_range))
            && inv.into_iter().all(in_range))
        {
            return false;
        }
        for axis in 0..3 {
            self.a[axis][k] = a[axis] as f32;
            self.n[axis][k] = n[axis] as f32;
            for (lanes, edge) in self.e.iter_mut().zip(edges) {
                lanes[axis][k] = edge[axis] as f32;
            }
            for (lanes, dual) in self.u.iter_mut().zip(u) {
                lanes[axis][k] = dual[axis] as f32;
            }
        }
        for (lanes, inv) in self.inv.iter_mut().zip(inv) {
            lanes[k] = inv as f32;
        }
        true
    }

    /// Squared distances from `p` to the four triangles in `f32`: the plane's when p
    /// projects inside the triangle, else the nearest edge's. Within the rounding of
    /// f32 of the exact value (see [`near_bound`]); never used for an answer, only to
    /// skip exact tests that cannot win. Written with [`lanes`] so that it compiles to
    /// packed instructions (about 90 for the four).
    #[inline(always)]
    fn distances_squared(&self, p: [f32; 3]) -> [f32; 4] {
        let ap: [F4; 3] = std::array::from_fn(|axis| lanes(|k| p[axis] - self.a[axis][k]));
        let s = dot4(&ap, &self.n);
        let v = dot4(&ap, &self.u[0]);
        let w = dot4(&ap, &self.u[1]);
        // Edge i runs from corner i along e[i]; `from` is p minus that corner.
        let mut from = ap;
        let mut edge2 = [f32::INFINITY; 4];
        for i in 0..3 {
            let e = &self.e[i];
            let de = dot4(&from, e);
            let t = lanes(|k| {
                let t = de[k] * self.inv[i][k];
                let t = if t > 0.0 { t } else { 0.0 };
                if t < 1.0 { t } else { 1.0 }
            });
            let r: [F4; 3] =
                std::array::from_fn(|axis| lanes(|k| from[axis][k] - t[k] * e[axis][k]));
            let d2 = dot4(&r, &r);
            edge2 = lanes(|k| if d2[k] < edge2[k] { d2[k] } else { edge2[k] });
            from = std::array::from_fn(|axis| lanes(|k| from[axis][k] - e[axis][k]));
        }
        lanes(|k| {
            let inside = (v[k] >= 0.0) & (w[k] >= 0.0) & (v[k] + w[k] <= 1.0);
            if inside { s[k] * s[k] } else { edge2[k] }
        })
    }
}

/// Four f32 lanes.
type F4 = [f32; 4];

/// `[f(0), f(1), f(2), f(3)]`: one operation on four lanes, in a shape the compiler
/// turns into one packed instruction.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f32) -> F4 {
    [f(0), f(1), f(2), f(3)]
}

/// Lane-wise dot products of two sets of four 3-vectors (structure of arrays).
#[inline(always)]
fn dot4(x: &[F4; 3], y: &[F4; 3]) -> F4 {
    lanes(|k| x[0][k] * y[0][k] + x[1][k] * y[1][k] + x[2][k] * y[2][k])
}

/// The four-wide tree. Triangles are those of the binary tree, in its leaf order.
#[derive(Debug, Clone, Default)]
pub(crate) struct WideBvh {
    nodes: Vec<Node4>,
    leaves: Vec<Leaf4>,
    /// The leaves' triangles in f32, by leaf.
    tris: Vec<Tri4>,
    /// The largest coordinate magnitude of the mesh (scales the f32 error bound).
    reach: f32,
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
    pub(crate) fn new(
        nodes: &[BvhNode],
        triangles: &[[DVec3; 3]],
        thin: &[bool],
        reach: f64,
        pad: f64,
    ) -> Self {
        let mut wide = Self::default();
        if nodes.is_empty() {
            return wide;
        }
        wide.reach = round_up(reach);
        let depth = wide.collapse(nodes, triangles, thin, 0, pad);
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
        thin: &[bool],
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
                let mut tris = Tri4::ZERO;
                let (mut careful, mut exact_only) = (0, 0);
                for (j, t) in triangles[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    careful |= u32::from(thin[first + j]) << j;
                    exact_only |= u32::from(is_degenerate(*t) || !tris.set(j, *t)) << j;
                }
                self.leaves.push(Leaf4 {
                    first: node.start_or_right,
                    count: node.count,
                    careful,
                    exact_only,
                });
                self.tris.push(tris);
                (self.leaves.len() - 1) as u32 | LEAF_BIT
            } else {
                let child = self.nodes.len() as u32;
                depth = depth.max(self.collapse(nodes, triangles, thin, c, pad));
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
    /// (leaf index, closest point) when given. Same distance as the binary tree's (of
    /// equally close triangles, either may be returned).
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
        let slack = near_slack(self.reach, p);
        let mut near = near_bound(best2, slack);
        if stack.len() < self.max_stack + 4 {
            stack.resize(self.max_stack + 4, 0);
        }
        // `key` is the entry being visited: the nearest open child of the last inner
        // node goes straight on (no trip through the stack), the rest wait there.
        let mut key = 0u64;
        let mut top = 0;
        loop {
            let node = &self.nodes[key as u32 as usize];
            let d = node.boxes.distances_squared(q);
            // Leaf children right away: they need no ordering, and it spares them a
            // trip through the stack. (Unused slots are infinitely far: never open.)
            for (&dk, &child) in d.iter().zip(&node.child) {
                if child & LEAF_BIT != 0 && dk < limit {
                    let index = (child & !LEAF_BIT) as usize;
                    let leaf = &self.leaves[index];
                    let dt = self.tris[index].distances_squared(q);
                    for (j, &dj) in dt.iter().enumerate().take(leaf.count as usize) {
                        // Always finite: lane values stay within 1e30 and queries within
                        // 1e18, an overflowing dual product only ever says "outside",
                        // and the clamp turns a NaN edge parameter into 0.
                        if dj < near || leaf.exact_only & (1 << j) != 0 {
                            let i = leaf.first + j as u32;
                            let t = triangles[i as usize];
                            let c = if leaf.careful & (1 << j) == 0 {
                                closest_point_regular(p, t)
                            } else {
                                closest_point_triangle(p, t)
                            };
                            if c.distance_squared < best2 {
                                best2 = c.distance_squared;
                                limit = open_below(best2);
                                near = near_bound(best2, slack);
                                best = Some((i, c));
                            }
                        }
                    }
                }
            }
            // Inner children worth opening get their key, the others 0 (which sorts
            // last: no real child is entry 0, the root).
            let mut keys = [0u64; 4];
            let mut open = 0;
            for k in 0..4 {
                let is_open = d[k] < limit && node.child[k] & LEAF_BIT == 0;
                open += usize::from(is_open);
                let key = (u64::from(d[k].to_bits()) << 32) | u64::from(node.child[k]);
                keys[k] = if is_open { key } else { 0 };
            }
            // Largest first: the nearest child is the last open one.
            let keys = sort4(keys);
            if open > 0 {
                // Stored one by one: a 16-byte copy of the just-written keys would
                // stall on store forwarding.
                let slots = &mut stack[top..top + 4];
                slots[0] = keys[0];
                slots[1] = keys[1];
                slots[2] = keys[2];
                slots[3] = keys[3];
                top += open - 1;
                key = keys[open - 1];
                continue;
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

/// Sorts four keys, largest first, without branches (a sorting network on values, so
/// the keys stay in registers).
#[inline(always)]
fn sort4([k0, k1, k2, k3]: [u64; 4]) -> [u64; 4] {
    let (k0, k1) = (k0.max(k1), k0.min(k1));
    let (k2, k3) = (k2.max(k3), k2.min(k3));
    let (k0, k2) = (k0.max(k2), k0.min(k2));
    let (k1, k3) = (k1.max(k3), k1.min(k3));
    let (k1, k2) = (k1.max(k2), k1.min(k2));
    [k0, k1, k2, k3]
}

/// How far [`Tri4::distances_squared`] may fall short of the exact distance, as a
/// distance: 2⁻¹⁸ of the largest coordinate in play, many times the f32 rounding of
/// the corners, the query and the arithmetic (a few units of 2⁻²⁴ of it).
#[inline]
fn near_slack(reach: f32, p: DVec3) -> f64 {
    (f64::from(reach) + p.abs().max_element()) * (1.0 / 262_144.0)
}

/// The f32 threshold below which a triangle's f32 squared distance may hide one below
/// `best2`: `((√best2 + slack)(1 + 2⁻¹⁶))²` rounded up.
#[inline]
fn near_bound(best2: f64, slack: f64) -> f32 {
    let d = (best2.sqrt() + slack) * (1.0 + 1.0 / 65_536.0);
    round_up(d * d)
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
    use crate::primitives::closest_point_triangle;

    #[test]
    fn rounding_is_outward() {
        for x in [0.1, -0.1, 1e-30, -3.3e17, 7.0, 0.0] {
            assert!(f64::from(round_down(x)) <= x);
            assert!(f64::from(round_up(x)) >= x);
        }
    }

    #[test]
    fn f32_triangle_distances_stay_within_half_the_slack() {
        // The filter skips a triangle only when its f32 distance clears the best by
        // the slack; here the f32 distance must be within half of it of the exact one,
        // on random, sliver and needle triangles, at scales from 1e-3 to 1e6 and
        // offsets up to 1e7, for queries in the plane, near and far.
        let mut random = crate::math::UnitRandom::new(0x7215);
        let mut unit = || DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
        let mut checked = 0;
        for round in 0..4000 {
            let scale = 10f64.powi(round % 10 - 3);
            let offset = (unit() - DVec3::splat(0.5)) * 10f64.powi(round % 8);
            let a = offset + unit() * scale;
            let b = offset + unit() * scale;
            let c = match round % 4 {
                // A sliver: c almost on the segment a–b.
                0 => a + (b - a) * 0.3 + unit() * scale * 1e-4,
                // A needle: c next to a.
                1 => a + unit() * scale * 1e-3,
                _ => offset + unit() * scale,
            };
            let t = [a, b, c];
            let mut tris = Tri4::ZERO;
            if is_degenerate(t) || !tris.set(round as usize % 4, t) {
                continue;
            }
            let reach = [a, b, c]
                .iter()
                .map(|v| v.abs().max_element())
                .fold(0.0, f64::max);
            for query in 0..8 {
                let p = match query {
                    // In the plane, inside or just outside.
                    0 => a + (b - a) * 0.4 + (c - a) * 0.3,
                    1 => a + (b - a) * 1.001 + (c - a) * 0.0005,
                    2 => b + (a - b).cross(c - a).normalize() * scale * 1e-5,
                    _ => offset + (unit() * 3.0 - DVec3::ONE) * scale * f64::from(query),
                };
                let exact = closest_point_triangle(p, t).distance_squared.sqrt();
                let q = [p.x as f32, p.y as f32, p.z as f32];
                let f = f64::from(tris.distances_squared(q)[round as usize % 4]).sqrt();
                let half = near_slack(round_up(reach), p) / 2.0;
                assert!(
                    (f - exact).abs() <= half + exact * (1.0 / 131_072.0),
                    "triangle {t:?}, query {p}: f32 {f}, exact {exact}, half slack {half}"
                );
                checked += 1;
            }
        }
        assert!(checked > 20_000, "only {checked} checked");
    }

    #[test]
    fn thin_triangles_keep_to_the_exact_test_or_stay_within_the_slack() {
        // Slivers and needles at every orientation, with the small angle at each
        // corner in turn and its sine from 1e-12 to 1e-4: a triangle is degenerate
        // (exact test only) or its f32 distance is within half the slack. (With the
        // normal taken at a tiny angle, this failed by up to 5.6 slacks.)
        let mut random = crate::math::UnitRandom::new(0x5111);
        let mut unit = || DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
        let (mut accepted, mut degenerate) = (0, 0);
        for round in 0..3000 {
            let sine = 10f64.powf(-12.0 + 8.0 * (round % 100) as f64 / 100.0);
            let apex = unit() * 2.0 - DVec3::ONE;
            let d1 = (unit() - DVec3::splat(0.5)).normalize();
            let side = d1.cross(unit() - DVec3::splat(0.5)).normalize();
            let d2 = (d1 + side * sine).normalize();
            let (l1, l2) = (0.5 + unit().x, 0.5 + unit().y);
            let (p1, p2) = (apex + d1 * l1, apex + d2 * l2);
            // A needle (two long sides) or, every other round, a sliver (c near a–b).
            let corners = if round % 2 == 0 {
                [apex, p1, p2]
            } else {
                [apex, p1, apex + (p1 - apex) * 0.4 + side * sine * l1]
            };
            let t = match round % 3 {
                0 => corners,
                1 => [corners[1], corners[2], corners[0]],
                _ => [corners[2], corners[0], corners[1]],
            };
            if is_degenerate(t) {
                degenerate += 1;
                continue;
            }
            let mut tris = Tri4::ZERO;
            assert!(tris.set(0, t), "{t:?}");
            accepted += 1;
            let reach = t.iter().map(|v| v.abs().max_element()).fold(0.0, f64::max);
            let [a, b, c] = t;
            for p in [
                a + (b - a) * 0.7 + (c - a) * 0.05,
                a + (b - a) * 0.3 + (c - a) * 0.3 + (b - a).cross(c - a).normalize() * 1e-7,
                (a + b + c) / 3.0,
                b + (unit() - DVec3::splat(0.5)) * 1e-3,
                a + (unit() - DVec3::splat(0.5)) * 2.0,
            ] {
                let exact = closest_point_triangle(p, t).distance_squared.sqrt();
                let q = [p.x as f32, p.y as f32, p.z as f32];
                let f = f64::from(tris.distances_squared(q)[0]).sqrt();
                let half = near_slack(round_up(reach), p) / 2.0;
                assert!(
                    (f - exact).abs() <= half + exact * (1.0 / 131_072.0),
                    "sine {sine:e}, triangle {t:?}, query {p}: f32 {f}, exact {exact}"
                );
            }
        }
        assert!(
            accepted > 500 && degenerate > 500,
            "{accepted} accepted, {degenerate} degenerate"
        );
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
