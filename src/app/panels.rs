//! The panels around the viewport, all generic over the lesson contract:
//! `lessons_ui` (left), `params_ui`, `metrics_ui`, `timings_ui`, `export_ui` (right),
//! `text_ui` and `plots_ui` (bottom), the viewport toolbar and the help overlay.

use egui::{Color32, RichText};
use egui_plot::{Corner, Legend, Line, Plot, PlotPoints, Points, VLine};

use super::{ERROR_COLOR, GeolabApp};

/// Colour of the "from the previous run" marks.
const STALE_COLOR: Color32 = Color32::from_rgb(235, 180, 70);
use crate::lessons::{ParamKind, SeriesStyle, Value, axis};

/// Whether a choice's options fit side by side in the narrowest parameter panel
/// (260 points: about 24 characters of buttons beside the labels); else a combo box.
fn fits_in_a_row(options: &[&str]) -> bool {
    options.len() <= 3 && options.iter().map(|o| o.chars().count() + 3).sum::<usize>() <= 24
}

/// "3 s of about 12 s" (the estimate rounded to what it is worth), or "3 s" without one.
pub(super) fn run_clock(elapsed: f64, estimate: Option<f64>) -> String {
    let so_far = crate::lessons::format::seconds_rounded(elapsed);
    match estimate {
        Some(e) if e >= 1.0 => format!(
            "{so_far} of about {}",
            crate::lessons::format::seconds_rounded(e)
        ),
        Some(_) => format!("{so_far} (estimated under a second)"),
        None => so_far,
    }
}

/// A label in a column `width` points wide, cut with "…" when it is longer (the whole
/// text on hover) instead of widening the column and the panel: a long parameter or
/// metric name in the right panel.
pub(super) fn column_label(ui: &mut egui::Ui, text: &str, width: f32) -> egui::Response {
    let height = ui.spacing().interact_size.y;
    let response = ui
        .allocate_ui_with_layout(
            egui::vec2(width, height),
            egui::Layout::left_to_right(egui::Align::Center),
            |ui| {
                ui.set_min_width(width);
                ui.set_max_width(width);
                ui.add(egui::Label::new(text).truncate())
            },
        )
        .inner;
    // The whole text when it did not fit (egui shows it on hover of a cut label too,
    // but only the part that was cut away is lost otherwise).
    response.on_hover_text(text)
}

/// The width of the name column of the right panel's grids, `share` of the panel as
/// the student sized it: what leaves the values (and widgets) their room.
pub(super) fn name_column_width(ui: &egui::Ui, share: f32) -> f32 {
    (ui.available_width() * share).clamp(100.0, 300.0)
}

/// The name column's width for rows of a name and a value (the metrics): the longest
/// name when that leaves the longest value its room, else what is left, at least 100
/// points (a longer name is cut, whole on hover).
pub(super) fn fitted_name_column<'a>(
    ui: &egui::Ui,
    names: impl Iterator<Item = &'a str>,
    values: impl Iterator<Item = String>,
) -> f32 {
    let font = egui::TextStyle::Body.resolve(ui.style());
    let width = |text: String| {
        ui.painter()
            .layout_no_wrap(text, font.clone(), Color32::WHITE)
            .size()
            .x
    };
    let longest_name = names.map(|n| width(n.to_owned())).fold(0.0, f32::max);
    let longest_value = values.map(width).fold(0.0, f32::max);
    let spacing = ui.spacing().item_spacing.x + 8.0;
    let room = ui.available_width() - longest_value - spacing;
    longest_name.min(room).max(100.0) + 2.0
}

/// Median, min and max of samples.
pub(super) fn summary(samples: &[f64]) -> (f64, f64, f64) {
    let mut s = samples.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let median = if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    };
    (median, s[0], s[n - 1])
}

/// Sizes the next slider to what its cell leaves beside a value box as wide as
/// `widest` (its longest value with the unit): the row fits the panel instead of
/// widening it.
fn fit_slider(ui: &mut egui::Ui, widest: &str) {
    let font = egui::TextStyle::Body.resolve(ui.style());
    let value = ui
        .painter()
        .layout_no_wrap(widest.to_owned(), font, Color32::WHITE)
        .size()
        .x;
    // Right to the panel's visible edge, less the value box, its padding and the
    // scroll bar.
    let room = ui.clip_rect().right() - ui.cursor().left() - value - 44.0;
    ui.spacing_mut().slider_width = room.clamp(50.0, 200.0);
}

