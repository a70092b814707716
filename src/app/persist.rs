//! What survives a restart (eframe's storage): the lesson on screen, each lesson's
//! parameters as they last ran to completion, how long that run took (so that a long
//! one is not started again at launch), the camera, the display toggles, the mesh and
//! the mesh folder.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::GeolabApp;
use super::viewport::{DisplayFlags, OrbitCamera};

/// Key of the persisted state in eframe's storage.
pub const STORAGE_KEY: &str = "geolab-state";

/// The persisted state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PersistedState {
    lesson: String,
    /// Per lesson id, its parameters as `(id, value)` text.
    params: Vec<(String, Vec<(String, String)>)>,
    camera: OrbitCamera,
    flags: DisplayFlags,
    pub(super) mesh_folder: PathBuf,
    mesh: String,
    /// Per lesson id, the wall-clock seconds of its last completed run.
    #[serde(default)]
    last_run_secs: Vec<(String, f64)>,
}

impl GeolabApp {
    /// Applies a persisted state (values that no longer validate are dropped).
    pub(super) fn restore(&mut self, state: PersistedState) {
        if let Some(i) = self.book.index_of(&state.lesson) {
            self.book.current = i;
        }
        for (id, pairs) in state.params {
            let Some(i) = self.book.index_of(&id) else {
                continue;
            };
            let lesson = std::sync::Arc::clone(&self.book.lessons[i]);
            for (k, v) in pairs {
                // A stored value that no longer validates is dropped: the default stays.
                let _ = self.book.params[i].set_text(lesson.id(), lesson.params(), &k, &v);
            }
            self.book.completed[i] = Some(self.book.params[i].clone());
        }
        self.runs.last_secs = state.last_run_secs;
        self.viewport.camera = state.camera;
        // The restored camera is the user's: the first scene keeps it.
        self.viewport.moved_by_user = true;
        self.viewport.flags = state.flags;
        self.fit_on_next_scene = false;
        self.keep_camera = true;
        // A folder that is gone (or a relative one from another working directory)
        // leaves the one found at start-up.
        if state.mesh_folder.is_dir() {
            self.meshes.set_folder(state.mesh_folder);
        }
        self.meshes.spec = state.mesh;
    }

    /// The state to persist: for each lesson the parameters of its last completed run
    /// (a cancelled or failed run's values are not restored), else the current ones.
    pub(super) fn persisted(&self) -> PersistedState {
        let book = &self.book;
        PersistedState {
            lesson: book.lesson().id().to_owned(),
            params: book
                .lessons
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let params = book.completed[i].as_ref().unwrap_or(&book.params[i]);
                    let pairs = params
                        .iter()
                        .map(|(k, v)| (k.to_owned(), v.to_string()))
                        .collect();
                    (l.id().to_owned(), pairs)
                })
                .collect(),
            camera: self.viewport.camera,
            flags: self.viewport.flags,
            mesh_folder: self.meshes.folder.clone(),
            mesh: self.meshes.spec.clone(),
            last_run_secs: self.runs.last_secs.clone(),
        }
    }
}
