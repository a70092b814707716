//! What a training step draws from: the surface samples with their normals (the
//! paper's objective) or exact signed distances (the supervised one), and the batches.

use crate::math::{DVec3, UnitRandom};
use crate::mesh::TriMesh;
use crate::sdf::{SdfMethod, Sign, box_queries, signed_distance};

use crate::neural::NeuralError;
use crate::neural::model::Normalization;

use super::*;

/// What the samples are drawn from.
#[derive(Debug, Clone)]
pub enum TrainData {
    /// A mesh, as an oriented point cloud (`siren`) or with a pool of exact distances
    /// (`supervised`), in network coordinates.
    Mesh(MeshSamples),
    /// The PyTorch peer's benchmark data: a sphere of this radius about the origin in
    /// [−1, 1]³ (its exact distance is |x| − r).
    Sphere {
        /// The radius, in network coordinates.
        radius: f64,
    },
}

/// A mesh's samples in network coordinates.
#[derive(Debug, Clone)]
pub struct MeshSamples {
    triangles: Vec<[DVec3; 3]>,
    normals: Vec<DVec3>,
    /// Cumulative face areas, for area-weighted sampling.
    cumulative_area: Vec<f64>,
    /// `supervised` only: points with their exact signed distance (network units).
    pool: Vec<(DVec3, f64)>,
    /// How many of `pool`'s points are near the surface (the rest are uniform in the box).
    pool_near: usize,
    /// Where off-surface points are drawn: the mesh's box grown by 10 % of its diagonal
    /// on every side (the validation box), in network coordinates, as `(min, max)`.
    off_box: (DVec3, DVec3),
}

/// Pool points for `supervised`, near the surface and in the box alike.
pub(super) const POOL_POINTS: usize = 200_000;

/// `supervised` draws its near-surface points within ± this fraction of the bounding
/// box's diagonal along the face normal (the validation band is ±2 %).
pub const SUPERVISED_BAND: f64 = 0.025;

impl TrainData {
    /// The samples of `mesh` for `objective`; `supervised` computes its pool of exact
    /// distances here (timed by the caller as data preparation, not training).
    pub fn from_mesh(
        mesh: &TriMesh,
        normalization: &Normalization,
        objective: Objective,
        seed: u64,
    ) -> Result<Self, NeuralError> {
        if mesh.face_count() == 0 {
            return Err(NeuralError::Invalid(
                "the mesh has no faces to sample".into(),
            ));
        }
        let mut triangles = Vec::with_capacity(mesh.face_count());
        let mut normals = Vec::with_capacity(mesh.face_count());
        let mut cumulative_area = Vec::with_capacity(mesh.face_count());
        let mut total = 0.0;
        for f in 0..mesh.face_count() {
            let t = mesh.triangle(f).map(|p| normalization.to_net(p));
            let cross = (t[1] - t[0]).cross(t[2] - t[0]);
            total += 0.5 * cross.length();
            triangles.push(t);
            normals.push(cross.normalize_or_zero());
            cumulative_area.push(total);
        }
        if total.is_nan() || total <= 0.0 {
            return Err(NeuralError::Invalid(
                "the mesh has zero surface area: there is no surface to learn".into(),
            ));
        }
        // Off-surface points fill the validation box (the reference code uses
        // [−1, 1]³, which leaves the margin around the mesh untrained).
        let bounds = mesh.bounding_box();
        let pad = DVec3::splat(0.1 * bounds.diagonal());
        let off_box = (
            normalization.to_net(bounds.min - pad),
            normalization.to_net(bounds.max + pad),
        );
        let mut samples = MeshSamples {
            triangles,
            normals,
            cumulative_area,
            pool: Vec::new(),
            pool_near: 0,
            off_box,
        };
        if objective == Objective::Supervised {
            let mut random = UnitRandom::new(seed ^ 0x706f_6f6c);
            let diag = mesh.bounding_box().diagonal();
            let mut points: Vec<DVec3> = (0..POOL_POINTS)
                .map(|_| {
                    let (p, n) = samples.surface_point(&mut random);
                    let offset = (2.0 * random.next_f64() - 1.0)
                        * SUPERVISED_BAND
                        * diag
                        * normalization.scale;
                    p + n * offset
                })
                .map(|p| p / normalization.scale + normalization.center)
                .collect();
            points.extend(box_queries(
                &mesh.bounding_box(),
                POOL_POINTS,
                seed ^ 0x0062_6f78,
            ));
            let (exact, _) = signed_distance(mesh, &points, SdfMethod::Bvh, Sign::Pseudonormal);
            samples.pool = points
                .iter()
                .zip(&exact)
                .map(|(&p, s)| (normalization.to_net(p), s.sdf * normalization.scale))
                .collect();
            samples.pool_near = POOL_POINTS;
        }
        Ok(Self::Mesh(samples))
    }
}

