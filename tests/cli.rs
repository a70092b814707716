//! The `geolab` command end to end: outputs, files, exit codes and error messages.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

mod common;

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

fn geolab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_geolab"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `siren train` on a tiny network for a couple of steps (a model in a fraction of a
/// second), up to its `--out`.
const TINY_SIREN: [&str; 11] = [
    "siren",
    "train",
    "builtin:icosphere:1",
    "--steps",
    "2",
    "--hidden",
    "8",
    "--batch",
    "64",
    "--validation-points",
    "100",
];

/// Runs and expects exit status 2 with every `needle` in stderr.
fn fails_with(args: &[&str], needles: &[&str]) {
    let o = geolab(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    let err = stderr(&o);
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks `{n}`:\n{err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn list_prints_one_line_per_lesson() {
    let o = geolab(&["list"]);
    assert!(o.status.success());
    let lines: Vec<String> = stdout(&o).lines().map(str::to_owned).collect();
    let ids: Vec<&str> = lines
        .iter()
        .map(|l| l.split('\t').next().unwrap())
        .collect();
    assert_eq!(ids, ["a1", "a2", "a3", "b1", "b2", "b3", "b4", "b5"]);
    assert!(
        lines
            .iter()
            .all(|l| l.split('\t').nth(1).is_some_and(|t| !t.is_empty()))
    );
}

#[test]
fn info_json_has_every_key() {
    let r = json(&geolab(&["info", "builtin:cube", "--json"]));
    for key in [
        "vertices",
        "faces",
        "boundary_edges",
        "boundary_loops",
        "non_manifold_edges",
        "duplicate_faces",
        "degenerate_faces",
        "unreferenced_vertices",
        "components",
        "is_closed",
        "is_oriented",
        "euler_characteristic",
        "genus",
        "volume",
        "area",
        "bbox_min",
        "bbox_max",
    ] {
        assert!(r.get(key).is_some(), "missing {key}");
    }
    assert_eq!(r["volume"].as_f64(), Some(8.0));
    assert_eq!(r["genus"].as_i64(), Some(0));
    assert_eq!(r["bbox_min"][0].as_f64(), Some(-1.0));
}

#[test]
fn info_of_an_open_mesh_has_null_genus() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tri.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let r = json(&geolab(&["info", p.to_str().unwrap(), "--json"]));
    assert!(r["genus"].is_null());
    assert_eq!(r["boundary_edges"].as_u64(), Some(3));
    assert_eq!(r["boundary_loops"].as_u64(), Some(1));
}

#[test]
fn bad_mesh_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p.to_string_lossy().into_owned()
    };
    fails_with(&["info", "/no/such/mesh.obj"], &["/no/such/mesh.obj"]);
    let p = write("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    fails_with(
        &["info", &p],
        &["range.obj:4", "out of range", "3 vertices"],
    );
    let p = write("nan.obj", b"v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n");
    fails_with(&["info", &p], &["nan.obj:2", "not finite"]);
    let p = write("binary.obj", &[0x7f, b'E', b'L', b'F', 0xff, 0xfe, 0, 1]);
    fails_with(&["info", &p], &["binary.obj:1", "not a text file"]);
    let p = write("mesh.ply", b"ply\nformat ascii 1.0\nend_header\n");
    fails_with(&["info", &p], &["mesh.ply:1", "does not look like an OBJ"]);
    let p = write("points.obj", b"v 0 0 0\nv 1 0 0\n");
    fails_with(&["info", &p], &["no faces"]);
    fails_with(&["run", "a2", "--mesh", &p], &["no faces"]);
    fails_with(&["info", "builtin:teapot"], &["teapot", "icosphere"]);
}

#[test]
fn run_json_has_the_documented_shape() {
    let r = json(&geolab(&[
        "run",
        "a3",
        "--mesh",
        "builtin:bumpy",
        "--set",
        "iterations=10",
        "--json",
    ]));
    assert_eq!(r["lesson"], "a3");
    assert_eq!(r["mesh"], "builtin:bumpy");
    assert_eq!(r["params"]["lambda"].as_f64(), Some(0.33));
    assert_eq!(r["params"]["iterations"].as_i64(), Some(10));
    for key in [
        "volume_initial",
        "volume_final",
        "volume_ratio",
        "bbox_diagonal_initial",
        "bbox_diagonal_final",
        "pass_band",
    ] {
        assert!(r["metrics"][key].is_f64(), "missing metric {key}");
    }
    assert!(
        (r["metrics"]["pass_band"].as_f64().unwrap() - (1.0 / 0.33 - 1.0 / 0.34)).abs() < 1e-12
    );
    assert!(r["timings"]["smoothing"].as_f64().unwrap() >= 0.0);
}

#[test]
fn run_out_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = geolab(&[
        "run",
        "a2",
        "--mesh",
        "builtin:bumpy",
        "--set",
        "lambda=0.3",
        "--set",
        "iterations=7",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["params"]["iterations"].as_i64(), Some(7));
    let volume = std::fs::read_to_string(out.join("series-volume.csv")).unwrap();
    assert_eq!(volume.lines().next(), Some("iteration,volume"));
    assert_eq!(volume.lines().count(), 1 + 8);
    let samples = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(samples.lines().count(), 1 + 2562);
    let mesh = geolab::mesh::read_obj(&out.join("mesh.obj")).unwrap();
    assert_eq!(mesh.vertex_count(), 2562);
    let ply = std::fs::read_to_string(out.join("mesh.ply")).unwrap();
    assert!(
        ply.contains("element vertex 2562\n") && ply.contains("property double displacement\n")
    );
    let final_volume = run["metrics"]["volume_final"].as_f64().unwrap();
    assert!((geolab::mesh::signed_volume(&mesh) - final_volume).abs() < 1e-12 * final_volume);
}

