//! `geolab bench`: the same figures as the criterion benches, as CSV.
//!
//! Columns `operation,vertices,repeats,median_secs,min_secs,max_secs`, seconds per
//! operation (one build, one pass, one iteration).

use std::path::PathBuf;
use std::time::Instant;

use crate::geometry::{Laplacian, Smoother, Weights};
use crate::mesh::load_mesh;
use crate::physics::{ProxyKind, Query, ToiMethod, default_settings};
use crate::write_atomic;

use super::{CliResult, Failure, ensure_input};

/// Repeats of the Laplacian build.
const BUILD_REPEATS: usize = 5;
/// Untimed iterations before timing (caches, thread pool).
const WARMUP_ITERATIONS: usize = 3;

/// `geolab bench …`.
#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// Laplacian build, one λ pass, one Taubin iteration (λ = 0.33, μ = −0.34).
    Smooth {
        /// An OBJ path or `builtin:NAME`.
        mesh: String,
        /// Timed iterations of each operation.
        #[arg(long, default_value_t = 100)]
        iterations: usize,
        /// `uniform` or `cotangent`.
        #[arg(long, default_value = "uniform")]
        weights: String,
        /// Also write the CSV to this file.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
    },
    /// Every distance method × sign method on one query set: median and min–max time,
    /// and the largest difference from bvh + pseudonormal.
    Sdf(super::sdf::BenchSdfArgs),
    /// One SIREN training step and inference, on the PyTorch peer's data (a sphere of
    /// radius 0.5 and uniform points in [−1, 1]³; no mesh needed).
    Siren(super::siren::BenchSirenArgs),
    /// A lesson's whole run headless (as `geolab run`) and in the window (as a student
    /// waits for it, the window drawing meanwhile): median and min–max of each, and
    /// their ratio. Needs a display (X11 or Wayland; `Xvfb :99 &` and DISPLAY=:99).
    Gui {
        /// The lesson (`a3`, `b5`).
        lesson: String,
        /// Apply this step's preset (1-based) and load its mesh.
        #[arg(long)]
        step: Option<usize>,
        /// An OBJ path or `builtin:NAME` (default: the step's or the lesson's mesh).
        #[arg(long)]
        mesh: Option<String>,
        /// `KEY=VALUE` parameters, after the step.
        #[arg(long)]
        set: Vec<String>,
        /// Timed runs of each (the window's first run is one of them).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Also write the CSV to this file.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
    },
    /// Time of impact by conservative advancement and the lab's SDF step (the mesh
    /// proxy), the bodies' build, and body 2's mass properties.
    Collide {
        /// A scenario file or builtin:lab, builtin:tunnel, builtin:edges.
        #[arg(required_unless_present = "mixed")]
        scene: Option<String>,
        /// Time conservative advancement (the mesh proxy) on the fixed mixed set
        /// instead (see `scripts/fcl_ca.py`, its peer on FCL): one row per scenario
        /// with its time of impact, iterations and times.
        #[arg(long, conflicts_with_all = ["scene", "mesh1", "mesh2", "motion"])]
        mixed: bool,
        /// The folder of the shared test meshes, for `--mixed` (a scenario whose
        /// meshes are not there is skipped, and said so).
        #[arg(long, value_name = "DIR", default_value = "../shared/meshes")]
        meshes: PathBuf,
        /// With `--mixed`: write each scenario's bodies (OBJ, in the body frame) and
        /// motions (`scene.json`) into DIR/NAME, for the FCL peer.
        #[arg(long, value_name = "DIR", requires = "mixed")]
        export: Option<PathBuf>,
        /// Use this mesh for body 1.
        #[arg(long, value_name = "M")]
        mesh1: Option<String>,
        /// Use this mesh for body 2.
        #[arg(long, value_name = "M")]
        mesh2: Option<String>,
        /// rigid or lab-euler (default: the scenario's).
        #[arg(long)]
        motion: Option<String>,
        /// Timed runs of each operation.
        #[arg(long, default_value_t = 20)]
        repeats: usize,
        /// Also write the CSV to this file.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
    },
}

/// Timing statistics of one operation.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRow {
    /// Operation name.
    pub operation: &'static str,
    /// Mesh vertices.
    pub vertices: usize,
    /// How many times it was timed.
    pub repeats: usize,
    /// Median seconds.
    pub median_secs: f64,
    /// Fastest.
    pub min_secs: f64,
    /// Slowest.
    pub max_secs: f64,
}

