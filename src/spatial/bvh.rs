//! A bounding volume hierarchy over the triangles of a mesh: binned surface-area
//! heuristic build, compact nodes in depth-first order (a node's left child follows it),
//! triangles copied into leaf order for locality, and closest-first nearest-triangle
//! queries that prune by squared box distance. Queries run on a four-wide `f32` copy of
//! the tree ([`super::wide`]), which gives the same answers faster.

use crate::math::{Aabb, DVec3};
use crate::mesh::TriMesh;
use crate::primitives::{ClosestPoint, closest_point_regular, closest_point_triangle, is_thin};

use super::node::{BvhNode, surface_area};
use super::wide::{F32_SAFE, WideBvh};

/// Triangles per leaf at most.
const MAX_LEAF: usize = 4;
/// Bins of the SAH sweep per axis.
const BINS: usize = 32;
/// Below this depth the build splits by SAH, then by the median.
const SAH_DEPTH: usize = 40;

/// Sorts `items` along the widest axis of their centroids and returns the middle.
fn median_split(items: &mut [Item]) -> usize {
    let c = Aabb::from_points(items.iter().map(|it| &it.centroid));
    let e = c.max - c.min;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
    mid
}

/// The result of a closest-triangle query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestHit {
    /// The face (index into the mesh's faces).
    pub face: u32,
    /// Its position in leaf order (a seed for the next, nearby query).
    pub leaf_index: u32,
    /// Closest point, feature and squared distance.
    pub closest: ClosestPoint,
}

/// A BVH over a mesh's triangles.
#[derive(Debug, Clone)]
pub struct Bvh {
    pub(super) nodes: Vec<BvhNode>,
    /// Face index of each leaf-ordered triangle.
    faces: Vec<u32>,
    /// Corner positions of each leaf-ordered triangle.
    pub(super) triangles: Vec<[DVec3; 3]>,
    /// Whether each leaf-ordered triangle is [thin](is_thin) (takes the careful
    /// point–triangle path, not Ericson's).
    thin: Vec<bool>,
    /// The four-wide copy that answers queries (empty when the mesh's coordinates
    /// exceed [`F32_SAFE`], all lie within 1e-15 of the origin, or it has 2³⁰ faces
    /// or more).
    pub(super) wide: WideBvh,
}

/// Reusable memory for [`Bvh::closest_with`]: keep one per thread and pass it to every
/// query, so that queries allocate nothing.
#[derive(Debug, Default, Clone)]
pub struct QueryScratch {
    stack: Vec<u64>,
}

struct Item {
    face: u32,
    bounds: Aabb,
    centroid: DVec3,
}

fn union(a: Aabb, b: Aabb) -> Aabb {
    Aabb {
        min: a.min.min(b.min),
        max: a.max.max(b.max),
    }
}

impl Bvh {
    /// Builds the hierarchy (O(F log F)).
    pub fn new(mesh: &TriMesh) -> Self {
        let mut items: Vec<Item> = (0..mesh.face_count())
            .map(|f| {
                let t = mesh.triangle(f);
                let bounds = Aabb::from_points(&t);
                Item {
                    face: f as u32,
                    bounds,
                    centroid: (t[0] + t[1] + t[2]) / 3.0,
                }
            })
            .collect();
        let mut bvh = Self {
            nodes: Vec::with_capacity(2 * items.len() / MAX_LEAF + 1),
            faces: Vec::with_capacity(items.len()),
            triangles: Vec::with_capacity(items.len()),
            thin: Vec::new(),
            wide: WideBvh::default(),
        };
        if !items.is_empty() {
            let n = items.len();
            bvh.build(mesh, &mut items, 0, n, 0);
            bvh.thin = bvh.triangles.iter().map(|t| is_thin(*t)).collect();
            let root = &bvh.nodes[0];
            let reach = root.min.abs().max(root.max.abs()).max_element();
            // Below 1e-15, f32 squares of the gaps would be subnormal, with an absolute
            // rounding the pad no longer covers; beyond F32_SAFE they could overflow;
            // past 2³⁰ faces the leaf indices would not fit. Such meshes keep to f64.
            let fits = (1e-15..=F32_SAFE).contains(&reach) && mesh.face_count() < 1 << 30;
            if fits {
                // 2⁻²⁰ of the largest coordinate: many times the f32 rounding of the
                // boxes and of the queries (see `wide`).
                let pad = reach * (1.0 / 1_048_576.0);
                bvh.wide = WideBvh::new(&bvh.nodes, &bvh.triangles, &bvh.thin, reach, pad);
            }
        }
        bvh
    }

