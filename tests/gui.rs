//! The real app driven headless by egui_kittest on wgpu (lavapipe on a machine without
//! a GPU: `mesa-vulkan-drivers`, which `.ci/run` installs).

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

// As the `geolab` binary does, so that the figures are the binary's (the library
// leaves the allocator to the binary).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::time::{Duration, Instant};

use egui::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use geolab::app::{GeolabApp, GuiOptions};

fn harness(options: GuiOptions) -> Harness<'static, GeolabApp> {
    harness_of_size(options, egui::vec2(1280.0, 800.0))
}

fn harness_of_size(options: GuiOptions, size: egui::Vec2) -> Harness<'static, GeolabApp> {
    let options = GuiOptions {
        ignore_storage: true,
        ..options
    };
    let mut h = Harness::builder()
        .with_size(size)
        .wgpu()
        .build_eframe(move |cc| GeolabApp::new(cc, options).unwrap());
    settle(&mut h);
    h
}

/// Steps frames until no job runs and a result is shown (or fails after 60 s).
fn settle(h: &mut Harness<'static, GeolabApp>) {
    let start = Instant::now();
    loop {
        h.step();
        let app = h.state();
        if !app.is_busy() && app.outcome().is_some() {
            h.run_steps(2);
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the app did not settle"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn wait_until(h: &mut Harness<'static, GeolabApp>, what: &str, done: impl Fn(&GeolabApp) -> bool) {
    let start = Instant::now();
    while !done(h.state()) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    h.run_steps(2);
}

#[test]
fn every_lesson_can_be_selected_run_and_shows_its_metrics() {
    let mut h = harness(GuiOptions::default());
    for (label, metric) in [
        ("a2 — Laplacian smoothing and its shrinkage", "volume_ratio"),
        ("a3 — Taubin λ|μ smoothing", "pass_band"),
        ("a1 — Differential coordinates", "delta_norm_mean"),
        ("b1 — Signed distance fields", "queries_per_sec"),
        ("b2 — Vertex normals as a vector field", "angle_mean_deg"),
    ] {
        h.get_by_label(label).click();
        h.step();
        settle(&mut h);
        let id = &label[..2];
        assert_eq!(h.state().lesson().id(), id);
        assert!(h.state().outcome().unwrap().metric_value(metric).is_some());
        h.get_by_label(metric);
    }
}

#[test]
fn changing_a_slider_reruns_the_lesson() {
    let mut h = harness(GuiOptions {
        lesson: Some("a3".into()),
        ..Default::default()
    });
    let before = h
        .state()
        .outcome()
        .unwrap()
        .metric_value("pass_band")
        .unwrap();
    // The first slider of A3 is λ.
    h.get_all_by_role(Role::Slider)
        .next()
        .unwrap()
        .set_value_accesskit(0.29);
    h.step();
    wait_until(&mut h, "the re-run", |app| {
        !app.is_busy() && app.outcome().and_then(|o| o.metric_value("pass_band")) != Some(before)
    });
    assert_eq!(h.state().params().float("lambda").unwrap(), 0.29);
    let k = h
        .state()
        .outcome()
        .unwrap()
        .metric_value("pass_band")
        .unwrap();
    assert!((k - (1.0 / 0.29 - 1.0 / 0.34)).abs() < 1e-12);
}

/// Exploring around a step's preset keeps the step on screen, marked "modified";
/// Reset step applies the preset again. The step controls never move.
#[test]
fn a_change_keeps_the_step_and_reset_restores_it() {
    let mut h = harness(GuiOptions {
        lesson: Some("b1".into()),
        step: Some(3),
        mesh: Some("builtin:cube".into()),
        set: vec!["resolution=20".into()],
        ..Default::default()
    });
    // `--set` after `--step` already moves away from the preset.
    h.get_by_label("step 3 of 6 · modified");
    h.get_by_label("Reset step").click();
    h.step();
    settle(&mut h);
    let next = h.get_by_label("Next >").rect();
    h.get_by_label("step 3 of 6");
    assert_eq!(h.state().params().int("resolution").unwrap(), 120);
    // The plane normal to z: the step stays, the text stays, the run follows.
    h.get_by_label("z").click();
    h.step();
    settle(&mut h);
    assert_eq!(h.state().params().choice_id("axis").unwrap(), "z");
    h.get_by_label("step 3 of 6 · modified");
    h.get_by_label("Exact distance over a BVH, sign by pseudonormal");
    assert_eq!(h.get_by_label("Next >").rect(), next, "Next moved");
    h.get_by_label("Reset step").click();
    h.step();
    settle(&mut h);
    assert_eq!(h.state().params().choice_id("axis").unwrap(), "y");
    h.get_by_label("step 3 of 6");
    // On to the next step: the buttons stay where they were.
    h.get_by_label("Next >").click();
    h.step();
    settle(&mut h);
    h.get_by_label("step 4 of 6");
    assert_eq!(h.get_by_label("Next >").rect(), next, "Next moved");
}

/// Stop keeps what a long run has so far, marked "stopped early"; Cancel discards and
/// the previous result stays, marked as not matching the parameters.
#[test]
fn stop_keeps_the_iterations_done_and_cancel_marks_the_old_result() {
    let mut h = harness(GuiOptions {
        lesson: Some("a2".into()),
        mesh: Some("builtin:bumpy".into()),
        set: vec!["iterations=10".into()],
        ..Default::default()
    });
    let first = h.state().outcome().unwrap().metric_value("volume_final");
    // A long run (the second slider is the iteration count): Stop once it runs.
    h.get_all_by_role(Role::Slider)
        .nth(1)
        .unwrap()
        .set_value_accesskit(100_000.0);
    h.step();
    h.get_by_label("from the previous run: the parameters changed; the new run is on its way");
    wait_for_button(&mut h, "Stop");
    // Some iterations first (the run reports its progress as it goes).
    wait_until(&mut h, "some iterations", |app| {
        app.run_progress()
            .is_some_and(|(fraction, _)| fraction > 0.0)
    });
    h.get_by_label("Stop").click();
    wait_until(&mut h, "the stopped run", |app| {
        !app.is_busy() && app.outcome().and_then(|o| o.metric_value("volume_final")) != first
    });
    let o = h.state().outcome().unwrap();
    let done = o.metric_value("iterations_done").unwrap();
    assert!(done > 0.0 && done < 100_000.0, "{done}");
    assert!(
        o.notes.iter().any(|n| n.contains("stopped early")),
        "{:?}",
        o.notes
    );
    assert!(h.state().stale_reason().is_none());
    // Cancel: the stopped result stays, marked as the previous run's.
    h.get_all_by_role(Role::Slider)
        .next()
        .unwrap()
        .set_value_accesskit(0.2);
    h.step();
    wait_for_button(&mut h, "Cancel");
    h.get_by_label("Cancel").click();
    wait_until(&mut h, "the cancel", |app| !app.is_busy());
    let kept = h.state().outcome().unwrap().metric_value("iterations_done");
    assert_eq!(kept, Some(done));
    h.get_by_label("from the previous run: the new run was cancelled; press Run to start it again");
}

/// Steps frames until a button labelled `label` is on screen (a run shows Cancel and
/// Stop only while it runs).
fn wait_for_button(h: &mut Harness<'static, GeolabApp>, label: &str) {
    let start = Instant::now();
    while h.query_by_label(label).is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no {label} button"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// No two widgets of the parameter panel overlap, for every lesson, at the window's
/// smallest and a large size (a choice row that wrapped drew over the next row, and a
/// click then picked whatever was underneath).
#[test]
fn parameter_widgets_never_overlap() {
    use egui_kittest::kittest::by;
    let interactive = [
        Role::Button,
        Role::Slider,
        Role::CheckBox,
        Role::ComboBox,
        Role::SpinButton,
        Role::TextInput,
    ];
    let mut checked = 0;
    for size in [egui::vec2(1280.0, 800.0), egui::vec2(1920.0, 1080.0)] {
        for lesson in geolab::lessons::all() {
            let options = GuiOptions {
                lesson: Some(lesson.id().into()),
                mesh: Some("builtin:icosphere:2".into()),
                ignore_storage: true,
                ..Default::default()
            };
            let mut h = Harness::builder()
                .with_size(size)
                .wgpu()
                .build_eframe(move |cc| GeolabApp::new(cc, options).unwrap());
            settle(&mut h);
            // The parameter widgets: above the Run button, in the right-hand panel.
            let run = h.get_by_label("Run").rect();
            let widgets: Vec<(String, egui::Rect)> = h
                .query_all(by().predicate(|n| interactive.contains(&n.role())))
                .map(|n| (format!("{n:?}"), n.rect()))
                .filter(|(_, r)| r.min.x >= run.min.x - 1.0 && r.max.y <= run.min.y)
                .collect();
            assert!(
                widgets.len() >= lesson.params().len(),
                "{}: only {} widgets found",
                lesson.id(),
                widgets.len()
            );
            for (i, (a, ra)) in widgets.iter().enumerate() {
                for (b, rb) in &widgets[i + 1..] {
                    let overlap = ra.intersect(*rb);
                    assert!(
                        overlap.width() <= 0.5 || overlap.height() <= 0.5,
                        "{} at {size:?}: {a} overlaps {b}",
                        lesson.id()
                    );
                }
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * geolab::lessons::all().len());
}

/// A plot follows new data (a fresh view per run), and the mouse wheel over it neither
/// zooms nor pans it without Ctrl.
#[test]
fn plots_follow_new_data_and_ignore_the_plain_wheel() {
    let mut h = harness(GuiOptions {
        lesson: Some("a2".into()),
        mesh: Some("builtin:icosphere:2".into()),
        set: vec!["iterations=50".into()],
        ..Default::default()
    });
    let bounds = |h: &Harness<'static, GeolabApp>| {
        let id = h.state().shown_plot_id().unwrap();
        *egui_plot::PlotMemory::load(&h.ctx, id)
            .expect("the plot was drawn")
            .bounds()
    };
    let before = bounds(&h);
    assert!(
        before.max()[0] >= 50.0 && before.min()[0] <= 0.0,
        "{before:?}"
    );
    // The wheel over the plot: the view stays.
    // Into the plot, below the row of series buttons.
    let button = h.get_all_by_label("volume").next().unwrap().rect();
    let below = button.left_bottom() + egui::vec2(80.0, 80.0);
    h.input_mut().events.push(egui::Event::PointerMoved(below));
    h.input_mut().events.push(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Line,
        delta: egui::vec2(0.0, -5.0),
        modifiers: egui::Modifiers::NONE,
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
    });
    h.run_steps(3);
    assert_eq!(bounds(&h), before, "the wheel moved the plot");
    // More iterations: the new run's plot shows all of them.
    h.get_all_by_role(Role::Slider)
        .nth(1)
        .unwrap()
        .set_value_accesskit(400.0);
    h.step();
    wait_until(&mut h, "the re-run", |app| {
        !app.is_busy()
            && app.params().int("iterations").unwrap() == 400
            && app.stale_reason().is_none()
    });
    let after = bounds(&h);
    assert!(
        after.max()[0] >= 400.0,
        "the plot kept the old range: {after:?}"
    );
}

/// A display-only parameter re-draws from the last run's field at once; Repeat always
/// computes again (every repeat timed).
#[test]
fn display_parameters_redraw_and_repeat_computes() {
    // 1920 × 1080: at 1280 × 800 the Repeat button is below the right panel's fold.
    let mut h = harness_of_size(
        GuiOptions {
            lesson: Some("b1".into()),
            mesh: Some("builtin:cube".into()),
            set: vec!["resolution=20".into()],
            ..Default::default()
        },
        egui::vec2(1920.0, 1080.0),
    );
    assert!(h.state().outcome().unwrap().notes.is_empty());
    // "colour by" is a combo box: open it, pick the nearest-vertex error.
    h.query_all(egui_kittest::kittest::by().role(Role::ComboBox))
        .find(|n| format!("{n:?}").contains("colour by") || n.value().as_deref() == Some("sdf"))
        .expect("the colour-by combo box")
        .click();
    h.run_steps(2);
    h.get_by_label("vertex_error").click();
    h.step();
    wait_until(&mut h, "the re-draw", |app| {
        !app.is_busy()
            && app.params().choice_id("show").unwrap() == "vertex_error"
            && app.stale_reason().is_none()
    });
    let o = h.state().outcome().unwrap();
    assert!(
        o.notes.iter().any(|n| n.contains("re-drawn")),
        "{:?}",
        o.notes
    );
    assert_eq!(o.scene.planes[0].name, "nearest-vertex error");
    // Repeat ×5 (the default count): computed, five timings per phase.
    h.get_by_label("Repeat").click();
    h.step();
    wait_until(&mut h, "the repeats", |app| {
        !app.is_busy() && app.outcome().is_some_and(|o| o.notes.is_empty())
    });
    h.get_by_label("median (min–max) of 5");
}

#[test]
fn next_applies_the_step_preset() {
    let mut h = harness(GuiOptions {
        lesson: Some("a2".into()),
        ..Default::default()
    });
    h.get_by_label("Next >").click();
    h.step();
    settle(&mut h);
    assert_eq!(h.state().params().float("lambda").unwrap(), 0.8);
    assert_eq!(h.state().params().int("iterations").unwrap(), 100);
    h.get_by_label("step 1 of 6");
    // The right-arrow key goes on to step 2.
    h.key_press(egui::Key::ArrowRight);
    h.step();
    settle(&mut h);
    assert_eq!(h.state().params().float("lambda").unwrap(), 0.3);
    assert_eq!(h.state().params().int("iterations").unwrap(), 20);
}

/// A step loads the mesh its figures are for, says so, and keeps the lab's mesh when
/// that is the one on screen; `--mesh` overrides a `--step`'s mesh.
#[test]
fn a_step_loads_its_mesh_unless_the_labs_is_on_screen() {
    let mut h = harness(GuiOptions {
        lesson: Some("a2".into()),
        mesh: Some("builtin:torus".into()),
        ..Default::default()
    });
    assert_eq!(h.state().inputs().unwrap().mesh_name, "builtin:torus");
    h.get_by_label("Next >").click();
    h.step();
    settle(&mut h);
    assert_eq!(h.state().inputs().unwrap().mesh_name, "builtin:bumpy");
    h.get_by_label("Figures for builtin:bumpy (on screen)");
    h.get_by_label_contains("not in the mesh folder; put it there");
    // The run shown is the step's, on the step's mesh.
    assert_eq!(h.state().params().float("lambda").unwrap(), 0.8);
    assert_eq!(
        h.state().outcome().unwrap().metric_value("iterations_done"),
        Some(100.0)
    );

    // A file named as the step's lab mesh stays on screen from step to step.
    let dir = tempfile::tempdir().unwrap();
    let lab = dir.path().join("armadillo_low_low.obj");
    geolab::mesh::write_obj(
        &lab,
        &geolab::mesh::load_mesh("builtin:icosphere:2").unwrap(),
    )
    .unwrap();
    let mut h = harness(GuiOptions {
        lesson: Some("a2".into()),
        mesh: Some(lab.display().to_string()),
        step: Some(1),
        ..Default::default()
    });
    assert_eq!(
        h.state().inputs().unwrap().mesh_name,
        lab.display().to_string()
    );
    h.key_press(egui::Key::ArrowRight);
    h.step();
    settle(&mut h);
    assert_eq!(h.state().params().int("iterations").unwrap(), 20);
    assert_eq!(
        h.state().inputs().unwrap().mesh_name,
        lab.display().to_string()
    );
    h.get_by_label("and for the lab's armadillo_low_low.obj (on screen)");
    h.get_by_label("Load builtin:bumpy").click();
    h.step();
    settle(&mut h);
    assert_eq!(h.state().inputs().unwrap().mesh_name, "builtin:bumpy");
    assert_eq!(h.state().params().int("iterations").unwrap(), 20);
}

#[test]
fn a_bad_mesh_shows_its_error_and_keeps_the_old_mesh() {
    let mut h = harness(GuiOptions::default());
    let before = h.state().inputs().unwrap().mesh_name.clone();
    let label = "Path or builtin:NAME:";
    h.get_by_role_and_label(Role::TextInput, label).focus();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get_by_role_and_label(Role::TextInput, label)
        .type_text("/no/such/mesh.obj");
    h.step();
    h.get_by_label("Load").click();
    h.step();
    wait_until(&mut h, "the load error", |app| app.mesh_error().is_some());
    let error = h.state().mesh_error().unwrap().to_owned();
    assert!(error.contains("/no/such/mesh.obj"), "{error}");
    h.get_by_label_contains("cannot read mesh file");
    assert_eq!(h.state().inputs().unwrap().mesh_name, before);
}

#[test]
fn export_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(GuiOptions {
        lesson: Some("a2".into()),
        export_dir: Some(dir.path().to_owned()),
        ..Default::default()
    });
    h.get_by_label("Export (Ctrl+E)").click();
    h.step();
    wait_until(&mut h, "the PNG", |app| match app.export_status() {
        Some(Ok(m)) => m.contains("viewport.png"),
        Some(Err(e)) => panic!("{e}"),
        None => false,
    });
    let folder = std::fs::read_dir(dir.path())
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    for file in [
        "run.json",
        "metrics.csv",
        "series-volume.csv",
        "samples.csv",
        "mesh.obj",
        "mesh.ply",
        "viewport.png",
    ] {
        assert!(
            folder.join(file).is_file(),
            "{file} missing in {}",
            folder.display()
        );
    }
    let metrics = std::fs::read_to_string(folder.join("metrics.csv")).unwrap();
    assert!(
        metrics
            .starts_with("lambda,iterations,weights,status,message,iterations_done,volume_initial"),
        "{metrics}"
    );
    let png = image::open(folder.join("viewport.png")).unwrap();
    assert!(png.width() > 100 && png.height() > 100);
    // The report page, with the viewport picture once it arrived and every plot.
    let html = std::fs::read_to_string(folder.join("report.html")).unwrap();
    assert!(html.contains("the 3D view when exported") && html.contains("data:image/png;base64,"));
    assert!(
        folder.join("report-viewport.png").is_file() && folder.join("report-volume.svg").is_file()
    );
    let md = std::fs::read_to_string(folder.join("report.md")).unwrap();
    assert!(md.contains("geolab run a2 --mesh builtin:bumpy"), "{md}");
}

/// The Sweep view over every lesson, at two window sizes: it opens and draws beside
/// the 3D view (docked, never over it: the view and its toolbar end where the Sweep
/// view begins); a2's and a3's presets run in it (on two meshes), give every row,
/// a3's with failed ones marked, and loading a run sets that run's parameters in the
/// lesson and shows its result.
#[test]
fn the_sweep_window_runs_presets_and_a_run_loads_into_the_lesson() {
    for size in [egui::vec2(1280.0, 800.0), egui::vec2(1920.0, 1080.0)] {
        let mut h = harness_of_size(
            GuiOptions {
                lesson: Some("a1".into()),
                mesh: Some("builtin:icosphere:2".into()),
                ..Default::default()
            },
            size,
        );
        let ctx = h.ctx.clone();
        for i in 0..geolab::lessons::all().len() {
            h.state_mut().select_lesson(&ctx, i);
            h.state_mut().open_sweep();
            // Its run shown: B3/B4 add the timeline row under the toolbar.
            settle(&mut h);
            let lesson = h.state().lesson().id();
            let presets = h.state().lesson().text().sweeps;
            for p in &presets {
                let _ = h.get_by_role_and_label(Role::Button, &p.name);
            }
            let sweep = h.get_by_label("Sweep").rect();
            let close = h.get_by_role_and_label(Role::Button, "Close").rect();
            let view = h.get_by_label("3D viewport").rect();
            let fit = h.get_by_label("Fit (F)").rect();
            assert!(
                view.width() > 150.0,
                "{lesson} at {size:?}: the 3D view is {view:?}"
            );
            let mut parts = vec![("3D view", view), ("its toolbar", fit)];
            if let Some(play) = h.query_by_label("Play (Space)") {
                parts.push(("its timeline", play.rect()));
            }
            if ["b3", "b4"].contains(&lesson) {
                assert!(parts.len() == 3, "{lesson}: no timeline");
            }
            for (what, r) in parts {
                assert!(
                    r.max.x <= sweep.min.x && r.max.x <= close.min.x,
                    "{lesson} at {size:?}: {what} {r:?} reaches into the Sweep view at {sweep:?}"
                );
            }
        }
    }
    for (lesson, preset, mesh, runs) in [
        ("a3", "stability", "builtin:icosphere:2", 400),
        ("a2", "lambda", "builtin:torus", 9),
    ] {
        let mut h = harness(GuiOptions {
            lesson: Some(lesson.into()),
            mesh: Some(mesh.into()),
            sweep: Some(preset.into()),
            ..Default::default()
        });
        wait_until(&mut h, "the sweep", |app| {
            !app.is_sweeping() && !app.sweep_rows().is_empty()
        });
        let rows = h.state().sweep_rows();
        assert_eq!(
            rows.len(),
            runs,
            "{lesson}: {:?}",
            h.state().sweep_message()
        );
        assert!(
            rows.iter().enumerate().all(|(i, r)| r.index == i),
            "rows in grid order"
        );
        if lesson == "a3" {
            assert!(
                rows.iter()
                    .any(|r| r.status != geolab::report::RunStatus::Ok)
            );
        }
        let _ = h.get_by_role_and_label(Role::Button, "Save CSV and report");
        let chosen = rows
            .iter()
            .rev()
            .find(|r| r.status == geolab::report::RunStatus::Ok)
            .unwrap()
            .clone();
        let ctx = h.ctx.clone();
        h.state_mut().load_sweep_run(&ctx, chosen.index);
        settle(&mut h);
        for (key, value) in chosen.params.iter() {
            assert_eq!(h.state().params().get(key), Some(value), "{lesson}: {key}");
        }
        let shown = h
            .state()
            .finished_outcome()
            .unwrap()
            .metric_value("volume_ratio");
        let swept = chosen
            .metrics
            .iter()
            .find(|m| m.name == "volume_ratio")
            .and_then(|m| m.value);
        assert_eq!(shown, swept, "{lesson}: the loaded run is the swept one");
    }
}

#[test]
fn keys_toggle_the_view_and_the_help() {
    let mut h = harness(GuiOptions::default());
    assert!(!h.state().viewport().flags.wireframe);
    h.key_press(egui::Key::W);
    h.step();
    assert!(h.state().viewport().flags.wireframe);
    h.key_press(egui::Key::A);
    h.step();
    assert!(h.state().viewport().flags.axes);
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    h.get_by_label("wireframe on/off");
    // Every key the view answers to is in the help, C and Esc included.
    h.get_by_label("cut the mesh at the plane of samples on/off");
    h.get_by_label("close this help");
    h.key_press(egui::Key::C);
    h.step();
    assert!(!h.state().viewport().flags.cut);
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert!(h.query_by_label("close this help").is_none());
}

#[test]
fn the_viewport_draws_the_mesh() {
    let mut h = harness(GuiOptions {
        mesh: Some("builtin:torus".into()),
        ..Default::default()
    });
    let image = h.render().unwrap();
    let rect = h.state().viewport().rect.unwrap();
    let ppp = h.state().viewport().pixels_per_point;
    let (cx, cy) = (
        (rect.center().x * ppp) as u32,
        (rect.center().y * ppp) as u32,
    );
    // Sample a horizontal line through the middle: the torus's ring crosses it, so
    // some pixels differ clearly from the background.
    let background = image.get_pixel((rect.left() * ppp) as u32 + 5, cy);
    let differing = (rect.left() as u32 + 5..rect.right() as u32 - 5)
        .map(|x| image.get_pixel((x as f32 * ppp) as u32, cy))
        .filter(|p| {
            p.0.iter()
                .zip(background.0)
                .any(|(a, b)| a.abs_diff(b) > 30)
        })
        .count();
    assert!(
        differing > 50,
        "only {differing} pixels differ from the background at y = {cy} (x centre {cx})"
    );
}

#[test]
fn clicking_a_plane_sample_probes_it() {
    let mut h = harness(GuiOptions {
        lesson: Some("b1".into()),
        mesh: Some("builtin:cube".into()),
        set: vec!["resolution=21".into(), "heights=false".into()],
        ..Default::default()
    });
    // The cube's centre is the middle sample of the plane y = 0.
    let pos = h
        .state()
        .viewport()
        .project(geolab::math::DVec3::ZERO)
        .unwrap();
    h.input_mut().events.push(egui::Event::PointerMoved(pos));
    h.step();
    for pressed in [true, false] {
        h.input_mut().events.push(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.step();
    }
    h.run_steps(2);
    let probe = h.state().probe().expect("the click probed a sample");
    let row = |label: &str| {
        probe
            .value(label)
            .unwrap_or_else(|| panic!("no row {label}: {:?}", probe.rows))
    };
    // The sample nearest the cube's centre, inside: its value is about −1.
    let value: f64 = row("signed distance").parse().unwrap();
    assert!((value - -1.0).abs() < 0.25, "{value}");
    assert!(
        row("ray crossings").ends_with("(inside)"),
        "{}",
        row("ray crossings")
    );
    let winding: f64 = row("winding number")
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(winding > 0.99, "{winding}");
    assert!(probe.markers[0].length() < 0.25, "{:?}", probe.markers[0]);
    h.get_by_label("winding number");
}

/// B3 plays on a timeline that ends at the time of impact: it opens there, the TOI
/// mark jumps back to it, Play from the end starts over and stops at the contact.
#[test]
fn the_collision_timeline_ends_at_the_time_of_impact() {
    let mut h = harness(GuiOptions {
        lesson: Some("b3".into()),
        ..Default::default()
    });
    let toi = h.state().outcome().unwrap().metric_value("toi").unwrap();
    let animation = h.state().viewport().animation.clone().unwrap();
    assert_eq!(animation.duration_secs, toi);
    assert_eq!(h.state().viewport().time_secs, toi);
    assert_eq!(animation.tracks.len(), 2);
    // Both bodies are posed by the motion model, with a key at the TOI itself.
    for track in &animation.tracks {
        assert_eq!(track.keys.last().unwrap().time_secs, toi);
    }
    h.get_by_label("Play (Space)").click();
    h.step();
    assert!(h.state().viewport().playing);
    assert!(h.state().viewport().time_secs < toi);
    // Run to the end: play stops at the contact.
    let start = Instant::now();
    while h.state().viewport().playing {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "play never stopped"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(h.state().viewport().time_secs, toi);
    // Play again starts over; the TOI mark jumps back to the contact and pauses.
    h.run_steps(2);
    h.get_by_label("Play (Space)").click();
    h.run_steps(3);
    assert!(h.state().viewport().time_secs < toi);
    let label = format!("TOI {toi:.4} s");
    h.get_by_role_and_label(Role::Button, &label).click();
    h.step();
    assert_eq!(h.state().viewport().time_secs, toi);
    assert!(!h.state().viewport().playing);
}

/// A text parameter (B3's body 1 mesh) is edited as a line and applied on Enter: the
/// run then uses it.
#[test]
fn a_text_parameter_applies_on_enter() {
    let mut h = harness(GuiOptions {
        lesson: Some("b3".into()),
        ..Default::default()
    });
    assert_eq!(h.state().params().text("body1").unwrap(), "builtin:skittle");
    let field = "body 1 mesh";
    h.get_by_role_and_label(Role::TextInput, field).focus();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get_by_role_and_label(Role::TextInput, field)
        .type_text("builtin:cube");
    h.step();
    // Not applied while typing.
    assert_eq!(h.state().params().text("body1").unwrap(), "builtin:skittle");
    h.key_press(egui::Key::Enter);
    h.step();
    assert_eq!(h.state().params().text("body1").unwrap(), "builtin:cube");
    wait_until(&mut h, "the run on the cube", |app| {
        !app.is_busy()
            && app.outcome().is_some_and(|o| {
                o.scene
                    .meshes
                    .first()
                    .is_some_and(|m| m.name.contains("builtin:cube"))
            })
    });
}

/// B5 on `builtin:bumpy` with a small network training `steps` steps, at 1280 × 800,
/// not settled: the training is still going when it returns.
fn b5_training(steps: u32) -> Harness<'static, GeolabApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| {
            GeolabApp::new(
                cc,
                GuiOptions {
                    ignore_storage: true,
                    lesson: Some("b5".into()),
                    mesh: Some("builtin:bumpy".into()),
                    set: vec![
                        "hidden=16".into(),
                        "batch=128".into(),
                        format!("steps={steps}"),
                    ],
                    ..Default::default()
                },
            )
            .unwrap()
        })
}

/// B5 from the GUI: a long training runs live (the loss and the plane arrive while it
/// runs), Stop keeps the model trained so far, and a
/// display parameter then re-draws that model instead of training again.
#[test]
fn b5_trains_live_and_stop_keeps_the_model() {
    let mut h = b5_training(20000);
    // A long run may be held at launch (its estimate): then Run starts it.
    wait_until(&mut h, "the launch run", |app| {
        app.held_run().is_some() || app.is_busy()
    });
    if h.state().held_run().is_some() {
        h.get_by_label("Run").click();
        h.step();
    }
    wait_until(&mut h, "a live outcome", |app| {
        app.is_busy()
            && app.outcome().is_some_and(|o| {
                o.notes.iter().any(|n| n.starts_with("training: step"))
                    && o.series_named("loss").is_some()
            })
    });
    let live = h.state().outcome().unwrap();
    assert!(
        !live.scene.planes.is_empty(),
        "the plane is shown while training"
    );
    let early = live.metric_value("steps").unwrap();
    wait_until(&mut h, "later steps", |app| {
        app.outcome()
            .and_then(|o| o.metric_value("steps"))
            .is_some_and(|s| s > early)
    });
    // The text says "Stop" too: the button is the one with the button role.
    let stop = || egui_kittest::kittest::by().role(Role::Button).label("Stop");
    let start = Instant::now();
    while h.query_all(stop()).next().is_none() {
        assert!(start.elapsed() < Duration::from_secs(60), "no Stop button");
        h.step();
    }
    h.query_all(stop()).next().unwrap().click();
    wait_until(&mut h, "the stopped run", |app| {
        !app.is_busy()
            && app
                .outcome()
                .is_some_and(|o| o.metric_value("mae_near").is_some())
    });
    let o = h.state().outcome().unwrap();
    let steps = o.metric_value("steps").unwrap();
    assert!(steps > early && steps < 20_000.0, "{steps}");
    assert!(
        o.notes.iter().any(|n| n.contains("stopped early")),
        "{:?}",
        o.notes
    );
    // The colouring re-draws the stopped model: the same steps, not a new training.
    h.query_all(egui_kittest::kittest::by().role(Role::ComboBox))
        .find(|n| n.value().as_deref() == Some("network"))
        .expect("the colour-by combo box")
        .click();
    h.run_steps(2);
    h.get_by_label("error").click();
    h.step();
    wait_until(&mut h, "the re-draw", |app| {
        !app.is_busy()
            && app.params().choice_id("show").unwrap() == "error"
            && app.stale_reason().is_none()
    });
    let o = h.state().outcome().unwrap();
    assert_eq!(o.metric_value("steps"), Some(steps));
    assert!(
        o.notes.iter().any(|n| n.contains("re-drawn")),
        "{:?}",
        o.notes
    );
    assert_eq!(o.scene.planes[0].name, "network − exact");
}

/// Whether the whole extent of the scene on screen (every pose of its timeline)
/// projects inside the view; the corner that does not, if any.
fn scene_in_view(app: &GeolabApp) -> Result<(), String> {
    let v = app.viewport();
    let b = v.scene_bounds();
    if b.is_empty() {
        return Err("the scene is empty".into());
    }
    let clip = v.camera.clip_from_world(v.aspect());
    for corner in b.corners() {
        let p = clip.project_point3(corner.as_vec3());
        if p.x.abs() > 1.0 + 1e-4 || p.y.abs() > 1.0 + 1e-4 || !(0.0..=1.0).contains(&p.z) {
            return Err(format!("corner {corner} of {b:?} projects to {p}"));
        }
    }
    Ok(())
}

/// The one framing rule, over every lesson: a new lesson, a new step and a new mesh
/// are each framed whole (an animation's whole motion included), even after the user
/// zoomed far in; a re-run whose extent did not change keeps the user's camera.
#[test]
fn every_new_scene_is_framed_whole() {
    let mut h = harness(GuiOptions {
        lesson: Some("a1".into()),
        ..Default::default()
    });
    // From lesson to lesson in an order that changes the extent every time (b3's and
    // b4's bodies travel far beyond one mesh).
    for id in ["b3", "a1", "b4", "a2", "b1", "a3", "b2", "b5"] {
        let lesson = geolab::lessons::find(id).unwrap();
        // The user zooms far in first: a new lesson is framed all the same.
        h.state_mut().viewport_mut().camera.zoom(1e-3);
        h.state_mut().viewport_mut().moved_by_user = true;
        h.get_by_label(&format!("{id} — {}", lesson.title()))
            .click();
        h.step();
        settle(&mut h);
        assert_eq!(h.state().lesson().id(), id);
        scene_in_view(h.state()).unwrap_or_else(|e| panic!("{id}: {e}"));
        if h.state().viewport().animation.is_some() {
            assert!(
                h.state().viewport().scene_bounds().diagonal()
                    > 1.5 * h.state().inputs().unwrap().mesh.bounding_box().diagonal(),
                "{id}: the framed extent is one pose, not the motion"
            );
        }
    }
    // A step and a mesh of another size (not b5's: each would train again).
    for id in ["b1", "b3", "b4"] {
        let lesson = geolab::lessons::find(id).unwrap();
        h.get_by_label(&format!("{id} — {}", lesson.title()))
            .click();
        h.step();
        settle(&mut h);
        h.state_mut().viewport_mut().camera.zoom(1e-3);
        h.state_mut().viewport_mut().moved_by_user = true;
        // The student rewound the timeline of this step.
        h.state_mut().viewport_mut().time_secs = 0.0;
        h.get_by_label("Next >").click();
        h.step();
        settle(&mut h);
        scene_in_view(h.state()).unwrap_or_else(|e| panic!("{id} next step: {e}"));
        // A step opens at its own first time (b4: the contact), not where the last
        // step's timeline was.
        if let Some(animation) = &h.state().viewport().animation {
            assert_eq!(
                h.state().viewport().time_secs,
                animation.initial_secs,
                "{id}"
            );
        }
        h.state_mut().viewport_mut().camera.zoom(1e-3);
        h.state_mut().viewport_mut().moved_by_user = true;
        h.get_by_label("torus").click();
        h.step();
        settle(&mut h);
        wait_until(&mut h, "the torus", |app| {
            app.inputs().is_some_and(|i| i.mesh_name.contains("torus")) && !app.is_busy()
        });
        scene_in_view(h.state()).unwrap_or_else(|e| panic!("{id} on the torus: {e}"));
    }
    // A re-run of the same extent keeps a camera the user moved.
    let before = h.state().viewport().camera;
    h.state_mut().viewport_mut().moved_by_user = true;
    h.get_by_label("Run").click();
    h.step();
    settle(&mut h);
    assert_eq!(
        h.state().viewport().camera,
        before,
        "a re-run moved the user's camera"
    );
}

/// The tick labels the plot on screen painted in the last frame, as (x axis, y axis):
/// the text shapes under the plot's frame and left of it.
fn drawn_tick_labels(h: &Harness<'static, GeolabApp>) -> (Vec<String>, Vec<String>) {
    let id = h.state().shown_plot_id().expect("a plot on screen");
    let frame = *egui_plot::PlotMemory::load(&h.ctx, id)
        .expect("the plot was drawn")
        .transform()
        .frame();
    let looks_like_a_tick = |t: &str| {
        let t = t.replace(',', "");
        !t.is_empty() && t.parse::<f64>().is_ok()
    };
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for clipped in &h.output().shapes {
        let egui::epaint::Shape::Text(text) = &clipped.shape else {
            continue;
        };
        let label = text.galley.text().to_owned();
        if !looks_like_a_tick(&label) {
            continue;
        }
        let r = text.visual_bounding_rect();
        let centre = r.center();
        if r.top() >= frame.bottom() - 1.0
            && (frame.left()..=frame.right()).contains(&centre.x)
            && r.top() < frame.bottom() + 30.0
        {
            xs.push(label);
        } else if r.right() <= frame.left() + 1.0
            && (frame.top()..=frame.bottom()).contains(&centre.y)
            && r.left() > frame.left() - 80.0
        {
            ys.push(label);
        }
    }
    (xs, ys)
}

/// Every plot of every lesson's first run is labelled: three ticks or more on each
/// axis, counted from the text the plot painted (a2's volume showed only "4", b3's
/// distance and b5's loss only "0" on x, log axes one power of ten).
#[test]
fn every_plot_axis_has_three_labelled_ticks() {
    let mut h = harness(GuiOptions {
        lesson: Some("a1".into()),
        ..Default::default()
    });
    let mut plots = 0;
    for lesson in geolab::lessons::all() {
        let id = lesson.id();
        // The lesson on screen is named twice (the list and its panel's heading).
        if h.state().lesson().id() != id {
            h.get_by_label(&format!("{id} — {}", lesson.title()))
                .click();
            h.step();
            settle(&mut h);
        }
        let names: Vec<&'static str> = h
            .state()
            .outcome()
            .unwrap()
            .series
            .iter()
            .map(|s| s.name)
            .collect();
        for name in names {
            h.state_mut().choose_plot(name);
            h.run_steps(3);
            let (xs, ys) = drawn_tick_labels(&h);
            eprintln!("{id} {name}: x {xs:?}, y {ys:?}");
            assert!(xs.len() >= 3, "{id} {name}: x labels {xs:?}");
            assert!(ys.len() >= 3, "{id} {name}: y labels {ys:?}");
            for labels in [&xs, &ys] {
                let mut distinct = labels.clone();
                distinct.sort();
                distinct.dedup();
                assert_eq!(distinct.len(), labels.len(), "{id} {name}: {labels:?}");
            }
            plots += 1;
        }
    }
    assert!(plots >= 8, "only {plots} plots seen");
}

/// Selects lesson `index` as a click on its name would.
fn select(h: &mut Harness<'static, GeolabApp>, index: usize) {
    let ctx = h.ctx.clone();
    h.state_mut().select_lesson(&ctx, index);
    h.step();
}

/// A change of the lesson's first numeric parameter that is not display-only (to its
/// smallest value, or its largest when it is there already), else of its first choice
/// or flag: a new run.
fn a_change_of(app: &GeolabApp) -> String {
    use geolab::lessons::{ParamKind, Value};
    let lesson = app.lesson();
    for spec in lesson.params().iter().filter(|s| !s.display_only) {
        let now = app.params().get(spec.id);
        match (&spec.kind, now) {
            (ParamKind::Int { min, max, .. }, Some(Value::Int(v))) => {
                return format!("{}={}", spec.id, if v == min { max } else { min });
            }
            (ParamKind::Float { min, max, .. }, Some(Value::Float(v))) => {
                return format!("{}={}", spec.id, if v == min { max } else { min });
            }
            _ => {}
        }
    }
    // Else another choice, or a flag turned over.
    for spec in lesson.params().iter().filter(|s| !s.display_only) {
        match (&spec.kind, app.params().get(spec.id)) {
            (ParamKind::Choice { options, .. }, Some(Value::Choice(v))) => {
                let other = options.ids().iter().find(|o| **o != v.as_str()).unwrap();
                return format!("{}={other}", spec.id);
            }
            (ParamKind::Bool { .. }, Some(Value::Bool(v))) => {
                return format!("{}={}", spec.id, !v);
            }
            _ => {}
        }
    }
    panic!("{} has no parameter to change", lesson.id())
}

/// The job lifecycle over every lesson: each keeps its last run when the student goes
/// elsewhere (coming back shows it at once, running nothing); a cancelled run leaves
/// that run on screen, marked; after a mesh change each lesson runs on the new mesh.
#[test]
fn every_lesson_keeps_its_last_run_and_cancel_keeps_it_on_screen() {
    let mut h = harness(GuiOptions {
        lesson: Some("b5".into()),
        mesh: Some("builtin:bumpy".into()),
        set: vec!["hidden=16".into(), "batch=128".into(), "steps=40".into()],
        ..Default::default()
    });
    let count = geolab::lessons::all().len();
    let first = h.state().lesson().id().to_owned();
    let mut kept = Vec::with_capacity(count);
    for i in 0..count {
        select(&mut h, i);
        settle(&mut h);
        kept.push(Some(h.state().outcome().unwrap().metrics.clone()));
    }
    for (i, kept) in kept.iter().enumerate() {
        select(&mut h, i);
        let id = h.state().lesson().id().to_owned();
        assert!(!h.state().is_busy(), "{id} ran again on re-entry");
        assert_eq!(
            Some(&h.state().outcome().unwrap().metrics),
            kept.as_ref(),
            "{id}: not its last run"
        );
        assert!(h.state().stale_reason().is_none(), "{id}");
        // A new run, cancelled at once: the last run stays, marked.
        let change = a_change_of(h.state());
        let ctx = h.ctx.clone();
        h.state_mut().set_param(&ctx, &change).unwrap();
        h.state_mut().start_run(&ctx, 1);
        h.state_mut().cancel_run();
        h.run_steps(3);
        assert!(!h.state().is_busy(), "{id}");
        assert_eq!(
            Some(&h.state().outcome().unwrap().metrics),
            kept.as_ref(),
            "{id}: cancel lost the last run"
        );
        assert_eq!(
            h.state().stale_reason(),
            Some("the new run was cancelled; press Run to start it again"),
            "{id} after {change}"
        );
        h.get_by_label(
            "from the previous run: the new run was cancelled; press Run to start it again",
        );
    }
    assert_eq!(first, "b5");
    // Another mesh: each lesson's kept run is of the old one, so it runs on the new.
    let ctx = h.ctx.clone();
    h.state_mut().load_mesh(&ctx, "builtin:torus".into());
    wait_until(&mut h, "the torus", |app| {
        app.inputs().is_some_and(|i| i.mesh_name == "builtin:torus") && !app.is_busy()
    });
    for i in [0, 3, 5] {
        select(&mut h, i);
        settle(&mut h);
        let id = h.state().lesson().id().to_owned();
        assert!(h.state().stale_reason().is_none(), "{id} on the torus");
    }
}

/// A failed run keeps the last good result on screen, marked, with its error; in each
/// lesson whose parameters can name a file that is not there.
#[test]
fn a_failed_run_keeps_the_last_good_result() {
    for (id, bad) in [
        ("b3", "scenario_file=/no/such/scenario.toml"),
        ("b4", "body1=/no/such/body.obj"),
        ("b5", "model_file=/no/such/model.safetensors"),
    ] {
        let mut set = vec![];
        if id == "b5" {
            set = vec!["hidden=16".into(), "batch=128".into(), "steps=40".into()];
        }
        let mut h = harness(GuiOptions {
            lesson: Some(id.into()),
            set,
            ..Default::default()
        });
        let good = h.state().outcome().unwrap().metrics.clone();
        let ctx = h.ctx.clone();
        h.state_mut().set_param(&ctx, bad).unwrap();
        wait_until(&mut h, "the failure", |app| {
            app.run_error().is_some() && !app.is_busy()
        });
        let error = h.state().run_error().unwrap().to_owned();
        assert!(error.contains("/no/such/"), "{id}: {error}");
        assert_eq!(h.state().outcome().unwrap().metrics, good, "{id}");
        assert_eq!(
            h.state().stale_reason(),
            Some("the new run failed (its error is above); press Run to try again"),
            "{id}"
        );
        assert!(
            !h.state().viewport().geometry().objects.is_empty(),
            "{id}: the view went"
        );
    }
}

/// A display-only change re-draws from the last run: nothing expensive runs again
/// (every display parameter of every lesson that has one, but the files it writes).
#[test]
fn display_only_changes_reuse_the_last_run() {
    use geolab::lessons::{ParamKind, Value};
    for lesson in geolab::lessons::all() {
        let displayed: Vec<_> = lesson
            .params()
            .iter()
            .filter(|s| s.display_only && !matches!(s.kind, ParamKind::Text { .. }))
            // b5's timing table is a run of its own the first time.
            .filter(|s| s.id != "timing")
            .collect();
        if displayed.is_empty() {
            continue;
        }
        let set = if lesson.id() == "b5" {
            vec!["hidden=16".into(), "batch=128".into(), "steps=40".into()]
        } else {
            vec![]
        };
        let mut h = harness(GuiOptions {
            lesson: Some(lesson.id().into()),
            set,
            ..Default::default()
        });
        for spec in displayed {
            let other = match (&spec.kind, h.state().params().get(spec.id)) {
                (ParamKind::Choice { options, .. }, Some(Value::Choice(v))) => {
                    let other = options.ids().iter().find(|o| **o != v.as_str()).unwrap();
                    format!("{}={other}", spec.id)
                }
                (ParamKind::Bool { .. }, Some(Value::Bool(v))) => format!("{}={}", spec.id, !v),
                (ParamKind::Float { min, .. }, Some(Value::Float(_))) => {
                    format!("{}={min}", spec.id)
                }
                _ => continue,
            };
            let ctx = h.ctx.clone();
            h.state_mut().set_param(&ctx, &other).unwrap();
            settle(&mut h);
            let o = h.state().outcome().unwrap();
            assert!(
                o.reused,
                "{} {other}: computed again ({:?})",
                lesson.id(),
                o.notes
            );
        }
    }
}

/// The right panel's edge and the mesh picker's buttons stay put: across every lesson,
/// and when a load error appears.
#[test]
fn panels_keep_their_width_and_errors_move_nothing() {
    let mut h = harness(GuiOptions {
        lesson: Some("a1".into()),
        ..Default::default()
    });
    let edge = |h: &Harness<'static, GeolabApp>| h.get_by_label("Metrics").rect().min.x;
    let first = edge(&h);
    // (Not b5: its default training takes a minute here.)
    for (i, lesson) in geolab::lessons::all().iter().enumerate() {
        if lesson.id() == "b5" {
            continue;
        }
        select(&mut h, i);
        settle(&mut h);
        let id = h.state().lesson().id();
        assert_eq!(edge(&h), first, "the right panel's edge moved in {id}");
    }
    select(&mut h, 0);
    settle(&mut h);
    let buttons = |h: &Harness<'static, GeolabApp>| {
        ["Open file…", "torus", "Load", "List"].map(|l| h.get_by_label(l).rect())
    };
    let before = buttons(&h);
    let ctx = h.ctx.clone();
    h.state_mut().load_mesh(&ctx, "/no/such/mesh.obj".into());
    wait_until(&mut h, "the load error", |app| app.mesh_error().is_some());
    assert_eq!(
        buttons(&h),
        before,
        "the error moved the mesh picker's buttons"
    );
    // Another lesson is not about that mesh: the error goes.
    select(&mut h, 1);
    settle(&mut h);
    assert!(h.state().mesh_error().is_none());
}