impl BenchRow {
    pub(crate) fn from_samples(
        operation: &'static str,
        vertices: usize,
        mut samples: Vec<f64>,
    ) -> Self {
        samples.sort_by(f64::total_cmp);
        let n = samples.len();
        let median = if n % 2 == 1 {
            samples[n / 2]
        } else {
            0.5 * (samples[n / 2 - 1] + samples[n / 2])
        };
        Self {
            operation,
            vertices,
            repeats: n,
            median_secs: median,
            min_secs: samples[0],
            max_secs: samples[n - 1],
        }
    }
}

pub(crate) fn time(mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64()
}

/// Times the smoothing operations on `mesh_spec`.
pub fn bench_smooth(
    mesh_spec: &str,
    iterations: usize,
    weights: Weights,
) -> anyhow::Result<Vec<BenchRow>> {
    ensure_input((1..=1_000_000).contains(&iterations), || {
        format!("--iterations must be from 1 to 1000000, got {iterations}")
    })?;
    let mesh = load_mesh(mesh_spec)?;
    let n = mesh.vertex_count();
    let builds = (0..BUILD_REPEATS)
        .map(|_| time(|| drop(std::hint::black_box(Laplacian::new(&mesh, weights)))))
        .collect();
    let mut smoother = Smoother::new(&mesh, weights);
    let mut p = mesh.positions().to_vec();
    for _ in 0..WARMUP_ITERATIONS {
        smoother.taubin_iteration(&mut p, 0.33, -0.34);
    }
    let passes = (0..iterations)
        .map(|_| time(|| smoother.pass(&mut p, 0.33)))
        .collect();
    let taubin = (0..iterations)
        .map(|_| time(|| smoother.taubin_iteration(&mut p, 0.33, -0.34)))
        .collect();
    std::hint::black_box(&p);
    Ok(vec![
        BenchRow::from_samples("laplacian_build", n, builds),
        BenchRow::from_samples("laplacian_iteration", n, passes),
        BenchRow::from_samples("taubin_iteration", n, taubin),
    ])
}

/// The rows as CSV text.
pub fn bench_csv(rows: &[BenchRow]) -> String {
    let mut text = String::from("operation,vertices,repeats,median_secs,min_secs,max_secs\n");
    for r in rows {
        text.push_str(&format!(
            "{},{},{},{:e},{:e},{:e}\n",
            r.operation, r.vertices, r.repeats, r.median_secs, r.min_secs, r.max_secs
        ));
    }
    text
}

/// A spinner on stderr while a benchmark times (drawn only on a terminal; the rows
/// come at the end): a run of several seconds is never silent.
fn timing_spinner(what: &str) -> indicatif::ProgressBar {
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("timing {what} (Ctrl-C stops)"));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner
}

pub(crate) fn bench(command: &BenchCommand) -> CliResult {
    let what = match command {
        BenchCommand::Smooth { .. } => Some("the smoothing operations"),
        BenchCommand::Collide { mixed: true, .. } => Some("the mixed set of collisions"),
        BenchCommand::Collide { .. } => Some("the collision operations"),
        _ => None,
    };
    let spinner = what.map(timing_spinner);
    let result = bench_command(command, spinner.as_ref());
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    result
}

fn bench_command(command: &BenchCommand, spinner: Option<&indicatif::ProgressBar>) -> CliResult {
    // The rows are printed once the spinner is gone.
    let done = || {
        if let Some(s) = spinner {
            s.finish_and_clear();
        }
    };
    match command {
        BenchCommand::Sdf(args) => super::sdf::bench_sdf(args),
        BenchCommand::Siren(args) => super::siren::bench_siren(args),
        BenchCommand::Collide {
            scene,
            mixed,
            meshes,
            export,
            mesh1,
            mesh2,
            motion,
            repeats,
            out,
        } => {
            if let Some(path) = out {
                super::check_output(path)?;
            }
            if *mixed {
                let text = bench_mixed(meshes, *repeats, export.as_deref())?;
                done();
                return write_text(&text, out.as_ref());
            }
            let Some(scene) = scene else {
                return Err(Failure::Input(anyhow::anyhow!(
                    "say which scenario to time, or give --mixed"
                )));
            };
            let rows = bench_collide(
                scene,
                [mesh1.as_deref(), mesh2.as_deref()],
                motion.as_deref(),
                *repeats,
            )?;
            done();
            write_rows(&rows, out.as_ref())
        }
        BenchCommand::Gui {
            lesson,
            step,
            mesh,
            set,
            repeats,
            out,
        } => {
            if let Some(path) = out {
                super::check_output(path)?;
            }
            let rows = bench_gui(lesson, *step, mesh.as_deref(), set, *repeats)?;
            write_rows(&rows, out.as_ref())
        }
        BenchCommand::Smooth {
            mesh,
            iterations,
            weights,
            out,
        } => {
            let weights = Weights::from_id(weights).ok_or_else(|| {
                anyhow::anyhow!("--weights must be uniform or cotangent, got `{weights}`")
            })?;
            if let Some(path) = out {
                super::check_output(path)?;
            }
            let rows = bench_smooth(mesh, *iterations, weights)?;
            done();
            write_rows(&rows, out.as_ref())
        }
    }
}

