//! B1 — the signed distance field of a mesh on a plane of samples: the lab's nearest
//! vertex + ray parity beside exact distance (brute force, BVH) and robust signs.

use std::sync::{Arc, OnceLock};

use crate::math::DVec3;
use crate::mesh::TriMesh;
use crate::sdf::{self, SdfMethod, Sign, Signer};
use crate::spatial::Bvh;

use super::{
    Arrows, Choices, Inputs, Lesson, LessonError, LessonState, LineSet, Outcome, ParamError,
    ParamKind, ParamSpec, Params, PlaneAxis, Probe, ProbePoint, Progress, SamplePlane, SceneMesh,
    Series, Table, VertexScalars, timed,
};

/// What a B1 run does, from its parameters (the only place B1 reads them).
#[derive(Debug, Clone, Copy, PartialEq)]
struct SdfSettings {
    method: SdfMethod,
    sign: Sign,
    /// The plane's normal axis, 0, 1 or 2.
    axis: usize,
    /// Where the plane sits, −1 (the box's low side) to 1 (its high side).
    offset: f64,
    /// Samples per side.
    resolution: usize,
    /// How far the plane reaches past the box, × its diagonal.
    margin: f64,
    show: Shown,
    /// Whether the values are also drawn as heights.
    heights: bool,
    /// Whether every distance × sign method is timed on the plane (the timing table).
    timing: bool,
}

impl TryFrom<&Params> for SdfSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            method: params.choice("method")?,
            sign: params.choice("sign")?,
            axis: params.choice::<PlaneAxis>("axis")?.index(),
            offset: params.float("offset")?,
            resolution: params.count("resolution")?,
            margin: params.float("margin")?,
            show: params.choice("show")?,
            heights: params.flag("heights")?,
            timing: params.flag("timing")?,
        })
    }
}

/// Lesson B1: a plane of signed distances, with the timing split and the error maps.
#[derive(Debug, Default)]
pub struct SignedDistance;

/// What a run keeps ([`Outcome::state`]): the mesh it ran on, its BVH for the probe
/// (built at the first click and kept for the next ones), and the field it computed.
#[derive(Clone)]
struct B1State {
    mesh: Arc<TriMesh>,
    bvh: Arc<OnceLock<Bvh>>,
    field: Arc<Field>,
}

/// Above this many (query × face) ray and solid-angle tests the disagreement map is
/// not computed (it runs every O(F) sign method on every sample).
const MAX_DISAGREEMENT_WORK: f64 = 4e8;
/// Triangle tests a second on 2 cores (brute force on armadillo.obj): what the
/// estimates of a run and of its O(F)-per-query phases count with.
const TRIANGLE_TESTS_PER_SEC: f64 = 8e7;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        id: "method",
        label: "distance",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<SdfMethod>(),
            default: "bvh",
        },
        help: "brute: every triangle; kdtree: nearest vertex (the lab's method); bvh: exact over a hierarchy",
        display_only: false,
    },
    ParamSpec {
        id: "sign",
        label: "sign",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<Sign>(),
            default: "pseudonormal",
        },
        help: "how inside is decided (negative inside)",
        display_only: false,
    },
    ParamSpec {
        id: "axis",
        label: "plane normal",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<PlaneAxis>(),
            default: "y",
        },
        help: "the axis the sample plane is perpendicular to",
        display_only: false,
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
        display_only: false,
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
        display_only: false,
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
        display_only: false,
    },
    ParamSpec {
        id: "timing",
        label: "timing table",
        unit: "",
        kind: ParamKind::Bool { default: false },
        help: "time every distance × sign method on the plane's samples against bvh + pseudonormal (the table of `geolab bench sdf --points`), exported as samples.csv; the O(F) ones take tens of seconds at 120 samples per side",
        display_only: false,
    },
    ParamSpec {
        id: "show",
        label: "colour by",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<Shown>(),
            default: "sdf",
        },
        help: "sdf; nearest-vertex distance minus the exact distance; how many sign methods disagree with the winding number",
        display_only: true,
    },
    ParamSpec {
        id: "heights",
        label: "heights plane",
        unit: "",
        kind: ParamKind::Bool { default: true },
        help: "also show the values as heights on a second plane below the mesh, as the lab did",
        display_only: true,
    },
];

