//! Background jobs: every lesson run and mesh load happens on a named thread; the UI
//! polls for results and never blocks. Starting a job supersedes (cancels) the one
//! running, and a superseded job's result is dropped.
//!
//! The web page has no threads ([`crate::platform::THREADS`]): there a job runs on the
//! page's thread from the second poll after it starts, so that the frame that started
//! it is drawn first (the panel says the run is going). A job given in steps
//! ([`JobSlot::start_steps`]: a sweep, one run a step) takes a slice of each frame
//! there, [`STEP_BUDGET`], so the page draws, shows progress and can cancel between
//! steps; a job of one piece holds the page until it ends.

use crate::platform::Instant;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, Mutex};

use crate::lessons::{Inputs, Lesson, LessonError, Outcome, Params, Progress};
use crate::mesh::{MeshError, TriMesh, load_mesh, parse_obj};

/// A finished run as the app shows it: what it was computed from, what came out, and
/// the timings of its repeats.
#[derive(Clone)]
pub struct ShownRun {
    /// The lesson that ran.
    pub lesson: Arc<dyn Lesson>,
    /// What it ran on (the mesh and its name).
    pub inputs: Inputs,
    /// The parameters it ran with.
    pub params: Params,
    /// The outcome of the last repeat.
    pub outcome: Outcome,
    /// Each timing phase's seconds over all repeats (one entry per repeat).
    pub repeat_timings: Vec<(&'static str, Vec<f64>)>,
    /// Wall-clock seconds of the whole job.
    pub elapsed_secs: f64,
    /// Wall-clock seconds of one run (the job's over its repeats).
    pub run_secs: f64,
    /// Whether the run's time says nothing about a whole run: it re-drew from a
    /// previous run's results ([`Outcome::reused`]), or it was stopped early.
    pub partial_time: bool,
}

/// What a finished lesson job hands back: the run, or why there is none.
pub type RunResult = Result<ShownRun, LessonError>;

/// A job's thread ended without a result (it panicked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the {0} job stopped unexpectedly (an internal error); please report it")]
pub struct JobDied(pub &'static str);

/// In the web page, how long a stepped job may run in one frame before the page draws
/// again (at least one step runs per frame): the frames of a running sweep come at
/// about 5 a second, and most of the time goes to its runs (at 40 ms the Sweep view's
/// drawing took more than half of a 400-run sweep's 43 s in headless Chromium).
pub const STEP_BUDGET: std::time::Duration = std::time::Duration::from_millis(150);

/// A job's next step, run on the polling thread: true once the job has finished.
type Step = Box<dyn FnMut() -> bool + Send>;

/// A running job: its cancel flag, its latest progress, and where its result arrives.
struct Running<T> {
    cancel: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    progress: Arc<Mutex<(f64, String)>>,
    /// The latest intermediate outcome the job published, not yet taken.
    latest: Arc<Mutex<Option<Outcome>>>,
    receiver: Receiver<T>,
    /// Without threads: the job's next step, and whether it was polled once (the poll
    /// that may come before the frame that shows it).
    deferred: Option<(Step, bool)>,
}

/// One slot for one kind of job: at most one runs at a time; a new one supersedes it.
pub struct JobSlot<T> {
    running: Option<Running<T>>,
    counter: u64,
    name: &'static str,
    /// Whether jobs get a thread of their own (all but the web page's slots).
    threads: bool,
}

impl<T: Send + 'static> JobSlot<T> {
    /// A slot whose threads are named `geolab-NAME-N`.
    pub fn new(name: &'static str) -> Self {
        Self::with_threads(name, crate::platform::THREADS)
    }

    /// A slot that runs its jobs on the polling thread, as the web page does (tested on
    /// the desktop through this).
    fn with_threads(name: &'static str, threads: bool) -> Self {
        Self {
            running: None,
            counter: 0,
            name,
            threads,
        }
    }

    /// Starts `work` on a new thread, cancelling the job that was running. `repaint`
    /// is called when progress is reported and when the result is ready.
    pub fn start(
        &mut self,
        repaint: impl Fn() + Send + Sync + 'static,
        work: impl FnOnce(&Progress) -> T + Send + 'static,
    ) -> std::io::Result<()> {
        let mut work = Some(work);
        self.start_steps(repaint, move |progress| work.take().map(|w| w(progress)))
    }

    /// Starts a job given in steps: `step` is called until it returns the result, on a
    /// new thread one after the other, or in the web page a few each frame
    /// ([`STEP_BUDGET`]). It cancels the job that was running; `repaint` is called when
    /// progress is reported and when the result is ready.
    pub fn start_steps(
        &mut self,
        repaint: impl Fn() + Send + Sync + 'static,
        mut step: impl FnMut(&Progress) -> Option<T> + Send + 'static,
    ) -> std::io::Result<()> {
        self.cancel();
        self.counter += 1;
        let cancel = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let progress_state = Arc::new(Mutex::new((0.0, String::from("starting"))));
        let (sender, receiver) = channel();
        let repaint = Arc::new(repaint);
        let (state, wake) = (Arc::clone(&progress_state), Arc::clone(&repaint));
        let latest = Arc::new(Mutex::new(None));
        let (slot, wake_too) = (Arc::clone(&latest), Arc::clone(&repaint));
        let progress = Progress::new(
            Arc::clone(&cancel),
            Arc::new(move |fraction, message: &str| {
                if let Ok(mut s) = state.lock() {
                    *s = (fraction, message.to_owned());
                }
                wake();
            }),
        )
        .with_stop(Arc::clone(&stop))
        .with_publish(Arc::new(move |outcome| {
            // Only the newest matters: one the UI has not taken yet is replaced.
            if let Ok(mut s) = slot.lock() {
                *s = Some(outcome);
            }
            wake_too();
        }));
        // Without threads the frame that shows the job as running comes first, and
        // the next frames must come for the next steps.
        let wake_each_step = !self.threads;
        if wake_each_step {
            repaint();
        }
        let mut job = move || match step(&progress) {
            Some(result) => {
                // The receiver is gone when the job was superseded: nothing to do.
                let _ = sender.send(result);
                repaint();
                true
            }
            None => {
                if wake_each_step {
                    repaint();
                }
                false
            }
        };
        let deferred: Option<(Step, bool)> = if self.threads {
            std::thread::Builder::new()
                .name(format!("geolab-{}-{}", self.name, self.counter))
                .spawn(move || while !job() {})?;
            None
        } else {
            Some((Box::new(job), false))
        };
        self.running = Some(Running {
            cancel,
            stop,
            progress: progress_state,
            latest,
            receiver,
            deferred,
        });
        Ok(())
    }

    /// Asks the running job to stop and forgets it.
    pub fn cancel(&mut self) {
        if let Some(r) = self.running.take() {
            r.cancel.store(true, Ordering::Relaxed);
        }
    }

    /// Asks the running job to stop early and hand back what it has (a job that cannot
    /// stop runs to its end).
    pub fn stop(&self) {
        if let Some(r) = &self.running {
            r.stop.store(true, Ordering::Relaxed);
        }
    }

    /// Whether a job is running.
    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    /// The running job's latest progress.
    pub fn progress(&self) -> Option<(f64, String)> {
        let r = self.running.as_ref()?;
        r.progress.lock().ok().map(|p| p.clone())
    }

    /// The newest intermediate outcome the running job published since the last call.
    pub fn take_intermediate(&self) -> Option<Outcome> {
        self.running.as_ref()?.latest.lock().ok()?.take()
    }

    /// The result, once the job has finished; `Err` when its thread died without one
    /// (a panic: a bug, reported rather than waited for forever).
    pub fn poll(&mut self) -> Option<Result<T, JobDied>> {
        let r = self.running.as_mut()?;
        if let Some((job, polled)) = &mut r.deferred {
            // The first poll may come in the frame that started the job, before it is
            // drawn; the second is in a later frame, after that one was shown.
            if !std::mem::replace(polled, true) {
                return None;
            }
            let start = crate::platform::Instant::now();
            loop {
                if job() {
                    r.deferred = None;
                    break;
                }
                if start.elapsed() >= STEP_BUDGET {
                    // The rest in later frames: the job's progress asks for them.
                    return None;
                }
            }
        }
        match r.receiver.try_recv() {
            Ok(result) => {
                self.running = None;
                Some(Ok(result))
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.running = None;
                Some(Err(JobDied(self.name)))
            }
        }
    }
}

/// Runs `lesson` `repeats` times (≥ 1) and gathers the timings of every repeat.
pub fn run_lesson_job(
    lesson: Arc<dyn Lesson>,
    mut inputs: Inputs,
    params: Params,
    repeats: usize,
    progress: &Progress,
) -> RunResult {
    let start = Instant::now();
    let mut repeat_timings: Vec<(&'static str, Vec<f64>)> = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let outcome = crate::lessons::run_experiment(lesson.as_ref(), &inputs, &params, progress)?;
        // Stop ends the repeats too: this run's result is kept, no later repeat runs
        // (it would stop at once) and its timings, partial, are not counted.
        if progress.is_stop_requested() {
            last = Some(outcome);
            break;
        }
        for t in &outcome.timings {
            match repeat_timings.iter_mut().find(|(n, _)| *n == t.name) {
                Some((_, v)) => v.push(t.secs),
                None => repeat_timings.push((t.name, vec![t.secs])),
            }
        }
        last = Some(outcome);
    }
    let outcome = last.ok_or(LessonError::Cancelled)?;
    let elapsed_secs = start.elapsed().as_secs_f64();
    // A stopped run says nothing about how long a whole run takes.
    let partial_time = outcome.reused || progress.is_stop_requested();
    // The shown run must not keep the run before it alive.
    inputs.previous = None;
    inputs.reuse = false;
    Ok(ShownRun {
        lesson,
        inputs,
        params,
        outcome,
        repeat_timings,
        elapsed_secs,
        run_secs: elapsed_secs / repeats.max(1) as f64,
        partial_time,
    })
}

/// A mesh loaded in the background: its spec and the mesh or the error.
pub struct MeshResult {
    /// What was asked (`builtin:…` or a path).
    pub spec: String,
    /// The mesh, or why it could not be loaded.
    pub mesh: Result<TriMesh, MeshError>,
}

/// Loads `spec` (for a [`JobSlot`]).
pub fn load_mesh_job(spec: String) -> MeshResult {
    let mesh = load_mesh(&spec);
    MeshResult { spec, mesh }
}

/// Reads the OBJ file `name` from its `bytes` (a file the browser handed over).
pub fn parse_mesh_job(name: String, bytes: &[u8]) -> MeshResult {
    let mesh = parse_obj(bytes, std::path::Path::new(&name));
    MeshResult { spec: name, mesh }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn wait<T: Send + 'static>(slot: &mut JobSlot<T>) -> Option<T> {
        for _ in 0..500 {
            if let Some(r) = slot.poll() {
                return r.ok();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }

    #[test]
    fn a_new_job_supersedes_the_running_one() {
        let mut slot: JobSlot<u32> = JobSlot::new("test");
        slot.start(
            || {},
            |p: &Progress| {
                while !p.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(1));
                }
                1
            },
        )
        .unwrap();
        slot.start(|| {}, |_: &Progress| 2).unwrap();
        assert_eq!(wait(&mut slot), Some(2));
        assert!(!slot.is_running());
    }

