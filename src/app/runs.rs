//! The lab's job lifecycle, defined once: each lesson keeps its own runs.
//!
//! A job is *running* (with its progress and, for a long run, its newest
//! *intermediate* outcome, shown marked as such and never as a finished run), then
//! *finished* (the result on screen until a newer one finishes), *cancelled* or
//! *failed*: the last two leave the previous finished run on screen, marked. A lesson
//! the student leaves keeps its job going and its result; coming back shows them
//! without running anything again.

use crate::platform::Instant;
use std::sync::Arc;

use super::jobs::{self, JobSlot, RunResult, ShownRun};
use crate::lessons::{Inputs, Lesson, LessonError, LessonState, Params};

/// How the last job that did not finish ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobEnd {
    /// The student pressed Cancel.
    Cancelled,
    /// The run gave an error (the message), or could not start.
    Failed(String),
}

/// What one poll of a lesson's job brought.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunEvent {
    /// A newer intermediate outcome of the running job.
    Intermediate,
    /// The job finished: its run is the finished one now.
    Finished,
    /// The job ended without a result (the message): the finished run stays.
    Failed(String),
}

/// What a job computes from: shown beside its intermediate outcomes.
struct JobSpec {
    lesson: Arc<dyn Lesson>,
    inputs: Inputs,
    params: Params,
}

/// One lesson's runs: the job slot, the last finished run, the running job's newest
/// intermediate outcome, how the last unfinished job ended, and the run waiting for
/// the parameters to settle.
pub struct LessonRuns {
    slot: JobSlot<RunResult>,
    finished: Option<ShownRun>,
    live: Option<ShownRun>,
    job: Option<JobSpec>,
    ended: Option<JobEnd>,
    /// When the running job started, and the lesson's estimate of its seconds.
    clock: Option<(Instant, Option<f64>)>,
    /// When the parameters last changed, while a debounced run waits.
    pub pending: Option<Instant>,
    /// A display parameter changed while a run that can stop was going on: re-draw
    /// once it has finished, instead of cancelling it (training is not thrown away).
    pub redraw_after: bool,
}

impl LessonRuns {
    /// No run yet.
    pub fn new() -> Self {
        Self {
            slot: JobSlot::new("run"),
            finished: None,
            live: None,
            job: None,
            ended: None,
            clock: None,
            pending: None,
            redraw_after: false,
        }
    }

    /// Starts `repeats` runs of `lesson` on `inputs` with `params`, superseding the
    /// running job. With `reuse`, the lesson may reuse the finished run's results on
    /// the same mesh where the parameters they depend on are unchanged (an automatic
    /// run); without, it computes everything afresh (Run, Repeat).
    pub fn start(
        &mut self,
        repaint: impl Fn() + Send + Sync + 'static,
        lesson: Arc<dyn Lesson>,
        mut inputs: Inputs,
        params: Params,
        (repeats, reuse): (usize, bool),
    ) {
        self.pending = None;
        self.redraw_after = false;
        self.live = None;
        self.ended = None;
        inputs.previous = self.previous_state(lesson.id(), &inputs);
        inputs.reuse = reuse && inputs.previous.is_some();
        let estimate = lesson
            .estimated_secs(&inputs, &params)
            .map(|s| s * repeats as f64);
        self.clock = Some((Instant::now(), estimate));
        let mut shown_inputs = inputs.clone();
        shown_inputs.previous = None;
        shown_inputs.reuse = false;
        self.job = Some(JobSpec {
            lesson: Arc::clone(&lesson),
            inputs: shown_inputs,
            params: params.clone(),
        });
        let started = self.slot.start(repaint, move |progress| {
            jobs::run_lesson_job(lesson, inputs, params, repeats, progress)
        });
        if let Err(e) = started {
            self.job = None;
            self.ended = Some(JobEnd::Failed(format!(
                "cannot start a thread for the run: {e}"
            )));
        }
    }

    /// Whether a run of `lesson` with `params` on `inputs` only re-draws the finished
    /// run: the same lesson and mesh, a state to draw from, and no parameter but the
    /// display ones changed (another step, seed or width trains anew).
    pub fn only_redraws(&self, lesson: &dyn Lesson, inputs: &Inputs, params: &Params) -> bool {
        let Some(finished) = self.finished.as_ref() else {
            return false;
        };
        self.previous_state(lesson.id(), inputs).is_some()
            && lesson
                .params()
                .iter()
                .filter(|p| !p.display_only)
                .all(|p| params.get(p.id) == finished.params.get(p.id))
    }

