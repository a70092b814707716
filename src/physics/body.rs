//! A rigid body: its mesh in the body frame, the trees and signs built over it once,
//! its mass properties and its motion.

use std::sync::Arc;

use crate::math::{DMat3, DVec3};
use crate::mesh::vertex_mean;
use crate::mesh::{TriMesh, health_report};
use crate::sdf::Signer;
use crate::spatial::Bvh;

use super::mass::{MassProperties, mass_properties_unchecked, solid_problem};
use super::motion::{BodyMotion, Pose};

/// One body of a scenario, ready for queries.
pub struct Body {
    /// The mesh in the body frame (the file's vertices times the scenario's scale).
    pub mesh: Arc<TriMesh>,
    /// Where it came from (`builtin:bumpy`, a path), for reports.
    pub mesh_name: String,
    /// The BVH over the body-frame triangles.
    pub bvh: Bvh,
    /// Mass properties at density 1 (None when the mesh is not a solid).
    pub mass_properties: Option<MassProperties>,
    /// Why the mesh is not a solid, when it is not.
    pub solid_problem: Option<String>,
    /// Density (mass per unit volume).
    pub density: f64,
    /// The motion.
    pub motion: BodyMotion,
    /// The largest distance of a vertex from the motion's pivot.
    pub radius_about_pivot: f64,
    /// The largest [`BodyMotion::reach`] of a vertex: its distance from the fixed
    /// rotation axis when there is one, else `radius_about_pivot`. The body's points
    /// move at most `|U| + angular_speed_bound() · radius_of_turn`. Worked out from
    /// `motion` when the body is built (like `radius_about_pivot`): a query for
    /// another motion needs a body built with it ([`Body::new`]), not `motion`
    /// changed in place.
    pub radius_of_turn: f64,
    /// One vertex of each connected component of the mesh
    /// ([`crate::mesh::component_roots`]): what the test of one body inside the other
    /// at the start checks, as surfaces that do not cross leave each component wholly
    /// inside or outside.
    pub component_roots: Vec<u32>,
}

impl std::fmt::Debug for Body {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Body")
            .field("mesh_name", &self.mesh_name)
            .field("faces", &self.mesh.face_count())
            .field("motion", &self.motion)
            .finish_non_exhaustive()
    }
}

impl Body {
    /// A body from its body-frame mesh. `motion.center_of_mass` is replaced by the
    /// solid centre of mass (the vertices' mean for a mesh that is not a solid).
    pub fn new(
        mesh: Arc<TriMesh>,
        mesh_name: String,
        density: f64,
        mut motion: BodyMotion,
    ) -> Self {
        let report = health_report(&mesh);
        let solid_problem = solid_problem(&report);
        let mass_properties = solid_problem
            .is_none()
            .then(|| mass_properties_unchecked(&mesh));
        motion.center_of_mass = match &mass_properties {
            Some(mp) => mp.center(),
            None => vertex_mean(mesh.positions()),
        };
        // A free motion turns by its inertia: the solid's, else (a mesh that is not a
        // solid) that of equal point masses at the vertices about their mean.
        let inertia = match &mass_properties {
            Some(mp) => mp.inertia_matrix(),
            None => super::mass::point_mass_inertia(mesh.positions(), 1.0),
        };
        let motion = motion.with_inertia(inertia);
        let pivot = motion.pivot();
        let radius_about_pivot = mesh
            .positions()
            .iter()
            .map(|p| p.distance(pivot))
            .fold(0.0, f64::max);
        let radius_of_turn = mesh
            .positions()
            .iter()
            .map(|p| motion.reach(*p))
            .fold(0.0, f64::max);
        let bvh = Bvh::new(&mesh);
        let component_roots = crate::mesh::component_roots(&mesh);
        Self {
            component_roots,
            mesh,
            mesh_name,
            bvh,
            mass_properties,
            solid_problem,
            density,
            motion,
            radius_about_pivot,
            radius_of_turn,
        }
    }

    /// The pose at `t`.
    pub fn pose(&self, t: f64) -> Pose {
        self.motion.world_from_body(t)
    }

    /// The mass (density × volume; the vertices' count × density for a mesh that is
    /// not a solid is meaningless, so None).
    pub fn mass(&self) -> Option<f64> {
        self.mass_properties.map(|mp| mp.volume * self.density)
    }

    /// The body-frame inertia about the centre of mass at the body's density.
    pub fn inertia(&self) -> Option<DMat3> {
        self.mass_properties
            .map(|mp| mp.inertia_matrix() * self.density)
    }

    /// The sign helper over the body's mesh (its pseudonormals are computed per call:
    /// build it once per query, not per iteration).
    pub fn signer(&self) -> Signer<'_> {
        Signer::new(&self.mesh, Some(&self.bvh))
    }

    /// The world positions at `t` of [`Body::component_roots`].
    pub fn world_component_roots(&self, t: f64) -> Vec<DVec3> {
        let pose = self.pose(t);
        (self.component_roots.iter())
            .map(|&v| pose.apply(self.mesh.positions()[v as usize]))
            .collect()
    }

    /// The world positions of the vertices at `t`.
    pub fn world_vertices(&self, t: f64) -> Vec<DVec3> {
        let pose = self.pose(t);
        self.mesh
            .positions()
            .iter()
            .map(|p| pose.apply(*p))
            .collect()
    }

    /// The bounding-box diagonal of the body-frame mesh.
    pub fn diagonal(&self) -> f64 {
        self.mesh.bounding_box().diagonal()
    }
}