crate::id_enum! {
    /// What the plane is coloured by.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Shown {
        /// The signed distance.
        Sdf = "sdf",
        /// Nearest-vertex distance minus the exact distance.
        VertexError = "vertex_error",
        /// How many sign methods disagree with the winding number.
        SignDisagreement = "sign_disagreement",
    }
}

/// What the non-display parameters determine: the plane's samples, their signed and
/// nearest-vertex distances, and the metrics and timings of computing them. Kept in the
/// run's state, so that a change of a display parameter re-draws from it.
struct Field {
    /// The non-display parameters it was computed with.
    key: Vec<(String, String)>,
    queries: Vec<DVec3>,
    samples: Vec<sdf::SdfSample>,
    values: Vec<f64>,
    vertex_error: Vec<f64>,
    /// The plane: corner, extents, samples per side, normal axis.
    origin: DVec3,
    u: DVec3,
    v: DVec3,
    n: usize,
    axis: usize,
    sign: Sign,
    metrics: Vec<super::Metric>,
    /// What the mesh's health means for the chosen sign (computed once per field: a
    /// health report is O(F) with hashing, too much for every re-draw).
    health_notes: Vec<String>,
    timings: Vec<super::Timing>,
    /// How many sign methods disagree with the winding number per sample, once some
    /// run asked for it (it costs every O(F) sign method on every sample).
    disagreement: std::sync::Mutex<Option<Arc<Vec<f64>>>>,
    /// Every distance × sign method timed on the samples, when the run asked for it,
    /// with notes on the combinations left out.
    table: Option<(Vec<sdf::TimingRow>, Vec<String>)>,
}

/// The non-display parameters, as `(id, value)` text.
fn field_key(params: &Params) -> Vec<(String, String)> {
    params
        .iter()
        .filter(|(id, _)| PARAMS.iter().any(|p| p.id == *id && !p.display_only))
        .map(|(id, v)| (id.to_owned(), v.to_string()))
        .collect()
}

/// Computes the field on the plane (the expensive part of a run). `tree` is the run's
/// BVH slot: the distance pass and the error map share one tree.
fn compute_field(
    input: &Inputs,
    settings: &SdfSettings,
    key: Vec<(String, String)>,
    progress: &Progress,
    tree: &OnceLock<Bvh>,
) -> Result<Field, LessonError> {
    let mesh = &input.mesh;
    // Metrics and timings go to a scratch outcome, kept with the field.
    let mut outcome = Outcome::default();
    let (method, sign, axis) = (settings.method, settings.sign, settings.axis);
    let bounds = mesh.bounding_box();
    let center = bounds.center();
    let half = (bounds.max - bounds.min) * 0.5;
    let offset = center[axis] + settings.offset * half[axis];
    let n = settings.resolution;
    let (queries, origin, u, v) = sdf::plane_queries(&bounds, axis, offset, n, settings.margin)?;

    let work = sdf::brute_work(queries.len(), mesh.face_count(), method, sign);
    if work > MAX_DISAGREEMENT_WORK * 10.0 {
        return Err(LessonError::TooLarge(format!(
            "{} + {} on {} samples and {} faces needs {} triangle tests: lower the samples per side, or use bvh with pseudonormal or fast-winding",
            method.id(),
            sign.id(),
            super::format::count(queries.len() as f64),
            super::format::count(mesh.face_count() as f64),
            super::format::count(work)
        )));
    }
    // One parallel pass over every sample: its bar follows the work's estimate.
    let (samples, t) = progress.estimated(
        (0.1, 0.4),
        work / TRIANGLE_TESTS_PER_SEC,
        "signed distance",
        || sdf::signed_distance_with(mesh, &queries, method, sign, tree),
    );
    progress.check()?;
    outcome.timing("build", t.build_secs);
    outcome.timing("distance", t.distance_secs);
    outcome.timing("sign", t.sign_secs);
    let values: Vec<f64> = samples.iter().map(|s| s.sdf).collect();
    let q = queries.len() as f64;
    outcome.count("queries", queries.len(), "");
    outcome.metric(
        "queries_per_sec",
        q / (t.distance_secs + t.sign_secs).max(1e-12),
        "1/s",
    );
    // Where the time goes: the lab's kd-tree "didn't help" because the sign was most of it.
    outcome.metric("sign_share", t.sign_secs / t.total_secs().max(1e-12), "");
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
            sdf::signed_distance_with(mesh, &queries, m, Sign::None, tree)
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

    let table = if settings.timing {
        progress.report(0.7, "timing table");
        let (table, secs) = timed(|| timing_table(mesh, &queries, progress));
        outcome.timing("timing_table", secs);
        Some(table?)
    } else {
        None
    };

    Ok(Field {
        key,
        queries,
        samples,
        values,
        vertex_error,
        origin,
        u,
        v,
        n,
        axis,
        sign,
        metrics: outcome.metrics,
        timings: outcome.timings,
        health_notes: if sign == Sign::None {
            Vec::new()
        } else {
            let fragile = matches!(sign, Sign::Pseudonormal | Sign::RayParity | Sign::RayVote);
            super::orientation_notes(mesh, true, fragile)
        },
        disagreement: std::sync::Mutex::new(None),
        table,
    })
}

