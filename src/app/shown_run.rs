//! The run on screen draws its own numbers: the metrics (dimmed when they no longer
//! match the parameters) and the timings, as a table (median and min–max over the
//! repeats) and as bars.

use egui::RichText;
use egui_plot::{Bar, BarChart, Plot};

use super::jobs::ShownRun;
use super::panels::summary;
use crate::lessons::format::seconds as format_secs;

/// One metric's value with its unit, its exact value and name on hover.
fn metric_value_ui(ui: &mut egui::Ui, m: &crate::lessons::Metric) {
    let exact = m
        .value
        .map_or("not computed".to_owned(), |v| format!("{v:e}"));
    ui.label(m.display_with_unit())
        .on_hover_text(format!("{}: {exact}", m.name));
}

impl ShownRun {
    /// The metrics and the run's notes; `dimmed` when they are the previous run's.
    pub fn metrics_ui(&self, ui: &mut egui::Ui, dimmed: bool) {
        let outcome = &self.outcome;
        if dimmed {
            ui.set_opacity(0.55);
        }
        // The metrics a table draws are drawn there, not as rows of their own.
        let in_grids: Vec<&str> = outcome
            .grids
            .iter()
            .flat_map(|g| g.metric_names())
            .collect();
        // The names in a column that leaves the values their room: a longer name is
        // cut (whole on hover) instead of widening the panel, whose edge stays where
        // the student put it, in every lesson.
        let rows = || {
            outcome
                .metrics
                .iter()
                .filter(|m| !in_grids.contains(&m.name))
        };
        let name_width = super::panels::fitted_name_column(
            ui,
            rows().map(|m| m.name),
            rows().map(crate::lessons::Metric::display_with_unit),
        );
        egui::Grid::new("metrics")
            .striped(true)
            .num_columns(2)
            .show(ui, |ui| {
                for m in rows() {
                    super::panels::column_label(ui, m.name, name_width);
                    metric_value_ui(ui, m);
                    ui.end_row();
                }
            });
        for (k, grid) in outcome.grids.iter().enumerate() {
            ui.add_space(4.0);
            ui.label(RichText::new(&grid.title).strong());
            egui::ScrollArea::horizontal()
                .id_salt(("metric grid scroll", k))
                .show(ui, |ui| {
                    egui::Grid::new(("metric grid", k))
                        .striped(true)
                        .num_columns(grid.columns.len() + 1)
                        .show(ui, |ui| {
                            ui.label(RichText::new(&grid.corner).weak());
                            for c in &grid.columns {
                                ui.label(RichText::new(c).strong());
                            }
                            ui.end_row();
                            for (label, cells) in &grid.rows {
                                ui.label(label);
                                for cell in cells {
                                    match cell
                                        .and_then(|n| outcome.metrics.iter().find(|m| m.name == n))
                                    {
                                        Some(m) => metric_value_ui(ui, m),
                                        None => {
                                            ui.label("—");
                                        }
                                    }
                                }
                                ui.end_row();
                            }
                        });
                });
        }
        for note in &outcome.notes {
            ui.label(RichText::new(format!("note: {note}")).italics());
        }
    }

    /// The timings table and bars.
    pub fn timings_ui(&self, ui: &mut egui::Ui) {
        egui::ScrollArea::horizontal()
            .id_salt("timings scroll")
            .show(ui, |ui| self.timings_grid_ui(ui));
        self.timing_bars_ui(ui);
    }

