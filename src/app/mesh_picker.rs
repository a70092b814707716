//! The mesh picker: built-in meshes, a path, a file dialog and the OBJ files of a mesh
//! folder, with the background loads they start. It owns its text fields, its folder
//! listing, its load and dialog jobs and the last load error, and hands a loaded mesh
//! to the app as a [`MeshEvent`].
//!
//! The web page has no file system ([`crate::platform::FILE_SYSTEM`]): there the
//! student's OBJ comes as bytes (the browser's file picker, or a file dropped on the
//! page), kept here by name so that a reload or a step that returns to it finds it, and
//! the path box and folder listing are not shown.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use egui::RichText;

use crate::lessons::{Inputs, format};
use crate::mesh::{BUILTIN_PREFIX, TriMesh, procedural};

use super::ERROR_COLOR;
use super::jobs::{self, JobSlot, MeshResult};

/// What a finished load means for the app.
pub enum MeshEvent {
    /// The mesh `spec` was loaded.
    Loaded {
        /// What was asked (`builtin:…` or a path).
        spec: String,
        /// The mesh.
        mesh: TriMesh,
    },
    /// The load of `spec` failed (the picker shows why).
    Failed {
        /// What was asked.
        spec: String,
        /// Why it failed.
        message: String,
    },
}

/// A file the browser handed over: its name and bytes, or why it could not be read.
type HandedFile = Result<(String, Vec<u8>), String>;

/// The mesh picker's state.
pub struct MeshPicker {
    /// The mesh in use, or the one asked for at start-up (`builtin:NAME` or a path).
    pub spec: String,
    path_text: String,
    /// The folder whose OBJ files are listed.
    pub folder: PathBuf,
    folder_text: String,
    /// The folder's OBJ files, or why there are none to list.
    entries: Result<Vec<PathBuf>, String>,
    error: Option<String>,
    loads: JobSlot<MeshResult>,
    dialog: JobSlot<Option<PathBuf>>,
    /// When the file dialog was asked for (an answer within a moment means none could
    /// be shown).
    dialog_started: Option<crate::platform::Instant>,
    /// Files the student handed over as bytes (the web page's picker and drops), by the
    /// name they are loaded as.
    uploaded: Vec<(String, Arc<[u8]>)>,
    /// The web page's file picker's answer, once it has come.
    picked: Arc<Mutex<Option<HandedFile>>>,
    /// A load refused before it started (a path in the web page): handed to the app
    /// at the next poll as a failed load, so that it falls back as for any other.
    refused: Option<MeshEvent>,
}

/// Where the mesh folder is looked for at start-up, in order: `assets/meshes` next to
/// the executable (an installed geolab), the crate's own `assets/meshes` (a run
/// through cargo, whose executable is in `target/`), and the working directory's.
pub fn mesh_folder_candidates(exe: Option<&Path>, cwd: Option<&Path>) -> Vec<PathBuf> {
    let relative = Path::new("assets").join("meshes");
    let mut out = Vec::new();
    if let Some(dir) = exe.and_then(Path::parent) {
        out.push(dir.join(&relative));
    }
    out.push(Path::new(env!("CARGO_MANIFEST_DIR")).join(&relative));
    if let Some(cwd) = cwd {
        out.push(cwd.join(&relative));
    }
    out
}

/// The first of `candidates` that is a folder.
pub fn first_folder(candidates: &[PathBuf]) -> Option<PathBuf> {
    candidates.iter().find(|p| p.is_dir()).cloned()
}

/// The mesh folder to start with (see [`mesh_folder_candidates`]), or the places looked
/// in when there is none.
pub fn default_mesh_folder() -> Result<PathBuf, Vec<PathBuf>> {
    let exe = std::env::current_exe().ok();
    let cwd = std::env::current_dir().ok();
    let candidates = mesh_folder_candidates(exe.as_deref(), cwd.as_deref());
    first_folder(&candidates).ok_or(candidates)
}

/// A file dialog that answers "nothing chosen" faster than this was never shown.
const NO_DIALOG_SECS: f64 = 0.2;

