//! The Sweep view, for the current lesson: the lesson's own sweep presets (one
//! click each), or one or two parameters over a range; run in the background on every
//! core but one (the window keeps one for itself) through the same sweep engine as
//! `geolab sweep`; the rows plotted as they arrive — a metric against the parameter
//! (failed runs as red crosses) or, over two, a heat map with the lesson's overlays
//! (a3's stability curves) and failed cells crossed out. A click on a point or a cell
//! loads that run's parameters into the lesson and runs it. Save writes the CSV and the
//! sweep's report page, as `geolab sweep --out` does.

use crate::platform::Instant;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use egui::{Color32, RichText};
use egui_plot::{Line, MarkerShape, Plot, PlotPoints, Points, Polygon};

use crate::lessons::{Inputs, Lesson, ParamKind, format};
use crate::report::plot::ColourScale;
use crate::report::sweep::{
    Axis, RunStatus, SweepPlan, SweepResult, SweepRow, SweepSteps, Workers, run_sweep,
    workers_beside_window,
};
use crate::report::{SweepWriter, colormap, page, sweep_command};

use super::jobs::JobSlot;
use super::{ERROR_COLOR, GeolabApp};

/// One axis as the student types it: a parameter and a range.
#[derive(Debug, Clone)]
struct AxisEdit {
    key: String,
    start: String,
    stop: String,
    count: String,
    log: bool,
}

impl AxisEdit {
    /// The parameter's whole range in 5 values (its slider's ends).
    fn of(lesson: &dyn Lesson, key: &str) -> Self {
        let (start, stop, log) = match lesson
            .params()
            .iter()
            .find(|s| s.id == key)
            .map(|s| &s.kind)
        {
            Some(ParamKind::Float { min, max, log, .. }) => (
                crate::report::format_number(*min),
                crate::report::format_number(*max),
                *log,
            ),
            Some(ParamKind::Int { min, max, .. }) => (min.to_string(), max.to_string(), false),
            _ => ("0".to_owned(), "1".to_owned(), false),
        };
        Self {
            key: key.to_owned(),
            start,
            stop,
            count: "5".to_owned(),
            log,
        }
    }

    fn spec(&self) -> String {
        let log = if self.log { "log:" } else { "" };
        format!(
            "{}={log}{}:{}:{}",
            self.key,
            self.start.trim(),
            self.stop.trim(),
            self.count.trim()
        )
    }
}

/// A sweep that ran (or runs): its lesson, plan, mesh and what the plot needs.
struct SweepRun {
    lesson: Arc<dyn Lesson>,
    plan: Arc<SweepPlan>,
    inputs: Inputs,
    title: String,
    metrics: Vec<String>,
    colors: Option<(f64, f64)>,
    overlays: Vec<(String, Vec<[f64; 2]>)>,
    started: Instant,
    estimate: Option<f64>,
    result: Option<SweepResult>,
}

/// The Sweep view's state.
pub struct SweepPanel {
    /// Whether the window is open.
    pub open: bool,
    lesson_id: &'static str,
    axes: Vec<AxisEdit>,
    two: bool,
    metric: String,
    /// The heat map's colour span as typed (`0.5:1.5`), empty for the values' own.
    colors: String,
    /// The heat map's image and the key of what it shows.
    texture: Option<(u64, egui::TextureHandle)>,
    job: JobSlot<SweepResult>,
    live: Arc<Mutex<Vec<SweepRow>>>,
    run: Option<SweepRun>,
    message: Option<Result<String, String>>,
}

impl Default for SweepPanel {
    fn default() -> Self {
        Self {
            open: false,
            lesson_id: "",
            axes: Vec::new(),
            two: false,
            metric: String::new(),
            colors: String::new(),
            texture: None,
            job: JobSlot::new("sweep"),
            live: Arc::default(),
            run: None,
            message: None,
        }
    }
}

/// The numeric parameters of a lesson (the ones a range can sweep).
fn numeric_params(lesson: &dyn Lesson) -> Vec<&'static str> {
    lesson
        .params()
        .iter()
        .filter(|s| {
            matches!(s.kind, ParamKind::Float { .. } | ParamKind::Int { .. }) && !s.display_only
        })
        .map(|s| s.id)
        .collect()
}

impl SweepPanel {
    /// Whether a sweep is running.
    /// Whether a sweep was started (running or finished) in this view.
    pub fn has_run(&self) -> bool {
        self.run.is_some()
    }

    pub fn is_running(&self) -> bool {
        self.job.is_running()
    }

    /// The rows so far (running) or of the finished sweep.
    fn rows(&self) -> Vec<SweepRow> {
        match self.run.as_ref().and_then(|r| r.result.as_ref()) {
            Some(result) => result.rows.clone(),
            None => self.live.lock().map(|r| r.clone()).unwrap_or_default(),
        }
    }

    /// Takes a finished sweep from its job.
    fn poll(&mut self) {
        if let Some(done) = self.job.poll() {
            match (done, self.run.as_mut()) {
                (Ok(result), Some(run)) => {
                    self.message = Some(Ok(format!(
                        "{} of {} finished, {} failed, in {}{}",
                        format::count_of(result.rows.len(), "run"),
                        format::count(run.plan.runs.len() as f64),
                        format::count(result.failed() as f64),
                        format::seconds(result.secs),
                        if result.cancelled {
                            " (cancelled: the finished rows are kept)"
                        } else {
                            ""
                        }
                    )));
                    run.result = Some(result);
                }
                (Err(e), _) => self.message = Some(Err(e.to_string())),
                (Ok(_), None) => {}
            }
        }
    }
}

