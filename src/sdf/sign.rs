//! Inside/outside tests for signed distance (negative inside): one ray's crossing
//! parity (the lab's method), a vote of three rays, angle-weighted pseudonormals
//! [Bærentzen & Aanæs 2005], the generalized winding number [Jacobson et al. 2013] and
//! its hierarchical dipole approximation [Barill et al. 2018].

use std::collections::HashMap;
use std::f64::consts::PI;

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::spatial::{Bvh, WideSlot};

use super::Feature;

/// Ray directions: irrational-looking so they rarely graze an edge or vertex exactly.
const RAYS: [DVec3; 3] = [
    DVec3::new(0.863_721_0, 0.391_322_4, 0.317_828_1),
    DVec3::new(-0.271_828_2, 0.857_142_9, -0.437_593_1),
    DVec3::new(0.123_456_7, -0.577_215_7, 0.807_412_3),
];

/// The ray of `RayParity`, for tools that show its crossings.
pub const PARITY_RAY: DVec3 = RAYS[0];

/// Accuracy parameter β of the fast winding number: a node is used as one dipole when
/// the query is farther than β times its radius.
pub const FAST_WINDING_BETA: f64 = 2.0;

/// How the sign of the distance is decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sign {
    /// Unsigned distance.
    None,
    /// One ray, odd number of crossings = inside (the lab's method; fails on grazing rays
    /// and open meshes).
    RayParity,
    /// Three rays, majority of parities.
    RayVote,
    /// The angle-weighted pseudonormal at the closest feature [Bærentzen & Aanæs 2005].
    Pseudonormal,
    /// Generalized winding number, exact sum of solid angles; inside when w > ½.
    WindingNumber,
    /// Winding number by a hierarchical dipole approximation over the BVH.
    FastWinding,
}

impl Sign {
    /// Every method, in the CLI's order.
    pub const ALL: [Sign; 6] = [
        Sign::None,
        Sign::RayParity,
        Sign::RayVote,
        Sign::Pseudonormal,
        Sign::WindingNumber,
        Sign::FastWinding,
    ];

    /// The CLI name.
    pub fn id(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::RayParity => "parity",
            Self::RayVote => "vote",
            Self::Pseudonormal => "pseudonormal",
            Self::WindingNumber => "winding",
            Self::FastWinding => "fast-winding",
        }
    }

    /// Parses a CLI name.
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.id() == id)
    }
}

