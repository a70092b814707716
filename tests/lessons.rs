//! Every lesson and every step runs headless; lesson results agree with independent
//! dense references.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

mod common;

use geolab::geometry::{Laplacian, Weights, differential_coordinates};
use geolab::lessons::{self, Inputs, ParamError, ParamKind, ParamSpec, Params, Progress};
use geolab::math::DVec3;
use geolab::mesh::{Topology, TriMesh, load_mesh, procedural};
use nalgebra::DMatrix;

fn inputs(spec: &str) -> Inputs {
    Inputs::new(load_mesh(spec).unwrap(), spec)
}

#[test]
fn registry_ids_are_unique_and_in_teaching_order() {
    let ids: Vec<_> = lessons::all().iter().map(|l| l.id()).collect();
    assert_eq!(ids, ["a1", "a2", "a3", "b1", "b2", "b3", "b4", "b5"]);
}

/// Whether both axes of `series`'s plot get three labelled ticks or more by the one tick
/// rule (`lessons::axis`), on the smallest plot the app draws (300 × 120 points at
/// 1280 × 800, labels 80 and 30 points apart as the app asks).
fn three_ticks_a_side(series: &geolab::lessons::Series) -> Result<(), String> {
    use geolab::lessons::axis;
    let range = |values: &mut dyn Iterator<Item = f64>| {
        values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    };
    let (x0, x1) = range(&mut series.points.iter().map(|p| p[0]));
    let ys = series
        .points
        .iter()
        .map(|p| p[1])
        .chain(
            series
                .companions
                .iter()
                .flat_map(|(_, y)| y.iter().copied()),
        )
        .filter(|&y| !series.log_y || y > 0.0)
        .map(|y| if series.log_y { y.log10() } else { y });
    let (y0, y1) = range(&mut ys.collect::<Vec<f64>>().into_iter());
    if x1 > x0 {
        let n = axis::linear_ticks(x0, x1, (x1 - x0) / 300.0 * 80.0).len();
        if n < 3 {
            return Err(format!("{}: {n} x ticks over {x0}..{x1}", series.name));
        }
    }
    if y1 > y0 {
        let gap = (y1 - y0) / 120.0 * 30.0;
        let n = if series.log_y {
            axis::log_ticks(y0, y1, gap).len()
        } else {
            axis::linear_ticks(y0, y1, gap).len()
        };
        if n < 3 {
            return Err(format!("{}: {n} y ticks over {y0}..{y1}", series.name));
        }
    }
    Ok(())
}

/// A progress that records every fraction it is given.
fn recorder() -> (Progress, std::sync::Arc<std::sync::Mutex<Vec<f64>>>) {
    let reports = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = std::sync::Arc::clone(&reports);
    let progress = Progress::new(
        std::sync::Arc::default(),
        std::sync::Arc::new(move |fraction, _: &str| sink.lock().unwrap().push(fraction)),
    );
    (progress, reports)
}

/// How many times the fraction rose by at least 1 % over the last value it rose to.
fn rising_reports(fractions: &[f64]) -> usize {
    let mut last = f64::NEG_INFINITY;
    let mut rising = 0;
    for &f in fractions {
        if f >= last + 0.01 {
            rising += 1;
            last = f;
        } else if f < last - 0.5 {
            // A new phase starts its bar again.
            last = f;
        }
    }
    rising
}

/// Every number of an outcome in the one formatter's style: no `e` notation where a
/// decimal or a prefix fits (10⁻⁴ ≤ |x| < 10¹⁵; durations down to a nanosecond),
/// counts grouped by threes, and no note with a number in `e` notation that would fit.
fn numbers_read_at_a_glance(outcome: &lessons::Outcome) -> Result<(), String> {
    use lessons::MetricKind;
    let e_notation = |text: &str| -> Option<f64> {
        // A mantissa with a fraction, `e`, an exponent: 2.814e-4, 1.939e1.
        let bytes = text.as_bytes();
        for (i, _) in text.match_indices('e') {
            let before = &text[..i];
            let mantissa_start = before
                .rfind(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
                .map_or(0, |k| k + 1);
            let mantissa = &before[mantissa_start..];
            let after = &text[i + 1..];
            let exponent: String = after
                .char_indices()
                .take_while(|&(k, c)| c.is_ascii_digit() || (k == 0 && c == '-'))
                .map(|(_, c)| c)
                .collect();
            let is_number = mantissa.contains('.')
                && mantissa
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_digit() || c == '-')
                && exponent.chars().any(|c| c.is_ascii_digit())
                && bytes
                    .get(i + 1 + exponent.len())
                    .is_none_or(|b| !b.is_ascii_alphabetic());
            if is_number && let Ok(v) = format!("{mantissa}e{exponent}").parse::<f64>() {
                return Some(v);
            }
        }
        None
    };
    let fits = |v: f64| (1e-4..1e15).contains(&v.abs());
    for m in &outcome.metrics {
        let Some(v) = m.value else { continue };
        let shown = m.display_with_unit();
        if let Some(e) = e_notation(&shown) {
            let fits_here = if m.unit == "s" {
                v.abs() >= 1e-9
            } else {
                fits(e)
            };
            if fits_here {
                return Err(format!("{} = {v} reads {shown}", m.name));
            }
        }
        if m.kind == MetricKind::Count && v.abs() >= 1e4 && !shown.contains(',') {
            return Err(format!("the count {} reads {shown}, not grouped", m.name));
        }
    }
    for note in &outcome.notes {
        if let Some(v) = e_notation(note).filter(|&v| fits(v)) {
            return Err(format!("a note writes {v} in e notation: {note}"));
        }
    }
    Ok(())
}

