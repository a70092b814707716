//! Proxies that stand in for body 1 in a collision query, as in the lab plus one: a
//! bounding sphere, an axis-aligned box recomputed from the moving vertices, a box
//! fixed in the body frame along the vertices' principal axes, or the mesh itself.
//! Each contains body 1, so none can touch body 2 later than the mesh does.

use serde::Serialize;

use crate::math::{Aabb, DMat3, DVec3};
use crate::mesh::{MeshError, TriMesh};
use crate::spatial::Bvh;

use super::body::Body;
use super::motion::Pose;
use crate::mesh::vertex_mean;

crate::id_enum! {
    /// Which proxy stands in for body 1.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
    #[serde(rename_all = "kebab-case")]
    pub enum ProxyKind {
        /// Centre = the vertices' centroid, radius = the farthest vertex; SDF `|p − c| − r`.
        Sphere = "sphere",
        /// The box of the moving vertices, recomputed at each time (the lab's).
        Aabb = "aabb",
        /// A box fixed in the body frame along the principal axes of the vertices'
        /// covariance.
        Obb = "obb",
        /// The mesh itself.
        Mesh = "mesh",
    }
}

/// A box: centre, axes (unit columns) and half extents along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxShape {
    /// Centre.
    pub center: DVec3,
    /// Unit axes as columns (the identity for an axis-aligned box).
    pub axes: DMat3,
    /// Half extents along the axes.
    pub half: DVec3,
}

impl BoxShape {
    /// The axis-aligned box `b`.
    pub fn from_aabb(b: &Aabb) -> Self {
        Self {
            center: b.center(),
            axes: DMat3::IDENTITY,
            half: (b.max - b.min) * 0.5,
        }
    }

    /// The eight corners (bit 0: +x, bit 1: +y, bit 2: +z of the box's axes).
    pub fn corners(&self) -> [DVec3; 8] {
        std::array::from_fn(|i| {
            let s = DVec3::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            );
            self.center + self.axes * (s * self.half)
        })
    }

    /// Signed distance from `p` to the solid box (negative inside) and the closest
    /// point of its surface: per axis, which of the 26 face, edge and corner regions
    /// `p` is in follows from clamping.
    pub fn signed_distance(&self, p: DVec3) -> (f64, DVec3) {
        let local = self.axes.transpose() * (p - self.center);
        let q = local.abs() - self.half;
        if q.max_element() > 0.0 {
            let clamped = local.clamp(-self.half, self.half);
            let d = q.max(DVec3::ZERO).length();
            return (d, self.center + self.axes * clamped);
        }
        // Inside: the nearest face.
        let axis = if q.x >= q.y && q.x >= q.z {
            0
        } else if q.y >= q.z {
            1
        } else {
            2
        };
        let mut on = local;
        on[axis] = self.half[axis] * local[axis].signum();
        if local[axis] == 0.0 {
            on[axis] = self.half[axis];
        }
        (q.max_element(), self.center + self.axes * on)
    }

    /// The box as 12 outward (counter-clockwise) triangles (an error only when a
    /// corner lies beyond the mesh coordinate limit).
    pub fn mesh(&self) -> Result<TriMesh, MeshError> {
        const QUADS: [[u32; 4]; 6] = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let faces = QUADS
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect();
        TriMesh::new(self.corners().to_vec(), faces)
    }
}

/// The proxy built for body 1.
#[derive(Debug)]
pub enum Proxy {
    /// Body-frame sphere.
    Sphere {
        /// Centre (body frame).
        center: DVec3,
        /// Radius.
        radius: f64,
    },
    /// Recomputed from the world vertices at each time.
    Aabb,
    /// Body-frame box with its triangles and tree.
    Obb {
        /// The box (body frame).
        shape: BoxShape,
        /// Its 12 triangles' tree.
        bvh: Box<Bvh>,
    },
    /// The mesh itself (body 1's own tree).
    Mesh,
}