    /// Builds the subtree over `items[start..end]`; returns its node index.
    fn build(
        &mut self,
        mesh: &TriMesh,
        items: &mut [Item],
        start: usize,
        end: usize,
        depth: usize,
    ) -> u32 {
        let bounds = items[start..end]
            .iter()
            .fold(Aabb::EMPTY, |b, it| union(b, it.bounds));
        let index = self.nodes.len() as u32;
        self.nodes.push(BvhNode {
            min: bounds.min,
            max: bounds.max,
            start_or_right: 0,
            count: 0,
        });
        let count = end - start;
        let split = if count <= MAX_LEAF {
            None
        } else if depth >= SAH_DEPTH {
            // Deep trees come from SAH peeling a few triangles per level off graded
            // meshes: from here on, split at the median of the widest axis, which
            // bounds the depth by log2(F) more levels.
            Some(start + median_split(&mut items[start..end]))
        } else {
            // SAH may prefer one leaf (or find no plane: coincident centroids); a leaf
            // never holds more than MAX_LEAF (the wide copy's leaves have four slots), so
            // then the median splits.
            let sah = self.sah_split(&mut items[start..end]);
            Some(start + sah.unwrap_or_else(|| median_split(&mut items[start..end])))
        };
        match split {
            None => {
                let first = self.faces.len() as u32;
                for it in &items[start..end] {
                    self.faces.push(it.face);
                    self.triangles.push(mesh.triangle(it.face as usize));
                }
                let node = &mut self.nodes[index as usize];
                node.start_or_right = first;
                node.count = count as u32;
            }
            Some(mid) => {
                self.build(mesh, items, start, mid, depth + 1);
                let right = self.build(mesh, items, mid, end, depth + 1);
                self.nodes[index as usize].start_or_right = right;
            }
        }
        index
    }

    /// Partitions `items` by the best binned-SAH plane; returns the split position, or
    /// `None` when a leaf is cheaper (or all centroids coincide).
    fn sah_split(&self, items: &mut [Item]) -> Option<usize> {
        let centroids = Aabb::from_points(items.iter().map(|it| &it.centroid));
        let extent = centroids.max - centroids.min;
        let mut best: Option<(f64, usize, f64)> = None; // (cost, axis, plane)
        for axis in 0..3 {
            if extent[axis].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            let mut bins = [(Aabb::EMPTY, 0usize); BINS];
            let scale = BINS as f64 / extent[axis];
            let bin_of = |c: f64| (((c - centroids.min[axis]) * scale) as usize).min(BINS - 1);
            for it in items.iter() {
                let b = &mut bins[bin_of(it.centroid[axis])];
                b.0 = union(b.0, it.bounds);
                b.1 += 1;
            }
            // Sweep: cost of splitting after bin k.
            let mut left = [(0.0, 0usize); BINS - 1];
            let (mut acc, mut n) = (Aabb::EMPTY, 0);
            for k in 0..BINS - 1 {
                acc = union(acc, bins[k].0);
                n += bins[k].1;
                left[k] = (surface_area(&acc), n);
            }
            let (mut acc, mut n) = (Aabb::EMPTY, 0);
            for k in (1..BINS).rev() {
                acc = union(acc, bins[k].0);
                n += bins[k].1;
                let (la, ln) = left[k - 1];
                if ln == 0 || n == 0 {
                    continue;
                }
                let cost = la * ln as f64 + surface_area(&acc) * n as f64;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    let plane = centroids.min[axis] + k as f64 / scale;
                    best = Some((cost, axis, plane));
                }
            }
        }
        let (cost, axis, plane) = best?;
        let parent =
            Aabb::from_points(items.iter().flat_map(|it| [&it.bounds.min, &it.bounds.max]));
        let leaf_cost = surface_area(&parent) * items.len() as f64;
        if cost >= leaf_cost && items.len() <= 2 * MAX_LEAF {
            return None;
        }
        // Partition in place.
        let mut mid = 0;
        for i in 0..items.len() {
            if items[i].centroid[axis] < plane {
                items.swap(i, mid);
                mid += 1;
            }
        }
        if mid == 0 || mid == items.len() {
            // All on one side (bins rounding): split in the middle by that axis.
            items.sort_unstable_by(|a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
            mid = items.len() / 2;
        }
        Some(mid)
    }

    /// The closest triangle to `p` (None only for an empty hierarchy).
    pub fn closest(&self, p: DVec3) -> Option<ClosestHit> {
        self.closest_seeded(p, None)
    }