#[test]
fn every_step_of_every_lesson_runs_headless() {
    for lesson in lessons::all() {
        let text = lesson.text();
        assert!(!text.title.is_empty(), "{} has no title", lesson.id());
        assert!(text.steps.len() >= 3, "{} has too few steps", lesson.id());
        let input = inputs(lesson.default_mesh());
        for step in 1..=text.steps.len() {
            let params = lesson.params_for_step(Some(step)).unwrap();
            let estimate = lesson.estimated_secs(&input, &params);
            assert!(
                estimate.is_some_and(|e| e.is_finite() && e >= 0.0),
                "{} step {step}: no estimate ({estimate:?})",
                lesson.id()
            );
            let (progress, reports) = recorder();
            let start = std::time::Instant::now();
            let outcome = lesson
                .run(&input, &params, &progress)
                .unwrap_or_else(|e| panic!("{} step {step}: {e}", lesson.id()));
            let secs = start.elapsed().as_secs_f64();
            if secs > 2.0 {
                let rising = rising_reports(&reports.lock().unwrap());
                assert!(
                    rising >= 3,
                    "{} step {step} took {secs:.1} s and its progress rose only {rising} times",
                    lesson.id()
                );
            }
            numbers_read_at_a_glance(&outcome)
                .unwrap_or_else(|e| panic!("{} step {step}: {e}", lesson.id()));
            assert!(!outcome.metrics.is_empty());
            assert!(!outcome.timings.is_empty());
            assert!(!outcome.scene.meshes.is_empty());
            for series in &outcome.series {
                three_ticks_a_side(series)
                    .unwrap_or_else(|e| panic!("{} step {step}: {e}", lesson.id()));
            }
            // No note says the same thing twice.
            let mut notes = outcome.notes.clone();
            notes.sort();
            notes.dedup();
            assert_eq!(notes.len(), outcome.notes.len(), "{:?}", outcome.notes);
            // A step that shows a search finding nothing (B3's tunnelling) says so.
            let no_contact = outcome
                .notes
                .iter()
                .any(|n| n.contains("no contact within"));
            for m in &outcome.metrics {
                // Present (finite) on the lesson's own mesh: absent values are for
                // what a mesh cannot give, not for the steps' own examples.
                let explained = no_contact && m.name.contains("toi");
                assert!(
                    explained || m.value.is_some_and(f64::is_finite),
                    "{} step {step}: {} = {:?}",
                    lesson.id(),
                    m.name,
                    m.value
                );
            }
        }
        assert!(lesson.params_for_step(Some(text.steps.len() + 1)).is_err());
        assert!(lesson.params_for_step(Some(0)).is_err());
    }
}

