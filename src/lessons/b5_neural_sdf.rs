//! B5 — a SIREN neural signed distance field, trained live on the mesh and measured
//! against the exact field of B1 on the same queries.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;

use crate::math::DVec3;
use crate::mesh::{TriMesh, procedural};
use crate::neural::{
    self, Architecture, Ending, FitSettings, LossWeights, ModelInfo, Objective, Siren,
    TrainSettings, Validation,
};
use crate::sdf::{self, SdfMethod, Sign};

use super::{
    Choices, Inputs, Lesson, LessonError, LessonState, LineSet, Outcome, ParamError, ParamKind,
    ParamSpec, Params, PlaneAxis, Progress, SamplePlane, SceneMesh, Series, timed,
};

/// Lesson B5: train a SIREN, watch its error shrink, time it against the exact methods.
#[derive(Debug, Default)]
pub struct NeuralSdf;

/// Training shards: fixed (not the machine's core count) so that a seed gives the
/// same model on every machine; on one core the two shards run one after the other.
const SHARDS: usize = 2;
/// The plane is evaluated again every this many steps while training.
const PLANE_EVERY: usize = 200;
/// Validation points per set.
const VALIDATION_POINTS: usize = 5000;
/// Samples per side of the plane (the b1 plane's default).
const PLANE_RESOLUTION: usize = 120;

crate::id_enum! {
    /// What the plane is coloured by.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Shown {
        /// The network's signed distance.
        Network = "network",
        /// Network − exact.
        Error = "error",
        /// The exact signed distance.
        Exact = "exact",
    }
}

/// What a B5 run does, from its parameters (the only place B5 reads them).
#[derive(Debug, Clone, PartialEq)]
struct NeuralSettings {
    /// The network, its training and its validation (b5's experiment, which
    /// `geolab siren train` runs too).
    fit: FitSettings,
    /// A model to load instead of training ("" trains).
    model_file: String,
    /// Where to save the model ("" does not).
    save_to: String,
    /// The plane's normal axis, 0, 1 or 2, and where it sits (−1 to 1 across the box).
    axis: usize,
    offset: f64,
    show: Shown,
    /// Whether the timing table (network against the exact methods) is run.
    timing: bool,
}