    /// The timings as a table: median and min–max over the repeats, or each phase once.
    fn timings_grid_ui(&self, ui: &mut egui::Ui) {
        let shown = self;
        let outcome = &shown.outcome;
        let repeats = shown.repeat_timings.first().map_or(0, |(_, v)| v.len());
        egui::Grid::new("timings")
            .striped(true)
            .num_columns(2)
            .show(ui, |ui| {
                if repeats > 1 {
                    ui.label("phase");
                    ui.label(format!("median (min–max) of {repeats}"));
                    ui.end_row();
                    for (name, samples) in &shown.repeat_timings {
                        let (median, min, max) = summary(samples);
                        ui.label(*name);
                        ui.label(format!(
                            "{} ({} – {})",
                            format_secs(median),
                            format_secs(min),
                            format_secs(max)
                        ));
                        ui.end_row();
                    }
                } else {
                    for t in &outcome.timings {
                        ui.label(t.name);
                        ui.label(format_secs(t.secs));
                        ui.end_row();
                    }
                }
            });
    }

    /// The timings as horizontal bars, a phase a row, in the unit of the longest; the
    /// hovered bar's phase and time in a tooltip (which egui keeps inside the window).
    fn timing_bars_ui(&self, ui: &mut egui::Ui) {
        let shown = self;
        let outcome = &shown.outcome;
        let bars: Vec<Bar> = outcome
            .timings
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let secs = shown
                    .repeat_timings
                    .iter()
                    .find(|(n, _)| *n == t.name)
                    .map_or(t.secs, |(_, s)| summary(s).0);
                Bar::new(i as f64, secs).name(t.name).width(0.7)
            })
            .collect();
        // The axis in the unit of the longest bar (a 6.8 s phase on an `ms` axis read
        // as 6,800).
        let longest = bars.iter().map(|b| b.value).fold(0.0, f64::max);
        let (scale, unit) = match longest {
            t if t >= 1.0 => (1.0, "s"),
            t if t >= 1e-3 => (1e3, "ms"),
            _ => (1e6, "µs"),
        };
        let bars: Vec<Bar> = bars
            .into_iter()
            .map(|mut b| {
                b.value *= scale;
                b
            })
            .collect();
        // Horizontal bars, a phase a row, named on the y axis: names under vertical bars
        // ran into each other.
        let names: Vec<&'static str> = outcome.timings.iter().map(|t| t.name).collect();
        let rows = names.len().max(1) as f32;
        let values_secs: Vec<f64> = bars.iter().map(|b| b.value / scale).collect();
        // No wider than the panel shows (a horizontal scroll would hide its end).
        let width = (ui.clip_rect().right() - ui.cursor().left() - 6.0).max(120.0);
        let response = Plot::new("timing bars")
            .width(width)
            .height(24.0 * rows + 40.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show_grid([true, false])
            .x_axis_label(unit)
            .x_grid_spacer(|input| super::panels::grid_marks(input, false, 80.0))
            .x_axis_formatter(|mark, _| {
                crate::lessons::axis::linear_label(mark.value, mark.step_size)
            })
            .y_axis_min_width(110.0)
            .y_axis_formatter(move |mark, _| {
                let i = mark.value.round();
                if (mark.value - i).abs() < 1e-6 && i >= 0.0 {
                    names
                        .get(i as usize)
                        .map_or(String::new(), |n| (*n).to_owned())
                } else {
                    String::new()
                }
            })
            // The plot's own hover readout is drawn beside the pointer and was cut off at
            // the panel's edge: a tooltip instead.
            .show_x(false)
            .show_y(false)
            .show(ui, |plot| {
                let count = bars.len();
                plot.bar_chart(
                    BarChart::new("timings", bars)
                        .horizontal()
                        .allow_hover(false),
                );
                // The bar under the pointer: its row is the nearest whole y.
                plot.pointer_coordinate().and_then(|p| {
                    let row = p.y.round();
                    let on_bar = (p.y - row).abs() <= 0.35 && row >= 0.0;
                    on_bar.then_some(row as usize).filter(|&r| r < count)
                })
            });
        if let Some(row) = response.inner
            && let Some(t) = outcome.timings.get(row)
        {
            let secs = values_secs[row];
            response
                .response
                .on_hover_text(format!("{}: {}", t.name, format_secs(secs)));
        }
    }
}