/// The widget of one parameter, labelled by `label`: the new value when the user
/// changed it.
fn param_widget(
    ui: &mut egui::Ui,
    spec: &crate::lessons::ParamSpec,
    value: Option<&Value>,
    label: egui::Id,
) -> Option<Value> {
    match (&spec.kind, value) {
        (ParamKind::Float { min, max, log, .. }, Some(Value::Float(v))) => {
            let mut v = *v;
            fit_slider(ui, &format!("{:.5} {}", max, spec.unit));
            let r = ui.add(
                egui::Slider::new(&mut v, *min..=*max)
                    .logarithmic(*log)
                    .max_decimals(5)
                    .suffix(if spec.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", spec.unit)
                    }),
            );
            r.labelled_by(label).changed().then_some(Value::Float(v))
        }
        (ParamKind::Int { min, max, .. }, Some(Value::Int(v))) => {
            let mut v = *v;
            fit_slider(ui, &format!("{max}"));
            let r = ui.add(egui::Slider::new(&mut v, *min..=*max).logarithmic(*max - *min > 1000));
            r.labelled_by(label).changed().then_some(Value::Int(v))
        }
        (ParamKind::Choice { options, .. }, Some(Value::Choice(v))) => {
            let options = &options.ids();
            let mut v = v.clone();
            let mut picked = false;
            if fits_in_a_row(options) {
                // A few short choices: a row of toggle buttons, all visible.
                // (Never wrapping: a wrapped row inside the grid draws over
                // the next one.)
                ui.horizontal(|ui| {
                    for option in *options {
                        picked |= ui
                            .selectable_value(&mut v, (*option).to_owned(), *option)
                            .changed();
                    }
                });
            } else {
                let combo = egui::ComboBox::from_id_salt(spec.id)
                    .selected_text(v.clone())
                    .width(150.0)
                    .show_ui(ui, |ui| {
                        for option in *options {
                            picked |= ui
                                .selectable_value(&mut v, (*option).to_owned(), *option)
                                .changed();
                        }
                    });
                combo.response.labelled_by(label);
            }
            picked.then_some(Value::Choice(v))
        }
        (ParamKind::Bool { .. }, Some(Value::Bool(v))) => {
            let mut v = *v;
            let r = ui.checkbox(&mut v, "");
            r.labelled_by(label).changed().then_some(Value::Bool(v))
        }
        (ParamKind::Text { hint, .. }, Some(Value::Text(v))) => {
            // The draft lives in egui's memory while it is edited; Enter or
            // leaving the field applies it (not every keystroke: a half-typed
            // path is not a mesh).
            let id = ui.make_persistent_id(("text-param", spec.id));
            let mut draft = ui
                .data_mut(|d| d.get_temp::<String>(id))
                .unwrap_or_else(|| v.clone());
            let r = ui
                .add(
                    egui::TextEdit::singleline(&mut draft)
                        .hint_text(*hint)
                        .desired_width(190.0),
                )
                .labelled_by(label);
            let commit = r.lost_focus() && draft != *v;
            if r.has_focus() {
                ui.data_mut(|d| d.insert_temp(id, draft.clone()));
            } else {
                ui.data_mut(|d| d.remove::<String>(id));
            }
            commit.then_some(Value::Text(draft))
        }
        _ => None,
    }
}

/// The width a slider with its value box and a short label needs in a toolbar row
/// (egui's default slider, 100 points, and about 70 more).
const SLIDER_ROW_WIDTH: f32 = 170.0;

