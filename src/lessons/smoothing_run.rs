//! The iteration loop shared by A2 (Laplacian) and A3 (Taubin): run a schedule of pass
//! factors, measure the mesh as it goes (every iteration, or every k-th on large runs),
//! honour Cancel and Stop, stop at the first iteration that diverges, and shape the
//! outcome.

use std::sync::Arc;

use crate::geometry::{Measures, Smoother, Weights, measures};
use crate::math::DVec3;

use super::{
    Inputs, LessonError, Outcome, Progress, SceneMesh, Series, Table, VertexScalars, timed,
};

/// Positions after smoothing and the measures of the states measured, with their
/// iteration (iteration 0 = input; the last iteration run is always measured).
pub(crate) struct SmoothingRun {
    pub positions: Vec<DVec3>,
    pub history: Vec<(usize, Measures)>,
}

/// Vertex-iterations measured one by one; beyond that, every k-th iteration is, so
/// that measuring never costs more than the smoothing itself on large runs (a measure
/// costs about as much as a pass: volume, area and box over the whole mesh).
const MEASURED_VERTEX_ITERATIONS: usize = 4_000_000;

/// A position this many times the input's bounding-box diagonal (plus its largest
/// coordinate) away from the origin means the iteration diverged.
const DIVERGENCE_FACTOR: f64 = 1e6;

/// Runs `iterations` iterations, each applying the passes `factors` in order
/// (`[λ]` for Laplacian smoothing, `[λ, μ]` for Taubin).
pub(crate) fn run_smoothing(
    input: &Inputs,
    weights: Weights,
    factors: &[f64],
    iterations: usize,
    progress: &Progress,
    outcome: &mut Outcome,
) -> Result<SmoothingRun, LessonError> {
    let mesh = &input.mesh;
    let (mut smoother, build_secs) = timed(|| Smoother::new(mesh, weights));
    outcome.timing("laplacian_build", build_secs);
    if smoother.laplacian().fallback_rows() > 0 {
        outcome.notes.push(format!(
            "{} vertices have cotangent weights summing to ≤ 0 and use uniform weights",
            smoother.laplacian().fallback_rows()
        ));
    }
    let boundary = crate::mesh::health_report(mesh).boundary_edges;
    if boundary > 0 {
        outcome.notes.push(format!(
            "the mesh has {boundary} boundary edges: the umbrella operator pulls an open boundary inward (a boundary vertex has neighbours on one side only), and the volume of an open mesh means nothing (the volume figures are only meaningful for closed meshes)"
        ));
    }
    let mut positions = mesh.positions().to_vec();
    let measure_every = (mesh.vertex_count() * iterations)
        .div_ceil(MEASURED_VERTEX_ITERATIONS)
        .max(1);
    let mut history = Vec::with_capacity(iterations / measure_every + 2);
    history.push((0, measures(&positions, mesh.faces())));
    let bounds = mesh.bounding_box();
    // Never beyond the largest coordinate a mesh may have (volumes must stay finite).
    let limit = (DIVERGENCE_FACTOR * bounds.diagonal()
        + bounds.min.abs().max(bounds.max.abs()).max_element())
    .min(crate::mesh::MAX_COORDINATE);
    let (mut smooth_secs, mut measure_secs) = (0.0, 0.0);
    let report_every = (iterations / 100).max(1);
    let mut done = 0;
    for iteration in 1..=iterations {
        progress.check()?;
        if progress.is_stop_requested() {
            break;
        }
        let (reach, secs) = timed(|| {
            factors
                .iter()
                .map(|&factor| smoother.pass_with_reach(&mut positions, factor))
                .fold(0.0, f64::max)
        });
        smooth_secs += secs;
        done = iteration;
        // (The reach is +∞, never NaN, when a coordinate is not finite.)
        if reach > limit {
            return Err(LessonError::Diverged(format!(
                "smoothing diverged at iteration {iteration} of {iterations}: a coordinate reached {}, beyond {DIVERGENCE_FACTOR:.0e} × the mesh's diagonal ({}); the parameters amplify some frequency (|f(k)| > 1): use smaller |λ|, |μ| or fewer iterations",
                super::format::number(reach),
                super::format::number(bounds.diagonal())
            )));
        }
        if iteration % measure_every == 0 || iteration == iterations {
            let (m, secs) = timed(|| measures(&positions, mesh.faces()));
            measure_secs += secs;
            history.push((iteration, m));
        }
        if iteration % report_every == 0 {
            progress.report(
                iteration as f64 / iterations as f64,
                &format!("iteration {iteration} of {iterations}"),
            );
        }
    }
    if done < iterations {
        // Stopped early: the result is the mesh as it is, measured.
        if history.last().is_none_or(|(i, _)| *i != done) {
            history.push((done, measures(&positions, mesh.faces())));
        }
        outcome.notes.push(format!(
            "stopped early after {done} of {iterations} iterations: the result is the mesh at iteration {done}"
        ));
    }
    if measure_every > 1 {
        outcome.notes.push(format!(
            "measured every {measure_every} iterations (and the last): measuring each of {iterations} iterations on {} vertices would cost more than the smoothing",
            mesh.vertex_count()
        ));
    }
    outcome.count("iterations_done", done, "");
    outcome.timing("smoothing", smooth_secs);
    outcome.timing("measures", measure_secs);
    Ok(SmoothingRun { positions, history })
}