/// Each lesson reads its parameters once, into its typed settings: every declared id
/// is read (a spec without it is refused, naming it), no undeclared one is (the whole
/// spec, at its defaults and at every step's preset, passes), and every choice list is
/// an enum's own (its ids parse, its default is one of them).
#[test]
fn settings_read_exactly_the_declared_parameters() {
    let mut checked = 0;
    for lesson in lessons::all() {
        let id = lesson.id();
        lesson
            .check_settings(&Params::defaults(lesson.params()))
            .unwrap_or_else(|e| panic!("{id} at its defaults: {e}"));
        for step in 1..=lesson.text().steps.len() {
            let params = lesson.params_for_step(Some(step)).unwrap();
            lesson
                .check_settings(&params)
                .unwrap_or_else(|e| panic!("{id} step {step}: {e}"));
        }
        for (k, spec) in lesson.params().iter().enumerate() {
            let without: Vec<ParamSpec> = lesson
                .params()
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, s)| s.clone())
                .collect();
            let e = lesson
                .check_settings(&Params::defaults(&without))
                .expect_err(&format!("{id} runs without its `{}` parameter", spec.id));
            assert!(
                matches!(&e, ParamError::Undeclared { id: read, .. } if read == spec.id),
                "{id} without `{}`: {e}",
                spec.id
            );
            if let ParamKind::Choice { options, default } = &spec.kind {
                assert!(options.contains(default), "{id} {}", spec.id);
                assert!(!options.source().is_empty(), "{id} {}", spec.id);
                assert!(
                    options.ids().iter().all(|o| options.enum_parses(o)),
                    "{id} {}: {:?} from {}",
                    spec.id,
                    options.ids(),
                    options.source()
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 40, "only {checked} parameters");
}

/// Every option of every choice parameter is one that the lesson's code handles: the
/// option lists are built from the enums, and a drift would be an error here, not a
/// silent fallback to some default.
#[test]
fn every_choice_of_every_lesson_runs() {
    // A small closed mesh keeps the O(F) sign methods and the spectrum cheap.
    let input = Inputs::new(procedural::icosphere(1), "builtin:icosphere:1");
    let mut runs = 0;
    for lesson in lessons::all() {
        for spec in lesson.params() {
            let ParamKind::Choice { options, .. } = spec.kind else {
                continue;
            };
            for option in options.ids() {
                let mut params = Params::defaults(lesson.params());
                params
                    .set_pair(
                        lesson.id(),
                        lesson.params(),
                        &format!("{}={option}", spec.id),
                    )
                    .unwrap();
                if lesson.id() == "b1" {
                    params
                        .set_pair("b1", lesson.params(), "resolution=12")
                        .unwrap();
                }
                if lesson.id() == "b5" {
                    for pair in ["steps=10", "hidden=8", "batch=64"] {
                        params.set_pair("b5", lesson.params(), pair).unwrap();
                    }
                }
                match lesson.run(&input, &params, &Progress::default()) {
                    Ok(_) => runs += 1,
                    Err(e) => panic!("{} {}={option}: {e}", lesson.id(), spec.id),
                }
            }
        }
    }
    assert!(runs >= 25, "only {runs} choices ran");
}

/// The app is generic over the lesson contract: no lesson id, metric name or series
/// name appears in `src/app` outside its tests (what a lesson knows travels with its
/// data).
#[test]
fn the_app_names_no_lesson_metric_or_series() {
    let input = Inputs::new(procedural::icosphere(2), "builtin:icosphere:2");
    let mut names: Vec<String> = Vec::new();
    for lesson in lessons::all() {
        names.push(lesson.id().to_owned());
        for step in 1..=lesson.text().steps.len() {
            let params = lesson.params_for_step(Some(step)).unwrap();
            let outcome = lesson.run(&input, &params, &Progress::default()).unwrap();
            names.extend(outcome.metrics.iter().map(|m| m.name.to_owned()));
            names.extend(outcome.series.iter().map(|s| s.name.to_owned()));
        }
    }
    names.sort();
    names.dedup();
    assert!(names.len() > 30, "{names:?}");
    let app = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/app");
    let mut files = vec![app];
    let mut checked = 0;
    while let Some(path) = files.pop() {
        if path.is_dir() {
            files.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
            continue;
        }
        if path.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        // Tests sit at the bottom of a file, after `#[cfg(test)]`; they may name lessons.
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for name in &names {
            let quoted = format!("\"{name}\"");
            assert!(
                !code.contains(&quoted),
                "{} names {quoted}: the app must stay generic over the lessons",
                path.display()
            );
        }
        checked += 1;
    }
    assert!(checked >= 8, "only {checked} app files read");
}

#[test]
fn step_presets_reproduce_the_lab_experiments() {
    let a2 = lessons::find("a2").unwrap();
    let presets: Vec<(f64, i64)> = (1..=a2.text().steps.len())
        .map(|s| {
            let p = a2.params_for_step(Some(s)).unwrap();
            (p.float("lambda").unwrap(), p.int("iterations").unwrap())
        })
        .collect();
    for expected in [
        (0.8, 100),
        (0.3, 20),
        (0.3, 50),
        (0.3, 100),
        (0.3, 1000),
        (0.3, 4000),
    ] {
        assert!(
            presets.contains(&expected),
            "A2 lacks {expected:?}: {presets:?}"
        );
    }
    let a3 = lessons::find("a3").unwrap();
    let presets: Vec<(f64, f64, i64)> = (1..=a3.text().steps.len())
        .map(|s| {
            let p = a3.params_for_step(Some(s)).unwrap();
            (
                p.float("lambda").unwrap(),
                p.float("mu").unwrap(),
                p.int("iterations").unwrap(),
            )
        })
        .collect();
    for expected in [
        (0.29, -0.30, 100),
        (0.29, -0.30, 1000),
        (0.08, -0.0815, 100),
        (0.08, -0.0815, 1000),
    ] {
        assert!(
            presets.contains(&expected),
            "A3 lacks {expected:?}: {presets:?}"
        );
    }
    assert!(presets.iter().any(|&(l, m, _)| (l, m) == (0.33, -0.34)));
}

#[test]
fn cancel_stops_a_long_run() {
    let a2 = lessons::find("a2").unwrap();
    let mut params = Params::defaults(a2.params());
    params
        .set_pair("a2", a2.params(), "iterations=100000")
        .unwrap();
    let progress = Progress::default();
    progress.cancel();
    let r = a2.run(&inputs("builtin:bumpy"), &params, &progress);
    assert!(matches!(r, Err(lessons::LessonError::Cancelled)));
}

#[test]
fn cancel_mid_run_stops_soon_after() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let a2 = lessons::find("a2").unwrap();
    let mut params = Params::defaults(a2.params());
    params
        .set_pair("a2", a2.params(), "iterations=100000")
        .unwrap();
    let cancel = Arc::new(AtomicBool::new(false));
    let reports = Arc::new(AtomicUsize::new(0));
    let (flag, count) = (Arc::clone(&cancel), Arc::clone(&reports));
    // Cancel from inside the run, at the third progress report (3 % done).
    let progress = Progress::new(
        cancel,
        Arc::new(move |_, _| {
            if count.fetch_add(1, Ordering::SeqCst) == 2 {
                flag.store(true, Ordering::SeqCst);
            }
        }),
    );
    let r = a2.run(&inputs("builtin:icosphere:2"), &params, &progress);
    assert!(matches!(r, Err(lessons::LessonError::Cancelled)));
    assert_eq!(
        reports.load(Ordering::SeqCst),
        3,
        "stopped at the next iteration"
    );
}