impl GeolabApp {
    /// The Sweep view (when open), docked at the right of the 3D view's area: the
    /// view shrinks beside it instead of being drawn over. On a software renderer a
    /// window over the 3D view cost half the idle frame time again (103 ms a frame
    /// against 65 ms idle, lavapipe, a3 on the armadillo); docked, the view draws fewer
    /// pixels and nothing is composited over it.
    ///
    /// Returns the panel's left edge (the x the 3D view must end at), or `None` when
    /// the view is closed.
    pub(super) fn sweep_dock(&mut self, ui: &mut egui::Ui) -> Option<f32> {
        self.sweep.poll();
        if !self.sweep.open {
            return None;
        }
        let width = ui.available_width();
        // No fill of its own: the central area's is under it already (on a software
        // renderer every layer of pixels counts).
        let frame = egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT);
        let panel = egui::Panel::right("sweep")
            .frame(frame)
            .resizable(true)
            .default_size((width * 0.5).max(320.0))
            // Capped: content wider than this scrolls; the 3D view keeps two fifths.
            .size_range(320.0..=(width * 0.6).max(320.0))
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.heading("Sweep");
                    ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                        if ui
                            .button("Close")
                            .on_hover_text(
                                "hide the sweep (a running sweep goes on; Sweep… shows it again)",
                            )
                            .clicked()
                        {
                            self.sweep.open = false;
                        }
                    });
                });
                // Both ways: content wider than the panel scrolls instead of widening
                // it over the 3D view.
                egui::ScrollArea::both()
                    .id_salt("sweep scroll")
                    .auto_shrink([false, false])
                    .show(ui, |ui| self.sweep_ui(ui));
            });
        if self.sweep.is_running() {
            ui.ctx().request_repaint_after(super::REPAINT_WHILE_RUNNING);
        }
        Some(panel.response.rect.min.x)
    }

    fn sweep_ui(&mut self, ui: &mut egui::Ui) {
        let lesson = Arc::clone(self.book.lesson());
        if self.sweep.lesson_id != lesson.id() {
            // A new lesson: its first numeric parameters, its whole ranges.
            let numeric = numeric_params(lesson.as_ref());
            self.sweep.lesson_id = lesson.id();
            self.sweep.axes = numeric
                .iter()
                .take(2)
                .map(|k| AxisEdit::of(lesson.as_ref(), k))
                .collect();
            self.sweep.two = false;
        }
        ui.label(format!(
            "{} — {} on {}",
            lesson.id(),
            lesson.title(),
            self.inputs
                .as_ref()
                .map_or("no mesh yet", |i| i.mesh_name.as_str())
        ));
        let presets = lesson.text().sweeps;
        if !presets.is_empty() {
            ui.horizontal_wrapped(|ui| {
                ui.label("the lesson's sweeps:");
                let running = self.sweep.is_running();
                for p in &presets {
                    let hover = format!(
                        "{} ({}), from the lesson's defaults, on the mesh on screen",
                        p.vary.join(" × "),
                        p.set.join(" ")
                    );
                    let button = ui.add_enabled(!running, egui::Button::new(&p.name));
                    if button.on_hover_text(hover).clicked()
                        && let Err(e) = self.start_sweep_preset(ui.ctx(), &p.name)
                    {
                        self.sweep.message = Some(Err(e));
                    }
                }
            });
        }
        ui.separator();
        let numeric = numeric_params(lesson.as_ref());
        if numeric.is_empty() {
            ui.label("This lesson has no numeric parameter to sweep by range; its presets above sweep its choices.");
        } else {
            let rows = if self.sweep.two { 2 } else { 1 };
            for (i, axis) in self.sweep.axes.iter_mut().enumerate().take(rows) {
                ui.horizontal_wrapped(|ui| {
                    let vary = ui.label(if i == 0 { "vary" } else { "and" });
                    egui::ComboBox::from_id_salt(("sweep axis", i))
                        .selected_text(axis.key.clone())
                        .show_ui(ui, |ui| {
                            for k in &numeric {
                                if ui.selectable_label(axis.key == *k, *k).clicked() {
                                    *axis = AxisEdit::of(lesson.as_ref(), k);
                                }
                            }
                        })
                        .response
                        .labelled_by(vary.id);
                    let from = ui.label("from");
                    ui.add(egui::TextEdit::singleline(&mut axis.start).desired_width(70.0))
                        .labelled_by(from.id);
                    let to = ui.label("to");
                    ui.add(egui::TextEdit::singleline(&mut axis.stop).desired_width(70.0))
                        .labelled_by(to.id);
                    let count = ui.label("in");
                    ui.add(egui::TextEdit::singleline(&mut axis.count).desired_width(36.0))
                        .labelled_by(count.id);
                    ui.label("values");
                    ui.checkbox(&mut axis.log, "log");
                });
            }
            ui.horizontal(|ui| {
                if numeric.len() > 1 {
                    ui.checkbox(&mut self.sweep.two, "two parameters (a heat map)");
                }
                let running = self.sweep.is_running();
                if ui
                    .add_enabled(!running, egui::Button::new("Run sweep"))
                    .clicked()
                {
                    let specs: Vec<String> = self
                        .sweep
                        .axes
                        .iter()
                        .take(rows)
                        .map(AxisEdit::spec)
                        .collect();
                    let metric = if self.sweep.metric.is_empty() {
                        Vec::new()
                    } else {
                        vec![self.sweep.metric.clone()]
                    };
                    let base = self.book.params[self.book.current].clone();
                    self.start_sweep(ui.ctx(), base, &specs, &[], 0, &metric, "sweep");
                }
            });
        }
        self.sweep_progress_ui(ui);
        self.sweep_plot_ui(ui);
    }

    /// Starts the `--sweep` preset once the mesh is loaded (an unknown name is the
    /// window's error, and the launch goes on).
    pub(super) fn launch_sweep(&mut self, ctx: &egui::Context) {
        if self.meshes.is_loading() {
            return;
        }
        let Some(name) = self.sweep_at_launch.take() else {
            return;
        };
        self.sweep.open = true;
        if self.inputs.is_none() {
            // The mesh did not load (its error is on screen): no sweep, no wait.
            self.sweep.message = Some(Err(format!(
                "the sweep preset {name} did not start: no mesh is loaded"
            )));
            return;
        }
        if let Err(e) = self.start_sweep_preset(ctx, &name) {
            self.sweep.message = Some(Err(e));
        }
    }

    /// Plans and starts a sweep of the current lesson on the mesh on screen: `base`
    /// (the lesson's current parameters for a range, its defaults for a preset) under
    /// `set`, over the axes `vary`.
    #[expect(
        clippy::too_many_arguments,
        reason = "a sweep's parts, each named at its two calls"
    )]
    fn start_sweep(
        &mut self,
        ctx: &egui::Context,
        mut base: crate::lessons::Params,
        vary: &[String],
        set: &[String],
        repeats: usize,
        metrics: &[String],
        title: &str,
    ) {
        let lesson = Arc::clone(self.book.lesson());
        let Some(inputs) = self.inputs.clone() else {
            self.sweep.message = Some(Err("no mesh is loaded yet".into()));
            return;
        };
        let planned = (|| -> Result<SweepPlan, String> {
            for pair in set {
                base.set_pair(lesson.id(), lesson.params(), pair)
                    .map_err(|e| e.to_string())?;
            }
            let axes = vary
                .iter()
                .map(|v| Axis::parse(v))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| e.to_string())?;
            SweepPlan::new(lesson.as_ref(), &base, axes, repeats).map_err(|e| e.to_string())
        })();
        let plan = match planned {
            Ok(plan) => Arc::new(plan),
            Err(e) => {
                self.sweep.message = Some(Err(e));
                return;
            }
        };
        let workers = Workers {
            count: plan.workers(workers_beside_window()),
            background: true,
        };
        // The page's runs are slower, and share its thread with its frames.
        let estimate = plan
            .estimated_secs(lesson.as_ref(), &inputs, workers.count)
            .map(super::secs_here);
        let overlays = match plan.axes.as_slice() {
            [x, y] => lesson.sweep_overlays(&inputs, &plan.base, &x.key, &y.key),
            _ => Vec::new(),
        };
        if let Some(m) = metrics.first() {
            self.sweep.metric = m.clone();
        }
        self.sweep.live = Arc::default();
        self.sweep.texture = None;
        let (live, job_lesson, job_inputs, job_plan) = (
            Arc::clone(&self.sweep.live),
            Arc::clone(&lesson),
            inputs.clone(),
            Arc::clone(&plan),
        );
        let repaint = ctx.clone();
        let push = move |row: &SweepRow| {
            if let Ok(mut rows) = live.lock() {
                rows.push(row.clone());
            }
        };
        let started = if crate::platform::THREADS {
            self.sweep.job.start(
                move || repaint.request_repaint(),
                move |progress| {
                    run_sweep(
                        job_lesson.as_ref(),
                        &job_inputs,
                        &job_plan,
                        workers,
                        progress,
                        push,
                    )
                },
            )
        } else {
            // The web page's one thread: a grid point at a time, the page drawing the
            // rows as they come between them (and Cancel taking effect there).
            let mut steps = SweepSteps::default();
            self.sweep.job.start_steps(
                move || repaint.request_repaint(),
                move |progress| {
                    steps.step(job_lesson.as_ref(), &job_inputs, &job_plan, progress, &push)
                },
            )
        };
        if let Err(e) = started {
            self.sweep.message = Some(Err(format!("cannot start the sweep: {e}")));
            return;
        }
        self.sweep.message = None;
        self.sweep.run = Some(SweepRun {
            lesson,
            plan,
            inputs,
            title: title.to_owned(),
            metrics: metrics.to_vec(),
            colors: None,
            overlays,
            started: Instant::now(),
            estimate,
            result: None,
        });
    }

    fn sweep_progress_ui(&mut self, ui: &mut egui::Ui) {
        let Some(run) = &self.sweep.run else {
            return;
        };
        let (total, estimate, started) = (run.plan.runs.len(), run.estimate, run.started);
        if self.sweep.is_running() {
            let done = self.sweep.live.lock().map_or(0, |r| r.len());
            ui.horizontal(|ui| {
                ui.add(
                    egui::ProgressBar::new(done as f32 / total.max(1) as f32)
                        .desired_width(220.0)
                        .text(format!("{done} of {total} runs")),
                );
                let about = estimate.map_or_else(String::new, |e| {
                    format!(" of about {}", format::seconds_rounded(e.max(1.0)))
                });
                ui.label(format!(
                    "{}{about}",
                    format::seconds_rounded(started.elapsed().as_secs_f64())
                ));
                if ui
                    .button("Cancel")
                    .on_hover_text("stop the sweep; the finished rows are kept")
                    .clicked()
                {
                    self.sweep.job.cancel();
                    let rows = self
                        .sweep
                        .live
                        .lock()
                        .map(|r| r.clone())
                        .unwrap_or_default();
                    let kept = SweepResult {
                        rows,
                        cancelled: true,
                        secs: started.elapsed().as_secs_f64(),
                    };
                    self.sweep.message = Some(Ok(format!(
                        "cancelled: {} of {total} kept",
                        format::count_of(kept.rows.len(), "finished run")
                    )));
                    if let Some(run) = self.sweep.run.as_mut() {
                        run.result = Some(kept);
                    }
                }
            });
        }
        match &self.sweep.message {
            Some(Ok(m)) => {
                ui.label(m);
            }
            Some(Err(e)) => {
                ui.label(RichText::new(e).color(ERROR_COLOR));
            }
            None => {}
        }
    }

    fn sweep_plot_ui(&mut self, ui: &mut egui::Ui) {
        let rows = self.sweep.rows();
        let Some(run) = &self.sweep.run else {
            return;
        };
        // The metrics the rows have; the chosen one, else the first.
        let mut names: Vec<&'static str> = Vec::new();
        for r in &rows {
            for m in &r.metrics {
                if !names.contains(&m.name) {
                    names.push(m.name);
                }
            }
            for t in &r.timings {
                if !names.contains(&t.name) {
                    names.push(t.name);
                }
            }
        }
        if names.is_empty() {
            if !rows.is_empty() {
                ui.label("every run so far failed: nothing to plot (the failures are in the CSV)");
            }
            return;
        }
        if !names.iter().any(|n| *n == self.sweep.metric) {
            self.sweep.metric = names[0].to_owned();
        }
        let mut metric = self.sweep.metric.clone();
        let mut save = false;
        ui.horizontal(|ui| {
            let plot = ui.label("plot");
            egui::ComboBox::from_id_salt("sweep metric")
                .selected_text(metric.clone())
                .show_ui(ui, |ui| {
                    for n in &names {
                        ui.selectable_value(&mut metric, (*n).to_owned(), *n);
                    }
                })
                .response
                .labelled_by(plot.id);
            if run.plan.axes.len() == 2 {
                let colours = ui.label("colours");
                ui.add(egui::TextEdit::singleline(&mut self.sweep.colors).desired_width(70.0).hint_text("auto"))
                    .labelled_by(colours.id)
                    .on_hover_text("LO:HI, the values the colours span (beyond: the end colours); empty: the values' own range");
            }
            let saveable = run.result.is_some();
            save = ui.add_enabled(saveable, egui::Button::new("Save CSV and report")).clicked();
        });
        let colors = match self.sweep.colors.trim() {
            "" => None,
            text => match page::parse_colors(text) {
                Ok(c) => Some(c),
                Err(e) => {
                    ui.label(RichText::new(e).color(ERROR_COLOR));
                    None
                }
            },
        };
        let clicked = match run.plan.axes.len() {
            1 => line_plot(ui, run, &rows, &metric),
            2 => heat_plot(ui, run, &rows, &metric, colors, &mut self.sweep.texture),
            _ => None,
        };
        ui.label(RichText::new("click a point or a cell to load that run into the lesson").weak());
        self.sweep.metric = metric;
        if save {
            self.sweep.message = Some(self.save_sweep());
        }
        if let Some(index) = clicked {
            self.load_sweep_run(ui.ctx(), index);
        }
    }

    /// Opens the Sweep view and starts the current lesson's sweep preset `name` on
    /// the mesh on screen, as its button does; an unknown name is an error naming the
    /// presets.
    pub fn start_sweep_preset(&mut self, ctx: &egui::Context, name: &str) -> Result<(), String> {
        self.sweep.open = true;
        let lesson = Arc::clone(self.book.lesson());
        let presets = lesson.text().sweeps;
        let Some(p) = presets.iter().find(|p| p.name == name) else {
            let names: Vec<&str> = presets.iter().map(|p| p.name.as_str()).collect();
            return Err(format!(
                "lesson {} has no sweep preset `{name}`; its presets are {}",
                lesson.id(),
                if names.is_empty() {
                    "none".to_owned()
                } else {
                    names.join(", ")
                }
            ));
        };
        self.sweep.colors = p.colors.clone().unwrap_or_default();
        self.start_sweep(
            ctx,
            crate::lessons::Params::defaults(lesson.params()),
            &p.vary,
            &p.set,
            p.repeats,
            &p.plot,
            &format!("preset {}", p.name),
        );
        match &self.sweep.message {
            Some(Err(e)) => Err(e.clone()),
            _ => Ok(()),
        }
    }

    /// Opens the Sweep view (the Sweep… button).
    pub fn open_sweep(&mut self) {
        self.sweep.open = true;
    }

    /// The rows of the sweep in the window: so far while it runs, else all.
    pub fn sweep_rows(&self) -> Vec<SweepRow> {
        self.sweep.rows()
    }

    /// Whether the Sweep view's sweep is running.
    pub fn is_sweeping(&self) -> bool {
        self.sweep.is_running()
    }

    /// The Sweep view's last message: a finished sweep's summary, a loaded run, or an
    /// error.
    pub fn sweep_message(&self) -> Option<&Result<String, String>> {
        self.sweep.message.as_ref()
    }

    /// Loads run `index` of the shown sweep into the lesson (its parameters) and runs
    /// it: what a click on its point or cell does.
    pub fn load_sweep_run(&mut self, ctx: &egui::Context, index: usize) {
        let Some(run) = &self.sweep.run else { return };
        if run.lesson.id() != self.book.lesson().id() {
            self.sweep.message = Some(Err(format!(
                "this sweep is of lesson {}: open it to load its runs",
                run.lesson.id()
            )));
            return;
        }
        let Some(params) = run.plan.runs.get(index).cloned() else {
            return;
        };
        let at: Vec<String> = run
            .plan
            .axes
            .iter()
            .map(|a| {
                format!(
                    "{} = {}",
                    a.key,
                    params
                        .get(&a.key)
                        .map(ToString::to_string)
                        .unwrap_or_default()
                )
            })
            .collect();
        let i = self.book.current;
        self.book.params[i] = params;
        self.params_changed(ctx, false);
        self.start_run(ctx, 1);
        self.sweep.message = Some(Ok(format!(
            "loaded run {} ({}) into the lesson",
            index + 1,
            at.join(", ")
        )));
    }

    /// Writes the sweep's CSV and report page into a new folder under the export
    /// folder. In the web page a save that fails leaves nothing behind to be handed
    /// over later.
    fn save_sweep(&self) -> Result<String, String> {
        let saved = self.write_sweep();
        if saved.is_err() {
            let _ = crate::take_written(&self.exporter.folder());
        }
        saved
    }

    fn write_sweep(&self) -> Result<String, String> {
        let run = self.sweep.run.as_ref().ok_or("no sweep to save")?;
        let result = run.result.as_ref().ok_or("the sweep is still running")?;
        let dir = super::export::new_export_dir(
            &self.exporter.folder(),
            &format!("{}-sweep", run.lesson.id()),
        );
        crate::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let csv = dir.join("sweep.csv");
        let mut writer = SweepWriter::create(&csv, &run.inputs).map_err(|e| e.to_string())?;
        for row in &result.rows {
            writer.push(row).map_err(|e| e.to_string())?;
        }
        writer.finish().map_err(|e| e.to_string())?;
        // The metric on screen first, then the sweep's own.
        let mut metrics = vec![self.sweep.metric.clone()];
        metrics.extend(
            run.metrics
                .iter()
                .filter(|m| **m != self.sweep.metric)
                .cloned(),
        );
        let colors = page::parse_colors(self.sweep.colors.trim())
            .ok()
            .or(run.colors);
        let command = sweep_command(
            run.lesson.as_ref(),
            &run.inputs.mesh_name,
            &run.plan,
            &metrics,
            colors,
            &PathBuf::from("sweep.csv"),
        );
        let page = page::sweep_page(
            run.lesson.as_ref(),
            &run.inputs,
            &run.plan,
            result,
            &metrics,
            colors,
            "sweep.csv",
            &run.title,
            &command,
        );
        page::write_page(&dir, "report", &page).map_err(|e| e.to_string())?;
        if let Some(handed) = super::export::hand_over(&dir) {
            return handed;
        }
        Ok(format!(
            "saved sweep.csv and report.html to {}",
            dir.display()
        ))
    }
}

