//! The lesson contract: a lesson is a pure function from parameters to an
//! [`Outcome`]. The CLI, the GUI and sweeps all call [`run_experiment`]; nothing here or
//! below imports a UI toolkit.

mod a1_differential_coordinates;
mod a2_laplacian_smoothing;
mod a3_taubin_smoothing;
pub mod axis;
mod b1_signed_distance;
mod b2_normals_field;
mod b3_collision_detection;
mod b4_collision_response;
mod b5_neural_sdf;
mod collision_run;
pub mod format;
mod outcome;
mod params;
mod probe;
mod progress;
mod smoothing_run;
mod steps;

use crate::platform::Instant;
use std::sync::Arc;

pub use a1_differential_coordinates::DifferentialCoordinates;
pub use a2_laplacian_smoothing::LaplacianSmoothing;
pub use a3_taubin_smoothing::TaubinSmoothing;
pub use b1_signed_distance::SignedDistance;
pub use b2_normals_field::NormalsField;
pub use b3_collision_detection::CollisionDetection;
pub use b4_collision_response::CollisionResponse;
pub use b5_neural_sdf::NeuralSdf;
pub use outcome::{
    Animation, Arrows, LineSet, Marker, Metric, MetricGrid, MetricKind, Outcome, PoseKey,
    SamplePlane, Scene, SceneMesh, Series, SeriesStyle, Table, Timing, Track, VertexScalars,
};
pub use params::{Choices, ParamError, ParamKind, ParamSpec, Params, Value};
pub use probe::{LessonState, Probe, ProbePoint, ProbeRow, pick_plane_sample};
pub use progress::{Progress, ProgressFn, PublishFn};
pub use steps::{Figure, FigureMesh, LessonText, Step, SweepPreset, figures, parse_lesson_text};

use crate::geometry::GeometryError;
use crate::mesh::{MeshError, TriMesh};

/// What a lesson runs on.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// The mesh (shared: the GUI keeps it while runs come and go).
    pub mesh: Arc<TriMesh>,
    /// Where it came from (`builtin:bumpy`, a path), for reports.
    pub mesh_name: String,
    /// The state of the previous run of the same lesson on the same mesh, when there is
    /// one ([`Outcome::state`]): a lesson may reuse what it built (a tree). Lessons
    /// check that it is theirs and still fits.
    pub previous: Option<LessonState>,
    /// Whether the lesson may reuse `previous`'s results where the parameters they
    /// depend on are unchanged (a field, a trained model, a timing table): true for a
    /// run the app starts by itself after a change, false for Run or Repeat, which
    /// compute everything afresh. A run that reuses says so ([`Outcome::reused`]).
    pub reuse: bool,
}

impl Inputs {
    /// Inputs from a mesh and its name.
    pub fn new(mesh: TriMesh, mesh_name: impl Into<String>) -> Self {
        Self {
            mesh: Arc::new(mesh),
            mesh_name: mesh_name.into(),
            previous: None,
            reuse: false,
        }
    }
}

