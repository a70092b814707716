//! Automation of the window for scripts and tests: `--screenshot FILE.png` (run the
//! lesson, save the whole window, quit) and `--frame-stats N` (orbit the camera for N
//! frames and print the frame times).

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::lessons::Inputs;

use super::export;
use super::screenshot::ScreenshotSlot;
use super::viewport::Viewport;

/// Where the automation is.
#[derive(Debug)]
enum Step {
    /// Waiting for the first run to be shown.
    WaitingForRun { path: PathBuf, frames_shown: u32 },
    /// Screenshot requested; waiting for the image.
    WaitingForImage { path: PathBuf },
    /// Orbiting and timing frames.
    Measuring { frames: u32, stamps: Vec<Instant> },
}

/// The `--screenshot` / `--frame-stats` driver, and the exit status it records.
#[derive(Debug)]
pub struct Automation {
    step: Option<Step>,
    /// Exit status for automated runs (0 unless the run or the save failed).
    pub exit_code: Arc<Mutex<i32>>,
}

impl Automation {
    /// The driver for `screenshot` or `frame_stats` (inactive with neither).
    pub fn new(screenshot: Option<PathBuf>, frame_stats: Option<u32>) -> Self {
        let step = match (screenshot, frame_stats) {
            (Some(path), _) => Some(Step::WaitingForRun {
                path,
                frames_shown: 0,
            }),
            (None, Some(frames)) => Some(Step::Measuring {
                frames: frames.max(2),
                stamps: Vec::new(),
            }),
            (None, None) => None,
        };
        Self {
            step,
            exit_code: Arc::new(Mutex::new(0)),
        }
    }

    /// Whether automation is driving the window (nothing is persisted then).
    pub fn is_active(&self) -> bool {
        self.step.is_some()
    }

    fn set_exit_code(&self, code: i32) {
        if let Ok(mut c) = self.exit_code.lock() {
            *c = code;
        }
    }

    /// A failure ends an automated run with status 2 (nothing else happens otherwise).
    pub fn fail(&mut self, ctx: &egui::Context, message: &str) {
        if self.step.take().is_some() {
            eprintln!("error: {message}");
            self.set_exit_code(2);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// One frame of automation: `idle` when a run is shown and nothing is running.
    pub fn drive(
        &mut self,
        ctx: &egui::Context,
        idle: bool,
        screenshots: &ScreenshotSlot,
        viewport: &mut Viewport,
        inputs: Option<&Inputs>,
    ) {
        match self.step.take() {
            Some(Step::WaitingForRun { path, frames_shown }) => {
                // A few frames after the run is shown, so that the view is drawn.
                if idle && frames_shown >= 3 {
                    screenshots.request(ctx);
                    self.step = Some(Step::WaitingForImage { path });
                } else {
                    let frames_shown = if idle { frames_shown + 1 } else { 0 };
                    self.step = Some(Step::WaitingForRun { path, frames_shown });
                }
                ctx.request_repaint();
            }
            Some(Step::WaitingForImage { path }) => match screenshots.take() {
                Some(image) => {
                    match export::save_png(&path, &image, None) {
                        Ok(()) => eprintln!("wrote {}", path.display()),
                        Err(e) => {
                            eprintln!("error: cannot write {}: {e}", path.display());
                            self.set_exit_code(1);
                        }
                    }
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
                None => {
                    self.step = Some(Step::WaitingForImage { path });
                    ctx.request_repaint_after(Duration::from_millis(20));
                }
            },
            Some(Step::Measuring { frames, mut stamps }) => {
                if idle {
                    stamps.push(Instant::now());
                    viewport.camera.orbit(0.02, 0.0);
                }
                if stamps.len() > frames as usize {
                    report_frame_times(&stamps, viewport, inputs);
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                } else {
                    self.step = Some(Step::Measuring { frames, stamps });
                }
                ctx.request_repaint();
            }
            None => {}
        }
    }
}

/// Prints the median, min and max of the frame times between `stamps`.
fn report_frame_times(stamps: &[Instant], viewport: &Viewport, inputs: Option<&Inputs>) {
    let mut ms: Vec<f64> = stamps
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64() * 1e3)
        .collect();
    if ms.is_empty() {
        return;
    }
    ms.sort_by(f64::total_cmp);
    let (faces, name) = inputs.map_or((0, ""), |i| (i.mesh.face_count(), i.mesh_name.as_str()));
    let size = viewport.last_frame.as_ref().map_or([0, 0], |f| f.size);
    println!(
        "frame time over {} orbiting frames: median {:.1} ms, min {:.1} ms, max {:.1} ms ({name}, {faces} faces, viewport {}×{} px)",
        ms.len(),
        ms[ms.len() / 2],
        ms[0],
        ms[ms.len() - 1],
        size[0],
        size[1]
    );
}
