//! Where a mesh comes from: `builtin:NAME` or a path to an OBJ file.

use std::path::Path;

use super::{MeshError, TriMesh, procedural, read_obj};

/// The prefix that names a procedural mesh: `builtin:torus`.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// Loads `spec`: `builtin:NAME` (see [`procedural::BUILTINS`]) or an OBJ file path.
pub fn load_mesh(spec: &str) -> Result<TriMesh, MeshError> {
    match spec.strip_prefix(BUILTIN_PREFIX) {
        Some(name) => procedural::builtin(name),
        None => read_obj(Path::new(spec)),
    }
}
