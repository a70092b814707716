//! Criterion benches: Laplacian build and one Taubin iteration, on a built-in
//! icosphere (always) and on `../shared/meshes/armadillo_loop2.obj` (when present).

// As the `geolab` binary does, so that the figures are the binary's (the library
// leaves the allocator to the binary).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use geolab::geometry::{Laplacian, Smoother, Weights};
use geolab::mesh::{TriMesh, load_mesh};

fn meshes() -> Vec<(String, TriMesh)> {
    let mut out = Vec::new();
    if let Ok(m) = load_mesh("builtin:icosphere:6") {
        out.push(("icosphere6".to_owned(), m));
    }
    let big = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/armadillo_loop2.obj");
    match load_mesh(&big.to_string_lossy()) {
        Ok(m) => out.push(("armadillo_loop2".to_owned(), m)),
        Err(e) => eprintln!("skipping armadillo_loop2 ({e})"),
    }
    out
}

fn smoothing(c: &mut Criterion) {
    for (name, mesh) in meshes() {
        for weights in [Weights::Uniform, Weights::Cotangent] {
            c.bench_function(&format!("laplacian_build/{}/{name}", weights.id()), |b| {
                b.iter(|| black_box(Laplacian::new(&mesh, weights)))
            });
            let mut smoother = Smoother::new(&mesh, weights);
            let mut p = mesh.positions().to_vec();
            c.bench_function(&format!("taubin_iteration/{}/{name}", weights.id()), |b| {
                b.iter(|| smoother.taubin_iteration(black_box(&mut p), 0.33, -0.34))
            });
        }
    }
}

criterion_group!(benches, smoothing);
criterion_main!(benches);
