//! geolab's conservative advancement against parry3d-f64's `cast_shapes_nonlinear` on
//! the same rigid motions (parry's `NonlinearRigidMotion` is geolab's `rigid` model:
//! a constant world angular velocity about the centre of mass). Each parry cast runs
//! in a child process capped at 10 s, since parry can take far longer on larger
//! meshes (see `../shared/RECIPES.md`). Run with `cargo bench --bench parry_peer`;
//! it prints one line per case: both times of impact and both times.

// As the `geolab` binary does, so that the figures are the binary's (the library
// leaves the allocator to the binary).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use geolab::math::DVec3;
use geolab::physics::{Body, MotionModel, ProxyKind, Query, Scenario, ToiMethod, default_settings};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{NonlinearRigidMotion, cast_shapes_nonlinear};
use parry3d_f64::shape::TriMesh as ParryMesh;

/// A case: a scenario, the meshes substituted for its bodies, and what it is.
type Case = (&'static str, Option<String>, Option<String>, String);

/// The cases (the same list in the parent and in each child): small built-in pairs,
/// the lab's scenario, and the lab's scenario with its armadillo when
/// `../shared/meshes` has it.
fn cases() -> Vec<Case> {
    let text = |s: &str| Some(s.to_owned());
    let mut out: Vec<Case> = vec![
        (
            "builtin:edges",
            None,
            None,
            "two 48-face cubes, edge against edge".into(),
        ),
        (
            "builtin:lab",
            text("builtin:icosphere:1"),
            text("builtin:cube"),
            "80 × 48 faces, both turning".into(),
        ),
        (
            "builtin:lab",
            text("builtin:icosphere:3"),
            text("builtin:torus"),
            "1,280 faces × the torus, both turning".into(),
        ),
        (
            "builtin:lab",
            None,
            None,
            "the skittle (12,288 faces) × builtin:bumpy (5,120), both turning".into(),
        ),
    ];
    let lab = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/meshes/armadillo_low_low.obj");
    if lab.is_file() {
        out.push((
            "builtin:lab",
            None,
            Some(lab.to_string_lossy().into_owned()),
            "the skittle × armadillo_low_low (4,000 faces), both turning".into(),
        ));
    }
    out
}

const CAP: Duration = Duration::from_secs(10);

fn bodies(case: usize) -> Option<(Scenario, [Body; 2])> {
    let (scene, m1, m2, _) = cases().into_iter().nth(case)?;
    let mut scenario = Scenario::load(scene).ok()?;
    scenario.motion = MotionModel::Rigid;
    let bodies = scenario.build([m1.as_deref(), m2.as_deref()]).ok()?;
    Some((scenario, bodies))
}

fn parry_mesh(body: &Body) -> Option<ParryMesh> {
    let vertices = body
        .mesh
        .positions()
        .iter()
        .map(|p| Vector::new(p.x, p.y, p.z))
        .collect();
    ParryMesh::new(vertices, body.mesh.faces().to_vec()).ok()
}

fn parry_motion(body: &Body) -> NonlinearRigidMotion {
    let m = &body.motion;
    let q = geolab::math::DQuat::from_mat3(&m.orientation);
    let v = |x: DVec3| Vector::new(x.x, x.y, x.z);
    NonlinearRigidMotion {
        start: Pose::from_parts(v(m.position), Rotation::from_xyzw(q.x, q.y, q.z, q.w)),
        local_center: v(m.center_of_mass),
        linvel: v(m.velocity),
        angvel: v(m.angular_velocity),
    }
}

/// The child: one parry cast, printed as `toi seconds status`.
fn child(case: usize) {
    let Some((scenario, b)) = bodies(case) else {
        println!("error building the case");
        return;
    };
    let settings = default_settings(&scenario, &b, ToiMethod::Ca);
    let (Some(s1), Some(s2)) = (parry_mesh(&b[0]), parry_mesh(&b[1])) else {
        println!("error building parry meshes");
        return;
    };
    let start = Instant::now();
    let hit = cast_shapes_nonlinear(
        &parry_motion(&b[0]),
        &s1,
        &parry_motion(&b[1]),
        &s2,
        0.0,
        settings.horizon,
        true,
    );
    let secs = start.elapsed().as_secs_f64();
    match hit {
        Ok(Some(h)) => println!("{} {secs} {:?}", h.time_of_impact, h.status),
        Ok(None) => println!("none {secs} -"),
        Err(e) => println!("unsupported {secs} {e:?}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--parry-case") {
        if let Some(case) = args.get(i + 1).and_then(|c| c.parse().ok()) {
            child(case);
        }
        return;
    }
    println!("case | geolab ca toi | geolab ms | parry toi | parry ms | parry status");
    for (case, (_, _, _, what)) in cases().iter().enumerate() {
        let Some((scenario, b)) = bodies(case) else {
            println!("{what}: could not build");
            continue;
        };
        let Ok(query) = Query::new(&b[0], &b[1], ProxyKind::Mesh) else {
            continue;
        };
        let settings = default_settings(&scenario, &b, ToiMethod::Ca);
        let runs = 5;
        let start = Instant::now();
        let mut toi = None;
        for _ in 0..runs {
            toi = query.time_of_impact(&settings).ok().and_then(|h| h.toi);
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / f64::from(runs);
        let parry = run_child(case);
        println!(
            "{what} | {} | {ms:.3} | {parry}",
            toi.map_or("none".into(), |t| format!("{t:.6}"))
        );
    }
}

/// Runs the parry cast of `case` in a child process, killed after [`CAP`].
fn run_child(case: usize) -> String {
    let Ok(exe) = std::env::current_exe() else {
        return "no executable".into();
    };
    let Ok(mut child) = Command::new(exe)
        .args(["--parry-case", &case.to_string()])
        .stdout(Stdio::piped())
        .spawn()
    else {
        return "could not start".into();
    };
    let start = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if start.elapsed() > CAP => {
                let _ = child.kill();
                let _ = child.wait();
                return format!("no answer within {} s | - | killed", CAP.as_secs());
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return format!("wait failed: {e}"),
        }
    }
    let mut out = String::new();
    if let Some(mut stdout) = child.stdout.take() {
        use std::io::Read;
        let _ = stdout.read_to_string(&mut out);
    }
    let parts: Vec<&str> = out.split_whitespace().collect();
    match parts.as_slice() {
        [toi, secs, status] => {
            let ms = secs.parse::<f64>().map_or(f64::NAN, |s| s * 1e3);
            let toi = toi
                .parse::<f64>()
                .map_or((*toi).to_owned(), |t| format!("{t:.6}"));
            format!("{toi} | {ms:.3} | {status}")
        }
        _ => format!("unexpected output: {}", out.trim()),
    }
}