#[test]
fn a1_samples_have_the_documented_columns() {
    let dir = tempfile::tempdir().unwrap();
    let o = geolab(&[
        "run",
        "a1",
        "--mesh",
        "builtin:cube",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let samples = std::fs::read_to_string(dir.path().join("samples.csv")).unwrap();
    let mut lines = samples.lines();
    assert_eq!(
        lines.next(),
        Some("vertex,x,y,z,delta_x,delta_y,delta_z,delta_norm")
    );
    let first: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(first[0], "0");
    assert_eq!(samples.lines().count(), 1 + 26);
}

#[test]
fn bad_parameters_name_the_parameter_and_its_range() {
    fails_with(
        &["run", "a2", "--set", "lambda=2"],
        &["lambda", "0.0001 to 1"],
    );
    fails_with(&["run", "a2", "--set", "lambda=abc"], &["lambda", "`abc`"]);
    fails_with(
        &["run", "a2", "--set", "iterations=-5"],
        &["iterations", "0 to 100000"],
    );
    fails_with(
        &["run", "a2", "--set", "iterations=2.5"],
        &["iterations", "whole number"],
    );
    fails_with(&["run", "a3", "--set", "mu=0.3"], &["mu", "-1 to -0.0001"]);
    fails_with(
        &["run", "a2", "--set", "sigma=1"],
        &["unknown parameter `sigma`", "lambda"],
    );
    fails_with(
        &["run", "a1", "--set", "weights=cubic"],
        &["weights", "uniform, cotangent"],
    );
    fails_with(&["run", "a2", "--set", "lambda"], &["KEY=VALUE"]);
    fails_with(&["run", "z9"], &["unknown lesson `z9`", "a1"]);
    fails_with(&["run", "a2", "--step", "99"], &["no step 99"]);
    fails_with(&["frobnicate"], &[]);
}

#[test]
fn steps_apply_their_presets() {
    let r = json(&geolab(&[
        "run",
        "a2",
        "--step",
        "1",
        "--set",
        "iterations=3",
        "--json",
    ]));
    assert_eq!(r["params"]["lambda"].as_f64(), Some(0.8));
    assert_eq!(
        r["params"]["iterations"].as_i64(),
        Some(3),
        "--set applies after --step"
    );
}

#[test]
fn sweep_writes_one_row_per_combination() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sweep.csv");
    let o = geolab(&[
        "sweep",
        "a3",
        "--mesh",
        "builtin:icosphere:2",
        "--vary",
        "lambda=0.2,0.3",
        "--vary",
        "iterations=1:3:3",
        "--set",
        "mu=-0.35",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 1 + 6);
    let header: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(
        &header[..5],
        ["lambda", "mu", "iterations", "weights", "spectrum"]
    );
    assert!(header.contains(&"volume_ratio") && header.contains(&"smoothing_secs"));
    assert!(rows[1].starts_with("0.2,-0.35,1,uniform,false,"));
    assert!(rows[6].starts_with("0.3,-0.35,3,uniform,false,"));
    // Every row records the version and the mesh it ran on (the last two columns).
    assert_eq!(&header[header.len() - 2..], ["geolab_version", "mesh_hash"]);
    let hash = json(&geolab(&[
        "run",
        "a3",
        "--mesh",
        "builtin:icosphere:2",
        "--json",
    ]))["mesh_hash"]
        .as_str()
        .unwrap()
        .to_owned();
    for row in &rows[1..] {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[cells.len() - 2], env!("CARGO_PKG_VERSION"));
        assert_eq!(cells[cells.len() - 1], hash);
    }
}

/// `run --json`: the version and the mesh's hash, counts as integers, absent metrics
/// as null (never NaN), reals as numbers.
#[test]
fn run_json_records_provenance_and_metric_kinds() {
    let r = json(&geolab(&[
        "run",
        "a1",
        "--mesh",
        "builtin:icosphere:2",
        "--set",
        "reconstruct=true",
        "--json",
    ]));
    assert_eq!(r["geolab_version"], env!("CARGO_PKG_VERSION"));
    let hash = r["mesh_hash"].as_str().unwrap();
    assert!(hash.starts_with("fnv1a64:") && hash.len() == 24, "{hash}");
    // The same mesh gives the same hash; another mesh another.
    let again = json(&geolab(&[
        "run",
        "a1",
        "--mesh",
        "builtin:icosphere:2",
        "--json",
    ]));
    assert_eq!(again["mesh_hash"], hash);
    let other = json(&geolab(&[
        "run",
        "a1",
        "--mesh",
        "builtin:icosphere:3",
        "--json",
    ]));
    assert_ne!(other["mesh_hash"], hash);
    assert!(
        r["metrics"]["reconstruction_anchors"].is_u64(),
        "{}",
        r["metrics"]
    );
    assert!(r["metrics"]["delta_norm_mean"].is_f64());
    // B1 on the cube: a count, and a metric the brute-force method has no use for
    // (its difference from itself) is left out rather than written as NaN.
    let b1 = json(&geolab(&[
        "run",
        "b1",
        "--mesh",
        "builtin:cube",
        "--set",
        "resolution=12",
        "--json",
    ]));
    assert_eq!(b1["metrics"]["queries"], 144);
    let text = serde_json::to_string(&b1).unwrap();
    assert!(!text.contains("NaN") && !text.contains("null"), "{text}");
}

#[test]
fn sweep_columns_cover_metrics_that_appear_in_later_runs() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sweep.csv");
    let o = geolab(&[
        "sweep",
        "a3",
        "--mesh",
        "builtin:icosphere:2",
        "--vary",
        "spectrum=false,true",
        "--set",
        "iterations=2",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    let column = rows[0].iter().position(|h| *h == "eigenvalue_max").unwrap();
    assert_eq!(rows[1][column], "", "no spectrum in the first run");
    assert!(rows[2][column].parse::<f64>().unwrap() > 1.0);
    assert!(rows[0].contains(&"spectrum_secs"));
}

/// A diverging run is a row (`status` failed, `message` why) and the sweep goes on; the
/// sweep's report page and its plot are written beside the CSV.
#[test]
fn a_failing_run_is_a_row_and_the_sweep_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("grid.csv");
    let o = geolab(&[
        "sweep",
        "a3",
        "--mesh",
        "builtin:icosphere:2",
        "--vary",
        "lambda=0.1,0.3",
        "--vary",
        "mu=-0.9,-0.31",
        "--set",
        "iterations=200",
        "--workers",
        "2",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers().unwrap().clone();
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 4);
    let failed: Vec<_> = rows
        .iter()
        .filter(|r| &r[at("status")] == "failed")
        .collect();
    assert!(!failed.is_empty(), "λ 0.1, μ −0.9 diverges");
    assert!(failed.iter().all(|r| r[at("message")].contains("diverged")));
    // The stable corner ran, with its gain below the bound.
    let ok = rows
        .iter()
        .find(|r| &r[at("lambda")] == "0.3" && &r[at("mu")] == "-0.31")
        .unwrap();
    assert_eq!((&ok[at("status")], &ok[at("amplifies")]), ("ok", "0"));
    assert!(
        dir.path().join("grid-report.html").exists() && dir.path().join("grid-report.md").exists()
    );
    assert!(stderr(&o).contains("failed"), "{}", stderr(&o));
    // The presets: listed, and an unknown one names them.
    let listed = geolab(&[
        "sweep",
        "a3",
        "--preset",
        "list",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(stdout(&listed).contains("stability"), "{}", stdout(&listed));
    fails_with(
        &[
            "sweep",
            "a3",
            "--preset",
            "nope",
            "--out",
            csv.to_str().unwrap(),
        ],
        &["no sweep preset `nope`", "stability"],
    );
    // `geolab plot` of the sweep: a heat map and lines; a missing column is named.
    let svg = dir.path().join("map.svg");
    let o = geolab(&[
        "plot",
        csv.to_str().unwrap(),
        "--x",
        "lambda",
        "--y",
        "mu",
        "--heat",
        "volume_ratio",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read_to_string(&svg)
            .unwrap()
            .contains("volume_ratio")
    );
    fails_with(
        &[
            "plot",
            csv.to_str().unwrap(),
            "--x",
            "lam",
            "--y",
            "mu",
            "--out",
            svg.to_str().unwrap(),
        ],
        &["no column `lam`", "lambda"],
    );
    fails_with(
        &[
            "plot",
            csv.to_str().unwrap(),
            "--x",
            "lambda",
            "--y",
            "mu",
            "--out",
            "x.jpg",
        ],
        &[".svg or a .png"],
    );
}

#[test]
fn sweep_validates_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let csv = csv.to_str().unwrap();
    fails_with(
        &["sweep", "a2", "--vary", "lambda=0.1,5", "--out", csv],
        &["lambda", "`5`"],
    );
    fails_with(
        &["sweep", "a2", "--vary", "lambda=0.1:0.2", "--out", csv],
        &["start:stop:count"],
    );
    fails_with(
        &["sweep", "a2", "--vary", "nope=1,2", "--out", csv],
        &["unknown parameter `nope`"],
    );
    assert!(
        !Path::new(csv).exists(),
        "nothing is written for a bad sweep"
    );
}

#[test]
fn bench_smooth_prints_and_writes_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("bench.csv");
    let o = geolab(&[
        "bench",
        "smooth",
        "builtin:icosphere:3",
        "--iterations",
        "5",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text, stdout(&o));
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(
        rows[0],
        "operation,vertices,repeats,median_secs,min_secs,max_secs"
    );
    assert!(rows[1].starts_with("laplacian_build,642,5,"));
    assert!(rows[2].starts_with("laplacian_iteration,642,5,"));
    assert!(rows[3].starts_with("taubin_iteration,642,5,"));
    fails_with(
        &["bench", "smooth", "builtin:cube", "--iterations", "0"],
        &["--iterations"],
    );
    fails_with(
        &["bench", "smooth", "builtin:cube", "--weights", "x"],
        &["--weights"],
    );
}

#[test]
fn an_unwritable_output_is_status_1() {
    let o = geolab(&[
        "run",
        "a2",
        "--set",
        "iterations=1",
        "--out",
        "/proc/geolab-cannot-write",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("/proc/geolab-cannot-write"));
}

/// The README's own example on the lab's mesh.
#[test]
fn readme_example_on_armadillo_low_low() {
    let Some(mesh) = common::shared_mesh("armadillo_low_low.obj") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let o = geolab(&[
        "run",
        "a2",
        "--mesh",
        mesh.to_str().unwrap(),
        "--set",
        "lambda=0.3",
        "--set",
        "iterations=100",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let smoothed = geolab::mesh::read_obj(&dir.path().join("mesh.obj")).unwrap();
    assert_eq!(smoothed.vertex_count(), 2002);
    let original = geolab::mesh::read_obj(&mesh).unwrap();
    let ratio = geolab::mesh::signed_volume(&smoothed) / geolab::mesh::signed_volume(&original);
    assert!((ratio - 0.3814).abs() < 1e-3, "{ratio}");
}

/// `assets/meshes` (the GUI's default mesh folder) holds exactly the built-in meshes,
/// as `geolab meshes --write assets/meshes` writes them.
#[test]
fn shipped_assets_are_the_builtin_meshes() {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    for (name, _) in geolab::mesh::procedural::BUILTINS {
        let shipped = geolab::mesh::read_obj(&assets.join(format!("{name}.obj"))).unwrap();
        let built = geolab::mesh::procedural::builtin(name).unwrap();
        assert_eq!(
            shipped, built,
            "{name}.obj differs: regenerate with geolab meshes --write assets/meshes"
        );
    }
}

// ---- Hostile input: every defect of the hostile-input review through the binary ----

/// Unbounded reads: an endless or binary input is refused at its first line.
#[test]
fn endless_and_binary_inputs_are_refused_at_once() {
    let o = geolab(&["info", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("/dev/zero:1") && stderr(&o).contains("NUL"),
        "{}",
        stderr(&o)
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--points",
        "/dev/zero",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("NUL"), "{}", stderr(&o));
    assert!(!out.exists());
    // Issue 25, class 8: well-formed lines streamed without end, through a FIFO (its
    // size says 0), an OBJ and a points file: refused once the budget is spent, here
    // a small one so that the test streams a few megabytes.
    // One `f` line of half a megabyte fans into a quarter of a million triangles.
    let wide_face: &'static str =
        Box::leak(format!("f {}\n", "1 ".repeat(250_000)).into_boxed_str());
    for (what, line, args) in [
        ("obj", "v 0 0 0\n", vec!["info"]),
        ("f", "f 1 1 1\n", vec!["info"]),
        ("f", wide_face, vec!["info"]),
        ("csv", "0,0,0\n", vec!["sdf", "builtin:cube", "--points"]),
    ] {
        let fifo = dir.path().join(format!("endless-{what}-{}", line.len()));
        let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        let feed = fifo.clone();
        let header = if what == "csv" {
            "x,y,z\n"
        } else if what == "f" {
            "v 0 0 0\n"
        } else {
            ""
        };
        let writer = std::thread::spawn(move || {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new().write(true).open(&feed).unwrap();
            let block = line.repeat((4096 / line.len()).max(1));
            // Ends when the reader has gone (a broken pipe).
            let _ = f.write_all(header.as_bytes());
            while f.write_all(block.as_bytes()).is_ok() {}
        });
        let mut full = args.clone();
        let fifo_text = fifo.to_str().unwrap().to_owned();
        full.push(&fifo_text);
        full.extend(["--out", out.to_str().unwrap(), "--max-memory", "0.02"]);
        if what != "csv" {
            full.retain(|a| *a != "--out" && *a != out.to_str().unwrap());
        }
        let o = geolab(&full);
        writer.join().unwrap();
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("GB of memory") && stderr(&o).contains("endless-"),
            "{what}: {}",
            stderr(&o)
        );
        assert!(!out.exists());
    }
}

/// Outputs: a link is followed and kept, a device is written through, `-` is stdout.
#[cfg(unix)]
#[test]
fn outputs_respect_links_devices_and_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.csv");
    std::fs::write(&real, "old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let sdf = |out: &str| {
        geolab(&[
            "sdf",
            "builtin:cube",
            "--plane",
            "y=0",
            "--resolution",
            "10",
            "--out",
            out,
        ])
    };
    let o = sdf(link.to_str().unwrap());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .starts_with("x,y,z,sdf")
    );
    let o = sdf("/dev/null");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    let o = sdf("-");
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = stdout(&o);
    assert!(csv.starts_with("x,y,z,sdf"), "{csv}");
    assert_eq!(csv.lines().count(), 1 + 100);
    assert!(
        stderr(&o).contains("100 queries"),
        "the summary goes to stderr"
    );
}

/// No non-finite result with exit 0: planes and meshes whose squares overflow are
/// refused up front; a one-point mesh's relative difference is 0, not NaN.
#[test]
fn overflowing_inputs_are_refused_not_written_as_infinity() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--plane",
        "y=1e300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1e300") && !out.exists(),
        "{}",
        stderr(&o)
    );
    let huge = dir.path().join("huge.obj");
    std::fs::write(&huge, "v 0 0 0\nv 1e200 0 0\nv 0 1e200 0\nf 1 2 3\n").unwrap();
    let o = geolab(&["info", huge.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("huge.obj:2") && stderr(&o).contains("too large"),
        "{}",
        stderr(&o)
    );
    // One degenerate triangle (all three corners at one point).
    let point = dir.path().join("point.obj");
    std::fs::write(&point, "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n").unwrap();
    let bench = dir.path().join("bench.csv");
    let o = geolab(&[
        "bench",
        "sdf",
        point.to_str().unwrap(),
        "--queries",
        "50",
        "--repeats",
        "1",
        "--out",
        bench.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&bench).unwrap();
    assert!(
        !text.to_lowercase().contains("nan") && !text.contains("inf"),
        "{text}"
    );
}

/// An axis-aligned cube with corners at 0 and `size`, faces counter-clockwise from
/// outside.
fn cube_obj(size: f64) -> String {
    let mut text = String::new();
    for i in 0..8 {
        let c = |bit: usize| if i & bit != 0 { size } else { 0.0 };
        text += &format!("v {:e} {:e} {:e}\n", c(4), c(2), c(1));
    }
    for [a, b, c, d] in [
        [1, 2, 4, 3],
        [5, 7, 8, 6],
        [1, 5, 6, 2],
        [3, 4, 8, 7],
        [1, 3, 7, 5],
        [2, 6, 8, 4],
    ] {
        text += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
    }
    text
}

/// Issue 25, class 4: coordinates beyond what every computation survives are refused
/// where they enter (the OBJ line, a scenario's scale), and every lesson run on a mesh
/// just inside the limit writes finite numbers only.
#[test]
fn huge_coordinates_are_refused_where_they_enter_or_computed_finitely() {
    let dir = tempfile::tempdir().unwrap();
    let far = dir.path().join("far.obj");
    std::fs::write(&far, cube_obj(1e78)).unwrap();
    fails_with(
        &["info", far.to_str().unwrap()],
        &["far.obj:", "1e20", "scale the mesh down"],
    );
    let big = dir.path().join("big.obj");
    std::fs::write(&big, cube_obj(1e19)).unwrap();
    let big = big.to_str().unwrap();
    let text = stdout(&geolab(&["info", big]));
    assert!(
        text.contains("1.000e19") && !text.contains("inf") && !text.contains("NaN"),
        "{text}"
    );
    let info = json(&geolab(&["info", big, "--json"]));
    let mass = &info["mass_properties"];
    let numbers = [
        &mass["center_of_mass"],
        &mass["principal_moments"],
        &mass["inertia"],
    ];
    assert!(
        numbers.iter().all(|v| !v.to_string().contains("null")) && info["area"].is_f64(),
        "{info}"
    );
    for lesson in ["a1", "a2", "a3", "b1", "b2", "b3", "b4", "b5"] {
        let out = dir.path().join(lesson);
        let mut args = vec!["run", lesson, "--mesh", big, "--out", out.to_str().unwrap()];
        if lesson == "b5" {
            args.extend(["--set", "steps=20"]);
        }
        let o = geolab(&args);
        assert!(o.status.success(), "{lesson}: {}", stderr(&o));
        for entry in std::fs::read_dir(&out).unwrap() {
            let path = entry.unwrap().path();
            let body = std::fs::read_to_string(&path).unwrap_or_default();
            let bad = body
                .split(|c: char| c == ',' || c == '\n' || c.is_whitespace())
                .find(|cell| {
                    matches!(
                        cell.to_lowercase().as_str(),
                        "inf" | "-inf" | "nan" | "+inf"
                    )
                });
            assert!(bad.is_none(), "{lesson}: {} holds {bad:?}", path.display());
        }
    }
    // A scale that lifts a mesh inside the limit beyond it is refused, naming the body.
    let wide = dir.path().join("wide.obj");
    std::fs::write(&wide, cube_obj(1e10)).unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(
        &scenario,
        format!(
            "[[body]]\nmesh = {:?}\nscale = 1e11\n[[body]]\nmesh = \"builtin:icosphere\"\nposition = [5, 0, 0]\n",
            wide.to_str().unwrap()
        ),
    )
    .unwrap();
    fails_with(
        &["collide", scenario.to_str().unwrap()],
        &["body 1", "scaled by", "1e20"],
    );
}

/// Issue 25, class 9: sizes that the range checks allow but memory does not are
/// refused before anything is allocated, with the estimate, the limit and both ways
/// out; `--max-memory` and `GEOLAB_MAX_MEMORY` move the limit. Run under a 3 GB
/// address-space cap (as a laptop or CI container may impose), where each of these
/// aborted with SIGABRT.
#[test]
fn sizes_beyond_the_memory_budget_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("o.csv");
    let model = dir.path().join("m.safetensors");
    let (csv, model) = (csv.to_str().unwrap(), model.to_str().unwrap());
    let cases: [(&[&str], &str); 7] = [
        (
            &[
                "sdf",
                "builtin:cube",
                "--plane",
                "y=0",
                "--resolution",
                "4096",
                "--out",
                csv,
            ],
            "lower resolution",
        ),
        (
            &["sdf", "builtin:cube", "--grid", "512", "--out", csv],
            "grid",
        ),
        (
            &[
                "siren",
                "train",
                "builtin:icosphere:1",
                "--batch",
                "1000000",
                "--out",
                model,
            ],
            "batch",
        ),
        (
            &[
                "siren",
                "train",
                "builtin:icosphere:1",
                "--hidden",
                "1024",
                "--layers",
                "16",
                "--out",
                model,
            ],
            "hidden",
        ),
        (
            &[
                "siren",
                "train",
                "builtin:icosphere:1",
                "--validation-points",
                "10000000",
                "--out",
                model,
            ],
            "validation points",
        ),
        (
            &["bench", "siren", "--batch", "1000000", "--out", csv],
            "batch",
        ),
        (
            &[
                "run",
                "b5",
                "--set",
                "batch=16384",
                "--set",
                "hidden=256",
                "--set",
                "layers=5",
            ],
            "batch",
        ),
    ];
    for (args, way_out) in cases {
        let o = Command::new("sh")
            .arg("-c")
            .arg("ulimit -v 3000000 && exec \"$0\" \"$@\"")
            .arg(env!("CARGO_BIN_EXE_geolab"))
            .args(args)
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for needle in [
            "GB of memory",
            "limit of 1.50 GB",
            way_out,
            "--max-memory",
            "GEOLAB_MAX_MEMORY",
        ] {
            assert!(
                err.contains(needle),
                "{args:?}: stderr lacks `{needle}`:\n{err}"
            );
        }
        assert!(!std::path::Path::new(csv).exists() && !std::path::Path::new(model).exists());
    }
    // The limit moves both ways: a small run refused under a tiny limit, by flag or by
    // the environment; a bad value is a usage error naming the flag.
    let small = [
        "sdf",
        "builtin:cube",
        "--plane",
        "y=0",
        "--resolution",
        "200",
        "--out",
        csv,
    ];
    fails_with(
        &[&small[..], &["--max-memory", "0.001"]].concat(),
        &["40000 query points", "limit of 0.00 GB"],
    );
    let o = Command::new(env!("CARGO_BIN_EXE_geolab"))
        .args(small)
        .env("GEOLAB_MAX_MEMORY", "0.001")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("limit of 0.00 GB"), "{}", stderr(&o));
    fails_with(
        &[&small[..], &["--max-memory", "lots"]].concat(),
        &["--max-memory", "not a memory size"],
    );
    let o = geolab(&[&small[..], &["--max-memory", "8"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Issue 25, classes 7 and 13: a fixed-step search that its first timed step says
/// would run for over a minute is refused before it goes on (`--allow-long` runs it),
/// two bodies at rest are tested once, and `--respond` on a body with no mass is
/// refused before the table or the trace is written.
#[test]
fn long_searches_are_refused_up_front_and_outputs_wait_for_every_check() {
    let dir = tempfile::tempdir().unwrap();
    let at = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    // A fine sphere crossing a torus's hole: 100,000 steps over the horizon, contact
    // after about 55.
    let scenario = at("hole.toml");
    let body = |mesh: &str, scale: f64, vx: f64| {
        format!("[[body]]\nmesh = \"{mesh}\"\nscale = {scale}\nvelocity = [{vx}, 0, 0]\n")
    };
    std::fs::write(
        &scenario,
        body("builtin:icosphere:5", 0.2, 1.0) + &body("builtin:torus", 1.0, 0.0),
    )
    .unwrap();
    let long = [
        "collide",
        &scenario,
        "--method",
        "fixed-step",
        "--dt",
        "0.01",
        "--horizon",
        "1000",
    ];
    fails_with(
        &long,
        &["could take up to about", "100000 steps", "--allow-long"],
    );
    let o = geolab(&[&long[..], &["--allow-long", "--json"]].concat());
    let v = json(&o);
    let toi = v["toi"].as_f64().unwrap();
    assert!((0.5..0.6).contains(&toi), "{v}");
    // At rest, one step decides, whatever the horizon.
    std::fs::write(
        &scenario,
        body("builtin:icosphere:5", 0.2, 0.0) + &body("builtin:torus", 1.0, 0.0),
    )
    .unwrap();
    let v = json(&geolab(&[&long[..], &["--json"]].concat()));
    assert_eq!(
        (v["hit"].as_bool(), v["iterations"].as_u64()),
        (Some(false), Some(1)),
        "{v}"
    );
    // An open body 2 (a cube without its top): ca runs on it, --respond cannot.
    let open = at("open.obj");
    let cube = cube_obj(1.0);
    let lines: Vec<&str> = cube.lines().collect();
    std::fs::write(&open, lines[..lines.len() - 2].join("\n")).unwrap();
    let (trace, table) = (at("trace.csv"), at("table.csv"));
    fails_with(
        &[
            "collide",
            "builtin:lab",
            "--mesh2",
            &open,
            "--respond",
            "--trace",
            &trace,
            "--table",
            &table,
        ],
        &["--respond", "body 2", "not a solid"],
    );
    assert!(!Path::new(&trace).exists() && !Path::new(&table).exists());
}

/// `bench collide --mixed`: one row per scenario of the set whose meshes are there
/// (the others said skipped), and with `--export` each one's bodies and motions for
/// the FCL peer.
#[test]
fn bench_collide_mixed_times_the_set_and_exports_it() {
    let dir = tempfile::tempdir().unwrap();
    let export = dir.path().join("scenes");
    let o = geolab(&[
        "bench",
        "collide",
        "--mixed",
        "--meshes",
        "/no/such/folder",
        "--repeats",
        "1",
        "--export",
        export.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(
        rows[0],
        "scenario,faces_1,faces_2,toi,iterations,repeats,median_secs,min_secs,max_secs"
    );
    let names: Vec<&str> = rows[1..]
        .iter()
        .map(|r| r.split(',').next().unwrap())
        .collect();
    assert_eq!(names, ["lab_bumpy", "edges"], "{text}");
    for row in &rows[1..] {
        let toi: f64 = row.split(',').nth(3).unwrap().parse().unwrap();
        assert!(toi > 0.0, "{row}");
    }
    let err = stderr(&o);
    for skipped in ["lab_armadillo", "spinning_long_body", "skull_spot"] {
        assert!(err.contains(&format!("{skipped} skipped")), "{err}");
    }
    for name in ["lab_bumpy", "edges"] {
        let scene: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(export.join(name).join("scene.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(scene["bodies"].as_array().map(Vec::len), Some(2), "{scene}");
        assert!(scene["tolerance"].as_f64().unwrap() > 0.0);
        for body in ["body1.obj", "body2.obj"] {
            let o = geolab(&[
                "info",
                export.join(name).join(body).to_str().unwrap(),
                "--json",
            ]);
            assert!(json(&o)["faces"].as_u64().unwrap() > 0);
        }
    }
}

/// Vertex lines take 3, 4 or 6 numbers; a lone CR ends a line.
#[test]
fn lenient_vertex_lines_are_refused_and_cr_files_read() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0 garbage\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let o = geolab(&["info", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.obj:1"), "{}", stderr(&o));
    let cr = dir.path().join("cr.obj");
    std::fs::write(&cr, "v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r").unwrap();
    let r = json(&geolab(&["info", cr.to_str().unwrap(), "--json"]));
    assert_eq!(r["faces"], 1);
}

/// Two --vary for one key are refused.
#[test]
fn a_key_varied_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let o = geolab(&[
        "sweep",
        "a2",
        "--vary",
        "lambda=0.1,0.2",
        "--vary",
        "lambda=0.3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("given twice"), "{}", stderr(&o));
    assert!(!csv.exists());
}

/// A run's folder holds that run's files only, and the README's list is true per lesson.
#[test]
fn a_run_folder_holds_only_its_own_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let o = geolab(&[
        "run",
        "a2",
        "--mesh",
        "builtin:icosphere:2",
        "--set",
        "iterations=2",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("mesh.obj").exists() && dir.path().join("series-volume.csv").exists());
    // A file of the user's own, not listed by any run: it must survive.
    std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
    let o = geolab(&[
        "run",
        "b1",
        "--mesh",
        "builtin:cube",
        "--set",
        "resolution=10",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    // The a2 run's series, mesh and plots are gone; b1's report page and its timing
    // chart are there.
    assert_eq!(
        names,
        [
            "notes.txt",
            "report-timings.png",
            "report-timings.svg",
            "report.html",
            "report.md",
            "run.json",
            "samples.csv"
        ]
    );
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("run.json")).unwrap())
            .unwrap();
    assert_eq!(
        run["files"],
        serde_json::json!([
            "run.json",
            "samples.csv",
            "report-timings.svg",
            "report-timings.png",
            "report.md",
            "report.html"
        ])
    );
    // A run.json that lists a path outside the folder, or a file a run never writes,
    // is refused before the run, and nothing is removed.
    for listed in ["../outside.txt", "notes.txt"] {
        std::fs::write(
            dir.path().join("run.json"),
            format!(r#"{{"geolab_version": "0.1.0", "files": ["{listed}", "samples.csv"]}}"#),
        )
        .unwrap();
        let o = geolab(&["run", "a1", "--mesh", "builtin:icosphere:1", "--out", d]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains(listed), "{}", stderr(&o));
        assert!(dir.path().join("samples.csv").exists() && dir.path().join("notes.txt").exists());
    }
    // Another tool's run.json (no geolab_version) is not ours: the folder is left alone.
    std::fs::write(dir.path().join("run.json"), r#"{"files": ["notes.txt"]}"#).unwrap();
    let o = geolab(&[
        "run",
        "b1",
        "--mesh",
        "builtin:cube",
        "--set",
        "resolution=10",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("notes.txt").exists());
    // A file where the folder should be: refused before the run.
    let file = dir.path().join("notes.txt");
    let o = geolab(&["run", "a1", "--out", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a folder"), "{}", stderr(&o));
}

/// Messages: an OS error once, counts in the singular when one.
#[test]
fn messages_say_things_once_and_in_good_grammar() {
    let o = geolab(&["info", "/no/such/mesh.obj"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
    assert!(e.contains("/no/such/mesh.obj"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("p.csv");
    std::fs::write(&points, "x,y,z\n0.1,0.2,0.3\n").unwrap();
    let out = dir.path().join("o.csv");
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--points",
        points.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrote 1 row to"), "{}", stderr(&o));
}

/// Outputs are checked before the work: a folder as --out fails at once.
#[test]
fn outputs_are_checked_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let start = std::time::Instant::now();
    let o = geolab(&[
        "bench",
        "sdf",
        "builtin:bumpy",
        "--queries",
        "1000000",
        "--out",
        d,
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("folder"), "{}", stderr(&o));
    // Nothing was measured: no CSV row was printed.
    assert!(!stderr(&o).contains("bvh,"), "{}", stderr(&o));
    assert!(start.elapsed().as_secs() < 30);
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--grid",
        "4",
        "--out",
        "/no/such/folder/o.csv",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
}

/// Signs that are unreliable on a bad mesh come with a warning and a suggestion.
#[test]
fn fragile_signs_on_an_open_mesh_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let open = dir.path().join("open.obj");
    // A tetrahedron without its last face.
    std::fs::write(
        &open,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\n",
    )
    .unwrap();
    let out = dir.path().join("o.csv");
    let run = |sign: &str| {
        geolab(&[
            "sdf",
            open.to_str().unwrap(),
            "--grid",
            "3",
            "--sign",
            sign,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let o = run("pseudonormal");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning") && stderr(&o).contains("winding"),
        "{}",
        stderr(&o)
    );
    let o = run("winding");
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

/// Ctrl-C: exit status 130; a sweep keeps its finished rows, other outputs are absent.
#[cfg(unix)]
#[test]
fn ctrl_c_stops_cleanly_with_status_130() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let interrupt_after = |args: &[&str], ready: &dyn Fn() -> bool| {
        let child = Command::new(env!("CARGO_BIN_EXE_geolab"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Signal once the command is where the test wants it (at most 60 s).
        let start = std::time::Instant::now();
        while !ready() && start.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(10));
        }
        // The shell's own `kill` (a builtin: no procps needed).
        let sent = Command::new("sh")
            .args(["-c", &format!("kill -INT {}", child.id())])
            .status()
            .unwrap();
        assert!(sent.success());
        let start = std::time::Instant::now();
        let o = child.wait_with_output().unwrap();
        assert!(start.elapsed() < Duration::from_secs(30), "did not stop");
        o
    };
    // A sweep of long runs: the first finishes, the second is interrupted.
    let csv = dir.path().join("sweep.csv");
    let o = interrupt_after(
        &[
            "sweep",
            "a2",
            "--mesh",
            "builtin:icosphere:4",
            "--vary",
            "iterations=2,100000",
            "--out",
            csv.to_str().unwrap(),
        ],
        // The first run's row is written (a checkpoint), the second run is going.
        &|| std::fs::read_to_string(&csv).is_ok_and(|t| t.lines().count() == 2),
    );
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 finished row"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 2);
    // A long brute-force SDF: no output at all.
    let out = dir.path().join("sdf.csv");
    let o = interrupt_after(
        &[
            "sdf",
            "builtin:bumpy",
            "--grid",
            "60",
            "--method",
            "brute",
            "--sign",
            "winding",
            "--threads",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        // The handler is installed before any work; the brute force runs for minutes.
        &|| {
            std::thread::sleep(Duration::from_millis(800));
            true
        },
    );
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the sweep's CSV"
    );
    // A long SIREN training: Ctrl-C saves the model trained so far, and it loads.
    let model = dir.path().join("m.safetensors");
    let o = interrupt_after(
        &[
            "siren",
            "train",
            "builtin:cube",
            "--hidden",
            "8",
            "--layers",
            "1",
            "--batch",
            "64",
            "--steps",
            "10000000",
            "--out",
            model.to_str().unwrap(),
        ],
        &|| {
            std::thread::sleep(Duration::from_millis(1500));
            true
        },
    );
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("saved the model after"),
        "{}",
        stderr(&o)
    );
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--method",
        "siren",
        "--model",
        model.to_str().unwrap(),
        "--grid",
        "2",
        "--out",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Divergence is found inside the smoothing pass, at its first iteration, not after all
/// of them.
#[test]
fn divergence_is_reported_at_its_iteration() {
    let start = std::time::Instant::now();
    let o = geolab(&[
        "run",
        "a3",
        "--mesh",
        "builtin:bumpy",
        "--set",
        "lambda=1",
        "--set",
        "mu=-1",
        "--set",
        "iterations=100000",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("diverged at iteration") && e.contains("of 100000"),
        "{e}"
    );
    // Long before 100,000 iterations (about 20 s) would have run.
    assert!(start.elapsed() < Duration::from_secs(10));
}

/// `--out /dev/stdout` behind a shell redirection: the redirected file gets the CSV and
/// is never replaced (`>>` keeps what it held).
#[cfg(unix)]
#[test]
fn dev_stdout_behind_a_redirection_is_written_through() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("log.csv");
    std::fs::write(&log, "kept\n").unwrap();
    let geolab = env!("CARGO_BIN_EXE_geolab");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{geolab}' sdf builtin:cube --grid 2 --out /dev/stdout >> '{}'",
            log.display()
        ))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.starts_with("kept\nx,y,z,sdf"), "{text}");
    assert_eq!(text.lines().count(), 1 + 1 + 8);
    // Through a pipe, too.
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{geolab}' sdf builtin:cube --grid 2 --out /dev/stdout | wc -l"
        ))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "9");
}

/// `run --step` loads the step's mesh unless `--mesh` names one; `text` says which.
#[test]
fn run_step_uses_the_steps_mesh_and_text_names_it() {
    let o = geolab(&["run", "b2", "--step", "5", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["mesh"], "builtin:bumpy");
    assert_eq!(v["metrics"]["inside_vertices"].as_f64(), Some(308.0));
    let o = geolab(&[
        "run",
        "b2",
        "--step",
        "5",
        "--mesh",
        "builtin:cube",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["mesh"], "builtin:cube");
    let o = geolab(&["text", "a2"]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(
        text.contains("(mesh: builtin:bumpy; the lab's figures: armadillo_low_low.obj)"),
        "{text}"
    );
    assert!(!text.contains("mesh=builtin"), "{text}");
    // The figure tags are for the tests, not the reader.
    assert!(text.contains("keeps 50 % of its volume ("), "{text}");
    assert!(!text.contains("<!--") && !text.contains("fig:"), "{text}");
}

/// `geolab collide` as a new user runs it: JSON with the contact, the response and
/// the ledger; a table of every proxy × method; bad scenarios exit 2 with their line.
#[test]
fn collide_prints_the_contact_and_the_ledger() {
    let o = geolab(&[
        "collide",
        "builtin:lab",
        "--method",
        "ca",
        "--respond",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["hit"], true);
    let toi = v["toi"].as_f64().unwrap();
    assert!(toi > 4.0 && toi < 7.0, "{toi}");
    for key in [
        "contact_point",
        "contact_normal",
        "center_of_mass_1",
        "center_of_mass_2",
        "velocity_1",
        "velocity_2",
        "angular_velocity_1",
        "angular_velocity_2",
        "momentum_before",
        "momentum_after",
        "angular_momentum_before",
        "angular_momentum_after",
    ] {
        assert_eq!(v[key].as_array().map(Vec::len), Some(3), "{key}");
    }
    assert!(v["impulse"].as_f64().unwrap() >= 0.0);
    let (e0, e1) = (
        v["energy_before"].as_f64().unwrap(),
        v["energy_after"].as_f64().unwrap(),
    );
    assert!((e0 - e1).abs() <= 1e-12 * e0);
    assert_eq!(v["conservative"], true);
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("table.csv");
    let trace = dir.path().join("trace.csv");
    let o = geolab(&[
        "collide",
        "builtin:edges",
        "--table",
        table.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&table).unwrap();
    assert_eq!(text.lines().count(), 1 + 12, "{text}");
    assert!(text.starts_with("proxy,method,toi,compute_secs"), "{text}");
    assert!(
        std::fs::read_to_string(&trace)
            .unwrap()
            .starts_with("iteration,t,distance,step")
    );
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[[body]]\nmesh = \"builtin:cube\"\nspin = 1\n[[body]]\nmesh = \"builtin:cube\"\n",
    )
    .unwrap();
    fails_with(
        &["collide", bad.to_str().unwrap()],
        &["bad.toml:3:", "spin"],
    );
    fails_with(
        &["collide", "builtin:lab", "--proxy", "cone"],
        &["--proxy cone", "obb"],
    );
    fails_with(&["collide", "builtin:lab", "--dt=-1"], &["--dt -1"]);
    fails_with(
        &["collide", "builtin:lab", "--tolerance", "0"],
        &["--tolerance 0"],
    );
    fails_with(&["collide", "builtin:nowhere"], &["builtin:lab"]);
    fails_with(
        &[
            "collide",
            "builtin:lab",
            "--method",
            "fixed-step",
            "--dt",
            "1e-9",
        ],
        &["dt = 0.000000001 s", "at least"],
    );
}

/// `info --json` gains the mass properties, or null with a note for an open mesh.
#[test]
fn info_reports_mass_properties() {
    let o = geolab(&["info", "builtin:cube", "--json"]);
    assert!(o.status.success());
    let v = json(&o);
    let mp = &v["mass_properties"];
    assert!((mp["volume"].as_f64().unwrap() - 8.0).abs() < 1e-12);
    assert!((mp["inertia"][0][0].as_f64().unwrap() - 16.0 / 3.0).abs() < 1e-12);
    assert_eq!(mp["principal_axes"].as_array().unwrap().len(), 3);
    assert!(mp["point_mass_inertia"][1][1].as_f64().unwrap() > 16.0 / 3.0);
    let dir = tempfile::tempdir().unwrap();
    let open = dir.path().join("open.obj");
    std::fs::write(&open, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let o = geolab(&["info", open.to_str().unwrap(), "--json"]);
    let v = json(&o);
    assert!(v["mass_properties"].is_null());
    assert!(
        v["mass_properties_note"]
            .as_str()
            .unwrap()
            .contains("not closed")
    );
}

/// `siren train` writes a model and its figures; `sdf --method siren` queries it with
/// the exact methods' CSV; a wrong model file and bad settings are clear errors.
#[test]
fn siren_train_then_sdf_with_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("cube.safetensors");
    let model_arg = model.to_str().unwrap();
    let o = geolab(&[
        "siren",
        "train",
        "builtin:cube",
        "--objective",
        "supervised",
        "--hidden",
        "16",
        "--layers",
        "2",
        "--steps",
        "40",
        "--batch",
        "256",
        "--lr",
        "1e-3",
        "--threads",
        "2",
        "--validation-points",
        "500",
        "--out",
        model_arg,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    for key in [
        "steps",
        "train_secs",
        "ms_per_step",
        "mae_near",
        "mae_box",
        "max_error",
        "sign_error_rate",
    ] {
        assert!(j[key].is_number(), "{key}: {j}");
    }
    assert_eq!(j["steps"], 40);
    assert!(
        j["loss"]["loss_distance"].is_number() && j["loss"]["loss_eikonal"].is_number(),
        "{j}"
    );
    let csv = dir.path().join("q.csv");
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--method",
        "siren",
        "--model",
        model_arg,
        "--grid",
        "3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("x,y,z,sdf,closest_x,closest_y,closest_z,feature,index")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 27);
    assert!(rows.iter().all(|r| r.ends_with(",,,,none,")), "{}", rows[0]);
    // The centre of the cube is inside: negative.
    let centre: f64 = rows[13].split(',').nth(3).unwrap().parse().unwrap();
    assert!(centre < 0.0, "{centre}");
    // A query far beyond the training box is refused for what it is (issue 25, class
    // 15: at 1e8 it was blamed on the model's weights); 100 half-sizes out is answered.
    let points = dir.path().join("far.csv");
    for (x, ok) in [("100", true), ("1e8", false)] {
        std::fs::write(&points, format!("x,y,z\n{x},0,0\n")).unwrap();
        let args = [
            "sdf",
            "builtin:cube",
            "--method",
            "siren",
            "--model",
            model_arg,
        ];
        let o = geolab(
            &[
                &args[..],
                &["--points", points.to_str().unwrap(), "--out", "-"],
            ]
            .concat(),
        );
        if ok {
            assert!(o.status.success(), "{}", stderr(&o));
        } else {
            assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
            let err = stderr(&o);
            assert!(
                err.contains("too far from the mesh") && !err.contains("weights"),
                "{err}"
            );
        }
    }
    // Another mesh: a warning, still an answer.
    let o = geolab(&[
        "sdf",
        "builtin:bumpy",
        "--method",
        "siren",
        "--model",
        model_arg,
        "--grid",
        "2",
        "--out",
        "-",
    ]);
    assert!(
        o.status.success() && stderr(&o).contains("trained on builtin:cube"),
        "{}",
        stderr(&o)
    );
    fails_with(
        &[
            "sdf",
            "builtin:cube",
            "--method",
            "siren",
            "--grid",
            "2",
            "--out",
            "-",
        ],
        &["--method siren needs --model"],
    );
    let wrong = dir.path().join("wrong.safetensors");
    std::fs::write(&wrong, "{}").unwrap();
    fails_with(
        &[
            "sdf",
            "builtin:cube",
            "--method",
            "siren",
            "--model",
            wrong.to_str().unwrap(),
            "--grid",
            "2",
            "--out",
            "-",
        ],
        &["wrong.safetensors", "not a geolab SIREN model"],
    );
    fails_with(
        &[
            "siren",
            "train",
            "builtin:cube",
            "--lr",
            "0",
            "--out",
            model_arg,
        ],
        &["learning rate 0", "(0, 1]"],
    );
    fails_with(
        &[
            "siren",
            "train",
            "builtin:cube",
            "--hidden",
            "0",
            "--out",
            model_arg,
        ],
        &["hidden width 0"],
    );
    fails_with(
        &[
            "siren",
            "train",
            "builtin:cube",
            "--objective",
            "magic",
            "--out",
            model_arg,
        ],
        &["unknown objective `magic`"],
    );
    fails_with(
        &[
            "siren",
            "train",
            "builtin:cube",
            "--weights",
            "1,2",
            "--out",
            model_arg,
        ],
        &["has 2 numbers"],
    );
    fails_with(
        &[
            "bench",
            "sdf",
            "builtin:cube",
            "--methods",
            "bvh,siren",
            "--queries",
            "10",
            "--out",
            "-",
        ],
        &["--model"],
    );
    // bench sdf times it beside the exact methods.
    let o = geolab(&[
        "bench",
        "sdf",
        "builtin:cube",
        "--methods",
        "bvh,siren",
        "--signs",
        "pseudonormal",
        "--model",
        model_arg,
        "--queries",
        "2000",
        "--repeats",
        "1",
        "--out",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o)
            .lines()
            .any(|l| l.starts_with("siren,network,2000,1,")),
        "{}",
        stdout(&o)
    );
}

#[test]
fn bench_siren_writes_its_columns() {
    let o = geolab(&[
        "bench",
        "siren",
        "--hidden",
        "16",
        "--layers",
        "1",
        "--batch",
        "128",
        "--steps",
        "2",
        "--threads",
        "1,2",
        "--out",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "threads,hidden,layers,batch,ms_per_step,inference_points_per_sec"
    );
    assert!(
        lines[1].starts_with("1,16,1,128,") && lines[2].starts_with("2,16,1,128,"),
        "{text}"
    );
    fails_with(
        &["bench", "siren", "--threads", "0", "--out", "-"],
        &["--threads `0`"],
    );
}

/// One row of the lab's table: proxy, method, TOI and iterations, as the CSV writes
/// them.
type TableRow = (String, String, String, String);

/// The rows of a `geolab collide --table` CSV.
fn table_rows(csv: &str) -> Vec<TableRow> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (p, m, t, i) = (col("proxy"), col("method"), col("toi"), col("iterations"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[p].into(), f[m].into(), f[t].into(), f[i].into())
        })
        .collect()
}

/// b3's table, run through the lesson on `mesh` with `pairs` set, as the same rows
/// (proxy and method by name, the TOI as the CSV writes it) with the notes.
fn lesson_table(mesh: &str, pairs: &[&str]) -> (Vec<TableRow>, Vec<String>) {
    use geolab::physics::{ProxyKind, ToiMethod};
    let mut pairs = pairs.to_vec();
    pairs.push("table=true");
    let outcome = lesson_outcome("b3", mesh, &pairs);
    let table = outcome.samples.unwrap();
    let rows = table
        .rows
        .iter()
        .map(|r| {
            let toi = if r[2].is_nan() {
                String::new()
            } else {
                r[2].to_string()
            };
            (
                ProxyKind::ALL[r[0] as usize].id().to_owned(),
                ToiMethod::ALL[r[1] as usize].id().to_owned(),
                toi,
                (r[4] as usize).to_string(),
            )
        })
        .collect();
    (rows, outcome.notes)
}

/// `geolab collide --table` and b3's table are one experiment (`physics::lab_table`):
/// the same times of impact and iteration counts, cell by cell, for the same scenario.
#[test]
fn collide_table_and_b3_table_agree() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("table.csv");
    let o = geolab(&[
        "collide",
        "builtin:edges",
        "--table",
        table.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cli = table_rows(&std::fs::read_to_string(&table).unwrap());
    let (lesson, _) = lesson_table("builtin:bumpy", &["scenario=edges"]);
    assert_eq!(cli.len(), 12, "{cli:?}");
    assert_eq!(cli, lesson);
}

/// A body 1 that is not a solid cannot be its own proxy: both front-ends run the
/// other nine cells, leave the mesh proxy's out and say why in the same words.
#[test]
fn a_non_solid_body_1_reads_the_same_in_collide_and_b3() {
    let dir = tempfile::tempdir().unwrap();
    // A tetrahedron missing a face: open, so not a solid.
    let open = dir.path().join("open.obj");
    std::fs::write(
        &open,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n",
    )
    .unwrap();
    let table = dir.path().join("table.csv");
    let o = geolab(&[
        "collide",
        "builtin:lab",
        "--mesh1",
        open.to_str().unwrap(),
        "--proxy",
        "sphere",
        "--table",
        table.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cli = table_rows(&std::fs::read_to_string(&table).unwrap());
    assert_eq!(cli.len(), 9, "{cli:?}");
    assert!(cli.iter().all(|r| r.0 != "mesh"), "{cli:?}");
    let err = stderr(&o);
    let note = err
        .lines()
        .find_map(|l| l.strip_prefix("note: mesh × every method: "))
        .unwrap_or_else(|| panic!("no note on the mesh proxy:\n{err}"));
    assert!(note.contains("cannot be its own proxy"), "{note}");
    let body1 = format!("body1={}", open.display());
    let (lesson, notes) = lesson_table("builtin:bumpy", &[&body1, "proxy=sphere"]);
    assert_eq!(cli, lesson);
    assert!(
        notes
            .iter()
            .any(|n| n == &format!("mesh × every method: {note}")),
        "{notes:?}"
    );
}

/// Runs lesson `id` through the library on `mesh` with `pairs` set.
fn lesson_outcome(id: &str, mesh: &str, pairs: &[&str]) -> geolab::lessons::Outcome {
    use geolab::lessons::{self, Inputs, Progress};
    let lesson = lessons::find(id).unwrap();
    let mut params = lesson.params_for_step(None).unwrap();
    for pair in pairs {
        params.set_pair(id, lesson.params(), pair).unwrap();
    }
    let input = Inputs::new(geolab::mesh::load_mesh(mesh).unwrap(), mesh);
    lesson.run(&input, &params, &Progress::default()).unwrap()
}

/// `geolab bench sdf --points` on b1's plane and b1's timing table are one experiment
/// (`sdf::timing_table`): the same rows in the same order, with the same differences
/// from the reference and the same sign differences, on an open mesh where the sign
/// methods disagree.
#[test]
fn bench_sdf_and_b1s_timing_table_agree() {
    use geolab::sdf::{SdfMethod, Sign};
    let dir = tempfile::tempdir().unwrap();
    let open = dir.path().join("open.obj");
    // A cube without its bottom face (two triangles): open, so the signs disagree.
    std::fs::write(
        &open,
        "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
         f 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n",
    )
    .unwrap();
    let mesh = open.to_str().unwrap();
    let plane = ["resolution=24", "axis=z", "offset=-0.5"];
    // b1's plane samples, as the points of `bench sdf`.
    let samples = lesson_outcome("b1", mesh, &plane).samples.unwrap();
    let mut points = String::from("x,y,z\n");
    for r in &samples.rows {
        points.push_str(&format!("{},{},{}\n", r[0], r[1], r[2]));
    }
    let points_csv = dir.path().join("points.csv");
    std::fs::write(&points_csv, points).unwrap();
    let bench = dir.path().join("bench.csv");
    let o = geolab(&[
        "bench",
        "sdf",
        mesh,
        "--points",
        points_csv.to_str().unwrap(),
        "--methods",
        "brute,kdtree,bvh",
        "--signs",
        "none,parity,vote,pseudonormal,winding,fast-winding",
        "--repeats",
        "1",
        "--out",
        bench.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&bench).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let cli: Vec<(String, String, String, String, String)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let diff: f64 = f[col("max_abs_diff")].parse().unwrap();
            (
                f[col("method")].into(),
                f[col("sign")].into(),
                f[col("queries")].into(),
                diff.to_string(),
                f[col("sign_differences")].into(),
            )
        })
        .collect();
    let mut with_table = plane.to_vec();
    with_table.push("timing=true");
    let table = lesson_outcome("b1", mesh, &with_table).samples.unwrap();
    let c = |name: &str| table.columns.iter().position(|h| *h == name).unwrap();
    let lesson: Vec<_> = table
        .rows
        .iter()
        .map(|r| {
            (
                SdfMethod::ALL[r[c("method")] as usize].id().to_owned(),
                Sign::ALL[r[c("sign")] as usize].id().to_owned(),
                (r[c("queries")] as usize).to_string(),
                r[c("max_abs_diff")].to_string(),
                (r[c("sign_differences")] as usize).to_string(),
            )
        })
        .collect();
    assert_eq!(cli.len(), 18, "{cli:?}");
    assert_eq!(cli, lesson);
    // The open cube makes the table say something: some sign disagrees somewhere.
    assert!(lesson.iter().any(|r| r.4 != "0"), "{lesson:?}");
}

/// `geolab siren train` and b5 are one experiment (`neural::fit`, then
/// `neural::evaluate`): at the same settings and shard count, the same final loss and
/// the same validation errors, to the last bit.
#[test]
fn siren_train_and_b5_agree() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    let o = geolab(&[
        "siren",
        "train",
        "builtin:bumpy",
        "--hidden",
        "16",
        "--layers",
        "1",
        "--steps",
        "20",
        "--batch",
        "128",
        "--lr",
        "1e-4",
        "--seed",
        "3",
        "--threads",
        "2",
        "--validation-points",
        "5000",
        "--json",
        "--out",
        model.to_str().unwrap(),
    ]);
    let cli = json(&o);
    let outcome = lesson_outcome(
        "b5",
        "builtin:bumpy",
        &[
            "objective=siren",
            "hidden=16",
            "layers=1",
            "steps=20",
            "batch=128",
            "lr=1e-4",
            "seed=3",
            "timing=false",
        ],
    );
    let metric = |name: &str| {
        outcome
            .metrics
            .iter()
            .find(|m| m.name == name)
            .and_then(|m| m.value)
            .unwrap_or_else(|| panic!("no metric {name}"))
    };
    assert_eq!(cli["steps"], 20);
    assert_eq!(metric("steps"), 20.0);
    assert_eq!(
        cli["loss"]["loss_total"].as_f64().unwrap(),
        metric("loss_final")
    );
    for name in ["mae_near", "mae_box", "max_error", "eikonal_residual"] {
        assert_eq!(cli[name].as_f64().unwrap(), metric(name), "{name}");
    }
    assert_eq!(
        100.0 * cli["sign_error_rate"].as_f64().unwrap(),
        metric("sign_error_pct")
    );
}

/// A closed stdout (a reader that stops early, `| true`) ends every command quietly
/// with the status a shell shows for a tool that SIGPIPE ended (141), no panic and no
/// message; the same when stderr goes to the same closed pipe (`2>&1`), and for a
/// writer to `--out -`.
#[test]
fn a_closed_stdout_ends_every_command_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    let commands: Vec<Vec<String>> = [
        "text a1",
        "list",
        "info builtin:cube",
        "info builtin:cube --json",
        "meshes",
        "collide builtin:edges",
        "collide builtin:edges --json",
        "run a1 --mesh builtin:cube",
        "sdf builtin:cube --plane y=0 --resolution 8 --out -",
        "bench sdf builtin:cube --methods bvh --queries 1000 --out -",
    ]
    .iter()
    .map(|c| c.split(' ').map(str::to_owned).collect())
    .chain([TINY_SIREN
        .iter()
        .map(|a| (*a).to_owned())
        .chain([
            "--json".into(),
            "--out".into(),
            model.to_string_lossy().into_owned(),
        ])
        .collect()])
    .collect();
    for args in &commands {
        for both in [false, true] {
            let (reader, writer) = std::io::pipe().unwrap();
            drop(reader);
            let mut command = Command::new(env!("CARGO_BIN_EXE_geolab"));
            command.args(args).stdout(writer.try_clone().unwrap());
            if both {
                command.stderr(writer);
            } else {
                command.stderr(std::process::Stdio::piped());
            }
            let out = command.output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(141),
                "{args:?} (stderr closed too: {both}): {stderr}"
            );
            // (bench sdf shows its rows on stderr as they come: that is its progress.)
            assert!(
                !stderr.contains("panicked") && !stderr.contains("error"),
                "{args:?}: {stderr}"
            );
        }
    }
}

/// An inside-out body 2 is refused by `sdf` and `fixed-step`, naming body 2 (exit 2),
/// while `ca` runs.
#[test]
fn collide_refuses_an_inside_out_body_2_for_the_methods_that_need_its_inside() {
    let dir = tempfile::tempdir().unwrap();
    let cube = geolab::mesh::procedural::builtin("cube").unwrap();
    let mut text = String::new();
    for p in cube.positions() {
        text.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
    }
    for f in cube.faces() {
        text.push_str(&format!("f {} {} {}\n", f[0] + 1, f[2] + 1, f[1] + 1));
    }
    let path = dir.path().join("inside_out.obj");
    std::fs::write(&path, text).unwrap();
    let mesh2 = path.to_string_lossy().into_owned();
    for method in ["sdf", "fixed-step"] {
        let out = geolab(&[
            "collide",
            "builtin:edges",
            "--mesh2",
            &mesh2,
            "--method",
            method,
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{method}: {stderr}");
        assert!(
            stderr.contains("body 2") && stderr.contains("inside out"),
            "{stderr}"
        );
    }
    let out = geolab(&[
        "collide",
        "builtin:edges",
        "--mesh2",
        &mesh2,
        "--method",
        "ca",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A sweep that cannot start, or finishes no row, leaves the file it was given as it
/// was.
#[test]
fn a_sweep_that_finishes_no_row_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    std::fs::write(&out, "keep\n").unwrap();
    let point = dir.path().join("single_point.obj");
    std::fs::write(&point, "v 0 0 0\n").unwrap();
    let o = geolab(&[
        "sweep",
        "a1",
        "--mesh",
        &point.to_string_lossy(),
        "--vary",
        "anchors=1,2",
        "--out",
        &out.to_string_lossy(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep\n");
}

/// A binary output never goes to standard output: `siren train --out -` is refused
/// before training (it wrote the model's bytes and then `--json`'s object there).
#[test]
fn a_model_is_never_written_to_standard_output() {
    let o = geolab(&[&TINY_SIREN[..], &["--json", "--out", "-"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert!(stderr(&o).contains("binary"), "{}", stderr(&o));
}

/// A model whose weights are finite but overflow to NaN outputs is refused by
/// `bench sdf` before it is timed (it scored error 0), as `sdf --method siren`
/// refuses it.
#[test]
fn a_model_that_outputs_nan_is_refused_by_sdf_and_bench() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.safetensors");
    let m = model.to_string_lossy().into_owned();
    let o = geolab(&[&TINY_SIREN[..], &["--out", &m]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    // Every weight of every tensor set to f32::MAX: the first layer's products
    // overflow to ±inf, the sines to NaN.
    let bytes = std::fs::read(&model).unwrap();
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut edited = bytes.clone();
    for chunk in edited[8 + header_len..].chunks_exact_mut(4) {
        chunk.copy_from_slice(&f32::MAX.to_le_bytes());
    }
    std::fs::write(&model, edited).unwrap();
    let csv = dir.path().join("out.csv").to_string_lossy().into_owned();
    for args in [
        vec![
            "sdf",
            "builtin:icosphere:1",
            "--method",
            "siren",
            "--model",
            &m,
            "--plane",
            "y=0",
            "--resolution",
            "4",
            "--out",
            &csv,
        ],
        vec![
            "bench",
            "sdf",
            "builtin:icosphere:1",
            "--methods",
            "bvh,siren",
            "--model",
            &m,
            "--queries",
            "100",
            "--out",
            &csv,
        ],
    ] {
        let o = geolab(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("not finite"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(!Path::new(&csv).exists(), "{args:?} wrote {csv}");
    }
}

/// Output names: one at the file systems' 255-byte limit is written (its temporary
/// name is cut to fit), one over it is refused before any work, naming the limit.
#[test]
fn long_output_names_are_written_or_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let name = format!("{}.csv", "n".repeat(251));
    assert_eq!(name.len(), 255);
    let out = dir.path().join(&name);
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--plane",
        "y=0",
        "--resolution",
        "4",
        "--out",
        &out.to_string_lossy(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.is_file());
    let too_long = dir.path().join(format!("{}.csv", "n".repeat(252)));
    for args in [
        vec![
            "sdf",
            "builtin:cube",
            "--plane",
            "y=0",
            "--resolution",
            "4",
            "--out",
        ],
        [&TINY_SIREN[..], &["--out"]].concat(),
    ] {
        let mut args: Vec<String> = args.iter().map(|s| (*s).to_owned()).collect();
        args.push(too_long.to_string_lossy().into_owned());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = geolab(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("255"), "{}", stderr(&o));
        // Refused before the work: siren train did not train.
        assert!(!stderr(&o).contains("final loss"), "{}", stderr(&o));
    }
    // No temporary file is left.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

/// A scenario with lone-CR line ends reads as lines at every padding (a CR that was
/// the last byte of a read was refused, at a wrong line, for 5 paddings of 41): a
/// wrong key on line 4 is reported at line 4, whatever comes before it.
#[test]
fn lone_cr_line_ends_are_lines_at_every_read_boundary() {
    let dir = tempfile::tempdir().unwrap();
    for pad in 0..41 {
        let text = format!(
            "# {}\rmotion = \"rigid\"\rhorizon = 3.0\rcolour = 3\r[[body]]\rmesh = \"builtin:cube\"\r[[body]]\rmesh = \"builtin:cube\"\r",
            "x".repeat(pad)
        );
        let path = dir.path().join(format!("s{pad}.toml"));
        std::fs::write(&path, text).unwrap();
        let o = geolab(&["collide", &path.to_string_lossy()]);
        assert_eq!(o.status.code(), Some(2), "pad {pad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("s{pad}.toml:4:")) && stderr(&o).contains("colour"),
            "pad {pad}: {}",
            stderr(&o)
        );
    }
}

/// A body scaled so small that its volume underflows is said to be that, not inside
/// out (it was "signed volume 0 … inside out").
#[test]
fn a_volume_that_underflows_is_not_called_inside_out() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiny.toml");
    std::fs::write(
        &path,
        "motion = \"rigid\"\n[[body]]\nmesh = \"builtin:cube\"\nscale = 1e-300\nposition = [-3, 0, 0]\nvelocity = [1, 0, 0]\n[[body]]\nmesh = \"builtin:cube\"\n",
    )
    .unwrap();
    let o = geolab(&["collide", &path.to_string_lossy()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("underflows") && !stderr(&o).contains("inside out"),
        "{}",
        stderr(&o)
    );
}

/// A model file read from a device reads at most the limit and a byte, then is
/// refused (it read until memory ran out: a device's size is 0).
#[test]
fn a_model_from_an_endless_device_is_refused_at_the_limit() {
    if !Path::new("/dev/zero").exists() {
        eprintln!("SKIPPED: no /dev/zero");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let o = geolab(&[
        "sdf",
        "builtin:cube",
        "--method",
        "siren",
        "--model",
        "/dev/zero",
        "--plane",
        "y=0",
        "--resolution",
        "4",
        "--out",
        &out.to_string_lossy(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("more than"), "{}", stderr(&o));
    assert!(!out.exists());
}

/// Every output of `run --out` is checked before the first is written: a folder in
/// the way of one fails the run with nothing written (it wrote run.json and six
/// series, then failed).
#[test]
fn run_out_checks_every_file_before_writing_any() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    std::fs::create_dir_all(out.join("samples.csv")).unwrap();
    let o = geolab(&[
        "run",
        "a2",
        "--mesh",
        "builtin:icosphere:1",
        "--out",
        &out.to_string_lossy(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("samples.csv"), "{}", stderr(&o));
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["samples.csv"], "written before the error: {left:?}");
}

/// A points file that opens a quote and goes on in short lines is refused at once
/// (one record grew until memory ran out), and a long bad value is not echoed whole.
#[test]
fn quoted_fields_cannot_grow_a_record_and_long_values_are_cut_in_messages() {
    let dir = tempfile::tempdir().unwrap();
    let quoted = dir.path().join("quoted.csv");
    let mut text = String::from("x,y,z\n\"1");
    text.push_str(&"2\n".repeat(2_000_000));
    std::fs::write(&quoted, text).unwrap();
    let long = dir.path().join("long.csv");
    std::fs::write(&long, format!("x,y,z\n{},0,0\n", "9".repeat(500_000) + "x")).unwrap();
    let out = dir.path().join("o.csv");
    for input in [&quoted, &long] {
        let o = geolab(&[
            "sdf",
            "builtin:cube",
            "--points",
            &input.to_string_lossy(),
            "--out",
            &out.to_string_lossy(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}",
            &stderr(&o)[..stderr(&o).len().min(500)]
        );
        assert!(
            stderr(&o).len() < 1000,
            "{} bytes of message",
            stderr(&o).len()
        );
        assert!(
            stderr(&o).contains(":2:") || stderr(&o).contains("line 2"),
            "{}",
            stderr(&o)
        );
    }
}

/// A tolerance finer than the scene's coordinates resolve is refused before the search
/// (1e-16 ran for a minute on the lab's scene; 1e-300 ended at the iteration limit
/// with "no contact"), naming the finest one that works; 1e-12 runs.
#[test]
fn tolerances_below_the_scenes_resolution_are_refused() {
    for t in ["1e-16", "1e-300"] {
        let o = geolab(&["collide", "builtin:lab", "--tolerance", t]);
        assert_eq!(o.status.code(), Some(2), "{t}: {}", stderr(&o));
        assert!(stderr(&o).contains("resolve"), "{}", stderr(&o));
    }
    let o = geolab(&["collide", "builtin:lab", "--tolerance", "1e-12"]);
    assert!(o.status.success(), "{}", stderr(&o));
}
