//! Walks over a [`Bvh`] with a caller-supplied node test, as parry's `point_trimesh`
//! plugs a query into its tree: the tree knows no query, the query knows no node
//! layout. Values are first attached to the nodes bottom-up ([`Bvh::fold_up`]: the
//! dipoles of the fast winding number, for example), then a walk asks the caller at
//! each node whether to open it, and hands over the triangles of the leaves it opens.

use crate::math::{Aabb, DVec3};

use super::Bvh;
use super::wide::WideSlot;

/// One value per node of a [`Bvh`], made by [`Bvh::fold_up`].
#[derive(Debug, Clone)]
pub struct NodeValues<T> {
    /// Indexed like the binary nodes (root first).
    binary: Vec<T>,
}

impl<T> NodeValues<T> {
    /// The root's value (None for an empty tree).
    pub fn root(&self) -> Option<&T> {
        self.binary.first()
    }

    /// Number of values (one per binary node).
    pub fn len(&self) -> usize {
        self.binary.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.binary.is_empty()
    }

    /// Another value per node, computed from this one's.
    pub fn map<U>(&self, f: impl FnMut(&T) -> U) -> NodeValues<U> {
        NodeValues {
            binary: self.binary.iter().map(f).collect(),
        }
    }
}

/// Values arranged four children at a time along the four-wide copy of a [`Bvh`], made
/// by [`Bvh::wide_values`] for [`Bvh::visit_wide`].
#[derive(Debug, Clone)]
pub struct WideValues<L> {
    /// One entry per wide node: the caller's lanes and the node's four slots.
    nodes: Vec<(L, [WideSlot; 4])>,
}

impl<L> WideValues<L> {
    /// Whether there are none (the wide copy is not built for this mesh).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// A depth-first stack of node indices that needs no allocation for any tree the
/// BVH builds (its depth stays below 128), and grows on the heap beyond that.
struct NodeStack {
    fixed: [u32; 128],
    len: usize,
    more: Vec<u32>,
}

impl NodeStack {
    fn with_root() -> Self {
        Self {
            fixed: [0; 128],
            len: 1,
            more: Vec::new(),
        }
    }