impl TryFrom<&Params> for NeuralSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        let seed = params.int("seed")?;
        let time_limit = params.float("time_limit")?;
        Ok(Self {
            fit: FitSettings {
                architecture: Architecture {
                    hidden: params.count("hidden")?,
                    layers: params.count("layers")?,
                    omega0: neural::OMEGA0,
                },
                train: TrainSettings {
                    objective: params.choice("objective")?,
                    steps: params.count("steps")?,
                    batch: params.count("batch")?,
                    learning_rate: params.float("lr")?,
                    seed: u64::try_from(seed).map_err(|_| ParamError::Invalid {
                        id: "seed".into(),
                        value: seed.to_string(),
                        allowed: "a whole number ≥ 0".into(),
                    })?,
                    time_limit_secs: Some(time_limit).filter(|&t| t > 0.0),
                    threads: SHARDS,
                    weights: LossWeights::REFERENCE,
                },
                validation_points: VALIDATION_POINTS,
            },
            model_file: params.text("model_file")?.to_owned(),
            save_to: params.text("save_to")?.to_owned(),
            axis: params.choice::<PlaneAxis>("axis")?.index(),
            offset: params.float("offset")?,
            show: params.choice("show")?,
            timing: params.flag("timing")?,
        })
    }
}

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        id: "objective",
        label: "objective",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<Objective>(),
            default: "siren",
        },
        help: "siren: the paper's loss on surface points with normals; supervised: exact distances from the BVH engine",
        display_only: false,
    },
    ParamSpec {
        id: "hidden",
        label: "width",
        unit: "",
        kind: ParamKind::Int {
            min: 8,
            max: 256,
            default: 64,
        },
        help: "neurons per sine layer (the CLI's default is 128)",
        display_only: false,
    },
    ParamSpec {
        id: "layers",
        label: "hidden layers",
        unit: "",
        kind: ParamKind::Int {
            min: 1,
            max: 5,
            default: 3,
        },
        help: "sine layers after the first (3: five linear layers, four sines)",
        display_only: false,
    },
    ParamSpec {
        id: "steps",
        label: "steps",
        unit: "",
        kind: ParamKind::Int {
            min: 10,
            max: 20_000,
            default: 600,
        },
        help: "Adam steps; Stop keeps the model trained so far",
        display_only: false,
    },
    ParamSpec {
        id: "batch",
        label: "batch",
        unit: "points",
        kind: ParamKind::Int {
            min: 64,
            max: 16_384,
            default: 1024,
        },
        help: "surface points per step; as many off-surface points join them",
        display_only: false,
    },
    ParamSpec {
        id: "lr",
        label: "learning rate",
        unit: "",
        kind: ParamKind::Float {
            min: 1e-5,
            max: 1e-2,
            default: 1e-4,
            log: true,
        },
        help: "Adam's step size (no weight decay); the reference uses 1e-4",
        display_only: false,
    },
    ParamSpec {
        id: "seed",
        label: "seed",
        unit: "",
        kind: ParamKind::Int {
            min: 0,
            max: 1_000_000,
            default: 1,
        },
        help: "the initial weights and every sample; the same seed gives the same model",
        display_only: false,
    },
    ParamSpec {
        id: "time_limit",
        label: "time limit",
        unit: "s",
        kind: ParamKind::Float {
            min: 0.0,
            max: 3600.0,
            default: 0.0,
            log: false,
        },
        help: "stop training after this many seconds and keep the model (0: no limit)",
        display_only: false,
    },
    ParamSpec {
        id: "model_file",
        label: "load model",
        unit: "",
        kind: ParamKind::Text {
            default: "",
            hint: "a .safetensors model from `geolab siren train` or Save (empty: train)",
        },
        help: "load a trained model instead of training (empty: train one with the settings above)",
        display_only: false,
    },
    ParamSpec {
        id: "save_to",
        label: "save model to",
        unit: "",
        kind: ParamKind::Text {
            default: "",
            hint: "a .safetensors path (empty: not saved)",
        },
        help: "save the model on screen to this file (press Enter); `geolab sdf --method siren --model FILE` queries it",
        display_only: true,
    },
    ParamSpec {
        id: "axis",
        label: "plane normal",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<PlaneAxis>(),
            default: "y",
        },
        help: "the axis the sample plane is perpendicular to (as in b1)",
        display_only: true,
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
        display_only: true,
    },
    ParamSpec {
        id: "show",
        label: "colour by",
        unit: "",
        kind: ParamKind::Choice {
            options: Choices::of::<Shown>(),
            default: "network",
        },
        help: "network: its distance; error: network minus exact; exact: bvh + pseudonormal",
        display_only: true,
    },
    ParamSpec {
        id: "timing",
        label: "timing table",
        unit: "",
        kind: ParamKind::Bool { default: false },
        help: "time brute, kdtree, bvh and the network on the lab's query sets (some seconds)",
        display_only: true,
    },
];

/// A trained (or loaded) model and what its training said, kept across display changes.
struct B5State {
    mesh: Arc<TriMesh>,
    key: Vec<(String, String)>,
    model: Arc<Siren>,
    history: Arc<Vec<neural::LossTerms>>,
    objective: Objective,
    ending: Option<Ending>,
    train_secs: f64,
    data_secs: f64,
    validation: Validation,
    validation_secs: f64,
    loaded_from: Option<String>,
    /// What a saved file records: the loaded file's own, or this training's.
    info: ModelInfo,
    /// `[step, mean |network − exact|]` on the training run's plane, every
    /// [`PLANE_EVERY`] steps and at the end.
    plane_history: Arc<Vec<[f64; 2]>>,
    /// What the user should know about this model (loaded from another mesh's file).
    notes: Vec<String>,
    /// The timing table of this model, once timed: its metrics, series, grid and note
    /// (a re-draw shows it again instead of timing for seconds).
    timing: std::sync::OnceLock<Outcome>,
}

