//! B2 — vertex normals as a vector field: four weightings compared, the lab's
//! "normals where one mesh is inside another", and the SDF gradient beside them.

use std::sync::Arc;

use crate::geometry::{NormalWeights, vertex_normals};
use crate::math::{DMat4, DVec3};
use crate::mesh::{TriMesh, procedural};
use crate::sdf::{self, SdfMethod, Sign};

use super::{
    Arrows, Choices, Inputs, Lesson, LessonError, LineSet, Outcome, ParamError, ParamKind,
    ParamSpec, Params, Progress, SceneMesh, Table, VertexScalars, timed,
};

/// Lesson B2: vertex normals with their weighting's effect measured.
#[derive(Debug, Default)]
pub struct NormalsField;

/// Samples per side of the gradient plane.
const GRADIENT_SAMPLES: usize = 24;

const WEIGHTS: Choices = Choices::of::<NormalWeights>();

crate::id_enum! {
    /// Which vertices get an arrow.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Mode {
        /// Every vertex.
        All = "all",
        /// Only those inside the second mesh (negative SDF), as the lab showed them.
        InsideOther = "inside_other",
    }
}

crate::id_enum! {
    /// The second mesh of `inside_other` (built-in meshes, by their `builtin:` names).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Other {
        /// `builtin:icosphere`.
        Icosphere = "icosphere",
        /// `builtin:cube`.
        Cube = "cube",
        /// `builtin:torus`.
        Torus = "torus",
    }
}

/// What a B2 run does, from its parameters (the only place B2 reads them).
#[derive(Debug, Clone, Copy, PartialEq)]
struct NormalsSettings {
    weights: NormalWeights,
    compare: NormalWeights,
    mode: Mode,
    other: Other,
    /// The second mesh's half-diagonal, × the mesh's.
    other_size: f64,
    /// Whether ∇SDF is drawn on a plane.
    gradient: bool,
}

impl TryFrom<&Params> for NormalsSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            weights: params.choice("weights")?,
            compare: params.choice("compare")?,
            mode: params.choice("mode")?,
            other: params.choice("other")?,
            other_size: params.float("other_size")?,
            gradient: params.flag("gradient")?,
        })
    }
}

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        id: "weights",
        label: "weighting",
        unit: "",
        kind: ParamKind::Choice {
            options: WEIGHTS,
            default: "max",
        },
        help: "how face normals are weighted: uniform, area, corner angle, or Max's sin θ/(|e1||e2|) (the lab's)",
        display_only: false,
    },
    ParamSpec {
        id: "compare",
        label: "compare with",
        unit: "",
        kind: ParamKind::Choice {
            options: WEIGHTS,
            default: "angle",
        },
        help: "the mesh is coloured by the angle between the two weightings' normals",
        display_only: false,
    },
    ParamSpec {
        id: "mode",
        label: "vertices",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<Mode>(),
            default: "all",
        },
        help: "all vertices, or only those inside a second mesh (negative SDF), as the lab showed them",
        display_only: false,
    },
    ParamSpec {
        id: "other",
        label: "second mesh",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<Other>(),
            default: "icosphere",
        },
        help: "a built-in mesh placed at the centre of the mesh's box",
        display_only: false,
    },
    ParamSpec {
        id: "other_size",
        label: "second mesh size",
        unit: "× half-diagonal",
        kind: ParamKind::Float {
            min: 0.05,
            max: 2.0,
            default: 0.6,
            log: false,
        },
        help: "the second mesh's half-diagonal, as a fraction of the mesh's half-diagonal",
        display_only: false,
    },
    ParamSpec {
        id: "gradient",
        label: "SDF gradient plane",
        unit: "",
        kind: ParamKind::Bool { default: false },
        help: "also draw ∇SDF on a plane through the centre: it equals the normal at the surface",
        display_only: false,
    },
];

/// The second mesh of "inside_other", placed at the centre of `host`'s box with a
/// half-diagonal `size` times `host`'s.
fn other_mesh(name: &str, size: f64, host: &TriMesh) -> Result<TriMesh, LessonError> {
    let base = procedural::builtin(name)?;
    let b = host.bounding_box();
    let scale = size * 0.5 * b.diagonal() / (0.5 * base.bounding_box().diagonal()).max(1e-12);
    let center = b.center();
    Ok(base.with_positions(
        base.positions()
            .iter()
            .map(|p| center + *p * scale)
            .collect(),
    )?)
}

/// ∇SDF on a plane through the centre (y = the box's centre): `GRADIENT_SAMPLES`²
/// arrows, each ±(p − closest)/|p − closest|, a unit vector away from the surface.
fn gradient_plane(mesh: &TriMesh, outcome: &mut Outcome) -> Result<(), LessonError> {
    let b = mesh.bounding_box();
    let (queries, ..) = sdf::plane_queries(&b, 1, b.center().y, GRADIENT_SAMPLES, 0.1)?;
    let (samples, _) = sdf::signed_distance(mesh, &queries, SdfMethod::Bvh, Sign::Pseudonormal);
    let (origins, vectors): (Vec<DVec3>, Vec<DVec3>) = queries
        .iter()
        .zip(&samples)
        .filter(|(_, s)| s.sdf != 0.0)
        .map(|(p, s)| (*p, (*p - s.closest).normalize_or_zero() * s.sdf.signum()))
        .unzip();
    outcome.count("gradient_samples", origins.len(), "");
    outcome.scene.arrows.push(Arrows {
        name: "∇SDF".into(),
        origins,
        vectors,
        scale: 0.4 * b.diagonal() / GRADIENT_SAMPLES as f64,
        ..Default::default()
    });
    Ok(())
}

