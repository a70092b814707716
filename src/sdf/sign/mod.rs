//! Inside/outside tests for signed distance (negative inside), one file per method:
//! one ray's crossing parity (the lab's method) and a vote of three rays ([`ray`]),
//! angle-weighted pseudonormals [Bærentzen & Aanæs 2005] ([`pseudonormal`]), the
//! generalized winding number [Jacobson et al. 2013] ([`winding`]) and its
//! hierarchical dipole approximation [Barill et al. 2018] ([`fast_winding`]).

mod fast_winding;
mod pseudonormal;
mod ray;
mod winding;

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::primitives::Feature;
use crate::spatial::Bvh;

pub use fast_winding::FAST_WINDING_BETA;
pub use ray::PARITY_RAY;

crate::id_enum! {
    /// How the sign of the distance is decided.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    pub enum Sign {
        /// Unsigned distance.
        None = "none",
        /// One ray, odd number of crossings = inside (the lab's method; fails on grazing rays
        /// and open meshes).
        RayParity = "parity",
        /// Three rays, majority of parities.
        RayVote = "vote",
        /// The angle-weighted pseudonormal at the closest feature [Bærentzen & Aanæs 2005].
        Pseudonormal = "pseudonormal",
        /// Generalized winding number, exact sum of solid angles; inside when w > ½.
        WindingNumber = "winding",
        /// Winding number by a hierarchical dipole approximation over the BVH.
        FastWinding = "fast-winding",
    }
}

/// Precomputed data for every sign method over one mesh.
pub struct Signer<'a> {
    mesh: &'a TriMesh,
    pseudonormals: pseudonormal::Pseudonormals,
    /// The BVH and its dipoles, when one was given.
    bvh: Option<&'a Bvh>,
    fast: Option<fast_winding::FastWinding>,
}

impl std::fmt::Debug for Signer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Signer")
            .field("faces", &self.mesh.face_count())
            .finish_non_exhaustive()
    }
}

impl<'a> Signer<'a> {
    /// Precomputes normals; `bvh` (built over the same mesh) enables `FastWinding`.
    pub fn new(mesh: &'a TriMesh, bvh: Option<&'a Bvh>) -> Self {
        Self {
            mesh,
            pseudonormals: pseudonormal::Pseudonormals::new(mesh),
            bvh,
            fast: bvh.map(fast_winding::FastWinding::new),
        }
    }

    /// The pseudonormal at feature `feature` of face `face` (not normalised).
    pub fn pseudonormal(&self, face: u32, feature: Feature) -> DVec3 {
        self.pseudonormals.at(self.mesh, face, feature)
    }

    /// The angle-weighted normal of vertex `v` (not normalised).
    pub fn vertex_normal(&self, v: u32) -> DVec3 {
        self.pseudonormals.vertex(v)
    }

    /// Crossings of the ray from `p` along `dir` (brute force over every face).
    pub fn crossings(&self, p: DVec3, dir: DVec3) -> usize {
        ray::crossings(self.mesh, p, dir)
    }

    /// Exact generalized winding number at `p` (1 inside a closed outward mesh, 0 outside).
    pub fn winding_number(&self, p: DVec3) -> f64 {
        winding::winding_number(self.mesh, p)
    }

    /// Winding number by dipoles over the BVH (the exact one without a BVH).
    pub fn fast_winding_number(&self, p: DVec3) -> f64 {
        match (self.bvh, &self.fast) {
            (Some(bvh), Some(fast)) => fast.winding_number(bvh, p),
            _ => self.winding_number(p),
        }
    }

    /// Whether `p` is inside by `sign`; `closest` is the closest face and feature (for
    /// `Pseudonormal`) and the closest point.
    pub fn is_inside(&self, sign: Sign, p: DVec3, closest: Option<(u32, Feature, DVec3)>) -> bool {
        match sign {
            Sign::None => false,
            Sign::RayParity => ray::inside_by_parity(self.mesh, p),
            Sign::RayVote => ray::inside_by_vote(self.mesh, p),
            Sign::Pseudonormal => closest.is_some_and(|(face, feature, point)| {
                (p - point).dot(self.pseudonormal(face, feature)) < 0.0
            }),
            Sign::WindingNumber => self.winding_number(p) > 0.5,
            Sign::FastWinding => self.fast_winding_number(p) > 0.5,
        }
    }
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
            assert!(signer.fast.as_ref().unwrap().has_wide());
            let b = mesh.bounding_box();
            let mut random = crate::math::UnitRandom::new(5);
            let (mut wide_error, mut binary_error) = (0.0, 0.0);
            for _ in 0..300 {
                let t = DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
                let p = b.min + (b.max - b.min) * (t * 1.4 - DVec3::splat(0.2));
                let wide = signer.fast_winding_number(p);
                let binary = signer.fast.as_ref().unwrap().winding_number_binary(&bvh, p);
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
}