/// Draws a model's outcome from its state, the plane's values when already known, and
/// extra notes.
type Draw<'a> =
    dyn Fn(&B5State, Option<&[f64]>, &[String]) -> Result<Outcome, LessonError> + Sync + 'a;

fn training_key(params: &Params) -> Vec<(String, String)> {
    params
        .iter()
        .filter(|(id, _)| PARAMS.iter().any(|p| p.id == *id && !p.display_only))
        .map(|(id, v)| (id.to_owned(), v.to_string()))
        .collect()
}

/// The b1 plane of `settings` on `mesh`: points, corner and extents.
fn plane(
    mesh: &TriMesh,
    settings: &NeuralSettings,
) -> Result<(Vec<DVec3>, DVec3, DVec3, DVec3), LessonError> {
    let axis = settings.axis;
    let bounds = mesh.bounding_box();
    let offset =
        bounds.center()[axis] + settings.offset * 0.5 * (bounds.max[axis] - bounds.min[axis]);
    Ok(sdf::plane_queries(
        &bounds,
        axis,
        offset,
        PLANE_RESOLUTION,
        0.1,
    )?)
}

fn exact(mesh: &TriMesh, points: &[DVec3]) -> Vec<f64> {
    sdf::signed_distance(mesh, points, SdfMethod::Bvh, Sign::Pseudonormal)
        .0
        .into_iter()
        .map(|s| s.sdf)
        .collect()
}

/// The loss terms as one plot: the total and each weighted term, per step (log y).
fn loss_series(history: &[neural::LossTerms], objective: Objective) -> Series {
    let names = neural::LossTerms::default().named(objective);
    let x: Vec<f64> = (1..=history.len()).map(|s| s as f64).collect();
    let column = |k: usize| {
        history
            .iter()
            .map(|t| t.named(objective)[k].1)
            .collect::<Vec<f64>>()
    };
    let mut series = Series::line(
        "loss",
        "step",
        names[0].0,
        x.iter().zip(column(0)).map(|(&x, y)| [x, y]).collect(),
    )
    .with_log_y()
    .with_axis_label("weighted loss");
    for (k, (name, _)) in names.iter().enumerate().skip(1) {
        series = series.with_companion(name, column(k));
    }
    series
}

/// The state of a model loaded from `file` (not trained here), validated on `mesh` as
/// a model trained with `fit` would be (the same validation sets).
fn loaded(
    mesh: &Arc<TriMesh>,
    key: Vec<(String, String)>,
    fit: &FitSettings,
    file: String,
) -> Result<B5State, LessonError> {
    let objective = fit.train.objective;
    let (model, info) = neural::load(Path::new(&file))?;
    let mut notes = vec![format!("loaded the model {file} (not trained here)")];
    if info
        .mesh_hash
        .as_deref()
        .is_some_and(|h| h != mesh.content_hash_hex())
    {
        notes.push(format!(
            "this model was trained on another mesh ({}): its distances are that mesh's",
            if info.mesh_name.is_empty() {
                "unnamed"
            } else {
                &info.mesh_name
            }
        ));
    }
    let (validation, validation_secs) = neural::evaluate(&model, mesh, fit)?;
    Ok(B5State {
        mesh: Arc::clone(mesh),
        key,
        model: Arc::new(model),
        history: Arc::new(Vec::new()),
        objective,
        ending: None,
        train_secs: 0.0,
        data_secs: 0.0,
        validation,
        validation_secs,
        loaded_from: Some(file),
        info,
        plane_history: Arc::new(Vec::new()),
        notes,
        timing: std::sync::OnceLock::new(),
    })
}

