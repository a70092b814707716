//! B1 — the signed distance field of a mesh on a plane of samples: the lab's nearest
//! vertex + ray parity beside exact distance (brute force, BVH) and robust signs.

use std::sync::Arc;

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::sdf::{self, SdfMethod, Sign, Signer};
use crate::spatial::Bvh;

use super::{
    Inputs, Lesson, LessonError, LineSet, Outcome, ParamKind, ParamSpec, Params, Progress,
    SamplePlane, SceneMesh, Table, VertexScalars, timed,
};

/// Lesson B1: a plane of signed distances, with the timing split and the error maps.
#[derive(Debug, Default)]
pub struct SignedDistance;

/// Above this many (query × face) ray and solid-angle tests the disagreement map is
/// not computed (it runs every O(F) sign method on every sample).
const MAX_DISAGREEMENT_WORK: f64 = 4e8;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        id: "method",
        label: "distance",
        unit: "",
        kind: ParamKind::Choice {
            options: &["brute", "kdtree", "bvh"],
            default: "bvh",
        },
        help: "brute: every triangle; kdtree: nearest vertex (the lab's method); bvh: exact over a hierarchy",
    },
    ParamSpec {
        id: "sign",
        label: "sign",
        unit: "",
        kind: ParamKind::Choice {
            options: &[
                "none",
                "parity",
                "vote",
                "pseudonormal",
                "winding",
                "fast-winding",
            ],
            default: "pseudonormal",
        },
        help: "how inside is decided (negative inside)",
    },
    ParamSpec {
        id: "axis",
        label: "plane normal",
        unit: "",
        kind: ParamKind::Choice {
            options: &["x", "y", "z"],
            default: "y",
        },
        help: "the axis the sample plane is perpendicular to",
    },
    ParamSpec {
        id: "offset",
        label: "plane position",
        unit: "",
        kind: ParamKind::Float {
            min: -1.0,
            max: 1.0,
            default: 0.0,
            log: false,
        },
        help: "from the box's low side (−1) through its centre (0) to its high side (1)",
    },
    ParamSpec {
        id: "resolution",
        label: "samples per side",
        unit: "",
        kind: ParamKind::Int {
            min: 10,
            max: 600,
            default: 120,
        },
        help: "the plane has resolution² samples",
    },
    ParamSpec {
        id: "margin",
        label: "margin",
        unit: "× diagonal",
        kind: ParamKind::Float {
            min: 0.0,
            max: 1.0,
            default: 0.1,
            log: false,
        },
        help: "how far the plane reaches beyond the mesh's box",
    },
    ParamSpec {
        id: "show",
        label: "colour by",
        unit: "",
        kind: ParamKind::Choice {
            options: &["sdf", "vertex_error", "sign_disagreement"],
            default: "sdf",
        },
        help: "sdf; nearest-vertex distance minus the exact distance; how many sign methods disagree with the winding number",
    },
    ParamSpec {
        id: "heights",
        label: "heights plane",
        unit: "",
        kind: ParamKind::Bool { default: true },
        help: "also show the values as heights on a second plane below the mesh, as the lab did",
    },
];

fn method_of(params: &Params) -> SdfMethod {
    SdfMethod::from_id(params.choice("method")).unwrap_or(SdfMethod::Bvh)
}

fn sign_of(params: &Params) -> Sign {
    Sign::from_id(params.choice("sign")).unwrap_or(Sign::Pseudonormal)
}

/// Marching squares: the zero level set of `values` (row-major `nu × nv` over `point`).
fn zero_contour(
    values: &[f64],
    nu: usize,
    nv: usize,
    point: &dyn Fn(f64, f64) -> DVec3,
) -> Vec<[DVec3; 2]> {
    let mut segments = Vec::new();
    let at = |i: usize, j: usize| values[j * nu + i];
    for j in 0..nv - 1 {
        for i in 0..nu - 1 {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let mut crossings = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                let (va, vb) = (at(a.0, a.1), at(b.0, b.1));
                if (va < 0.0) != (vb < 0.0) && va.is_finite() && vb.is_finite() {
                    let t = va / (va - vb);
                    let x = a.0 as f64 + (b.0 as f64 - a.0 as f64) * t;
                    let y = a.1 as f64 + (b.1 as f64 - a.1 as f64) * t;
                    crossings.push(point(x, y));
                }
            }
            for pair in crossings.chunks_exact(2) {
                segments.push([pair[0], pair[1]]);
            }
        }
    }
    segments
}