    #[test]
    fn a_panicking_job_is_reported() {
        let mut slot: JobSlot<u32> = JobSlot::new("boom");
        slot.start(|| {}, |_: &Progress| -> u32 { panic!("deliberate") })
            .unwrap();
        let start = Instant::now();
        loop {
            if let Some(r) = slot.poll() {
                assert_eq!(r, Err(JobDied("boom")));
                break;
            }
            assert!(start.elapsed() < Duration::from_secs(5));
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    #[test]
    fn without_threads_a_job_runs_at_its_second_poll() {
        let mut slot: JobSlot<u32> = JobSlot::with_threads("web", false);
        let woken = Arc::new(AtomicBool::new(false));
        let wake = Arc::clone(&woken);
        slot.start(
            move || wake.store(true, Ordering::Relaxed),
            |_: &Progress| 7,
        )
        .unwrap();
        // Started and asking for the frame that shows it; not run yet.
        assert!(woken.load(Ordering::Relaxed) && slot.is_running());
        assert!(slot.poll().is_none());
        assert!(slot.is_running());
        assert_eq!(slot.poll(), Some(Ok(7)));
        assert!(!slot.is_running() && slot.poll().is_none());
        // A job superseded before it ran never runs.
        let ran = Arc::new(AtomicBool::new(false));
        let ran_too = Arc::clone(&ran);
        slot.start(
            || {},
            move |_: &Progress| {
                ran_too.store(true, Ordering::Relaxed);
                1
            },
        )
        .unwrap();
        slot.start(|| {}, |_: &Progress| 2).unwrap();
        assert_eq!((slot.poll(), slot.poll()), (None, Some(Ok(2))));
        assert!(!ran.load(Ordering::Relaxed));
    }

    /// A job's steps of 60 ms each, counted; the count is the result once it reaches
    /// `done_at` (never without one).
    fn slow_steps(
        done_at: Option<u32>,
    ) -> (
        Arc<std::sync::atomic::AtomicU32>,
        impl FnMut(&Progress) -> Option<u32> + Send + 'static,
    ) {
        let steps = Arc::new(std::sync::atomic::AtomicU32::new(0));
        let counted = Arc::clone(&steps);
        let step = move |_: &Progress| {
            std::thread::sleep(Duration::from_millis(60));
            let done = counted.fetch_add(1, Ordering::Relaxed) + 1;
            (Some(done) == done_at).then_some(done)
        };
        (steps, step)
    }

    #[test]
    fn without_threads_a_stepped_job_runs_a_slice_a_poll_and_can_be_cancelled() {
        let mut slot: JobSlot<u32> = JobSlot::with_threads("web", false);
        // Each step takes 60 ms: three fit in the 150 ms budget of one poll (the third
        // ends past it), and the job's 8 steps take three polls after the first.
        let (steps, step) = slow_steps(Some(8));
        slot.start_steps(|| {}, step).unwrap();
        assert!(slot.poll().is_none());
        assert_eq!(
            steps.load(Ordering::Relaxed),
            0,
            "the first poll only draws"
        );
        assert!(slot.poll().is_none());
        let after_one = steps.load(Ordering::Relaxed);
        assert!((1..8).contains(&after_one), "{after_one} steps in one poll");
        let mut polls = 1;
        let result = loop {
            polls += 1;
            if let Some(r) = slot.poll() {
                break r;
            }
            assert!(polls < 20);
        };
        assert_eq!(result, Ok(8));
        assert!(polls >= 3, "the steps were spread over {polls} polls");
        // Cancelled between two polls: no later step runs.
        let (steps, step) = slow_steps(None);
        slot.start_steps(|| {}, step).unwrap();
        let _ = (slot.poll(), slot.poll());
        let ran = steps.load(Ordering::Relaxed);
        slot.cancel();
        assert!(slot.poll().is_none() && !slot.is_running());
        assert_eq!(steps.load(Ordering::Relaxed), ran);
    }

    #[test]
    fn a_stepped_job_on_a_thread_runs_its_steps_to_the_end() {
        let mut slot: JobSlot<u32> = JobSlot::new("steps");
        let mut n = 0;
        slot.start_steps(
            || {},
            move |_: &Progress| {
                n += 1;
                (n == 50).then_some(n)
            },
        )
        .unwrap();
        assert_eq!(wait(&mut slot), Some(50));
    }

    #[test]
    fn jobs_run_on_named_threads() {
        let mut slot: JobSlot<String> = JobSlot::new("probe");
        slot.start(
            || {},
            |_: &Progress| std::thread::current().name().unwrap_or("").to_owned(),
        )
        .unwrap();
        assert_eq!(wait(&mut slot).as_deref(), Some("geolab-probe-1"));
    }
}
