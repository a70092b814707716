//! The probe window: a click on a plane sample asks the shown run's lesson what it
//! says there ([`crate::lessons::Lesson::probe`]); its rows are listed in a small
//! window and its markers, lines and arrows are drawn over the view. Nothing here
//! knows which lesson answered.

use egui::Color32;

use crate::lessons::{Probe, ProbePoint};

use super::viewport::Viewport;

/// The answer on screen, with the sample it is for.
#[derive(Debug, Clone)]
pub struct ShownProbe {
    /// The sample that was clicked.
    pub at: ProbePoint,
    /// What the lesson said.
    pub probe: Probe,
}

const MARKER_COLOR: Color32 = Color32::from_rgb(250, 220, 60);
const ARROW_COLOR: Color32 = Color32::from_rgb(90, 220, 255);

fn color32([r, g, b]: [f32; 3]) -> Color32 {
    let byte = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    Color32::from_rgb(byte(r), byte(g), byte(b))
}

/// Draws the probe's primitives over the view and lists its rows in a window; returns
/// false when the user closed the window.
pub fn probe_ui(ui: &mut egui::Ui, viewport: &Viewport, shown: &ShownProbe) -> bool {
    let painter = ui.painter();
    let at = |p| viewport.project(p);
    for set in &shown.probe.lines {
        let stroke = egui::Stroke::new(2.0, color32(set.color));
        for [a, b] in &set.segments {
            if let (Some(a), Some(b)) = (at(*a), at(*b)) {
                painter.line_segment([a, b], stroke);
            }
        }
    }
    let stroke = egui::Stroke::new(2.0, MARKER_COLOR);
    for (k, p) in shown.probe.markers.iter().enumerate() {
        if let Some(p) = at(*p) {
            // The clicked sample as a ring, the others as dots.
            if k == 0 {
                painter.circle_stroke(p, 5.0, stroke);
            } else {
                painter.circle_filled(p, 4.0, MARKER_COLOR);
            }
        }
    }
    for arrows in &shown.probe.arrows {
        for (o, v) in arrows.origins.iter().zip(&arrows.vectors) {
            if let (Some(a), Some(b)) = (at(*o), at(*o + *v * arrows.scale)) {
                painter.arrow(a, b - a, egui::Stroke::new(2.0, ARROW_COLOR));
            }
        }
    }
    let mut open = true;
    egui::Window::new(&shown.probe.title)
        .id(egui::Id::unique("probe window"))
        .open(&mut open)
        .resizable(false)
        .default_pos(ui.max_rect().left_top() + egui::vec2(12.0, 40.0))
        .show(ui.ctx(), |ui| {
            egui::Grid::new("probe").num_columns(2).show(ui, |ui| {
                for row in &shown.probe.rows {
                    ui.label(&row.label);
                    ui.label(&row.value);
                    ui.end_row();
                }
            });
        });
    open
}
