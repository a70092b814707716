//! Progress reporting, Cancel and Stop for long lesson runs.
//!
//! The two ways to end a run early, defined once for every job:
//! - **Cancel** discards: the run returns [`LessonError::Cancelled`] at its next check,
//!   and whatever was shown before stays (marked as not matching the parameters).
//! - **Stop** keeps what the run has so far: a lesson that can stop
//!   ([`Lesson::can_stop`](super::Lesson::can_stop)) finishes at its next check with a
//!   result marked "stopped early" (the iterations done, a partial sweep, a partly
//!   trained model). A lesson that cannot stop ignores it and runs to the end.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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

    /// Hands on an intermediate outcome (dropped when nobody listens).
    pub fn publish(&self, outcome: super::Outcome) {
        if let Some(p) = &self.publish {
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
