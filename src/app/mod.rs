//! The desktop lab: an eframe app over the lesson contract. Every lesson appears with
//! no lesson-specific UI code: the parameter panel comes from its `ParamSpec`s, the
//! viewport from its `Scene`, the tables and plots from its metrics, series and
//! timings, the probe window from its [`Lesson::probe`]. The app is a few state
//! structs that own their part and draw it: the lesson book (lessons, parameters,
//! steps), the runs (the job and the run on screen), the mesh picker, the
//! exporter, the automation and the persisted state; this file keeps the frame loop
//! and the launch. Runs and mesh loads happen on background threads ([`jobs`]).

mod automation;
mod export;
pub mod jobs;
mod mesh_picker;
mod panels;
mod persist;
pub mod probe;
mod runs;
mod screenshot;
mod shown_run;
mod sweep_panel;
pub mod viewport;
#[cfg(target_arch = "wasm32")]
mod web;

// The desktop's launch (a native window) and the web page's (its canvas): the same
// `GeolabApp` on both.
#[cfg(not(target_arch = "wasm32"))]
mod native;
#[cfg(not(target_arch = "wasm32"))]
pub use native::{run, time_runs};
#[cfg(target_arch = "wasm32")]
pub use web::start as start_web;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use crate::platform::Instant;

use anyhow::Context as _;
use egui::Color32;

use crate::lessons::{self, Inputs, Lesson, LessonError, LessonText, Outcome, Params};
use crate::mesh::procedural;
use automation::Automation;
use export::Exporter;
use mesh_picker::{MeshEvent, MeshPicker};
use persist::{PersistedState, STORAGE_KEY};
use runs::{JobEnd, LessonRuns, RunEvent};
use screenshot::ScreenshotSlot;
use viewport::Viewport;

/// How long parameters must stay unchanged before an automatic re-run.
const DEBOUNCE: Duration = Duration::from_millis(250);
/// How often the window redraws at most while a job runs (twice a second: the progress
/// moves, and drawing, in software on a machine without a GPU, leaves the run its
/// cores).
const REPAINT_WHILE_RUNNING: Duration = Duration::from_millis(500);
/// A run whose last completion (or estimate) took longer is not started at launch (nor,
/// in the web page, by itself at all).
const LONG_RUN_SECS: f64 = 3.0;

/// A desktop estimate of `secs` as this build will take it ([`WEB_SLOWER`] times as
/// long in the web page).
fn secs_here(secs: f64) -> f64 {
    if crate::platform::THREADS {
        secs
    } else {
        secs * WEB_SLOWER
    }
}

/// How many times the desktop's seconds a run takes in the web page, for its estimate:
/// B5's training, 21 ms a step in headless Chromium against 5.5 on two desktop cores
/// (one thread and wasm's SIMD against AVX2 on two).
const WEB_SLOWER: f64 = 4.0;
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
    /// Where on a motion's timeline `screenshot` is taken (default: where it opens).
    pub at: Option<TimelineAt>,
    /// Open the Sweep view and run this sweep preset of the lesson once the mesh is
    /// loaded (`--screenshot` then waits for the sweep).
    pub sweep: Option<String>,
}

impl GuiOptions {
    /// The options a web address asks for (`?lesson=a1&mesh=builtin:bumpy&step=2&set=k=v
    /// &sweep=PRESET&fresh`), as `geolab gui`'s flags do; an unknown key or a step that is not a
    /// number is an error that names it.
    pub fn from_query(query: &str) -> Result<Self, String> {
        let mut options = Self::default();
        for pair in query
            .trim_start_matches('?')
            .split('&')
            .filter(|p| !p.is_empty())
        {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let value = percent_encoding::percent_decode_str(&value.replace('+', " "))
                .decode_utf8()
                .map(String::from)
                .map_err(|_| format!("the address's {key}= is not UTF-8 once decoded"))?;
            match key {
                "lesson" => options.lesson = Some(value),
                "mesh" => options.mesh = Some(value),
                "step" => {
                    options.step = Some(value.parse().map_err(|_| {
                        format!("the address's step={value} is not a step number (1, 2, …)")
                    })?);
                }
                "set" => options.set.push(value),
                "sweep" => options.sweep = Some(value),
                "fresh" => options.ignore_storage = true,
                _ => {
                    return Err(format!(
                        "the address asks for {key}=, which the lab does not know: use lesson=, mesh=, step=, set=, sweep= or fresh"
                    ));
                }
            }
        }
        Ok(options)
    }
}