impl MeshPicker {
    /// A picker listing `folder` (or, with the places looked in, none: the built-in
    /// meshes need no folder), with no mesh yet.
    pub fn new(folder: Result<PathBuf, Vec<PathBuf>>) -> Self {
        let (folder, missing) = match folder {
            Ok(folder) => (folder, None),
            Err(looked_in) => (PathBuf::new(), Some(looked_in)),
        };
        let mut picker = Self {
            spec: String::new(),
            path_text: String::new(),
            folder_text: folder.display().to_string(),
            folder,
            entries: Ok(Vec::new()),
            error: None,
            loads: JobSlot::new("load"),
            dialog: JobSlot::new("dialog"),
            dialog_started: None,
            uploaded: Vec::new(),
            picked: Arc::default(),
            refused: None,
        };
        match missing {
            None => picker.refresh_folder(),
            Some(looked_in) => {
                let places: Vec<String> =
                    looked_in.iter().map(|p| p.display().to_string()).collect();
                picker.entries = Err(format!(
                    "no mesh folder found (looked in {}): the built-in meshes above need none; type a folder and press List",
                    places.join(", ")
                ));
            }
        }
        picker
    }

    /// Lists `folder` from now on.
    pub fn set_folder(&mut self, folder: PathBuf) {
        self.folder_text = folder.display().to_string();
        self.folder = folder;
        self.refresh_folder();
    }

    /// The error of the last failed load, while the panel shows it.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Whether a load is in progress.
    pub fn is_loading(&self) -> bool {
        self.loads.is_running()
    }

    /// Starts loading a mesh in the background; the current one stays until it works.
    /// A name the student handed over as bytes loads those bytes.
    pub fn load(&mut self, ctx: &egui::Context, spec: String) {
        let ctx = ctx.clone();
        let bytes = self
            .uploaded
            .iter()
            .find(|(name, _)| *name == spec)
            .map(|(_, b)| Arc::clone(b));
        if bytes.is_none() && !crate::platform::FILE_SYSTEM && !spec.starts_with(BUILTIN_PREFIX) {
            let name = Path::new(&spec)
                .file_name()
                .map_or_else(|| spec.clone(), |n| n.to_string_lossy().into_owned());
            let message = format!(
                "the web page cannot open {spec} by its path (it has no file system): drop {name} on the page, or choose it with Open file…"
            );
            self.error = Some(message.clone());
            self.refused = Some(MeshEvent::Failed { spec, message });
            return;
        }
        let started = self.loads.start(
            move || ctx.request_repaint(),
            move |_| match bytes {
                Some(bytes) => jobs::parse_mesh_job(spec, &bytes),
                None => jobs::load_mesh_job(spec),
            },
        );
        if let Err(e) = started {
            self.error = Some(format!("cannot start a thread to load the mesh: {e}"));
        }
    }

    /// Loads the OBJ file `name` from its bytes (a file dropped on the web page, or
    /// chosen in its file picker), keeping them for later loads of the same name.
    pub fn load_bytes(&mut self, ctx: &egui::Context, name: String, bytes: Arc<[u8]>) {
        self.uploaded.retain(|(n, _)| *n != name);
        self.uploaded.push((name.clone(), bytes));
        self.load(ctx, name);
    }

    /// The name of a file handed over as bytes whose file name is `file_name`, if any.
    pub fn uploaded_named(&self, file_name: &str) -> Option<String> {
        self.uploaded
            .iter()
            .map(|(name, _)| name)
            .find(|name| Path::new(name).file_name().is_some_and(|n| n == file_name))
            .cloned()
    }