#[test]
fn unstable_taubin_parameters_warn_and_blow_up_with_a_clear_error() {
    let a3 = lessons::find("a3").unwrap();
    let mut params = Params::defaults(a3.params());
    for pair in ["lambda=1", "mu=-1", "iterations=10"] {
        params.set_pair("a3", a3.params(), pair).unwrap();
    }
    let outcome = a3
        .run(&inputs("builtin:bumpy"), &params, &Progress::default())
        .unwrap();
    assert!(
        outcome.notes.iter().any(|n| n.contains("unstable")),
        "{:?}",
        outcome.notes
    );
    params
        .set_pair("a3", a3.params(), "iterations=100000")
        .unwrap();
    let e = a3
        .run(
            &inputs("builtin:icosphere:1"),
            &params,
            &Progress::default(),
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("diverged") && e.contains("λ"), "{e}");
}

#[test]
fn a1_statistics_ignore_unreferenced_vertices() {
    let cube = procedural::cube();
    let mut positions = cube.positions().to_vec();
    positions.push(DVec3::splat(100.0)); // in no face
    let padded = TriMesh::new(positions, cube.faces().to_vec()).unwrap();
    let a1 = lessons::find("a1").unwrap();
    let params = Params::defaults(a1.params());
    let run = |m: TriMesh| {
        a1.run(&Inputs::new(m, "t"), &params, &Progress::default())
            .unwrap()
    };
    let (a, b) = (run(cube), run(padded));
    for name in [
        "delta_norm_mean",
        "delta_norm_max",
        "reconstruction_anchors",
    ] {
        assert_eq!(a.metric_value(name), b.metric_value(name), "{name}");
    }
}

/// Dense reference Laplacian built from the definition, not from geolab's operator.
fn dense_uniform_laplacian(mesh: &TriMesh) -> DMatrix<f64> {
    let topo = Topology::new(mesh);
    let n = mesh.vertex_count();
    let mut l = DMatrix::zeros(n, n);
    for i in 0..n {
        let ring = topo.neighbors(i);
        if ring.is_empty() {
            continue;
        }
        l[(i, i)] = 1.0;
        for &j in ring {
            l[(i, j as usize)] -= 1.0 / ring.len() as f64;
        }
    }
    l
}

fn positions_matrix(p: &[DVec3]) -> DMatrix<f64> {
    DMatrix::from_fn(p.len(), 3, |i, k| p[i][k])
}

/// Volume by tetrahedra from the centroid (not the origin): the same quantity by
/// another formula.
fn reference_volume(p: &DMatrix<f64>, faces: &[[u32; 3]]) -> f64 {
    let c = DVec3::new(p.column(0).mean(), p.column(1).mean(), p.column(2).mean());
    let v = |i: u32| DVec3::new(p[(i as usize, 0)], p[(i as usize, 1)], p[(i as usize, 2)]) - c;
    faces
        .iter()
        .map(|&[a, b, c]| v(a).cross(v(b)).dot(v(c)) / 6.0)
        .sum()
}

fn assert_close(a: f64, b: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-9 * scale,
        "{what}: {a} vs {b} (relative {})",
        (a - b).abs() / scale
    );
}