/// A grid mesh over the plane, displaced along its normal by the values.
fn heights_mesh(
    origin: DVec3,
    u: DVec3,
    v: DVec3,
    nu: usize,
    nv: usize,
    values: &[f64],
) -> Result<TriMesh, LessonError> {
    let normal = u.cross(v).normalize_or_zero();
    let positions = (0..nv)
        .flat_map(|j| (0..nu).map(move |i| (i, j)))
        .map(|(i, j)| {
            let h = values[j * nu + i];
            origin
                + u * (i as f64 / (nu - 1) as f64)
                + v * (j as f64 / (nv - 1) as f64)
                + normal * if h.is_finite() { h } else { 0.0 }
        })
        .collect();
    let mut faces = Vec::with_capacity(2 * (nu - 1) * (nv - 1));
    for j in 0..nv - 1 {
        for i in 0..nu - 1 {
            let a = (j * nu + i) as u32;
            let (b, c, d) = (a + 1, a + 1 + nu as u32, a + nu as u32);
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    Ok(TriMesh::new(positions, faces)?)
}

impl Lesson for SignedDistance {
    fn id(&self) -> &'static str {
        "b1"
    }
    fn title(&self) -> &'static str {
        "Signed distance fields"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/b1_signed_distance.md")
    }
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let mesh = &input.mesh;
        let mut outcome = Outcome::default();
        let (method, sign) = (method_of(params), sign_of(params));
        let axis = match params.choice("axis") {
            "x" => 0,
            "z" => 2,
            _ => 1,
        };
        let bounds = mesh.bounding_box();
        let center = bounds.center();
        let half = (bounds.max - bounds.min) * 0.5;
        let offset = center[axis] + params.float("offset") * half[axis];
        let n = usize::try_from(params.int("resolution")).unwrap_or(120);
        let (queries, origin, u, v) =
            sdf::plane_queries(&bounds, axis, offset, n, params.float("margin"))?;

        let work = sdf::brute_work(queries.len(), mesh.face_count(), method, sign);
        if work > MAX_DISAGREEMENT_WORK * 10.0 {
            return Err(LessonError::TooLarge(format!(
                "{} + {} on {} samples and {} faces needs {work:.1e} triangle tests: lower the samples per side, or use bvh with pseudonormal or fast-winding",
                method.id(),
                sign.id(),
                queries.len(),
                mesh.face_count()
            )));
        }
        progress.report(0.1, "signed distance");
        let (samples, t) = sdf::signed_distance(mesh, &queries, method, sign);
        progress.check()?;
        outcome.timing("build", t.build_secs);
        outcome.timing("distance", t.distance_secs);
        outcome.timing("sign", t.sign_secs);
        let values: Vec<f64> = samples.iter().map(|s| s.sdf).collect();
        let q = queries.len() as f64;
        outcome.metric("queries", q, "");
        outcome.metric(
            "queries_per_sec",
            q / (t.distance_secs + t.sign_secs).max(1e-12),
            "1/s",
        );
        outcome.metric(
            "sdf_min",
            values.iter().copied().fold(f64::INFINITY, f64::min),
            "units",
        );
        outcome.metric(
            "sdf_max",
            values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            "units",
        );
        outcome.metric(
            "inside_fraction",
            values.iter().filter(|v| **v < 0.0).count() as f64 / q,
            "",
        );

        // The lab's nearest-vertex distance against the exact one, on every sample.
        progress.report(0.4, "nearest-vertex error map");
        // The run already has one of the two distances (exact, or nearest vertex); only
        // the other one is computed.
        let (vertex_error, secs) = timed(|| {
            let unsigned = |m| -> Vec<f64> {
                sdf::signed_distance(mesh, &queries, m, Sign::None)
                    .0
                    .iter()
                    .map(|s| s.sdf)
                    .collect()
            };
            let own: Vec<f64> = values.iter().map(|v| v.abs()).collect();
            let (exact, nearest_vertex) = match method {
                SdfMethod::NearestVertexKdTree => (unsigned(SdfMethod::Bvh), own),
                _ => (own, unsigned(SdfMethod::NearestVertexKdTree)),
            };
            nearest_vertex
                .iter()
                .zip(&exact)
                .map(|(v, e)| v - e)
                .collect::<Vec<f64>>()
        });
        outcome.timing("error_map", secs);
        let edge = crate::mesh::mean_edge_length(mesh);
        let error_max = vertex_error.iter().copied().fold(0.0, f64::max);
        outcome.metric("vertex_error_max", error_max, "units");
        outcome.metric(
            "vertex_error_mean",
            vertex_error.iter().sum::<f64>() / q,
            "units",
        );
        if edge > 0.0 {
            outcome.metric("vertex_error_max_over_edge", error_max / edge, "");
        }
        if method != SdfMethod::BruteForce {
            // The method against brute force on up to 400 evenly spread samples.
            let stride = (queries.len() / 400).max(1);
            let worst = (0..queries.len())
                .step_by(stride)
                .map(|i| {
                    let (_, c) = sdf::closest_brute_force(mesh, queries[i]);
                    (values[i].abs() - c.distance_squared.sqrt()).abs()
                })
                .fold(0.0, f64::max);
            outcome.metric("max_diff_from_brute", worst, "units");
        }

        let show = params.choice("show");
        let mut disagreement = Vec::new();
        if show == "sign_disagreement" {
            let work = q * mesh.face_count() as f64 * 6.0;
            if work > MAX_DISAGREEMENT_WORK {
                outcome.notes.push(format!(
                    "the disagreement map needs {work:.1e} triangle tests (every O(F) sign method on every sample), more than {MAX_DISAGREEMENT_WORK:.0e}: lower the resolution"
                ));
            } else {
                progress.report(0.6, "sign disagreement map");
                let (d, secs) = timed(|| disagreement_map(mesh, &queries, progress));
                disagreement = d?;
                outcome.timing("disagreement_map", secs);
                outcome.metric(
                    "sign_disagreements",
                    disagreement.iter().filter(|&&k| k > 0.0).count() as f64,
                    "samples",
                );
            }
        }

        let (shown, name, is_signed) = match show {
            "vertex_error" => (vertex_error.clone(), "nearest-vertex error", false),
            "sign_disagreement" if !disagreement.is_empty() => {
                (disagreement.clone(), "sign methods disagreeing", false)
            }
            _ => (values.clone(), "signed distance", sign != Sign::None),
        };
        let nu = n;
        let point = |x: f64, y: f64| origin + u * (x / (nu - 1) as f64) + v * (y / (nu - 1) as f64);
        if sign != Sign::None {
            outcome.scene.lines.push(LineSet {
                name: "zero contour".into(),
                segments: zero_contour(&values, n, n, &point),
                color: [0.05, 0.05, 0.05],
            });
        }
        outcome.scene.meshes.push(SceneMesh {
            name: input.mesh_name.clone(),
            mesh: Arc::clone(mesh),
            scalars: None,
            world_from_body: crate::math::DMat4::IDENTITY,
        });
        if params.flag("heights") {
            let extent = bounds.max[axis] - bounds.min[axis];
            let mut below = origin;
            below[axis] = bounds.min[axis] - 0.6 * extent;
            let heights = heights_mesh(below, u, v, n, n, &shown)?;
            outcome.scene.meshes.push(SceneMesh {
                name: "heights".into(),
                mesh: Arc::new(heights),
                scalars: Some(VertexScalars {
                    id: "sdf",
                    name: name.into(),
                    values: shown.clone(),
                    is_signed,
                }),
                world_from_body: crate::math::DMat4::IDENTITY,
            });
        }
        outcome.scene.planes.push(SamplePlane {
            name: name.into(),
            origin,
            u,
            v,
            resolution: [n, n],
            values: shown,
            is_signed,
        });
        outcome.samples = Some(Table {
            columns: vec![
                "x",
                "y",
                "z",
                "sdf",
                "closest_x",
                "closest_y",
                "closest_z",
                "index",
                "vertex_error",
            ],
            rows: queries
                .iter()
                .zip(&samples)
                .zip(&vertex_error)
                .map(|((p, s), e)| {
                    vec![
                        p.x,
                        p.y,
                        p.z,
                        s.sdf,
                        s.closest.x,
                        s.closest.y,
                        s.closest.z,
                        f64::from(s.index),
                        *e,
                    ]
                })
                .collect(),
        });
        Ok(outcome)
    }
}

