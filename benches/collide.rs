//! Criterion benches: time of impact by conservative advancement on `builtin:lab`
//! (body 2 `builtin:bumpy`, always; `../shared/meshes/armadillo_low_low.obj` when
//! present), the bodies' build apart, and exact mass properties of a 40k-face mesh.

// As the `geolab` binary does, so that the figures are the binary's (the library
// leaves the allocator to the binary).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use geolab::math::DVec3;
use geolab::mesh::{TriMesh, load_mesh};
use geolab::physics::{
    MotionModel, ProxyKind, Query, Scenario, ToiMethod, default_settings, mass_properties_unchecked,
};

fn collide(c: &mut Criterion) {
    let lab = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/armadillo_low_low.obj");
    let mut bodies2: Vec<(String, Option<String>)> = vec![("bumpy".into(), None)];
    if lab.is_file() {
        bodies2.push((
            "armadillo_low_low".into(),
            Some(lab.to_string_lossy().into_owned()),
        ));
    } else {
        eprintln!("skipping armadillo_low_low (not in ../shared/meshes)");
    }
    for (name, mesh2) in &bodies2 {
        for model in [MotionModel::LabEuler, MotionModel::Rigid] {
            let Ok(mut scenario) = Scenario::load("builtin:lab") else {
                return;
            };
            scenario.motion = model;
            let Ok(bodies) = scenario.build([None, mesh2.as_deref()]) else {
                return;
            };
            let Ok(query) = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh) else {
                return;
            };
            let settings = default_settings(&scenario, &bodies, ToiMethod::Ca);
            c.bench_function(&format!("toi_ca/{}/skittle_{name}", model.id()), |b| {
                b.iter(|| black_box(query.time_of_impact(&settings)))
            });
        }
        c.bench_function(&format!("build_bodies/skittle_{name}"), |b| {
            b.iter(|| {
                let scenario = Scenario::load("builtin:lab").ok();
                black_box(scenario.map(|s| s.build([None, mesh2.as_deref()])))
            })
        });
    }
    // The target is a 40k-face mesh: two disjoint level-5 icospheres (40,960 faces),
    // and levels 5 and 6 (20k and 82k faces) about it.
    if let Ok(sphere) = load_mesh("builtin:icosphere:5") {
        let n = sphere.positions().len() as u32;
        let mut positions = sphere.positions().to_vec();
        positions.extend(sphere.positions().iter().map(|p| *p + DVec3::X * 3.0));
        let mut faces = sphere.faces().to_vec();
        faces.extend(sphere.faces().iter().map(|f| f.map(|i| i + n)));
        if let Ok(mesh) = TriMesh::new(positions, faces) {
            c.bench_function("mass_properties/two_icosphere5_40960_faces", |b| {
                b.iter(|| black_box(mass_properties_unchecked(&mesh)))
            });
        }
    }
    if let Ok(mesh) = load_mesh("builtin:icosphere:6") {
        c.bench_function("mass_properties/icosphere6_81920_faces", |b| {
            b.iter(|| black_box(mass_properties_unchecked(&mesh)))
        });
    }
    if let Ok(mesh) = load_mesh("builtin:icosphere:5") {
        c.bench_function("mass_properties/icosphere5_20480_faces", |b| {
            b.iter(|| black_box(mass_properties_unchecked(&mesh)))
        });
    }
}

criterion_group!(benches, collide);
criterion_main!(benches);
