//! A1 — differential coordinates `δ = L·V` (uniform and cotangent), and recovering V
//! from δ plus a few anchors.

use std::sync::Arc;

use crate::geometry::{Laplacian, differential_coordinates, farthest_point_anchors, reconstruct};

use crate::geometry::Weights;

use super::{
    Arrows, Inputs, Lesson, LessonError, Outcome, ParamError, ParamKind, ParamSpec, Params,
    Progress, SceneMesh, Series, Table, VertexScalars, WEIGHTS_PARAM, timed,
};

/// Lesson A1: differential coordinates as colours and arrows, and their inverse.
#[derive(Debug, Default)]
pub struct DifferentialCoordinates;

/// What an A1 run does, from its parameters (the only place A1 reads them).
#[derive(Debug, Clone, Copy, PartialEq)]
struct DifferentialSettings {
    weights: Weights,
    /// Anchor vertices for the reconstruction.
    anchors: usize,
    /// Whether V is reconstructed from δ.
    reconstruct: bool,
}

impl TryFrom<&Params> for DifferentialSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            weights: params.choice("weights")?,
            anchors: params.count("anchors")?,
            reconstruct: params.flag("reconstruct")?,
        })
    }
}

/// Bins of the |δ| histogram.
const HISTOGRAM_BINS: usize = 32;

const PARAMS: &[ParamSpec] = &[
    WEIGHTS_PARAM,
    ParamSpec {
        id: "anchors",
        label: "anchors",
        unit: "vertices",
        kind: ParamKind::Int {
            min: 1,
            max: 1000,
            default: 10,
        },
        help: "anchor vertices (farthest-point samples) for reconstructing V from δ",
        display_only: false,
    },
    ParamSpec {
        id: "reconstruct",
        label: "reconstruct V from δ",
        unit: "",
        kind: ParamKind::Bool { default: true },
        help: "solve the least-squares inverse problem (meshes up to 50,000 vertices)",
        display_only: false,
    },
];

/// The largest mesh reconstructed: the sparse Cholesky factor of LᵀL fills in fast,
/// in time and memory (a1's runs report its time), and beyond this a run would take
/// minutes and gigabytes.
pub const MAX_RECONSTRUCTION_VERTICES: usize = 50_000;

/// δ along the vertex normal (shape) and across it (sampling), as the mean of each
/// part's length: comparing the magnitudes of two weightings does not say how much of
/// δ was sampling, this split does. Angle-weighted normals, as B2 and the pseudonormals
/// use; vertices with no neighbours or no normal are left out.
fn normal_split_metrics(
    mesh: &crate::mesh::TriMesh,
    laplacian: &Laplacian,
    delta: &[crate::math::DVec3],
    outcome: &mut Outcome,
) {
    let normals = crate::geometry::vertex_normals(mesh, crate::geometry::NormalWeights::Angle);
    let (mut along, mut across, mut counted) = (0.0, 0.0, 0usize);
    for i in 0..delta.len() {
        if laplacian.row_neighbors(i).is_empty() || normals[i] == crate::math::DVec3::ZERO {
            continue;
        }
        let normal_part = delta[i].dot(normals[i]);
        along += normal_part.abs();
        across += (delta[i] - normals[i] * normal_part).length();
        counted += 1;
    }
    let counted = counted.max(1) as f64;
    outcome.metric("delta_normal_mean", along / counted, "units");
    outcome.metric("delta_tangential_mean", across / counted, "units");
}

/// The |δ| histogram over [0, `max`] in [`HISTOGRAM_BINS`] bins.
fn histogram(norms: &[f64], max: f64) -> Series {
    let width = if max > 0.0 {
        max / HISTOGRAM_BINS as f64
    } else {
        1.0
    };
    let mut counts = [0usize; HISTOGRAM_BINS];
    for &v in norms {
        counts[((v / width) as usize).min(HISTOGRAM_BINS - 1)] += 1;
    }
    Series::line(
        "delta_norm_histogram",
        "delta_norm",
        "vertices",
        counts
            .iter()
            .enumerate()
            .map(|(b, &c)| [(b as f64 + 0.5) * width, c as f64])
            .collect(),
    )
}

