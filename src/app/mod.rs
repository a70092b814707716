//! The desktop lab: an eframe app over the lesson contract. Every lesson appears with
//! no lesson-specific UI code: the parameter panel comes from its `ParamSpec`s, the
//! viewport from its `Scene`, the tables and plots from its metrics, series and
//! timings, the probe window from its [`Lesson::probe`]. The app is a few state
//! structs that own their part and draw it: the lesson book (lessons, parameters,
//! steps), the runs (the job and the run on screen), the mesh picker, the
//! exporter, the automation and the persisted state; this file keeps the frame loop
//! and the launch. Runs and mesh loads happen on background threads ([`jobs`]).

mod automation;
pub mod colormap;
mod export;
pub mod jobs;
mod mesh_picker;
mod panels;
mod persist;
pub mod probe;
mod screenshot;
mod shown_run;
pub mod viewport;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use egui::Color32;

use crate::lessons::{self, Inputs, Lesson, LessonError, LessonText, Outcome, Params};
use crate::mesh::procedural;
use automation::Automation;
use export::Exporter;
use jobs::{JobSlot, RunResult, ShownRun};
use mesh_picker::{MeshEvent, MeshPicker};
use persist::{PersistedState, STORAGE_KEY};
use screenshot::ScreenshotSlot;
use viewport::Viewport;

/// How long parameters must stay unchanged before an automatic re-run.
const DEBOUNCE: Duration = Duration::from_millis(250);
/// A run whose last completion (or estimate) took longer is not started at launch.
const LONG_RUN_SECS: f64 = 3.0;
/// Colour of error messages in the panels.
const ERROR_COLOR: Color32 = Color32::from_rgb(230, 90, 80);

/// Start-up options (the `geolab gui` flags).
#[derive(Debug, Clone, Default)]
pub struct GuiOptions {
    /// Lesson to open.
    pub lesson: Option<String>,
    /// Mesh to load (`builtin:NAME` or a path).
    pub mesh: Option<String>,
    /// Step to apply (1-based).
    pub step: Option<usize>,
    /// `KEY=VALUE` parameters, applied after the step.
    pub set: Vec<String>,
    /// Save a PNG of the window once the first run is shown, then quit.
    pub screenshot: Option<PathBuf>,
    /// Where exports go (default: `exports` in the platform's data folder for geolab,
    /// `~/.local/share/geolab/exports` on Linux).
    pub export_dir: Option<PathBuf>,
    /// Ignore the persisted state (tests, automation).
    pub ignore_storage: bool,
    /// Orbit the camera for this many frames once the run is shown, print the frame
    /// times, then quit (a benchmark of the viewport).
    pub frame_stats: Option<u32>,
    /// The window's inner size in points (default 1280 × 800).
    pub window_size: Option<[f32; 2]>,
}

/// The lessons, each with its parameters, its step and what last ran to completion.
struct LessonBook {
    lessons: Vec<Arc<dyn Lesson>>,
    texts: Vec<LessonText>,
    current: usize,
    params: Vec<Params>,
    /// The step each lesson is at (0-based), or None for its introduction.
    steps: Vec<Option<usize>>,
    /// The parameters of each lesson's last completed run (what a restart restores).
    completed: Vec<Option<Params>>,
    /// The parameters each lesson's current step set (its preset applied to the
    /// defaults), to tell when the student has explored away from it.
    step_presets: Vec<Option<Params>>,
}

impl LessonBook {
    fn new() -> Self {
        let lessons: Vec<Arc<dyn Lesson>> = lessons::all().into_iter().map(Arc::from).collect();
        let n = lessons.len();
        Self {
            texts: lessons.iter().map(|l| l.text()).collect(),
            params: lessons
                .iter()
                .map(|l| Params::defaults(l.params()))
                .collect(),
            lessons,
            current: 0,
            steps: vec![None; n],
            completed: vec![None; n],
            step_presets: vec![None; n],
        }
    }

    /// Puts the current lesson at step `index` (0-based) with its preset `params`.
    fn enter_step(&mut self, index: usize, params: Params) {
        let i = self.current;
        self.step_presets[i] = Some(params.clone());
        self.params[i] = params;
        self.steps[i] = Some(index);
    }

    /// Back to the current lesson's introduction.
    fn leave_steps(&mut self) {
        self.steps[self.current] = None;
        self.step_presets[self.current] = None;
    }

    /// Whether the parameters differ from the current step's preset.
    fn step_modified(&self) -> bool {
        let i = self.current;
        self.steps[i].is_some()
            && self.step_presets[i]
                .as_ref()
                .is_some_and(|p| *p != self.params[i])
    }

    fn lesson(&self) -> &Arc<dyn Lesson> {
        &self.lessons[self.current]
    }

