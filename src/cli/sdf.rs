//! `geolab sdf` and `geolab bench sdf`: signed distance from the command line.

use std::path::PathBuf;

use anyhow::{Context, anyhow, bail};

use crate::math::DVec3;
use crate::mesh::{TriMesh, load_mesh};
use crate::sdf::{self, SdfMethod, SdfSample, Sign, TimingSettings};
use crate::write_atomic;

use super::{CliResult, Failure};

/// `geolab sdf`.
#[derive(Debug, clap::Args)]
pub struct SdfArgs {
    /// An OBJ path or `builtin:NAME`.
    pub mesh: String,
    /// Query points from a CSV file with an `x,y,z` header.
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["plane", "grid"])]
    pub points: Option<PathBuf>,
    /// A plane of queries, `AXIS=OFFSET` (e.g. `y=0`).
    #[arg(long, value_name = "AXIS=OFFSET", conflicts_with = "grid")]
    pub plane: Option<String>,
    /// Samples per side of the plane.
    #[arg(long, default_value_t = 100)]
    pub resolution: usize,
    /// A 3D grid of N × N × N queries.
    #[arg(long, value_name = "N")]
    pub grid: Option<usize>,
    /// Grow the mesh's box by this fraction of its diagonal on every side.
    #[arg(long, default_value_t = 0.1)]
    pub margin: f64,
    /// brute, kdtree (nearest vertex: the lab's method), bvh, or siren (a trained
    /// network: give --model).
    #[arg(long, default_value = "bvh")]
    pub method: String,
    /// The trained SIREN for `--method siren` (`geolab siren train … --out FILE`).
    #[arg(long, value_name = "MODEL.safetensors")]
    pub model: Option<PathBuf>,
    /// none, parity, vote, pseudonormal, winding or fast-winding.
    #[arg(long, default_value = "pseudonormal")]
    pub sign: String,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The CSV to write: x,y,z,sdf,closest_x,closest_y,closest_z,feature,index.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// Print the timings as JSON.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn parse_method(id: &str) -> anyhow::Result<SdfMethod> {
    SdfMethod::from_id(id).ok_or_else(|| {
        anyhow!("unknown method `{id}`; use brute, kdtree, bvh or siren (with --model)")
    })
}

pub(crate) fn parse_sign(id: &str) -> anyhow::Result<Sign> {
    Sign::from_id(id).ok_or_else(|| {
        anyhow!(
            "unknown sign `{id}`; use none, parity, vote, pseudonormal, winding or fast-winding"
        )
    })
}

/// Runs `f` on a pool of `threads` threads (or the global pool).
pub(crate) fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> anyhow::Result<T> {
    match threads {
        None => Ok(f()),
        Some(n) => {
            if !(1..=256).contains(&n) {
                bail!("--threads must be from 1 to 256, got {n}");
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .context("cannot start the thread pool")?;
            Ok(pool.install(f))
        }
    }
}

/// Refuses runs whose O(F)-per-query parts would take far too long.
fn check_work(queries: usize, mesh: &TriMesh, method: SdfMethod, sign: Sign) -> anyhow::Result<()> {
    let work = sdf::brute_work(queries, mesh.face_count(), method, sign);
    if work > sdf::MAX_BRUTE_WORK {
        bail!(
            "{} + {} on {queries} queries and {} faces needs {work:.1e} triangle tests (more than {:.0e}): use --method bvh with --sign pseudonormal or fast-winding, or fewer queries",
            method.id(),
            sign.id(),
            mesh.face_count(),
            sdf::MAX_BRUTE_WORK
        );
    }
    Ok(())
}

fn parse_plane(text: &str) -> anyhow::Result<(usize, f64)> {
    let (axis, offset) = text
        .split_once('=')
        .ok_or_else(|| anyhow!("--plane `{text}` is not AXIS=OFFSET (e.g. y=0)"))?;
    let axis = match axis.trim() {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        other => bail!("--plane axis `{other}` must be x, y or z"),
    };
    let text = offset.trim();
    let offset: f64 = text
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| anyhow!("--plane offset `{offset}` is not a finite number"))?;
    if offset.abs() > sdf::MAX_COORDINATE {
        bail!(
            "--plane offset `{text}` is too far: squared distances overflow beyond ±{:e}; keep the plane within that",
            sdf::MAX_COORDINATE
        );
    }
    Ok((axis, offset))
}

/// How many queries `args` asks for, known before any is generated (None for a points
/// file, whose count is known once it is read): the work and memory checks come first.
fn query_count(args: &SdfArgs) -> Option<usize> {
    match (&args.points, &args.plane, args.grid) {
        (Some(_), _, _) => None,
        (None, Some(_), _) => Some(args.resolution.saturating_mul(args.resolution)),
        (None, None, Some(n)) => Some(n.saturating_mul(n).saturating_mul(n)),
        (None, None, None) => None,
    }
}