/// Möller–Trumbore: the ray parameter t > 0 where `origin + t·dir` crosses the triangle.
fn ray_hits(origin: DVec3, dir: DVec3, [a, b, c]: [DVec3; 3]) -> bool {
    let e1 = b - a;
    let e2 = c - a;
    let h = dir.cross(e2);
    let det = e1.dot(h);
    // Parallel to the plane, relative to the triangle's scale (dir is unit).
    if det.abs() <= 1e-14 * e1.length() * e2.length() {
        return false;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = inv * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = inv * dir.dot(q);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    inv * e2.dot(q) > 0.0
}

/// Solid angle of triangle `[a, b, c]` seen from `p`, signed by orientation
/// (Van Oosterom & Strackee 1983).
pub fn solid_angle(p: DVec3, triangle: [DVec3; 3]) -> f64 {
    let (numerator, denominator) = half_solid_angle_parts(p, triangle);
    2.0 * numerator.atan2(denominator)
}

/// The solid angle of `triangle` seen from `p` is `2 · atan2(numerator, denominator)`
/// of these.
fn half_solid_angle_parts(p: DVec3, [a, b, c]: [DVec3; 3]) -> (f64, f64) {
    let (a, b, c) = (a - p, b - p, c - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let numerator = a.dot(b.cross(c));
    let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    (numerator, denominator)
}

/// A sum of many `atan2(y_k, x_k)` with a single `atan2`: the running product of the
/// complex numbers `x_k + i·y_k` carries the sum of their angles modulo 2π, and the
/// whole turns are counted as the product crosses the negative real axis. (An atan2
/// costs several times a complex product; the near field of the fast winding number
/// and the exact winding number each add up thousands of them.)
#[derive(Debug, Clone, Copy)]
struct AngleSum {
    /// The running product, rescaled now and then (only its angle matters).
    x: f64,
    y: f64,
    turns: i64,
    steps: u32,
}

impl AngleSum {
    const ZERO: Self = Self {
        x: 1.0,
        y: 0.0,
        turns: 0,
        steps: 0,
    };

    /// Adds `atan2(y, x)` (a zero pair, whose angle is undefined, adds 0).
    #[inline]
    fn add(&mut self, y: f64, x: f64) {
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
    fn total(&self) -> f64 {
        self.y.atan2(self.x) + std::f64::consts::TAU * self.turns as f64
    }
}

/// Per-node dipole of the fast winding number.
#[derive(Debug, Clone, Copy)]
struct Dipole {
    /// Σ area · unit normal of the node's triangles (= ½ Σ e1 × e2).
    normal: DVec3,
    /// Area-weighted centre.
    center: DVec3,
    /// (β · radius)², where the radius around `center` holds every corner of the node's
    /// triangles: beyond it, the node counts as one dipole.
    far2: f64,
}

/// A depth-first stack of node indices that needs no allocation for any tree the
/// BVH builds (its depth stays below 128), and grows on the heap beyond that.
struct NodeStack {
    fixed: [u32; 128],
    len: usize,
    more: Vec<u32>,
}

impl Default for NodeStack {
    fn default() -> Self {
        Self {
            fixed: [0; 128],
            len: 0,
            more: Vec::new(),
        }
    }
}

impl NodeStack {
    fn push(&mut self, i: u32) {
        if self.len < self.fixed.len() {
            self.fixed[self.len] = i;
            self.len += 1;
        } else {
            self.more.push(i);
        }
    }

    fn pop(&mut self) -> Option<u32> {
        if let Some(i) = self.more.pop() {
            return Some(i);
        }
        self.len = self.len.checked_sub(1)?;
        Some(self.fixed[self.len])
    }
}

/// Precomputed data for every sign method over one mesh.
pub struct Signer<'a> {
    mesh: &'a TriMesh,
    face_normals: Vec<DVec3>,
    /// Pseudonormal of each face's edge k at `3·face + k`.
    edge_normals: Vec<DVec3>,
    vertex_normals: Vec<DVec3>,
    bvh: Option<&'a Bvh>,
    dipoles: Vec<Dipole>,
    /// The dipoles again, four children side by side, along the BVH's four-wide copy.
    wide_dipoles: Vec<Dipoles4>,
}

/// The dipoles of a four-wide node's children, structure of arrays (lane = slot), so
/// that the far test and the dipole term of four children are computed together.
/// Unused slots have `far2 = +∞` (never far) and an empty slot.
#[derive(Debug, Clone, Copy)]
struct Dipoles4 {
    normal: [[f64; 4]; 3],
    center: [[f64; 4]; 3],
    far2: [f64; 4],
    slots: [WideSlot; 4],
}

impl Dipoles4 {
    fn new(slots: [WideSlot; 4], dipoles: &[Dipole]) -> Self {
        let mut out = Self {
            normal: [[0.0; 4]; 3],
            center: [[0.0; 4]; 3],
            far2: [f64::INFINITY; 4],
            slots,
        };
        for (k, slot) in slots.iter().enumerate() {
            let binary = match *slot {
                WideSlot::Empty => continue,
                WideSlot::Node { binary, .. } | WideSlot::Triangles { binary, .. } => binary,
            };
            let d = &dipoles[binary as usize];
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

impl std::fmt::Debug for Signer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Signer")
            .field("faces", &self.face_normals.len())
            .finish_non_exhaustive()
    }
}

impl<'a> Signer<'a> {
    /// Precomputes normals; `bvh` (built over the same mesh) enables `FastWinding`.
    pub fn new(mesh: &'a TriMesh, bvh: Option<&'a Bvh>) -> Self {
        let n = mesh.vertex_count();
        let mut face_normals = Vec::with_capacity(mesh.face_count());
        let mut vertex_normals = vec![DVec3::ZERO; n];
        let mut edge_sums: HashMap<(u32, u32), DVec3> =
            HashMap::with_capacity(mesh.face_count() * 2);
        for (f, &face) in mesh.faces().iter().enumerate() {
            let t = mesh.triangle(f);
            let normal = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            face_normals.push(normal);
            for k in 0..3 {
                let (u, v) = (face[k], face[(k + 1) % 3]);
                *edge_sums.entry((u.min(v), u.max(v))).or_default() += normal;
                // Angle at corner k, for the angle-weighted vertex normal.
                let (p, q, r) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let angle = (q - p).angle_between(r - p);
                if angle.is_finite() {
                    vertex_normals[face[k] as usize] += normal * angle;
                }
            }
        }
        let edge_normals = mesh
            .faces()
            .iter()
            .flat_map(|face| {
                (0..3).map(|k| {
                    let (u, v) = (face[k], face[(k + 1) % 3]);
                    edge_sums
                        .get(&(u.min(v), u.max(v)))
                        .copied()
                        .unwrap_or_default()
                })
            })
            .collect::<Vec<_>>();
        let dipoles = bvh.map(dipoles_of).unwrap_or_default();
        let wide_dipoles = bvh
            .map(|bvh| {
                (0..bvh.wide_len())
                    .map(|i| Dipoles4::new(bvh.wide_slots(i), &dipoles))
                    .collect()
            })
            .unwrap_or_default();
        Self {
            mesh,
            face_normals,
            edge_normals,
            vertex_normals,
            bvh,
            dipoles,
            wide_dipoles,
        }
    }

    /// The pseudonormal at feature `feature` of face `face` (not normalised).
    pub fn pseudonormal(&self, face: u32, feature: Feature) -> DVec3 {
        let f = face as usize;
        match feature {
            Feature::Face => self.face_normals[f],
            Feature::Edge(k) => self.edge_normals[3 * f + k as usize],
            Feature::Vertex(k) => self.vertex_normals[self.mesh.faces()[f][k as usize] as usize],
        }
    }

    /// The angle-weighted normal of vertex `v` (not normalised).
    pub fn vertex_normal(&self, v: u32) -> DVec3 {
        self.vertex_normals[v as usize]
    }

    /// Crossings of the ray from `p` along `dir` (brute force over every face).
    pub fn crossings(&self, p: DVec3, dir: DVec3) -> usize {
        (0..self.mesh.face_count())
            .filter(|&f| ray_hits(p, dir, self.mesh.triangle(f)))
            .count()
    }

    /// Exact generalized winding number at `p` (1 inside a closed outward mesh, 0 outside).
    pub fn winding_number(&self, p: DVec3) -> f64 {
        let mut half_angles = AngleSum::ZERO;
        for f in 0..self.mesh.face_count() {
            let (y, x) = half_solid_angle_parts(p, self.mesh.triangle(f));
            half_angles.add(y, x);
        }
        half_angles.total() / (2.0 * PI)
    }

    /// Winding number by dipoles: far nodes as one dipole, near leaves exactly.
    pub fn fast_winding_number(&self, p: DVec3) -> f64 {
        let Some(bvh) = self.bvh else {
            return self.winding_number(p);
        };
        let Some(root) = self.dipoles.first() else {
            return 0.0;
        };
        let r = root.center - p;
        let dist2 = r.length_squared();
        if dist2 > root.far2 {
            return root.normal.dot(r) / (dist2 * dist2.sqrt()) / (4.0 * PI);
        }
        if self.wide_dipoles.is_empty() {
            return self.fast_winding_binary(bvh, p);
        }
        // The same sum over the four-wide copy: four children's far tests and dipole
        // terms at once, half as many nodes to walk. (A binary node that the wide copy
        // collapsed away is never used as a dipole itself: its children are, so the
        // sum is never coarser than the binary walk's.)
        let (mut half_angles, mut dipole) = (AngleSum::ZERO, 0.0);
        let mut stack = NodeStack::default();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &self.wide_dipoles[i as usize];
            let (far, terms) = node.far_terms(p);
            dipole += terms;
            for (slot, far) in node.slots.iter().zip(far) {
                if far {
                    continue;
                }
                match *slot {
                    WideSlot::Empty => {}
                    WideSlot::Node { wide, .. } => stack.push(wide),
                    WideSlot::Triangles { first, count, .. } => {
                        for k in first..first + count {
                            let (y, x) = half_solid_angle_parts(p, bvh.leaf_triangle(k as usize).1);
                            half_angles.add(y, x);
                        }
                    }
                }
            }
        }
        half_angles.total() / (2.0 * PI) + dipole / (4.0 * PI)
    }

    /// The fast winding number over the binary tree (for meshes without the wide copy).
    fn fast_winding_binary(&self, bvh: &Bvh, p: DVec3) -> f64 {
        let nodes = bvh.nodes();
        // Half solid angles of the near triangles, and dipole terms (divided by 4π
        // once at the end).
        let (mut half_angles, mut dipole) = (AngleSum::ZERO, 0.0);
        let mut stack = NodeStack::default();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &nodes[i as usize];
            let d = &self.dipoles[i as usize];
            let r = d.center - p;
            let dist2 = r.length_squared();
            if dist2 > d.far2 {
                dipole += d.normal.dot(r) / (dist2 * dist2.sqrt());
                continue;
            }
            if node.is_leaf() {
                let first = node.start_or_right as usize;
                for k in first..first + node.count as usize {
                    let (y, x) = half_solid_angle_parts(p, bvh.leaf_triangle(k).1);
                    half_angles.add(y, x);
                }
            } else {
                stack.push(i + 1);
                stack.push(node.start_or_right);
            }
        }
        half_angles.total() / (2.0 * PI) + dipole / (4.0 * PI)
    }

    /// Whether `p` is inside by `sign`; `closest` is the closest face and feature (for
    /// `Pseudonormal`) and the closest point.
    pub fn is_inside(&self, sign: Sign, p: DVec3, closest: Option<(u32, Feature, DVec3)>) -> bool {
        match sign {
            Sign::None => false,
            Sign::RayParity => self.crossings(p, RAYS[0]) % 2 == 1,
            Sign::RayVote => {
                RAYS.iter()
                    .filter(|d| self.crossings(p, **d) % 2 == 1)
                    .count()
                    >= 2
            }
            Sign::Pseudonormal => closest.is_some_and(|(face, feature, point)| {
                (p - point).dot(self.pseudonormal(face, feature)) < 0.0
            }),
            Sign::WindingNumber => self.winding_number(p) > 0.5,
            Sign::FastWinding => self.fast_winding_number(p) > 0.5,
        }
    }
}

/// Dipoles for every node, children before parents (nodes are in depth-first order).
fn dipoles_of(bvh: &Bvh) -> Vec<Dipole> {
    let nodes = bvh.nodes();
    let mut area_normal = vec![DVec3::ZERO; nodes.len()];
    let mut weighted_center = vec![DVec3::ZERO; nodes.len()];
    let mut area = vec![0.0; nodes.len()];
    for i in (0..nodes.len()).rev() {
        let node = &nodes[i];
        if node.is_leaf() {
            let first = node.start_or_right as usize;
            for k in first..first + node.count as usize {
                let t = bvh.leaf_triangle(k).1;
                let cross = (t[1] - t[0]).cross(t[2] - t[0]);
                let a = cross.length() * 0.5;
                area_normal[i] += cross * 0.5;
                weighted_center[i] += (t[0] + t[1] + t[2]) / 3.0 * a;
                area[i] += a;
            }
        } else {
            for c in [i + 1, node.start_or_right as usize] {
                let (n, w, a) = (area_normal[c], weighted_center[c], area[c]);
                area_normal[i] += n;
                weighted_center[i] += w;
                area[i] += a;
            }
        }
    }
    (0..nodes.len())
        .map(|i| {
            let node = &nodes[i];
            let center = if area[i] > 0.0 {
                weighted_center[i] / area[i]
            } else {
                (node.min + node.max) * 0.5
            };
            // The box's farthest corner from the centre bounds every triangle corner.
            // (A radius over the corners themselves is tighter, and about 7 % faster
            // near the surface, but with β = 2 it flips 34 more samples of the open
            // cube's plane in lesson B1 against the exact winding number.)
            let far = (center - node.min).abs().max((node.max - center).abs());
            Dipole {
                normal: area_normal[i],
                center,
                far2: FAST_WINDING_BETA * FAST_WINDING_BETA * far.length_squared(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wide_and_binary_walks_approximate_the_winding_number() {
        use crate::mesh::procedural;
        for mesh in [
            procedural::bumpy(),
            procedural::torus(),
            procedural::skittle(),
        ] {
            let bvh = Bvh::new(&mesh);
            let signer = Signer::new(&mesh, Some(&bvh));
            assert!(!signer.wide_dipoles.is_empty());
            let b = mesh.bounding_box();
            let mut random = crate::sdf::UnitRandom::new(5);
            let (mut wide_error, mut binary_error) = (0.0, 0.0);
            for _ in 0..300 {
                let t = DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
                let p = b.min + (b.max - b.min) * (t * 1.4 - DVec3::splat(0.2));
                let wide = signer.fast_winding_number(p);
                let binary = signer.fast_winding_binary(&bvh, p);
                let exact = signer.winding_number(p);
                // First order at β = 2: a few hundredths at worst, never near ½ here.
                assert!(
                    (wide - exact).abs() < 0.1,
                    "wide {wide} vs exact {exact} at {p}"
                );
                assert!(
                    (binary - exact).abs() < 0.1,
                    "binary {binary} vs {exact} at {p}"
                );
                assert_eq!(wide > 0.5, exact > 0.5, "at {p}");
                wide_error += (wide - exact).abs() / 300.0;
                binary_error += (binary - exact).abs() / 300.0;
            }
            // The wide walk never uses a coarser node than the binary one.
            assert!(wide_error <= binary_error, "{wide_error} vs {binary_error}");
            assert!(wide_error < 0.05, "{wide_error}");
        }
    }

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