impl Proxy {
    /// The proxy of `kind` around `body`.
    pub fn new(kind: ProxyKind, body: &Body) -> Result<Self, MeshError> {
        let points = body.mesh.positions();
        match kind {
            ProxyKind::Sphere => {
                let center = vertex_mean(points);
                let radius = points
                    .iter()
                    .map(|p| p.distance(center))
                    .fold(0.0, f64::max);
                Ok(Self::Sphere { center, radius })
            }
            ProxyKind::Aabb => Ok(Self::Aabb),
            ProxyKind::Obb => {
                let shape = principal_box(points);
                let bvh = Box::new(Bvh::new(&shape.mesh()?));
                Ok(Self::Obb { shape, bvh })
            }
            ProxyKind::Mesh => Ok(Self::Mesh),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> ProxyKind {
        match self {
            Self::Sphere { .. } => ProxyKind::Sphere,
            Self::Aabb => ProxyKind::Aabb,
            Self::Obb { .. } => ProxyKind::Obb,
            Self::Mesh => ProxyKind::Mesh,
        }
    }

    /// A bound on the speed of any point of the proxy relative to a frame that
    /// translates with body 2's pivot, plus body 2's own turning: with
    /// ΔU = U1 − U2, r the farthest proxy point from what body 1 turns about (its
    /// fixed axis when it has one, else its pivot: [`BodyMotion::reach`]) and ω the
    /// angular speed bounds, `|ΔU| + ω1 r1 + ω2 r2` for a proxy fixed to body 1; an
    /// AABB recomputed from moving vertices moves no faster than √3 times its fastest
    /// vertex (each face follows one vertex's coordinate), so
    /// `√3 (|ΔU| + ω1 r1) + ω2 r2`.
    ///
    /// [`BodyMotion::reach`]: super::BodyMotion::reach
    pub fn approach_speed_bound(&self, body1: &Body, body2: &Body) -> f64 {
        let du = (body1.motion.velocity - body2.motion.velocity).length();
        let w1 = body1.motion.angular_speed_bound();
        let w2 = body2.motion.angular_speed_bound();
        let r2 = body2.radius_of_turn;
        match self {
            Self::Aabb => 3.0_f64.sqrt() * (du + w1 * body1.radius_of_turn) + w2 * r2,
            _ => du + w1 * self.radius_of_turn(body1) + w2 * r2,
        }
    }

    /// The largest reach ([`BodyMotion::reach`]) of a point of a proxy fixed to body
    /// 1: the sphere's centre's plus its radius; the box's at a corner (the box is
    /// convex and the reach a convex function); the mesh's at a vertex. For the AABB,
    /// which is not fixed to the body, body 1's own.
    ///
    /// [`BodyMotion::reach`]: super::BodyMotion::reach
    pub fn radius_of_turn(&self, body1: &Body) -> f64 {
        let reach = |p: DVec3| body1.motion.reach(p);
        match self {
            Self::Sphere { center, radius } => reach(*center) + radius,
            Self::Obb { shape, .. } => shape
                .corners()
                .iter()
                .map(|c| reach(*c))
                .fold(0.0, f64::max),
            Self::Mesh | Self::Aabb => body1.radius_of_turn,
        }
    }

    /// The proxy's triangle tree (in body 1's frame) when it moves rigidly with body 1:
    /// the fixed box's, or body 1's own for the mesh; None for the sphere and the
    /// recomputed AABB.
    pub fn rigid_tree<'b>(&'b self, body1: &'b Body) -> Option<&'b Bvh> {
        match self {
            Self::Obb { bvh, .. } => Some(bvh),
            Self::Mesh => Some(&body1.bvh),
            Self::Sphere { .. } | Self::Aabb => None,
        }
    }

    /// The radius of a ball about body 1's pivot that holds the proxy at all times:
    /// the farthest proxy point for a proxy fixed to body 1; √3 times body 1's radius
    /// for the AABB (the box of points within r of the pivot lies in the cube of
    /// half side r about it).
    pub fn radius_about_pivot(&self, body1: &Body) -> f64 {
        let pivot = body1.motion.pivot();
        match self {
            Self::Sphere { center, radius } => center.distance(pivot) + radius,
            Self::Obb { shape, .. } => shape
                .corners()
                .iter()
                .map(|c| c.distance(pivot))
                .fold(0.0, f64::max),
            Self::Mesh => body1.radius_about_pivot,
            Self::Aabb => 3.0_f64.sqrt() * body1.radius_about_pivot,
        }
    }

    /// The world box of body 1's vertices at `t` (the AABB proxy).
    pub fn world_aabb(body1: &Body, t: f64) -> BoxShape {
        let pose = body1.pose(t);
        let b = body1
            .mesh
            .positions()
            .iter()
            .fold(Aabb::EMPTY, |b, p| b.including(pose.apply(*p)));
        BoxShape::from_aabb(&b)
    }

    /// The proxy placed at time `t`: body 1's pose (and, for the AABB, the box of
    /// the moving vertices) computed once, for the many points a vertex test asks.
    pub fn placed<'p>(&'p self, body1: &'p Body, t: f64) -> PlacedProxy<'p> {
        let pose = body1.pose(t);
        let shape = match self {
            Self::Sphere { center, radius } => Placed::Sphere {
                center: pose.apply(*center),
                radius: *radius,
            },
            Self::Aabb => Placed::WorldBox(Self::world_aabb(body1, t)),
            Self::Obb { shape, .. } => Placed::BodyBox(shape),
            Self::Mesh => Placed::Mesh,
        };
        PlacedProxy { body1, pose, shape }
    }

    /// The proxy's own corner points in world coordinates at `t` (the points the
    /// lab's vertex test checks against body 2): the mesh's vertices, a box's eight
    /// corners, none for a sphere.
    pub fn world_points(&self, body1: &Body, t: f64) -> Vec<DVec3> {
        let pose = body1.pose(t);
        match self {
            Self::Sphere { .. } => Vec::new(),
            Self::Aabb => Self::world_aabb(body1, t).corners().to_vec(),
            Self::Obb { shape, .. } => shape.corners().iter().map(|c| pose.apply(*c)).collect(),
            Self::Mesh => body1.world_vertices(t),
        }
    }

    /// The proxy's surface in world coordinates at `t`, for drawing (a sphere as an
    /// icosphere of level 2).
    pub fn world_mesh(&self, body1: &Body, t: f64) -> Result<TriMesh, MeshError> {
        let pose = body1.pose(t);
        let placed = |mesh: TriMesh, pose: &Pose| {
            let positions = mesh.positions().iter().map(|p| pose.apply(*p)).collect();
            mesh.with_positions(positions)
        };
        match self {
            Self::Sphere { center, radius } => {
                let unit = crate::mesh::procedural::icosphere(2);
                let positions = unit
                    .positions()
                    .iter()
                    .map(|p| *center + *p * *radius)
                    .collect();
                placed(unit.with_positions(positions)?, &pose)
            }
            Self::Aabb => Self::world_aabb(body1, t).mesh(),
            Self::Obb { shape, .. } => placed(shape.mesh()?, &pose),
            Self::Mesh => placed((*body1.mesh).clone(), &pose),
        }
    }
}

/// A proxy at one time ([`Proxy::placed`]).
#[derive(Debug)]
pub struct PlacedProxy<'p> {
    body1: &'p Body,
    pose: Pose,
    shape: Placed<'p>,
}

/// What a placed proxy tests against.
#[derive(Debug)]
enum Placed<'p> {
    /// The world sphere.
    Sphere { center: DVec3, radius: f64 },
    /// The world box of the moving vertices.
    WorldBox(BoxShape),
    /// A box fixed in the body frame.
    BodyBox(&'p BoxShape),
    /// Body 1's mesh.
    Mesh,
}

impl PlacedProxy<'_> {
    /// Signed distance from world point `p` to the proxy (negative inside) and the
    /// closest world point of its surface. The mesh proxy uses body 1's tree and its
    /// pseudonormal sign (`signer`).
    pub fn signed_distance(&self, signer: &crate::sdf::Signer<'_>, p: DVec3) -> (f64, DVec3) {
        match &self.shape {
            Placed::Sphere { center, radius } => {
                let d = p - *center;
                let len = d.length();
                let dir = if len > 0.0 { d / len } else { DVec3::X };
                (len - radius, *center + dir * *radius)
            }
            Placed::WorldBox(shape) => shape.signed_distance(p),
            Placed::BodyBox(shape) => {
                let (d, q) = shape.signed_distance(self.pose.inverse().apply(p));
                (d, self.pose.apply(q))
            }
            Placed::Mesh => body_signed_distance(self.body1, signer, &self.pose, p),
        }
    }
}

