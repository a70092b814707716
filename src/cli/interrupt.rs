//! Ctrl-C on the command line: every command stops cleanly with exit status 130. A
//! lesson run or a sweep is cancelled through its [`Progress`] (the sweep keeps its
//! finished rows, as it does on any failure); a command with nothing to cancel (the
//! SDF engine's passes) ends at once, before writing, so that its outputs are either
//! complete or absent (they are written atomically). A second Ctrl-C always ends at
//! once.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::lessons::Progress;

/// The exit status after Ctrl-C (128 + SIGINT).
pub const INTERRUPTED_STATUS: u8 = 130;

struct State {
    /// Set by Ctrl-C; handed to the commands' progress as their cancel flag.
    cancel: Arc<AtomicBool>,
    /// How many cancellable jobs are running (Ctrl-C waits for them to stop).
    cancellable: AtomicUsize,
}

fn state() -> &'static State {
    static STATE: OnceLock<State> = OnceLock::new();
    STATE.get_or_init(|| State {
        cancel: Arc::default(),
        cancellable: AtomicUsize::new(0),
    })
}

/// Installs the handler (once; a failure to install leaves the default behaviour).
pub fn install() {
    let _ = ctrlc::set_handler(|| {
        let s = state();
        let again = s.cancel.swap(true, Ordering::SeqCst);
        if again || s.cancellable.load(Ordering::SeqCst) == 0 {
            eprintln!("\ninterrupted");
            std::process::exit(i32::from(INTERRUPTED_STATUS));
        }
        eprintln!("\ninterrupted: stopping (Ctrl-C again to quit at once)");
    });
}

/// Whether Ctrl-C was pressed.
pub fn interrupted() -> bool {
    state().cancel.load(Ordering::SeqCst)
}

/// A cancellable job for as long as the guard lives: Ctrl-C cancels `progress`'s runs
/// instead of ending the process.
pub struct Cancellable(());

impl Cancellable {
    /// Registers a job; its progress is `with_report` given the Ctrl-C cancel flag.
    pub fn new(with_report: impl FnOnce(Arc<AtomicBool>) -> Progress) -> (Self, Progress) {
        let s = state();
        s.cancellable.fetch_add(1, Ordering::SeqCst);
        (Self(()), with_report(Arc::clone(&s.cancel)))
    }
}

impl Drop for Cancellable {
    fn drop(&mut self) {
        state().cancellable.fetch_sub(1, Ordering::SeqCst);
    }
}