    /// The finished run's state, when it is `lesson`'s on the same mesh (what a new run
    /// may reuse: a tree, a trained model).
    fn previous_state(&self, lesson: &str, inputs: &Inputs) -> Option<LessonState> {
        self.finished
            .as_ref()
            .filter(|s| s.lesson.id() == lesson && Arc::ptr_eq(&s.inputs.mesh, &inputs.mesh))
            .and_then(|s| s.outcome.state.clone())
    }

    /// The student's Cancel: the job stops, its intermediate outcome goes, and the
    /// finished run stays on screen, marked as such.
    pub fn cancel(&mut self) {
        if self.slot.is_running() {
            self.ended = Some(JobEnd::Cancelled);
        }
        self.drop_job();
    }

    /// The running job computes from stale parameters: it stops, and no mark is left
    /// (the next run is on its way).
    pub fn supersede(&mut self) {
        self.drop_job();
        self.ended = None;
    }

    fn drop_job(&mut self) {
        self.slot.cancel();
        self.live = None;
        self.job = None;
        self.redraw_after = false;
    }

    /// Asks the running job to finish now with what it has (a run that can stop).
    pub fn stop(&self) {
        self.slot.stop();
    }

    /// Records a failure that is not a job's (a step whose preset cannot apply).
    pub fn fail(&mut self, message: String) {
        self.ended = Some(JobEnd::Failed(message));
    }

    /// Takes what the job produced since the last poll.
    pub fn poll(&mut self) -> Option<RunEvent> {
        match self.slot.poll() {
            Some(Ok(Ok(run))) => {
                self.job = None;
                self.live = None;
                self.ended = None;
                self.finished = Some(run);
                return Some(RunEvent::Finished);
            }
            Some(Ok(Err(e))) => return Some(self.failed(e.to_string())),
            Some(Err(died)) => return Some(self.failed(died.to_string())),
            None => {}
        }
        let outcome = self.slot.take_intermediate()?;
        let job = self.job.as_ref()?;
        self.live = Some(ShownRun {
            lesson: Arc::clone(&job.lesson),
            inputs: job.inputs.clone(),
            params: job.params.clone(),
            outcome,
            repeat_timings: Vec::new(),
            elapsed_secs: 0.0,
            run_secs: 0.0,
            partial_time: true,
        });
        Some(RunEvent::Intermediate)
    }

    fn failed(&mut self, message: String) -> RunEvent {
        self.job = None;
        self.live = None;
        // A run that cancelled itself (through its Progress) is a cancel, not an error.
        if message == LessonError::Cancelled.to_string() {
            self.ended = Some(JobEnd::Cancelled);
        } else {
            self.ended = Some(JobEnd::Failed(message.clone()));
        }
        RunEvent::Failed(message)
    }

    /// The run on screen: the running job's intermediate outcome while there is one,
    /// else the last finished run.
    pub fn shown(&self) -> Option<&ShownRun> {
        self.live.as_ref().or(self.finished.as_ref())
    }

    /// The last finished run.
    pub fn finished(&self) -> Option<&ShownRun> {
        self.finished.as_ref()
    }

    /// Whether the run on screen is an intermediate outcome of the running job.
    pub fn is_live(&self) -> bool {
        self.live.is_some()
    }

    /// How the last unfinished job ended, until a job starts or finishes.
    pub fn ended(&self) -> Option<&JobEnd> {
        self.ended.as_ref()
    }

    /// Whether a job runs.
    pub fn is_running(&self) -> bool {
        self.slot.is_running()
    }

    /// Whether a job runs or waits for the parameters to settle.
    pub fn is_busy(&self) -> bool {
        self.slot.is_running() || self.pending.is_some()
    }

    /// The running job's progress.
    pub fn progress(&self) -> Option<(f64, String)> {
        self.slot.progress()
    }

    /// The running job's seconds so far and the lesson's estimate of the whole.
    pub fn clock(&self) -> Option<(f64, Option<f64>)> {
        let (start, estimate) = self.clock.filter(|_| self.slot.is_running())?;
        Some((start.elapsed().as_secs_f64(), estimate))
    }