/// Times a lesson's whole run headless, then in the window (see `geolab bench gui`);
/// prints the GUI / headless ratio of the medians on stderr.
fn bench_gui(
    id: &str,
    step: Option<usize>,
    mesh: Option<&str>,
    set: &[String],
    repeats: usize,
) -> Result<Vec<BenchRow>, Failure> {
    if !(1..=100).contains(&repeats) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--repeats must be from 1 to 100, got {repeats}"
        )));
    }
    let lesson = super::find_lesson(id).map_err(Failure::Input)?;
    let params = super::build_params(lesson.as_ref(), step, set).map_err(Failure::Input)?;
    let inputs = super::load_inputs(lesson.as_ref(), mesh, step).map_err(Failure::Input)?;
    let vertices = inputs.mesh.vertex_count();
    let mut headless = Vec::new();
    for _ in 0..repeats {
        let start = Instant::now();
        let progress = crate::lessons::Progress::default();
        std::hint::black_box(super::run_lesson_with(
            lesson.as_ref(),
            &inputs,
            &params,
            &progress,
        )?);
        headless.push(start.elapsed().as_secs_f64());
    }
    let options = crate::app::GuiOptions {
        lesson: Some(id.to_owned()),
        step,
        mesh: Some(inputs.mesh_name.clone()),
        set: set.to_vec(),
        ..Default::default()
    };
    let window = crate::app::time_runs(options, repeats).map_err(Failure::Input)?;
    let rows = vec![
        BenchRow::from_samples("headless_run", vertices, headless),
        BenchRow::from_samples("gui_run", vertices, window),
    ];
    eprintln!(
        "{id}: the window's run takes {:.2}× the headless one (medians)",
        rows[1].median_secs / rows[0].median_secs
    );
    Ok(rows)
}

/// Prints the rows as CSV (unless they go to standard output) and writes `out`.
fn write_rows(rows: &[BenchRow], out: Option<&PathBuf>) -> CliResult {
    write_text(&bench_csv(rows), out)
}

/// Prints `text` (a CSV) and writes it to `out` (`-`: standard output only).
fn write_text(text: &str, out: Option<&PathBuf>) -> CliResult {
    let to_stdout = out.is_some_and(|p| p.as_os_str() == "-");
    if !to_stdout {
        print!("{text}");
    }
    if let Some(path) = out {
        let shown = super::shown_path(path);
        write_atomic(path, |w| w.write_all(text.as_bytes()))
            .map_err(|e| super::write_failure(path, e))?;
        if !to_stdout {
            eprintln!("wrote {shown}");
        }
    }
    Ok(())
}

