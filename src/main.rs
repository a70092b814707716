//! The `geolab` command: see `geolab --help`. Built for wasm32 it is the web page's
//! lab instead (`scripts/web.sh`): `main` starts the app on the page's canvas.

// candle allocates a tensor per op: with mimalloc a SIREN training step is 2–3× faster
// than with the system allocator (../shared/RECIPES.md). The library leaves the choice
// to the binary; each test and bench binary that needs the speed declares it too.
// (mimalloc's C build does not target wasm32: the page uses Rust's default allocator.)
#[cfg(not(target_arch = "wasm32"))]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    geolab::cli::main()
}

#[cfg(target_arch = "wasm32")]
fn main() {
    geolab::app::start_web();
}