impl NeuralSdf {
    /// Trains (or loads) the model of `run`, publishing the loss and the plane as it
    /// goes when the caller listens; `key` names the parameters it depends on.
    fn fit(
        &self,
        input: &Inputs,
        (run, key): (&NeuralSettings, Vec<(String, String)>),
        progress: &Progress,
        (plane_points, plane_exact): (&[DVec3], &[f64]),
        draw: &Draw<'_>,
    ) -> Result<B5State, LessonError> {
        let mesh = &input.mesh;
        let objective = run.fit.train.objective;
        let file = run.model_file.clone();
        if !file.is_empty() {
            return loaded(mesh, key, &run.fit, file);
        }
        progress.report(
            0.0,
            if objective == Objective::Supervised {
                "exact distances for the samples"
            } else {
                "sampling the surface"
            },
        );
        let mut history: Vec<neural::LossTerms> = Vec::new();
        let mut plane_values: Option<Vec<f64>> = None;
        let mut plane_history: Vec<[f64; 2]> = Vec::new();
        let plane_mae = |values: &[f64]| {
            values
                .iter()
                .zip(plane_exact)
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
                / values.len().max(1) as f64
        };
        let mut cancelled = false;
        let mut draw_error: Option<LessonError> = None;
        let placeholder = Validation {
            mae_near: f64::NAN,
            mae_box: f64::NAN,
            max_error: f64::NAN,
            sign_error_rate: f64::NAN,
            inside_rate: f64::NAN,
            inside_sign_error_rate: f64::NAN,
            eikonal_residual: f64::NAN,
            diagonal: mesh.bounding_box().diagonal(),
            points: 0,
        };
        let fitted = neural::fit(mesh, &input.mesh_name, &run.fit, &mut |report, model| {
            history.push(report.terms);
            progress.report(
                report.step as f64 / report.steps as f64,
                &format!(
                    "step {} of {}: loss {}",
                    report.step,
                    report.steps,
                    super::format::number(report.terms.total)
                ),
            );
            // The plane every PLANE_EVERY steps (about 1 % of the training time).
            if report.step % PLANE_EVERY == 0 || report.step == 1 {
                plane_values = model.try_distances(plane_points).ok();
                if let Some(v) = &plane_values {
                    plane_history.push([report.step as f64, plane_mae(v)]);
                }
            }
            if progress.publish_due() {
                let partial = B5State {
                    mesh: Arc::clone(mesh),
                    key: Vec::new(),
                    model: Arc::new(model.clone()),
                    history: Arc::new(history.clone()),
                    objective,
                    ending: None,
                    train_secs: report.train_secs,
                    data_secs: report.data_secs,
                    validation: placeholder,
                    validation_secs: 0.0,
                    loaded_from: None,
                    info: ModelInfo::default(),
                    plane_history: Arc::new(plane_history.clone()),
                    notes: Vec::new(),
                    timing: std::sync::OnceLock::new(),
                };
                let note = format!(
                    "training: step {} of {} ({:.0} s); the plane refreshes every {PLANE_EVERY} steps, the errors at the end (Stop keeps this model)",
                    report.step, report.steps, report.train_secs
                );
                match draw(&partial, plane_values.as_deref(), &[note]) {
                    Ok(outcome) => progress.publish(outcome),
                    Err(e) => draw_error = Some(e),
                }
            }
            if progress.is_cancelled() {
                cancelled = true;
                return ControlFlow::Break(());
            }
            if progress.is_stop_requested() || draw_error.is_some() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })?;
        if cancelled {
            return Err(LessonError::Cancelled);
        }
        if let Some(e) = draw_error {
            return Err(e);
        }
        let neural::Fitted { trained, info } = fitted;
        if let Ok(v) = trained.model.try_distances(plane_points)
            && plane_history
                .last()
                .is_none_or(|p| p[0] < trained.steps as f64)
        {
            plane_history.push([trained.steps as f64, plane_mae(&v)]);
        }
        progress.report(1.0, "validating against the exact field");
        let (validation, validation_secs) = neural::evaluate(&trained.model, mesh, &run.fit)?;
        Ok(B5State {
            mesh: Arc::clone(mesh),
            key,
            model: Arc::new(trained.model),
            history: Arc::new(trained.history),
            objective,
            ending: Some(trained.ending),
            train_secs: trained.train_secs,
            data_secs: trained.data_secs,
            validation,
            validation_secs,
            loaded_from: None,
            info,
            plane_history: Arc::new(plane_history),
            notes: Vec::new(),
            timing: std::sync::OnceLock::new(),
        })
    }
}

