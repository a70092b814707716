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
    /// Timing whole runs in the window: each finished run's seconds, until `runs`.
    TimingRuns {
        runs: usize,
        times: Arc<Mutex<Vec<f64>>>,
    },
}

/// The `--screenshot` / `--frame-stats` driver, and the exit status it records.
#[derive(Debug)]
pub struct Automation {
    step: Option<Step>,
    /// Where on a motion's timeline the screenshot is taken.
    at: Option<super::TimelineAt>,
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
            at: None,
            exit_code: Arc::new(Mutex::new(0)),
        }
    }

    /// The same, taking the screenshot at `at` on a motion's timeline.
    #[must_use]
    pub fn at(mut self, at: Option<super::TimelineAt>) -> Self {
        self.at = at;
        self
    }

    /// The driver that times `runs` runs of the lesson in the window (`geolab bench
    /// gui`), putting each run's seconds into `times`, then closes it.
    pub fn timing_runs(runs: usize, times: Arc<Mutex<Vec<f64>>>) -> Self {
        Self {
            step: Some(Step::TimingRuns {
                runs: runs.max(1),
                times,
            }),
            at: None,
            exit_code: Arc::new(Mutex::new(0)),
        }
    }

    /// A whole run of `secs` finished on screen: while timing runs, records it, and
    /// says whether to run again (else closes the window once all are in).
    pub fn run_finished(&mut self, ctx: &egui::Context, secs: f64) -> bool {
        let Some(Step::TimingRuns { runs, times }) = &self.step else {
            return false;
        };
        let done = times.lock().map_or(*runs, |mut t| {
            t.push(secs);
            t.len()
        });
        if done >= *runs {
            self.step = None;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            false
        } else {
            true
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

    /// Whether it measures frame times (`--frame-stats`): they are taken while a sweep
    /// runs (its cost to the window), where a screenshot waits for the sweep.
    pub fn measures_frames(&self) -> bool {
        matches!(self.step, Some(Step::Measuring { .. }))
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
                // The timeline where it was asked, once the run is shown.
                if idle
                    && frames_shown == 1
                    && let (Some(at), Some(animation)) = (self.at, &viewport.animation)
                {
                    viewport.playing = false;
                    viewport.time_secs = match at {
                        super::TimelineAt::Start => 0.0,
                        super::TimelineAt::Contact => animation.initial_secs,
                        super::TimelineAt::End => animation.duration_secs,
                    };
                }
                // A few frames after the run is shown, so that the view is drawn.
                if idle && frames_shown >= 3 {
                    screenshots.request(ctx);
                    self.step = Some(Step::WaitingForImage { path });
                    ctx.request_repaint();
                } else {
                    let frames_shown = if idle { frames_shown + 1 } else { 0 };
                    self.step = Some(Step::WaitingForRun { path, frames_shown });
                    // While the run goes on, the window's own pace (a frame at every
                    // spin would take the run's cores); once it is shown, at once.
                    if idle {
                        ctx.request_repaint();
                    } else {
                        ctx.request_repaint_after(Duration::from_millis(250));
                    }
                }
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
            // Runs finish on their own; the app reports each (`run_finished`).
            Some(timing @ Step::TimingRuns { .. }) => self.step = Some(timing),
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