/// For each sample, how many of parity, vote, pseudonormal and fast winding disagree
/// with the exact winding number (0–4).
fn disagreement_map(
    mesh: &TriMesh,
    queries: &[DVec3],
    progress: &Progress,
) -> Result<Vec<f64>, LessonError> {
    use rayon::prelude::*;
    let bvh = Bvh::new(mesh);
    let signer = Signer::new(mesh, Some(&bvh));
    let chunks: Vec<Result<Vec<f64>, LessonError>> = queries
        .par_chunks(256)
        // One job per chunk: rayon's own splitting leaves a few long runs per thread,
        // and the samples near the surface cost more.
        .with_max_len(1)
        .map(|chunk| {
            progress.check()?;
            Ok(chunk
                .iter()
                .map(|&p| {
                    let hit = bvh
                        .closest(p)
                        .map(|h| (h.face, h.closest.feature, h.closest.point));
                    let truth = signer.is_inside(Sign::WindingNumber, p, hit);
                    [
                        Sign::RayParity,
                        Sign::RayVote,
                        Sign::Pseudonormal,
                        Sign::FastWinding,
                    ]
                    .iter()
                    .filter(|&&s| signer.is_inside(s, p, hit) != truth)
                    .count() as f64
                })
                .collect())
        })
        .collect();
    let mut out = Vec::with_capacity(queries.len());
    for c in chunks {
        out.extend(c?);
    }
    Ok(out)
}