    fn index_of(&self, id: &str) -> Option<usize> {
        self.lessons.iter().position(|l| l.id() == id)
    }

    fn ids(&self) -> String {
        let ids: Vec<_> = self.lessons.iter().map(|l| l.id()).collect();
        ids.join(", ")
    }
}

/// The runs: the job slot, the run on screen, the last run error, auto-run with its
/// debounce, the repeat count, and how long each lesson's last run took.
struct Runs {
    slot: JobSlot<RunResult>,
    shown: Option<ShownRun>,
    error: Option<String>,
    auto_run: bool,
    /// When the parameters last changed, while a debounced run waits.
    pending: Option<Instant>,
    repeat_count: usize,
    /// Why the run at launch was not started (a long one), until a run starts.
    held: Option<String>,
    /// Per lesson id, the seconds of its last completed run (persisted).
    last_secs: Vec<(String, f64)>,
    /// Counts the runs shown (a new one resets the plots' view).
    generation: u64,
    /// What the running job computes from, to show its intermediate outcomes (a
    /// model being trained) as runs of their own.
    job_inputs: Option<(Arc<dyn Lesson>, Inputs, Params)>,
    /// A display parameter changed while a run that can stop was going on: re-draw
    /// once it has finished, instead of cancelling it (training is not thrown away).
    redraw_after: bool,
}

/// The plot panel's choices: which series, and whether the view is pinned.
#[derive(Debug, Default)]
struct Plots {
    chosen: Option<&'static str>,
    /// The series a step asks to show (its preset's `plot=`), chosen once a run has it.
    wanted: Option<String>,
    pinned: bool,
}

impl Runs {
    fn new() -> Self {
        Self {
            slot: JobSlot::new("run"),
            shown: None,
            error: None,
            auto_run: true,
            pending: None,
            repeat_count: 5,
            held: None,
            last_secs: Vec::new(),
            generation: 0,
            job_inputs: None,
            redraw_after: false,
        }
    }

    fn last_secs_of(&self, id: &str) -> Option<f64> {
        self.last_secs
            .iter()
            .find(|(l, _)| l == id)
            .map(|(_, s)| *s)
    }

    fn record_secs(&mut self, id: &str, secs: f64) {
        match self.last_secs.iter_mut().find(|(l, _)| l == id) {
            Some(entry) => entry.1 = secs,
            None => self.last_secs.push((id.to_owned(), secs)),
        }
    }
}

/// The whole app.
pub struct GeolabApp {
    book: LessonBook,
    /// The mesh in use and where it came from.
    inputs: Option<Inputs>,
    meshes: MeshPicker,
    runs: Runs,
    viewport: Viewport,
    exporter: Exporter,
    screenshots: ScreenshotSlot,
    automation: Automation,
    probe: Option<probe::ShownProbe>,
    plots: Plots,
    /// Keep the restored camera for the first mesh; fit the view on the next scene.
    keep_camera: bool,
    fit_on_next_scene: bool,
    /// Whether the first mesh load (at launch) is still to come.
    launching: bool,
    show_help: bool,
    has_gpu: bool,
    markdown: egui_commonmark::CommonMarkCache,
}

impl GeolabApp {
    /// Builds the app: installs the viewport's GPU resources, restores the persisted
    /// state (unless told not to), applies the options and starts loading the mesh.
    pub fn new(cc: &eframe::CreationContext<'_>, options: GuiOptions) -> anyhow::Result<Self> {
        install_fonts(&cc.egui_ctx);
        let has_gpu = match &cc.wgpu_render_state {
            Some(rs) => {
                viewport::install(rs);
                true
            }
            None => false,
        };
        let export_dir = options
            .export_dir
            .clone()
            .unwrap_or_else(export::default_export_folder);
        let mut app = Self {
            book: LessonBook::new(),
            inputs: None,
            meshes: MeshPicker::new(mesh_picker::default_mesh_folder()),
            runs: Runs::new(),
            viewport: Viewport::default(),
            exporter: Exporter::new(&export_dir),
            screenshots: ScreenshotSlot::default(),
            automation: Automation::new(options.screenshot.clone(), options.frame_stats),
            probe: None,
            plots: Plots::default(),
            keep_camera: false,
            fit_on_next_scene: true,
            launching: true,
            show_help: false,
            has_gpu,
            markdown: egui_commonmark::CommonMarkCache::default(),
        };
        if !options.ignore_storage
            && let Some(state) = cc
                .storage
                .and_then(|s| eframe::get_value::<PersistedState>(s, STORAGE_KEY))
        {
            app.restore(state);
        }
        app.apply_options(&options)?;
        let spec = if app.meshes.spec.is_empty() {
            app.book.lesson().default_mesh().to_owned()
        } else {
            app.meshes.spec.clone()
        };
        app.meshes.load(&cc.egui_ctx, spec);
        Ok(app)
    }