fn check_against_dense(spec: &str, mesh: TriMesh) {
    let input = Inputs::new(mesh, spec);
    let mesh = &input.mesh;
    let l = dense_uniform_laplacian(mesh);
    let v = positions_matrix(mesh.positions());
    let scale = v.amax();

    // A1: δ = L·V.
    let delta = differential_coordinates(&Laplacian::new(mesh, Weights::Uniform), mesh.positions());
    let reference = &l * &v;
    for (i, d) in delta.iter().enumerate() {
        for k in 0..3 {
            assert_close(d[k], reference[(i, k)], scale, "δ");
        }
    }

    // A2 and A3 through the lessons: final positions and volumes.
    for (id, sets, factors) in [
        ("a2", vec!["lambda=0.3", "iterations=20"], vec![0.3]),
        (
            "a3",
            vec!["lambda=0.33", "mu=-0.34", "iterations=10", "spectrum=false"],
            vec![0.33, -0.34],
        ),
    ] {
        let lesson = lessons::find(id).unwrap();
        let mut params = Params::defaults(lesson.params());
        for s in sets {
            params.set_pair(id, lesson.params(), s).unwrap();
        }
        let outcome = lesson.run(&input, &params, &Progress::default()).unwrap();
        let iterations = params.int("iterations").unwrap();
        let mut p = v.clone();
        let mut volumes = vec![reference_volume(&p, mesh.faces())];
        for _ in 0..iterations {
            for &s in &factors {
                p = &p - (&l * &p) * s;
            }
            volumes.push(reference_volume(&p, mesh.faces()));
        }
        let smoothed = outcome.output_mesh.as_ref().unwrap();
        for (i, q) in smoothed.positions().iter().enumerate() {
            for k in 0..3 {
                assert_close(q[k], p[(i, k)], scale, id);
            }
        }
        let series = outcome.series_named("volume").unwrap();
        assert_eq!(series.points.len(), volumes.len());
        let vscale = volumes[0].abs();
        for (pt, vol) in series.points.iter().zip(&volumes) {
            assert_close(pt[1], *vol, vscale, "volume series");
        }
        assert_close(
            outcome.metric_value("volume_final").unwrap(),
            volumes[volumes.len() - 1],
            vscale,
            "volume_final",
        );
    }
}

#[test]
fn lessons_agree_with_dense_references_on_builtins() {
    check_against_dense("builtin:bumpy", procedural::bumpy());
    check_against_dense("builtin:torus", procedural::torus());
}

#[test]
fn lessons_agree_with_dense_references_on_armadillo_low_low() {
    let Some(path) = common::shared_mesh("armadillo_low_low.obj") else {
        return;
    };
    let mesh = geolab::mesh::read_obj(&path).unwrap();
    check_against_dense(&path.to_string_lossy(), mesh);
}

#[test]
fn invariants_on_every_mesh() {
    let mut meshes: Vec<(String, TriMesh)> = procedural::BUILTINS
        .iter()
        .map(|(n, _)| (n.to_string(), procedural::builtin(n).unwrap()))
        .collect();
    let names = [
        "armadillo_low_low.obj",
        "cube_no_bottom.obj",
        "stanford_dragon_res4.obj",
        "spot.obj",
    ];
    let mut shared = 0;
    for name in names {
        if let Some(p) = common::shared_mesh(name) {
            meshes.push((name.to_owned(), geolab::mesh::read_obj(&p).unwrap()));
            shared += 1;
        }
    }
    common::assert_checked("invariants", shared, names.len());
    for (name, mesh) in &meshes {
        for weights in [Weights::Uniform, Weights::Cotangent] {
            let lap = Laplacian::new(mesh, weights);
            let ones = vec![DVec3::ONE; mesh.vertex_count()];
            let l1 = differential_coordinates(&lap, &ones);
            assert!(
                l1.iter().all(|d| d.length() < 1e-12),
                "{name} {weights:?}: L·1 ≠ 0"
            );
        }
        let report = geolab::mesh::health_report(mesh);
        if report.is_closed && report.is_oriented {
            let shifted: Vec<DVec3> = mesh
                .positions()
                .iter()
                .map(|p| *p + DVec3::new(3.0, -7.0, 11.0))
                .collect();
            let a = geolab::mesh::signed_volume(mesh);
            let b = geolab::mesh::volume_of(&shifted, mesh.faces());
            assert!(
                (a - b).abs() < 1e-9 * a.abs(),
                "{name}: volume moved with the mesh"
            );
        }
    }
}

/// Every step names the mesh it loads (a shipped one) and the lab's mesh it also quotes.
#[test]
fn every_step_names_its_shipped_mesh_and_the_labs() {
    let mut checked = 0;
    for lesson in lessons::all() {
        for (i, step) in lesson.text().steps.iter().enumerate() {
            let mesh = step
                .mesh
                .as_deref()
                .unwrap_or_else(|| panic!("{} step {} names no mesh=", lesson.id(), i + 1));
            assert!(!step.preset.iter().any(|p| p.starts_with("lab_mesh=")));
            if step.any_mesh() {
                // A step with its own data (B3's tunnel and edges): any mesh, no lab's.
                assert_eq!(lesson.mesh_for_step(Some(i + 1)), lesson.default_mesh());
                assert_eq!(step.lab_mesh, None);
                checked += 1;
                continue;
            }
            assert!(mesh.starts_with("builtin:"), "{mesh}");
            geolab::mesh::load_mesh(mesh).unwrap();
            assert_eq!(lesson.mesh_for_step(Some(i + 1)), mesh);
            assert_eq!(step.lab_mesh.as_deref(), Some("armadillo_low_low.obj"));
            assert!(step.preset.iter().all(|p| !p.starts_with("mesh=")));
            checked += 1;
        }
    }
    assert_eq!(checked, 41);
}