/// `samples.csv`: one row per vertex with its normal, the angle to the other
/// weighting's normal and its SDF to the second mesh (empty when not computed).
fn vertex_table(mesh: &TriMesh, normals: &[DVec3], angles: &[f64], inside_sdf: &[f64]) -> Table {
    Table {
        columns: vec![
            "vertex",
            "x",
            "y",
            "z",
            "nx",
            "ny",
            "nz",
            "angle_deg",
            "sdf_other",
        ],
        rows: (0..mesh.vertex_count())
            .map(|i| {
                let (p, n) = (mesh.positions()[i], normals[i]);
                vec![
                    i as f64,
                    p.x,
                    p.y,
                    p.z,
                    n.x,
                    n.y,
                    n.z,
                    angles[i],
                    inside_sdf[i],
                ]
            })
            .collect(),
    }
}

impl Lesson for NormalsField {
    fn id(&self) -> &'static str {
        "b2"
    }
    fn title(&self) -> &'static str {
        "Vertex normals as a vector field"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/b2_normals_field.md")
    }
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        NormalsSettings::try_from(params).map(drop)
    }
    fn estimated_secs(&self, input: &Inputs, _params: &Params) -> Option<f64> {
        // Every weighting's normals and the SDF gradient samples: linear in the faces,
        // about 3 µs a face here.
        Some(3e-6 * input.mesh.face_count() as f64)
    }
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = NormalsSettings::try_from(params)?;
        let mesh = &input.mesh;
        let mut outcome = Outcome::default();
        outcome
            .notes
            .extend(super::orientation_notes(&input.mesh, false, false));
        let (wa, wb) = (settings.weights, settings.compare);
        let (normals, secs) = timed(|| vertex_normals(mesh, wa));
        outcome.timing("normals", secs);
        let other_normals = vertex_normals(mesh, wb);
        progress.check()?;
        let angles: Vec<f64> = normals
            .iter()
            .zip(&other_normals)
            .map(|(a, b)| {
                if *a == DVec3::ZERO || *b == DVec3::ZERO {
                    0.0
                } else {
                    a.angle_between(*b).to_degrees()
                }
            })
            .collect();
        let used: Vec<f64> = angles
            .iter()
            .zip(&normals)
            .filter(|(_, n)| **n != DVec3::ZERO)
            .map(|(a, _)| *a)
            .collect();
        outcome.metric(
            "angle_mean_deg",
            used.iter().sum::<f64>() / used.len().max(1) as f64,
            "°",
        );
        outcome.metric(
            "angle_max_deg",
            used.iter().copied().fold(0.0, f64::max),
            "°",
        );

        let edge = crate::mesh::mean_edge_length(mesh);
        let mut shown: Vec<usize> = (0..mesh.vertex_count())
            .filter(|&i| normals[i] != DVec3::ZERO)
            .collect();
        let mut scalars = VertexScalars {
            id: "angle_deg",
            name: format!(
                "angle between the {}- and {}-weighted normals (°)",
                wa.id(),
                wb.id()
            ),
            values: angles.clone(),
            is_signed: false,
        };
        let mut inside_sdf = vec![f64::NAN; mesh.vertex_count()];
        if settings.mode == Mode::InsideOther {
            let other = other_mesh(settings.other.id(), settings.other_size, mesh)?;
            let (samples, t) =
                sdf::signed_distance(&other, mesh.positions(), SdfMethod::Bvh, Sign::Pseudonormal);
            outcome.timing("sdf", t.distance_secs + t.sign_secs);
            for (i, s) in samples.iter().enumerate() {
                inside_sdf[i] = s.sdf;
            }
            shown.retain(|&i| inside_sdf[i] < 0.0);
            outcome.count("inside_vertices", shown.len(), "vertices");
            outcome.metric(
                "deepest_sdf",
                shown.iter().map(|&i| inside_sdf[i]).fold(0.0, f64::min),
                "units",
            );
            scalars = VertexScalars {
                id: "sdf",
                name: "SDF to the second mesh".into(),
                values: inside_sdf
                    .iter()
                    .map(|&v| if v < 0.0 { v } else { 0.0 })
                    .collect(),
                is_signed: true,
            };
            // The second mesh as a wire cage, so the vertices inside it stay visible.
            let topo = crate::mesh::Topology::new(&other);
            outcome.scene.lines.push(LineSet {
                name: format!("second mesh ({})", settings.other.id()),
                segments: topo
                    .edges
                    .iter()
                    .map(|&[a, b]| [other.positions()[a as usize], other.positions()[b as usize]])
                    .collect(),
                color: [0.55, 0.6, 0.7],
            });
        }
        outcome.scene.meshes.insert(
            0,
            SceneMesh {
                name: input.mesh_name.clone(),
                mesh: Arc::clone(mesh),
                scalars: Some(scalars),
                color: None,
                world_from_body: DMat4::IDENTITY,
            },
        );
        outcome.scene.arrows.push(Arrows {
            name: format!("normals ({})", wa.id()),
            origins: shown.iter().map(|&i| mesh.positions()[i]).collect(),
            vectors: shown.iter().map(|&i| normals[i]).collect(),
            // Shorter than an edge: every vertex has one, and longer arrows bury the
            // mesh (the view's arrow slider lengthens them).
            scale: 0.8 * edge,
            ..Default::default()
        });

        if settings.gradient {
            progress.report(0.7, "SDF gradient");
            gradient_plane(mesh, &mut outcome)?;
        }

        outcome.samples = Some(vertex_table(mesh, &normals, &angles, &inside_sdf));
        Ok(outcome)
    }
}
