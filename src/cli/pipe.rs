//! A closed standard output or error ends the program quietly, as Unix tools do: a
//! reader that stops early (`geolab text a1 | head -1`, `| true`) is not an error of
//! geolab's.
//!
//! Rust ignores SIGPIPE, so a write to a closed pipe fails with `BrokenPipe`: `print!`
//! and `eprint!` panic on it, and writers return it as an error. Both come here: the
//! panic hook stays silent for those panics (its own message would go to a stderr that
//! may be closed too), and [`main`](super::main) turns either into the exit status a
//! shell reports for a tool that SIGPIPE ended, [`CLOSED_PIPE_STATUS`], without a
//! word. Unwinding runs the destructors, so no temporary file is left.

use std::any::Any;

/// 128 + SIGPIPE (13): the status a shell shows for a Unix tool that a closed pipe
/// ended.
pub const CLOSED_PIPE_STATUS: u8 = 141;

/// Installs the panic hook that keeps quiet about writes to a closed stdout or
/// stderr (every other panic is reported as before).
pub fn install_hook() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !is_closed_pipe_panic(info.payload()) {
            previous(info);
        }
    }));
}

/// Whether a panic's payload is `print!`'s or `eprint!`'s on a closed pipe.
pub fn is_closed_pipe_panic(payload: &(dyn Any + Send)) -> bool {
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    text.starts_with("failed printing to std") && text.contains("Broken pipe")
}

/// Whether an error comes from writing to a closed pipe.
pub fn is_closed_pipe_error(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