/// Every distance × sign method on `queries`, one run each, compared with bvh +
/// pseudonormal ([`sdf::timing_table`]); combinations that would need more than
/// [`MAX_DISAGREEMENT_WORK`] O(F) triangle tests are left out, with a note.
fn timing_table(
    mesh: &TriMesh,
    queries: &[DVec3],
    progress: &Progress,
) -> Result<(Vec<sdf::TimingRow>, Vec<String>), LessonError> {
    let every = sdf::TimingSettings::every(&SdfMethod::ALL, &Sign::ALL, 1);
    let (combos, left_out): (Vec<_>, Vec<_>) = every.combos.into_iter().partition(|&(m, s)| {
        sdf::brute_work(queries.len(), mesh.face_count(), m, s) <= MAX_DISAGREEMENT_WORK
    });
    let mut notes = Vec::new();
    if !left_out.is_empty() {
        let names: Vec<String> = left_out
            .iter()
            .map(|(m, s)| format!("{} + {}", m.id(), s.id()))
            .collect();
        notes.push(format!(
            "timing table: {} left out (each needs more than {} triangle tests on {} samples): lower the samples per side",
            names.join(", "),
            super::format::count(MAX_DISAGREEMENT_WORK),
            super::format::count(queries.len() as f64)
        ));
    }
    let settings = sdf::TimingSettings { combos, repeats: 1 };
    let rows = sdf::timing_table(mesh, queries, &settings, &[], &mut |row, done, total| {
        progress.report(
            0.7 + 0.3 * done as f64 / total.max(1) as f64,
            &format!("timing table: {} + {}", row.method, row.sign),
        );
        if progress.is_cancelled() {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    })
    .ok_or(LessonError::Cancelled)?;
    Ok((rows, notes))
}

/// `0 brute, 1 kdtree, 2 bvh`: ids by their index, as the timing table's export has them.
fn numbered(ids: &[&str]) -> String {
    let each: Vec<String> = ids
        .iter()
        .enumerate()
        .map(|(k, id)| format!("{k} {id}"))
        .collect();
    each.join(", ")
}

/// The timing table as the run's export (method and sign as their index in
/// [`SdfMethod::ALL`] and [`Sign::ALL`]) and as a plot: query seconds per sign method,
/// one series per distance method.
fn table_outputs(rows: &[sdf::TimingRow]) -> (Table, Series) {
    let index = |row: &sdf::TimingRow| {
        let m = SdfMethod::ALL.iter().position(|m| m.id() == row.method);
        let s = Sign::ALL.iter().position(|s| s.id() == row.sign);
        (
            m.map_or(f64::NAN, |m| m as f64),
            s.map_or(f64::NAN, |s| s as f64),
        )
    };
    let table = Table {
        columns: vec![
            "method",
            "sign",
            "queries",
            "build_secs",
            "query_secs",
            "max_abs_diff",
            "sign_differences",
        ],
        rows: rows
            .iter()
            .map(|r| {
                let (m, s) = index(r);
                vec![
                    m,
                    s,
                    r.queries as f64,
                    r.build_secs,
                    r.median_secs,
                    r.max_abs_diff,
                    r.sign_differences as f64,
                ]
            })
            .collect(),
    };
    // bvh first: it has every sign the table kept (brute force loses the O(F) ones
    // first); another method joins only with a value at each of its x.
    let of_method = |m: SdfMethod| -> Vec<[f64; 2]> {
        rows.iter()
            .filter(|r| r.method == m.id())
            .map(|r| [index(r).1, r.median_secs.max(1e-9)])
            .collect()
    };
    let bvh = of_method(SdfMethod::Bvh);
    let mut series = Series::line(
        "timing_table",
        "sign method (none, parity, vote, pseudonormal, winding, fast-winding)",
        SdfMethod::Bvh.id(),
        bvh.clone(),
    )
    .as_points()
    .with_log_y()
    .with_axis_label("query seconds");
    for m in [SdfMethod::BruteForce, SdfMethod::NearestVertexKdTree] {
        let points = of_method(m);
        let aligned: Option<Vec<f64>> = bvh
            .iter()
            .map(|b| points.iter().find(|p| p[0] == b[0]).map(|p| p[1]))
            .collect();
        if let Some(y) = aligned {
            series = series.with_companion(m.id(), y);
        }
    }
    (table, series)
}

/// The sign-disagreement map of `field` (how many sign methods disagree with the
/// winding number at each sample): from the field's cache, else computed and cached;
/// empty, with a note, when it would cost more than [`MAX_DISAGREEMENT_WORK`].
fn disagreement_of(
    mesh: &TriMesh,
    bvh: &Bvh,
    field: &Field,
    progress: &Progress,
    outcome: &mut Outcome,
) -> Result<Vec<f64>, LessonError> {
    let queries = &field.queries;
    let mut disagreement = Vec::new();
    let q = queries.len() as f64;
    let work = q * mesh.face_count() as f64 * 6.0;
    let cached = field.disagreement.lock().ok().and_then(|d| d.clone());
    if let Some(d) = cached {
        disagreement = d.to_vec();
    } else if work > MAX_DISAGREEMENT_WORK {
        outcome.notes.push(format!(
                "the disagreement map needs {} triangle tests (every O(F) sign method on every sample), more than {}: lower the resolution",
                super::format::count(work),
                super::format::count(MAX_DISAGREEMENT_WORK)
            ));
    } else {
        progress.report(0.6, "sign disagreement map");
        let (d, secs) = timed(|| disagreement_map(mesh, bvh, queries, progress));
        disagreement = d?;
        outcome.timing("disagreement_map", secs);
        if let Ok(mut slot) = field.disagreement.lock() {
            *slot = Some(Arc::new(disagreement.clone()));
        }
    }
    if !disagreement.is_empty() {
        outcome.count(
            "sign_disagreements",
            disagreement.iter().filter(|&&k| k > 0.0).count(),
            "samples",
        );
    }

    Ok(disagreement)
}

/// `samples.csv`: one row per plane sample with its signed distance, closest point,
/// closest face or vertex, and the nearest-vertex error.
fn sample_table(queries: &[DVec3], samples: &[sdf::SdfSample], vertex_error: &[f64]) -> Table {
    Table {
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
            .zip(samples)
            .zip(vertex_error)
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
    }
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
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        SdfSettings::try_from(params).map(drop)
    }
    fn probe(
        &self,
        _input: &Inputs,
        _params: &Params,
        outcome: &Outcome,
        at: &ProbePoint,
    ) -> Option<Probe> {
        Self::probe_sample(outcome.state.as_ref()?.get::<B1State>()?, outcome, at)
    }

    fn estimated_secs(&self, input: &Inputs, params: &Params) -> Option<f64> {
        // The O(F)-per-query parts dominate when there are any: about 8e7 triangle
        // tests per second on 2 cores (brute force on armadillo.obj).
        let settings = SdfSettings::try_from(params).ok()?;
        let n = settings.resolution;
        let (q, faces) = ((n * n) as f64, input.mesh.face_count() as f64);
        let mut work = sdf::brute_work(
            n * n,
            input.mesh.face_count(),
            settings.method,
            settings.sign,
        );
        // The check against brute force on up to 400 samples, and the disagreement map
        // (every O(F) sign method on every sample) when it is shown.
        work += q.min(400.0) * faces;
        if settings.show == Shown::SignDisagreement {
            work += (q * faces * 6.0).min(MAX_DISAGREEMENT_WORK);
        }
        if settings.timing {
            work += sdf::TimingSettings::every(&SdfMethod::ALL, &Sign::ALL, 1)
                .combos
                .iter()
                .map(|&(m, s)| sdf::brute_work(n * n, input.mesh.face_count(), m, s))
                .filter(|&w| w <= MAX_DISAGREEMENT_WORK)
                .sum::<f64>();
        }
        Some(work / TRIANGLE_TESTS_PER_SEC)
    }

    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = SdfSettings::try_from(params)?;
        let mesh = &input.mesh;
        let show = settings.show;
        let key = field_key(params);
        // The previous run on the same mesh: its BVH (for the probe) is kept; its field
        // too when only display parameters changed (re-drawn, not recomputed).
        let previous = input
            .previous
            .as_ref()
            .and_then(|s| s.get::<B1State>())
            .filter(|s| Arc::ptr_eq(&s.mesh, mesh));
        let mut outcome = Outcome::default();
        let state = match previous {
            Some(state) if input.reuse && state.field.key == key => {
                outcome.reused = true;
                outcome.notes.push(
                    "re-drawn from the previous run's field: only display parameters changed (its timings are shown; Run computes afresh)".into(),
                );
                state.clone()
            }
            _ => {
                // A fresh tree slot per run (its build is timed as part of the run);
                // when the run needed no tree, the previous run's (kept for the probe)
                // serves.
                let tree = Arc::new(OnceLock::new());
                let field = Arc::new(compute_field(
                    input,
                    &settings,
                    key.clone(),
                    progress,
                    &tree,
                )?);
                let bvh = match previous {
                    Some(p) if tree.get().is_none() => Arc::clone(&p.bvh),
                    _ => tree,
                };
                B1State {
                    mesh: Arc::clone(mesh),
                    bvh,
                    field,
                }
            }
        };
        // The probe's tree is built here, on the run's thread, not at the first click.
        let bvh = state.bvh.get_or_init(|| Bvh::new(mesh));
        let field = Arc::clone(&state.field);
        outcome.notes.extend(field.health_notes.iter().cloned());
        outcome.metrics.extend(field.metrics.iter().cloned());
        outcome.timings.extend(field.timings.iter().cloned());
        let (queries, samples, values, vertex_error) = (
            &field.queries,
            &field.samples,
            &field.values,
            &field.vertex_error,
        );
        let (origin, u, v, n, axis, sign) = (
            field.origin,
            field.u,
            field.v,
            field.n,
            field.axis,
            field.sign,
        );
        let bounds = mesh.bounding_box();
        let disagreement = if show == Shown::SignDisagreement {
            disagreement_of(mesh, bvh, &field, progress, &mut outcome)?
        } else {
            Vec::new()
        };

        let (shown, name, is_signed) = match show {
            Shown::VertexError => (vertex_error.clone(), "nearest-vertex error", false),
            Shown::SignDisagreement if !disagreement.is_empty() => {
                (disagreement.clone(), "sign methods disagreeing", false)
            }
            // Without the disagreement map (too much work: a note says so), the field.
            Shown::Sdf | Shown::SignDisagreement => {
                (values.clone(), "signed distance", sign != Sign::None)
            }
        };
        if sign != Sign::None {
            outcome.scene.lines.push(LineSet {
                name: "zero contour".into(),
                segments: sdf::zero_contour(values, [n, n], origin, u, v),
                color: [0.05, 0.05, 0.05],
            });
        }
        outcome.scene.meshes.push(SceneMesh {
            name: input.mesh_name.clone(),
            mesh: Arc::clone(mesh),
            scalars: None,
            color: None,
            world_from_body: crate::math::DMat4::IDENTITY,
        });
        if settings.heights {
            let extent = bounds.max[axis] - bounds.min[axis];
            let mut below = origin;
            below[axis] = bounds.min[axis] - 0.6 * extent;
            let heights = sdf::heights_mesh(below, u, v, [n, n], &shown)?;
            outcome.scene.meshes.push(SceneMesh {
                name: "heights".into(),
                mesh: Arc::new(heights),
                scalars: Some(VertexScalars {
                    id: "sdf",
                    name: name.into(),
                    values: shown.clone(),
                    is_signed,
                }),
                color: None,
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
        outcome.samples = Some(sample_table(queries, samples, vertex_error));
        if let Some((rows, notes)) = &field.table {
            let (table, series) = table_outputs(rows);
            outcome.notes.extend(notes.iter().cloned());
            outcome.notes.push(format!(
                "timing table: {} distance × sign combinations on the plane's {} samples, one run each, against {} + {}; exported as samples.csv in place of the samples (method {}; sign {})",
                rows.len(),
                super::format::count(queries.len() as f64),
                sdf::REFERENCE.0.id(),
                sdf::REFERENCE.1.id(),
                numbered(&SdfMethod::IDS),
                numbered(&Sign::IDS)
            ));
            outcome.samples = Some(table);
            outcome.series.push(series);
        }
        outcome.state = Some(LessonState::new(state));
        Ok(outcome)
    }
}

impl SignedDistance {
    /// The probe: at a plane sample, the closest point on the mesh and its feature, the
    /// pseudonormal there, the crossings of the lab's ray and the winding number, with
    /// the sample–closest segment and the pseudonormal drawn over the view.
    fn probe_sample(state: &B1State, outcome: &Outcome, at: &ProbePoint) -> Option<Probe> {
        let mesh = &state.mesh;
        let bvh = state.bvh.get_or_init(|| Bvh::new(mesh));
        let hit = bvh.closest(at.point)?;
        // Without the BVH: the probe needs no dipoles (its winding number is exact).
        let signer = Signer::new(mesh, None);
        let closest = hit.closest.point;
        let distance = hit.closest.distance_squared.sqrt();
        let normal = signer
            .pseudonormal(hit.face, hit.closest.feature)
            .normalize_or_zero();
        let crossings = signer.crossings(at.point, sdf::PARITY_RAY);
        let winding = signer.winding_number(at.point);
        let v3 = |p: DVec3| format!("({:.4}, {:.4}, {:.4})", p.x, p.y, p.z);
        let mut probe = Probe {
            title: "Probe: signed distance".into(),
            markers: vec![at.point, closest],
            lines: vec![LineSet {
                name: "to the closest point".into(),
                segments: vec![[at.point, closest]],
                color: [0.98, 0.86, 0.24],
            }],
            arrows: vec![Arrows {
                name: "pseudonormal".into(),
                origins: vec![closest],
                vectors: vec![normal],
                scale: 0.5 * distance.max(1e-9),
                ..Default::default()
            }],
            ..Probe::default()
        };
        probe.row(
            "sample",
            format!("{} at [{}, {}]", v3(at.point), at.cell[0], at.cell[1]),
        );
        // The plane's own quantity (the field, the vertex error or the disagreements).
        let shown = outcome
            .scene
            .planes
            .get(at.plane)
            .map_or("value", |p| p.name.as_str());
        probe.row(shown, format!("{:.6}", at.value));
        probe.row("distance", format!("{distance:.6}"));
        probe.row("closest point", v3(closest));
        probe.row("feature", feature_words(hit.closest.feature, hit.face));
        probe.row("pseudonormal", v3(normal));
        let parity = if crossings % 2 == 1 {
            "inside"
        } else {
            "outside"
        };
        probe.row("ray crossings", format!("{crossings} ({parity})"));
        let by_winding = if winding > 0.5 { "inside" } else { "outside" };
        probe.row(
            "winding number",
            format!("{winding:.4} ({by_winding}: inside when w > ½)"),
        );
        Some(probe)
    }
}

/// Where on the mesh a closest point lies, in words: `inside face 12`, `on an edge of
/// face 12`, `at a vertex of face 12`.
fn feature_words(feature: sdf::Feature, face: u32) -> String {
    match feature {
        sdf::Feature::Face => format!("inside face {face}"),
        sdf::Feature::Edge(_) => format!("on an edge of face {face}"),
        sdf::Feature::Vertex(_) => format!("at a vertex of face {face}"),
    }
}

/// For each sample, how many of parity, vote, pseudonormal and fast winding disagree
/// with the exact winding number (0–4).
fn disagreement_map(
    mesh: &TriMesh,
    bvh: &Bvh,
    queries: &[DVec3],
    progress: &Progress,
) -> Result<Vec<f64>, LessonError> {
    use rayon::prelude::*;
    let signer = Signer::new(mesh, Some(bvh));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lessons::pick_plane_sample;
    use crate::mesh::procedural;

    #[test]
    fn probing_the_cube_centre() {
        let lesson = SignedDistance;
        let input = Inputs::new(procedural::cube(), "builtin:cube");
        let mut params = lesson.params_for_step(None).unwrap();
        params
            .set_pair("b1", lesson.params(), "resolution=11")
            .unwrap();
        let outcome = lesson.run(&input, &params, &Progress::default()).unwrap();
        // Looking straight down the y axis at the plane's centre (the plane is y = 0).
        let at = pick_plane_sample(&outcome.scene, DVec3::new(0.01, 5.0, -0.01), -DVec3::Y)
            .expect("the ray hits the plane");
        assert_eq!(at.cell, [5, 5]);
        assert!(at.point.length() < 1e-12, "{}", at.point);
        assert_eq!(at.value, -1.0);
        let probe = lesson.probe(&input, &params, &outcome, &at).unwrap();
        let row = |label: &str| probe.value(label).unwrap();
        assert_eq!(row("distance"), "1.000000");
        // Words, not `face of face N` (the cube's face centre is a vertex here).
        assert!(
            row("feature").starts_with("at a vertex of face "),
            "{}",
            row("feature")
        );
        assert_eq!(feature_words(sdf::Feature::Face, 3), "inside face 3");
        assert_eq!(
            feature_words(sdf::Feature::Edge(1), 7),
            "on an edge of face 7"
        );
        assert!(
            row("ray crossings").ends_with("(inside)"),
            "{}",
            row("ray crossings")
        );
        assert!(
            row("winding number").starts_with("1.0000"),
            "{}",
            row("winding number")
        );
        assert_eq!(probe.markers.len(), 2);
        assert_eq!(probe.arrows[0].vectors[0].length(), 1.0);
    }

    #[test]
    fn display_parameters_redraw_from_the_previous_field() {
        let lesson = SignedDistance;
        let mut input = Inputs::new(procedural::bumpy(), "builtin:bumpy");
        let mut params = lesson.params_for_step(None).unwrap();
        params
            .set_pair("b1", lesson.params(), "resolution=30")
            .unwrap();
        let first = lesson.run(&input, &params, &Progress::default()).unwrap();
        assert!(first.notes.is_empty(), "{:?}", first.notes);
        input.previous = first.state.clone();
        // A Run with the same parameters computes afresh.
        let again = lesson.run(&input, &params, &Progress::default()).unwrap();
        assert!(again.notes.is_empty(), "{:?}", again.notes);
        input.reuse = true;
        // Only the colouring changes: the field is re-drawn, not recomputed.
        params
            .set_pair("b1", lesson.params(), "show=vertex_error")
            .unwrap();
        let second = lesson.run(&input, &params, &Progress::default()).unwrap();
        assert!(
            second.notes.iter().any(|n| n.contains("re-drawn")),
            "{:?}",
            second.notes
        );
        assert_eq!(first.timings, second.timings);
        assert_eq!(first.metrics, second.metrics);
        assert_eq!(second.scene.planes[0].name, "nearest-vertex error");
        // A computing parameter changes: computed afresh.
        params
            .set_pair("b1", lesson.params(), "offset=0.3")
            .unwrap();
        let third = lesson.run(&input, &params, &Progress::default()).unwrap();
        assert!(third.notes.is_empty(), "{:?}", third.notes);
        assert_ne!(first.scene.planes[0].origin, third.scene.planes[0].origin);
        // Another mesh's state is not used.
        let mut other = Inputs::new(procedural::torus(), "builtin:torus");
        other.previous = first.state.clone();
        let fourth = lesson.run(&other, &params, &Progress::default()).unwrap();
        assert!(fourth.notes.is_empty(), "{:?}", fourth.notes);
    }
}