/// Leaving b5 while it trains keeps the training going; coming back shows it (finished
/// meanwhile), not a training started again.
#[test]
fn leaving_a_lesson_keeps_its_job_running() {
    let mut h = b5_training(3000);
    wait_until(&mut h, "the training", |app| app.run_progress().is_some());
    select(&mut h, 0);
    settle(&mut h);
    assert_eq!(h.state().lesson().id(), "a1");
    assert!(
        h.state().is_running("b5"),
        "leaving b5 stopped its training"
    );
    // The lesson list says so.
    h.get_by_label_contains("running:");
    wait_until(&mut h, "the training's end", |app| !app.is_running("b5"));
    let b5 = geolab::lessons::all()
        .iter()
        .position(|l| l.id() == "b5")
        .unwrap();
    select(&mut h, b5);
    assert!(!h.state().is_busy(), "b5 trained again");
    let o = h.state().outcome().unwrap();
    assert_eq!(o.metric_value("steps"), Some(3000.0));
    assert!(h.state().stale_reason().is_none());
}

/// A parameter without effect says why instead of showing a value that seems to hold:
/// with a scenario file, B3's and B4's built-in scenario menu (and body 1's mesh)
/// give way to the reason; emptying the file brings them back.
#[test]
fn parameters_without_effect_say_so() {
    for id in ["b3", "b4"] {
        let mut h = harness(GuiOptions {
            lesson: Some(id.into()),
            ..Default::default()
        });
        h.get_by_role_and_label(Role::ComboBox, "scenario");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(&file, "not a scenario").unwrap();
        let ctx = h.ctx.clone();
        h.state_mut()
            .set_param(&ctx, &format!("scenario_file={}", file.display()))
            .unwrap();
        h.run_steps(3);
        assert!(
            h.query_by_role_and_label(Role::ComboBox, "scenario")
                .is_none(),
            "{id}: the built-in choice is shown"
        );
        h.get_by_label("the scenario file replaces it");
        h.get_by_label("the scenario file brings its bodies");
        h.state_mut().set_param(&ctx, "scenario_file=").unwrap();
        h.run_steps(3);
        h.get_by_role_and_label(Role::ComboBox, "scenario");
    }
}

