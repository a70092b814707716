//! Errors from building, reading and writing meshes: each names the file, the line
//! (where there is one), what is wrong, and how to fix it.

use std::path::PathBuf;

/// Everything that can go wrong reading, validating or writing a mesh.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("cannot read mesh file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A line of the file is not valid UTF-8 text.
    #[error("{path}:{line}: not a text file (bytes that are not UTF-8); give an ASCII OBJ file")]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// A line of an OBJ file is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The input has no faces.
    #[error(
        "{path}: the mesh has no faces ({vertices} vertices, 0 faces); geolab needs a triangle mesh with `f` lines"
    )]
    NoFaces {
        /// The file (or builtin name).
        path: PathBuf,
        /// How many vertices it had.
        vertices: usize,
    },
    /// A face refers to a vertex that does not exist (in-memory construction).
    #[error("face {face} refers to vertex {index}, but the mesh has only {vertices} vertices")]
    IndexOutOfRange {
        /// 0-based face index.
        face: usize,
        /// The bad vertex index (0-based).
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// A vertex coordinate is NaN, infinite, or beyond ±[`super::MAX_COORDINATE`]
    /// (in-memory construction).
    #[error(
        "vertex {vertex} is at {value:?}: every coordinate must be a finite number within ±1e100 (squares and cubes of coordinates must not overflow)"
    )]
    NonFinite {
        /// 0-based vertex index.
        vertex: usize,
        /// The coordinates.
        value: [f64; 3],
    },
    /// The mesh has more vertices than a `u32` face index can address.
    #[error("the mesh has {vertices} vertices; at most {} are supported", u32::MAX)]
    TooManyVertices {
        /// Number of vertices.
        vertices: usize,
    },
    /// New positions for a mesh do not match its vertex count.
    #[error("expected {expected} positions (one per vertex), got {got}")]
    VertexCountMismatch {
        /// The mesh's vertex count.
        expected: usize,
        /// How many positions were given.
        got: usize,
    },
    /// A `builtin:` name that does not exist, or a bad detail level.
    #[error("unknown built-in mesh `{name}`: {message}")]
    UnknownBuiltin {
        /// What the user wrote after `builtin:`.
        name: String,
        /// What is allowed.
        message: String,
    },
}