/// The value of `metric` in `row` (a metric, else a timing).
fn value(row: &SweepRow, metric: &str) -> Option<f64> {
    page::sweep_value(row, metric)
}

/// The overlays' colours, the plot files' own ([`crate::report::plot::OVERLAY_RGB`]).
fn overlay_colours() -> [Color32; 4] {
    crate::report::plot::OVERLAY_RGB.map(|[r, g, b]| Color32::from_rgb(r, g, b))
}

const FAILED_COLOR: Color32 = Color32::from_rgb(220, 40, 40);

/// A metric against the one parameter; failed runs as red crosses on the x axis.
/// Returns the index of a clicked run.
fn line_plot(ui: &mut egui::Ui, run: &SweepRun, rows: &[SweepRow], metric: &str) -> Option<usize> {
    let (xs, words) = run.plan.axes[0].positions();
    let points: Vec<[f64; 2]> = rows
        .iter()
        .filter_map(|r| Some([xs[r.index], value(r, metric)?]))
        .collect();
    let low = points.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let failed: Vec<[f64; 2]> = rows
        .iter()
        .filter(|r| r.status != RunStatus::Ok)
        .map(|r| [xs[r.index], if low.is_finite() { low } else { 0.0 }])
        .collect();
    let key = run.plan.axes[0].key.clone();
    let response = Plot::new(("sweep line", run.plan.runs.len()))
        .height(320.0)
        .x_axis_label(key)
        .y_axis_label(metric.to_owned())
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .x_grid_spacer(|input| {
            super::panels::grid_marks(input, false, super::panels::X_LABEL_POINTS)
        })
        .y_grid_spacer(|input| {
            super::panels::grid_marks(input, false, super::panels::Y_LABEL_POINTS)
        })
        .x_axis_formatter(move |mark, _| match &words {
            Some(w) => w
                .get(mark.value.round() as usize)
                .cloned()
                .unwrap_or_default(),
            None => crate::lessons::axis::linear_label(mark.value, mark.step_size),
        })
        .y_axis_formatter(|mark, _| crate::lessons::axis::linear_label(mark.value, mark.step_size))
        .legend(egui_plot::Legend::default())
        .show(ui, |plot| {
            plot.line(Line::new(metric.to_owned(), PlotPoints::from(points.clone())).width(2.0));
            plot.points(
                Points::new(metric.to_owned(), PlotPoints::from(points.clone())).radius(3.0),
            );
            if !failed.is_empty() {
                plot.points(
                    Points::new(
                        format!("failed run ({})", failed.len()),
                        PlotPoints::from(failed.clone()),
                    )
                    .shape(MarkerShape::Cross)
                    .radius(6.0)
                    .color(FAILED_COLOR),
                );
            }
        });
    let at = response
        .response
        .clicked()
        .then(|| response.response.interact_pointer_pos())
        .flatten()?;
    let x = response.transform.value_from_position(at).x;
    rows.iter()
        .min_by(|a, b| (xs[a.index] - x).abs().total_cmp(&(xs[b.index] - x).abs()))
        .map(|r| r.index)
}