    fn apply_options(&mut self, options: &GuiOptions) -> anyhow::Result<()> {
        if let Some(id) = &options.lesson {
            self.book.current = self.book.index_of(id).with_context(|| {
                format!("unknown lesson `{id}`; the lessons are {}", self.book.ids())
            })?;
        }
        let lesson = Arc::clone(self.book.lesson());
        let i = self.book.current;
        if let Some(step) = options.step {
            let params = lesson.params_for_step(Some(step))?;
            self.book.enter_step(step - 1, params);
            self.plots.wanted = self.book.texts[i].steps[step - 1].plot.clone();
            // The step's own mesh unless one was asked for (`--mesh` overrides it).
            if options.mesh.is_none() {
                let text = &self.book.texts[i].steps[step - 1];
                if !text.is_for_mesh(&self.meshes.spec) {
                    self.meshes.spec = lesson.mesh_for_step(Some(step));
                    self.fit_on_next_scene = true;
                    self.keep_camera = false;
                }
            }
        }
        for pair in &options.set {
            self.book.params[i].set_pair(lesson.id(), lesson.params(), pair)?;
        }
        if let Some(mesh) = &options.mesh {
            self.meshes.spec.clone_from(mesh);
            self.fit_on_next_scene = true;
            self.keep_camera = false;
        }
        // Options ask for a run now, whatever the last one took.
        if options.lesson.is_some() || options.mesh.is_some() || options.step.is_some() {
            self.launching = false;
        }
        Ok(())
    }

    /// The lesson on screen.
    pub fn lesson(&self) -> &dyn Lesson {
        self.book.lesson().as_ref()
    }

    /// The parameters of the lesson on screen.
    pub fn params(&self) -> &Params {
        &self.book.params[self.book.current]
    }