    /// The closest triangle to `p`, starting from the leaf-ordered triangle `seed` (for
    /// example the answer of a nearby query): its distance bounds the search from the
    /// start, so far fewer nodes are opened. The answer does not depend on the seed
    /// (up to ties between equally close triangles).
    pub fn closest_seeded(&self, p: DVec3, seed: Option<u32>) -> Option<ClosestHit> {
        self.closest_with(p, seed, &mut QueryScratch::default())
    }

    /// [`Bvh::closest_seeded`] with reusable memory (for many queries in a row).
    pub fn closest_with(
        &self,
        p: DVec3,
        seed: Option<u32>,
        scratch: &mut QueryScratch,
    ) -> Option<ClosestHit> {
        let fits = self.wide.is_built() && p.is_finite() && p.abs().max_element() <= F32_SAFE;
        if !fits {
            return self.closest_binary(p, seed);
        }
        let start = self.seed_hit(p, seed).map(|h| (h.leaf_index, h.closest));
        self.wide
            .closest(&self.triangles, p, start, &mut scratch.stack)
            .map(|(i, closest)| ClosestHit {
                face: self.faces[i as usize],
                leaf_index: i,
                closest,
            })
    }

    /// The seed's triangle as a first answer, when the seed is in range.
    fn seed_hit(&self, p: DVec3, seed: Option<u32>) -> Option<ClosestHit> {
        seed.filter(|&s| (s as usize) < self.triangles.len())
            .map(|s| ClosestHit {
                face: self.faces[s as usize],
                leaf_index: s,
                closest: if self.thin[s as usize] {
                    closest_point_triangle(p, self.triangles[s as usize])
                } else {
                    closest_point_regular(p, self.triangles[s as usize])
                },
            })
    }

