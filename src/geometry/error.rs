//! Errors of the geometry algorithms.

/// What can go wrong in a geometry computation.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// Reconstruction needs at least one anchor.
    #[error(
        "reconstruction needs at least one anchor vertex (L has the constant vectors in its null space)"
    )]
    NoAnchors,
    /// An anchor index is not a vertex.
    #[error("anchor vertex {index} does not exist: the mesh has {vertices} vertices")]
    AnchorOutOfRange {
        /// The bad anchor.
        index: usize,
        /// Number of vertices.
        vertices: usize,
    },
    /// δ or the targets do not have one entry per vertex.
    #[error(
        "reconstruction needs one δ and one target per vertex ({vertices}); got {delta} and {targets}"
    )]
    LengthMismatch {
        /// Vertices of the operator.
        vertices: usize,
        /// Length of δ.
        delta: usize,
        /// Length of the targets.
        targets: usize,
    },
    /// The least-squares system was not positive definite.
    #[error(
        "the reconstruction system is not positive definite ({0}); every connected component needs an anchor"
    )]
    NotPositiveDefinite(String),
    /// A dense computation was asked of a mesh too large for it.
    #[error(
        "{what} needs a dense {vertices} × {vertices} matrix; it is limited to {limit} vertices"
    )]
    TooLarge {
        /// What was asked.
        what: &'static str,
        /// Vertices in the mesh.
        vertices: usize,
        /// The limit.
        limit: usize,
    },
    /// The operator's rows cannot be symmetrised (a non-positive weight sum).
    #[error("the spectrum needs positive row sums; vertex {vertex} has weight sum {sum}")]
    NotSymmetrizable {
        /// The vertex.
        vertex: usize,
        /// Its weight sum.
        sum: f64,
    },
}
