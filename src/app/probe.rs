//! The probe: click a sample of a plane in the viewport to see, for the scene's first
//! mesh, its closest point, the feature it lies on, the pseudonormal there, the
//! crossings of the lab's ray and the winding number.

use std::sync::Arc;

use crate::lessons::Scene;
use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::sdf::{Feature, Signer};
use crate::spatial::Bvh;

/// What the probe found at one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeInfo {
    /// The sample's position.
    pub point: DVec3,
    /// The plane's value there.
    pub value: f64,
    /// Grid indices (i, j) of the sample.
    pub cell: [usize; 2],
    /// Closest point on the mesh.
    pub closest: DVec3,
    /// The feature it lies on.
    pub feature: Feature,
    /// The face.
    pub face: u32,
    /// Exact unsigned distance.
    pub distance: f64,
    /// The (unit) pseudonormal at the closest feature.
    pub pseudonormal: DVec3,
    /// Crossings of the lab's ray (odd = inside by parity).
    pub crossings: usize,
    /// Generalized winding number (≈ 1 inside, 0 outside).
    pub winding: f64,
}

/// The sample of the first plane under a world ray, if the ray hits the plane inside it.
pub fn pick_sample(scene: &Scene, origin: DVec3, dir: DVec3) -> Option<(DVec3, [usize; 2], f64)> {
    let plane = scene.planes.first()?;
    let normal = plane.u.cross(plane.v);
    let denom = dir.dot(normal);
    if denom.abs() < 1e-300 {
        return None;
    }
    let t = (plane.origin - origin).dot(normal) / denom;
    if t < 0.0 {
        return None;
    }
    let hit = origin + dir * t - plane.origin;
    let (s, r) = (
        hit.dot(plane.u) / plane.u.length_squared(),
        hit.dot(plane.v) / plane.v.length_squared(),
    );
    if !(0.0..=1.0).contains(&s) || !(0.0..=1.0).contains(&r) {
        return None;
    }
    let [nu, nv] = plane.resolution;
    let i = (s * (nu - 1) as f64).round() as usize;
    let j = (r * (nv - 1) as f64).round() as usize;
    let point = plane.origin
        + plane.u * (i as f64 / (nu - 1) as f64)
        + plane.v * (j as f64 / (nv - 1) as f64);
    Some((point, [i, j], *plane.values.get(j * nu + i)?))
}

/// Keeps the BVH of the mesh last probed.
#[derive(Default)]
pub struct Prober {
    cached: Option<(Arc<TriMesh>, Bvh)>,
}

impl Prober {
    /// Probes the first mesh of `scene` at the plane sample under the ray.
    pub fn probe(&mut self, scene: &Scene, origin: DVec3, dir: DVec3) -> Option<ProbeInfo> {
        let (point, cell, value) = pick_sample(scene, origin, dir)?;
        let mesh = &scene.meshes.first()?.mesh;
        if !self
            .cached
            .as_ref()
            .is_some_and(|(m, _)| Arc::ptr_eq(m, mesh))
        {
            self.cached = Some((Arc::clone(mesh), Bvh::new(mesh)));
        }
        let (mesh, bvh) = self.cached.as_ref()?;
        let hit = bvh.closest(point)?;
        let signer = Signer::new(mesh, Some(bvh));
        Some(ProbeInfo {
            point,
            value,
            cell,
            closest: hit.closest.point,
            feature: hit.closest.feature,
            face: hit.face,
            distance: hit.closest.distance_squared.sqrt(),
            pseudonormal: signer
                .pseudonormal(hit.face, hit.closest.feature)
                .normalize_or_zero(),
            crossings: signer.crossings(point, crate::sdf::PARITY_RAY),
            winding: signer.winding_number(point),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lessons::{SamplePlane, SceneMesh};
    use crate::mesh::procedural;

    #[test]
    fn probing_the_cube_centre() {
        let cube = Arc::new(procedural::cube());
        let scene = Scene {
            meshes: vec![SceneMesh {
                name: "cube".into(),
                mesh: Arc::clone(&cube),
                scalars: None,
                world_from_body: crate::math::DMat4::IDENTITY,
            }],
            planes: vec![SamplePlane {
                name: "sdf".into(),
                origin: DVec3::new(-2.0, 0.0, -2.0),
                u: DVec3::new(4.0, 0.0, 0.0),
                v: DVec3::new(0.0, 0.0, 4.0),
                resolution: [5, 5],
                values: (0..25).map(f64::from).collect(),
                is_signed: true,
            }],
            ..Default::default()
        };
        let mut prober = Prober::default();
        // Looking straight down at the plane's centre.
        let info = prober
            .probe(&scene, DVec3::new(0.1, 5.0, -0.1), -DVec3::Y)
            .unwrap();
        assert_eq!(info.cell, [2, 2]);
        assert_eq!(info.value, 12.0);
        assert_eq!(info.point, DVec3::ZERO);
        assert!((info.distance - 1.0).abs() < 1e-12);
        assert_eq!(info.crossings % 2, 1, "the centre is inside by parity");
        assert!((info.winding - 1.0).abs() < 1e-9);
        assert!(
            prober
                .probe(&scene, DVec3::new(9.0, 5.0, 0.0), -DVec3::Y)
                .is_none()
        );
    }
}