impl Lesson for DifferentialCoordinates {
    fn id(&self) -> &'static str {
        "a1"
    }
    fn title(&self) -> &'static str {
        "Differential coordinates"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/a1_differential_coordinates.md")
    }
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        DifferentialSettings::try_from(params).map(drop)
    }
    fn estimated_secs(&self, input: &Inputs, _params: &Params) -> Option<f64> {
        // The Laplacian, δ and the health report: linear in the mesh, about 2 µs a
        // vertex here (a fraction of a second for the 467k-face armadillo).
        Some(2e-6 * input.mesh.vertex_count() as f64)
    }
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = DifferentialSettings::try_from(params)?;
        let mesh = &input.mesh;
        let mut outcome = Outcome::default();
        let weights = settings.weights;

        progress.report(0.0, "building L");
        let (laplacian, secs) = timed(|| Laplacian::new(mesh, weights));
        outcome.timing("laplacian_build", secs);
        let (delta, secs) = timed(|| differential_coordinates(&laplacian, mesh.positions()));
        outcome.timing("delta", secs);
        progress.check()?;

        let norms: Vec<f64> = delta.iter().map(|d| d.length()).collect();
        // Statistics over vertices with neighbours: an unreferenced vertex has δ = 0 by
        // definition and says nothing about the surface.
        let referenced: Vec<f64> = (0..norms.len())
            .filter(|&i| !laplacian.row_neighbors(i).is_empty())
            .map(|i| norms[i])
            .collect();
        let mean = referenced.iter().sum::<f64>() / referenced.len().max(1) as f64;
        let max = referenced.iter().copied().fold(0.0, f64::max);
        outcome.metric("delta_norm_mean", mean, "units");
        outcome.metric("delta_norm_max", max, "units");
        let edge_length_mean = crate::mesh::mean_edge_length(mesh);
        outcome.metric("edge_length_mean", edge_length_mean, "units");
        outcome.metric("delta_norm_mean_relative", mean / edge_length_mean, "");
        normal_split_metrics(mesh, &laplacian, &delta, &mut outcome);

        let n_vertices = mesh.vertex_count();
        let mut output_positions = None;
        if settings.reconstruct && n_vertices > MAX_RECONSTRUCTION_VERTICES {
            outcome.notes.push(format!(
                "reconstruction skipped: {n_vertices} vertices is more than the {MAX_RECONSTRUCTION_VERTICES} the sparse Cholesky solve handles in reasonable time here"
            ));
        } else if settings.reconstruct {
            progress.report(0.5, "reconstructing V from δ and anchors");
            let anchors = farthest_point_anchors(mesh, settings.anchors);
            let (reconstruction, secs) =
                timed(|| reconstruct(&laplacian, &delta, mesh.positions(), &anchors));
            let reconstruction = reconstruction?;
            outcome.timing("reconstruction", secs);
            let error = reconstruction
                .positions
                .iter()
                .zip(mesh.positions())
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f64::max);
            outcome.metric("reconstruction_max_error", error, "units");
            // The anchors asked for (more when the mesh has more components); vertices
            // with no neighbours are pinned too but not counted here.
            outcome.count("reconstruction_anchors", anchors.len(), "vertices");
            output_positions = Some(reconstruction.positions);
        }

        outcome.series.push(histogram(&referenced, max));

        outcome.samples = Some(Table {
            columns: vec![
                "vertex",
                "x",
                "y",
                "z",
                "delta_x",
                "delta_y",
                "delta_z",
                "delta_norm",
            ],
            rows: mesh
                .positions()
                .iter()
                .zip(&delta)
                .enumerate()
                .map(|(i, (p, d))| vec![i as f64, p.x, p.y, p.z, d.x, d.y, d.z, d.length()])
                .collect(),
        });
        outcome.scene.meshes.push(SceneMesh {
            name: "mesh".into(),
            mesh: Arc::clone(mesh),
            scalars: Some(VertexScalars {
                id: "delta_norm",
                name: "|δ|".into(),
                values: norms,
                is_signed: false,
            }),
            color: None,
            world_from_body: crate::math::DMat4::IDENTITY,
        });
        // Scaled so that the longest δ reaches one and a half mean edges: long enough
        // to see (δ is often a small fraction of an edge), short enough that
        // neighbouring arrows do not cross into a tangle. The name says the factor; the
        // view's arrow slider scales them further.
        let scale = if max > 0.0 {
            1.5 * edge_length_mean / max
        } else {
            1.0
        };
        outcome.notes.push(format!(
            "the δ arrows are drawn {} times their length",
            super::format::number(scale)
        ));
        outcome.scene.arrows.push(Arrows {
            name: format!("δ (drawn × {})", super::format::number(scale)),
            origins: mesh.positions().to_vec(),
            vectors: delta,
            scale,
            ..Default::default()
        });
        if let Some(positions) = output_positions {
            outcome.output_mesh = Some(Arc::new(mesh.with_positions(positions)?));
        }
        Ok(outcome)
    }
}
