//! The web page's side of the app (wasm32 only): its launch on the page's canvas, the
//! lesson and mesh the address asks for, the state it tells the page, and downloads.
//!
//! The page (`web/index.html`) holds a canvas `#geolab_canvas` and a line `#status`
//! that says what is loading. The address's query opens a lesson as `geolab gui`'s
//! flags do: `?lesson=a1&mesh=builtin:bumpy&step=2&set=iterations=40&sweep=PRESET&fresh`
//! (`sweep`: run that sweep preset of the lesson in the Sweep view; `fresh`: ignore what
//! the browser kept of the last visit). The body's `data-geolab` attribute
//! follows the lab: `loading`, `running`, `held: …` (a long run waits for Run),
//! `shown LESSON MESH`, or `error: …` (what the
//! browser test waits for), and `data-geolab-timings` the shown run's timing phases
//! (`name=seconds;…`), `data-geolab-sweep` what the Sweep view says of its sweep.

use std::path::Path;

use wasm_bindgen::JsCast as _;

use super::{GeolabApp, GuiOptions, validate_options};

/// Starts the lab on the page's canvas; an error is written to the page's status line.
pub fn start() {
    // A panic ends the page's one thread for good (wasm has no unwinding): say so on
    // the page, where the student and the browser test see it, then as before.
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = format!(
            "geolab stopped on an internal error ({info}); please report it, and reload the page to go on"
        );
        show_status(&message);
        set_state(&format!("error: {message}"));
        previous(info);
    }));
    wasm_bindgen_futures::spawn_local(async {
        if let Err(message) = launch().await {
            show_status(&message);
            set_state(&format!("error: {message}"));
        }
    });
}

async fn launch() -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let canvas = document
        .get_element_by_id("geolab_canvas")
        .ok_or("the page has no #geolab_canvas")?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| "#geolab_canvas is not a canvas")?;
    let query = window.location().search().unwrap_or_default();
    let options = GuiOptions::from_query(&query)?;
    validate_options(&options).map_err(|e| format!("{e:#}"))?;
    show_status("starting the lab…");
    set_state("loading");
    let runner = eframe::WebRunner::new();
    runner
        .start(
            canvas,
            eframe::WebOptions::default(),
            Box::new(move |cc| {
                let app = GeolabApp::new(cc, options).map_err(|e| format!("{e:#}"))?;
                Ok(Box::new(PageApp { app, told: None }))
            }),
        )
        .await
        .map_err(|e| format!("the lab could not start: {e:?}"))?;
    if let Some(status) = document.get_element_by_id("status") {
        status.set_text_content(None);
        let _ = status.set_attribute("hidden", "");
    }
    Ok(())
}

/// The lab, telling the page what it shows.
struct PageApp {
    app: GeolabApp,
    told: Option<String>,
}

impl eframe::App for PageApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.app.ui(ui, frame);
        let state = if let Some(e) = self.app.run_error().or(self.app.mesh_error()) {
            format!("error: {e}")
        } else if self.app.is_busy() {
            "running".to_owned()
        } else if let Some(held) = self.app.held_run() {
            format!("held: {held}")
        } else if let (Some(_), Some(inputs)) = (self.app.finished_outcome(), self.app.inputs()) {
            format!("shown {} {}", self.app.lesson().id(), inputs.mesh_name)
        } else {
            "loading".to_owned()
        };
        if self.told.as_ref() != Some(&state) {
            if let Some(said) = self.app.sweep_message() {
                let (Ok(said) | Err(said)) = said;
                set_attribute("data-geolab-sweep", said);
            }
            if let Some(outcome) = self.app.finished_outcome() {
                let timings: Vec<String> = outcome
                    .timings
                    .iter()
                    .map(|t| format!("{}={}", t.name, t.secs))
                    .collect();
                set_attribute("data-geolab-timings", &timings.join(";"));
            }
            set_state(&state);
            self.told = Some(state);
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.app.save(storage);
    }

    fn persist_egui_memory(&self) -> bool {
        self.app.persist_egui_memory()
    }
}

/// Writes `message` to the page's status line (shown until the lab draws).
fn show_status(message: &str) {
    if let Some(status) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("status"))
    {
        let _ = status.remove_attribute("hidden");
        status.set_text_content(Some(message));
    }
}

/// Sets the body's `data-geolab` attribute to `state`.
fn set_state(state: &str) {
    set_attribute("data-geolab", state);
}

/// Sets the body's attribute `name` to `value`.
fn set_attribute(name: &str, value: &str) {
    if let Some(body) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.body())
    {
        let _ = body.set_attribute(name, value);
    }
}

/// Hands `bytes` to the browser as the download `name` (of type `mime`).
pub fn download(name: &Path, bytes: &[u8], mime: &str) -> Result<(), String> {
    let fail = |what: &str| format!("the browser refused the download ({what})");
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or_else(|| fail("no document"))?;
    let parts = js_sys::Array::new();
    parts.push(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options)
        .map_err(|_| fail("blob"))?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(|_| fail("url"))?;
    let anchor = document
        .create_element("a")
        .map_err(|_| fail("link"))?
        .dyn_into::<web_sys::HtmlAnchorElement>()
        .map_err(|_| fail("link"))?;
    anchor.set_href(&url);
    anchor.set_download(&name.to_string_lossy());
    // In the document while it is clicked, and its URL kept a minute: some browsers
    // start the download only after the click returns.
    let body = document.body().ok_or_else(|| fail("no body"))?;
    body.append_child(&anchor).map_err(|_| fail("link"))?;
    anchor.click();
    anchor.remove();
    let revoke = wasm_bindgen::closure::Closure::once_into_js(move || {
        let _ = web_sys::Url::revoke_object_url(&url);
    });
    if let Some(window) = web_sys::window() {
        let _ = window
            .set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 60_000);
    }
    Ok(())
}

/// Asks the browser for an OBJ file; `done` gets its name and bytes (nothing when the
/// student closes the picker).
pub fn pick_obj(done: impl FnOnce(String, Vec<u8>) + 'static) {
    wasm_bindgen_futures::spawn_local(async move {
        let picked = rfd::AsyncFileDialog::new()
            .add_filter("Wavefront OBJ", &["obj", "OBJ"])
            .pick_file()
            .await;
        if let Some(file) = picked {
            let bytes = file.read().await;
            done(file.file_name(), bytes);
        }
    });
}

/// Reads a file dropped on the page; `done` gets its name and bytes, or why the
/// browser could not read it (a folder, a file gone meanwhile).
pub fn read_dropped(
    file: egui::DroppedFileHandle,
    done: impl FnOnce(Result<(String, Vec<u8>), String>) + 'static,
) {
    wasm_bindgen_futures::spawn_local(async move {
        let name = file.path().display().to_string();
        done(match file.bytes_async().await {
            Ok(bytes) => Ok((name, bytes)),
            Err(e) => Err(format!(
                "the browser could not read the dropped {name} ({e}): drop one OBJ file, not a folder"
            )),
        });
    });
}
