//! Lesson B5: a SIREN neural signed distance field, trained in-process with candle
//! on the CPU, saved as safetensors, and measured against the exact field of
//! [`crate::sdf`] (which it implements as a [`DistanceField`](crate::sdf::DistanceField)).
//!
//! - [`model`]: the network, its initialisation and normalisation, the forward pass
//!   with its input gradient;
//! - [`mod@train`]: the `siren` and `supervised` objectives and the Adam loop;
//! - [`mod@evaluate`]: errors against the exact field;
//! - [`experiment`]: the whole experiment of b5 and `geolab siren train` ([`fit`],
//!   then [`evaluate`](experiment::evaluate));
//! - [`io`]: safetensors files with metadata;
//! - [`sine`]: the vectorised sine op with its backward;
//! - [`fused`]: the single-pass ops of the hand-written training backward.

pub mod evaluate;
pub mod experiment;
pub mod fused;
pub mod io;
pub mod model;
pub mod sine;
pub mod train;

pub use evaluate::{Validation, validate};
pub use experiment::{FitSettings, Fitted, VALIDATION_POINTS_RANGE, evaluate, fit};
pub use io::{FORMAT, ModelInfo, load, save};
pub use model::{Activations, Architecture, EVAL_CHUNK, Normalization, OMEGA0, Siren};
pub use train::{
    Ending, LossTerms, LossWeights, Objective, StepReport, TrainData, TrainSettings, Trained,
    train, training_metadata,
};

/// Why a neural-field operation failed.
#[derive(Debug, thiserror::Error)]
pub enum NeuralError {
    /// A setting was out of range.
    #[error("{0}")]
    Invalid(String),
    /// A file could not be read or written.
    #[error("{what}: {source}")]
    Io {
        /// What was being done (`cannot read the model m.safetensors`).
        what: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A file is not a geolab SIREN model.
    #[error("{0}")]
    Format(String),
    /// Training blew up.
    #[error("{0}")]
    Diverged(String),
    /// candle failed.
    #[error("tensor computation failed: {0}")]
    Candle(#[from] candle_core::Error),
    /// The settings need more memory than the budget ([`crate::check_memory`]).
    #[error(transparent)]
    Memory(#[from] crate::MemoryError),
}

impl NeuralError {
    /// An I/O error with what was being done.
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            what: what.into(),
            source,
        }
    }
}