/// The lab's timing table: (query set, points) for brute, kdtree, bvh and the network.
fn timing_table(
    mesh: &TriMesh,
    model: &Siren,
    train_secs: Option<f64>,
    plane_points: &[DVec3],
    outcome: &mut Outcome,
    progress: &Progress,
) -> Result<(), LessonError> {
    let bounds = mesh.bounding_box();
    let center = bounds.center();
    let radius = 0.25 * bounds.diagonal();
    let sphere: Vec<DVec3> = procedural::icosphere(2)
        .positions()
        .iter()
        .map(|&p| center + p.normalize_or_zero() * radius)
        .collect();
    let sets: [(&str, Vec<DVec3>); 4] = [
        ("plane", plane_points.to_vec()),
        ("sphere_162", sphere),
        ("box_14k", sdf::box_queries(&bounds, 14_000, 0x7431)),
        ("box_1m", sdf::box_queries(&bounds, 1_000_000, 0x7432)),
    ];
    const METHODS: [&str; 4] = ["brute", "kdtree", "bvh", "siren"];
    let mut rows: Vec<(f64, [f64; 4])> = Vec::new();
    let mut brute_per_query_face = None;
    let mut build = [0.0f64; 3];
    let network = sdf::TimedField {
        name: METHODS[3],
        field: model,
        build_secs: 0.0,
    };
    for (k, (name, points)) in sets.iter().enumerate() {
        progress.report(k as f64 / 4.0, &format!("timing table: {name}"));
        // Brute force on 1M points would take minutes: timed on 14k, scaled.
        let extrapolated = points.len() > 20_000;
        let methods: &[SdfMethod] = if extrapolated {
            &SdfMethod::ALL[1..]
        } else {
            &SdfMethod::ALL
        };
        // The query cost; the build (tree, sign data) is reported apart.
        let settings = sdf::TimingSettings::every(methods, &[Sign::Pseudonormal], 1);
        let table = sdf::timing_table(mesh, points, &settings, &[network], &mut |_, _, _| {
            if progress.is_cancelled() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .ok_or(LessonError::Cancelled)?;
        let mut secs = [0.0; 4];
        for row in &table {
            let Some(m) = METHODS.iter().position(|&m| m == row.method) else {
                continue;
            };
            if m == 3 && !row.max_abs_diff.is_finite() {
                return Err(LessonError::Diverged(format!(
                    "the network's distances on the {name} set are not all finite numbers: its weights overflow there"
                )));
            }
            secs[m] = row.median_secs;
            if m < 3 {
                build[m] = build[m].max(row.build_secs);
            }
        }
        if extrapolated {
            secs[0] = brute_per_query_face.unwrap_or(0.0)
                * points.len() as f64
                * mesh.face_count() as f64;
        } else if *name == "box_14k" {
            brute_per_query_face = Some(secs[0] / (points.len() as f64 * mesh.face_count() as f64));
        }
        rows.push((points.len() as f64, secs));
    }
    const NAMES: [[&str; 4]; 4] = [
        [
            "time_plane_brute",
            "time_plane_kdtree",
            "time_plane_bvh",
            "time_plane_siren",
        ],
        [
            "time_sphere_162_brute",
            "time_sphere_162_kdtree",
            "time_sphere_162_bvh",
            "time_sphere_162_siren",
        ],
        [
            "time_box_14k_brute",
            "time_box_14k_kdtree",
            "time_box_14k_bvh",
            "time_box_14k_siren",
        ],
        [
            "time_box_1m_brute_extrapolated",
            "time_box_1m_kdtree",
            "time_box_1m_bvh",
            "time_box_1m_siren",
        ],
    ];
    for (names, (_, secs)) in NAMES.iter().zip(&rows) {
        for (name, s) in names.iter().zip(secs) {
            outcome.metric(name, *s, "s");
        }
    }
    let set_names = ["plane", "sphere", "box", "box"];
    outcome.grids.push(super::MetricGrid {
        title: "query time, set × method (brute force on the 1M set: scaled from 14k)".into(),
        corner: "points".into(),
        columns: METHODS.iter().map(|m| (*m).to_owned()).collect(),
        rows: NAMES
            .iter()
            .zip(&rows)
            .zip(set_names)
            .map(|((names, (n, _)), set)| {
                (
                    format!("{} ({set})", super::format::count(*n)),
                    names.iter().map(|n| Some(*n)).collect(),
                )
            })
            .collect(),
    });
    let mut series = Series::line(
        "timing_table",
        "log10 queries",
        METHODS[0],
        rows.iter().map(|(n, s)| [n.log10(), s[0]]).collect(),
    )
    .as_points()
    .with_log_y()
    .with_axis_label("query seconds");
    for (m, method) in METHODS.iter().enumerate().skip(1) {
        series = series.with_companion(method, rows.iter().map(|(_, s)| s[m]).collect());
    }
    outcome.series.push(series);
    outcome.metric("build_kdtree_secs", build[1], "s");
    outcome.metric("build_bvh_secs", build[2], "s");
    outcome.notes.push(format!(
        "timing table (query seconds): the plane ({} points), a sphere of {} points, {} and {} points uniform in the box; brute force on the 1M set is the 14k time scaled by the number of points (marked _extrapolated). Built apart, for each set: the kd-tree in at most {:.1} ms, the BVH with the sign data in at most {:.1} ms; the network {}.",
        super::format::count(rows[0].0),
        super::format::count(rows[1].0),
        super::format::count(rows[2].0),
        super::format::count(rows[3].0),
        1e3 * build[1],
        1e3 * build[2],
        match train_secs {
            Some(t) => format!("trained once, in {t:.1} s"),
            None => "was loaded from its file (its training time is in the file's train.train_secs)".into(),
        }
    ));
    Ok(())
}

impl Lesson for NeuralSdf {
    fn id(&self) -> &'static str {
        "b5"
    }

    fn title(&self) -> &'static str {
        "Neural SDF (SIREN)"
    }

    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }

    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/b5_neural_sdf.md")
    }
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        NeuralSettings::try_from(params).map(drop)
    }

    fn can_stop(&self) -> bool {
        true
    }

    fn estimated_secs(&self, _input: &Inputs, params: &Params) -> Option<f64> {
        let settings = NeuralSettings::try_from(params).ok()?;
        if !settings.model_file.is_empty() {
            return Some(0.5);
        }
        // About 1.5e-10 s per (point × weight) of a step on 2 cores, forward and
        // backward (3 × 64 with 2 × 1024 points: 3.7 ms a step).
        let per_step = 1.5e-10
            * 2.0
            * settings.fit.train.batch as f64
            * settings.fit.architecture.parameter_count() as f64;
        Some(per_step * settings.fit.train.steps as f64)
    }

    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = NeuralSettings::try_from(params)?;
        let mesh = &input.mesh;
        let key = training_key(params);
        let (plane_points, origin, u, v) = plane(mesh, &settings)?;
        let (plane_exact, exact_secs) = timed(|| exact(mesh, &plane_points));
        let previous = input
            .previous
            .as_ref()
            .and_then(|s| s.get::<Arc<B5State>>())
            .filter(|s| Arc::ptr_eq(&s.mesh, mesh) && s.key == key)
            .cloned();
        let draw = |state: &B5State,
                    values: Option<&[f64]>,
                    notes: &[String]|
         -> Result<Outcome, LessonError> {
            let values = match values {
                Some(v) => v.to_vec(),
                None => state.model.try_distances(&plane_points)?,
            };
            let mut outcome = draw_outcome(
                input,
                settings.show,
                state,
                &plane_points,
                &values,
                &plane_exact,
                (origin, u, v),
            )?;
            outcome.timing("exact_plane", exact_secs);
            outcome.notes.extend(notes.iter().cloned());
            Ok(outcome)
        };
        let (state, redrawn) = match previous {
            Some(state) if input.reuse => (state, true),
            _ => (
                Arc::new(self.fit(
                    input,
                    (&settings, key),
                    progress,
                    (&plane_points, &plane_exact),
                    &draw,
                )?),
                false,
            ),
        };
        let (values, network_secs) = timed(|| state.model.try_distances(&plane_points));
        let values = values?;
        let mut outcome = draw(&state, Some(&values), &[])?;
        outcome.timing("network_plane", network_secs);
        if redrawn {
            outcome.reused = true;
            outcome.notes.push("re-drawn with the model on screen: its training parameters are unchanged, so it is not retrained (Run trains afresh)".into());
        }
        if settings.timing {
            let table = match state.timing.get() {
                Some(table) => {
                    outcome.notes.push("the timing table is the one this model was timed with (on the plane of that run); Run times afresh".into());
                    table.clone()
                }
                None => {
                    let trained = state.loaded_from.is_none().then_some(state.train_secs);
                    let mut table = Outcome::default();
                    timing_table(
                        mesh,
                        &state.model,
                        trained,
                        &plane_points,
                        &mut table,
                        progress,
                    )?;
                    // Only a finished table is kept: a cancelled one is an error above.
                    let _ = state.timing.set(table.clone());
                    table
                }
            };
            outcome.metrics.extend(table.metrics);
            outcome.series.extend(table.series);
            outcome.notes.extend(table.notes);
            outcome.grids.extend(table.grids);
        }
        let save_to = settings.save_to.as_str();
        if !save_to.is_empty() {
            // The model's own record: a loaded file's mesh and training, or this run's.
            neural::save(&state.model, &state.info, Path::new(save_to))?;
            outcome.notes.push(format!("saved the model to {save_to}: `geolab sdf MESH --method siren --model {save_to}` queries it"));
        }
        outcome.state = Some(LessonState::new(state));
        Ok(outcome)
    }
}