/// A3's text derives figures from the transfer function alone: they are checked here
/// (the measured ones, such as the largest eigenvalue, are tagged in its text and
/// checked by `tests/figures.rs`).
#[test]
fn a3_text_figures_follow_from_the_transfer_function() {
    use geolab::geometry::{pass_band, transfer_function as f};
    let close = |got: f64, quoted: f64, tol: f64| {
        assert!(
            (got - quoted).abs() <= tol,
            "text says {quoted}, math gives {got}"
        );
    };
    // The largest gain below k_PB is at k_PB/2, 1 + λ|μ|k_PB²/4 (sampled, and closed).
    for (l, m) in [(0.29, -0.30), (0.08, -0.0815)] {
        let k = pass_band(l, m);
        let sampled = (0..=10_000)
            .map(|i| f(l, m, k * f64::from(i) / 1e4))
            .fold(0.0, f64::max);
        close(sampled, 1.0 + l * -m * k * k / 4.0, 1e-12);
        close(f(l, m, k / 2.0), sampled, 1e-12);
    }
    close(pass_band(0.29, -0.30), 0.115, 0.0005);
    close(
        f(0.29, -0.30, pass_band(0.29, -0.30) / 2.0),
        1.00029,
        0.000005,
    );
    close(
        f(0.29, -0.30, pass_band(0.29, -0.30) / 2.0).powi(1000),
        1.33,
        0.005,
    );
    let k = pass_band(0.08, -0.0815);
    close(k, 0.230, 0.0005);
    close(f(0.08, -0.0815, k / 2.0), 1.000_086_3, 5e-8);
    close(f(0.08, -0.0815, k / 2.0).powi(1000), 1.09, 0.005);
    close(f(0.08, -0.0815, 1.47), 0.988, 0.0005);
    close(f(0.08, -0.0815, 1.47).powi(100), 0.30, 0.005);
    close(f(0.08, -0.0815, 1.0).powi(100), 0.60, 0.005);
    close(f(0.08, -0.0815, 0.5).powi(100), 0.92, 0.005);
    close(pass_band(0.6307, -0.6732), 0.1, 0.0005);
    close(pass_band(0.33, -0.34), 0.089, 0.0005);
    close(f(0.33, -0.34, 2.0), 0.571, 0.0005);
}

/// What a mesh's health means is said where it matters: an inside-out closed mesh
/// (B1's signs, B2's normals), an open one (B1's fragile signs, A2's boundary and
/// volume), and nothing on a healthy mesh.
#[test]
fn notes_say_when_the_mesh_is_inside_out_or_open() {
    let cube = procedural::cube();
    let flipped: Vec<[u32; 3]> = cube.faces().iter().map(|&[a, b, c]| [a, c, b]).collect();
    let inside_out = TriMesh::new(cube.positions().to_vec(), flipped).unwrap();
    let open_faces: Vec<[u32; 3]> = cube
        .faces()
        .iter()
        .copied()
        .filter(|f| !f.iter().all(|&v| cube.positions()[v as usize].y == -1.0))
        .collect();
    let open = TriMesh::new(cube.positions().to_vec(), open_faces).unwrap();
    let notes = |id: &str, mesh: &TriMesh, set: &[&str]| {
        let lesson = lessons::find(id).unwrap();
        let mut params = Params::defaults(lesson.params());
        for pair in set {
            params.set_pair(id, lesson.params(), pair).unwrap();
        }
        let input = Inputs::new(mesh.clone(), "test");
        lesson
            .run(&input, &params, &Progress::default())
            .unwrap()
            .notes
            .join("\n")
    };
    assert!(notes("b1", &inside_out, &["resolution=12"]).contains("inside out"));
    assert!(notes("b2", &inside_out, &[]).contains("normals point inward"));
    let b1_open = notes("b1", &open, &["resolution=12", "sign=pseudonormal"]);
    assert!(
        b1_open.contains("boundary edges") && b1_open.contains("winding"),
        "{b1_open}"
    );
    assert!(notes("b1", &open, &["resolution=12", "sign=winding"]).is_empty());
    assert!(notes("a2", &open, &["iterations=2"]).contains("boundary edges"));
    for id in ["a2", "b1", "b2"] {
        assert!(
            notes(id, &cube, &["resolution=12"][..usize::from(id == "b1")]).is_empty(),
            "{id}"
        );
    }
}

/// A2's claim that the finer `armadillo.obj` has 7.3 times the vertices of the lab's
/// (its volume figures there are tagged in a2's text, `mesh:armadillo.obj`).
#[test]
fn a2_the_finer_armadillo_has_seven_times_the_vertices() {
    let (Some(fine), Some(coarse)) = (
        common::shared_mesh("armadillo.obj"),
        common::shared_mesh("armadillo_low_low.obj"),
    ) else {
        return;
    };
    let count = |p: std::path::PathBuf| geolab::mesh::read_obj(&p).unwrap().vertex_count() as f64;
    let ratio_of_vertices = count(fine) / count(coarse);
    assert!(
        (ratio_of_vertices - 7.3).abs() < 0.05,
        "{ratio_of_vertices}"
    );
}