    /// The last outcome shown.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.runs.shown.as_ref().map(|s| &s.outcome)
    }

    /// The mesh in use and where it came from.
    pub fn inputs(&self) -> Option<&Inputs> {
        self.inputs.as_ref()
    }

    /// The error of the last failed mesh load, if the panel shows one.
    pub fn mesh_error(&self) -> Option<&str> {
        self.meshes.error()
    }

    /// The probe on screen, if its window is open.
    pub fn probe(&self) -> Option<&crate::lessons::Probe> {
        self.probe.as_ref().map(|p| &p.probe)
    }

    /// Shows the plot of the series `name` of the run on screen (the row of series
    /// buttons does this for a user).
    pub fn choose_plot(&mut self, name: &str) {
        let series = self.runs.shown.as_ref().map(|r| &r.outcome.series);
        if let Some(s) = series.and_then(|all| all.iter().find(|s| s.name == name)) {
            self.plots.chosen = Some(s.name);
        }
    }

    /// The id of the plot on screen (its view is in egui's memory under it), if any.
    pub fn shown_plot_id(&self) -> Option<egui::Id> {
        let series = &self.runs.shown.as_ref()?.outcome.series;
        let chosen = series
            .iter()
            .find(|s| Some(s.name) == self.plots.chosen)
            .or_else(|| series.first())?;
        Some(self.plot_id(chosen.name))
    }

    /// The running job's progress (fraction done, what it is doing), while one runs.
    pub fn run_progress(&self) -> Option<(f64, String)> {
        self.runs.slot.progress()
    }

    /// Why the run at launch was held back (a long run), while it is.
    pub fn held_run(&self) -> Option<&str> {
        self.runs.held.as_deref()
    }

    /// The viewport state.
    pub fn viewport(&self) -> &Viewport {
        &self.viewport
    }

    /// The viewport, to change (tests move the camera as a user would).
    pub fn viewport_mut(&mut self) -> &mut Viewport {
        &mut self.viewport
    }

    /// Whether a run or a mesh load is in progress.
    pub fn is_busy(&self) -> bool {
        self.runs.slot.is_running() || self.meshes.is_loading() || self.runs.pending.is_some()
    }

    /// The last export's message (Ok) or error.
    pub fn export_status(&self) -> Option<&Result<String, String>> {
        self.exporter.status()
    }

    /// Starts loading a mesh in the background; the current one stays until it works.
    pub fn load_mesh(&mut self, ctx: &egui::Context, spec: String) {
        self.meshes.load(ctx, spec);
    }

    /// Starts a run of the current lesson with its parameters, `repeats` times. A
    /// previous run of the same lesson on the same mesh hands its state on (the lesson
    /// may reuse a tree); every run computes afresh.
    pub fn start_run(&mut self, ctx: &egui::Context, repeats: usize) {
        self.start_job(ctx, repeats, false);
    }

    /// The run after a display-only change: the lesson may re-draw from its results.
    fn start_redraw(&mut self, ctx: &egui::Context) {
        self.start_job(ctx, 1, true);
    }

    fn start_job(&mut self, ctx: &egui::Context, repeats: usize, redraw_only: bool) {
        self.runs.pending = None;
        self.runs.held = None;
        let Some(mut inputs) = self.inputs.clone() else {
            return;
        };
        let lesson = Arc::clone(self.book.lesson());
        inputs.previous = self
            .runs
            .shown
            .as_ref()
            .filter(|s| s.lesson.id() == lesson.id() && Arc::ptr_eq(&s.inputs.mesh, &inputs.mesh))
            .and_then(|s| s.outcome.state.clone());
        inputs.redraw_only = redraw_only && inputs.previous.is_some();
        let params = self.book.params[self.book.current].clone();
        let mut shown_inputs = inputs.clone();
        shown_inputs.previous = None;
        shown_inputs.redraw_only = false;
        self.runs.job_inputs = Some((Arc::clone(&lesson), shown_inputs, params.clone()));
        self.runs.redraw_after = false;
        let ctx = ctx.clone();
        let started = self.runs.slot.start(
            move || ctx.request_repaint(),
            move |progress| jobs::run_lesson_job(lesson, inputs, params, repeats, progress),
        );
        if let Err(e) = started {
            self.runs.error = Some(format!("cannot start a thread for the run: {e}"));
        }
    }

    /// Marks the parameters as changed: re-run after [`DEBOUNCE`] if auto-run is on, or
    /// at once when only display parameters changed (the lesson re-draws from its state).
    fn params_changed(&mut self, ctx: &egui::Context, display_only: bool) {
        // A display change during a run that can stop (training) waits for its end.
        if display_only && self.runs.slot.is_running() && self.book.lesson().can_stop() {
            self.runs.redraw_after = true;
            return;
        }
        // The running job computes with stale parameters: stop it now. A probe answers
        // for the sample it was asked of, which may have moved.
        self.runs.slot.cancel();
        self.probe = None;
        if display_only && self.runs.shown.is_some() {
            self.start_redraw(ctx);
        } else if self.runs.auto_run {
            self.runs.pending = Some(Instant::now());
        }
    }

    /// Why the launch run should wait for the user: its last completion, or the
    /// lesson's estimate, took more than [`LONG_RUN_SECS`].
    fn launch_hold(&self) -> Option<String> {
        let lesson = self.book.lesson();
        let last = self.runs.last_secs_of(lesson.id());
        let estimate = self
            .inputs
            .as_ref()
            .and_then(|i| lesson.estimated_secs(i, &self.book.params[self.book.current]));
        match (last, estimate) {
            (Some(secs), _) if secs > LONG_RUN_SECS => Some(format!(
                "not run at launch: the last run took {secs:.1} s. Press Run to start it."
            )),
            (_, Some(secs)) if secs > LONG_RUN_SECS => Some(format!(
                "not run at launch: this run is estimated at {secs:.0} s. Press Run to start it."
            )),
            _ => None,
        }
    }

    /// Why the run on screen is not the result of what the panel shows now (None when
    /// it is): the view, metrics and plots are marked with it.
    pub fn stale_reason(&self) -> Option<&'static str> {
        let shown = self.runs.shown.as_ref()?;
        let mesh_changed = self
            .inputs
            .as_ref()
            .is_some_and(|i| !Arc::ptr_eq(&i.mesh, &shown.inputs.mesh));
        let params_changed = shown.params != self.book.params[self.book.current];
        let busy = self.runs.slot.is_running() || self.runs.pending.is_some();
        match (mesh_changed || params_changed, busy) {
            (false, _) => None,
            (true, true) => Some("the parameters changed; the new run is on its way"),
            (true, false) if mesh_changed => Some("the mesh changed since; press Run"),
            (true, false) => Some("the parameters changed since; press Run"),
        }
    }

    /// Switches lesson and runs it.
    pub fn select_lesson(&mut self, ctx: &egui::Context, index: usize) {
        if index < self.book.lessons.len() && index != self.book.current {
            self.book.current = index;
            // Another lesson is another scene: framed anew.
            self.fit_on_next_scene = true;
            // The previous lesson's numbers and views must not appear under this one.
            self.runs.shown = None;
            self.probe = None;
            self.show_bare_mesh();
            self.start_run(ctx, 1);
        }
    }

    /// Applies step `index` (0-based) of the lesson text and runs it.
    pub fn go_to_step(&mut self, ctx: &egui::Context, index: usize) {
        let lesson = Arc::clone(self.book.lesson());
        match lesson.params_for_step(Some(index + 1)) {
            Ok(p) => {
                self.book.enter_step(index, p);
                self.runs.error = None;
                // Another step is another scene: framed anew.
                self.fit_on_next_scene = true;
                if let Some(plot) = self.book.texts[self.book.current]
                    .steps
                    .get(index)
                    .and_then(|s| s.plot.clone())
                {
                    self.plots.wanted = Some(plot);
                }
                // A step's figures are for its mesh: load it, unless the mesh on screen
                // is already one the step quotes (its own or the lab's). The run starts
                // once the mesh is in.
                let step = self.book.texts[self.book.current].steps.get(index);
                match step.and_then(|s| s.mesh.clone()) {
                    Some(mesh)
                        if mesh != crate::lessons::Step::ANY_MESH
                            && !step.is_some_and(|s| s.is_for_mesh(&self.meshes.spec)) =>
                    {
                        self.launching = false;
                        self.load_mesh(ctx, mesh);
                    }
                    _ => self.start_run(ctx, 1),
                }
            }
            Err(e) => self.runs.error = Some(e.to_string()),
        }
    }

    /// Play or pause the timeline; play from the start when it stands at its end.
    pub(super) fn toggle_play(&mut self) {
        let at_end = self
            .viewport
            .animation
            .as_ref()
            .is_some_and(|a| self.viewport.time_secs >= a.duration_secs);
        if !self.viewport.playing && at_end {
            self.viewport.time_secs = 0.0;
        }
        self.viewport.playing = !self.viewport.playing;
    }

    fn step_by(&mut self, ctx: &egui::Context, delta: isize) {
        let i = self.book.current;
        let count = self.book.texts[i].steps.len();
        if count == 0 {
            return;
        }
        let next = match self.book.steps[i] {
            None if delta > 0 => 0,
            None => return,
            Some(0) if delta < 0 => {
                // Back to the introduction; the parameters stay as they are.
                self.book.leave_steps();
                return;
            }
            Some(s) => s.saturating_add_signed(delta).min(count - 1),
        };
        if Some(next) != self.book.steps[i] {
            self.go_to_step(ctx, next);
        }
    }

    fn poll_jobs(&mut self, ctx: &egui::Context) {
        match self.meshes.poll(ctx) {
            Some(MeshEvent::Loaded { spec, mesh }) => {
                self.inputs = Some(Inputs::new(mesh, spec));
                // A restored camera is kept for the first mesh; later loads refit.
                self.fit_on_next_scene = !std::mem::take(&mut self.keep_camera);
                // The view shows the new mesh at once; the old run's views go.
                self.runs.shown = None;
                self.probe = None;
                self.show_bare_mesh();
                let hold = std::mem::take(&mut self.launching)
                    .then(|| self.launch_hold())
                    .flatten();
                match hold {
                    Some(reason) => self.runs.held = Some(reason),
                    None => self.start_run(ctx, 1),
                }
            }
            Some(MeshEvent::Failed { spec, message }) => {
                if self.inputs.is_none() {
                    // Nothing to keep: fall back to the lesson's own mesh.
                    let fallback = self.book.lesson().default_mesh().to_owned();
                    if fallback != spec {
                        self.meshes.load(ctx, fallback);
                    }
                }
                self.automation.fail(ctx, &format!("mesh: {message}"));
            }
            None => {}
        }
        // A long run's intermediate outcome is shown as a run of its own (marked
        // partial) while the job goes on; the plots follow it.
        if let Some(outcome) = self.runs.slot.take_intermediate()
            && let Some((lesson, inputs, params)) = &self.runs.job_inputs
        {
            self.viewport
                .set_scene(&outcome.scene, self.fit_on_next_scene);
            self.fit_on_next_scene = false;
            self.runs.shown = Some(ShownRun {
                lesson: Arc::clone(lesson),
                inputs: inputs.clone(),
                params: params.clone(),
                outcome,
                repeat_timings: Vec::new(),
                elapsed_secs: 0.0,
                run_secs: 0.0,
                partial_time: true,
            });
            self.runs.generation += 1;
        }
        match self.runs.slot.poll() {
            Some(Ok(Ok(run))) => {
                self.runs.error = None;
                self.viewport
                    .set_scene(&run.outcome.scene, self.fit_on_next_scene);
                self.fit_on_next_scene = false;
                // A probe answers for the run it was asked of.
                self.probe = None;
                if let Some(i) = self.book.index_of(run.lesson.id()) {
                    self.book.completed[i] = Some(run.params.clone());
                }
                // What one run costs (not a re-draw's, not all repeats together).
                if !run.partial_time {
                    self.runs.record_secs(run.lesson.id(), run.run_secs);
                }
                self.runs.shown = Some(run);
                self.runs.generation += 1;
                if std::mem::take(&mut self.runs.redraw_after) {
                    self.start_redraw(ctx);
                }
            }
            Some(Ok(Err(LessonError::Cancelled))) => {}
            Some(Ok(Err(e))) => {
                self.show_failed_run(e.to_string());
                self.automation.fail(ctx, &format!("lesson: {e}"));
            }
            Some(Err(died)) => {
                self.show_failed_run(died.to_string());
                self.automation.fail(ctx, &died.to_string());
            }
            None => {}
        }
        if let Some(t) = self.runs.pending {
            if t.elapsed() >= DEBOUNCE {
                self.start_run(ctx, 1);
            } else {
                ctx.request_repaint_after(DEBOUNCE.saturating_sub(t.elapsed()));
            }
        }
    }

    /// A run failed: show the error and the bare mesh, not a previous lesson's result.
    fn show_failed_run(&mut self, message: String) {
        self.runs.error = Some(message);
        self.runs.shown = None;
        self.probe = None;
        self.show_bare_mesh();
    }

    /// The view shows the mesh in use alone (no run's result).
    fn show_bare_mesh(&mut self) {
        if let Some(inputs) = &self.inputs {
            let scene = crate::lessons::Scene {
                meshes: vec![crate::lessons::SceneMesh {
                    name: inputs.mesh_name.clone(),
                    mesh: Arc::clone(&inputs.mesh),
                    scalars: None,
                    color: None,
                    world_from_body: crate::math::DMat4::IDENTITY,
                }],
                ..Default::default()
            };
            self.viewport.set_scene(&scene, self.fit_on_next_scene);
        }
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        if ctx.text_edit_focused() {
            return;
        }
        use egui::{Key, Modifiers};
        let pressed = |key: Key| ctx.input_mut(|i| i.consume_key(Modifiers::NONE, key));
        if ctx.input_mut(|i| i.consume_key(Modifiers::COMMAND, Key::E)) {
            self.export(ctx);
        }
        let flags = &mut self.viewport.flags;
        for (key, flag) in [
            (Key::W, &mut flags.wireframe),
            (Key::S, &mut flags.solid),
            (Key::A, &mut flags.axes),
            (Key::P, &mut flags.points),
            (Key::C, &mut flags.cut),
        ] {
            if pressed(key) {
                *flag = !*flag;
            }
        }
        if pressed(Key::F) {
            self.viewport.fit();
        }
        if pressed(Key::R) {
            self.meshes.reload(ctx);
        }
        if pressed(Key::Space) && self.viewport.animation.is_some() {
            self.toggle_play();
        }
        if pressed(Key::ArrowLeft) {
            self.step_by(ctx, -1);
        }
        if pressed(Key::ArrowRight) {
            self.step_by(ctx, 1);
        }
        if pressed(Key::F1)
            || ctx.input_mut(|i| i.consume_key(Modifiers::SHIFT, Key::Questionmark))
            || pressed(Key::Questionmark)
        {
            self.show_help = !self.show_help;
        }
        if pressed(Key::Escape) {
            self.show_help = false;
        }
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        if let Some(path) = dropped.into_iter().next() {
            self.meshes.load(ctx, path.display().to_string());
        }
    }

    /// Exports the run on screen to a new folder under the export folder: parameters
    /// and metrics CSV, every series, the samples, run.json, the result mesh as OBJ and
    /// PLY, and a PNG of the viewport (written when the screenshot arrives).
    pub fn export(&mut self, ctx: &egui::Context) {
        self.exporter
            .export(ctx, self.runs.shown.as_ref(), &self.screenshots);
    }
}