/// A heat map of a metric over the two parameters, with a colour bar, failed cells
/// crossed out and the lesson's overlays. Returns the index of a clicked cell.
fn heat_plot(
    ui: &mut egui::Ui,
    run: &SweepRun,
    rows: &[SweepRow],
    metric: &str,
    colors: Option<(f64, f64)>,
    texture: &mut Option<(u64, egui::TextureHandle)>,
) -> Option<usize> {
    let (xs, x_words) = run.plan.axes[0].positions();
    let (ys, y_words) = run.plan.axes[1].positions();
    let ny = ys.len();
    let edges = |v: &[f64]| crate::report::plot::cell_edges(v, false);
    let (xe, ye) = (edges(&xs), edges(&ys));
    let values: Vec<Option<f64>> = rows.iter().map(|r| value(r, metric)).collect();
    let scale = ColourScale::within(&values, colors);
    let colour = |v: f64| {
        let [r, g, b] = colormap::viridis(scale.fraction(v) as f32);
        Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
    };
    let image = heat_image(
        ui.ctx(),
        texture,
        &xe,
        &ye,
        rows,
        &|r: &SweepRow| match (r.status == RunStatus::Ok, value(r, metric)) {
            (true, Some(v)) => colour(v),
            _ => Color32::from_gray(225),
        },
        (metric, colors),
    );
    let (x_key, y_key) = (run.plan.axes[0].key.clone(), run.plan.axes[1].key.clone());
    // The map's extent, whichever way its values run.
    let span = |e: &[f64]| {
        let (a, b) = (
            e.first().copied().unwrap_or(0.0),
            e.last().copied().unwrap_or(1.0),
        );
        (a.min(b), a.max(b))
    };
    let ((lo, hi), (ylo, yhi)) = (span(&xe), span(&ye));
    let mut clicked = None;
    ui.horizontal(|ui| {
        let width = (ui.available_width() - 90.0).max(200.0);
        let response = Plot::new(("sweep heat", run.plan.runs.len()))
            .width(width)
            .height(360.0)
            .x_axis_label(x_key)
            .y_axis_label(y_key)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .include_x(lo)
            .include_x(hi)
            .include_y(ylo)
            .include_y(yhi)
            .x_grid_spacer(|input| {
                super::panels::grid_marks(input, false, super::panels::X_LABEL_POINTS)
            })
            .y_grid_spacer(|input| {
                super::panels::grid_marks(input, false, super::panels::Y_LABEL_POINTS)
            })
            .x_axis_formatter(move |mark, _| match &x_words {
                Some(w) if (mark.value - mark.value.round()).abs() < 1e-9 => w
                    .get(mark.value.round() as usize)
                    .cloned()
                    .unwrap_or_default(),
                Some(_) => String::new(),
                None => crate::lessons::axis::linear_label(mark.value, mark.step_size),
            })
            .y_axis_formatter(move |mark, _| match &y_words {
                Some(w) if (mark.value - mark.value.round()).abs() < 1e-9 => w
                    .get(mark.value.round() as usize)
                    .cloned()
                    .unwrap_or_default(),
                Some(_) => String::new(),
                None => crate::lessons::axis::linear_label(mark.value, mark.step_size),
            })
            .show(ui, |plot| {
                // Evenly spaced cells are one image (a texel per cell, drawn once a
                // frame at no cost); uneven ones (log-spaced values) a polygon each.
                if let Some(image) = &image {
                    plot.image(image.clone());
                }
                for r in rows.iter().filter(|_| image.is_none()) {
                    let (ix, iy) = (r.index / ny, r.index % ny);
                    let cell = vec![
                        [xe[ix], ye[iy]],
                        [xe[ix + 1], ye[iy]],
                        [xe[ix + 1], ye[iy + 1]],
                        [xe[ix], ye[iy + 1]],
                    ];
                    let fill = match (r.status == RunStatus::Ok, value(r, metric)) {
                        (true, Some(v)) => colour(v),
                        _ => Color32::from_gray(225),
                    };
                    plot.polygon(
                        Polygon::new("", PlotPoints::from(cell))
                            .fill_color(fill)
                            .stroke(egui::Stroke::NONE),
                    );
                }
                let failed: Vec<[f64; 2]> = rows
                    .iter()
                    .filter(|r| r.status != RunStatus::Ok)
                    .map(|r| [xs[r.index / ny], ys[r.index % ny]])
                    .collect();
                // (In the image the crosses are texels.)
                if !failed.is_empty() && image.is_none() {
                    plot.points(
                        Points::new(
                            format!("failed run ({})", failed.len()),
                            PlotPoints::from(failed),
                        )
                        .shape(MarkerShape::Cross)
                        .radius(5.0)
                        .color(FAILED_COLOR),
                    );
                }
                let overlay_colours = overlay_colours();
                for (k, (name, points)) in run.overlays.iter().enumerate() {
                    let inside: Vec<[f64; 2]> = points
                        .iter()
                        .copied()
                        .filter(|p| p[0] >= lo && p[0] <= hi && p[1] >= ylo && p[1] <= yhi)
                        .collect();
                    if inside.len() > 1 {
                        plot.line(
                            Line::new(name.clone(), PlotPoints::from(inside))
                                .width(2.5)
                                .color(overlay_colours[k % overlay_colours.len()]),
                        );
                    }
                }
            });
        // The colour bar: viridis from the smallest value to the largest.
        colour_bar(ui, &scale, metric);
        if let Some(at) = response
            .response
            .clicked()
            .then(|| response.response.interact_pointer_pos())
            .flatten()
        {
            let p = response.transform.value_from_position(at);
            clicked = cell_at(&xe, &ye, [p.x, p.y]);
        }
        if let Some(pos) = response.response.hover_pos() {
            let p = response.transform.value_from_position(pos);
            if let Some(index) = cell_at(&xe, &ye, [p.x, p.y])
                && let Some(r) = rows.iter().find(|r| r.index == index)
            {
                let text = match &r.status {
                    RunStatus::Ok => format!(
                        "{metric} = {}",
                        value(r, metric).map_or("—".to_owned(), format::number)
                    ),
                    RunStatus::Failed(m) => format!("failed: {m}"),
                };
                response.response.on_hover_text_at_pointer(text);
            }
        }
    });
    // The legend below the map, never over it.
    let overlay_colours = overlay_colours();
    for (k, (name, points)) in run.overlays.iter().enumerate() {
        if points
            .iter()
            .any(|p| p[0] >= lo && p[0] <= hi && p[1] >= ylo && p[1] <= yhi)
        {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new("━━")
                        .color(overlay_colours[k % overlay_colours.len()])
                        .strong(),
                );
                ui.label(name);
            });
        }
    }
    let failed = rows.iter().filter(|r| r.status != RunStatus::Ok).count();
    if failed > 0 {
        ui.horizontal(|ui| {
            ui.label(RichText::new(" ✕ ").color(FAILED_COLOR).strong());
            ui.label(format!("failed run ({failed}): hover a cell for why"));
        });
    }
    clicked
}

