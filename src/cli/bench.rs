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
        scene: String,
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

pub(crate) fn bench(command: &BenchCommand) -> CliResult {
    match command {
        BenchCommand::Sdf(args) => super::sdf::bench_sdf(args),
        BenchCommand::Siren(args) => super::siren::bench_siren(args),
        BenchCommand::Collide {
            scene,
            mesh1,
            mesh2,
            motion,
            repeats,
            out,
        } => {
            if let Some(path) = out {
                super::check_output(path)?;
            }
            let rows = bench_collide(
                scene,
                [mesh1.as_deref(), mesh2.as_deref()],
                motion.as_deref(),
                *repeats,
            )?;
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
    let text = bench_csv(rows);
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
