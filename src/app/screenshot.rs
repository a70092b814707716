//! The screenshot slot that the automation and the exports share: eframe delivers a
//! requested picture of the window in a later frame.

use std::sync::{Arc, Mutex};

/// Where a requested picture of the window arrives (a later frame delivers it).
#[derive(Debug, Clone, Default)]
pub struct ScreenshotSlot(Arc<Mutex<Option<Arc<egui::ColorImage>>>>);

impl ScreenshotSlot {
    /// Asks eframe for a picture of the window.
    pub fn request(&self, ctx: &egui::Context) {
        let slot = Arc::clone(&self.0);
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

    /// The picture, once it arrived (taken: the next request starts empty).
    pub fn take(&self) -> Option<Arc<egui::ColorImage>> {
        self.0.lock().ok().and_then(|mut i| i.take())
    }
}
