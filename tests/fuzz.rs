//! A seeded mutation harness for hostile input: mutated OBJ files (from geolab's own
//! meshes), query CSVs and parameter strings go to the library's readers and entry
//! points and, a few of them, to the real binary. For every input: no panic, no hang,
//! and either an error or finite results. Deterministic (a fixed seed per case), a few
//! seconds in all; a failing case prints its seed and the input that broke.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use geolab::lessons::{self, Params};
use geolab::math::{DVec3, UnitRandom};
use geolab::mesh::{health_report, parse_obj};
use geolab::sdf::{SdfMethod, Sign, read_points_csv, signed_distance};

/// Byte-level and token-level mutations, drawn from `random`.
fn mutate(seed: &[u8], random: &mut UnitRandom) -> Vec<u8> {
    const EXTREMES: [&str; 15] = [
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "-0",
        "1e-320",
        "99999999999999999999",
        "1e101",
        "0x10",
        "",
        "-",
        "1e150",
        "1e20",
        "1.0000001e20",
        "1e78",
    ];
    const BYTES: [u8; 12] = [
        0, b'\r', b'\n', b' ', b'-', b'e', b'9', b'/', b'#', 0xFF, b'f', b'v',
    ];
    let mut out = seed.to_vec();
    let mut pick = |n: usize| ((random.next_f64() * n as f64) as usize).min(n.saturating_sub(1));
    for _ in 0..1 + pick(4) {
        if out.is_empty() {
            out.push(b'v');
        }
        let at = pick(out.len());
        match pick(7) {
            0 => out[at] = BYTES[pick(BYTES.len())],
            1 => out.insert(at, BYTES[pick(BYTES.len())]),
            2 => {
                let end = (at + pick(64)).min(out.len());
                out.drain(at..end);
            }
            3 => {
                // Replace the number that starts at or after `at` with an extreme.
                let start = (at..out.len())
                    .find(|&i| out[i].is_ascii_digit())
                    .unwrap_or(at);
                let end = (start..out.len())
                    .find(|&i| !(out[i].is_ascii_digit() || out[i] == b'.'))
                    .unwrap_or(out.len());
                let e = EXTREMES[pick(EXTREMES.len())].as_bytes();
                out.splice(start..end, e.iter().copied());
            }
            4 => {
                // Duplicate a line.
                let start = out[..at]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |i| i + 1);
                let end = out[at..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(out.len(), |i| at + i + 1);
                let line = out[start..end].to_vec();
                out.splice(end..end, line);
            }
            5 => out.truncate(at),
            _ => {
                // Swap two bytes.
                let other = pick(out.len());
                out.swap(at, other);
            }
        }
    }
    out
}

/// Runs `check` on `input`, and on a panic reports the seed and the input.
fn guarded<T>(case: &str, seed: u64, input: &[u8], check: impl FnOnce() -> T) -> T {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(check)) {
        Ok(value) => value,
        Err(panic) => {
            let shown: String =
                String::from_utf8_lossy(&input[..input.len().min(400)]).into_owned();
            panic!("{case} seed {seed} panicked on input:\n{shown}\n---\n{panic:?}");
        }
    }
}

fn shipped_meshes() -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    let mut seeds: Vec<Vec<u8>> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .map(|p| std::fs::read(p).unwrap())
        // Small seeds mutate into more distinct cases per second.
        .filter(|b| b.len() < 200_000)
        .collect();
    seeds.sort();
    seeds
        .push(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n".to_vec());
    seeds.push(b"v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3 -1\r\n".to_vec());
    seeds
}

