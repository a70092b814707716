//! The health report and the OBJ reader on the real meshes of `../shared/meshes`,
//! checked against the table of `../shared/meshes/SOURCES.md` and against tobj.
//! Skipped (with a message) when the folder is absent.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

mod common;

use std::collections::HashMap;

use geolab::mesh::{HealthReport, health_report, read_obj};

/// One row of the table in SOURCES.md.
struct Row {
    file: &'static str,
    vertices: usize,
    faces: usize,
    boundary_edges: usize,
    loops: usize,
    non_manifold: usize,
    closed: bool,
    volume: f64,
    genus: Option<i64>,
}

const fn row(
    file: &'static str,
    counts: [usize; 5],
    closed: bool,
    volume: f64,
    genus: Option<i64>,
) -> Row {
    let [vertices, faces, boundary_edges, loops, non_manifold] = counts;
    Row {
        file,
        vertices,
        faces,
        boundary_edges,
        loops,
        non_manifold,
        closed,
        volume,
        genus,
    }
}

/// The table of SOURCES.md: [V, F, boundary edges, loops, non-manifold edges].
const TABLE: &[Row] = &[
    row(
        "armadillo_low_low.obj",
        [2002, 4000, 0, 0, 0],
        true,
        6.82e4,
        Some(0),
    ),
    row(
        "armadillo.obj",
        [14587, 29170, 0, 0, 0],
        true,
        0.06832,
        Some(0),
    ),
    row(
        "bunny_closed.obj",
        [3301, 6598, 0, 0, 0],
        true,
        0.7493,
        Some(0),
    ),
    row(
        "stanford_bunny_original.obj",
        [35947, 69451, 223, 5, 0],
        false,
        0.0007701,
        None,
    ),
    row("spot.obj", [2930, 5856, 0, 0, 0], true, 0.7183, Some(0)),
    row("skull.obj", [49999, 100002, 0, 0, 0], true, 563.4, Some(2)),
    row("torus.obj", [2304, 4608, 0, 0, 0], true, 1.219, Some(1)),
    row("sphere.obj", [642, 1280, 0, 0, 0], true, 4.153, Some(0)),
    row("cube.obj", [26, 48, 0, 0, 0], true, 8.0, Some(0)),
    row("cube_no_bottom.obj", [25, 40, 8, 1, 0], false, 6.667, None),
    row(
        "skittle.obj",
        [14082, 28160, 0, 0, 0],
        true,
        0.002101,
        Some(0),
    ),
    row(
        "stanford_dragon_res4.obj",
        [5205, 11102, 0, 0, 803],
        false,
        0.0004693,
        None,
    ),
];

fn report(name: &str) -> Option<HealthReport> {
    let path = common::shared_mesh(name)?;
    Some(health_report(
        &read_obj(&path).expect("shared meshes are valid OBJ"),
    ))
}

#[test]
fn health_reports_match_sources_md() {
    let mut checked = 0;
    for t in TABLE {
        let name = t.file;
        let Some(r) = report(name) else { continue };
        checked += 1;
        assert_eq!(r.vertices, t.vertices, "{name} vertices");
        assert_eq!(r.faces, t.faces, "{name} faces");
        assert_eq!(r.boundary_edges, t.boundary_edges, "{name} boundary edges");
        assert_eq!(r.boundary_loops, t.loops, "{name} loops");
        assert_eq!(r.non_manifold_edges, t.non_manifold, "{name} non-manifold");
        assert_eq!(r.is_closed, t.closed, "{name} closed");
        assert_eq!(r.genus, t.genus, "{name} genus");
        assert_eq!(r.degenerate_faces, 0, "{name} degenerate");
        let volume = t.volume;
        let rel = (r.volume - volume).abs() / volume;
        assert!(rel < 1e-3, "{name} volume {} vs {volume}", r.volume);
        if t.closed {
            assert!(r.is_oriented, "{name} should be consistently oriented");
        }
    }
    common::assert_checked("health reports", checked, TABLE.len());
}

#[test]
fn defective_meshes_report_their_defects() {
    let mut checked = 0;
    if let Some(r) = report("stanford_bunny_original.obj") {
        assert_eq!(r.unreferenced_vertices, 1113);
        checked += 1;
    }
    if let Some(r) = report("stanford_dragon_res4.obj") {
        assert_eq!(r.duplicate_faces, 502);
        assert_eq!(r.unreferenced_vertices, 2);
        assert!(!r.is_oriented);
        checked += 1;
    }
    common::assert_checked("defective meshes", checked, 2);
}

/// Our reader and tobj see the same triangles; ours keeps the file's vertex order,
/// tobj renumbers by first use.
#[test]
fn reader_agrees_with_tobj() {
    let names = [
        "armadillo_low_low.obj",
        "stanford_bunny_original.obj",
        "cube_no_bottom.obj",
    ];
    let mut checked = 0;
    for name in names {
        let Some(path) = common::shared_mesh(name) else {
            continue;
        };
        agrees_with_tobj(&path);
        checked += 1;
    }
    common::assert_checked("tobj oracle", checked, names.len());
}

/// The same oracle on geolab's own meshes in `assets/meshes`: it runs in a fresh clone.
#[test]
fn reader_agrees_with_tobj_on_the_shipped_meshes() {
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    let mut checked = 0;
    for entry in std::fs::read_dir(&assets).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "obj") {
            agrees_with_tobj(&path);
            checked += 1;
        }
    }
    assert_eq!(checked, geolab::mesh::procedural::BUILTINS.len());
}

fn agrees_with_tobj(path: &std::path::Path) {
    let name = path.display();
    let ours = read_obj(path).unwrap();
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj(path, &options).unwrap();
    let key = |p: [f64; 3]| p.map(f64::to_bits);
    let mut count: HashMap<[[u64; 3]; 3], i64> = HashMap::new();
    for f in 0..ours.face_count() {
        *count
            .entry(ours.triangle(f).map(|p| key(p.to_array())))
            .or_default() += 1;
    }
    let mut tobj_faces = 0;
    for model in &models {
        let m = &model.mesh;
        let pos = |i: u32| {
            let i = i as usize * 3;
            key([m.positions[i], m.positions[i + 1], m.positions[i + 2]])
        };
        for t in m.indices.chunks(3) {
            *count.entry([pos(t[0]), pos(t[1]), pos(t[2])]).or_default() -= 1;
            tobj_faces += 1;
        }
    }
    assert_eq!(tobj_faces, ours.face_count(), "{name}");
    assert!(count.values().all(|&c| c == 0), "{name}: triangles differ");
    // The first vertex of the file is our vertex 0, whatever face uses it first.
    let text = std::fs::read_to_string(path).unwrap();
    let first_v: Vec<f64> = text
        .lines()
        .find(|l| l.starts_with("v "))
        .unwrap()
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(
        ours.positions()[0].to_array().as_slice(),
        first_v.as_slice()
    );
}