/// Times the collision operations of `scene` (see `geolab bench collide`).
pub(crate) fn bench_collide(
    scene: &str,
    meshes: [Option<&str>; 2],
    motion: Option<&str>,
    repeats: usize,
) -> Result<Vec<BenchRow>, Failure> {
    if !(1..=10_000).contains(&repeats) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--repeats must be from 1 to 10000, got {repeats}"
        )));
    }
    let scenario = super::collide::load_scenario(scene, motion)?;
    let build = |()| scenario.build(meshes).map_err(|e| Failure::Input(e.into()));
    let bodies = build(())?;
    let vertices = bodies[1].mesh.vertex_count();
    let mut builds = Vec::new();
    for _ in 0..repeats.min(5) {
        let start = Instant::now();
        std::hint::black_box(build(())?);
        builds.push(start.elapsed().as_secs_f64());
    }
    let mut rows = vec![BenchRow::from_samples("build_bodies", vertices, builds)];
    let mass = (0..repeats)
        .map(|_| {
            time(|| {
                std::hint::black_box(crate::physics::mass_properties_unchecked(&bodies[1].mesh));
            })
        })
        .collect();
    rows.push(BenchRow::from_samples("mass_properties_2", vertices, mass));
    let query = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh)
        .map_err(|e| Failure::Input(e.into()))?;
    // What a query keeps per tree node (reaches, slabs) is built once per pair of
    // bodies, like the trees: timed apart from the searches.
    let prepare = (0..repeats.min(5))
        .map(|_| {
            time(|| {
                std::hint::black_box(Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).ok());
            })
        })
        .collect();
    rows.push(BenchRow::from_samples("prepare_query", vertices, prepare));
    for (name, method) in [("toi_ca", ToiMethod::Ca), ("toi_sdf", ToiMethod::Sdf)] {
        let settings = default_settings(&scenario, &bodies, method);
        let mut samples = Vec::new();
        for _ in 0..repeats {
            let start = Instant::now();
            let hit = query
                .time_of_impact(&settings)
                .map_err(|e| Failure::Input(e.into()))?;
            samples.push(start.elapsed().as_secs_f64());
            std::hint::black_box(hit);
        }
        rows.push(BenchRow::from_samples(name, vertices, samples));
    }
    Ok(rows)
}

/// One scenario of the mixed set of `geolab bench collide --mixed`.
struct MixedScenario {
    /// Its name (a CSV row, an export folder).
    name: &'static str,
    /// A built-in scenario, or a scenario file's text (mesh paths relative to the
    /// shared meshes folder).
    scene: &'static str,
    /// Meshes in the shared folder that replace body 1's and body 2's.
    meshes: [Option<&'static str>; 2],
    /// Every shared mesh it uses (the replacements and the scenario text's).
    needs: &'static [&'static str],
}

/// The fixed mixed set (issue "conservative advancement that never loses to plain
/// CA"): the lab's scenario on its own meshes and with the lab's armadillo, the
/// crossing edges, a long body spinning fast past a small one, and a rotating pair
/// with a 100k-face body.
const MIXED_SET: [MixedScenario; 5] = [
    MixedScenario {
        name: "lab_bumpy",
        scene: "builtin:lab",
        meshes: [None, None],
        needs: &[],
    },
    MixedScenario {
        name: "lab_armadillo",
        scene: "builtin:lab",
        meshes: [None, Some("armadillo_low_low.obj")],
        needs: &["armadillo_low_low.obj"],
    },
    MixedScenario {
        name: "edges",
        scene: "builtin:edges",
        meshes: [None, None],
        needs: &[],
    },
    MixedScenario {
        name: "spinning_long_body",
        // The skittle ×40 (about 15 units long, 28,160 faces) at 3 rad/s about its
        // centre of mass (tips at about 23 units/s) swats a unit sphere.
        scene: "motion = \"rigid\"
horizon = 2.0
tolerance = 0.001
[[body]]
mesh = \"skittle.obj\"
scale = 40.0
angular_velocity = [0.0, 0.0, 3.0]
[[body]]
mesh = \"sphere.obj\"
position = [-5.0, 7.0, 0.5]
",
        meshes: [None, None],
        needs: &["skittle.obj", "sphere.obj"],
    },
    MixedScenario {
        name: "skull_spot",
        // The skull (100,002 faces, 14 units tall) turning slowly; spot ×4 spinning
        // towards it.
        scene: "motion = \"rigid\"
horizon = 5.0
[[body]]
mesh = \"spot.obj\"
scale = 4.0
position = [14.0, 7.0, 0.5]
velocity = [-3.0, 0.0, 0.0]
angular_velocity = [0.0, 0.5, 1.5]
[[body]]
mesh = \"skull.obj\"
angular_velocity = [0.0, 0.8, 0.0]
",
        meshes: [None, None],
        needs: &["spot.obj", "skull.obj"],
    },
];

/// The header of `geolab bench collide --mixed`'s CSV.
const MIXED_COLUMNS: &str =
    "scenario,faces_1,faces_2,toi,iterations,repeats,median_secs,min_secs,max_secs";