/// Mutated OBJ text through the reader, the health report and the SDF engine.
#[test]
fn mutated_meshes_give_an_error_or_finite_answers() {
    let seeds = shipped_meshes();
    // A fixed number of cases: the same cases on every machine.
    let (mut parsed, mut refused, mut cases) = (0, 0, 0u64);
    let queries = [DVec3::ZERO, DVec3::new(0.3, -2.0, 0.7), DVec3::splat(5.0)];
    while cases < 1500 {
        let seed = cases;
        cases += 1;
        let mut random = UnitRandom::new(0xF022 + seed);
        let base = &seeds[(seed as usize) % seeds.len()];
        let input = mutate(base, &mut random);
        let ok = guarded("obj", seed, &input, || {
            let Ok(mesh) = parse_obj(&input, Path::new("fuzz.obj")) else {
                return false;
            };
            {
                let report = health_report(&mesh);
                assert!(report.volume.is_finite(), "volume {}", report.volume);
                assert!(report.area.is_finite(), "area {}", report.area);
                let (bvh, _) = signed_distance(&mesh, &queries, SdfMethod::Bvh, Sign::Pseudonormal);
                let (brute, _) =
                    signed_distance(&mesh, &queries, SdfMethod::BruteForce, Sign::None);
                for (a, b) in bvh.iter().zip(&brute) {
                    assert!(
                        a.sdf.is_finite() && b.sdf.is_finite(),
                        "{} {}",
                        a.sdf,
                        b.sdf
                    );
                    assert_eq!(a.sdf.abs().to_bits(), b.sdf.to_bits());
                }
            }
            true
        });
        if ok {
            parsed += 1;
        } else {
            refused += 1;
        }
    }
    eprintln!("fuzz obj: {cases} cases, {parsed} parsed, {refused} refused");
    // The mutations must hit both sides, or the harness tests little.
    assert!(
        parsed > 10 && refused > 10,
        "{parsed} parsed, {refused} refused"
    );
}

/// Mutated query CSVs: an error, or finite points within range.
#[test]
fn mutated_query_files_give_an_error_or_finite_points() {
    let dir = tempfile::tempdir().unwrap();
    let seed_csv = b"x,y,z\n0,0,0\n1.5,-2,3e2\n0.25,0.5,0.75\n".to_vec();
    let (mut read, mut refused) = (0, 0);
    for seed in 0..300u64 {
        let mut random = UnitRandom::new(0xC5F + seed);
        let input = mutate(&seed_csv, &mut random);
        let path = dir.path().join(format!("q{seed}.csv"));
        std::fs::write(&path, &input).unwrap();
        let mut ok = false;
        guarded("csv", seed, &input, || {
            if let Ok(points) = read_points_csv(&path) {
                assert!(!points.is_empty());
                assert!(
                    points
                        .iter()
                        .all(|p| p.is_finite() && p.abs().max_element() <= 1e150)
                );
                ok = true;
            }
        });
        if ok {
            read += 1;
        } else {
            refused += 1;
        }
    }
    eprintln!("fuzz csv: 300 cases, {read} read, {refused} refused");
    assert!(read > 10 && refused > 10, "{read} read, {refused} refused");
}