fn queries(args: &SdfArgs, mesh: &TriMesh) -> anyhow::Result<Vec<DVec3>> {
    let b = mesh.bounding_box();
    Ok(match (&args.points, &args.plane, args.grid) {
        (Some(path), _, _) => sdf::read_points_csv(path)?,
        (None, Some(plane), _) => {
            let (axis, offset) = parse_plane(plane)?;
            sdf::plane_queries(&b, axis, offset, args.resolution, args.margin)?.0
        }
        (None, None, Some(n)) => sdf::grid_queries(&b, n, args.margin)?,
        (None, None, None) => {
            bail!("say where to query: --points FILE.csv, --plane y=0 or --grid N")
        }
    })
}

/// The columns of `geolab sdf`'s CSV, for the exact methods and the network alike.
const SDF_COLUMNS: [&str; 9] = [
    "x",
    "y",
    "z",
    "sdf",
    "closest_x",
    "closest_y",
    "closest_z",
    "feature",
    "index",
];

/// Writes `geolab sdf`'s CSV: one row per query, `rest` giving its columns after
/// `x,y,z` (the distance, the closest point, the feature and the index).
fn write_sdf_csv(
    path: &std::path::Path,
    queries: &[DVec3],
    rest: impl Fn(usize) -> [String; 6],
) -> std::io::Result<()> {
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(SDF_COLUMNS)?;
        for (i, q) in queries.iter().enumerate() {
            let [a, b, c, d, e, f] = rest(i);
            csv.write_record([
                q.x.to_string(),
                q.y.to_string(),
                q.z.to_string(),
                a,
                b,
                c,
                d,
                e,
                f,
            ])?;
        }
        csv.flush()
    })
}

fn write_samples(
    path: &std::path::Path,
    queries: &[DVec3],
    samples: &[SdfSample],
) -> std::io::Result<()> {
    write_sdf_csv(path, queries, |i| {
        let s = &samples[i];
        [
            s.sdf.to_string(),
            s.closest.x.to_string(),
            s.closest.y.to_string(),
            s.closest.z.to_string(),
            s.feature.name().to_owned(),
            s.index.to_string(),
        ]
    })
}

pub(crate) fn sdf_command(args: &SdfArgs) -> CliResult {
    if args.method == "siren" {
        return siren_sdf(args);
    }
    if args.model.is_some() {
        return Err(anyhow!(
            "--model is for --method siren; --method {} computes exact distances",
            args.method
        )
        .into());
    }
    let method = parse_method(&args.method)?;
    let sign = parse_sign(&args.sign)?;
    let output = super::check_output(&args.out)?;
    let mesh = load_mesh(&args.mesh).map_err(anyhow::Error::from)?;
    if let Some(n) = query_count(args) {
        check_work(n, &mesh, method, sign)?;
    }
    let q = queries(args, &mesh)?;
    check_work(q.len(), &mesh, method, sign)?;
    // Signs that b1 teaches are unreliable on open or non-manifold meshes: say so.
    if matches!(sign, Sign::Pseudonormal | Sign::RayParity | Sign::RayVote) {
        for note in crate::lessons::orientation_notes(&mesh, true, true) {
            eprintln!("warning: {note}");
        }
    }
    // A spinner on a terminal (hidden otherwise): the O(F) methods can take minutes.
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!(
        "{} + {}: {} on {} faces (Ctrl-C stops)",
        method.id(),
        sign.id(),
        super::count_of(q.len(), "query"),
        mesh.face_count()
    ));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let computed = with_threads(args.threads, || {
        sdf::signed_distance(&mesh, &q, method, sign)
    });
    spinner.finish_and_clear();
    let (samples, timings) = computed?;
    // No non-finite distance is ever written with exit status 0.
    if let Some((i, s)) = samples.iter().enumerate().find(|(_, s)| !s.sdf.is_finite()) {
        return Err(Failure::Input(anyhow!(
            "the distance at query {} ({}) is not finite ({}): the query is too far from the mesh for f64 squares; keep queries within ±1e150",
            i + 1,
            q[i],
            s.sdf
        )));
    }
    write_samples(&args.out, &q, &samples).map_err(|e| super::write_failure(&args.out, e))?;
    let total = timings.total_secs();
    let report = serde_json::json!({
        "build_secs": timings.build_secs,
        "distance_secs": timings.distance_secs,
        "sign_secs": timings.sign_secs,
        "total_secs": total,
        "queries": q.len(),
        "queries_per_sec": q.len() as f64 / (timings.distance_secs + timings.sign_secs).max(1e-12),
    });
    let summary = if args.json {
        serde_json::to_string_pretty(&report).map_err(|e| Failure::Output(e.into()))?
    } else {
        format!(
            "{} on {} ({}), {} + {}: build {:.4} s, distance {:.4} s, sign {:.4} s",
            super::count_of(q.len(), "query"),
            args.mesh,
            super::count_of(mesh.face_count(), "face"),
            method.id(),
            sign.id(),
            timings.build_secs,
            timings.distance_secs,
            timings.sign_secs
        )
    };
    // The summary goes to standard output, unless the CSV does.
    if output == crate::OutputKind::Stdout {
        eprintln!("{summary}");
    } else {
        println!("{summary}");
        eprintln!(
            "wrote {} to {}",
            super::count_of(q.len(), "row"),
            super::shown_path(&args.out)
        );
    }
    Ok(())
}