/// Whether `edges` are evenly spaced (each gap within 0.1 % of the first).
fn even(edges: &[f64]) -> bool {
    let gap = edges
        .get(1)
        .zip(edges.first())
        .map(|(b, a)| b - a)
        .unwrap_or(0.0);
    gap != 0.0
        && edges
            .windows(2)
            .all(|w| ((w[1] - w[0]) - gap).abs() <= 1e-3 * gap.abs())
}

/// The heat map as one image over the cells' extent, when the cells are evenly spaced
/// (else None: polygons draw it). Each cell is a square of texels, and a failed cell
/// carries its cross in them: drawn as plot markers, 70 crosses cost a software
/// renderer (lavapipe) 11 ms a frame, in the texture nothing. The texture is made again
/// only when what it shows changes (`key`: the rows so far, the metric, the colours).
fn heat_image(
    ctx: &egui::Context,
    texture: &mut Option<(u64, egui::TextureHandle)>,
    xe: &[f64],
    ye: &[f64],
    rows: &[SweepRow],
    colour_of: &dyn Fn(&SweepRow) -> Color32,
    key: (&str, Option<(f64, f64)>),
) -> Option<egui_plot::PlotImage> {
    use std::hash::{Hash, Hasher};
    if !(even(xe) && even(ye)) || rows.is_empty() {
        return None;
    }
    let (nx, ny) = (xe.len() - 1, ye.len() - 1);
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    (rows.len(), nx, ny, key.0).hash(&mut hasher);
    key.1
        .map(|(a, b)| (a.to_bits(), b.to_bits()))
        .hash(&mut hasher);
    xe.iter()
        .chain(ye)
        .for_each(|v| v.to_bits().hash(&mut hasher));
    let hash = hasher.finish();
    if texture.as_ref().is_none_or(|(k, _)| *k != hash) {
        // About 400 texels across the map, at most 24 a cell, at least 1.
        let side = (400 / nx.max(ny).max(1)).clamp(1, 24);
        let (w, h) = (nx * side, ny * side);
        let mut image = egui::ColorImage::filled([w, h], Color32::TRANSPARENT);
        // Image rows go down; plot y goes up (or down, for decreasing edges).
        let up = ye[ny] > ye[0];
        let right = xe[nx] > xe[0];
        for r in rows {
            let (ix, iy) = (r.index / ny, r.index % ny);
            let (px, py) = (
                if right { ix } else { nx - 1 - ix },
                if up { ny - 1 - iy } else { iy },
            );
            let fill = colour_of(r);
            let failed = r.status != RunStatus::Ok;
            for v in 0..side {
                for u in 0..side {
                    image.pixels[(py * side + v) * w + px * side + u] =
                        if failed && on_cross(u, v, side) {
                            FAILED_COLOR
                        } else {
                            fill
                        };
                }
            }
        }
        let handle = ctx.load_texture("sweep heat map", image, egui::TextureOptions::NEAREST);
        *texture = Some((hash, handle));
    }
    let (_, handle) = texture.as_ref()?;
    let (x0, x1) = (xe[0].min(xe[nx]), xe[0].max(xe[nx]));
    let (y0, y1) = (ye[0].min(ye[ny]), ye[0].max(ye[ny]));
    Some(egui_plot::PlotImage::new(
        "",
        handle.id(),
        egui_plot::PlotPoint::new(0.5 * (x0 + x1), 0.5 * (y0 + y1)),
        egui::vec2((x1 - x0) as f32, (y1 - y0) as f32),
    ))
}