/// Fills the metrics, series, samples, scene and output mesh common to A2 and A3.
pub(crate) fn describe_smoothing(
    input: &Inputs,
    run: SmoothingRun,
    outcome: &mut Outcome,
) -> Result<(), LessonError> {
    let (first, last) = match (run.history.first(), run.history.last()) {
        (Some(f), Some(l)) => (f.1, l.1),
        _ => unreachable!("the history always holds the input state"),
    };
    outcome.metric("volume_initial", first.volume, "units³");
    outcome.metric("volume_final", last.volume, "units³");
    outcome.metric("volume_ratio", last.volume / first.volume, "");
    outcome.metric("bbox_diagonal_initial", first.bbox_diagonal, "units");
    outcome.metric("bbox_diagonal_final", last.bbox_diagonal, "units");
    outcome.metric("area_initial", first.area, "units²");
    outcome.metric("area_final", last.area, "units²");
    outcome.metric(
        "centroid_shift",
        (last.centroid - first.centroid).length(),
        "units",
    );

    let per_iteration = |name, y_label, f: fn(&Measures) -> f64| {
        Series::line(
            name,
            "iteration",
            y_label,
            run.history.iter().map(|(i, m)| [*i as f64, f(m)]).collect(),
        )
    };
    outcome
        .series
        .push(per_iteration("volume", "volume", |m| m.volume));
    outcome
        .series
        .push(per_iteration("area", "area", |m| m.area));
    outcome
        .series
        .push(per_iteration("bbox_diagonal", "bbox_diagonal", |m| {
            m.bbox_diagonal
        }));
    // The principal spreads, on a log axis: a shape that flattens before it shrinks
    // shows its smallest spread falling first.
    for (name, f) in [
        (
            "spread_major",
            (|m: &Measures| m.spreads[0]) as fn(&Measures) -> f64,
        ),
        ("spread_middle", |m: &Measures| m.spreads[1]),
        ("spread_minor", |m: &Measures| m.spreads[2]),
    ] {
        outcome
            .series
            .push(per_iteration(name, "spread", f).with_log_y());
    }
    outcome.metric("spread_major_final", last.spreads[0], "units");
    outcome.metric("spread_middle_final", last.spreads[1], "units");
    outcome.metric("spread_minor_final", last.spreads[2], "units");

    if let Some(i) = run.positions.iter().position(|p| !p.is_finite()) {
        return Err(LessonError::Diverged(format!(
            "smoothing diverged: vertex {i} is no longer finite after {} iterations; the parameters amplify some frequency (|f(k)| > 1 above the pass band): use smaller |λ|, |μ| or fewer iterations",
            run.history.last().map_or(0, |(i, _)| *i)
        )));
    }
    let original = input.mesh.positions();
    let displacement: Vec<f64> = run
        .positions
        .iter()
        .zip(original)
        .map(|(p, q)| p.distance(*q))
        .collect();
    outcome.samples = Some(Table {
        columns: vec!["vertex", "x", "y", "z", "dx", "dy", "dz", "displacement"],
        rows: run
            .positions
            .iter()
            .zip(original)
            .enumerate()
            .map(|(i, (p, q))| {
                let d = *p - *q;
                vec![i as f64, p.x, p.y, p.z, d.x, d.y, d.z, d.length()]
            })
            .collect(),
    });
    let smoothed = Arc::new(input.mesh.with_positions(run.positions)?);
    outcome.scene.meshes.push(SceneMesh {
        name: "smoothed".into(),
        mesh: Arc::clone(&smoothed),
        scalars: Some(VertexScalars {
            id: "displacement",
            name: "displacement".into(),
            values: displacement,
            is_signed: false,
        }),
        color: None,
        world_from_body: crate::math::DMat4::IDENTITY,
    });
    outcome.output_mesh = Some(smoothed);
    Ok(())
}

/// Seconds per vertex per smoothing pass, with the per-iteration measures: about
/// 4 ns for the pass itself on `armadillo_loop2` (README) and as much again for the
/// volume, area and box, rounded up for slower machines.
const SECS_PER_VERTEX_PASS: f64 = 1.2e-8;

/// A run's estimated seconds: `passes` (1 for Laplacian, 2 for Taubin) per iteration.
pub(crate) fn estimated_smoothing_secs(input: &Inputs, iterations: usize, passes: f64) -> f64 {
    iterations as f64 * passes * input.mesh.vertex_count() as f64 * SECS_PER_VERTEX_PASS
}