/// A place on the timeline of a motion, for a screenshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimelineAt {
    /// Its first time.
    Start,
    /// The time of impact (where a collision's timeline opens).
    Contact,
    /// Its last time.
    End,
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

/// The runs: each lesson's own ([`LessonRuns`]: its job, its last finished run), with
/// what is common to all: auto-run, the repeat count, the launch hold, how long each
/// lesson's last run took.
struct Runs {
    /// One per lesson of the book, in its order.
    lessons: Vec<LessonRuns>,
    auto_run: bool,
    repeat_count: usize,
    /// Why the run at launch was not started (a long one), until a run starts.
    held: Option<String>,
    /// Per lesson id, the seconds of its last completed run (persisted).
    last_secs: Vec<(String, f64)>,
    /// Counts the runs shown (a new one resets the plots' view).
    generation: u64,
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
    fn new(lessons: usize) -> Self {
        Self {
            lessons: (0..lessons).map(|_| LessonRuns::new()).collect(),
            auto_run: true,
            repeat_count: 5,
            held: None,
            last_secs: Vec::new(),
            generation: 0,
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
    /// The Sweep view.
    sweep: sweep_panel::SweepPanel,
    /// The sweep preset to start once the mesh is loaded (`--sweep`).
    sweep_at_launch: Option<String>,
    /// Keep the restored camera for the first mesh; fit the view on the next scene.
    keep_camera: bool,
    fit_on_next_scene: bool,
    /// Whether the first mesh load (at launch) is still to come.
    launching: bool,
    show_help: bool,
    /// The lesson and step whose text the text panel shows (a new one opens at the top).
    text_page: Option<(usize, Option<usize>)>,
    has_gpu: bool,
    markdown: egui_commonmark::CommonMarkCache,
    /// The saved state was ignored at start (`GuiOptions::ignore_storage`): it is not
    /// overwritten either.
    ignore_storage: bool,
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
        let book = LessonBook::new();
        let lesson_count = book.lessons.len();
        let mut app = Self {
            book,
            inputs: None,
            meshes: MeshPicker::new(mesh_picker::default_mesh_folder()),
            runs: Runs::new(lesson_count),
            viewport: Viewport::default(),
            exporter: Exporter::new(&export_dir),
            screenshots: ScreenshotSlot::default(),
            automation: Automation::new(options.screenshot.clone(), options.frame_stats)
                .at(options.at),
            probe: None,
            plots: Plots::default(),
            sweep: sweep_panel::SweepPanel::default(),
            sweep_at_launch: options.sweep.clone(),
            keep_camera: false,
            fit_on_next_scene: true,
            launching: true,
            show_help: false,
            text_page: None,
            has_gpu,
            markdown: egui_commonmark::CommonMarkCache::default(),
            ignore_storage: false,
        };
        if !options.ignore_storage
            && let Some(state) = cc
                .storage
                .and_then(|s| eframe::get_value::<PersistedState>(s, STORAGE_KEY))
        {
            app.restore(state);
        }
        app.ignore_storage = options.ignore_storage;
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

    /// The runs of the lesson on screen.
    fn current_runs(&self) -> &LessonRuns {
        &self.runs.lessons[self.book.current]
    }

    fn current_runs_mut(&mut self) -> &mut LessonRuns {
        &mut self.runs.lessons[self.book.current]
    }

    /// The outcome on screen: the running job's intermediate one while there is one,
    /// else the lesson's last finished run's.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.current_runs().shown().map(|s| &s.outcome)
    }

    /// The outcome of the lesson's last finished run (never an intermediate one).
    pub fn finished_outcome(&self) -> Option<&Outcome> {
        self.current_runs().finished().map(|s| &s.outcome)
    }

    /// Why the lesson's last job gave no result, while the panel says so.
    pub fn run_error(&self) -> Option<&str> {
        match self.current_runs().ended() {
            Some(JobEnd::Failed(message)) => Some(message),
            _ => None,
        }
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
        let series = self.current_runs().shown().map(|r| &r.outcome.series);
        if let Some(s) = series.and_then(|all| all.iter().find(|s| s.name == name)) {
            self.plots.chosen = Some(s.name);
        }
    }

    /// The id of the plot on screen (its view is in egui's memory under it), if any.
    pub fn shown_plot_id(&self) -> Option<egui::Id> {
        let series = &self.current_runs().shown()?.outcome.series;
        let chosen = series
            .iter()
            .find(|s| Some(s.name) == self.plots.chosen)
            .or_else(|| series.first())?;
        Some(self.plot_id(chosen.name))
    }

    /// The running job's progress (fraction done, what it is doing), while one runs.
    pub fn run_progress(&self) -> Option<(f64, String)> {
        self.current_runs().progress()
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

    /// Whether a run of the lesson on screen, a mesh load or a sweep (or the `--sweep`
    /// waiting for its mesh) is in progress (another lesson's job, left running, is
    /// not).
    pub fn is_busy(&self) -> bool {
        self.current_runs().is_busy()
            || self.meshes.is_loading()
            || self.sweep.is_running()
            || self.sweep_at_launch.is_some()
    }

    /// Whether lesson `id`'s job is running (on screen or not).
    pub fn is_running(&self, id: &str) -> bool {
        self.book
            .index_of(id)
            .is_some_and(|i| self.runs.lessons[i].is_running())
    }

    /// The last export's message (Ok) or error.
    pub fn export_status(&self) -> Option<&Result<String, String>> {
        self.exporter.status()
    }

    /// Starts loading a mesh in the background; the current one stays until it works.
    pub fn load_mesh(&mut self, ctx: &egui::Context, spec: String) {
        self.meshes.load(ctx, spec);
    }

    /// Starts a run of the current lesson with its parameters, `repeats` times, that
    /// computes everything afresh (Run, Repeat). A previous run of the same lesson on
    /// the same mesh still hands its state on (the lesson may reuse a tree).
    pub fn start_run(&mut self, ctx: &egui::Context, repeats: usize) {
        self.start_job(ctx, repeats, false);
    }

    /// Cancel, as the button does: the running job stops and the last finished run
    /// stays on screen, marked.
    pub fn cancel_run(&mut self) {
        self.current_runs_mut().cancel();
        self.show_current_scene();
    }

    /// Sets a parameter of the lesson on screen from `KEY=VALUE`, as its widget does
    /// (a display parameter re-draws; another re-runs after the debounce).
    pub fn set_param(&mut self, ctx: &egui::Context, pair: &str) -> Result<(), LessonError> {
        let lesson = Arc::clone(self.book.lesson());
        let id = pair.split_once('=').map_or(pair, |(k, _)| k.trim());
        let display_only = lesson.params().iter().any(|s| s.id == id && s.display_only);
        self.book.params[self.book.current].set_pair(lesson.id(), lesson.params(), pair)?;
        self.params_changed(ctx, display_only);
        Ok(())
    }

    /// The run the app starts by itself after a change (of parameters, step, lesson):
    /// the lesson may reuse the results whose parameters did not change.
    fn start_auto(&mut self, ctx: &egui::Context) {
        if let Some(reason) = self.page_hold() {
            self.current_runs_mut().pending = None;
            self.runs.held = Some(reason);
            return;
        }
        self.start_job(ctx, 1, true);
    }

    /// The lesson's estimate of a run's seconds on the mesh in use, here (the web page's
    /// runs take [`WEB_SLOWER`] times the desktop's).
    fn estimate_here(&self) -> Option<f64> {
        let inputs = self.inputs.as_ref()?;
        let secs = self
            .book
            .lesson()
            .estimated_secs(inputs, &self.book.params[self.book.current])?;
        Some(secs_here(secs))
    }

    /// Why, in the web page, a run the lab would start by itself waits for Run instead:
    /// the page has one thread, so a long run holds it (no drawing, no Stop) until it
    /// ends. A re-draw from the last run's state (only display parameters changed)
    /// never waits.
    fn page_hold(&self) -> Option<String> {
        if crate::platform::THREADS {
            return None;
        }
        let lesson = self.book.lesson();
        let inputs = self.inputs.as_ref()?;
        let params = &self.book.params[self.book.current];
        if self
            .current_runs()
            .only_redraws(lesson.as_ref(), inputs, params)
        {
            return None;
        }
        let secs = self.estimate_here()?;
        (secs > LONG_RUN_SECS).then(|| {
            format!(
                "not run by itself: in the web page this run takes about {secs:.0} s and holds the page until it ends (one thread, no Stop). Press Run (Ctrl+Enter) to start it."
            )
        })
    }

    fn start_job(&mut self, ctx: &egui::Context, repeats: usize, reuse: bool) {
        self.runs.held = None;
        let Some(inputs) = self.inputs.clone() else {
            self.current_runs_mut().pending = None;
            return;
        };
        let lesson = Arc::clone(self.book.lesson());
        let params = self.book.params[self.book.current].clone();
        let job_ctx = ctx.clone();
        // At most twice a second while a job reports ([`REPAINT_WHILE_RUNNING`]):
        // drawing must not compete with the run it shows (a run reports at every step).
        let repaint = move || job_ctx.request_repaint_after(REPAINT_WHILE_RUNNING);
        self.current_runs_mut()
            .start(repaint, lesson, inputs, params, (repeats, reuse));
        if !crate::platform::THREADS {
            // The page's job runs from the next frame on: let it come now, not after the
            // throttled repaint the job's progress asks for.
            ctx.request_repaint();
        }
    }

    /// Marks the parameters as changed: re-run after [`DEBOUNCE`] if auto-run is on, or
    /// at once when only display parameters changed (the lesson re-draws from its state).
    fn params_changed(&mut self, ctx: &egui::Context, display_only: bool) {
        let can_stop = self.book.lesson().can_stop();
        let auto_run = self.runs.auto_run;
        let runs = self.current_runs_mut();
        // A display change during a run that can stop (training) waits for its end.
        if display_only && runs.is_running() && can_stop {
            runs.redraw_after = true;
            return;
        }
        // The running job computes with stale parameters: stop it now. A probe answers
        // for the sample it was asked of, which may have moved.
        runs.supersede();
        let has_run = runs.shown().is_some();
        if !(display_only && has_run) && auto_run {
            runs.pending = Some(Instant::now());
        }
        self.probe = None;
        if display_only && has_run {
            self.start_auto(ctx);
        }
    }

    /// Why the launch run should wait for the user: its last completion, or the
    /// lesson's estimate, took more than [`LONG_RUN_SECS`].
    fn launch_hold(&self) -> Option<String> {
        let lesson = self.book.lesson();
        let last = self.runs.last_secs_of(lesson.id());
        let estimate = self.estimate_here();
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

    /// Why the run on screen is not the finished result of what the panel shows now
    /// (None when it is): the view, metrics and plots are marked with it.
    pub fn stale_reason(&self) -> Option<&'static str> {
        let runs = self.current_runs();
        let shown = runs.shown()?;
        if runs.is_live() {
            return Some("the run is still going: these are its results so far");
        }
        let mesh_changed = self
            .inputs
            .as_ref()
            .is_some_and(|i| !Arc::ptr_eq(&i.mesh, &shown.inputs.mesh));
        let params_changed = shown.params != self.book.params[self.book.current];
        let failed = matches!(runs.ended(), Some(JobEnd::Failed(_)));
        // (A run of the same parameters that failed, a file gone since, marks it too.)
        if !(mesh_changed || params_changed || failed) {
            return None;
        }
        Some(match runs.ended() {
            _ if runs.is_busy() => "the parameters changed; the new run is on its way",
            Some(JobEnd::Failed(_)) => {
                "the new run failed (its error is above); press Run to try again"
            }
            Some(JobEnd::Cancelled) => "the new run was cancelled; press Run to start it again",
            None if mesh_changed => "the mesh changed since; press Run",
            None => "the parameters changed since; press Run",
        })
    }

    /// Switches lesson: its last run is shown again (and its job, if one was left
    /// running, goes on); it runs only when that run is not of the parameters and the
    /// mesh on screen now.
    pub fn select_lesson(&mut self, ctx: &egui::Context, index: usize) {
        if index < self.book.lessons.len() && index != self.book.current {
            self.book.current = index;
            // Another lesson is another scene: framed anew.
            self.fit_on_next_scene = true;
            self.probe = None;
            self.meshes.clear_error();
            self.show_current_scene();
            let runs = self.current_runs();
            let current = self
                .inputs
                .as_ref()
                .is_some_and(|i| runs.is_current(&self.book.params[index], &i.mesh));
            if runs.is_running() || current {
                // Nothing new will come to frame: the flag is spent.
                self.fit_on_next_scene = runs.is_running() && !runs.is_live();
            } else {
                self.start_auto(ctx);
            }
        }
    }

    /// Applies step `index` (0-based) of the lesson text and runs it.
    pub fn go_to_step(&mut self, ctx: &egui::Context, index: usize) {
        let lesson = Arc::clone(self.book.lesson());
        match lesson.params_for_step(Some(index + 1)) {
            Ok(p) => {
                self.book.enter_step(index, p);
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
                    _ => self.start_auto(ctx),
                }
            }
            Err(e) => self.current_runs_mut().fail(e.to_string()),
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
                // The view shows the new mesh at once; the old run stays in the panels,
                // marked, until the new one is in.
                self.probe = None;
                self.current_runs_mut().supersede();
                self.show_bare_mesh();
                let hold = std::mem::take(&mut self.launching)
                    .then(|| self.launch_hold())
                    .flatten();
                match hold {
                    Some(reason) => self.runs.held = Some(reason),
                    None => self.start_auto(ctx),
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
        for i in 0..self.runs.lessons.len() {
            if let Some(event) = self.runs.lessons[i].poll() {
                self.run_event(ctx, i, event);
            }
        }
        if let Some(t) = self.current_runs().pending {
            if t.elapsed() >= DEBOUNCE {
                self.start_auto(ctx);
            } else {
                ctx.request_repaint_after(DEBOUNCE.saturating_sub(t.elapsed()));
            }
        }
    }

    /// What lesson `index`'s job brought: its run is kept; the view follows only the
    /// lesson on screen.
    fn run_event(&mut self, ctx: &egui::Context, index: usize, event: RunEvent) {
        let on_screen = index == self.book.current;
        match &event {
            RunEvent::Finished => {
                let runs = &mut self.runs.lessons[index];
                let redraw = std::mem::take(&mut runs.redraw_after);
                if let Some(run) = runs.finished() {
                    self.book.completed[index] = Some(run.params.clone());
                    // What one run costs (not a re-draw's, not all repeats together).
                    if !run.partial_time {
                        let (id, secs) = (run.lesson.id(), run.run_secs);
                        self.runs.record_secs(id, secs);
                    }
                }
                if on_screen {
                    // A probe answers for the run it was asked of.
                    self.probe = None;
                    let whole = self.runs.lessons[index]
                        .finished()
                        .filter(|r| !r.partial_time)
                        .map(|r| r.run_secs);
                    if redraw {
                        self.start_auto(ctx);
                    } else if let Some(secs) = whole
                        && self.automation.run_finished(ctx, secs)
                    {
                        self.start_run(ctx, 1);
                    }
                }
            }
            RunEvent::Intermediate => {}
            RunEvent::Failed(message) => {
                if on_screen {
                    self.automation.fail(ctx, &format!("lesson: {message}"));
                }
            }
        }
        if on_screen {
            self.show_current_scene();
            self.runs.generation += 1;
        }
    }

    /// The view shows the lesson's run on screen (intermediate or finished) when it is
    /// of the mesh in use, else that mesh alone.
    fn show_current_scene(&mut self) {
        let mesh = self.inputs.as_ref().map(|i| &i.mesh);
        let scene = self
            .current_runs()
            .shown()
            .filter(|s| mesh.is_some_and(|m| Arc::ptr_eq(m, &s.inputs.mesh)))
            .map(|s| s.outcome.scene.clone());
        match scene {
            Some(scene) => {
                self.viewport.set_scene(&scene, self.fit_on_next_scene);
                self.fit_on_next_scene = false;
            }
            None => self.show_bare_mesh(),
        }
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
        if ctx.input_mut(|i| i.consume_key(Modifiers::COMMAND, Key::Enter)) {
            self.start_run(ctx, 1);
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
        let dropped = ctx.input(|i| i.raw.dropped_files.first().cloned());
        if let Some(file) = dropped {
            self.meshes.dropped(ctx, &file);
        }
    }

    /// Exports the run on screen to a new folder under the export folder: parameters
    /// and metrics CSV, every series, the samples, run.json, the result mesh as OBJ and
    /// PLY, and a PNG of the viewport (written when the screenshot arrives).
    pub fn export(&mut self, ctx: &egui::Context) {
        self.exporter.export(
            ctx,
            self.runs.lessons[self.book.current].finished(),
            &self.screenshots,
        );
    }
}

impl eframe::App for GeolabApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.poll_jobs(&ctx);
        self.handle_keys(&ctx);
        self.handle_dropped_files(&ctx);
        self.panels_ui(ui);
        self.launch_sweep(&ctx);
        if let Some(rs) = frame.wgpu_render_state() {
            self.viewport.upload(rs);
        }
        // The automation takes the screenshots it asked for; exports take theirs.
        if self.automation.is_active() {
            let lesson_idle = !self.current_runs().is_busy() && !self.meshes.is_loading();
            let sweep_idle = !self.sweep.is_running() && self.sweep_at_launch.is_none();
            let idle = lesson_idle
                && (sweep_idle || self.automation.measures_frames())
                && self.current_runs().finished().is_some();
            // For frame times: whether a sweep is asked for (`--sweep`) and still running.
            let sweeping =
                (self.sweep_at_launch.is_some() || self.sweep.has_run()).then_some(!sweep_idle);
            self.automation.drive(
                &ctx,
                idle,
                sweeping,
                &self.screenshots,
                &mut self.viewport,
                self.inputs.as_ref(),
            );
        } else {
            self.exporter.finish_png(&self.screenshots, &self.viewport);
            // The picture arrives a frame or more later (in the web page when the
            // browser has read the canvas back): look again until it has.
            if self.exporter.is_waiting_for_png() {
                ctx.request_repaint_after(Duration::from_millis(50));
            }
            self.exporter.hand_over_loose_files();
        }
        if self.current_runs().is_running() || self.meshes.is_loading() {
            ctx.request_repaint_after(REPAINT_WHILE_RUNNING);
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        // A run that ignored the saved state (automation, the page's `&fresh`) leaves it.
        if !self.automation.is_automated() && !self.ignore_storage {
            eframe::set_value(storage, STORAGE_KEY, &self.persisted());
        }
    }

    /// An automated run (a screenshot, frame times) leaves the user's saved state as
    /// it was: neither the lab's settings (`save`) nor egui's memory are written.
    fn persist_egui_memory(&self) -> bool {
        !self.automation.is_automated()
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
        } else if !crate::platform::FILE_SYSTEM {
            anyhow::bail!(
                "mesh {mesh}: the web page has no files to open by name; it opens the built-in meshes (builtin:NAME) and an OBJ file dropped on the page or chosen with Open file… (a path needs the desktop lab)"
            );
        } else {
            match std::fs::metadata(mesh) {
                Ok(m) if m.is_file() => {}
                Ok(m) if m.is_dir() => {
                    anyhow::bail!("mesh {mesh} is a folder: name an OBJ or PLY file in it")
                }
                Ok(_) => anyhow::bail!(
                    "mesh {mesh} is not a regular file (a device or a pipe): name an OBJ or PLY file"
                ),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    anyhow::bail!("mesh file {mesh} does not exist")
                }
                Err(e) => anyhow::bail!("cannot read mesh file {mesh}: {e}"),
            }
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
    fn a_web_address_opens_what_the_flags_would() {
        let o = GuiOptions::from_query(
            "?lesson=a2&mesh=builtin%3Abumpy&step=3&set=lambda=0.5&set=iterations=40&fresh",
        )
        .unwrap();
        assert_eq!(o.lesson.as_deref(), Some("a2"));
        assert_eq!(o.mesh.as_deref(), Some("builtin:bumpy"));
        assert_eq!(o.step, Some(3));
        assert_eq!(o.set, ["lambda=0.5", "iterations=40"]);
        assert!(o.ignore_storage);
        validate_options(&o).unwrap();
        // A name with a space (`+` or %20); an empty query asks for nothing.
        let o = GuiOptions::from_query("lesson=a3&sweep=stability").unwrap();
        assert_eq!(o.sweep.as_deref(), Some("stability"));
        validate_options(&o).unwrap();
        let o = GuiOptions::from_query("mesh=my+cube%20two.obj").unwrap();
        assert_eq!(o.mesh.as_deref(), Some("my cube two.obj"));
        assert!(!GuiOptions::from_query("").unwrap().ignore_storage);
        // Each mistake names itself.
        let e = GuiOptions::from_query("?lesson=a1&stp=2").unwrap_err();
        assert!(e.contains("stp=") && e.contains("step="), "{e}");
        let e = GuiOptions::from_query("?step=two").unwrap_err();
        assert!(e.contains("step=two"), "{e}");
        let e = GuiOptions::from_query("?mesh=%FF").unwrap_err();
        assert!(e.contains("mesh="), "{e}");
    }

    #[test]
    fn window_errors_name_the_display_not_a_source_path() {
        let e = native::window_error(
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
        // A device exists: it is not a regular file (it was "does not exist").
        assert!(
            bad(GuiOptions {
                mesh: Some("/dev/zero".into()),
                ..Default::default()
            })
            .contains("not a regular file")
        );
    }
}
