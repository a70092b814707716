//! Criterion benches of the SIREN (3 × 128, ω0 = 30) on the PyTorch peer's data: one
//! training step of the `siren` loss (4096 surface + 4096 off-surface points, the input
//! gradient and the backward) on one and on two threads, and inference of 16,384
//! points. `geolab bench siren` prints the same figures as CSV.

// As the `geolab` binary does, so that the figures are the binary's (the library
// leaves the allocator to the binary).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::hint::black_box;
use std::ops::ControlFlow;

use candle_core::DType;
use criterion::{Criterion, criterion_group, criterion_main};
use geolab::math::{DVec3, UnitRandom};
use geolab::neural::{Architecture, Normalization, Siren, TrainData, TrainSettings, train};

fn siren(c: &mut Criterion) {
    let model = Siren::new(
        Architecture::DEFAULT,
        Normalization::IDENTITY,
        1,
        DType::F32,
    )
    .expect("a model");
    let data = TrainData::Sphere { radius: 0.5 };
    let mut group = c.benchmark_group("siren_3x128");
    group.sample_size(10);
    for threads in [1, 2] {
        let settings = TrainSettings {
            steps: 1,
            batch: 4096,
            threads,
            ..TrainSettings::default()
        };
        group.bench_function(format!("step_4096+4096/{threads}_threads"), |b| {
            b.iter(|| {
                let trained = train(model.clone(), &data, &settings, 0.0, &mut |_, _| {
                    ControlFlow::Continue(())
                });
                black_box(trained.expect("a step"))
            })
        });
    }
    let mut random = UnitRandom::new(7);
    let points: Vec<DVec3> = (0..16_384)
        .map(|_| {
            DVec3::new(random.next_f64(), random.next_f64(), random.next_f64()) * 2.0 - DVec3::ONE
        })
        .collect();
    group.bench_function("inference_16k", |b| {
        b.iter(|| black_box(model.try_distances(&points).expect("distances")))
    });
    group.finish();
}

criterion_group!(benches, siren);
criterion_main!(benches);
