//! Automation of the window for scripts and tests: `--screenshot FILE.png` (run the
//! lesson, save the whole window, quit) and `--frame-stats N` (orbit the camera for N
//! frames and print the frame times).

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::platform::Instant;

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
    /// Orbiting and timing frames: each frame's time and whether a sweep ran then.
    Measuring {
        frames: u32,
        stamps: Vec<(Instant, bool)>,
    },
    /// Timing whole runs in the window: each finished run's seconds, until `runs`.
    // `geolab bench gui`'s: the desktop's alone.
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
    /// Whether this window was started for automation (it stays so after the last
    /// step, when the window closes and eframe asks to save).
    automated: bool,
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
            automated: step.is_some(),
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
    #[cfg_attr(
        target_arch = "wasm32",
        expect(dead_code, reason = "`geolab bench gui` is the desktop's")
    )]
    pub fn timing_runs(runs: usize, times: Arc<Mutex<Vec<f64>>>) -> Self {
        Self {
            step: Some(Step::TimingRuns {
                runs: runs.max(1),
                times,
            }),
            at: None,
            exit_code: Arc::new(Mutex::new(0)),
            automated: true,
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

    /// Whether the window was started for automation (`--screenshot`, `--frame-stats`,
    /// timing runs), before and after its last step: such a run saves no state.
    pub fn is_automated(&self) -> bool {
        self.automated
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

    /// One frame of automation: `idle` when a run is shown and nothing is running;
    /// `sweeping` is `None` without a sweep, else whether it still runs (frame times
    /// are taken while it runs, then as many again once it has finished, the same view
    /// at rest, so that the sweep's own cost is their ratio).
    pub fn drive(
        &mut self,
        ctx: &egui::Context,
        idle: bool,
        sweeping: Option<bool>,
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
                let running = sweeping == Some(true);
                if idle {
                    stamps.push((Instant::now(), running));
                    viewport.camera.orbit(0.02, 0.0);
                }
                let (during, after) = frame_times(&stamps);
                let done = match sweeping {
                    None => after.len() >= frames as usize,
                    // While it runs (or until it finishes), then the same count at rest.
                    Some(running) => {
                        (!running || during.len() >= frames as usize)
                            && after.len() >= frames as usize
                    }
                };
                if done {
                    report_frame_times(&during, &after, sweeping.is_some(), viewport, inputs);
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

/// The frame times (ms) between consecutive `stamps`: those while a sweep ran, and
/// those with none running (before it started: none; after it finished: the view at
/// rest). A frame across the sweep's end is in neither.
fn frame_times(stamps: &[(Instant, bool)]) -> (Vec<f64>, Vec<f64>) {
    let mut during = Vec::new();
    let mut after = Vec::new();
    for w in stamps.windows(2) {
        let ms = (w[1].0 - w[0].0).as_secs_f64() * 1e3;
        match (w[0].1, w[1].1) {
            (true, true) => during.push(ms),
            (false, false) => after.push(ms),
            _ => {}
        }
    }
    (during, after)
}

/// Median, min and max of `ms` (sorted in place); `None` when empty.
fn summary(ms: &mut [f64]) -> Option<(f64, f64, f64)> {
    if ms.is_empty() {
        return None;
    }
    ms.sort_by(f64::total_cmp);
    Some((ms[ms.len() / 2], ms[0], ms[ms.len() - 1]))
}

/// Prints the median, min and max of the frame times: with a sweep, those while it
/// ran, those at rest after it, and the ratio of the medians.
fn report_frame_times(
    during: &[f64],
    after: &[f64],
    with_sweep: bool,
    viewport: &Viewport,
    inputs: Option<&Inputs>,
) {
    let (faces, name) = inputs.map_or((0, ""), |i| (i.mesh.face_count(), i.mesh_name.as_str()));
    let size = viewport.last_frame.as_ref().map_or([0, 0], |f| f.size);
    let line = |what: &str, ms: &[f64]| {
        let mut ms = ms.to_vec();
        summary(&mut ms).map(|(median, min, max)| {
            println!(
                "frame time over {} orbiting frames{what}: median {median:.1} ms, min {min:.1} ms, max {max:.1} ms ({name}, {faces} faces, viewport {}×{} px)",
                ms.len(),
                size[0],
                size[1]
            );
            median
        })
    };
    if !with_sweep {
        line("", after);
        return;
    }
    let running = line(" while the sweep ran", during);
    let rest = line(" after it finished (the same view at rest)", after);
    if let (Some(running), Some(rest)) = (running, rest) {
        println!(
            "the running sweep's cost to the window: {:.2}× the frame time at rest",
            running / rest
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_split_at_the_sweeps_end() {
        let t0 = Instant::now();
        let at = |ms: u64, running: bool| (t0 + Duration::from_millis(ms), running);
        // Two frames while it runs, one across its end, two at rest.
        let stamps = [
            at(0, true),
            at(100, true),
            at(220, true),
            at(300, false),
            at(360, false),
            at(430, false),
        ];
        let (during, after) = frame_times(&stamps);
        let round = |v: Vec<f64>| v.iter().map(|x| x.round() as i64).collect::<Vec<_>>();
        assert_eq!(round(during), [100, 120]);
        assert_eq!(round(after), [60, 70]);
        let mut ms = vec![70.0, 60.0, 90.0];
        assert_eq!(summary(&mut ms), Some((70.0, 60.0, 90.0)));
        assert_eq!(summary(&mut []), None);
    }
}