impl eframe::App for GeolabApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.poll_jobs(&ctx);
        self.handle_keys(&ctx);
        self.handle_dropped_files(&ctx);
        self.panels_ui(ui);
        if let Some(rs) = frame.wgpu_render_state() {
            self.viewport.upload(rs);
        }
        // The automation takes the screenshots it asked for; exports take theirs.
        if self.automation.is_active() {
            let idle = !self.is_busy() && self.runs.shown.is_some();
            self.automation.drive(
                &ctx,
                idle,
                &self.screenshots,
                &mut self.viewport,
                self.inputs.as_ref(),
            );
        } else {
            self.exporter.finish_png(&self.screenshots, &self.viewport);
        }
        if self.runs.slot.is_running() || self.meshes.is_loading() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if !self.automation.is_active() {
            eframe::set_value(storage, STORAGE_KEY, &self.persisted());
        }
    }
}

/// Adds DejaVu Sans (and Mono) as fallback fonts: egui's own font lacks many of the
/// mathematical symbols the lesson texts use (∈, ⁻, ≤, Σ …). DejaVu's licence is in
/// `assets/fonts/DejaVu-LICENSE.txt`.
fn install_fonts(ctx: &egui::Context) {
    use egui::epaint::text::{FontInsert, FontPriority, InsertFontFamily};
    for (name, data, family) in [
        (
            "DejaVuSans",
            &include_bytes!("../../assets/fonts/DejaVuSans.ttf")[..],
            egui::FontFamily::Proportional,
        ),
        (
            "DejaVuSansMono",
            &include_bytes!("../../assets/fonts/DejaVuSansMono.ttf")[..],
            egui::FontFamily::Monospace,
        ),
    ] {
        ctx.add_font(FontInsert::new(
            name,
            egui::FontData::from_static(data),
            vec![InsertFontFamily {
                family,
                priority: FontPriority::Lowest,
            }],
        ));
    }
}