    /// Whether the finished run is the result of `params` on `mesh` (nothing to run).
    pub fn is_current(&self, params: &Params, mesh: &Arc<crate::mesh::TriMesh>) -> bool {
        self.finished
            .as_ref()
            .is_some_and(|f| f.params == *params && Arc::ptr_eq(&f.inputs.mesh, mesh))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lessons::{Outcome, Progress};
    use crate::mesh::procedural;
    use std::time::Duration;

    /// A lesson whose run publishes an intermediate outcome and then waits until it is
    /// cancelled, or fails, or finishes at once, by its one parameter.
    struct Scripted;

    const MODE: crate::lessons::ParamSpec = crate::lessons::ParamSpec {
        id: "mode",
        label: "mode",
        unit: "",
        kind: crate::lessons::ParamKind::Int {
            min: 0,
            max: 2,
            default: 0,
        },
        help: "0 finishes, 1 fails, 2 runs until cancelled",
        display_only: false,
    };

    impl Lesson for Scripted {
        fn id(&self) -> &'static str {
            "zz"
        }
        fn title(&self) -> &'static str {
            "scripted"
        }
        fn params(&self) -> &'static [crate::lessons::ParamSpec] {
            std::slice::from_ref(&MODE)
        }
        fn markdown(&self) -> &'static str {
            "# scripted\n"
        }
        fn check_settings(&self, _: &Params) -> Result<(), crate::lessons::ParamError> {
            Ok(())
        }
        fn estimated_secs(&self, _: &Inputs, _: &Params) -> Option<f64> {
            Some(0.0)
        }
        fn run(&self, _: &Inputs, params: &Params, p: &Progress) -> Result<Outcome, LessonError> {
            let mut o = Outcome::default();
            o.count("mode", params.int("mode")? as usize, "");
            match params.int("mode")? {
                1 => Err(LessonError::Diverged("it blew up".into())),
                2 => {
                    let mut live = Outcome::default();
                    live.count("live", 1, "");
                    p.publish(live);
                    while !p.is_cancelled() {
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    Err(LessonError::Cancelled)
                }
                _ => Ok(o),
            }
        }
    }

    fn params(mode: i64) -> Params {
        let mut p = Params::defaults(Scripted.params());
        p.set(
            "zz",
            Scripted.params(),
            "mode",
            crate::lessons::Value::Int(mode),
        )
        .unwrap();
        p
    }

    fn run(runs: &mut LessonRuns, inputs: &Inputs, mode: i64) {
        runs.start(
            || {},
            Arc::new(Scripted),
            inputs.clone(),
            params(mode),
            (1, true),
        );
    }

    fn wait(runs: &mut LessonRuns, want: impl Fn(&RunEvent) -> bool) -> RunEvent {
        for _ in 0..2000 {
            if let Some(e) = runs.poll().filter(&want) {
                return e;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        panic!("no such event");
    }

    #[test]
    fn the_finished_run_survives_a_failure_and_a_cancel() {
        let inputs = Inputs::new(procedural::cube(), "builtin:cube");
        let mut runs = LessonRuns::new();
        run(&mut runs, &inputs, 0);
        assert_eq!(wait(&mut runs, |_| true), RunEvent::Finished);
        assert!(runs.is_current(&params(0), &inputs.mesh));
        // A failure keeps it, and says why.
        run(&mut runs, &inputs, 1);
        assert!(matches!(wait(&mut runs, |_| true), RunEvent::Failed(m) if m.contains("blew up")));
        assert_eq!(runs.shown().unwrap().params, params(0));
        assert!(matches!(runs.ended(), Some(JobEnd::Failed(_))));
        // An intermediate outcome is shown while the job runs, never as finished…
        run(&mut runs, &inputs, 2);
        assert_eq!(runs.ended(), None, "a new job clears the old mark");
        wait(&mut runs, |e| *e == RunEvent::Intermediate);
        assert!(runs.is_live());
        assert_eq!(
            runs.shown().unwrap().outcome.metric_value("live"),
            Some(1.0)
        );
        assert_eq!(runs.finished().unwrap().params, params(0));
        // …and Cancel brings the finished run back, marked.
        runs.cancel();
        assert!(!runs.is_live() && !runs.is_running());
        assert_eq!(runs.ended(), Some(&JobEnd::Cancelled));
        assert_eq!(runs.shown().unwrap().params, params(0));
        // A superseded job leaves no mark.
        run(&mut runs, &inputs, 2);
        runs.supersede();
        assert_eq!(runs.ended(), None);
        assert!(!runs.is_current(&params(2), &inputs.mesh));
    }
}