impl GeolabApp {
    /// Lays out every panel.
    pub(super) fn panels_ui(&mut self, ui: &mut egui::Ui) {
        egui::Panel::left("lessons")
            .resizable(true)
            .default_size(230.0)
            .size_range(160.0..=400.0)
            .show(ui, |ui| {
                // Scrolling both ways, filling the panel: content wider than the panel
                // scrolls instead of widening it (its edge stays where the student put
                // it, in every lesson).
                egui::ScrollArea::both()
                    .auto_shrink([false, true])
                    .show(ui, |ui| self.lessons_ui(ui));
            });
        egui::Panel::right("parameters")
            .resizable(true)
            .default_size(370.0)
            .size_range(260.0..=600.0)
            .show(ui, |ui| {
                egui::ScrollArea::both()
                    .auto_shrink([false, true])
                    .show(ui, |ui| {
                        self.params_ui(ui);
                        if ui
                            .button("Sweep…")
                            .on_hover_text("run this lesson over a range of a parameter, or two, or one of its own tables")
                            .clicked()
                        {
                            self.sweep.open = true;
                        }
                        ui.separator();
                        self.metrics_ui(ui);
                        ui.separator();
                        self.timings_ui(ui);
                        ui.separator();
                        self.export_ui(ui);
                    });
            });
        egui::Panel::bottom("text")
            .resizable(true)
            .default_size(250.0)
            .show(ui, |ui| {
                // A run without series gives the plots' half to the text.
                let has_plots = self.runs.lessons[self.book.current]
                    .shown()
                    .is_none_or(|s| !s.outcome.series.is_empty());
                ui.columns(if has_plots { 2 } else { 1 }, |columns| {
                    self.step_controls_ui(&mut columns[0]);
                    // The scroll areas fill the panel (no shrinking to their content),
                    // so the panel, and the step buttons at its top, keep their place.
                    // Both ways: a wide formula scrolls instead of drawing over the plots.
                    // Each lesson and step opens at its top (its heading in view).
                    let page = (self.book.current, self.book.steps[self.book.current]);
                    let mut text = egui::ScrollArea::both()
                        .id_salt("lesson text")
                        .auto_shrink([false, false]);
                    if self.text_page != Some(page) {
                        self.text_page = Some(page);
                        text = text.scroll_offset(egui::Vec2::ZERO);
                    }
                    text.show(&mut columns[0], |ui| self.text_ui(ui));
                    if has_plots {
                        egui::ScrollArea::vertical()
                            .id_salt("plots")
                            .auto_shrink([false, false])
                            .show(&mut columns[1], |ui| self.plots_ui(ui));
                    }
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            let whole = ui.available_rect_before_wrap();
            // The Sweep view, when open, takes the area's right part; the 3D view and its
            // toolbar keep the rest (a child with that rect: the panel alone does not
            // narrow what a top-down layout offers to the widgets after it).
            let mut view = whole;
            if let Some(left) = self.sweep_dock(ui) {
                view.max.x = (left - ui.spacing().item_spacing.x).max(view.min.x + 64.0);
            }
            ui.scope_builder(egui::UiBuilder::new().max_rect(view), |ui| {
                self.toolbar_ui(ui);
                if self.has_gpu {
                    self.viewport.ui(ui);
                    self.stale_view_ui(ui);
                    self.probe_ui(ui);
                } else {
                    ui.centered_and_justified(|ui| {
                        ui.label(
                            "No wgpu renderer: the 3D view is unavailable (the panels still work).",
                        );
                    });
                }
            });
        });
        if self.show_help {
            self.help_ui(ui.ctx());
        }
    }

    fn lessons_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Lessons");
        let mut chosen = None;
        for (i, lesson) in self.book.lessons.iter().enumerate() {
            let text = format!("{} — {}", lesson.id(), lesson.title());
            if ui.selectable_label(i == self.book.current, text).clicked() {
                chosen = Some(i);
            }
            // A job left running in another lesson goes on; say so under its name.
            if i != self.book.current
                && let Some((fraction, _)) = self.runs.lessons[i].progress()
            {
                ui.label(
                    RichText::new(format!("    running: {:.0} %", 100.0 * fraction))
                        .small()
                        .weak(),
                );
            }
        }
        if let Some(i) = chosen {
            let ctx = ui.ctx().clone();
            self.select_lesson(&ctx, i);
        }
        ui.separator();
        self.meshes.ui(ui, self.inputs.as_ref());
    }

    fn params_ui(&mut self, ui: &mut egui::Ui) {
        let lesson = std::sync::Arc::clone(self.book.lesson());
        ui.heading(format!("{} — {}", lesson.id(), lesson.title()));
        // Whether anything changed, and whether everything that changed is display-only.
        let (mut changed, mut display_only) = (false, true);
        let params = &mut self.book.params[self.book.current];
        let inactive = lesson.inactive_params(params);
        let name_width = name_column_width(ui, 0.4);
        egui::Grid::new("params").num_columns(2).show(ui, |ui| {
            for spec in lesson.params() {
                let label = column_label(ui, spec.label, name_width).on_hover_text(spec.help);
                // A parameter without effect says why instead of showing a value that
                // seems to hold (the "lab" button lit beside a scenario file).
                if let Some((_, why)) = inactive.iter().find(|(id, _)| *id == spec.id) {
                    ui.label(RichText::new(*why).weak().italics());
                    ui.end_row();
                    continue;
                }
                let value = param_widget(ui, spec, params.get(spec.id), label.id);
                ui.end_row();
                if let Some(value) = value {
                    // The widgets keep values in range; a failure here would be a bug in
                    // a spec, and then the old value stays.
                    if params
                        .set(lesson.id(), lesson.params(), spec.id, value)
                        .is_ok()
                    {
                        changed = true;
                        display_only &= spec.display_only;
                    }
                }
            }
        });
        let ctx = ui.ctx().clone();
        // Exploring around a step's preset keeps the step (it says "modified").
        if changed {
            self.params_changed(&ctx, display_only);
        }
        ui.horizontal(|ui| {
            if ui.button("Run").on_hover_text("Ctrl+Enter").clicked() {
                self.start_run(&ctx, 1);
            }
            ui.checkbox(&mut self.runs.auto_run, "auto-run");
            if ui.button("Defaults").clicked() {
                let i = self.book.current;
                self.book.params[i] = crate::lessons::Params::defaults(lesson.params());
                self.book.leave_steps();
                self.params_changed(&ctx, false);
            }
        });
        if let Some(held) = &self.runs.held {
            ui.label(RichText::new(held).italics());
        }
        self.job_ui(ui, lesson.can_stop());
    }

    /// The running job's progress with Cancel (and Stop, for a run that can stop), and
    /// how the last job ended when it gave no result.
    fn job_ui(&mut self, ui: &mut egui::Ui, can_stop: bool) {
        let mut cancel = false;
        let runs = &mut self.runs.lessons[self.book.current];
        if let Some((fraction, message)) = runs.progress() {
            ui.add(
                egui::ProgressBar::new(fraction as f32)
                    .text(message)
                    .desired_width(250.0),
            );
            // The lesson's estimate, given before the run started, beside the time so
            // far: a long run says how long it will be.
            if let Some((elapsed, estimate)) = runs.clock() {
                ui.label(RichText::new(run_clock(elapsed, estimate)).weak());
            }
            ui.horizontal(|ui| {
                if ui
                    .button("Cancel")
                    .on_hover_text("discard this run: the last finished result stays, marked")
                    .clicked()
                {
                    cancel = true;
                }
                if can_stop
                    && ui
                        .button("Stop")
                        .on_hover_text(
                            "finish now and keep what the run has so far, marked \"stopped early\"",
                        )
                        .clicked()
                {
                    runs.stop();
                }
            });
        }
        if cancel {
            self.cancel_run();
        }
        match self.runs.lessons[self.book.current].ended() {
            Some(super::runs::JobEnd::Failed(e)) => {
                ui.label(RichText::new(e).color(ERROR_COLOR));
            }
            Some(super::runs::JobEnd::Cancelled) => {
                ui.label(RichText::new("cancelled").italics().color(STALE_COLOR));
            }
            None => {}
        }
    }

    fn metrics_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Metrics");
        let stale = self.stale_reason();
        if let Some(why) = stale {
            ui.label(
                RichText::new(format!(
                    "{}: {why}",
                    self.mark_prefix("from the previous run")
                ))
                .italics()
                .color(STALE_COLOR),
            );
        }
        match self.runs.lessons[self.book.current].shown() {
            Some(shown) => shown.metrics_ui(ui, stale.is_some()),
            None => {
                ui.label("no run yet");
            }
        }
    }

