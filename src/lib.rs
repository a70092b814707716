//! geolab: a lab for computational geometry lessons.
//!
//! Layers, dependencies pointing down only: [`mesh`] → [`geometry`] → [`lessons`] →
//! [`report`] → [`cli`]. A lesson is a pure function from parameters to an
//! [`lessons::Outcome`]; the CLI, the tests and (later) the GUI all run the same code.
//!
//! Conventions: geometry in f64; faces counter-clockwise seen from outside; signed
//! distance negative inside; the umbrella Laplacian `Δp = mean(neighbours) − p` and
//! `L = I − D⁻¹A = −Δ`; times in seconds.

pub mod app;
mod atomic;
pub mod cli;
pub mod geometry;
pub mod lessons;
pub mod math;
pub mod mesh;
pub mod report;
pub mod sdf;
pub mod spatial;

pub use atomic::write_atomic;
