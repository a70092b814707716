//! What differs between the desktop and the web page, in one place: the clock,
//! whether a run may start threads of its own (and at which priority), and whether
//! there is a file system.
//!
//! The web page (`wasm32-unknown-unknown`, issue 27) has no `std::time::Instant` (it
//! panics there) and no threads (`std::thread::spawn` returns `Unsupported`; rayon's
//! global pool falls back to the calling thread, but an explicit pool does not build).
//! Every layer takes its clock from here, and every place that would start a thread
//! asks [`THREADS`] first and runs the same work on the calling thread when there are
//! none (the sweep's pool, which fails to build there, lets its runs use the calling
//! thread), so that no lesson, engine or panel carries a `cfg` of its own.

/// The monotonic clock: `std::time::Instant` on the desktop, `performance.now()` in a
/// browser (web-time re-exports std's type on every target that has one).
pub use web_time::Instant;

/// The wall clock (`Date.now()` in a browser), for file names and report dates.
pub use web_time::{SystemTime, UNIX_EPOCH};

/// Whether this build can start threads: false in the web page, where every run and
/// every sweep runs on the page's one thread.
pub const THREADS: bool = !cfg!(target_arch = "wasm32");

/// Whether this build has a file system: false in the web page, where what geolab
/// writes is kept in memory until it is handed to the browser as a download
/// ([`crate::take_written`]), and meshes come from the built-ins or the student's file.
pub const FILE_SYSTEM: bool = !cfg!(target_arch = "wasm32");

/// The threads a run may use: the machine's cores on the desktop, 1 in the web page.
pub fn threads_available() -> usize {
    if THREADS {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    } else {
        1
    }
}

/// Gives the calling thread the lowest priority (nice 19 on Linux), so that the
/// window's frames come first: best effort, the thread runs on at its priority where
/// the system refuses.
#[cfg(not(target_arch = "wasm32"))]
pub fn lowest_thread_priority() {
    let _ = thread_priority::set_current_thread_priority(thread_priority::ThreadPriority::Min);
}

/// The web page has no threads to lower.
#[cfg(target_arch = "wasm32")]
pub fn lowest_thread_priority() {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_desktop_has_threads_and_a_clock() {
        const { assert!(THREADS && FILE_SYSTEM) };
        assert!(threads_available() >= 1);
        let t = Instant::now();
        assert!(t.elapsed().as_secs_f64() >= 0.0);
        assert!(SystemTime::now().duration_since(UNIX_EPOCH).is_ok());
    }
}