    /// The query on the binary tree in f64 (for coordinates beyond `f32`, and as the
    /// reference of the wide tree's tests).
    fn closest_binary(&self, p: DVec3, seed: Option<u32>) -> Option<ClosestHit> {
        if self.nodes.is_empty() {
            return None;
        }
        // Without a seed, the first triangle: some answer even when every squared
        // distance overflows to +∞ (coordinates beyond about 1e154).
        let mut best = self.seed_hit(p, seed.or(Some(0)));
        let mut best2 = best.map_or(f64::INFINITY, |b| b.closest.distance_squared);
        // A growable stack: no node is ever dropped, however deep the tree.
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, self.nodes[0].distance_squared(p)));
        while let Some((index, d2)) = stack.pop() {
            if d2 >= best2 {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                let first = node.start_or_right as usize;
                for i in first..first + node.count as usize {
                    let c = closest_point_triangle(p, self.triangles[i]);
                    if c.distance_squared < best2 {
                        best2 = c.distance_squared;
                        best = Some(ClosestHit {
                            face: self.faces[i],
                            leaf_index: i as u32,
                            closest: c,
                        });
                    }
                }
                continue;
            }
            let (left, right) = (index + 1, node.start_or_right);
            let dl = self.nodes[left as usize].distance_squared(p);
            let dr = self.nodes[right as usize].distance_squared(p);
            // Push the farther child first so the nearer one is visited next.
            let (near, dn, far, df) = if dl <= dr {
                (left, dl, right, dr)
            } else {
                (right, dr, left, dl)
            };
            if df < best2 {
                stack.push((far, df));
            }
            if dn < best2 {
                stack.push((near, dn));
            }
        }
        best
    }

    /// Panics unless every node's box contains its children's boxes and its triangles,
    /// every face appears in exactly one leaf, and the depth stays bounded.
    pub fn assert_well_formed(&self, mesh: &TriMesh) {
        let mut seen = vec![false; mesh.face_count()];
        let contains = |outer: &BvhNode, min: DVec3, max: DVec3| {
            outer.min.cmple(min).all() && outer.max.cmpge(max).all()
        };
        let mut stack = vec![(0usize, 1usize)];
        while let Some((i, depth)) = stack.pop() {
            assert!(
                depth < SAH_DEPTH + 64,
                "tree deeper than the median fallback allows"
            );
            let node = &self.nodes[i];
            if node.is_leaf() {
                assert!(
                    node.count as usize <= MAX_LEAF,
                    "leaf {i} holds {}",
                    node.count
                );
                let first = node.start_or_right as usize;
                for k in first..first + node.count as usize {
                    let (face, t) = (self.faces[k], self.triangles[k]);
                    assert_eq!(t, mesh.triangle(face as usize), "leaf copy of face {face}");
                    let b = Aabb::from_points(&t);
                    assert!(
                        contains(node, b.min, b.max),
                        "node {i} does not contain face {face}"
                    );
                    assert!(!seen[face as usize], "face {face} in two leaves");
                    seen[face as usize] = true;
                }
            } else {
                for child in [i + 1, node.start_or_right as usize] {
                    let c = &self.nodes[child];
                    assert!(
                        contains(node, c.min, c.max),
                        "node {i} does not contain child {child}"
                    );
                    stack.push((child, depth + 1));
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "some face is in no leaf");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;
    use crate::sdf::closest_brute_force;

    #[test]
    fn graded_meshes_stay_shallow_and_exact() {
        // A strip of triangles whose sizes halve one after another: SAH peels them off
        // one per level; the median fallback keeps the tree shallow.
        let mut positions = Vec::new();
        let mut faces = Vec::new();
        let mut x = 0.0;
        for k in 0..300u32 {
            let w = 0.5f64.powi((k % 60) as i32) + 1e-3;
            positions.extend([
                DVec3::new(x, 0.0, 0.0),
                DVec3::new(x + w, 0.0, 0.0),
                DVec3::new(x, 1.0, 0.1 * k as f64),
            ]);
            faces.push([3 * k, 3 * k + 1, 3 * k + 2]);
            x += w;
        }
        let mesh = TriMesh::new(positions, faces).unwrap();
        let bvh = Bvh::new(&mesh);
        bvh.assert_well_formed(&mesh);
        for k in 0..50 {
            let p = DVec3::new(k as f64 * 0.1, 0.5, 3.0);
            let brute = closest_brute_force(&mesh, p).1.distance_squared;
            assert_eq!(bvh.closest(p).unwrap().closest.distance_squared, brute);
        }
    }

    #[test]
    fn well_formed_and_exact_against_brute_force() {
        for mesh in [
            procedural::bumpy(),
            procedural::torus(),
            procedural::cube(),
            procedural::skittle(),
        ] {
            let bvh = Bvh::new(&mesh);
            bvh.assert_well_formed(&mesh);
            let b = mesh.bounding_box();
            let mut random = crate::math::UnitRandom::new(7);
            let mut next = || random.next_f64();
            for _ in 0..300 {
                let t = DVec3::new(next(), next(), next()) * 1.4 - DVec3::splat(0.2);
                let p = b.min + (b.max - b.min) * t;
                let hit = bvh.closest(p).unwrap();
                // Any seed gives the same distance, to the bit.
                let seeded = bvh.closest_seeded(p, Some(17)).unwrap();
                assert_eq!(
                    seeded.closest.distance_squared,
                    hit.closest.distance_squared
                );
                let brute = closest_brute_force(&mesh, p).1.distance_squared;
                assert_eq!(hit.closest.distance_squared, brute, "at {p}");
            }
        }
    }

    /// Deterministic points in `[0, 1)³`.
    fn unit_points(n: usize, seed: u64) -> Vec<DVec3> {
        let mut random = crate::math::UnitRandom::new(seed);
        (0..n)
            .map(|_| DVec3::new(random.next_f64(), random.next_f64(), random.next_f64()))
            .collect()
    }

    #[test]
    fn the_wide_tree_gives_the_binary_trees_answers() {
        // A mesh far from the origin (f32 has about one unit of precision at 1e7, so
        // the wide tree's boxes are padded by many triangle sizes), degenerate
        // triangles, and queries on the surface, near it, far away and beyond f32.
        let bumpy = procedural::bumpy();
        let offset = DVec3::new(1e7, -3e6, 0.5);
        let shifted = TriMesh::new(
            bumpy.positions().iter().map(|p| *p + offset).collect(),
            bumpy.faces().to_vec(),
        )
        .unwrap();
        let mut positions = procedural::torus().positions().to_vec();
        let mut faces = procedural::torus().faces().to_vec();
        let n = positions.len() as u32;
        positions.extend([DVec3::ZERO, DVec3::X, DVec3::X * 2.0, DVec3::Y * 1e-9]);
        faces.extend([[n, n + 1, n + 2], [n, n, n + 3], [n + 1, n + 3, n]]);
        let degenerate = TriMesh::new(positions, faces).unwrap();
        // Turned slivers and needles, from 1 : 20 down to sines of 1e-11, stacked a
        // little apart: their f32 copies (corners relabelled) must not hide the
        // closest one.
        let (mut positions, mut faces) = (Vec::new(), Vec::new());
        for (k, t) in unit_points(60, 7).into_iter().enumerate() {
            let x = (t - DVec3::splat(0.5)).normalize();
            let y = x.any_orthonormal_vector();
            let sine = 10f64.powi(-(k as i32 % 11)) * 0.05;
            let tip = if k % 2 == 0 { 0.4 } else { 1.0 };
            let origin = DVec3::new(0.0, 0.0, k as f64 * 0.01);
            let n = positions.len() as u32;
            positions.extend([origin, origin + x, origin + (x * tip + y * sine)]);
            faces.push([
                n + (k as u32 % 3),
                n + (k as u32 + 1) % 3,
                n + (k as u32 + 2) % 3,
            ]);
        }
        let thin = TriMesh::new(positions, faces).unwrap();
        for mesh in [
            procedural::skittle(),
            procedural::cube(),
            shifted,
            degenerate,
            thin,
        ] {
            let bvh = Bvh::new(&mesh);
            assert!(bvh.wide.is_built());
            let b = mesh.bounding_box();
            let mut queries: Vec<DVec3> = unit_points(500, 3)
                .into_iter()
                .map(|t| b.min + (b.max - b.min) * (t * 1.6 - DVec3::splat(0.3)))
                .collect();
            queries.extend(mesh.positions().iter().take(50));
            queries.extend((0..20).map(|f| {
                let t = mesh.triangle(f);
                (t[0] + t[1] + t[2]) / 3.0
            }));
            queries.extend([
                DVec3::splat(1e6),
                DVec3::new(-3e17, 1.0, 2.0),
                DVec3::splat(1e20),
            ]);
            let mut scratch = QueryScratch::default();
            let mut seed = None;
            for p in queries {
                let binary = bvh.closest_binary(p, None).unwrap();
                let wide = bvh.closest_with(p, seed, &mut scratch).unwrap();
                seed = Some(wide.leaf_index);
                assert_eq!(
                    wide.closest.distance_squared, binary.closest.distance_squared,
                    "at {p}"
                );
                assert_eq!(
                    bvh.triangles[wide.leaf_index as usize],
                    mesh.triangle(wide.face as usize)
                );
            }
        }
    }

    #[test]
    fn duplicate_and_collapsed_faces_keep_leaves_small() {
        // Coincident centroids (no SAH plane) and zero-area triangles (no SAH gain).
        let cube = procedural::cube();
        let mut faces = vec![cube.faces()[0]; 9];
        faces.extend([[0, 0, 0]; 7]);
        faces.extend([[0, 1, 1]; 6]);
        let mesh = TriMesh::new(cube.positions().to_vec(), faces).unwrap();
        let bvh = Bvh::new(&mesh);
        bvh.assert_well_formed(&mesh);
        for p in [DVec3::ZERO, DVec3::splat(2.0), DVec3::new(0.3, -1.0, 0.2)] {
            let brute = closest_brute_force(&mesh, p).1.distance_squared;
            assert_eq!(bvh.closest(p).unwrap().closest.distance_squared, brute);
        }
    }

    #[test]
    fn tiny_meshes_keep_to_f64() {
        // Gaps whose f32 squares are subnormal: with f32 boxes, face B (the closer)
        // would be skipped for face A.
        let s = f64::from(f32::from_bits(1));
        let (a, g) = ((7.6 * s).sqrt(), (2.51 * s).sqrt());
        let positions = vec![
            DVec3::new(a, 0.0, 0.0),
            DVec3::new(2.0 * a, a, 0.0),
            DVec3::new(2.0 * a, 0.0, a),
            DVec3::splat(g),
            DVec3::new(3.0 * g, g, g),
            DVec3::new(g, 3.0 * g, g),
        ];
        let mesh = TriMesh::new(positions, vec![[0, 1, 2], [3, 4, 5]]).unwrap();
        let bvh = Bvh::new(&mesh);
        assert!(!bvh.wide.is_built());
        let hit = bvh.closest(DVec3::ZERO).unwrap();
        assert_eq!(hit.face, 1);
    }

    #[test]
    fn overflowing_distances_still_give_an_answer() {
        let bvh = Bvh::new(&procedural::cube());
        let hit = bvh.closest(DVec3::new(1e200, 0.0, 0.0)).unwrap();
        assert_eq!(hit.closest.distance_squared, f64::INFINITY);
    }

    #[test]
    fn meshes_beyond_f32_use_the_binary_tree() {
        let cube = procedural::cube();
        let huge = TriMesh::new(
            cube.positions().iter().map(|p| *p * 1e20).collect(),
            cube.faces().to_vec(),
        )
        .unwrap();
        let bvh = Bvh::new(&huge);
        assert!(!bvh.wide.is_built());
        let hit = bvh.closest(DVec3::new(3e20, 0.0, 0.0)).unwrap();
        assert_eq!(hit.closest.distance_squared, 4e40);
    }
}
