//! Progress reporting and cancellation for long lesson runs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::LessonError;

/// The callback type that receives `(fraction in [0, 1], message)`.
pub type ProgressFn = dyn Fn(f64, &str) + Send + Sync;

/// Handed to [`Lesson::run`](super::Lesson::run): report progress, honour cancel.
#[derive(Clone, Default)]
pub struct Progress {
    cancel: Arc<AtomicBool>,
    report: Option<Arc<ProgressFn>>,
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
            report: Some(report),
        }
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