/// The outcome of a model on screen: its plane, contours, errors, losses.
fn draw_outcome(
    input: &Inputs,
    shown: Shown,
    state: &B5State,
    plane_points: &[DVec3],
    values: &[f64],
    plane_exact: &[f64],
    (origin, u, v): (DVec3, DVec3, DVec3),
) -> Result<Outcome, LessonError> {
    let mut outcome = Outcome::default();
    let n = PLANE_RESOLUTION;
    let diag = input.mesh.bounding_box().diagonal();
    let error: Vec<f64> = values.iter().zip(plane_exact).map(|(a, b)| a - b).collect();
    let plane_mae = error.iter().map(|e| e.abs()).sum::<f64>() / error.len().max(1) as f64;
    let plane_max = error.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let val = &state.validation;
    let steps = state.history.len();
    outcome.count("steps", steps, "");
    outcome.count(
        "network_parameters",
        state.model.architecture.parameter_count(),
        "",
    );
    outcome.metric("train_secs", state.train_secs, "s");
    if steps > 0 {
        outcome.metric("ms_per_step", 1e3 * state.train_secs / steps as f64, "ms");
        if let Some(last) = state.history.last() {
            outcome.metric("loss_final", last.total, "");
        }
    }
    if val.points > 0 {
        outcome.metric("mae_near", val.mae_near, "");
        outcome.metric("mae_near_pct", 100.0 * val.mae_near / diag, "% of diagonal");
        outcome.metric("mae_box", val.mae_box, "");
        outcome.metric("mae_box_pct", 100.0 * val.mae_box / diag, "% of diagonal");
        outcome.metric("max_error", val.max_error, "");
        outcome.metric("sign_error_pct", 100.0 * val.sign_error_rate, "%");
        outcome.metric("inside_pct", 100.0 * val.inside_rate, "% of the box");
        if val.inside_sign_error_rate.is_finite() {
            outcome.metric(
                "inside_sign_error_pct",
                100.0 * val.inside_sign_error_rate,
                "% of the inside",
            );
        }
        outcome.metric("eikonal_residual", val.eikonal_residual, "");
        outcome.timing("validation", state.validation_secs);
    }
    outcome.metric("plane_mae", plane_mae, "");
    outcome.metric("plane_mae_pct", 100.0 * plane_mae / diag, "% of diagonal");
    outcome.metric("plane_max_error", plane_max, "");
    outcome.timing("training", state.train_secs);
    outcome.timing("samples", state.data_secs);
    if !state.history.is_empty() {
        outcome
            .series
            .push(loss_series(&state.history, state.objective));
    }
    if !state.plane_history.is_empty() {
        outcome.series.push(
            Series::line(
                "plane_error",
                "step",
                "plane mean |error|",
                state.plane_history.to_vec(),
            )
            .with_log_y(),
        );
    }
    let (plane_values, name) = match shown {
        Shown::Error => (error, "network − exact"),
        Shown::Exact => (plane_exact.to_vec(), "exact signed distance"),
        Shown::Network => (values.to_vec(), "network's signed distance"),
    };
    outcome.scene.meshes.push(SceneMesh {
        name: input.mesh_name.clone(),
        mesh: Arc::clone(&input.mesh),
        scalars: None,
        color: None,
        world_from_body: crate::math::DMat4::IDENTITY,
    });
    outcome.scene.lines.push(LineSet {
        name: "exact zero contour".into(),
        segments: sdf::zero_contour(plane_exact, [n, n], origin, u, v),
        color: [0.05, 0.05, 0.05],
    });
    outcome.scene.lines.push(LineSet {
        name: "network zero contour".into(),
        segments: sdf::zero_contour(values, [n, n], origin, u, v),
        color: [0.95, 0.55, 0.1],
    });
    outcome.scene.planes.push(SamplePlane {
        name: name.into(),
        origin,
        u,
        v,
        resolution: [n, n],
        values: plane_values,
        is_signed: true,
    });
    outcome.samples = Some(super::Table {
        columns: vec!["x", "y", "z", "network", "exact", "error"],
        rows: plane_points
            .iter()
            .zip(values)
            .zip(plane_exact)
            .map(|((p, a), b)| vec![p.x, p.y, p.z, *a, *b, a - b])
            .collect(),
    });
    outcome.notes.extend(state.notes.iter().cloned());
    match (&state.loaded_from, state.ending) {
        // A loaded model's own notes (above) say where it came from, once.
        (Some(_), _) => {}
        (None, Some(Ending::TimeLimit)) => outcome.notes.push(format!(
            "the time limit ended the training after {steps} steps; the model so far is kept"
        )),
        (None, Some(Ending::Stopped)) => outcome.notes.push(format!(
            "stopped early: the model after {steps} steps is kept"
        )),
        _ => {}
    }
    outcome.notes.push(
        "black: the exact zero contour (the mesh's cut); orange: where the network is zero. Errors are against bvh + pseudonormal, in mesh units.".into(),
    );
    Ok(outcome)
}