/// Whether texel (`u`, `v`) of a cell `side` texels wide lies on its cross: the two
/// diagonals of the cell's middle half, about an eighth of the cell thick (one texel
/// at least). None on cells under 4 texels (too small to draw a cross in).
fn on_cross(u: usize, v: usize, side: usize) -> bool {
    if side < 4 {
        return false;
    }
    let (lo, hi) = (side / 4, side - side / 4);
    let inside = (lo..hi).contains(&u) && (lo..hi).contains(&v);
    let thick = (side / 8).max(1) as isize;
    let (u, v) = (u as isize, v as isize);
    let last = side as isize - 1;
    inside && ((u - v).abs() < thick || (u + v - last).abs() < thick)
}

/// The run index (grid order: the second axis fastest) of the cell under `p`, with
/// cell edges `xe`, `ye` (increasing or decreasing), or None outside the map.
fn cell_at(xe: &[f64], ye: &[f64], p: [f64; 2]) -> Option<usize> {
    let find = |edges: &[f64], v: f64| {
        edges
            .windows(2)
            .position(|w| v >= w[0].min(w[1]) && v <= w[0].max(w[1]))
    };
    let (ix, iy) = (find(xe, p[0])?, find(ye, p[1])?);
    Some(ix * (ye.len().saturating_sub(1)) + iy)
}

