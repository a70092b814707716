//! The `geolab` command: see `geolab --help`.

// candle allocates a tensor per op: with mimalloc a SIREN training step is 2–3× faster
// than with the system allocator (../shared/RECIPES.md). The library leaves the choice
// to the binary; each test and bench binary that needs the speed declares it too.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    geolab::cli::main()
}
