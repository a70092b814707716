//! geolab: a lab for computational geometry lessons.
//!
//! A lesson is a pure function from parameters to an [`lessons::Outcome`]; the CLI, the
//! tests and the GUI all run the same code.
//!
//! Layers, bottom to top; a module imports only from layers below it, and only those
//! its row allows (`scripts/layers.py` checks every `crate::` path outside tests, and
//! every path into an outside crate against its layer's list: the UI toolkit only in
//! `app`, candle only in `neural`, clap and the progress bars only in `cli`):
//!
//! | layer | may import |
//! |---|---|
//! | [`math`] (with the atomic writes, [`write_atomic`], the memory budget, [`check_memory`], and the [`platform`] seam: the clock and whether threads exist) | — |
//! | [`mesh`] | math (and the memory budget) |
//! | [`primitives`] | math |
//! | [`geometry`] | math, mesh |
//! | [`spatial`] | math, mesh, primitives |
//! | [`sdf`] | math, mesh, primitives, spatial |
//! | [`physics`], [`neural`] (lessons B3–B5) | the layers above, up to sdf |
//! | [`lessons`] | every layer above |
//! | [`report`] | math, mesh, lessons |
//! | [`app`] | math, mesh, lessons, report (no algorithm layer: no lesson is named there) |
//! | [`cli`] | everything (of [`app`], only its launch: `GuiOptions`, `run`) |
//!
//! Conventions: geometry in f64; faces counter-clockwise seen from outside; signed
//! distance negative inside; the umbrella Laplacian `Δp = mean(neighbours) − p` and
//! `L = I − D⁻¹A = −Δ`; times in seconds.

pub mod app;
mod atomic;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
pub mod geometry;
pub mod lessons;
pub mod math;
mod memory;
pub mod mesh;
pub mod neural;
pub mod physics;
pub mod platform;
pub mod primitives;
pub mod report;
pub mod sdf;
pub mod spatial;

pub use atomic::{
    MAX_NAME_BYTES, OutputKind, create_dir_all, file_metadata, open_file, output_kind, read_capped,
    read_written, take_written, write_atomic,
};
pub use memory::{
    DEFAULT_MEMORY_LIMIT, MEMORY_LIMIT_VAR, MemoryError, bytes_for, check_memory, memory_limit,
    parse_gigabytes, set_memory_limit,
};

// The global allocator is the binary's choice, not the library's: `main.rs` and each
// test and bench binary that trains or times declares mimalloc itself. This one is the
// library's own unit-test binary.
#[cfg(all(test, not(target_arch = "wasm32")))]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
