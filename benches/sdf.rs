//! Criterion benches: BVH build and signed distance (bvh + pseudonormal, bvh +
//! fast-winding, kd-tree) on 20,000 deterministic queries in the box grown by 10 %, on a
//! built-in mesh and on `../shared/meshes/armadillo.obj` when present.

// As the `geolab` binary does, so that the figures are the binary's (the library
// leaves the allocator to the binary).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use geolab::math::DVec3;
use geolab::mesh::{TriMesh, load_mesh};
use geolab::sdf::{SdfMethod, Sign, box_queries, signed_distance};
use geolab::spatial::Bvh;

fn queries(mesh: &TriMesh, n: usize) -> Vec<DVec3> {
    box_queries(&mesh.bounding_box(), n, 0x5EED)
}

fn sdf(c: &mut Criterion) {
    let mut meshes = Vec::new();
    if let Ok(m) = load_mesh("builtin:skittle") {
        meshes.push(("skittle".to_owned(), m));
    }
    let arm = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/armadillo.obj");
    match load_mesh(&arm.to_string_lossy()) {
        Ok(m) => meshes.push(("armadillo".to_owned(), m)),
        Err(e) => eprintln!("skipping armadillo ({e})"),
    }
    for (name, mesh) in &meshes {
        let q = queries(mesh, 20_000);
        c.bench_function(&format!("bvh_build/{name}"), |b| {
            b.iter(|| black_box(Bvh::new(mesh)))
        });
        for (method, sign) in [
            (SdfMethod::Bvh, Sign::Pseudonormal),
            (SdfMethod::Bvh, Sign::FastWinding),
            (SdfMethod::NearestVertexKdTree, Sign::None),
        ] {
            c.bench_function(
                &format!("sdf_20k/{}+{}/{name}", method.id(), sign.id()),
                |b| b.iter(|| black_box(signed_distance(mesh, &q, method, sign))),
            );
        }
    }
}

criterion_group!(benches, sdf);
criterion_main!(benches);