    fn timings_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Timings");
        let runs = &self.runs.lessons[self.book.current];
        if runs.is_live() {
            ui.label(RichText::new("the timings come when the run has finished").weak());
            return;
        }
        let Some(shown) = runs.shown() else {
            return;
        };
        shown.timings_ui(ui);
        let whole_run = shown.elapsed_secs;
        let ctx = ui.ctx().clone();
        ui.horizontal(|ui| {
            ui.add(
                egui::DragValue::new(&mut self.runs.repeat_count)
                    .range(2..=1000)
                    .prefix("× "),
            );
            if ui
                .button("Repeat")
                .on_hover_text("run again N times; report median and min–max")
                .clicked()
            {
                let n = self.runs.repeat_count;
                self.start_run(&ctx, n);
            }
        });
        ui.label(
            RichText::new(format!(
                "whole run: {}",
                crate::lessons::format::seconds(whole_run)
            ))
            .weak(),
        );
    }

    fn export_ui(&mut self, ui: &mut egui::Ui) {
        if self.exporter.ui(ui) {
            let ctx = ui.ctx().clone();
            self.export(&ctx);
        }
    }

    /// Previous / Next, where the student is, and Reset: fixed sizes at a fixed place
    /// (above the scrolling text), so that no button moves under the cursor.
    fn step_controls_ui(&mut self, ui: &mut egui::Ui) {
        const BUTTON: egui::Vec2 = egui::vec2(78.0, 22.0);
        let ctx = ui.ctx().clone();
        let count = self.book.texts[self.book.current].steps.len();
        let step = self.book.steps[self.book.current];
        let modified = self.book.step_modified();
        // Buttons first, each at its own fixed place; where the student is on a line
        // of its own below, so that its changing text moves nothing.
        ui.horizontal(|ui| {
            let previous = ui.add_enabled_ui(step.is_some(), |ui| {
                ui.add_sized(BUTTON, egui::Button::new("< Previous"))
            });
            if previous.inner.clicked() {
                self.step_by(&ctx, -1);
            }
            let next = ui.add_enabled_ui(step.is_none_or(|s| s + 1 < count), |ui| {
                ui.add_sized(BUTTON, egui::Button::new("Next >"))
            });
            if next.inner.clicked() {
                self.step_by(&ctx, 1);
            }
            let reset = ui.add_enabled_ui(modified, |ui| {
                ui.add_sized(BUTTON, egui::Button::new("Reset step"))
                    .on_hover_text("apply this step's preset again")
            });
            if reset.inner.clicked()
                && let Some(s) = step
            {
                self.go_to_step(&ctx, s);
            }
        });
        let label = match step {
            None => format!("introduction ({count} steps)"),
            Some(s) if modified => format!("step {} of {count} · modified", s + 1),
            Some(s) => format!("step {} of {count}", s + 1),
        };
        ui.add_sized(
            egui::vec2(ui.available_width(), 18.0),
            egui::Label::new(RichText::new(label).weak()).truncate(),
        );
    }

    /// Which mesh the step's figures are for, with the lab's mesh beside it: a button
    /// that loads it from the mesh folder, or where to put it when it is not there.
    fn step_mesh_ui(&mut self, ui: &mut egui::Ui) {
        let Some(step) = self.book.steps[self.book.current]
            .and_then(|s| self.book.texts[self.book.current].steps.get(s))
        else {
            return;
        };
        let (Some(own), lab) = (step.mesh.clone(), step.lab_mesh.clone()) else {
            return;
        };
        if step.any_mesh() {
            ui.label(RichText::new("Its figures do not depend on the mesh on screen").weak());
            ui.add_space(4.0);
            return;
        }
        let current = self.meshes.spec.clone();
        let on_screen = if current == own { " (on screen)" } else { "" };
        ui.label(RichText::new(format!("Figures for {own}{on_screen}")).weak());
        let Some(lab) = lab else {
            return;
        };
        let path = self.meshes.folder.join(&lab);
        let shown = std::path::absolute(&path).unwrap_or_else(|_| path.clone());
        if step.is_for_mesh(&current) && current != own {
            ui.label(RichText::new(format!("and for the lab's {lab} (on screen)")).weak());
            if ui.small_button(format!("Load {own}")).clicked() {
                let ctx = ui.ctx().clone();
                self.load_mesh(&ctx, own);
            }
        } else if path.is_file() {
            ui.horizontal_wrapped(|ui| {
                ui.label(RichText::new("and for the lab's").weak());
                if ui
                    .small_button(format!("Load {lab}"))
                    .on_hover_text(shown.display().to_string())
                    .clicked()
                {
                    let ctx = ui.ctx().clone();
                    self.load_mesh(&ctx, path.display().to_string());
                }
            });
        } else if let Some(name) = self.meshes.uploaded_named(&lab) {
            // The web page: the student handed the file over before.
            ui.horizontal_wrapped(|ui| {
                ui.label(RichText::new("and for the lab's").weak());
                if ui.small_button(format!("Load {lab}")).clicked() {
                    let ctx = ui.ctx().clone();
                    self.load_mesh(&ctx, name);
                }
            });
        } else if !crate::platform::FILE_SYSTEM {
            ui.label(
                RichText::new(format!(
                    "and for the lab's {lab}: drop it on the page or choose it with Open file… (the README says where to get it)"
                ))
                .weak(),
            );
        } else {
            ui.label(
                RichText::new(format!(
                    "and for the lab's {lab}: not in the mesh folder; put it there or use Open file… (the README says where to get it)"
                ))
                .weak(),
            )
            .on_hover_text(format!("looked for {}", shown.display()));
        }
        ui.add_space(4.0);
    }

    fn text_ui(&mut self, ui: &mut egui::Ui) {
        self.step_mesh_ui(ui);
        let step = self.book.steps[self.book.current];
        let text = &self.book.texts[self.book.current];
        let markdown = match step.and_then(|s| text.steps.get(s)) {
            Some(s) => format!("## {}\n\n{}", s.title, s.body),
            None => {
                let list: String = text
                    .steps
                    .iter()
                    .enumerate()
                    .map(|(i, s)| format!("{}. {}\n", i + 1, s.title))
                    .collect();
                format!(
                    "# {}\n\n{}\n\n**Steps** (Next > or the → key):\n\n{list}",
                    text.title, text.intro
                )
            }
        };
        egui_commonmark::CommonMarkViewer::new().show(ui, &mut self.markdown, &markdown);
    }

    /// The id of the plot of `series`: a new run's data starts from a fresh view (a new
    /// id, so no remembered zoom) unless the view is pinned.
    pub(super) fn plot_id(&self, series: &str) -> egui::Id {
        let generation = if self.plots.pinned {
            0
        } else {
            self.runs.generation
        };
        egui::Id::unique(("geolab plot", series, generation))
    }

    /// One plot at a time, chosen from a row of the run's series, filling the panel:
    /// several stacked plots did not fit at 1280×800. New data resets the view unless
    /// it is pinned; the wheel zooms only with Ctrl held (else it scrolls the panel).
    fn plots_ui(&mut self, ui: &mut egui::Ui) {
        let Some(shown) = self.runs.lessons[self.book.current].shown() else {
            ui.label("plots appear after a run");
            return;
        };
        let outcome = &shown.outcome;
        if outcome.series.is_empty() {
            ui.label("this run has no series to plot");
            return;
        }
        if let Some(wanted) = &self.plots.wanted
            && let Some(series) = outcome.series.iter().find(|s| s.name == wanted.as_str())
        {
            self.plots.chosen = Some(series.name);
            self.plots.wanted = None;
        }
        let chosen = outcome
            .series
            .iter()
            .position(|s| Some(s.name) == self.plots.chosen)
            .unwrap_or(0);
        ui.horizontal_wrapped(|ui| {
            for (i, series) in outcome.series.iter().enumerate() {
                if ui.selectable_label(i == chosen, series.name).clicked() {
                    self.plots.chosen = Some(series.name);
                }
            }
            ui.checkbox(&mut self.plots.pinned, "pin view").on_hover_text(
                "keep the zoom and pan when new data arrives; drag the panel's top edge for a taller plot, Ctrl+wheel zooms",
            );
        });
        let series = &outcome.series[chosen];
        // A log axis plots log10(y) of the positive values, labelled as powers of 10.
        let points: Vec<[f64; 2]> = series
            .points
            .iter()
            .filter(|p| p[1].is_finite() && (!series.log_y || p[1] > 0.0))
            .map(|&[x, y]| [x, if series.log_y { y.log10() } else { y }])
            .collect();
        // Companion curves share the x of the main one, transformed the same way.
        let companions: Vec<(&str, Vec<[f64; 2]>)> = series
            .companions
            .iter()
            .map(|(label, ys)| {
                let pts = series
                    .points
                    .iter()
                    .zip(ys)
                    .filter(|(_, y)| y.is_finite() && (!series.log_y || **y > 0.0))
                    .map(|(p, &y)| [p[0], if series.log_y { y.log10() } else { y }])
                    .collect();
                (*label, pts)
            })
            .collect();
        let zoom = ui.input(|i| i.modifiers.command);
        let mut plot = Plot::new(series.name)
            .id(self.plot_id(series.name))
            .height((ui.available_height() - 6.0).max(120.0))
            .legend(Legend::default().position(emptiest_corner(&points, &companions)))
            .allow_scroll(false)
            .allow_zoom(zoom)
            .x_axis_label(series.x_label)
            .y_axis_label(series.axis_label.unwrap_or(series.y_label));
        // The one tick rule (`lessons::axis`): three labels or more on each axis, a y
        // label column of fixed width so the plot does not jump as labels change.
        let log_y = series.log_y;
        plot = plot
            .x_grid_spacer(|input| grid_marks(input, false, X_LABEL_POINTS))
            .y_grid_spacer(move |input| grid_marks(input, log_y, Y_LABEL_POINTS))
            .x_axis_formatter(|mark, _| axis::linear_label(mark.value, mark.step_size))
            .y_axis_min_width(Y_LABELS_WIDTH);
        plot = if log_y {
            plot.y_axis_formatter(|mark, _| axis::log_label(mark.value, mark.step_size))
        } else {
            plot.y_axis_formatter(|mark, _| axis::linear_label(mark.value, mark.step_size))
        };
        plot.show(ui, |plot| {
            let curves = std::iter::once((series.y_label, points)).chain(companions);
            for (label, pts) in curves {
                let data = PlotPoints::from(pts);
                match series.style {
                    SeriesStyle::Points => {
                        plot.points(Points::new(label, data).radius(3.0));
                    }
                    SeriesStyle::Line => plot.line(Line::new(label, data).width(2.0)),
                }
            }
            for marker in &series.markers {
                plot.vline(
                    VLine::new(marker.label.as_str(), marker.x)
                        .color(Color32::from_rgb(240, 160, 40))
                        .width(2.0),
                );
            }
        });
    }

    fn toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let flags = &mut self.viewport.flags;
            ui.checkbox(&mut flags.solid, "solid (S)");
            ui.checkbox(&mut flags.wireframe, "wireframe (W)");
            ui.checkbox(&mut flags.points, "points (P)");
            ui.checkbox(&mut flags.axes, "axes (A)");
            if self.viewport.can_cut() {
                ui.checkbox(&mut self.viewport.flags.cut, "cut at plane (C)")
                    .on_hover_text("cut the mesh open at the plane of samples, on your side");
            }
            if ui.button("Fit (F)").clicked() {
                self.viewport.fit();
            }
            let shown = self.runs.lessons[self.book.current].shown();
            let has_arrows = shown.is_some_and(|s| !s.outcome.scene.arrows.is_empty());
            if has_arrows {
                // A slider is a group of widgets, which a wrapping row does not move to
                // the next line by itself: it would widen the view's area instead.
                if ui.available_size_before_wrap().x < SLIDER_ROW_WIDTH {
                    ui.end_row();
                }
                let mut scale = self.viewport.settings.arrow_scale;
                let r = ui.add(
                    egui::Slider::new(&mut scale, 0.1..=20.0)
                        .logarithmic(true)
                        .text("arrows"),
                );
                if r.changed() {
                    self.viewport.settings.arrow_scale = scale;
                    let shown = self.runs.lessons[self.book.current].shown();
                    if let Some(scene) = shown.map(|s| s.outcome.scene.clone()) {
                        self.viewport.set_scene(&scene, false);
                    }
                }
            }
            if ui.button("?").on_hover_text("keyboard (F1)").clicked() {
                self.show_help = !self.show_help;
            }
        });
        if let Some((duration, marks)) = self
            .viewport
            .animation
            .as_ref()
            .map(|a| (a.duration_secs, a.marks.clone()))
        {
            // Wrapped: in a narrow view (the Sweep view beside it) the row folds
            // instead of widening the view's area over its neighbour.
            ui.horizontal_wrapped(|ui| {
                let label = if self.viewport.playing {
                    "Pause (Space)"
                } else {
                    "Play (Space)"
                };
                if ui
                    .add_sized([104.0, 20.0], egui::Button::new(label))
                    .clicked()
                {
                    self.toggle_play();
                }
                // The time slider takes the row's rest (on a row of its own when
                // little is left): see the arrows slider above.
                if ui.available_size_before_wrap().x < SLIDER_ROW_WIDTH {
                    ui.end_row();
                }
                let rest = ui.available_size_before_wrap().x;
                ui.spacing_mut().slider_width = (rest - 110.0).clamp(60.0, 240.0);
                ui.add(
                    egui::Slider::new(&mut self.viewport.time_secs, 0.0..=duration).text("t (s)"),
                );
                for (t, label) in marks {
                    if ui
                        .small_button(label)
                        .on_hover_text(format!("go to t = {t} s"))
                        .clicked()
                    {
                        self.viewport.playing = false;
                        self.viewport.time_secs = t;
                    }
                }
            });
        }
    }

    /// What a mark on the run on screen begins with: "intermediate results" while a
    /// job's outcome so far is shown, else `previous`.
    fn mark_prefix(&self, previous: &'static str) -> &'static str {
        if self.runs.lessons[self.book.current].is_live() {
            "intermediate results"
        } else {
            previous
        }
    }

    /// Over the view, when what it shows is not the current parameters' result: says so.
    fn stale_view_ui(&self, ui: &egui::Ui) {
        let (Some(why), Some(rect)) = (self.stale_reason(), self.viewport.rect) else {
            return;
        };
        let text = format!("{}: {why}", self.mark_prefix("showing the previous run"));
        let galley =
            ui.painter()
                .layout_no_wrap(text, egui::FontId::proportional(14.0), STALE_COLOR);
        let at = rect.left_bottom() + egui::vec2(8.0, -8.0 - galley.size().y);
        let back = egui::Rect::from_min_size(at, galley.size()).expand(4.0);
        ui.painter()
            .rect_filled(back, 3.0, Color32::from_black_alpha(190));
        ui.painter().galley(at, galley, STALE_COLOR);
    }

    /// A click on a plane sample asks the shown run's lesson for a probe; the answer
    /// stays on screen until the window is closed or a new run arrives.
    fn probe_ui(&mut self, ui: &mut egui::Ui) {
        if let Some((origin, dir)) = self.viewport.take_click()
            && let Some(shown) = self.runs.lessons[self.book.current].shown()
            && let Some(at) = crate::lessons::pick_plane_sample(&shown.outcome.scene, origin, dir)
        {
            self.probe = shown
                .lesson
                .probe(&shown.inputs, &shown.params, &shown.outcome, &at)
                .map(|probe| super::probe::ShownProbe { at, probe });
        }
        if let Some(shown) = &self.probe
            && !super::probe::probe_ui(ui, &self.viewport, shown)
        {
            self.probe = None;
        }
    }

    fn help_ui(&mut self, ctx: &egui::Context) {
        let mut open = true;
        egui::Window::new("Keyboard")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| {
                egui::Grid::new("keys").num_columns(2).show(ui, |ui| {
                    for (key, what) in [
                        ("W", "wireframe on/off"),
                        ("S", "solid on/off"),
                        ("A", "axes on/off"),
                        ("P", "points on/off"),
                        ("C", "cut the mesh at the plane of samples on/off"),
                        ("R", "reload the mesh"),
                        ("F", "fit the view to the whole scene and its motion"),
                        ("Space", "play / pause the motion"),
                        ("← / →", "previous / next step"),
                        ("Ctrl+Enter", "run the lesson (as Run does)"),
                        ("Ctrl+E", "export the run"),
                        ("F1 / ?", "this help"),
                        ("Esc", "close this help"),
                        ("drag", "orbit; right drag or Shift+drag pans; scroll zooms"),
                        (
                            "click",
                            "ask the lesson about a plane sample (its probe window)",
                        ),
                    ] {
                        ui.label(RichText::new(key).strong());
                        ui.label(what);
                        ui.end_row();
                    }
                });
            });
        if !open {
            self.show_help = false;
        }
    }
}