/// A vertical colour bar with its smallest, middle and largest values.
fn colour_bar(ui: &mut egui::Ui, scale: &ColourScale, metric: &str) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(80.0, 360.0), egui::Sense::hover());
    let bar = egui::Rect::from_min_size(
        rect.min + egui::vec2(4.0, 10.0),
        egui::vec2(16.0, rect.height() - 40.0),
    );
    let painter = ui.painter();
    let steps = 48;
    for i in 0..steps {
        let t0 = i as f32 / steps as f32;
        let t1 = (i + 1) as f32 / steps as f32;
        let [r, g, b] = colormap::viridis((t0 + t1) / 2.0);
        let band = egui::Rect::from_min_max(
            egui::pos2(bar.left(), bar.bottom() - bar.height() * t1),
            egui::pos2(bar.right(), bar.bottom() - bar.height() * t0),
        );
        painter.rect_filled(
            band,
            0.0,
            Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8),
        );
    }
    let text = ui.visuals().text_color();
    let label = |v: f64| {
        let v = if scale.log { 10f64.powf(v) } else { v };
        format::number(v)
    };
    for (t, v, sign) in [
        (0.0, scale.lo, if scale.below { "≤ " } else { "" }),
        (0.5, 0.5 * (scale.lo + scale.hi), ""),
        (1.0, scale.hi, if scale.above { "≥ " } else { "" }),
    ] {
        painter.text(
            egui::pos2(bar.right() + 4.0, bar.bottom() - bar.height() * t),
            egui::Align2::LEFT_CENTER,
            format!("{sign}{}", label(v)),
            egui::FontId::proportional(11.0),
            text,
        );
    }
    painter.text(
        egui::pos2(bar.left(), bar.bottom() + 16.0),
        egui::Align2::LEFT_CENTER,
        if scale.log {
            format!("{metric} (log)")
        } else {
            metric.to_owned()
        },
        egui::FontId::proportional(11.0),
        text,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_cell_has_a_cross_and_small_cells_none() {
        let side = 16;
        let on: Vec<(usize, usize)> = (0..side)
            .flat_map(|v| (0..side).map(move |u| (u, v)))
            .filter(|&(u, v)| on_cross(u, v, side))
            .collect();
        // Both diagonals through the middle, nothing at the cell's edge.
        assert!(on.contains(&(5, 5)) && on.contains(&(10, 5)) && on.contains(&(5, 10)));
        assert!(!on.contains(&(0, 0)) && !on.contains(&(8, 4)) && !on.contains(&(15, 15)));
        assert!(
            on.iter()
                .all(|&(u, v)| (4..12).contains(&u) && (4..12).contains(&v))
        );
        assert!((0..3).all(|u| (0..3).all(|v| !on_cross(u, v, 3))));
    }

    #[test]
    fn even_edges_are_told_from_uneven() {
        assert!(even(&[0.0, 0.1, 0.2, 0.3]) && even(&[3.0, 2.0, 1.0]));
        assert!(!even(&[0.001, 0.01, 0.1]) && !even(&[1.0]));
    }

    #[test]
    fn a_point_finds_its_cell_in_grid_order() {
        // x edges for values 0.1, 0.2, 0.3; y edges for −0.5, −0.3 (decreasing order too).
        let xe = [0.05, 0.15, 0.25, 0.35];
        let ye = [-0.6, -0.4, -0.2];
        assert_eq!(cell_at(&xe, &ye, [0.1, -0.5]), Some(0));
        assert_eq!(cell_at(&xe, &ye, [0.1, -0.3]), Some(1));
        assert_eq!(cell_at(&xe, &ye, [0.3, -0.3]), Some(5));
        assert_eq!(cell_at(&xe, &ye, [0.4, -0.3]), None);
        assert_eq!(cell_at(&[0.35, 0.25, 0.15], &ye, [0.3, -0.5]), Some(0));
    }
}
