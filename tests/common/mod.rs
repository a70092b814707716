//! Helpers shared by the integration tests.
//!
//! The real meshes of `../shared/meshes` are not part of the project: a user's fresh
//! clone has none, and the tests that use them say `SKIPPED: …` and pass. CI sets
//! `GEOLAB_REQUIRE_SHARED=1` when the folder is there; then a missing mesh fails the
//! test instead, so that a renamed file or a wrong path cannot pass silently.
#![allow(dead_code)]

use std::path::PathBuf;

// As the `geolab` binary does (the library leaves the allocator to the binary): the
// lessons' SIREN training allocates a tensor per op.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Whether the shared meshes must be there (`GEOLAB_REQUIRE_SHARED=1`).
pub fn shared_required() -> bool {
    std::env::var("GEOLAB_REQUIRE_SHARED").is_ok_and(|v| v == "1")
}

/// `../shared/meshes` beside the project, if it is there (it must be when
/// [`shared_required`]).
pub fn shared_meshes() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        !shared_required(),
        "GEOLAB_REQUIRE_SHARED=1 but {} is not a folder",
        dir.display()
    );
    eprintln!("SKIPPED: ../shared/meshes is absent (a fresh clone has no shared meshes)");
    None
}

/// The path of a shared mesh, or `None` with a message saying the test is skipped
/// (a failure when [`shared_required`]).
pub fn shared_mesh(name: &str) -> Option<PathBuf> {
    let path = shared_meshes()
        .map(|d| d.join(name))
        .filter(|p| p.is_file());
    if path.is_none() {
        assert!(
            !shared_required(),
            "GEOLAB_REQUIRE_SHARED=1 but ../shared/meshes/{name} is missing"
        );
        eprintln!(
            "SKIPPED: ../shared/meshes/{name} is absent (a fresh clone has no shared meshes)"
        );
    }
    path
}

/// Asserts what a loop over shared meshes checked of the `listed` it names: all of
/// them under [`shared_required`] (a missing one already failed in [`shared_mesh`]),
/// at most that many otherwise (the skipped ones said so); and says the count.
pub fn assert_checked(test: &str, checked: usize, listed: usize) {
    if shared_required() {
        assert_eq!(
            checked, listed,
            "{test}: checked {checked} of the {listed} shared meshes it lists"
        );
    } else {
        assert!(checked <= listed, "{test}: {checked} of {listed}?");
    }
    eprintln!("{test}: checked {checked} of {listed} shared meshes");
}
