//! The desktop lab: an eframe app over the lesson contract. Every lesson appears with
//! no lesson-specific UI code: the parameter panel comes from its `ParamSpec`s, the
//! viewport from its `Scene`, the tables and plots from its metrics, series and
//! timings. Runs and mesh loads happen on background threads ([`jobs`]).

pub mod colormap;
mod export;
pub mod jobs;
mod panels;
pub mod probe;
pub mod viewport;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context as _;

use crate::lessons::{self, Inputs, Lesson, LessonText, Outcome, Params};
use crate::mesh::procedural;
use jobs::{JobSlot, MeshResult, RunResult, ShownRun};
use viewport::{DisplayFlags, OrbitCamera, Viewport};

/// How long parameters must stay unchanged before an automatic re-run.
const DEBOUNCE: Duration = Duration::from_millis(250);
/// Key of the persisted state in eframe's storage.
const STORAGE_KEY: &str = "geolab-state";
/// The default mesh folder, like the original lab's folder of OBJ files.
pub const DEFAULT_MESH_FOLDER: &str = "assets/meshes";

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
    /// Where exports go (default: `geolab-export` in the working folder).
    pub export_dir: Option<PathBuf>,
    /// Ignore the persisted state (tests, automation).
    pub ignore_storage: bool,
    /// Orbit the camera for this many frames once the run is shown, print the frame
    /// times, then quit (a benchmark of the viewport).
    pub frame_stats: Option<u32>,
}

/// What survives a restart (eframe storage).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct PersistedState {
    lesson: String,
    params: Vec<(String, Vec<(String, String)>)>,
    camera: OrbitCamera,
    flags: DisplayFlags,
    mesh_folder: PathBuf,
    mesh: String,
}

/// Progress of the `--screenshot` automation.
#[derive(Debug)]
enum Automation {
    /// Waiting for the first run to be shown.
    WaitingForRun { path: PathBuf, frames_shown: u32 },
    /// Screenshot requested; waiting for the image.
    WaitingForImage { path: PathBuf },
    /// Orbiting and timing frames.
    Measuring { frames: u32, stamps: Vec<Instant> },
}

/// The whole app.
pub struct GeolabApp {
    lessons: Vec<Arc<dyn Lesson>>,
    texts: Vec<LessonText>,
    current: usize,
    params: Vec<Params>,
    steps: Vec<Option<usize>>,
    inputs: Option<Inputs>,
    mesh_spec: String,
    mesh_path_text: String,
    mesh_folder: PathBuf,
    mesh_folder_text: String,
    folder_entries: Vec<PathBuf>,
    mesh_error: Option<String>,
    run_error: Option<String>,
    /// The run on screen (its lesson, inputs, parameters, outcome and timings).
    shown: Option<ShownRun>,
    keep_camera: bool,
    png_requested_at: Option<Instant>,
    runs: JobSlot<RunResult>,
    loads: JobSlot<MeshResult>,
    dialog: JobSlot<Option<PathBuf>>,
    auto_run: bool,
    pending_run: Option<Instant>,
    repeat_count: usize,
    fit_on_next_scene: bool,
    viewport: Viewport,
    show_help: bool,
    export_dir_text: String,
    export_status: Option<Result<String, String>>,
    pending_png: Option<PathBuf>,
    screenshot_image: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    automation: Option<Automation>,
    /// Exit status for `--screenshot` runs (0 unless the run or the save failed).
    pub exit_code: Arc<Mutex<i32>>,
    has_gpu: bool,
    probe: Option<probe::ShownProbe>,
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
        let lessons: Vec<Arc<dyn Lesson>> = lessons::all().into_iter().map(Arc::from).collect();
        let texts = lessons.iter().map(|l| l.text()).collect();
        let params = lessons
            .iter()
            .map(|l| Params::defaults(l.params()))
            .collect();
        let steps = vec![None; lessons.len()];
        let mut app = Self {
            lessons,
            texts,
            current: 0,
            params,
            steps,
            inputs: None,
            mesh_spec: String::new(),
            mesh_path_text: String::new(),
            mesh_folder: PathBuf::from(DEFAULT_MESH_FOLDER),
            mesh_folder_text: DEFAULT_MESH_FOLDER.to_owned(),
            folder_entries: Vec::new(),
            mesh_error: None,
            run_error: None,
            shown: None,
            keep_camera: false,
            png_requested_at: None,
            runs: JobSlot::new("run"),
            loads: JobSlot::new("load"),
            dialog: JobSlot::new("dialog"),
            auto_run: true,
            pending_run: None,
            repeat_count: 5,
            fit_on_next_scene: true,
            viewport: Viewport::default(),
            show_help: false,
            export_dir_text: options
                .export_dir
                .clone()
                .unwrap_or_else(|| PathBuf::from("geolab-export"))
                .display()
                .to_string(),
            export_status: None,
            pending_png: None,
            screenshot_image: Arc::default(),
            automation: match (&options.screenshot, options.frame_stats) {
                (Some(path), _) => Some(Automation::WaitingForRun {
                    path: path.clone(),
                    frames_shown: 0,
                }),
                (None, Some(frames)) => Some(Automation::Measuring {
                    frames: frames.max(2),
                    stamps: Vec::new(),
                }),
                (None, None) => None,
            },
            exit_code: Arc::new(Mutex::new(0)),
            has_gpu,
            probe: None,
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
        app.refresh_folder();
        let spec = if app.mesh_spec.is_empty() {
            app.lessons[app.current].default_mesh().to_owned()
        } else {
            app.mesh_spec.clone()
        };
        app.load_mesh(&cc.egui_ctx, spec);
        Ok(app)
    }