/// Why a lesson run failed.
#[derive(Debug, thiserror::Error)]
pub enum LessonError {
    /// A parameter was bad.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A mesh could not be used.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A geometry computation failed.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A query set could not be made.
    #[error(transparent)]
    Query(#[from] crate::sdf::QueryError),
    /// The run would take far too long (an O(F)-per-query method on a large set).
    #[error("{0}")]
    TooLarge(String),
    /// An iteration blew up: the positions stopped being finite numbers.
    #[error("{0}")]
    Diverged(String),
    /// A collision scenario could not be read or built.
    #[error(transparent)]
    Scenario(#[from] crate::physics::ScenarioError),
    /// A time-of-impact search failed (a cancelled one is [`LessonError::Cancelled`]).
    #[error(transparent)]
    Toi(crate::physics::ToiError),
    /// A body that needs a mass (the collision response) is not a solid.
    #[error("body {body} ({mesh}) has no mass: {why}")]
    NoMass {
        /// 1 or 2.
        body: usize,
        /// Its mesh.
        mesh: String,
        /// Why it is not a solid.
        why: String,
    },
    /// A neural field could not be trained, loaded or saved.
    #[error(transparent)]
    Neural(#[from] crate::neural::NeuralError),
    /// The run was cancelled through its [`Progress`].
    #[error("cancelled")]
    Cancelled,
    /// A step number that the lesson does not have.
    #[error("lesson {lesson} has steps 1 to {count}; there is no step {step}")]
    NoSuchStep {
        /// The lesson.
        lesson: String,
        /// The step asked for.
        step: usize,
        /// How many there are.
        count: usize,
    },
}

impl From<crate::physics::ToiError> for LessonError {
    fn from(e: crate::physics::ToiError) -> Self {
        match e {
            crate::physics::ToiError::Cancelled => Self::Cancelled,
            other => Self::Toi(other),
        }
    }
}

/// One lesson: its id, title, parameters, text and the run itself.
pub trait Lesson: Send + Sync {
    /// Short id: the CLI argument and the prefix of its files (`a3`).
    fn id(&self) -> &'static str;
    /// Title (`Taubin λ|μ smoothing`).
    fn title(&self) -> &'static str;
    /// The parameters: sliders, `--set` keys, CSV columns.
    fn params(&self) -> &'static [ParamSpec];
    /// The lesson text in Markdown (`lessons/<id>_<topic>.md`), with its steps.
    fn markdown(&self) -> &'static str;
    /// The mesh used when none is given.
    fn default_mesh(&self) -> &'static str {
        "builtin:bumpy"
    }
    /// Reads `params` into the lesson's typed settings (the one place it reads them),
    /// without running: an id the spec does not declare, or a value the settings
    /// refuse, is the error [`Lesson::run`] would give.
    fn check_settings(&self, params: &Params) -> Result<(), ParamError>;

    /// Runs the lesson. `params` must have been validated against [`Lesson::params`].
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError>;

    /// What the lesson says about the plane sample `at` of `outcome` (a run of this
    /// lesson with `params` on `input`): rows and overlay primitives, or None when the
    /// lesson has nothing to say there (the default).
    fn probe(
        &self,
        input: &Inputs,
        params: &Params,
        outcome: &Outcome,
        at: &ProbePoint,
    ) -> Option<Probe> {
        let _ = (input, params, outcome, at);
        None
    }

    /// A rough estimate of a run's wall-clock seconds on this machine class (2 cores),
    /// before it starts; None only for parameters the lesson refuses. Every lesson
    /// gives one: the GUI shows it beside the progress and does not start a run
    /// estimated at more than a few seconds at launch; the CLI's bar shows it too.
    fn estimated_secs(&self, input: &Inputs, params: &Params) -> Option<f64>;

    /// The parameters that have no effect with `params`, each with why (a built-in
    /// scenario's choice when a scenario file replaces it): the GUI says so in place of
    /// a widget whose value would seem to hold. None by default.
    fn inactive_params(&self, params: &Params) -> Vec<(&'static str, &'static str)> {
        let _ = params;
        Vec::new()
    }

    /// Curves to draw over a sweep's heat map of parameters `x` against `y` (a
    /// stability boundary in (λ, μ)), each with its legend name, in (x, y) parameter
    /// values; `params` are the sweep's fixed parameters. None by default.
    fn sweep_overlays(
        &self,
        input: &Inputs,
        params: &Params,
        x: &str,
        y: &str,
    ) -> Vec<(String, Vec<[f64; 2]>)> {
        let _ = (input, params, x, y);
        Vec::new()
    }

    /// Whether a run can be stopped early and still give a result (see
    /// [`Progress`]: Stop keeps what a run has, Cancel discards).
    fn can_stop(&self) -> bool {
        false
    }

    /// The parsed text and steps.
    fn text(&self) -> LessonText {
        parse_lesson_text(self.markdown())
    }

    /// The mesh step `step` (1-based) loads: its preset's `mesh=`, else the lesson's
    /// default mesh (also for no step, or one that does not exist).
    fn mesh_for_step(&self, step: Option<usize>) -> String {
        step.and_then(|s| s.checked_sub(1))
            .and_then(|i| self.text().steps.into_iter().nth(i))
            .and_then(|s| s.mesh)
            .filter(|m| m != Step::ANY_MESH)
            .unwrap_or_else(|| self.default_mesh().to_owned())
    }

    /// Defaults, then the preset of `step` (1-based) if given.
    fn params_for_step(&self, step: Option<usize>) -> Result<Params, LessonError> {
        let mut params = Params::defaults(self.params());
        if let Some(step) = step {
            let steps = self.text().steps;
            let chosen = step
                .checked_sub(1)
                .and_then(|i| steps.get(i))
                .ok_or_else(|| LessonError::NoSuchStep {
                    lesson: self.id().to_owned(),
                    step,
                    count: steps.len(),
                })?;
            for pair in &chosen.preset {
                params.set_pair(self.id(), self.params(), pair)?;
            }
        }
        Ok(params)
    }
}

/// Every lesson, in teaching order.
pub fn all() -> Vec<Box<dyn Lesson>> {
    vec![
        Box::<DifferentialCoordinates>::default(),
        Box::<LaplacianSmoothing>::default(),
        Box::<TaubinSmoothing>::default(),
        Box::<SignedDistance>::default(),
        Box::<NormalsField>::default(),
        Box::<CollisionDetection>::default(),
        Box::<CollisionResponse>::default(),
        Box::<NeuralSdf>::default(),
    ]
}

/// The lesson with id `id`.
pub fn find(id: &str) -> Option<Box<dyn Lesson>> {
    all().into_iter().find(|l| l.id() == id)
}

/// Runs `lesson` once: the one entry every front-end (the CLI's `run`, the window's
/// jobs, a sweep's cells) goes through, so that what holds for one holds for all.
/// Today it adds [`Outcome::note_non_finite`]'s note to the lesson's own.
pub fn run_experiment(
    lesson: &dyn Lesson,
    input: &Inputs,
    params: &Params,
    progress: &Progress,
) -> Result<Outcome, LessonError> {
    let mut outcome = lesson.run(input, params, progress)?;
    outcome.note_non_finite();
    Ok(outcome)
}

/// Runs `f` and returns its result with the wall-clock seconds it took.
pub(crate) fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let value = f();
    (value, start.elapsed().as_secs_f64())
}

/// What the mesh's health means for normals and signs, as notes: an inside-out closed
/// mesh (consistently oriented but with negative volume: its faces are clockwise seen
/// from outside) flips every normal and sign; an open or non-manifold one leaves the
/// pseudonormal and ray signs without a surface to stand on (`fragile_sign`: the run
/// uses one of those, say so).
pub(crate) fn orientation_notes(mesh: &TriMesh, signs: bool, fragile_sign: bool) -> Vec<String> {
    let report = crate::mesh::health_report(mesh);
    let mut notes = Vec::new();
    if report.is_closed && report.is_oriented && report.volume < 0.0 {
        notes.push(format!(
            "the mesh is inside out: it is closed and consistently oriented, but its signed volume is {} < 0 (faces clockwise seen from outside), so normals point inward{}; reverse every face's corner order",
            format::number(report.volume),
            if signs { " and inside and outside swap" } else { "" }
        ));
    } else if fragile_sign && !(report.is_closed && report.is_oriented) {
        let why = if report.non_manifold_edges > 0 {
            format!("{} non-manifold edges", report.non_manifold_edges)
        } else if report.boundary_edges > 0 {
            format!("{} boundary edges (holes)", report.boundary_edges)
        } else {
            "inconsistently oriented faces".to_owned()
        };
        notes.push(format!(
            "the mesh is not a closed, consistently oriented surface ({why}): pseudonormal, parity and vote signs are unreliable on it; the winding number (sign=winding or fast-winding) still works"
        ));
    }
    notes
}

crate::id_enum! {
    /// The axis a plane of samples is perpendicular to (B1, B5).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub(crate) enum PlaneAxis {
        /// x.
        X = "x",
        /// y.
        Y = "y",
        /// z.
        Z = "z",
    }
}

impl PlaneAxis {
    /// 0, 1 or 2.
    pub(crate) fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
        }
    }
}

/// The shared `weights` parameter.
pub(crate) const WEIGHTS_PARAM: ParamSpec = ParamSpec {
    id: "weights",
    label: "Laplacian weights",
    unit: "",
    kind: ParamKind::Choice {
        options: Choices::of::<crate::geometry::Weights>(),
        default: "uniform",
    },
    help: "uniform: w_ij = 1 (the lab's umbrella operator); cotangent: w_ij = (cot α + cot β)/2, row-normalised",
    display_only: false,
};