/// What no figure tag can say: fixed-step tunnels through the plate and finds no
/// contact, and its reported time is past the contact (the bodies overlap there).
#[test]
fn b3_fixed_step_misses_the_plate_and_reports_late() {
    let input = inputs("builtin:bumpy");
    let o = run_step(&input, "b3", 6, &[]);
    assert_eq!(o.metric_value("toi"), None, "fixed-step tunnels");
    let o = run_step(&input, "b3", 2, &[]);
    assert!(o.metric_value("distance_at_toi").unwrap() < 0.0);
}

/// Runs `lesson` at `step` with extra settings on `input` and returns its outcome.
fn run_step(input: &Inputs, id: &str, step: usize, set: &[&str]) -> geolab::lessons::Outcome {
    let lesson = lessons::find(id).unwrap();
    let mut params = lesson.params_for_step(Some(step)).unwrap();
    for pair in set {
        params.set_pair(id, lesson.params(), pair).unwrap();
    }
    lesson.run(input, &params, &Progress::default()).unwrap()
}

/// B3 takes body 1 as a path and a whole scenario from a TOML file; a bad one is the
/// run's error, naming the file.
#[test]
fn b3_takes_a_mesh_path_and_a_scenario_file() {
    let dir = tempfile::tempdir().unwrap();
    let cube = dir.path().join("cube.obj");
    geolab::mesh::write_obj(&cube, &geolab::mesh::load_mesh("builtin:cube").unwrap()).unwrap();
    let input = inputs("builtin:bumpy");
    let cube_text = format!("body1={}", cube.display());
    let o = run_step(&input, "b3", 1, &[cube_text.as_str()]);
    assert!(o.metric_value("toi").is_some());
    assert!(
        o.scene.meshes[0].name.contains("cube.obj"),
        "{}",
        o.scene.meshes[0].name
    );
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "motion = \"rigid\"\n[[body]]\nmesh = \"cube.obj\"\nposition = [-4, 0, 0]\nvelocity = [1, 0, 0]\n[[body]]\nmesh = \"builtin:icosphere\"\n",
    )
    .unwrap();
    let file_text = format!("scenario_file={}", scene.display());
    let o = run_step(&input, "b3", 1, &[file_text.as_str()]);
    // Cube face at x = −3 + t meets the unit sphere at x = −1: t = 2, less the
    // tolerance (1e-3 of the 3.46 diagonal) at unit speed, plus at most 2e-2 (the
    // icosphere's faces lie that far inside the sphere at level 3).
    let toi = o.metric_value("toi").unwrap();
    assert!((2.0 - 0.0035..2.02).contains(&toi), "{toi}");
    let b3 = lessons::find("b3").unwrap();
    let mut p = b3.params_for_step(Some(1)).unwrap();
    p.set_pair("b3", b3.params(), "scenario_file=/no/such/scene.toml")
        .unwrap();
    let e = b3
        .run(&input, &p, &Progress::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("/no/such/scene.toml"), "{e}");
    let mut p = b3.params_for_step(Some(1)).unwrap();
    p.set_pair("b3", b3.params(), "body1=/no/such/mesh.obj")
        .unwrap();
    let e = b3
        .run(&input, &p, &Progress::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("/no/such/mesh.obj"), "{e}");
}

/// Cancel stops B3's searches (the lab's table runs twelve), and B4's.
#[test]
fn cancel_stops_the_collision_searches() {
    for (id, set) in [("b3", "table=true"), ("b4", "restitution=1")] {
        let lesson = lessons::find(id).unwrap();
        let mut params = Params::defaults(lesson.params());
        params.set_pair(id, lesson.params(), set).unwrap();
        let progress = Progress::default();
        progress.cancel();
        let r = lesson.run(&inputs("builtin:bumpy"), &params, &progress);
        assert!(matches!(r, Err(lessons::LessonError::Cancelled)), "{id}");
    }
}