    #[inline]
    fn push(&mut self, i: u32) {
        if self.len < self.fixed.len() {
            self.fixed[self.len] = i;
            self.len += 1;
        } else {
            self.more.push(i);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<u32> {
        if let Some(i) = self.more.pop() {
            return Some(i);
        }
        self.len = self.len.checked_sub(1)?;
        Some(self.fixed[self.len])
    }
}

impl Bvh {
    /// Attaches a value to every node, children before parents: `leaf(bounds,
    /// triangles)` for a leaf (its one to four triangles), `inner(bounds, left, right)`
    /// for an inner node from its children's values. `bounds` is the node's box.
    pub fn fold_up<T: Default + Clone>(
        &self,
        mut leaf: impl FnMut(&Aabb, &[[DVec3; 3]]) -> T,
        mut inner: impl FnMut(&Aabb, &T, &T) -> T,
    ) -> NodeValues<T> {
        let mut binary = vec![T::default(); self.nodes.len()];
        // Depth-first order puts every child after its parent.
        for i in (0..self.nodes.len()).rev() {
            let node = &self.nodes[i];
            let bounds = Aabb {
                min: node.min,
                max: node.max,
            };
            binary[i] = if node.is_leaf() {
                let first = node.start_or_right as usize;
                leaf(&bounds, &self.triangles[first..first + node.count as usize])
            } else {
                inner(
                    &bounds,
                    &binary[i + 1],
                    &binary[node.start_or_right as usize],
                )
            };
        }
        NodeValues { binary }
    }

    /// Arranges `values` for [`Bvh::visit_wide`]: `lanes(children)` receives the values
    /// of one wide node's four children (None for an unused slot) and packs them, for
    /// example as a structure of arrays that one test handles four at a time. Empty
    /// when the wide copy is not built (coordinates beyond 1e18, all within 1e-15 of
    /// the origin, or 2³⁰ faces or more): walk with [`Bvh::visit`] then.
    pub fn wide_values<T, L>(
        &self,
        values: &NodeValues<T>,
        mut lanes: impl FnMut([Option<&T>; 4]) -> L,
    ) -> WideValues<L> {
        let nodes = (0..self.wide.len())
            .map(|i| {
                let slots = self.wide.slots(i);
                let children = slots.map(|slot| match slot {
                    WideSlot::Empty => None,
                    WideSlot::Node { binary, .. } | WideSlot::Triangles { binary, .. } => {
                        values.binary.get(binary as usize)
                    }
                });
                (lanes(children), slots)
            })
            .collect();
        WideValues { nodes }
    }

    /// Depth-first walk of the binary tree from the root: `open(value)` is asked at
    /// each node reached; a node it opens passes its triangles to `triangle` (a leaf)
    /// or has its children reached next (an inner node).
    pub fn visit<T>(
        &self,
        values: &NodeValues<T>,
        mut open: impl FnMut(&T) -> bool,
        mut triangle: impl FnMut(&[DVec3; 3]),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = NodeStack::with_root();
        while let Some(i) = stack.pop() {
            if !open(&values.binary[i as usize]) {
                continue;
            }
            let node = &self.nodes[i as usize];
            if node.is_leaf() {
                let first = node.start_or_right as usize;
                self.triangles[first..first + node.count as usize]
                    .iter()
                    .for_each(&mut triangle);
            } else {
                stack.push(i + 1);
                stack.push(node.start_or_right);
            }
        }
    }

    /// The same walk over the four-wide copy, four children at a time: `open(lanes)`
    /// is asked at each wide node reached (starting with the one that holds the
    /// root's children, or the root itself when it is a leaf) and says which of its
    /// four children to open. The root itself is not asked: test it apart
    /// ([`NodeValues::root`]). Does nothing when `values` is empty.
    pub fn visit_wide<L>(
        &self,
        values: &WideValues<L>,
        mut open: impl FnMut(&L) -> [bool; 4],
        mut triangle: impl FnMut(&[DVec3; 3]),
    ) {
        if values.nodes.is_empty() {
            return;
        }
        let mut stack = NodeStack::with_root();
        while let Some(i) = stack.pop() {
            let (lanes, slots) = &values.nodes[i as usize];
            for (slot, opened) in slots.iter().zip(open(lanes)) {
                if !opened {
                    continue;
                }
                match *slot {
                    WideSlot::Empty => {}
                    WideSlot::Node { wide, .. } => stack.push(wide),
                    WideSlot::Triangles { first, count, .. } => self.triangles
                        [first as usize..(first + count) as usize]
                        .iter()
                        .for_each(&mut triangle),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn walks_that_open_everything_see_every_triangle_once() {
        let mesh = procedural::bumpy();
        let bvh = Bvh::new(&mesh);
        // Count triangles bottom-up, then walk everything: the counts must agree.
        let counts = bvh.fold_up(|_, t| t.len(), |_, l, r| l + r);
        assert_eq!(counts.root(), Some(&mesh.face_count()));
        let mut seen = 0;
        bvh.visit(&counts, |_| true, |_| seen += 1);
        assert_eq!(seen, mesh.face_count());
        let wide = bvh.wide_values(&counts, |c| c.map(|v| v.copied().unwrap_or(0)));
        assert!(!wide.is_empty());
        let mut seen_wide = 0;
        bvh.visit_wide(&wide, |_| [true; 4], |_| seen_wide += 1);
        assert_eq!(seen_wide, mesh.face_count());
        // Each wide node's lanes add up to the triangles below it: the root's do.
        let mut lanes_root = 0;
        bvh.visit_wide(
            &wide,
            |lanes| {
                if lanes_root == 0 {
                    lanes_root = lanes.iter().sum();
                }
                [false; 4]
            },
            |_| {},
        );
        assert_eq!(lanes_root, mesh.face_count());
    }

    /// A ball query through both walks: nodes whose box is farther than r are not
    /// opened; the triangles within r (by a corner) must be exactly brute force's.
    #[test]
    fn a_pruning_walk_finds_what_brute_force_finds() {
        let mesh = procedural::torus();
        let bvh = Bvh::new(&mesh);
        let boxes = bvh.fold_up(|b, _| Some(*b), |b, _, _| Some(*b));
        let box_distance2 = |b: &Option<Aabb>, p: DVec3| {
            b.map_or(f64::INFINITY, |b| {
                (b.min - p).max(p - b.max).max(DVec3::ZERO).length_squared()
            })
        };
        let wide = bvh.wide_values(&boxes, |children| children.map(|c| c.copied().flatten()));
        let mut random = crate::math::UnitRandom::new(3);
        let bounds = mesh.bounding_box();
        for _ in 0..50 {
            let t = DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
            let p = bounds.min + (bounds.max - bounds.min) * t;
            let r2 = 0.3f64.powi(2);
            let near = |t: &[DVec3; 3]| t.iter().any(|c| c.distance_squared(p) <= r2);
            let key = |t: &[DVec3; 3]| t.map(|c| c.to_array().map(f64::to_bits));
            let mut brute: Vec<_> = (0..mesh.face_count())
                .map(|f| mesh.triangle(f))
                .filter(|t| near(t))
                .map(|t| key(&t))
                .collect();
            let (mut binary, mut four, mut opened) = (Vec::new(), Vec::new(), 0);
            bvh.visit(
                &boxes,
                |b| {
                    opened += 1;
                    box_distance2(b, p) <= r2
                },
                |t| {
                    if near(t) {
                        binary.push(key(t));
                    }
                },
            );
            bvh.visit_wide(
                &wide,
                |lanes| lanes.map(|b| box_distance2(&b, p) <= r2),
                |t| {
                    if near(t) {
                        four.push(key(t));
                    }
                },
            );
            brute.sort_unstable();
            binary.sort_unstable();
            four.sort_unstable();
            assert_eq!(binary, brute);
            assert_eq!(four, brute);
            // The test prunes: far fewer nodes opened than there are.
            assert!(opened < boxes.len() / 2, "{opened} of {}", boxes.len());
        }
        // A walk that opens nothing sees no triangle.
        let mut seen = 0;
        bvh.visit(&boxes, |_| false, |_| seen += 1);
        bvh.visit_wide(&wide, |_| [false; 4], |_| seen += 1);
        assert_eq!(seen, 0);
    }
}

/// What a pair walk ([`Bvh::visit_pairs`]) ends with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairWalk {
    /// The last limit (for a distance query, the least distance found).
    pub limit: f64,
    /// The least bound among the node pairs left unopened (infinite when every pair
    /// was opened): what the caller measures under them is at least this.
    pub floor: f64,
}

impl Bvh {
    /// The boxes of the tree's nodes, in the order of the indices that
    /// [`Bvh::visit_pairs`] hands its bound.
    pub fn node_boxes(&self) -> impl ExactSizeIterator<Item = Aabb> + '_ {
        self.nodes.iter().map(|n| Aabb {
            min: n.min,
            max: n.max,
        })
    }

    /// The triangles under each node, in the order of [`Bvh::node_boxes`] (each
    /// subtree holds a contiguous run of the leaf-ordered triangles).
    pub fn node_triangles(&self) -> Vec<&[[DVec3; 3]]> {
        let mut ranges = vec![0..0; self.nodes.len()];
        for i in (0..self.nodes.len()).rev() {
            let n = &self.nodes[i];
            ranges[i] = if n.is_leaf() {
                let start = n.start_or_right as usize;
                start..start + n.count as usize
            } else {
                let (left, right) = (&ranges[i + 1], &ranges[n.start_or_right as usize]);
                debug_assert_eq!(left.end, right.start, "a subtree's triangles are one run");
                left.start..right.end
            };
        }
        ranges.into_iter().map(|r| &self.triangles[r]).collect()
    }

    /// A walk over pairs of nodes of `self` and `other` (a simultaneous BVH–BVH walk),
    /// nearer pairs first: `bound(a, b)` gives a lower bound of what the caller
    /// measures between any triangle under box `a` (of `self`) and any under box `b`
    /// (of `other`), called with the two nodes' indices (as in [`Bvh::node_boxes`], for
    /// a caller that keeps data per node); a pair whose bound is not below the current
    /// limit is not opened.
    /// `leaves(s, t, limit)` receives the triangles of each pair of leaves reached
    /// (at most a leaf's few each, so a caller maps `t` into its frame once per leaf
    /// pair rather than once per triangle pair) and returns the new limit (the least
    /// distance found so far, for a distance query). Starts from `limit`. The boxes
    /// are the trees' own: a caller whose trees sit in different frames maps one box
    /// into the other's frame in `bound`.
    pub fn visit_pairs(
        &self,
        other: &Bvh,
        mut limit: f64,
        mut bound: impl FnMut(&Aabb, &Aabb, [u32; 2]) -> f64,
        mut leaves: impl FnMut(&[[DVec3; 3]], &[[DVec3; 3]], f64) -> f64,
    ) -> PairWalk {
        let mut floor = f64::INFINITY;
        if self.nodes.is_empty() || other.nodes.is_empty() {
            return PairWalk { limit, floor };
        }
        let node_box = |n: &super::node::BvhNode| Aabb {
            min: n.min,
            max: n.max,
        };
        let mut stack: Vec<(u32, u32, f64)> = Vec::with_capacity(64);
        let root = bound(
            &node_box(&self.nodes[0]),
            &node_box(&other.nodes[0]),
            [0, 0],
        );
        stack.push((0, 0, root));
        while let Some((i, j, b)) = stack.pop() {
            if b >= limit {
                floor = floor.min(b);
                continue;
            }
            let (a, o) = (&self.nodes[i as usize], &other.nodes[j as usize]);
            if a.is_leaf() && o.is_leaf() {
                let (fa, fo) = (a.start_or_right as usize, o.start_or_right as usize);
                limit = leaves(
                    &self.triangles[fa..fa + a.count as usize],
                    &other.triangles[fo..fo + o.count as usize],
                    limit,
                );
                continue;
            }
            // Open the node that is not a leaf, the larger one when both are inner.
            let open_self = !a.is_leaf()
                && (o.is_leaf()
                    || super::node::surface_area(&node_box(a))
                        >= super::node::surface_area(&node_box(o)));
            let children = if open_self {
                [(i + 1, j), (a.start_or_right, j)]
            } else {
                [(i, j + 1), (i, o.start_or_right)]
            };
            let mut next = children.map(|(ci, cj)| {
                let bb = bound(
                    &node_box(&self.nodes[ci as usize]),
                    &node_box(&other.nodes[cj as usize]),
                    [ci, cj],
                );
                (ci, cj, bb)
            });
            // The nearer pair is popped first.
            if next[0].2 < next[1].2 {
                next.swap(0, 1);
            }
            for n in next {
                if n.2 < limit {
                    stack.push(n);
                } else {
                    floor = floor.min(n.2);
                }
            }
        }
        PairWalk { limit, floor }
    }
}

#[cfg(test)]
mod pair_tests {
    use super::*;
    use crate::mesh::procedural;
    use crate::primitives::triangle_distance;

    /// Each node's triangles lie in its box, a parent's are its children's, and the
    /// root's are all of them.
    #[test]
    fn node_triangles_are_each_subtrees_run() {
        let mesh = procedural::builtin("torus").unwrap_or_else(|e| panic!("{e}"));
        let tree = Bvh::new(&mesh);
        let runs = tree.node_triangles();
        let boxes: Vec<Aabb> = tree.node_boxes().collect();
        assert_eq!(runs.len(), boxes.len());
        assert_eq!(runs[0].len(), mesh.face_count());
        for (run, b) in runs.iter().zip(&boxes) {
            assert!(!run.is_empty());
            for p in run.iter().flatten() {
                assert!((b.min - *p).max_element() <= 0.0 && (*p - b.max).max_element() <= 0.0);
            }
        }
        for (i, n) in tree.nodes.iter().enumerate() {
            if !n.is_leaf() {
                let (l, r) = (runs[i + 1].len(), runs[n.start_or_right as usize].len());
                assert_eq!(runs[i].len(), l + r);
            }
        }
    }

    /// The pair walk with a box-gap bound finds the same least triangle–triangle
    /// distance as all pairs.
    #[test]
    fn visit_pairs_finds_the_least_distance_of_all_pairs() {
        let a = procedural::builtin("icosphere:1").unwrap_or_else(|e| panic!("{e}"));
        let b0 = procedural::builtin("torus").unwrap_or_else(|e| panic!("{e}"));
        for shift in [2.6, 1.5, 0.9] {
            let b = b0
                .with_positions(
                    b0.positions()
                        .iter()
                        .map(|p| *p + DVec3::new(shift, 0.3, 0.1))
                        .collect(),
                )
                .unwrap_or_else(|e| panic!("{e}"));
            let (ta, tb) = (Bvh::new(&a), Bvh::new(&b));
            let gap = |x: &Aabb, y: &Aabb, _: [u32; 2]| {
                let d = (x.min - y.max).max(y.min - x.max).max(DVec3::ZERO);
                d.length()
            };
            let mut best = f64::INFINITY;
            let walked = ta.visit_pairs(&tb, f64::INFINITY, gap, |ss, ts, _| {
                for s in ss {
                    for t in ts {
                        best = best.min(triangle_distance(*s, *t).distance);
                    }
                }
                best
            });
            let mut brute = f64::INFINITY;
            for f in 0..a.face_count() {
                for g in 0..b.face_count() {
                    brute = brute.min(triangle_distance(a.triangle(f), b.triangle(g)).distance);
                }
            }
            assert_eq!(walked.limit, brute, "shift {shift}");
            // What was left unopened lies at least as far as the floor, which is not
            // below the answer; and the walk did prune.
            assert!(
                walked.floor >= brute,
                "shift {shift}: floor {}",
                walked.floor
            );
            assert!(walked.floor.is_finite(), "shift {shift}: nothing pruned");
        }
    }
}