impl MeshSamples {
    /// An area-weighted point of the surface with its face normal.
    pub(super) fn surface_point(&self, random: &mut UnitRandom) -> (DVec3, DVec3) {
        let total = *self.cumulative_area.last().expect("a mesh has faces");
        let target = random.next_f64() * total;
        let f = self
            .cumulative_area
            .partition_point(|&a| a <= target)
            .min(self.triangles.len() - 1);
        let [a, b, c] = self.triangles[f];
        let (r1, r2) = (random.next_f64().sqrt(), random.next_f64());
        (
            a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2),
            self.normals[f],
        )
    }
}

/// One step's points: `surface` first, then as many `off` points.
pub(super) struct Batch {
    pub(super) points: Vec<f64>,
    /// `siren`: the surface points' normals (`[surface, 3]`).
    pub(super) normals: Vec<f64>,
    /// `supervised`: every point's exact distance.
    pub(super) targets: Vec<f64>,
    pub(super) surface: usize,
}

pub(super) fn uniform_cube(random: &mut UnitRandom) -> DVec3 {
    DVec3::new(random.next_f64(), random.next_f64(), random.next_f64()) * 2.0 - DVec3::ONE
}

pub(super) fn draw_batch(
    data: &TrainData,
    objective: Objective,
    n: usize,
    random: &mut UnitRandom,
) -> Batch {
    let mut batch = Batch {
        points: Vec::with_capacity(6 * n),
        normals: Vec::with_capacity(3 * n),
        targets: Vec::with_capacity(2 * n),
        surface: n,
    };
    let push = |batch: &mut Batch, p: DVec3| batch.points.extend(p.to_array());
    match (data, objective) {
        (TrainData::Mesh(mesh), Objective::Siren) => {
            for _ in 0..n {
                let (p, normal) = mesh.surface_point(random);
                push(&mut batch, p);
                batch.normals.extend(normal.to_array());
            }
            let (lo, hi) = mesh.off_box;
            for _ in 0..n {
                let t = DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
                push(&mut batch, lo + (hi - lo) * t);
            }
        }
        (TrainData::Mesh(mesh), Objective::Supervised) => {
            assert!(
                mesh.pool_near > 0 && mesh.pool.len() > mesh.pool_near,
                "supervised training needs the samples built for it (TrainData::from_mesh with Objective::Supervised)"
            );
            let (near, far) = mesh.pool.split_at(mesh.pool_near);
            for part in [near, far] {
                for _ in 0..n {
                    let i = ((random.next_f64() * part.len() as f64) as usize).min(part.len() - 1);
                    push(&mut batch, part[i].0);
                    batch.targets.push(part[i].1);
                }
            }
        }
        (TrainData::Sphere { radius }, _) => {
            for _ in 0..n {
                let d = loop {
                    let d = uniform_cube(random);
                    let l = d.length();
                    if l > 1e-3 && l <= 1.0 {
                        break d / l;
                    }
                };
                push(&mut batch, d * *radius);
                batch.normals.extend(d.to_array());
                batch.targets.push(0.0);
            }
            for _ in 0..n {
                let p = uniform_cube(random);
                push(&mut batch, p);
                batch.targets.push(p.length() - radius);
            }
        }
    }
    batch
}