/// The corner of the plot with the fewest points near it (the outer third of both
/// axes), where the legend hides the least data; the top right on a tie.
fn emptiest_corner(points: &[[f64; 2]], others: &[(&str, Vec<[f64; 2]>)]) -> Corner {
    let all = || {
        points
            .iter()
            .chain(others.iter().flat_map(|(_, p)| p.iter()))
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in all() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let near = |p: &[f64; 2], k: usize, high: bool| {
        let span = (hi[k] - lo[k]).max(f64::MIN_POSITIVE);
        let t = (p[k] - lo[k]) / span;
        if high { t > 0.6 } else { t < 0.4 }
    };
    let corners = [
        (Corner::RightTop, true, true),
        (Corner::LeftTop, false, true),
        (Corner::RightBottom, true, false),
        (Corner::LeftBottom, false, false),
    ];
    corners
        .into_iter()
        .min_by_key(|&(_, right, top)| {
            all()
                .filter(|p| near(p, 0, right) && near(p, 1, top))
                .count()
        })
        .map_or(Corner::RightTop, |(c, _, _)| c)
}

/// Points between labelled ticks on a plot's x axis (egui_plot labels them from 60).
pub(super) const X_LABEL_POINTS: f64 = 80.0;
/// Points between labelled ticks on a plot's y axis (egui_plot labels them from 20).
pub(super) const Y_LABEL_POINTS: f64 = 30.0;
/// The width kept for the y axis's labels, so that the plot's left edge stays put.
const Y_LABELS_WIDTH: f32 = 52.0;

/// One plot axis's grid from the one tick rule ([`axis`]): its labelled ticks, at
/// least `label_points` apart where the axis is long enough for three, and fainter
/// unlabelled lines between them on a linear axis.
pub(super) fn grid_marks(
    input: egui_plot::GridInput,
    log: bool,
    label_points: f64,
) -> Vec<egui_plot::GridMark> {
    let (lo, hi) = input.bounds;
    // egui_plot's base step is its smallest grid spacing, 8 points, in axis units.
    let min_gap = input.base_step_size / 8.0 * label_points;
    let mut ticks = if log {
        axis::log_ticks(lo, hi, min_gap)
    } else {
        axis::linear_ticks(lo, hi, min_gap)
    };
    // egui_plot paints no label on ticks closer than its own limit (60 points on x, 20
    // on y): on an axis too short for three, fewer labels that show beat three that do
    // not (a narrow timing chart).
    let floor = input.base_step_size / 8.0 * (label_points * 0.75 + 2.0);
    if !log && ticks.first().is_some_and(|t| t.gap < floor) {
        let step = axis::nice_ceil(floor);
        ticks = axis::multiples(lo, hi, step)
            .into_iter()
            .map(|v| axis::Tick {
                position: v,
                gap: step,
                label: axis::linear_label(v, step),
            })
            .collect();
    }
    let mut marks: Vec<egui_plot::GridMark> = ticks
        .iter()
        .map(|t| egui_plot::GridMark {
            value: t.position,
            step_size: t.gap,
        })
        .collect();
    if let (false, Some(first)) = (log, ticks.first()) {
        let minor = first.gap / 5.0;
        marks.extend(
            axis::multiples(lo, hi, minor)
                .into_iter()
                .filter(|v| ticks.iter().all(|t| (t.position - v).abs() > minor * 0.5))
                .map(|value| egui_plot::GridMark {
                    value,
                    step_size: minor,
                }),
        );
    }
    marks
}