/// Each lesson and step opens its text at the top (its heading in view), whatever the
/// student scrolled to in the one before.
#[test]
fn the_text_opens_at_its_heading() {
    let mut h = harness(GuiOptions {
        lesson: Some("a1".into()),
        step: Some(1),
        ..Default::default()
    });
    for step in 2..=3 {
        // Scroll the text far down: the heading of this step leaves the view.
        let title = |k: usize| {
            geolab::lessons::find("a1").unwrap().text().steps[k - 1]
                .title
                .clone()
        };
        let before = h.get_by_label(&title(step - 1)).rect();
        let text = h.get_by_label("Next >").rect().center_bottom() + egui::vec2(0.0, 120.0);
        h.hover_at(text);
        for _ in 0..20 {
            h.event(egui::Event::MouseWheel {
                unit: egui::MouseWheelUnit::Point,
                delta: egui::vec2(0.0, -200.0),
                modifiers: egui::Modifiers::NONE,
                phase: egui::TouchPhase::Move,
                source: egui::MouseWheelSource::Wheel,
            });
            h.step();
        }
        let after = h.get_by_label(&title(step - 1)).rect();
        assert!(
            after.top() < before.top() - 100.0,
            "the text did not scroll ({before:?} → {after:?})"
        );
        h.get_by_label("Next >").click();
        h.step();
        settle(&mut h);
        let heading = h.get_by_label(&title(step)).rect();
        let top = h.get_by_label("Next >").rect().bottom();
        assert!(
            heading.top() >= top,
            "step {step}'s heading is scrolled off ({heading:?} above {top})"
        );
    }
}