/// Times `ca` with the mesh proxy on every scenario of [`MIXED_SET`] whose meshes are
/// in `meshes` (the others are skipped, and said so), `repeats` searches each; with
/// `export`, writes each scenario's bodies and motions there for the FCL peer.
fn bench_mixed(
    meshes: &std::path::Path,
    repeats: usize,
    export: Option<&std::path::Path>,
) -> Result<String, Failure> {
    if !(1..=10_000).contains(&repeats) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--repeats must be from 1 to 10000, got {repeats}"
        )));
    }
    let mut text = format!("{MIXED_COLUMNS}\n");
    for mixed in &MIXED_SET {
        let needed: Vec<PathBuf> = mixed.needs.iter().map(|m| meshes.join(m)).collect();
        if let Some(missing) = needed.iter().find(|p| !p.is_file()) {
            eprintln!(
                "note: {} skipped: it needs {} (--meshes DIR: the shared test meshes)",
                mixed.name,
                missing.display()
            );
            continue;
        }
        let scenario = if mixed.scene.starts_with("builtin:") {
            crate::physics::Scenario::load(mixed.scene)
        } else {
            crate::physics::Scenario::parse(mixed.scene, mixed.name, meshes)
        }
        .map_err(|e| Failure::Input(e.into()))?;
        let paths: Vec<Option<String>> = mixed
            .meshes
            .iter()
            .map(|m| m.map(|m| meshes.join(m).display().to_string()))
            .collect();
        let bodies = scenario
            .build([paths[0].as_deref(), paths[1].as_deref()])
            .map_err(|e| Failure::Input(anyhow::anyhow!("{}: {e}", mixed.name)))?;
        let settings = default_settings(&scenario, &bodies, ToiMethod::Ca);
        let query = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh)
            .map_err(|e| Failure::Input(e.into()))?;
        // One untimed search first (caches, the pools), which gives the row's answer.
        let search = || {
            query
                .time_of_impact(&settings)
                .map_err(|e| Failure::Input(e.into()))
        };
        let impact = search()?;
        let mut samples = Vec::with_capacity(repeats);
        for _ in 0..repeats {
            let start = Instant::now();
            std::hint::black_box(search()?);
            samples.push(start.elapsed().as_secs_f64());
        }
        let row = BenchRow::from_samples("toi_ca", bodies[1].mesh.vertex_count(), samples);
        text += &format!(
            "{},{},{},{},{},{},{:e},{:e},{:e}\n",
            mixed.name,
            bodies[0].mesh.face_count(),
            bodies[1].mesh.face_count(),
            impact.toi.map_or_else(String::new, |t| t.to_string()),
            impact.iterations,
            row.repeats,
            row.median_secs,
            row.min_secs,
            row.max_secs
        );
        if let Some(dir) = export {
            export_scene(&dir.join(mixed.name), &bodies, &settings)?;
        }
    }
    Ok(text)
}

/// Writes `bodies` (each mesh in its body frame, `body1.obj`, `body2.obj`) and their
/// motions with `settings`' horizon and tolerance (`scene.json`) into `dir`: what
/// `scripts/fcl_ca.py` needs to search the very same bodies. Matrices are row-major.
fn export_scene(
    dir: &std::path::Path,
    bodies: &[crate::physics::Body; 2],
    settings: &crate::physics::ToiSettings,
) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| super::write_failure(dir, e))?;
    let v = |x: crate::math::DVec3| serde_json::json!([x.x, x.y, x.z]);
    let mut described = Vec::new();
    for (k, body) in bodies.iter().enumerate() {
        let file = format!("body{}.obj", k + 1);
        crate::mesh::write_obj(&dir.join(&file), &body.mesh)
            .map_err(|e| Failure::Output(e.into()))?;
        let m = &body.motion;
        let r = m.orientation;
        described.push(serde_json::json!({
            "mesh": file,
            "model": m.model.id(),
            "orientation": [
                [r.x_axis.x, r.y_axis.x, r.z_axis.x],
                [r.x_axis.y, r.y_axis.y, r.z_axis.y],
                [r.x_axis.z, r.y_axis.z, r.z_axis.z],
            ],
            "position": v(m.position),
            "velocity": v(m.velocity),
            "angular_velocity": v(m.angular_velocity),
            "center_of_mass": v(m.center_of_mass),
            "angular_speed_bound": m.angular_speed_bound(),
            "radius_about_pivot": body.radius_about_pivot,
        }));
    }
    let scene = serde_json::json!({
        "horizon": settings.horizon,
        "tolerance": settings.tolerance,
        "max_iterations": settings.max_iterations,
        "bodies": described,
    });
    let path = dir.join("scene.json");
    let text = serde_json::to_string_pretty(&scene).map_err(|e| Failure::Output(e.into()))?;
    write_atomic(&path, |w| w.write_all(text.as_bytes()))
        .map_err(|e| super::write_failure(&path, e))
}