/// Signed distance from world `p` to `body`'s surface at `pose` (negative inside,
/// by the pseudonormal of the closest feature) and the closest world point.
pub fn body_signed_distance(
    body: &Body,
    signer: &crate::sdf::Signer<'_>,
    pose: &Pose,
    p: DVec3,
) -> (f64, DVec3) {
    let local = pose.inverse().apply(p);
    match body.bvh.closest(local) {
        Some(hit) => {
            let d = hit.closest.distance_squared.sqrt();
            let inside = signer.is_inside(
                crate::sdf::Sign::Pseudonormal,
                local,
                Some((hit.face, hit.closest.feature, hit.closest.point)),
            );
            (if inside { -d } else { d }, pose.apply(hit.closest.point))
        }
        None => (f64::INFINITY, p),
    }
}

/// The box along the principal axes of the points' covariance that holds them all.
pub fn principal_box(points: &[DVec3]) -> BoxShape {
    let cov = crate::geometry::scatter(points, vertex_mean(points));
    // A scatter whose solve does not converge (pathological input) gets the box of
    // the world axes, which still holds every point.
    let eigen = crate::geometry::symmetric_eigen(cov);
    let col = |k: usize| match &eigen {
        Some(e) => {
            let v = e.eigenvectors.column(k);
            DVec3::new(v[0], v[1], v[2]).normalize_or(DVec3::X)
        }
        None => DVec3::AXES[k],
    };
    let (a, b) = (col(0), col(1));
    // A right-handed, exactly orthonormal frame.
    let b = (b - a * a.dot(b)).normalize_or(a.any_orthonormal_vector());
    let c = a.cross(b);
    let axes = DMat3::from_cols(a, b, c);
    let local = points
        .iter()
        .fold(Aabb::EMPTY, |acc, p| acc.including(axes.transpose() * *p));
    BoxShape {
        center: axes * local.center(),
        axes,
        half: (local.max - local.min) * 0.5,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_signed_distance_in_face_edge_corner_and_inside_regions() {
        let b = BoxShape {
            center: DVec3::new(1.0, 0.0, 0.0),
            axes: DMat3::IDENTITY,
            half: DVec3::new(1.0, 2.0, 3.0),
        };
        let (d, q) = b.signed_distance(DVec3::new(3.5, 0.0, 0.0));
        assert_eq!((d, q), (1.5, DVec3::new(2.0, 0.0, 0.0)));
        let (d, _) = b.signed_distance(DVec3::new(3.0, 3.0, 0.0));
        assert!((d - 2.0_f64.sqrt()).abs() < 1e-15);
        let (d, _) = b.signed_distance(DVec3::new(3.0, 3.0, 4.0));
        assert!((d - 3.0_f64.sqrt()).abs() < 1e-15);
        let (d, q) = b.signed_distance(DVec3::new(1.5, 0.0, 0.0));
        assert_eq!((d, q), (-0.5, DVec3::new(2.0, 0.0, 0.0)));
        // The box mesh is closed and outward with volume 8 · 6 = 48.
        let m = b.mesh().unwrap_or_else(|e| panic!("{e}"));
        let r = crate::mesh::health_report(&m);
        assert!(r.is_closed && r.is_oriented && (r.volume - 48.0).abs() < 1e-12);
    }

    #[test]
    fn the_principal_box_holds_every_point_and_fits_a_rotated_box() {
        let axes = super::super::motion::euler_xyz(DVec3::new(0.4, 0.9, -0.3));
        let shape = BoxShape {
            center: DVec3::new(0.5, -1.0, 2.0),
            axes,
            half: DVec3::new(3.0, 1.0, 0.5),
        };
        let corners = shape.corners();
        let fitted = principal_box(&corners);
        for c in corners {
            assert!(fitted.signed_distance(c).0 <= 1e-12);
        }
        let volume = |b: &BoxShape| 8.0 * b.half.x * b.half.y * b.half.z;
        assert!((volume(&fitted) - volume(&shape)).abs() < 1e-9);
    }
}