    fn restore(&mut self, state: PersistedState) {
        if let Some(i) = self.lessons.iter().position(|l| l.id() == state.lesson) {
            self.current = i;
        }
        for (id, pairs) in state.params {
            let Some(i) = self.lessons.iter().position(|l| l.id() == id) else {
                continue;
            };
            let lesson = &self.lessons[i];
            for (k, v) in pairs {
                // A stored value that no longer validates is dropped: the default stays.
                let _ = self.params[i].set_text(lesson.id(), lesson.params(), &k, &v);
            }
        }
        self.viewport.camera = state.camera;
        self.viewport.flags = state.flags;
        self.fit_on_next_scene = false;
        self.keep_camera = true;
        self.mesh_folder_text = state.mesh_folder.display().to_string();
        self.mesh_folder = state.mesh_folder;
        self.mesh_spec = state.mesh;
    }

    fn apply_options(&mut self, options: &GuiOptions) -> anyhow::Result<()> {
        if let Some(id) = &options.lesson {
            self.current = self
                .lessons
                .iter()
                .position(|l| l.id() == id)
                .with_context(|| {
                    let ids: Vec<_> = self.lessons.iter().map(|l| l.id()).collect();
                    format!("unknown lesson `{id}`; the lessons are {}", ids.join(", "))
                })?;
        }
        let lesson = Arc::clone(&self.lessons[self.current]);
        if options.step.is_some() {
            self.params[self.current] = lesson.params_for_step(options.step)?;
            self.steps[self.current] = options.step.map(|s| s - 1);
        }
        for pair in &options.set {
            self.params[self.current].set_pair(lesson.id(), lesson.params(), pair)?;
        }
        if let Some(mesh) = &options.mesh {
            self.mesh_spec = mesh.clone();
            self.fit_on_next_scene = true;
            self.keep_camera = false;
        }
        Ok(())
    }

    fn persisted(&self) -> PersistedState {
        PersistedState {
            lesson: self.lessons[self.current].id().to_owned(),
            params: self
                .lessons
                .iter()
                .zip(&self.params)
                .map(|(l, p)| {
                    let pairs = p
                        .iter()
                        .map(|(k, v)| (k.to_owned(), v.to_string()))
                        .collect();
                    (l.id().to_owned(), pairs)
                })
                .collect(),
            camera: self.viewport.camera,
            flags: self.viewport.flags,
            mesh_folder: self.mesh_folder.clone(),
            mesh: self.mesh_spec.clone(),
        }
    }

    /// The lesson on screen.
    pub fn lesson(&self) -> &dyn Lesson {
        self.lessons[self.current].as_ref()
    }

    /// The parameters of the lesson on screen.
    pub fn params(&self) -> &Params {
        &self.params[self.current]
    }

