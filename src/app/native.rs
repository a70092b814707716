//! The desktop's launch: the lab in a native window (eframe on winit), the window's
//! options, and what to say when no window opens.

use std::sync::{Arc, Mutex};

use super::automation::Automation;
use super::{GeolabApp, GuiOptions, validate_options};

/// Whether a display server is reachable (X11 or Wayland).
fn has_display() -> bool {
    if cfg!(any(target_os = "windows", target_os = "macos")) {
        return true;
    }
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// The window's options: wgpu (the viewport draws with it; its own depth and samples,
/// none in egui's pass), `title`, the inner size in points (1280 × 800 by default), and
/// whether its place and size are kept for the next start.
fn native_options(title: &str, size: Option<[f32; 2]>, persist: bool) -> eframe::NativeOptions {
    eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        depth_buffer: 0,
        multisampling: 1,
        persist_window: persist,
        viewport: egui::ViewportBuilder::default()
            .with_title(title)
            .with_inner_size(size.unwrap_or([1280.0, 800.0]))
            .with_drag_and_drop(true),
        ..Default::default()
    }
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
    let persist = options.screenshot.is_none() && options.frame_stats.is_none();
    let native = native_options("geolab", options.window_size, persist);
    let exit_code = Arc::new(Mutex::new(0));
    let shared = Arc::clone(&exit_code);
    open_window(native, options, move |app| {
        app.automation.exit_code = shared
    })?;
    let code = exit_code.lock().map_or(1, |c| *c);
    Ok(code)
}

/// Opens the window on `options`' lesson and times `runs` whole runs of it there, as a
/// student would wait for them (the window drawing while the run goes on): each run's
/// wall-clock seconds, for `geolab bench gui`.
pub fn time_runs(options: GuiOptions, runs: usize) -> anyhow::Result<Vec<f64>> {
    anyhow::ensure!(
        has_display(),
        "no display: timing runs in the window needs X11 or Wayland (for example `Xvfb :99 &` and DISPLAY=:99)"
    );
    validate_options(&options)?;
    let options = GuiOptions {
        ignore_storage: true,
        screenshot: None,
        frame_stats: None,
        ..options
    };
    let native = native_options("geolab bench gui", options.window_size, false);
    let times = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&times);
    open_window(native, options, move |app| {
        app.automation = Automation::timing_runs(runs, sink);
    })?;
    let times = times.lock().map(|t| t.clone()).unwrap_or_default();
    anyhow::ensure!(
        times.len() == runs.max(1),
        "the window closed after {} of {} runs (a run failed, or the window was closed)",
        times.len(),
        runs.max(1)
    );
    Ok(times)
}

/// Runs the lab in a window with `native`'s options until it closes, `configure`
/// setting up the app once it is built.
fn open_window(
    native: eframe::NativeOptions,
    options: GuiOptions,
    configure: impl FnOnce(&mut GeolabApp) + 'static,
) -> anyhow::Result<()> {
    eframe::run_native(
        "geolab",
        native,
        Box::new(move |cc| {
            let mut app = GeolabApp::new(cc, options).map_err(|e| e.to_string())?;
            configure(&mut app);
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| window_error(&e.to_string()))
}

/// What to tell a user whose window did not open: the display it tried, what the
/// system said (without the source paths winit puts in its messages), and what to do.
pub(super) fn window_error(message: &str) -> anyhow::Error {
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