    /// Loads a file dropped on the window, from its path.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn dropped(&mut self, ctx: &egui::Context, file: &egui::DroppedFileHandle) {
        self.load(ctx, file.path().display().to_string());
    }

    /// Loads a file dropped on the web page: the browser reads it (asynchronously),
    /// and its bytes arrive as the file picker's do.
    #[cfg(target_arch = "wasm32")]
    pub fn dropped(&mut self, ctx: &egui::Context, file: &egui::DroppedFileHandle) {
        let (ctx, picked) = (ctx.clone(), Arc::clone(&self.picked));
        super::web::read_dropped(std::sync::Arc::clone(file), move |read| {
            if let Ok(mut p) = picked.lock() {
                *p = Some(read);
            }
            ctx.request_repaint();
        });
    }

    /// Reloads the mesh in use.
    pub fn reload(&mut self, ctx: &egui::Context) {
        let spec = self.spec.clone();
        self.load(ctx, spec);
    }

    /// A finished load or file dialog, if any: a dialog's choice starts a load.
    pub fn poll(&mut self, ctx: &egui::Context) -> Option<MeshEvent> {
        if let Some(refused) = self.refused.take() {
            return Some(refused);
        }
        let picked = self.picked.lock().ok().and_then(|mut p| p.take());
        match picked {
            Some(Ok((name, bytes))) => self.load_bytes(ctx, name, bytes.into()),
            Some(Err(why)) => self.error = Some(why),
            None => {}
        }
        match self.dialog.poll() {
            Some(Ok(Some(path))) => self.load(ctx, path.display().to_string()),
            Some(Ok(None))
                if self
                    .dialog_started
                    .is_some_and(|t| t.elapsed().as_secs_f64() < NO_DIALOG_SECS) =>
            {
                self.error = Some(
                    "no file dialog could be shown (geolab asks the desktop portal, xdg-desktop-portal, for one): type the file's path in the box above and press Load, or drop the file on the window".into(),
                );
            }
            _ => {}
        }
        match self.loads.poll()? {
            Ok(MeshResult {
                spec,
                mesh: Ok(mesh),
            }) => {
                self.error = None;
                self.path_text.clone_from(&spec);
                self.spec.clone_from(&spec);
                Some(MeshEvent::Loaded { spec, mesh })
            }
            Ok(MeshResult { spec, mesh: Err(e) }) => {
                let message = e.to_string();
                self.error = Some(message.clone());
                Some(MeshEvent::Failed { spec, message })
            }
            Err(died) => {
                let message = died.to_string();
                self.error = Some(message.clone());
                Some(MeshEvent::Failed {
                    spec: String::new(),
                    message,
                })
            }
        }
    }

    fn refresh_folder(&mut self) {
        let folder = &self.folder;
        self.entries = match std::fs::read_dir(folder) {
            Ok(entries) => {
                let mut files: Vec<PathBuf> = entries
                    .filter_map(Result::ok)
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
                    .collect();
                files.sort();
                Ok(files)
            }
            Err(e) => {
                let shown = std::path::absolute(folder).unwrap_or_else(|_| folder.clone());
                Err(match e.kind() {
                    std::io::ErrorKind::NotFound => {
                        format!("folder not found: {}", shown.display())
                    }
                    _ => format!("cannot list {}: {e}", shown.display()),
                })
            }
        };
    }

    /// Opens the browser's file picker; its answer arrives in `picked`.
    #[cfg(target_arch = "wasm32")]
    fn open_file_dialog(&mut self, ctx: &egui::Context) {
        let (ctx, picked) = (ctx.clone(), Arc::clone(&self.picked));
        super::web::pick_obj(move |name, bytes| {
            if let Ok(mut p) = picked.lock() {
                *p = Some(Ok((name, bytes)));
            }
            ctx.request_repaint();
        });
    }

    /// Opens the native file dialog on a thread (it blocks until the user chooses).
    #[cfg(not(target_arch = "wasm32"))]
    fn open_file_dialog(&mut self, ctx: &egui::Context) {
        let ctx = ctx.clone();
        let folder = self.folder.clone();
        let started = self.dialog.start(
            move || ctx.request_repaint(),
            move |_| {
                rfd::FileDialog::new()
                    .add_filter("Wavefront OBJ", &["obj", "OBJ"])
                    .set_directory(folder)
                    .pick_file()
            },
        );
        match started {
            Ok(()) => self.dialog_started = Some(crate::platform::Instant::now()),
            Err(e) => self.error = Some(format!("cannot open the file dialog: {e}")),
        }
    }

    /// Draws the picker; `inputs` is the mesh in use.
    pub fn ui(&mut self, ui: &mut egui::Ui, inputs: Option<&Inputs>) {
        ui.heading("Mesh");
        match inputs {
            Some(inputs) => ui.label(format!(
                "{}\n{}, {}",
                inputs.mesh_name,
                format::count_of(inputs.mesh.vertex_count(), "vertex"),
                format::count_of(inputs.mesh.face_count(), "face")
            )),
            None => ui.label("loading…"),
        };
        let ctx = ui.ctx().clone();
        ui.label("Built-in:");
        ui.horizontal_wrapped(|ui| {
            for (name, about) in procedural::BUILTINS {
                if ui.button(*name).on_hover_text(*about).clicked() {
                    self.load(&ctx, format!("{BUILTIN_PREFIX}{name}"));
                }
            }
        });
        if crate::platform::FILE_SYSTEM {
            self.path_and_folder_ui(ui, &ctx);
        } else if ui.button("Open file…").clicked() {
            self.open_file_dialog(&ctx);
        }
        let drop_hint = if crate::platform::FILE_SYSTEM {
            "Or drop an OBJ file on the window."
        } else {
            "Or drop an OBJ file on the page."
        };
        ui.label(RichText::new(drop_hint).weak());
        // Below everything the student clicks: a message that appears must not move a
        // button under the cursor (the next click would load another mesh).
        if self.loads.is_running() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("loading mesh");
            });
        }
        if let Some(e) = &self.error {
            ui.label(RichText::new(e).color(ERROR_COLOR));
        }
    }

    /// The path box, the file dialog and the mesh folder's listing (the desktop's).
    fn path_and_folder_ui(&mut self, ui: &mut egui::Ui, ctx: &egui::Context) {
        let ctx = ctx.clone();
        let path_label = ui.label("Path or builtin:NAME:");
        ui.horizontal(|ui| {
            let edit = ui
                .add(
                    egui::TextEdit::singleline(&mut self.path_text)
                        .desired_width(140.0)
                        .hint_text("mesh.obj"),
                )
                .labelled_by(path_label.id);
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Load").clicked() || enter {
                let spec = self.path_text.trim().to_owned();
                self.load(&ctx, spec);
            }
        });
        if ui.button("Open file…").clicked() {
            self.open_file_dialog(&ctx);
        }
        let folder_label = ui.label("Mesh folder:");
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.folder_text).desired_width(140.0))
                .labelled_by(folder_label.id);
            if ui.button("List").clicked() {
                self.folder = self.folder_text.trim().into();
                self.refresh_folder();
            }
        });
        let mut picked = None;
        match &self.entries {
            Err(why) => {
                ui.label(RichText::new(why).weak());
            }
            Ok(files) if files.is_empty() => {
                ui.label(RichText::new("(no .obj files there)").weak());
            }
            Ok(files) => {
                for path in files {
                    let name = path
                        .file_name()
                        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                    let spec = path.display().to_string();
                    if ui.selectable_label(self.spec == spec, name).clicked() {
                        picked = Some(spec);
                    }
                }
            }
        }
        if let Some(spec) = picked {
            self.load(&ctx, spec);
        }
    }

    /// Forgets the last load's error (another lesson is not about that mesh).
    pub fn clear_error(&mut self) {
        self.error = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mesh_folder_is_found_from_any_working_directory() {
        let elsewhere = tempfile::tempdir().unwrap();
        let exe = elsewhere.path().join("bin").join("geolab");
        let candidates = mesh_folder_candidates(Some(&exe), Some(elsewhere.path()));
        let beside = elsewhere.path().join("bin").join("assets").join("meshes");
        assert_eq!(candidates[0], beside);
        // Started from a folder with no meshes: the crate's own (a run through cargo).
        let crate_folder = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets")
            .join("meshes");
        assert_eq!(first_folder(&candidates), Some(crate_folder));
        // An installed geolab's folder beside it comes first.
        std::fs::create_dir_all(&beside).unwrap();
        assert_eq!(first_folder(&candidates), Some(beside));
    }

    #[test]
    fn without_a_folder_the_picker_says_where_it_looked() {
        let picker = MeshPicker::new(Err(vec![
            PathBuf::from("/a/assets/meshes"),
            PathBuf::from("b"),
        ]));
        let why = picker.entries.unwrap_err();
        assert!(why.contains("looked in /a/assets/meshes, b"), "{why}");
        assert!(why.contains("built-in"), "{why}");
        assert_eq!(picker.folder, PathBuf::new());
    }
}