/// `geolab sdf --method siren --model FILE`: the network's distances, with the CSV
/// of the exact methods (`closest_*` and `index` empty, `feature` `none`).
fn siren_sdf(args: &SdfArgs) -> CliResult {
    let Some(model_path) = &args.model else {
        return Err(anyhow!("--method siren needs --model MODEL.safetensors (make one with `geolab siren train MESH --out MODEL.safetensors`)").into());
    };
    if args.sign != "pseudonormal" {
        eprintln!(
            "note: --sign is ignored by --method siren: the network's distances carry their own sign"
        );
    }
    let output = super::check_output(&args.out)?;
    let mesh = load_mesh(&args.mesh).map_err(anyhow::Error::from)?;
    let q = queries(args, &mesh)?;
    let start = std::time::Instant::now();
    let model = super::siren::load_model_for(model_path, &mesh, &args.mesh)?;
    let load_secs = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let distances =
        with_threads(args.threads, || model.try_distances(&q))?.map_err(anyhow::Error::from)?;
    let eval_secs = start.elapsed().as_secs_f64();
    // No non-finite distance is ever written with exit status 0.
    if let Some((i, d)) = distances.iter().enumerate().find(|(_, d)| !d.is_finite()) {
        return Err(Failure::Input(anyhow!(
            "the network's distance at query {} ({}) is not finite ({d}): the model file holds weights that overflow there",
            i + 1,
            q[i]
        )));
    }
    // The exact methods' CSV, without a closest point: the network has none.
    write_sdf_csv(&args.out, &q, |i| {
        let none = String::new;
        [
            distances[i].to_string(),
            none(),
            none(),
            none(),
            "none".into(),
            none(),
        ]
    })
    .map_err(|e| super::write_failure(&args.out, e))?;
    let summary = if args.json {
        let report = serde_json::json!({
            "build_secs": load_secs,
            "distance_secs": eval_secs,
            "sign_secs": 0.0,
            "total_secs": load_secs + eval_secs,
            "queries": q.len(),
            "queries_per_sec": q.len() as f64 / eval_secs.max(1e-12),
        });
        serde_json::to_string_pretty(&report).map_err(|e| Failure::Output(e.into()))?
    } else {
        format!(
            "{} on {} by the SIREN {}: load {:.4} s, evaluation {:.4} s",
            super::count_of(q.len(), "query"),
            args.mesh,
            model_path.display(),
            load_secs,
            eval_secs
        )
    };
    if output == crate::OutputKind::Stdout {
        eprintln!("{summary}");
    } else {
        println!("{summary}");
        eprintln!(
            "wrote {} to {}",
            super::count_of(q.len(), "row"),
            super::shown_path(&args.out)
        );
    }
    Ok(())
}

