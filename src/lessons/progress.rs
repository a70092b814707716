//! Progress reporting, Cancel and Stop for long lesson runs.
//!
//! The two ways to end a run early, defined once for every job:
//! - **Cancel** discards: the run returns [`LessonError::Cancelled`] at its next check,
//!   and whatever was shown before stays (marked as not matching the parameters).
//! - **Stop** keeps what the run has so far: a lesson that can stop
//!   ([`Lesson::can_stop`](super::Lesson::can_stop)) finishes at its next check with a
//!   result marked "stopped early" (the iterations done, a partial sweep, a partly
//!   trained model). A lesson that cannot stop ignores it and runs to the end.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::platform::Instant;

/// The least time between two intermediate outcomes a run hands on: building and
/// drawing one competes with the run itself (two a second is live enough).
pub const PUBLISH_INTERVAL: Duration = Duration::from_millis(500);

use super::LessonError;

/// The callback type that receives `(fraction in [0, 1], message)`.
pub type ProgressFn = dyn Fn(f64, &str) + Send + Sync;

/// The callback type that receives an intermediate outcome of a long run.
pub type PublishFn = dyn Fn(super::Outcome) + Send + Sync;

/// Handed to [`Lesson::run`](super::Lesson::run): report progress, honour cancel, and
/// hand on intermediate outcomes (a model being trained) to whoever shows them.
#[derive(Clone, Default)]
pub struct Progress {
    cancel: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    report: Option<Arc<ProgressFn>>,
    publish: Option<Arc<PublishFn>>,
    /// When the last intermediate outcome was handed on.
    published_at: Arc<Mutex<Option<Instant>>>,
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Progress")
            .field("cancelled", &self.is_cancelled())
            .finish_non_exhaustive()
    }
}

impl Progress {
    /// A progress that reports to `report` and can be cancelled through `cancel`.
    pub fn new(cancel: Arc<AtomicBool>, report: Arc<ProgressFn>) -> Self {
        Self {
            cancel,
            stop: Arc::default(),
            report: Some(report),
            publish: None,
            published_at: Arc::default(),
        }
    }

    /// A progress for one part of a larger job (one run of a sweep): it shares this
    /// one's cancel and stop but reports nothing and publishes nothing (the job
    /// reports for its parts as a whole).
    #[must_use]
    pub fn quiet_part(&self) -> Self {
        Self {
            cancel: Arc::clone(&self.cancel),
            stop: Arc::clone(&self.stop),
            report: None,
            publish: None,
            published_at: Arc::default(),
        }
    }

    /// The same, handing intermediate outcomes to `publish` (the GUI shows them while
    /// the run goes on; the CLI does not listen).
    #[must_use]
    pub fn with_publish(mut self, publish: Arc<PublishFn>) -> Self {
        self.publish = Some(publish);
        self
    }

    /// Whether anyone listens for intermediate outcomes (else a lesson need not build
    /// them).
    pub fn wants_intermediate(&self) -> bool {
        self.publish.is_some()
    }

    /// Whether an intermediate outcome is due: someone listens, and none was handed on
    /// in the last half second, `PUBLISH_INTERVAL` (a run builds one only then).
    pub fn publish_due(&self) -> bool {
        self.wants_intermediate()
            && self
                .published_at
                .lock()
                .map_or(true, |t| t.is_none_or(|t| t.elapsed() >= PUBLISH_INTERVAL))
    }

    /// Hands on an intermediate outcome (dropped when nobody listens).
    pub fn publish(&self, outcome: super::Outcome) {
        if let Some(p) = &self.publish {
            if let Ok(mut t) = self.published_at.lock() {
                *t = Some(Instant::now());
            }
            p(outcome);
        }
    }

    /// The same, with `stop` as the Stop flag.
    #[must_use]
    pub fn with_stop(mut self, stop: Arc<AtomicBool>) -> Self {
        self.stop = stop;
        self
    }

    /// Whether Stop was asked for: finish now with what there is.
    pub fn is_stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Asks the run to stop early and keep what it has.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Reports a fraction done and what is happening.
    pub fn report(&self, fraction: f64, message: &str) {
        if let Some(r) = &self.report {
            r(fraction.clamp(0.0, 1.0), message);
        }
    }

    /// Runs `work`, a phase that cannot report its own progress (a dense eigen-solve),
    /// while the fraction rises from `span.0` towards `span.1` at the pace of its
    /// estimate `estimate_secs`: every 250 ms, `elapsed / estimate` of the span, never
    /// past 95 % of it until the phase is done. The message says it is estimated.
    /// Without a listener, or without threads (the web page), it only runs `work`.
    pub fn estimated<T: Send>(
        &self,
        span: (f64, f64),
        estimate_secs: f64,
        message: &str,
        work: impl FnOnce() -> T + Send,
    ) -> T {
        // Without a listener, or in the web page (no thread to tick beside the work,
        // and no frame is drawn until it ends), it only runs `work`.
        let Some(report) = self.report.as_ref().filter(|_| crate::platform::THREADS) else {
            return work();
        };
        let (from, to) = span;
        let text = format!("{message} (progress estimated)");
        report(from.clamp(0.0, 1.0), &text);
        let done = AtomicBool::new(false);
        let start = Instant::now();
        let estimate = estimate_secs.max(0.1);
        std::thread::scope(|scope| {
            scope.spawn(|| {
                while !done.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(250));
                    if done.load(Ordering::Relaxed) {
                        break;
                    }
                    let share = (start.elapsed().as_secs_f64() / estimate).min(0.95);
                    report((from + (to - from) * share).clamp(0.0, 1.0), &text);
                }
            });
            let value = work();
            done.store(true, Ordering::Relaxed);
            report(to.clamp(0.0, 1.0), message);
            value
        })
    }

    /// Whether cancellation was asked for.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Asks for cancellation.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// `Err(Cancelled)` once cancellation was asked for.
    pub fn check(&self) -> Result<(), LessonError> {
        if self.is_cancelled() {
            Err(LessonError::Cancelled)
        } else {
            Ok(())
        }
    }
}
