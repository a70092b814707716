//! The run on screen draws its own numbers: the metrics (dimmed when they no longer
//! match the parameters) and the timings, as a table (median and min–max over the
//! repeats) and as bars.

use egui::RichText;
use egui_plot::{Bar, BarChart, Plot};

use super::jobs::ShownRun;
use super::panels::summary;
use crate::lessons::format::seconds as format_secs;

impl ShownRun {
    /// The metrics and the run's notes; `dimmed` when they are the previous run's.
    pub fn metrics_ui(&self, ui: &mut egui::Ui, dimmed: bool) {
        let outcome = &self.outcome;
        if dimmed {
            ui.set_opacity(0.55);
        }
        egui::Grid::new("metrics")
            .striped(true)
            .num_columns(2)
            .show(ui, |ui| {
                for m in &outcome.metrics {
                    ui.label(m.name);
                    let exact = m
                        .value
                        .map_or("not computed".to_owned(), |v| format!("{v:e}"));
                    ui.label(m.display_with_unit()).on_hover_text(exact);
                    ui.end_row();
                }
            });
        for note in &outcome.notes {
            ui.label(RichText::new(format!("note: {note}")).italics());
        }
    }

    /// The timings table and bars.
    pub fn timings_ui(&self, ui: &mut egui::Ui) {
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
        Plot::new("timing bars")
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
            .show(ui, |plot| {
                plot.bar_chart(BarChart::new("timings", bars).horizontal());
            });
    }
}