/// Whether a display server is reachable (X11 or Wayland).
fn has_display() -> bool {
    if cfg!(any(target_os = "windows", target_os = "macos")) {
        return true;
    }
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Opens the lab window; returns the process exit status (0, or what `--screenshot`
/// recorded).
pub fn run(options: GuiOptions) -> anyhow::Result<i32> {
    anyhow::ensure!(
        has_display(),
        "no display: the desktop lab needs X11 or Wayland (DISPLAY / WAYLAND_DISPLAY is unset). \
         Every lesson also runs headless: try `geolab list` and `geolab run a3 --mesh builtin:bumpy`"
    );
    // Check the options before a window opens, so a typo is a message, not a window.
    validate_options(&options)?;
    let native = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        depth_buffer: 0,
        multisampling: 1,
        persist_window: options.screenshot.is_none() && options.frame_stats.is_none(),
        viewport: egui::ViewportBuilder::default()
            .with_title("geolab")
            .with_inner_size(options.window_size.unwrap_or([1280.0, 800.0]))
            .with_drag_and_drop(true),
        ..Default::default()
    };
    let exit_code = Arc::new(Mutex::new(0));
    let shared = Arc::clone(&exit_code);
    eframe::run_native(
        "geolab",
        native,
        Box::new(move |cc| {
            let mut app = GeolabApp::new(cc, options).map_err(|e| e.to_string())?;
            app.automation.exit_code = shared;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| window_error(&e.to_string()))?;
    let code = exit_code.lock().map_or(1, |c| *c);
    Ok(code)
}

/// What to tell a user whose window did not open: the display it tried, what the
/// system said (without the source paths winit puts in its messages), and what to do.
fn window_error(message: &str) -> anyhow::Error {
    // "os error at /root/.cargo/registry/…/mod.rs:788: Failed to open …" → the reason.
    let mut said = message.to_owned();
    while let Some(at) = said.find(" at /") {
        let rest = &said[at + 4..];
        let Some(end) = rest.find(".rs:") else { break };
        let after = &rest[end + 4..];
        let digits = after.chars().take_while(char::is_ascii_digit).count();
        let tail = after[digits..]
            .trim_start_matches(':')
            .trim_start()
            .to_owned();
        said = format!("{}: {tail}", &said[..at]);
    }
    let display = ["WAYLAND_DISPLAY", "DISPLAY"]
        .iter()
        .find_map(|v| {
            std::env::var(v)
                .ok()
                .filter(|s| !s.is_empty())
                .map(|s| format!("{v}={s}"))
        })
        .unwrap_or_else(|| "no display".to_owned());
    anyhow::anyhow!(
        "cannot open the window on {display} ({said}). Is a display server running there? Start one (for example `Xvfb :99 &` and DISPLAY=:99), or use the command line: `geolab list`, `geolab run a3 --mesh builtin:bumpy`"
    )
}

/// Checks lesson, step and parameters the way the app will apply them.
fn validate_options(options: &GuiOptions) -> anyhow::Result<()> {
    anyhow::ensure!(
        options.lesson.is_some() || (options.set.is_empty() && options.step.is_none()),
        "--set and --step need --lesson (they apply to that lesson's parameters)"
    );
    // Without --lesson the app opens the first lesson (or the restored one).
    let Some(lesson) = (match &options.lesson {
        Some(id) => Some(lessons::find(id).with_context(|| {
            let ids: Vec<_> = lessons::all().iter().map(|l| l.id()).collect();
            format!("unknown lesson `{id}`; the lessons are {}", ids.join(", "))
        })?),
        None => lessons::all().into_iter().next(),
    }) else {
        anyhow::bail!("this build has no lessons");
    };
    let mut params = lesson.params_for_step(options.step)?;
    for pair in &options.set {
        params.set_pair(lesson.id(), lesson.params(), pair)?;
    }
    if let Some(mesh) = &options.mesh {
        if let Some(name) = mesh.strip_prefix(crate::mesh::BUILTIN_PREFIX) {
            procedural::builtin(name)?;
        } else {
            anyhow::ensure!(Path::new(mesh).is_file(), "mesh file {mesh} does not exist");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui_kittest::kittest::Queryable as _;

    fn app(options: GuiOptions) -> egui_kittest::Harness<'static, GeolabApp> {
        egui_kittest::Harness::builder()
            .wgpu()
            .build_eframe(move |cc| GeolabApp::new(cc, options).unwrap())
    }

    #[test]
    fn persisted_state_round_trips() {
        let options = GuiOptions {
            lesson: Some("a3".into()),
            set: vec!["lambda=0.29".into(), "mu=-0.3".into()],
            mesh: Some("builtin:torus".into()),
            ignore_storage: true,
            ..Default::default()
        };
        let mut first = app(options);
        first.state_mut().viewport.camera.yaw = 1.25;
        let folder = tempfile::tempdir().unwrap();
        first
            .state_mut()
            .meshes
            .set_folder(folder.path().to_path_buf());
        let saved = first.state().persisted();
        // Through the same serialisation eframe's storage uses.
        let text = serde_json::to_string(&saved).unwrap();
        let restored_state: PersistedState = serde_json::from_str(&text).unwrap();
        let mut second = app(GuiOptions {
            ignore_storage: true,
            ..Default::default()
        });
        second.state_mut().restore(restored_state);
        let b = second.state();
        assert_eq!(b.lesson().id(), "a3");
        assert_eq!(b.params().float("lambda").unwrap(), 0.29);
        assert_eq!(b.params().float("mu").unwrap(), -0.3);
        assert_eq!(b.viewport.camera.yaw, 1.25);
        assert_eq!(b.meshes.folder, folder.path());
        assert_eq!(b.meshes.spec, "builtin:torus");
        // A stored folder that is gone leaves the one found at start-up.
        let mut gone = first.state().persisted();
        gone.mesh_folder = folder.path().join("gone");
        let mut third = app(GuiOptions {
            ignore_storage: true,
            ..Default::default()
        });
        let found = third.state().meshes.folder.clone();
        third.state_mut().restore(gone);
        assert_eq!(third.state().meshes.folder, found);
        assert!(found.is_dir(), "{}", found.display());
    }

    #[test]
    fn a_long_run_is_not_started_at_launch() {
        let mut h = egui_kittest::Harness::builder().wgpu().build_eframe(|cc| {
            let options = GuiOptions {
                ignore_storage: true,
                ..Default::default()
            };
            let mut app = GeolabApp::new(cc, options).unwrap();
            // As if restored: the first lesson's last run took 12 s.
            let first = app.lesson().id().to_owned();
            app.runs.last_secs = vec![(first, 12.0)];
            app
        });
        for _ in 0..2000 {
            h.step();
            if h.state().inputs().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        h.run_steps(3);
        let held = h
            .state()
            .held_run()
            .expect("the launch run is held")
            .to_owned();
        assert!(held.contains("12.0 s"), "{held}");
        assert!(!h.state().is_busy() && h.state().outcome().is_none());
        // The Run button starts it, and the note goes.
        h.get_by_label("Run").click();
        for _ in 0..2000 {
            h.step();
            if h.state().outcome().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(h.state().outcome().is_some());
        assert!(h.state().held_run().is_none());
    }

    #[test]
    fn window_errors_name_the_display_not_a_source_path() {
        let e = window_error(
            "winit EventLoopError: os error at /root/.cargo/registry/src/x/winit-0.30.13/src/platform_impl/linux/mod.rs:788: Failed to open connection to X server",
        )
        .to_string();
        assert!(!e.contains(".rs:") && !e.contains("/root/.cargo"), "{e}");
        assert!(e.contains("Failed to open connection to X server"), "{e}");
        assert!(e.contains("Xvfb") && e.contains("geolab run"), "{e}");
    }

    #[test]
    fn bad_options_are_errors_not_panics() {
        let bad = |o: GuiOptions| validate_options(&o).unwrap_err().to_string();
        assert!(
            bad(GuiOptions {
                lesson: Some("zz".into()),
                ..Default::default()
            })
            .contains("unknown lesson")
        );
        assert!(
            bad(GuiOptions {
                set: vec!["lambda=9".into()],
                lesson: Some("a2".into()),
                ..Default::default()
            })
            .contains("lambda")
        );
        assert!(
            bad(GuiOptions {
                step: Some(40),
                lesson: Some("a1".into()),
                ..Default::default()
            })
            .contains("no step 40")
        );
        assert!(
            bad(GuiOptions {
                step: Some(1),
                ..Default::default()
            })
            .contains("need --lesson")
        );
        assert!(
            bad(GuiOptions {
                mesh: Some("/no/such.obj".into()),
                ..Default::default()
            })
            .contains("does not exist")
        );
    }
}
