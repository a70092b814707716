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

/// Whether the matrix products run on AVX-512 here (candle's gemm picks its kernel at
/// run time, and a training run's f32 sums follow it).
fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

fn inputs(spec: &str) -> Inputs {
    Inputs::new(load_mesh(spec).unwrap(), spec)
}

#[test]
fn registry_ids_are_unique_and_in_teaching_order() {
    let ids: Vec<_> = lessons::all().iter().map(|l| l.id()).collect();
    assert_eq!(ids, ["a1", "a2", "a3", "b1", "b2", "b3", "b4", "b5"]);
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
            let outcome = lesson
                .run(&input, &params, &Progress::default())
                .unwrap_or_else(|e| panic!("{} step {step}: {e}", lesson.id()));
            assert!(!outcome.metrics.is_empty());
            assert!(!outcome.timings.is_empty());
            assert!(!outcome.scene.meshes.is_empty());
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

/// The figures the lesson texts quote for the lab's armadillo are what the code
/// measures (the texts are checked, not just written).
#[test]
fn lesson_texts_quote_measured_figures() {
    let Some(path) = common::shared_mesh("armadillo_low_low.obj") else {
        return;
    };
    let input = Inputs::new(
        geolab::mesh::read_obj(&path).unwrap(),
        path.to_string_lossy(),
    );
    let metric = |id: &str, step: usize, name: &str| -> f64 {
        let lesson = lessons::find(id).unwrap();
        let params = lesson.params_for_step(Some(step)).unwrap();
        let outcome = lesson.run(&input, &params, &Progress::default()).unwrap();
        outcome.metric_value(name).unwrap()
    };
    let close = |got: f64, quoted: f64, tol: f64| {
        assert!(
            (got - quoted).abs() <= tol,
            "text says {quoted}, code gives {got}"
        );
    };
    close(metric("a1", 1, "delta_norm_mean"), 1.16, 0.005);
    close(metric("a1", 2, "delta_norm_mean"), 0.50, 0.005);
    close(metric("a1", 2, "delta_norm_max"), 2.62, 0.005);
    assert!(metric("a1", 3, "reconstruction_max_error") < 1e-8);
    // a2's other figures are tagged in its text (tests/figures.rs).
    close(
        metric("a2", 6, "bbox_diagonal_final") / metric("a2", 6, "bbox_diagonal_initial"),
        0.163,
        0.0005,
    );
    let first_spreads = geolab::geometry::principal_spreads(input.mesh.positions());
    for (got, quoted) in first_spreads.iter().zip([29.4, 20.1, 12.6]) {
        close(*got, quoted, 0.05);
    }
    // B5 on the armadillo: one run per step, several figures each.
    let b5 = lessons::find("b5").unwrap();
    for (step, figures) in [
        (
            1,
            [
                ("mae_near_pct", 0.15, 0.02),
                ("sign_error_pct", 0.54, 0.2),
                ("mae_box", 15.0, 2.0),
            ],
        ),
        // The matrix products sum in another order without AVX-512, and 1500 steps
        // carry the difference: the text gives both machines' figures.
        if avx512() {
            (
                2,
                [
                    ("mae_near_pct", 0.17, 0.02),
                    ("sign_error_pct", 0.28, 0.1),
                    ("plane_mae_pct", 0.30, 0.03),
                ],
            )
        } else {
            (
                2,
                [
                    ("mae_near_pct", 0.22, 0.02),
                    ("sign_error_pct", 0.32, 0.1),
                    ("plane_mae_pct", 0.34, 0.03),
                ],
            )
        },
    ] {
        let params = b5.params_for_step(Some(step)).unwrap();
        let outcome = b5.run(&input, &params, &Progress::default()).unwrap();
        for (name, quoted, tol) in figures {
            close(outcome.metric_value(name).unwrap(), quoted, tol);
        }
    }
    close(metric("a1", 1, "delta_normal_mean"), 0.61, 0.005);
    close(metric("a1", 1, "delta_tangential_mean"), 0.90, 0.005);
    close(metric("a1", 2, "delta_normal_mean"), 0.50, 0.005);
    close(metric("a1", 2, "delta_tangential_mean"), 0.05, 0.005);
    let a2 = lessons::find("a2").unwrap();
    let last_middle = a2
        .run(
            &input,
            &a2.params_for_step(Some(6)).unwrap(),
            &Progress::default(),
        )
        .unwrap()
        .series_named("spread_middle")
        .and_then(|s| s.points.last().copied())
        .unwrap();
    assert_eq!(last_middle[0], 4000.0);
    close(last_middle[1], 2.20, 0.005);
    // a3's other armadillo figures are tagged in its text (tests/figures.rs).
    close(metric("a3", 4, "volume_ratio"), 1.056, 0.0005);
    close(metric("a3", 5, "eigenvalues_below_pass_band"), 52.0, 0.0);
    close(metric("a3", 5, "eigenvalue_max"), 1.47, 0.005);
    close(metric("b1", 4, "vertex_error_max"), 2.2, 0.005);
    close(metric("b1", 4, "vertex_error_max_over_edge"), 0.64, 0.005);
    close(metric("b1", 3, "max_diff_from_brute"), 0.0, 0.0);
    close(metric("b1", 5, "sign_disagreements"), 0.0, 0.0);
    close(metric("b2", 1, "angle_mean_deg"), 5.0, 0.05);
    close(metric("b2", 1, "angle_max_deg"), 46.0, 0.1);
    close(metric("b2", 2, "angle_mean_deg"), 4.4, 0.05);
    close(metric("b2", 2, "angle_max_deg"), 41.0, 0.5);
    close(metric("b2", 4, "angle_mean_deg"), 9.7, 0.05);
    close(metric("b2", 4, "angle_max_deg"), 87.0, 0.2);
    close(metric("b2", 5, "inside_vertices"), 1277.0, 0.0);
    close(metric("b2", 5, "deepest_sdf"), -37.4, 0.05);
    let b2 = lessons::find("b2").unwrap();
    let mut at_default_size = b2.params_for_step(Some(5)).unwrap();
    at_default_size
        .set_pair("b2", b2.params(), "other_size=0.6")
        .unwrap();
    let o = b2
        .run(&input, &at_default_size, &Progress::default())
        .unwrap();
    close(o.metric_value("inside_vertices").unwrap(), 459.0, 0.0);
    close(o.metric_value("deepest_sdf").unwrap(), -22.2, 0.05);
    close(
        metric("a1", 4, "reconstruction_max_error").log10(),
        -11.0,
        1.0,
    );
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
    assert_eq!(checked, 40);
}

/// The figures the texts quote for `builtin:bumpy`, the mesh every step loads: what a
/// student sees on a fresh install (no shared mesh needed).
#[test]
fn lesson_texts_quote_the_figures_of_builtin_bumpy() {
    let input = inputs("builtin:bumpy");
    // Each (lesson, step, settings) runs once; its metrics are looked up after.
    let runs = std::cell::RefCell::new(std::collections::HashMap::new());
    let metric = |id: &str, step: usize, set: &[&str], name: &str| -> f64 {
        let key = format!("{id} {step} {set:?}");
        let mut runs = runs.borrow_mut();
        let outcome = runs.entry(key).or_insert_with(|| {
            let lesson = lessons::find(id).unwrap();
            let mut params = lesson.params_for_step(Some(step)).unwrap();
            for pair in set {
                params.set_pair(id, lesson.params(), pair).unwrap();
            }
            lesson.run(&input, &params, &Progress::default()).unwrap()
        });
        outcome.metric_value(name).unwrap()
    };
    let close = |got: f64, quoted: f64, tol: f64, what: &str| {
        assert!(
            (got - quoted).abs() <= tol,
            "{what}: text says {quoted}, code gives {got}"
        );
    };
    // B5: the network's errors (seeded: the same on every run).
    for (step, name, quoted, tol) in [
        (1, "mae_near_pct", 0.17, 0.02),
        (1, "mae_box", 0.33, 0.05),
        (1, "sign_error_pct", 15.0, 2.0),
        (1, "plane_mae_pct", 7.6, 1.0),
        (2, "mae_near_pct", 0.17, 0.02),
        (2, "mae_box", 0.0095, 0.001),
        (2, "sign_error_pct", 0.14, 0.1),
        (2, "plane_mae_pct", 0.27, 0.03),
    ] {
        close(
            metric("b5", step, &[], name),
            quoted,
            tol,
            &format!("b5 {step} {name}"),
        );
    }
    close(
        metric("a1", 1, &[], "delta_norm_mean"),
        0.0116,
        5e-5,
        "a1 1 mean",
    );
    close(
        metric("a1", 1, &[], "delta_norm_max"),
        0.0331,
        5e-5,
        "a1 1 max",
    );
    close(
        metric("a1", 1, &[], "edge_length_mean"),
        0.0776,
        5e-5,
        "edge",
    );
    close(
        metric("a1", 2, &[], "delta_norm_mean"),
        0.0105,
        5e-5,
        "a1 2 mean",
    );
    close(
        metric("a1", 2, &[], "delta_norm_max"),
        0.0324,
        5e-5,
        "a1 2 max",
    );
    close(
        metric("a1", 2, &[], "delta_normal_mean"),
        0.0104,
        5e-5,
        "a1 2 normal",
    );
    close(
        metric("a1", 2, &[], "delta_tangential_mean"),
        0.0004,
        5e-5,
        "a1 2 tangential",
    );
    close(
        metric("a1", 3, &[], "reconstruction_max_error").log10(),
        -10.0,
        1.0,
        "a1 3",
    );
    close(
        metric("a1", 4, &[], "reconstruction_max_error").log10(),
        -13.0,
        1.0,
        "a1 4",
    );
    // The a2 steps' figures are tagged in a2's text (tests/figures.rs); the
    // introduction's are checked here.
    close(
        metric("a2", 1, &[], "volume_initial"),
        4.185,
        0.0005,
        "a2 volume",
    );
    close(
        metric("a2", 1, &[], "bbox_diagonal_initial"),
        3.534,
        0.0005,
        "a2 diagonal",
    );
    let first = geolab::geometry::principal_spreads(input.mesh.positions());
    for (got, quoted) in first.iter().zip([0.581, 0.577, 0.574]) {
        close(*got, quoted, 0.0005, "a2 first spreads");
    }
    // a3's volumes and diagonals are tagged in its text (tests/figures.rs); step 4's
    // growth (1.3 %) is a ratio minus one, checked here.
    close(
        metric("a3", 4, &[], "volume_ratio"),
        1.013,
        0.0005,
        "a3 step 4",
    );
    close(
        metric("a3", 5, &[], "eigenvalues_below_pass_band"),
        63.0,
        0.0,
        "a3 5",
    );
    close(metric("a3", 5, &[], "eigenvalue_max"), 1.50, 0.005, "a3 5");
    let below = |step| {
        metric(
            "a3",
            step,
            &["spectrum=true"],
            "eigenvalues_below_pass_band",
        )
    };
    close(below(2), 80.0, 0.0, "a3 2 spectrum");
    close(below(4), 171.0, 0.0, "a3 4 spectrum");
    close(
        metric("a3", 5, &["iterations=1000"], "volume_ratio"),
        1.086,
        0.0005,
        "a3 5 drift",
    );
    close(
        metric("b1", 3, &[], "max_diff_from_brute"),
        0.0,
        0.0,
        "b1 3",
    );
    close(
        metric("b1", 4, &[], "vertex_error_max"),
        0.045,
        0.0005,
        "b1 4",
    );
    close(
        metric("b1", 4, &[], "vertex_error_max_over_edge"),
        0.58,
        0.005,
        "b1 4",
    );
    close(
        metric("b1", 4, &[], "vertex_error_mean"),
        0.0023,
        0.00005,
        "b1 4",
    );
    close(metric("b1", 5, &[], "sign_disagreements"), 0.0, 0.0, "b1 5");
    close(metric("b1", 5, &[], "queries"), 3600.0, 0.0, "b1 5");
    // (step, mean, its tolerance: half a unit of the last digit quoted, max)
    let b2 = [
        (1, 0.42, 0.005, 3.0),
        (2, 0.41, 0.005, 3.0),
        (4, 1.0, 0.05, 6.8),
    ];
    for (step, mean, tol, max) in b2 {
        let what = format!("b2 step {step}");
        close(metric("b2", step, &[], "angle_mean_deg"), mean, tol, &what);
        close(metric("b2", step, &[], "angle_max_deg"), max, 0.05, &what);
    }
    close(metric("b2", 5, &[], "inside_vertices"), 308.0, 0.0, "b2 5");
    close(metric("b2", 5, &[], "deepest_sdf"), -0.059, 0.0005, "b2 5");
}

/// B1's claims about the open cube: parity disagrees on 402 of 3,600 samples of the
/// plane z = 0, and the winding number calls 54 % of them inside.
#[test]
fn b1_text_figures_on_the_open_cube() {
    let Some(path) = common::shared_mesh("cube_no_bottom.obj") else {
        return;
    };
    let input = Inputs::new(
        geolab::mesh::read_obj(&path).unwrap(),
        path.to_string_lossy(),
    );
    let b1 = lessons::find("b1").unwrap();
    let run = |pairs: &[&str]| {
        let mut p = Params::defaults(b1.params());
        for pair in pairs {
            p.set_pair("b1", b1.params(), pair).unwrap();
        }
        b1.run(&input, &p, &Progress::default()).unwrap()
    };
    let o = run(&["axis=z", "resolution=60", "show=sign_disagreement"]);
    assert_eq!(o.metric_value("sign_disagreements"), Some(402.0));
    let o = run(&["axis=z", "resolution=60", "sign=winding"]);
    let inside = o.metric_value("inside_fraction").unwrap();
    assert!((inside - 0.54).abs() < 0.005, "{inside}");
}

/// A3's text derives figures from the transfer function alone: they are checked here
/// (the measured ones, such as the largest eigenvalue 1.47, by
/// `lesson_texts_quote_measured_figures`).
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

/// A2's resolution figures: the finer `armadillo.obj` keeps more volume under the same
/// λ and iterations, and about seven times the iterations bring it near the coarse
/// mesh's figure.
#[test]
fn a2_resolution_figures_on_the_finer_armadillo() {
    let Some(path) = common::shared_mesh("armadillo.obj") else {
        return;
    };
    let input = Inputs::new(geolab::mesh::read_obj(&path).unwrap(), "armadillo.obj");
    let Some(coarse) = common::shared_mesh("armadillo_low_low.obj") else {
        return;
    };
    let coarse = geolab::mesh::read_obj(&coarse).unwrap().vertex_count() as f64;
    let ratio_of_vertices = input.mesh.vertex_count() as f64 / coarse;
    assert!(
        (ratio_of_vertices - 7.3).abs() < 0.05,
        "{ratio_of_vertices}"
    );
    let a2 = lessons::find("a2").unwrap();
    let ratio = |iterations: &str| {
        let mut p = Params::defaults(a2.params());
        p.set_pair("a2", a2.params(), "lambda=0.3").unwrap();
        p.set_pair("a2", a2.params(), iterations).unwrap();
        let o = a2.run(&input, &p, &Progress::default()).unwrap();
        o.metric_value("volume_ratio").unwrap()
    };
    assert!((ratio("iterations=100") - 0.82).abs() < 0.005);
    assert!((ratio("iterations=730") - 0.43).abs() < 0.005);
}

/// A1's figures for the shipped `builtin:bumpy` (no shared mesh needed).
#[test]
fn a1_text_figures_on_bumpy() {
    let input = inputs("builtin:bumpy");
    let a1 = lessons::find("a1").unwrap();
    let o = a1
        .run(
            &input,
            &a1.params_for_step(Some(1)).unwrap(),
            &Progress::default(),
        )
        .unwrap();
    let along = o.metric_value("delta_normal_mean").unwrap();
    let across = o.metric_value("delta_tangential_mean").unwrap();
    assert!((along - 0.0108).abs() < 0.00005, "{along}");
    assert!((across - 0.0031).abs() < 0.00005, "{across}");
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

fn assert_quoted(got: Option<f64>, quoted: f64, tol: f64, what: &str) {
    let got = got.unwrap_or_else(|| panic!("{what}: absent"));
    assert!(
        (got - quoted).abs() <= tol,
        "{what}: text says {quoted}, code gives {got}"
    );
}

/// B3's and B4's figures for `builtin:bumpy` as body 2, what every step loads.
#[test]
fn b3_b4_text_figures_on_builtin_bumpy() {
    let input = inputs("builtin:bumpy");
    let m = |o: &geolab::lessons::Outcome, name: &str| o.metric_value(name);
    let o = run_step(&input, "b3", 1, &[]);
    assert_quoted(m(&o, "toi"), 5.104, 0.0005, "b3 1 toi");
    assert_quoted(m(&o, "iterations"), 12.0, 0.0, "b3 1 iterations");
    assert_quoted(m(&o, "tolerance"), 7.11e-4, 0.005e-4, "b3 tolerance");
    let o = run_step(&input, "b3", 2, &[]);
    assert_quoted(m(&o, "toi"), 5.106, 0.0005, "b3 2 toi");
    assert_quoted(m(&o, "iterations"), 2501.0, 0.0, "b3 2 iterations");
    assert_quoted(m(&o, "dt"), 0.00204, 0.000005, "b3 2 dt");
    assert!(m(&o, "distance_at_toi").unwrap() < 0.0);
    let o = run_step(&input, "b3", 3, &[]);
    assert_quoted(m(&o, "toi"), 5.105, 0.0005, "b3 3 toi");
    assert_quoted(m(&o, "iterations"), 89.0, 0.0, "b3 3 iterations");
    let o = run_step(&input, "b3", 4, &[]);
    for (name, lo, hi) in [
        ("toi_sphere_fixed_step", 5.032, 5.032),
        ("toi_sphere_sdf", 5.032, 5.032),
        ("toi_sphere_ca", 5.032, 5.032),
        ("toi_obb_fixed_step", 5.073, 5.075),
        ("toi_obb_ca", 5.073, 5.075),
        ("toi_aabb_fixed_step", 5.089, 5.093),
        ("toi_aabb_ca", 5.089, 5.093),
        ("toi_mesh_fixed_step", 5.104, 5.106),
        ("toi_mesh_ca", 5.104, 5.106),
    ] {
        let v = m(&o, name).unwrap();
        assert!(v >= lo - 0.0005 && v <= hi + 0.0005, "{name}: {v}");
    }
    let o = run_step(&input, "b3", 5, &[]);
    assert_quoted(m(&o, "toi"), 5.032, 0.0005, "b3 5 toi");
    assert_quoted(m(&o, "iterations"), 13.0, 0.0, "b3 5 iterations");
    let o = run_step(&input, "b3", 6, &[]);
    assert_eq!(m(&o, "toi"), None, "fixed-step tunnels");
    assert_quoted(m(&o, "iterations"), 11.0, 0.0, "b3 6 steps");
    let o = run_step(&input, "b3", 6, &["method=ca"]);
    assert_quoted(m(&o, "toi"), 0.02350, 0.000005, "b3 6 ca");
    assert_quoted(m(&o, "iterations"), 2.0, 0.0, "b3 6 ca iterations");
    let o = run_step(&input, "b3", 7, &[]);
    assert_quoted(m(&o, "toi"), 1.836, 0.0005, "b3 7 fixed");
    assert_quoted(
        m(&run_step(&input, "b3", 7, &["method=sdf"]), "toi"),
        1.834,
        0.0005,
        "b3 7 sdf",
    );
    let o = run_step(&input, "b3", 7, &["method=ca"]);
    assert_quoted(m(&o, "toi"), 1.585, 0.0005, "b3 7 ca");
    assert_quoted(m(&o, "iterations"), 3.0, 0.0, "b3 7 ca iterations");

    let o = run_step(&input, "b4", 1, &[]);
    assert_quoted(m(&o, "mass_1"), 0.01046, 0.000005, "mass 1");
    assert_quoted(m(&o, "mass_2"), 4.185, 0.0005, "mass 2");
    assert_quoted(m(&o, "normal_speed_before"), -2.011, 0.0005, "b4 1 v_n");
    assert_quoted(m(&o, "normal_speed_after"), 2.011, 0.0005, "b4 1 v_n after");
    assert_quoted(m(&o, "impulse"), 0.00789, 0.000005, "b4 1 impulse");
    assert_quoted(m(&o, "energy_before"), 3.857, 0.0005, "b4 1 energy");
    assert!(m(&o, "energy_change_relative").unwrap().abs() < 1e-15);
    assert!(m(&o, "momentum_change_relative").unwrap() < 1e-15);
    assert!(m(&o, "angular_momentum_change_relative").unwrap() < 1e-15);
    assert_quoted(m(&o, "speed_1_after"), 0.81, 0.005, "b4 1 speed");
    assert_quoted(m(&o, "spin_1_after"), 10.1, 0.05, "b4 1 spin");
    let o = run_step(&input, "b4", 2, &[]);
    assert_quoted(m(&o, "impulse"), 0.00395, 0.000005, "b4 2 impulse");
    assert!(m(&o, "normal_speed_after").unwrap().abs() < 1e-14);
    assert_quoted(
        m(&o, "energy_change_relative"),
        -0.0010,
        0.00005,
        "b4 2 energy",
    );
    let o = run_step(&input, "b4", 3, &[]);
    assert_quoted(
        m(&o, "inertia_trace_point_masses_2"),
        8.373,
        0.0005,
        "trace points",
    );
    assert_quoted(m(&o, "inertia_trace_solid_2"), 5.037, 0.0005, "trace solid");
    assert_quoted(
        m(&o, "inertia_trace_point_masses_1"),
        0.001190,
        0.0000005,
        "trace points 1",
    );
    assert_quoted(
        m(&o, "inertia_trace_solid_1"),
        0.000542,
        0.0000005,
        "trace solid 1",
    );
    assert_quoted(m(&o, "impulse"), 0.0145, 0.00005, "b4 3 impulse");
    assert_quoted(m(&o, "spin_1_after"), 8.2, 0.05, "b4 3 spin");
    assert_quoted(m(&o, "energy_before"), 3.943, 0.0005, "b4 3 energy");
}

/// The same lessons' figures with the lab's armadillo as body 2.
#[test]
fn b3_b4_text_figures_on_the_armadillo() {
    let Some(path) = common::shared_mesh("armadillo_low_low.obj") else {
        return;
    };
    let input = Inputs::new(
        geolab::mesh::read_obj(&path).unwrap(),
        path.to_string_lossy(),
    );
    let m = |o: &geolab::lessons::Outcome, name: &str| o.metric_value(name);
    let o = run_step(&input, "b3", 1, &[]);
    assert_quoted(m(&o, "toi"), 24.65, 0.005, "toi");
    assert_quoted(m(&o, "iterations"), 48.0, 0.0, "iterations");
    assert_quoted(m(&o, "tolerance"), 0.0437, 0.00005, "tolerance");
    let o = run_step(&input, "b3", 3, &[]);
    assert_quoted(m(&o, "toi"), 24.65, 0.005, "sdf toi");
    assert_quoted(m(&o, "iterations"), 39.0, 0.0, "sdf iterations");
    let o = run_step(&input, "b3", 5, &[]);
    assert_quoted(m(&o, "toi"), 23.77, 0.005, "rigid toi");
    assert_quoted(m(&o, "iterations"), 36.0, 0.0, "rigid iterations");
    let o = run_step(&input, "b3", 1, &["proxy=sphere"]);
    assert_quoted(m(&o, "toi"), 22.98, 0.005, "sphere");
    let o = run_step(&input, "b4", 1, &[]);
    assert_quoted(m(&o, "mass_1"), 2435.0, 0.5, "mass 1");
    assert_quoted(m(&o, "mass_2"), 68203.0, 0.5, "mass 2");
    assert_quoted(m(&o, "impulse"), 8040.0, 5.0, "impulse");
    assert_quoted(m(&o, "normal_speed_before"), -9.83, 0.005, "v_n");
    assert!(m(&o, "energy_change_relative").unwrap().abs() < 1e-15);
    let o = run_step(&input, "b4", 2, &[]);
    assert_quoted(m(&o, "impulse"), 4020.0, 5.0, "plastic impulse");
    assert_quoted(
        m(&o, "energy_change_relative"),
        -0.0103,
        0.00005,
        "plastic energy",
    );
    let o = run_step(&input, "b4", 3, &[]);
    assert_quoted(m(&o, "impulse"), 14900.0, 50.0, "point impulse");
    assert_quoted(
        m(&o, "inertia_trace_point_masses_2"),
        1.943e8,
        0.0005e8,
        "trace",
    );
    assert_quoted(
        m(&o, "inertia_trace_solid_2"),
        1.213e8,
        0.0005e8,
        "trace solid",
    );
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
    // Published at step 1 and every 25 steps, each with the steps so far.
    assert_eq!(*seen.lock().unwrap(), vec![1.0, 25.0, 50.0]);
    assert_eq!(first.metric_value("steps"), Some(60.0));
    let plane = first.scene.planes[0].values.clone();
    // A display change: re-drawn from the state, the same network.
    let mut again = input.clone();
    again.previous = first.state.clone();
    again.redraw_only = true;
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
    assert!(
        from_file.notes.iter().any(|n| n.contains("loaded")),
        "{:?}",
        from_file.notes
    );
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