/// `geolab bench sdf`.
#[derive(Debug, clap::Args)]
pub struct BenchSdfArgs {
    /// An OBJ path or `builtin:NAME`.
    pub mesh: String,
    /// Number of query points.
    #[arg(long, default_value_t = 200_000, conflicts_with = "points")]
    pub queries: usize,
    /// Query near the surface: offsets within ±BAND × diagonal of random surface points
    /// (default: uniform in the box grown by 10 %).
    #[arg(long, value_name = "BAND", conflicts_with = "points")]
    pub near: Option<f64>,
    /// Time these queries instead (a CSV with an `x,y,z` header, e.g. the samples.csv
    /// of a b1 run without its timing table).
    #[arg(long, value_name = "FILE.csv")]
    pub points: Option<PathBuf>,
    /// Comma-separated methods (brute, kdtree, bvh; siren with --model).
    #[arg(long, default_value = "bvh,kdtree")]
    pub methods: String,
    /// The trained SIREN timed as method `siren` (its row's sign is `network`).
    #[arg(long, value_name = "MODEL.safetensors")]
    pub model: Option<PathBuf>,
    /// Comma-separated signs.
    #[arg(long, default_value = "none,pseudonormal,fast-winding")]
    pub signs: String,
    /// Timed repeats of each combination.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The CSV to write.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// Deterministic query points: uniform in the box grown by 10 %, or within ±`near` ×
/// diagonal of random surface points.
pub fn bench_queries(mesh: &TriMesh, n: usize, near: Option<f64>) -> Vec<DVec3> {
    const SEED: u64 = 0x5EED;
    let b = mesh.bounding_box();
    let Some(band) = near else {
        return sdf::box_queries(&b, n, SEED);
    };
    sdf::near_surface_queries(mesh, n, band, SEED)
}

/// `geolab bench sdf`'s settings from its flags (checked before the mesh is read).
fn bench_settings(args: &BenchSdfArgs) -> anyhow::Result<TimingSettings> {
    let with_siren = args.methods.split(',').any(|m| m.trim() == "siren");
    if with_siren != args.model.is_some() {
        bail!(if with_siren {
            "--methods names siren: give the trained model with --model MODEL.safetensors"
        } else {
            "--model is timed only when --methods names siren (e.g. --methods bvh,siren)"
        });
    }
    let methods = args
        .methods
        .split(',')
        .filter(|m| m.trim() != "siren")
        .map(|m| parse_method(m.trim()))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let signs = args
        .signs
        .split(',')
        .map(|s| parse_sign(s.trim()))
        .collect::<anyhow::Result<Vec<_>>>()?;
    if args.points.is_none() && !(1..=10_000_000).contains(&args.queries) {
        bail!("--queries must be from 1 to 10000000, got {}", args.queries);
    }
    if args.points.is_none() {
        sdf::check_query_memory(args.queries, "use fewer --queries")?;
    }
    if !(1..=1000).contains(&args.repeats) {
        bail!("--repeats must be from 1 to 1000, got {}", args.repeats);
    }
    if let Some(band) = args.near
        && !(band.is_finite() && (0.0..=1.0).contains(&band))
    {
        bail!("--near must be from 0 to 1 (a fraction of the diagonal), got {band}");
    }
    Ok(TimingSettings::every(&methods, &signs, args.repeats))
}

/// The header of `geolab bench sdf`'s CSV, one column per [`sdf::TimingRow`] field.
const BENCH_SDF_COLUMNS: &str = "method,sign,queries,repeats,build_secs,median_secs,min_secs,max_secs,queries_per_sec,max_abs_diff,max_rel_diff,sign_differences";

/// One CSV line of the table.
fn bench_line(r: &sdf::TimingRow) -> String {
    format!(
        "{},{},{},{},{:e},{:e},{:e},{:e},{:.0},{:e},{:e},{}\n",
        r.method,
        r.sign,
        r.queries,
        r.repeats,
        r.build_secs,
        r.median_secs,
        r.min_secs,
        r.max_secs,
        r.queries_per_sec(),
        r.max_abs_diff,
        r.max_rel_diff,
        r.sign_differences
    )
}

pub(crate) fn bench_sdf(args: &BenchSdfArgs) -> CliResult {
    let settings = bench_settings(args)?;
    super::check_output(&args.out)?;
    let mesh = load_mesh(&args.mesh).map_err(anyhow::Error::from)?;
    let q = match &args.points {
        Some(path) => sdf::read_points_csv(path).map_err(anyhow::Error::from)?,
        None => bench_queries(&mesh, args.queries, args.near),
    };
    for &(method, sign) in &settings.combos {
        check_work(q.len() * args.repeats, &mesh, method, sign)?;
    }
    let model = match &args.model {
        Some(path) => {
            let start = std::time::Instant::now();
            let model = super::siren::load_model_for(path, &mesh, &args.mesh)?;
            let load_secs = start.elapsed().as_secs_f64();
            // The network's own errors (candle's, or weights that overflow here) before
            // it is timed: the table only times it.
            let d = with_threads(args.threads, || model.try_distances(&q))?
                .map_err(anyhow::Error::from)?;
            if let Some(i) = d.iter().position(|d| !d.is_finite()) {
                return Err(Failure::Input(anyhow!(
                    "the network's distance at query {} ({}) is not finite ({}): {} holds weights that overflow there",
                    i + 1,
                    q[i],
                    d[i],
                    super::shown_path(path)
                )));
            }
            Some((model, load_secs))
        }
        None => None,
    };
    let fields: Vec<sdf::TimedField<'_>> = model
        .iter()
        .map(|(model, build_secs)| sdf::TimedField {
            name: "siren",
            field: model,
            build_secs: *build_secs,
        })
        .collect();
    let mut text = format!("{BENCH_SDF_COLUMNS}\n");
    let rows = with_threads(args.threads, || {
        sdf::timing_table(&mesh, &q, &settings, &fields, &mut |row, _, _| {
            eprint!("{}", bench_line(row));
            std::ops::ControlFlow::Continue(())
        })
    })?
    // on_row never stops the table: it always runs to its end.
    .unwrap_or_default();
    for row in &rows {
        text.push_str(&bench_line(row));
    }
    super::write_bench_csv(&args.out, &text)
}