/// Random KEY=VALUE text for every lesson: a clear error or a valid parameter set.
#[test]
fn mutated_parameters_give_an_error_or_a_valid_value() {
    let mut random = UnitRandom::new(0x9A7);
    let mut checked = 0;
    for lesson in lessons::all() {
        for spec in lesson.params() {
            for seed in 0..40u64 {
                let good = format!("{}={}", spec.id, spec.default_value());
                let input = mutate(good.as_bytes(), &mut random);
                let text = String::from_utf8_lossy(&input).into_owned();
                guarded("param", seed, &input, || {
                    let mut params = Params::defaults(lesson.params());
                    match params.set_pair(lesson.id(), lesson.params(), &text) {
                        Ok(()) => {
                            for s in lesson.params() {
                                s.validate(params.get(s.id).unwrap()).unwrap();
                            }
                        }
                        Err(e) => assert!(!e.to_string().is_empty()),
                    }
                });
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
}

/// Runs `geolab sdf ARGS --out OUT` for fuzz case `seed` and checks its answer: no
/// hang, status 0 with finite distances in `out`, or status 2 with a message and no
/// output; never a panic. Returns the status.
fn sdf_through_the_binary(seed: u64, args: &[&std::ffi::OsStr], out: &Path) -> i32 {
    let start = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_geolab"))
        .arg("sdf")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "seed {seed} hung"
    );
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    match o.status.code() {
        Some(0) => {
            let csv = std::fs::read_to_string(out).unwrap();
            for line in csv.lines().skip(1) {
                let sdf: f64 = line.split(',').nth(3).unwrap().parse().unwrap();
                assert!(sdf.is_finite(), "seed {seed}: {line}");
            }
            0
        }
        Some(2) => {
            assert!(err.starts_with("error: "), "seed {seed}: {err}");
            assert!(!out.exists(), "seed {seed}: an output after an error");
            2
        }
        other => panic!("seed {seed}: status {other:?}: {err}"),
    }
}

/// A few mutated meshes through the real binary: status 0 with finite CSV values, or
/// status 2 with a message; never a panic (101) and never a hang.
#[test]
fn mutated_meshes_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let seeds = shipped_meshes();
    let (mut zero, mut two) = (0, 0);
    for seed in 0..24u64 {
        let mut random = UnitRandom::new(0xB1 + seed);
        let base = &seeds[seeds.len() - 1 - (seed as usize % 2)];
        let input = mutate(base, &mut random);
        let mesh = dir.path().join(format!("m{seed}.obj"));
        std::fs::write(&mesh, &input).unwrap();
        let out = dir.path().join(format!("o{seed}.csv"));
        let rest = ["--grid", "3", "--sign", "winding"].map(std::ffi::OsStr::new);
        let args = [&[mesh.as_os_str()][..], &rest].concat();
        match sdf_through_the_binary(seed, &args, &out) {
            0 => zero += 1,
            _ => two += 1,
        }
    }
    assert!(zero > 0 && two > 0, "{zero} succeeded, {two} refused");
}

/// A scenario to mutate: every key, vectors of three, two small built-in bodies that
/// meet within the horizon.
const SCENARIO: &str = "motion = \"rigid\"
horizon = 4.0
tolerance = 0.001
dt = 0.01
restitution = 0.5
contact_duration = 0.001

[[body]]
mesh = \"builtin:icosphere:1\"
scale = 1.0
position = [-3.0, 0.0, 0.0]
orientation_deg = [0.0, 10.0, 0.0]
velocity = [1.5, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 2.0]
density = 1.0

[[body]]
mesh = \"builtin:cube\"
scale = 0.5
position = [1.0, 0.0, 0.0]
orientation_deg = [0.0, 0.0, 0.0]
velocity = [0.0, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 0.0]
density = 2.0
";

/// `text` with one to three of its numbers replaced by values that are well-formed
/// but odd (zero, negative, tiny, huge, past a limit).
fn odd_values(text: &str, random: &mut UnitRandom) -> String {
    const ODD: [&str; 14] = [
        "0", "-1", "2.5", "1e-3", "10", "1e6", "-7e3", "0.1", "1e12", "1e13", "-0.0", "3", "1e-9",
        "400",
    ];
    let mut pick = |n: usize| ((random.next_f64() * n as f64) as usize).min(n - 1);
    let mut out = text.to_owned();
    for _ in 0..1 + pick(3) {
        let numbers: Vec<(usize, usize)> = {
            let b = out.as_bytes();
            let mut spans = Vec::new();
            let mut i = 0;
            while i < b.len() {
                let starts = (b[i].is_ascii_digit() || b[i] == b'-')
                    && (i == 0 || matches!(b[i - 1], b' ' | b'[' | b','));
                if starts {
                    let end = (i + 1..b.len())
                        .find(|&j| !(b[j].is_ascii_digit() || matches!(b[j], b'.' | b'e' | b'-')))
                        .unwrap_or(b.len());
                    spans.push((i, end));
                    i = end;
                } else {
                    i += 1;
                }
            }
            spans
        };
        let (start, end) = numbers[pick(numbers.len())];
        out.replace_range(start..end, ODD[pick(ODD.len())]);
    }
    out
}

/// Mutated scenario files through the parser, the bodies and every method's search
/// (iterations capped, so that a hostile horizon cannot hang the harness): an error,
/// or a contact time within the horizon.
#[test]
fn mutated_scenarios_give_an_error_or_a_contact_within_the_horizon() {
    use geolab::physics::{
        ProxyKind, Scenario, ToiMethod, ToiSettings, default_settings, timed_time_of_impact,
    };
    let (mut ran, mut refused) = (0, 0);
    for seed in 0..160u64 {
        let mut random = UnitRandom::new(0x5CE7 + seed);
        // Half syntactic damage, half odd values in a well-formed file (which reach
        // the bodies and the searches).
        let input = if seed % 2 == 0 {
            mutate(SCENARIO.as_bytes(), &mut random)
        } else {
            odd_values(SCENARIO, &mut random).into_bytes()
        };
        let text = String::from_utf8_lossy(&input).into_owned();
        let ok = guarded("scenario", seed, &input, || {
            let Ok(scenario) = Scenario::parse(&text, "fuzz.toml", Path::new(".")) else {
                return false;
            };
            let Ok(bodies) = scenario.build([None, None]) else {
                return false;
            };
            for method in ToiMethod::ALL {
                let settings = ToiSettings {
                    max_iterations: 3000,
                    max_secs: Some(2.0),
                    ..default_settings(&scenario, &bodies, method)
                };
                if let Ok(t) = timed_time_of_impact(&bodies, ProxyKind::Mesh, &settings, &|_| false)
                    && let Some(toi) = t.impact.toi
                {
                    assert!(
                        toi.is_finite() && (0.0..=settings.horizon).contains(&toi),
                        "{method:?}: toi {toi} beyond the horizon {}",
                        settings.horizon
                    );
                    let p = t.impact.contact_point.unwrap();
                    assert!(p.is_finite(), "{method:?}: contact point {p}");
                }
            }
            true
        });
        if ok {
            ran += 1;
        } else {
            refused += 1;
        }
    }
    eprintln!("fuzz scenario: 160 cases, {ran} ran, {refused} refused");
    assert!(ran > 10 && refused > 10, "{ran} ran, {refused} refused");
}

/// A tiny SIREN's file (8 wide, one hidden layer, untrained) to mutate.
fn tiny_model_file(dir: &Path) -> Vec<u8> {
    use geolab::neural::{Architecture, ModelInfo, Normalization, Siren, save};
    let cube = geolab::mesh::procedural::cube();
    let architecture = Architecture {
        hidden: 8,
        layers: 1,
        omega0: geolab::neural::OMEGA0,
    };
    let model = Siren::new_f32(architecture, Normalization::of_mesh(&cube), 1).unwrap();
    let info = ModelInfo {
        mesh_hash: Some(cube.content_hash_hex()),
        mesh_name: "builtin:cube".into(),
        training: vec![("steps".into(), "0".into())],
        geolab_version: String::new(),
    };
    let path = dir.join("seed.safetensors");
    save(&model, &info, &path).unwrap();
    std::fs::read(path).unwrap()
}

/// Mutated model files through the loader and the network, and a few through `geolab
/// sdf --method siren`: an error, or distances (finite ones from the binary, which
/// refuses a model that outputs NaN).
#[test]
fn mutated_model_files_give_an_error_or_a_network() {
    let dir = tempfile::tempdir().unwrap();
    let seed_file = tiny_model_file(dir.path());
    let queries = [DVec3::ZERO, DVec3::new(0.5, -0.25, 0.75)];
    let (mut loaded, mut refused) = (0, 0);
    for seed in 0..200u64 {
        let mut random = UnitRandom::new(0x5AFE + seed);
        // Half anywhere (mostly the header: a broken file), half in the weights only
        // (a file that loads, with odd weights: NaN, inf, huge).
        let input = if seed % 2 == 0 {
            mutate(&seed_file, &mut random)
        } else {
            let header = 8 + u64::from_le_bytes(seed_file[..8].try_into().unwrap()) as usize;
            let mut bytes = seed_file.clone();
            for _ in 0..1 + (random.next_f64() * 6.0) as usize {
                let last = bytes.len() - 1;
                let at = header + (random.next_f64() * (bytes.len() - header) as f64) as usize;
                bytes[at.min(last)] = (random.next_f64() * 256.0) as u8;
            }
            bytes
        };
        let path = dir.path().join(format!("m{seed}.safetensors"));
        std::fs::write(&path, &input).unwrap();
        let ok = guarded("model", seed, &input[..input.len().min(400)], || {
            match geolab::neural::load(&path) {
                Ok((model, _)) => {
                    // A weight mutated to NaN may give NaN; an error is fine too.
                    let _ = model.try_distances(&queries);
                    true
                }
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    false
                }
            }
        });
        if ok {
            loaded += 1;
        } else {
            refused += 1;
        }
        if seed < 16 {
            let out = dir.path().join(format!("o{seed}.csv"));
            let args = [
                "builtin:cube",
                "--method",
                "siren",
                "--grid",
                "2",
                "--model",
            ]
            .map(std::ffi::OsStr::new);
            sdf_through_the_binary(seed, &[&args[..], &[path.as_os_str()]].concat(), &out);
        }
    }
    eprintln!("fuzz model: 200 cases, {loaded} loaded, {refused} refused");
    assert!(
        loaded > 10 && refused > 10,
        "{loaded} loaded, {refused} refused"
    );
}
