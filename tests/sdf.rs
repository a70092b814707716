//! The signed distance engine against brute force on every closed shared mesh, sign
//! methods against each other, winding numbers on meshes with holes, and `geolab sdf`.

mod common;

use geolab::math::DVec3;
use geolab::mesh::{TriMesh, health_report, read_obj};
use geolab::sdf::{SdfMethod, Sign, Signer, signed_distance};
use geolab::spatial::Bvh;

/// Deterministic points in the box grown by 10 %.
fn box_points(mesh: &TriMesh, n: usize, seed: u64) -> Vec<DVec3> {
    geolab::sdf::box_queries(&mesh.bounding_box(), n, seed)
}

#[test]
fn exact_methods_agree_with_brute_force_on_every_closed_shared_mesh() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mut checked = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "obj") || path.metadata().unwrap().len() > 4_000_000
        {
            continue; // armadillo_loop2 and the big dragon: covered by the benches
        }
        let mesh = read_obj(&path).unwrap();
        if !health_report(&mesh).is_closed {
            continue;
        }
        // Fewer queries on the 467k-face mesh: brute force is O(F) per query.
        let n = if mesh.face_count() > 200_000 { 12 } else { 60 };
        let q = box_points(&mesh, n, 3);
        let diag = mesh.bounding_box().diagonal();
        // Unsigned: the same minimum over the same triangles, to the bit.
        let (brute_u, _) = signed_distance(&mesh, &q, SdfMethod::BruteForce, Sign::None);
        let (bvh_u, _) = signed_distance(&mesh, &q, SdfMethod::Bvh, Sign::None);
        for (a, b) in brute_u.iter().zip(&bvh_u) {
            assert_eq!(a.sdf.to_bits(), b.sdf.to_bits(), "{}", path.display());
        }
        let (brute, _) = signed_distance(&mesh, &q, SdfMethod::BruteForce, Sign::WindingNumber);
        let (bvh, _) = signed_distance(&mesh, &q, SdfMethod::Bvh, Sign::Pseudonormal);
        for (i, (a, b)) in brute.iter().zip(&bvh).enumerate() {
            assert!(
                (a.sdf - b.sdf).abs() <= 1e-12 * diag,
                "{}: query {i}: brute+winding {} vs bvh+pseudonormal {}",
                path.display(),
                a.sdf,
                b.sdf
            );
        }
        checked += 1;
    }
    assert!(checked >= 9, "only {checked} closed meshes checked");
}

#[test]
fn sign_methods_agree_on_closed_meshes_except_at_ties() {
    let names = [
        "spot.obj",
        "torus.obj",
        "skull.obj",
        "armadillo_low_low.obj",
        "bunny_closed.obj",
    ];
    let mut checked = 0;
    for name in names {
        let Some(path) = common::shared_mesh(name) else {
            continue;
        };
        checked += 1;
        let mesh = read_obj(&path).unwrap();
        let q = box_points(&mesh, 200, 11);
        let (reference, _) = signed_distance(&mesh, &q, SdfMethod::Bvh, Sign::WindingNumber);
        for sign in [
            Sign::Pseudonormal,
            Sign::FastWinding,
            Sign::RayVote,
            Sign::RayParity,
        ] {
            let (s, _) = signed_distance(&mesh, &q, SdfMethod::Bvh, sign);
            let disagree = s
                .iter()
                .zip(&reference)
                .filter(|(a, b)| a.sdf.signum() != b.sdf.signum())
                .count();
            assert!(
                disagree <= 1,
                "{name}: {sign:?} disagrees with the winding number on {disagree} of 200 points"
            );
        }
    }
    common::assert_checked("sign methods", checked, names.len());
}

#[test]
fn winding_numbers_see_inside_a_mesh_with_holes() {
    let Some(path) = common::shared_mesh("stanford_bunny_original.obj") else {
        return;
    };
    let mesh = read_obj(&path).unwrap();
    let bvh = Bvh::new(&mesh);
    let signer = Signer::new(&mesh, Some(&bvh));
    let diag = mesh.bounding_box().diagonal();
    // The holes are in the bottom: an upward ray from a point above the bottom fifth of
    // the bunny never passes through one, so its parity is a trustworthy oracle for
    // such points away from the surface.
    let b = mesh.bounding_box();
    let above_holes = b.min.y + 0.2 * (b.max.y - b.min.y);
    let up = DVec3::new(0.013_1, 1.0, 0.007_3).normalize();
    let (mut inside, mut checked) = (0, 0);
    for p in box_points(&mesh, 400, 5) {
        let d = bvh.closest(p).unwrap().closest.distance_squared.sqrt();
        if d < 0.01 * diag || p.y < above_holes {
            continue;
        }
        let truth = signer.crossings(p, up) % 2 == 1;
        assert_eq!(signer.winding_number(p) > 0.5, truth, "winding at {p}");
        assert_eq!(
            signer.fast_winding_number(p) > 0.5,
            truth,
            "fast winding at {p}"
        );
        inside += usize::from(truth);
        checked += 1;
    }
    assert!(inside > 10 && checked > 100, "{inside} inside of {checked}");
}

#[test]
fn sdf_command_writes_the_documented_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plane.csv");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_geolab"))
        .args([
            "sdf",
            "builtin:cube",
            "--plane",
            "y=0",
            "--resolution",
            "11",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["queries"].as_u64(), Some(121));
    for key in [
        "build_secs",
        "distance_secs",
        "sign_secs",
        "total_secs",
        "queries_per_sec",
    ] {
        assert!(report[key].as_f64().is_some(), "{key}");
    }
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("x,y,z,sdf,closest_x,closest_y,closest_z,feature,index")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert_eq!(rows.len(), 121);
    // The middle sample is the cube's centre: sdf = −1.
    let centre = &rows[60];
    assert_eq!((centre[0].as_str(), centre[2].as_str()), ("0", "0"));
    assert_eq!(centre[3], "-1");
    assert!(["face", "edge", "vertex"].contains(&centre[7].as_str()));
    let bad = |args: &[&str], needle: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_geolab"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let o = out.to_str().unwrap();
    bad(
        &["sdf", "builtin:cube", "--plane", "w=0", "--out", o],
        "x, y or z",
    );
    bad(
        &[
            "sdf",
            "builtin:cube",
            "--plane",
            "y=0",
            "--method",
            "octree",
            "--out",
            o,
        ],
        "unknown method",
    );
    bad(
        &[
            "sdf",
            "builtin:cube",
            "--plane",
            "y=0",
            "--sign",
            "magic",
            "--out",
            o,
        ],
        "unknown sign",
    );
    bad(
        &["sdf", "builtin:cube", "--out", o],
        "--points FILE.csv, --plane y=0 or --grid N",
    );
    bad(
        &["sdf", "builtin:cube", "--grid", "100000", "--out", o],
        "grid size",
    );
    bad(
        &[
            "sdf",
            "builtin:cube",
            "--grid",
            "4",
            "--threads",
            "0",
            "--out",
            o,
        ],
        "--threads",
    );
}
