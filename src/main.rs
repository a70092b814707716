//! The `geolab` command: see `geolab --help`.

fn main() -> std::process::ExitCode {
    geolab::cli::main()
}