/// A lesson text's Markdown table is drawn with all its columns side by side (b5's
/// timing table was clipped to one).
#[test]
fn a_markdown_table_shows_all_its_columns() {
    for size in [egui::vec2(1280.0, 800.0), egui::vec2(1920.0, 1080.0)] {
        markdown_table_columns_side_by_side(size);
    }
}

fn markdown_table_columns_side_by_side(size: egui::Vec2) {
    let mut h = harness_of_size(
        GuiOptions {
            lesson: Some("b5".into()),
            step: Some(3),
            set: vec![
                "hidden=16".into(),
                "batch=128".into(),
                "steps=40".into(),
                "timing=false".into(),
            ],
            ..Default::default()
        },
        size,
    );
    h.run_steps(2);
    let headers: Vec<egui::Rect> = ["brute", "kdtree (nearest vertex)", "bvh", "SIREN"]
        .iter()
        .map(|l| {
            h.query_all_by_label(l)
                .map(|n| n.rect())
                .min_by(|a, b| a.top().total_cmp(&b.top()))
                .unwrap_or_else(|| panic!("no table header {l}"))
        })
        .collect();
    for pair in headers.windows(2) {
        assert!(
            pair[1].left() > pair[0].right() - 1.0 && (pair[1].top() - pair[0].top()).abs() < 4.0,
            "at {size:?} the table's columns are not side by side: {headers:?}"
        );
    }
}