/// B5: a display change re-draws the trained model (no second training), Save writes
/// it and Load reads it back to the same field, and a listener sees the training live.
#[test]
fn b5_keeps_saves_and_loads_its_model_and_publishes_while_training() {
    let lesson = lessons::find("b5").unwrap();
    let input = inputs("builtin:bumpy");
    let mut params = Params::defaults(lesson.params());
    for pair in ["steps=60", "hidden=16", "batch=128"] {
        params.set_pair("b5", lesson.params(), pair).unwrap();
    }
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = std::sync::Arc::clone(&seen);
    let progress =
        Progress::default().with_publish(std::sync::Arc::new(move |o: lessons::Outcome| {
            sink.lock().unwrap().push(o.metric_value("steps").unwrap());
        }));
    let first = lesson.run(&input, &params, &progress).unwrap();
    // Published at step 1, then at most every half second, each with the steps so far.
    let seen = seen.lock().unwrap().clone();
    assert_eq!(seen.first(), Some(&1.0), "{seen:?}");
    assert!(
        seen.windows(2).all(|w| w[0] < w[1] && w[1] <= 60.0),
        "{seen:?}"
    );
    assert_eq!(first.metric_value("steps"), Some(60.0));
    let plane = first.scene.planes[0].values.clone();
    // A display change: re-drawn from the state, the same network.
    let mut again = input.clone();
    again.previous = first.state.clone();
    again.reuse = true;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("b5.safetensors");
    let mut shown = params.clone();
    shown.set_pair("b5", lesson.params(), "show=error").unwrap();
    shown
        .set_pair(
            "b5",
            lesson.params(),
            &format!("save_to={}", file.display()),
        )
        .unwrap();
    let redrawn = lesson.run(&again, &shown, &Progress::default()).unwrap();
    assert!(
        redrawn.notes.iter().any(|n| n.contains("re-drawn")),
        "{:?}",
        redrawn.notes
    );
    assert_eq!(
        redrawn.metric_value("train_secs"),
        first.metric_value("train_secs")
    );
    assert!(file.exists(), "saved");
    // Loading the file gives the same field on the plane, bit for bit.
    let mut loaded = Params::defaults(lesson.params());
    loaded
        .set_pair(
            "b5",
            lesson.params(),
            &format!("model_file={}", file.display()),
        )
        .unwrap();
    let from_file = lesson.run(&input, &loaded, &Progress::default()).unwrap();
    assert_eq!(from_file.scene.planes[0].values, plane);
    // Said once, not twice.
    let file_name = file.display().to_string();
    let mentions = from_file
        .notes
        .iter()
        .filter(|n| n.contains(&file_name))
        .count();
    assert_eq!(mentions, 1, "{:?}", from_file.notes);
    // A file that is not a model is the run's error, naming it.
    let bad = dir.path().join("bad.safetensors");
    std::fs::write(&bad, "not a model").unwrap();
    loaded
        .set_pair(
            "b5",
            lesson.params(),
            &format!("model_file={}", bad.display()),
        )
        .unwrap();
    let e = lesson
        .run(&input, &loaded, &Progress::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.safetensors") && e.contains("not a geolab SIREN model"),
        "{e}"
    );
}

/// The arrows at a contact (B3's normal, B4's impulse) are drawn only around the time of
/// impact, over the bodies, in colours no body has, with their anchor where the two
/// bodies meet: on two meshes as body 2.
#[test]
fn contact_arrows_are_drawn_at_the_contact_near_the_toi() {
    for mesh in ["builtin:bumpy", "builtin:torus"] {
        let input = inputs(mesh);
        for id in ["b3", "b4"] {
            let lesson = lessons::find(id).unwrap();
            let params = Params::defaults(lesson.params());
            let o = lesson.run(&input, &params, &Progress::default()).unwrap();
            let animation = o.scene.animation.as_ref().unwrap();
            let toi = animation.marks[0].0;
            let contact: Vec<_> = o
                .scene
                .arrows
                .iter()
                .filter(|a| a.shown_between.is_some())
                .collect();
            assert_eq!(contact.len(), 1, "{id} on {mesh}: {:?}", o.scene.arrows);
            let arrow = contact[0];
            let [from, to] = arrow.shown_between.unwrap();
            assert!(from < toi && toi <= to, "{id}: [{from}, {to}] misses {toi}");
            assert!(from > 0.0, "{id}: shown from the start");
            assert!(arrow.on_top, "{id}");
            let color = arrow.color.unwrap();
            for m in &o.scene.meshes {
                assert_ne!(m.color, Some(color), "{id}: a body's colour");
            }
            // The anchor: the normal ends at the contact, the impulse starts there.
            let anchor = if id == "b3" {
                arrow.origins[0] + arrow.vectors[0]
            } else {
                arrow.origins[0]
            };
            // Both bodies' boxes, placed at the contact, hold it.
            for m in &o.scene.meshes[..2] {
                let b = m.mesh.bounding_box();
                let mut world = geolab::math::Aabb::EMPTY;
                for c in b.corners() {
                    world = world.including(m.world_from_body.transform_point3(c));
                }
                let slack = 0.01 * world.diagonal();
                let inside = (0..3).all(|k| {
                    anchor[k] >= world.min[k] - slack && anchor[k] <= world.max[k] + slack
                });
                assert!(inside, "{id} on {mesh}: {anchor} is outside {}", m.name);
            }
            // Its length is the bodies' scale, not the view's.
            let length = arrow.vectors[0].length() * arrow.scale;
            let smaller = o.scene.meshes[..2]
                .iter()
                .map(|m| m.mesh.bounding_box().diagonal())
                .fold(f64::INFINITY, f64::min);
            assert!(length <= smaller, "{id}: {length} vs {smaller}");
        }
    }
}
