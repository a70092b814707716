//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/meshes` beside the project, if it is there.
pub fn shared_meshes() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    dir.is_dir().then_some(dir)
}

/// The path of a shared mesh, or `None` with a message saying the test is skipped.
pub fn shared_mesh(name: &str) -> Option<PathBuf> {
    let path = shared_meshes()
        .map(|d| d.join(name))
        .filter(|p| p.is_file());
    if path.is_none() {
        eprintln!(
            "SKIPPED: ../shared/meshes/{name} is absent (a fresh clone has no shared meshes)"
        );
    }
    path
}