    /// The last outcome shown.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.shown.as_ref().map(|s| &s.outcome)
    }

    /// The mesh in use and where it came from.
    pub fn inputs(&self) -> Option<&Inputs> {
        self.inputs.as_ref()
    }

    /// The error of the last failed mesh load, if the panel shows one.
    pub fn mesh_error(&self) -> Option<&str> {
        self.mesh_error.as_deref()
    }

    /// The probe on screen, if its window is open.
    pub fn probe(&self) -> Option<&crate::lessons::Probe> {
        self.probe.as_ref().map(|p| &p.probe)
    }

    /// The viewport state.
    pub fn viewport(&self) -> &Viewport {
        &self.viewport
    }

    /// Whether a run or a mesh load is in progress.
    pub fn is_busy(&self) -> bool {
        self.runs.is_running() || self.loads.is_running() || self.pending_run.is_some()
    }

    /// The last export's message (Ok) or error.
    pub fn export_status(&self) -> Option<&Result<String, String>> {
        self.export_status.as_ref()
    }

    /// Starts loading a mesh in the background; the current one stays until it works.
    pub fn load_mesh(&mut self, ctx: &egui::Context, spec: String) {
        let ctx = ctx.clone();
        let started = self.loads.start(
            move || ctx.request_repaint(),
            move |_| jobs::load_mesh_job(spec),
        );
        if let Err(e) = started {
            self.mesh_error = Some(format!("cannot start a thread to load the mesh: {e}"));
        }
    }

    /// Starts a run of the current lesson with its parameters, `repeats` times.
    pub fn start_run(&mut self, ctx: &egui::Context, repeats: usize) {
        self.pending_run = None;
        let Some(inputs) = self.inputs.clone() else {
            return;
        };
        let lesson = Arc::clone(&self.lessons[self.current]);
        let params = self.params[self.current].clone();
        let ctx = ctx.clone();
        let started = self.runs.start(
            move || ctx.request_repaint(),
            move |progress| jobs::run_lesson_job(lesson, inputs, params, repeats, progress),
        );
        if let Err(e) = started {
            self.run_error = Some(format!("cannot start a thread for the run: {e}"));
        }
    }

    /// Marks the parameters as changed: re-run after [`DEBOUNCE`] if auto-run is on.
    fn params_changed(&mut self) {
        // The running job computes with stale parameters: stop it now.
        self.runs.cancel();
        if self.auto_run {
            self.pending_run = Some(Instant::now());
        }
    }

    /// Switches lesson and runs it.
    pub fn select_lesson(&mut self, ctx: &egui::Context, index: usize) {
        if index < self.lessons.len() && index != self.current {
            self.current = index;
            self.fit_on_next_scene = false;
            // The previous lesson's numbers must not appear under this one.
            self.shown = None;
            self.probe = None;
            self.start_run(ctx, 1);
        }
    }

    /// Applies step `index` (0-based) of the lesson text and runs it.
    pub fn go_to_step(&mut self, ctx: &egui::Context, index: usize) {
        let lesson = Arc::clone(&self.lessons[self.current]);
        match lesson.params_for_step(Some(index + 1)) {
            Ok(p) => {
                self.params[self.current] = p;
                self.steps[self.current] = Some(index);
                self.run_error = None;
                self.start_run(ctx, 1);
            }
            Err(e) => self.run_error = Some(e.to_string()),
        }
    }

    fn step_by(&mut self, ctx: &egui::Context, delta: isize) {
        let count = self.texts[self.current].steps.len();
        if count == 0 {
            return;
        }
        let next = match self.steps[self.current] {
            None if delta > 0 => 0,
            None => return,
            Some(0) if delta < 0 => {
                // Back to the introduction; the parameters stay as they are.
                self.steps[self.current] = None;
                return;
            }
            Some(i) => i.saturating_add_signed(delta).min(count - 1),
        };
        if Some(next) != self.steps[self.current] {
            self.go_to_step(ctx, next);
        }
    }

    fn refresh_folder(&mut self) {
        self.folder_entries = std::fs::read_dir(&self.mesh_folder)
            .map(|entries| {
                let mut files: Vec<PathBuf> = entries
                    .filter_map(Result::ok)
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
                    .collect();
                files.sort();
                files
            })
            .unwrap_or_default();
    }

    fn poll_jobs(&mut self, ctx: &egui::Context) {
        match self.loads.poll() {
            Some(Ok(result)) => match result.mesh {
                Ok(mesh) => {
                    self.mesh_error = None;
                    self.mesh_path_text = result.spec.clone();
                    self.mesh_spec = result.spec.clone();
                    self.inputs = Some(Inputs::new(mesh, result.spec));
                    // A restored camera is kept for the first mesh; later loads refit.
                    self.fit_on_next_scene = !std::mem::take(&mut self.keep_camera);
                    self.start_run(ctx, 1);
                }
                Err(e) => {
                    self.mesh_error = Some(e.to_string());
                    if self.inputs.is_none() {
                        // Nothing to keep: fall back to the lesson's own mesh.
                        let fallback = self.lessons[self.current].default_mesh().to_owned();
                        if fallback != result.spec {
                            self.load_mesh(ctx, fallback);
                        }
                    }
                    self.fail_automation(ctx, &format!("mesh: {e}"));
                }
            },
            Some(Err(died)) => {
                self.mesh_error = Some(died.to_string());
                self.fail_automation(ctx, &died.to_string());
            }
            None => {}
        }
        match self.runs.poll() {
            Some(Ok(result)) => match result {
                Ok(run) => {
                    self.run_error = None;
                    self.viewport
                        .set_scene(&run.outcome.scene, self.fit_on_next_scene);
                    self.fit_on_next_scene = false;
                    // A probe answers for the run it was asked of.
                    self.probe = None;
                    self.shown = Some(run);
                }
                Err(lessons::LessonError::Cancelled) => {}
                Err(e) => {
                    self.show_failed_run(e.to_string());
                    self.fail_automation(ctx, &format!("lesson: {e}"));
                }
            },
            Some(Err(died)) => {
                self.show_failed_run(died.to_string());
                self.fail_automation(ctx, &died.to_string());
            }
            None => {}
        }
        if let Some(Ok(Some(path))) = self.dialog.poll() {
            self.load_mesh(ctx, path.display().to_string());
        }
        if let Some(t) = self.pending_run {
            if t.elapsed() >= DEBOUNCE {
                self.start_run(ctx, 1);
            } else {
                ctx.request_repaint_after(DEBOUNCE.saturating_sub(t.elapsed()));
            }
        }
    }

    /// A run failed: show the error and the bare mesh, not a previous lesson's result.
    fn show_failed_run(&mut self, message: String) {
        self.run_error = Some(message);
        self.shown = None;
        self.probe = None;
        if let Some(inputs) = &self.inputs {
            let scene = crate::lessons::Scene {
                meshes: vec![crate::lessons::SceneMesh {
                    name: inputs.mesh_name.clone(),
                    mesh: Arc::clone(&inputs.mesh),
                    scalars: None,
                    world_from_body: crate::math::DMat4::IDENTITY,
                }],
                ..Default::default()
            };
            self.viewport.set_scene(&scene, false);
        }
    }

    /// In `--screenshot` mode a failure ends the program with status 2.
    fn fail_automation(&mut self, ctx: &egui::Context, message: &str) {
        if self.automation.take().is_some() {
            eprintln!("error: {message}");
            if let Ok(mut code) = self.exit_code.lock() {
                *code = 2;
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Opens the native file dialog on a thread (it blocks until the user chooses).
    fn open_file_dialog(&mut self, ctx: &egui::Context) {
        let ctx = ctx.clone();
        let folder = self.mesh_folder.clone();
        let started = self.dialog.start(
            move || ctx.request_repaint(),
            move |_| {
                rfd::FileDialog::new()
                    .add_filter("Wavefront OBJ", &["obj", "OBJ"])
                    .set_directory(folder)
                    .pick_file()
            },
        );
        if let Err(e) = started {
            self.mesh_error = Some(format!("cannot open the file dialog: {e}"));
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
        if pressed(Key::W) {
            self.viewport.flags.wireframe = !self.viewport.flags.wireframe;
        }
        if pressed(Key::S) {
            self.viewport.flags.solid = !self.viewport.flags.solid;
        }
        if pressed(Key::A) {
            self.viewport.flags.axes = !self.viewport.flags.axes;
        }
        if pressed(Key::P) {
            self.viewport.flags.points = !self.viewport.flags.points;
        }
        if pressed(Key::F) {
            self.viewport.fit();
        }
        if pressed(Key::R) {
            let spec = self.mesh_spec.clone();
            self.load_mesh(ctx, spec);
        }
        if pressed(Key::Space) && self.viewport.animation.is_some() {
            self.viewport.playing = !self.viewport.playing;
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
            self.load_mesh(ctx, path.display().to_string());
        }
    }

    /// Drives `--screenshot`: once the first run is shown and drawn, request the image;
    /// when it arrives, save it and close.
    fn drive_automation(&mut self, ctx: &egui::Context) {
        let idle = !self.is_busy() && self.shown.is_some();
        match self.automation.take() {
            Some(Automation::WaitingForRun { path, frames_shown }) => {
                if idle && frames_shown >= 3 {
                    self.request_screenshot(ctx);
                    self.automation = Some(Automation::WaitingForImage { path });
                } else {
                    let frames_shown = if idle { frames_shown + 1 } else { 0 };
                    self.automation = Some(Automation::WaitingForRun { path, frames_shown });
                }
                ctx.request_repaint();
            }
            Some(Automation::WaitingForImage { path }) => {
                let image = self.screenshot_image.lock().ok().and_then(|mut i| i.take());
                match image {
                    Some(image) => {
                        match export::save_png(&path, &image, None) {
                            Ok(()) => eprintln!("wrote {}", path.display()),
                            Err(e) => {
                                eprintln!("error: cannot write {}: {e}", path.display());
                                if let Ok(mut code) = self.exit_code.lock() {
                                    *code = 1;
                                }
                            }
                        }
                        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                    }
                    None => {
                        self.automation = Some(Automation::WaitingForImage { path });
                        ctx.request_repaint_after(Duration::from_millis(20));
                    }
                }
            }
            Some(Automation::Measuring { frames, mut stamps }) => {
                if idle {
                    stamps.push(Instant::now());
                    self.viewport.camera.orbit(0.02, 0.0);
                }
                if stamps.len() > frames as usize {
                    let mut ms: Vec<f64> = stamps
                        .windows(2)
                        .map(|w| (w[1] - w[0]).as_secs_f64() * 1e3)
                        .collect();
                    ms.sort_by(f64::total_cmp);
                    let (faces, name) = self
                        .inputs
                        .as_ref()
                        .map_or((0, ""), |i| (i.mesh.face_count(), i.mesh_name.as_str()));
                    let size = self.viewport.last_frame.as_ref().map_or([0, 0], |f| f.size);
                    println!(
                        "frame time over {} orbiting frames: median {:.1} ms, min {:.1} ms, max {:.1} ms ({name}, {faces} faces, viewport {}×{} px)",
                        ms.len(),
                        ms[ms.len() / 2],
                        ms[0],
                        ms[ms.len() - 1],
                        size[0],
                        size[1]
                    );
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                } else {
                    self.automation = Some(Automation::Measuring { frames, stamps });
                }
                ctx.request_repaint();
            }
            None => {}
        }
    }

    fn request_screenshot(&self, ctx: &egui::Context) {
        let slot = Arc::clone(&self.screenshot_image);
        let wake = ctx.clone();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
            egui::ScreenshotCallback::new(move |image| {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(image);
                }
                wake.request_repaint();
            }),
        ));
    }

    /// Exports the current run to a new folder under the export folder: parameters and
    /// metrics CSV, every series, the samples, run.json, the result mesh as OBJ and PLY,
    /// and a PNG of the viewport (written when the screenshot arrives).
    pub fn export(&mut self, ctx: &egui::Context) {
        let Some(shown) = &self.shown else {
            self.export_status = Some(Err("nothing to export yet: run the lesson first".into()));
            return;
        };
        let base = PathBuf::from(self.export_dir_text.trim());
        // The lesson, parameters and mesh the shown outcome was computed with, not the
        // current (possibly edited, not yet run) ones.
        match export::export_run(&base, shown) {
            Ok((dir, files)) => {
                self.export_status = Some(Ok(format!(
                    "exported {} files to {} (the viewport PNG follows)",
                    files,
                    dir.display()
                )));
                self.pending_png = Some(dir.join("viewport.png"));
                self.png_requested_at = Some(Instant::now());
                self.request_screenshot(ctx);
            }
            Err(e) => self.export_status = Some(Err(format!("export failed: {e:#}"))),
        }
    }

    fn finish_png_export(&mut self) {
        if self.pending_png.is_none() || self.automation.is_some() {
            return;
        }
        let Some(image) = self.screenshot_image.lock().ok().and_then(|mut i| i.take()) else {
            if self
                .png_requested_at
                .is_some_and(|t| t.elapsed() > Duration::from_secs(10))
            {
                self.pending_png = None;
                self.export_status = Some(Err(
                    "the data files were exported, but the viewport picture did not arrive (no renderer?)".into(),
                ));
            }
            return;
        };
        if let Some(path) = self.pending_png.take() {
            let crop = self
                .viewport
                .rect
                .map(|r| (r, self.viewport.pixels_per_point));
            self.export_status = Some(match export::save_png(&path, &image, crop) {
                Ok(()) => Ok(format!("exported the run and {}", path.display())),
                Err(e) => Err(format!("cannot write {}: {e}", path.display())),
            });
        }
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
        self.finish_png_export();
        self.drive_automation(&ctx);
        if self.runs.is_running() || self.loads.is_running() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.automation.is_none() {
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
            .with_inner_size([1280.0, 800.0])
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
            app.exit_code = shared;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))?;
    let code = exit_code.lock().map_or(1, |c| *c);
    Ok(code)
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
        first.state_mut().mesh_folder = PathBuf::from("/tmp/meshes");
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
        assert_eq!(b.params().float("lambda"), 0.29);
        assert_eq!(b.params().float("mu"), -0.3);
        assert_eq!(b.viewport.camera.yaw, 1.25);
        assert_eq!(b.mesh_folder, PathBuf::from("/tmp/meshes"));
        assert_eq!(b.mesh_spec, "builtin:torus");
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
