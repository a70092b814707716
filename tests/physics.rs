//! Time of impact and response against analytic answers and a brute-force reference.

#![expect(
    clippy::unwrap_used,
    reason = "test helpers panic on failure by design"
)]

mod common;

use std::sync::Arc;

use geolab::math::DVec3;
use geolab::mesh::{TriMesh, load_mesh};
use geolab::physics::{
    Body, BodyMotion, BodyState, MotionModel, ProxyKind, Query, Scenario, ToiMethod, ToiSettings,
    default_settings, euler_xyz, respond,
};
use geolab::primitives::triangle_distance;

/// A body from a mesh spec scaled by `scale`, at `position` with `velocity` and
/// `angular_velocity`.
fn body(
    spec: &str,
    scale: f64,
    model: MotionModel,
    position: DVec3,
    velocity: DVec3,
    omega: DVec3,
) -> Body {
    let mesh = load_mesh(spec).unwrap();
    let mesh = mesh
        .with_positions(mesh.positions().iter().map(|p| *p * scale).collect())
        .unwrap();
    Body::new(
        Arc::new(mesh),
        spec.to_owned(),
        1.0,
        BodyMotion {
            model,
            position,
            orientation: euler_xyz(DVec3::new(0.3, 0.2, -0.1)),
            velocity,
            angular_velocity: omega,
            center_of_mass: DVec3::ZERO,
            start_time: 0.0,
            spin: None,
        },
    )
}

fn settings(method: ToiMethod, horizon: f64, tolerance: f64) -> ToiSettings {
    ToiSettings {
        method,
        horizon,
        tolerance,
        dt: 1e-3,
        max_iterations: 100_000,
        max_secs: None,
    }
}

/// Two unit icospheres closing at speed 2 from 10 apart touch at t = 4 (the polyhedra
/// a little later: their faces lie inside the unit sphere by at most 1 − r_in).
#[test]
fn two_spheres_translating_and_spinning_meet_at_the_analytic_time() {
    for omega in [DVec3::ZERO, DVec3::new(0.0, 3.0, 1.0)] {
        let a = body(
            "builtin:icosphere:4",
            1.0,
            MotionModel::Rigid,
            DVec3::new(-5.0, 0.0, 0.0),
            DVec3::X,
            omega,
        );
        let b = body(
            "builtin:icosphere:4",
            1.0,
            MotionModel::Rigid,
            DVec3::new(5.0, 0.0, 0.0),
            -DVec3::X,
            -omega,
        );
        for proxy in [ProxyKind::Mesh, ProxyKind::Sphere] {
            let q = Query::new(&a, &b, proxy).unwrap();
            let hit = q
                .time_of_impact(&settings(ToiMethod::Ca, 10.0, 1e-4))
                .unwrap();
            let toi = hit.toi.unwrap();
            // Inscribed radius of icosphere level 4 is above 0.9995.
            assert!((3.9999..4.001).contains(&toi), "{proxy:?} ω {omega}: {toi}");
            assert!(hit.distance_at_toi.unwrap() < 1e-4);
            let n = hit.contact_normal.unwrap();
            assert!(
                n.dot(DVec3::X) > 0.99,
                "normal from body 1 towards body 2: {n}"
            );
            let p = hit.contact_point.unwrap();
            assert!(
                p.x.abs() < 0.01 && p.y.abs() < 0.05 && p.z.abs() < 0.05,
                "{p}"
            );
        }
    }
}

/// A spinning sphere falling on a plate touches when its lowest point reaches the
/// plate's top: t = 3 − 1 − 0.05 = 1.95 (plate 10 × 0.1 × 10).
#[test]
fn a_spinning_sphere_falls_on_a_plate_at_the_analytic_time() {
    let plate = body(
        "builtin:plate",
        5.0,
        MotionModel::Rigid,
        DVec3::ZERO,
        DVec3::ZERO,
        DVec3::ZERO,
    );
    let plate = Body::new(
        Arc::clone(&plate.mesh),
        "plate".into(),
        1.0,
        BodyMotion {
            orientation: geolab::math::DMat3::IDENTITY,
            ..plate.motion
        },
    );
    for model in [MotionModel::Rigid, MotionModel::LabEuler, MotionModel::Free] {
        let ball = body(
            "builtin:icosphere:4",
            1.0,
            model,
            DVec3::new(0.0, 3.0, 0.0),
            -DVec3::Y,
            DVec3::new(2.0, 0.5, 1.0),
        );
        let q = Query::new(&ball, &plate, ProxyKind::Mesh).unwrap();
        let hit = q
            .time_of_impact(&settings(ToiMethod::Ca, 5.0, 1e-4))
            .unwrap();
        let toi = hit.toi.unwrap();
        assert!((1.9499..1.9506).contains(&toi), "{model:?}: {toi}");
        assert!(hit.contact_normal.unwrap().dot(-DVec3::Y) > 0.99);
    }
}

/// `builtin:edges`: two cubes turned 45° about different axes touch edge on edge at
/// t = (6 − 2√2)/2. No vertex of either is inside the other then, so the lab's vertex
/// tests report a later time; conservative advancement finds the edge contact.
#[test]
fn the_edge_edge_contact_that_no_vertex_test_sees() {
    let scenario = Scenario::load("builtin:edges").unwrap();
    let bodies = scenario.build([None, None]).unwrap();
    let exact = (6.0 - 2.0 * 2.0_f64.sqrt()) / 2.0;
    let q = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).unwrap();
    let mut s = default_settings(&scenario, &bodies, ToiMethod::Ca);
    let ca = q.time_of_impact(&s).unwrap();
    let toi = ca.toi.unwrap();
    // Never after; and within the tolerance of the contact, which the two cubes
    // close along the normal at their relative speed.
    let closing = (bodies[0].motion.velocity - bodies[1].motion.velocity).length();
    assert!(
        toi <= exact && exact - toi < s.tolerance / closing,
        "ca {toi} against {exact}"
    );
    assert!(ca.distance_at_toi.unwrap() < s.tolerance);
    // The contact is the crossing of the two edges, inside both (between vertices).
    let p = ca.contact_point.unwrap();
    assert!(p.distance(DVec3::new(0.0, 0.0, 0.5)) < 1e-2, "{p}");
    // Just after the contact, no vertex is inside the other body yet.
    let (least, _, _) = q.least_vertex_sdf(exact + 0.01);
    assert!(least > 0.0, "a vertex test sees the contact: {least}");
    for method in [ToiMethod::FixedStep, ToiMethod::Sdf] {
        s.method = method;
        s.dt = 1e-3;
        let lab = q.time_of_impact(&s).unwrap();
        let late = lab.toi.unwrap();
        assert!(late > exact + 0.01, "{method:?} found {late}");
        assert!(!lab.conservative);
    }
}

/// `builtin:tunnel`: a fixed step of 0.01 s carries the sphere through the plate;
/// conservative advancement finds the contact.
#[test]
fn a_fixed_step_tunnels_through_a_thin_plate_and_ca_does_not() {
    let scenario = Scenario::load("builtin:tunnel").unwrap();
    let bodies = scenario.build([None, None]).unwrap();
    let q = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).unwrap();
    let fixed = q
        .time_of_impact(&default_settings(&scenario, &bodies, ToiMethod::FixedStep))
        .unwrap();
    assert_eq!(fixed.toi, None, "{:?}", fixed.trace.last());
    let ca = q
        .time_of_impact(&default_settings(&scenario, &bodies, ToiMethod::Ca))
        .unwrap();
    // The sphere's lowest vertex (radius 0.05) meets the plate's top (0.01).
    let toi = ca.toi.unwrap();
    let exact = (1.0 - 0.05 - 0.01) / 40.0;
    assert!(
        toi <= exact + 1e-9 && exact - toi < 1e-4,
        "{toi} against {exact}"
    );
}

/// The exact distance between two meshes at two poses by every pair of triangles.
fn brute_distance(a: &Body, b: &Body, t: f64) -> f64 {
    let (pa, pb) = (a.pose(t), b.pose(t));
    let tris = |m: &TriMesh, pose: &geolab::physics::Pose| -> Vec<[DVec3; 3]> {
        (0..m.face_count())
            .map(|f| m.triangle(f).map(|p| pose.apply(p)))
            .collect()
    };
    let (ta, tb) = (tris(&a.mesh, &pa), tris(&b.mesh, &pb));
    let mut best = f64::INFINITY;
    for s in &ta {
        for u in &tb {
            best = best.min(triangle_distance(*s, *u).distance);
        }
    }
    best
}

/// The reference first contact: sample the exact distance finely, then bisect the
/// first interval where it falls to `touching` (surfaces that cross are at distance
/// exactly 0).
fn reference_toi(
    distance: impl Fn(f64) -> f64,
    horizon: f64,
    samples: usize,
    touching: f64,
) -> Option<f64> {
    let mut previous = 0.0;
    for k in 0..=samples {
        let t = horizon * k as f64 / samples as f64;
        if distance(t) <= touching {
            let (mut lo, mut hi) = (previous, t);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if distance(mid) <= touching {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        previous = t;
    }
    None
}

/// Conservative advancement is never later than the brute-force reference's first
/// contact, and within the tolerance there, for every motion model, on small
/// procedural meshes turning fast.
#[test]
fn ca_is_never_later_than_a_brute_force_reference() {
    let mut checked = 0;
    for model in [MotionModel::Rigid, MotionModel::LabEuler, MotionModel::Free] {
        for (m1, m2, s1) in [
            ("builtin:cube", "builtin:icosphere:1", 0.7),
            ("builtin:icosphere:1", "builtin:cube", 0.6),
        ] {
            let a = body(
                m1,
                s1,
                model,
                DVec3::new(-3.0, 0.4, 0.1),
                DVec3::new(1.2, 0.0, 0.0),
                DVec3::new(1.5, -2.0, 0.7),
            );
            let b = body(
                m2,
                1.0,
                model,
                DVec3::new(1.5, 0.0, 0.0),
                DVec3::new(-0.3, 0.0, 0.0),
                DVec3::new(0.0, 1.1, -0.4),
            );
            let tolerance = 1e-3;
            let q = Query::new(&a, &b, ProxyKind::Mesh).unwrap();
            let ca = q
                .time_of_impact(&settings(ToiMethod::Ca, 4.0, tolerance))
                .unwrap();
            let reference = reference_toi(|t| brute_distance(&a, &b, t), 4.0, 300, 0.0).unwrap();
            let toi = ca.toi.unwrap();
            assert!(
                toi <= reference + 1e-12,
                "{model:?} {m1}/{m2}: ca {toi} after {reference}"
            );
            assert!(
                reference - toi < 0.02,
                "{model:?} {m1}/{m2}: ca {toi} far before {reference}"
            );
            assert!(brute_distance(&a, &b, toi) < tolerance);
            checked += 1;
        }
    }
    assert_eq!(checked, 6);
}

/// The same on the lab's scenario with a real mesh as body 2, against fine sampling of
/// the exact distance (the tree walk, itself checked against all pairs).
#[test]
fn ca_is_never_later_than_the_reference_on_the_labs_armadillo() {
    let Some(path) = common::shared_mesh("armadillo_low_low.obj") else {
        return;
    };
    let scenario = Scenario::load("builtin:lab").unwrap();
    let mut checked = 0;
    for model in [MotionModel::LabEuler, MotionModel::Rigid, MotionModel::Free] {
        let mut s = scenario.clone();
        s.motion = model;
        let bodies = s.build([None, Some(&path.to_string_lossy())]).unwrap();
        let q = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).unwrap();
        let settings = default_settings(&s, &bodies, ToiMethod::Ca);
        let ca = q.time_of_impact(&settings).unwrap();
        let toi = ca.toi.unwrap();
        let d = |t: f64| q.separation(t).unwrap().distance;
        let reference = reference_toi(d, toi + 0.5, 2000, 0.0).unwrap();
        assert!(
            toi <= reference + 1e-12,
            "{model:?}: ca {toi} after {reference}"
        );
        assert!(d(toi) < settings.tolerance);
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// The fast-spinning long body (the skittle ×40, 15 units long, at 3 rad/s,
/// tips at about 23 units/s, swatting a unit sphere): never later than a dense
/// sampling of the exact distance, rigid and under the free motion (its spin is then
/// about an axis near z, and the body wobbles).
#[test]
fn ca_is_never_later_on_the_fast_spinning_long_body() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    if common::shared_mesh("skittle.obj").is_none() || common::shared_mesh("sphere.obj").is_none() {
        return;
    }
    let text = "horizon = 2.0\ntolerance = 0.001\n[[body]]\nmesh = \"skittle.obj\"\nscale = 40.0\nangular_velocity = [0.0, 0.0, 3.0]\n[[body]]\nmesh = \"sphere.obj\"\nposition = [-5.0, 7.0, 0.5]\n";
    let mut checked = 0;
    for (model, spin) in [
        (MotionModel::Rigid, DVec3::new(0.0, 0.0, 3.0)),
        (MotionModel::Free, DVec3::new(0.3, 0.2, 3.0)),
    ] {
        let mut s = Scenario::parse(text, "spin.toml", &dir).unwrap();
        s.motion = model;
        s.bodies[0].angular_velocity = spin;
        let bodies = s.build([None, None]).unwrap();
        let q = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).unwrap();
        let settings = default_settings(&s, &bodies, ToiMethod::Ca);
        let toi = q.time_of_impact(&settings).unwrap().toi.unwrap();
        let d = |t: f64| q.separation(t).unwrap().distance;
        let reference = reference_toi(d, toi + 0.05, 3000, 0.0).unwrap();
        assert!(
            toi <= reference + 1e-12,
            "{model:?}: ca {toi} after {reference}"
        );
        assert!(
            d(toi) < settings.tolerance,
            "{model:?}: {} at the contact",
            d(toi)
        );
        assert!(
            reference - toi < 0.01,
            "{model:?}: ca {toi} far before {reference}"
        );
        checked += 1;
    }
    assert_eq!(checked, 2);
}

/// The start-inside test checks one vertex per connected component (where surfaces
/// do not cross, a component is wholly inside or outside): a body 1 of two spheres,
/// one inside the ball and one far outside, is in contact at t = 0 by every method,
/// and so is one whose inner sphere is listed second.
#[test]
fn a_start_inside_is_found_by_one_vertex_per_component() {
    let sphere = load_mesh("builtin:icosphere:2").unwrap();
    let n = sphere.vertex_count() as u32;
    let pair = |inner_first: bool| {
        let place = |c: DVec3| sphere.positions().iter().map(move |p| c + *p * 0.1);
        let (first, second) = if inner_first {
            (DVec3::ZERO, DVec3::new(5.0, 0.0, 0.0))
        } else {
            (DVec3::new(5.0, 0.0, 0.0), DVec3::ZERO)
        };
        let positions = place(first).chain(place(second)).collect();
        let faces = (sphere.faces().iter())
            .copied()
            .chain(sphere.faces().iter().map(|f| f.map(|i| i + n)))
            .collect();
        TriMesh::new(positions, faces).unwrap()
    };
    for inner_first in [true, false] {
        let motion = |x: f64| BodyMotion {
            model: MotionModel::Rigid,
            position: DVec3::new(x, 0.0, 0.0),
            orientation: geolab::math::DMat3::IDENTITY,
            velocity: DVec3::new(0.2, 0.0, 0.0),
            angular_velocity: DVec3::ZERO,
            center_of_mass: DVec3::ZERO,
            start_time: 0.0,
            spin: None,
        };
        let two = Body::new(
            Arc::new(pair(inner_first)),
            "two spheres".into(),
            1.0,
            motion(0.0),
        );
        assert_eq!(two.component_roots.len(), 2);
        let ball = body(
            "builtin:icosphere:3",
            1.0,
            MotionModel::Rigid,
            DVec3::ZERO,
            DVec3::ZERO,
            DVec3::ZERO,
        );
        let q = Query::new(&two, &ball, ProxyKind::Mesh).unwrap();
        for method in ToiMethod::ALL {
            let impact = q.time_of_impact(&settings(method, 5.0, 1e-4)).unwrap();
            assert_eq!(
                impact.toi,
                Some(0.0),
                "{method:?}, inner sphere first: {inner_first}"
            );
        }
    }
}

/// Every proxy contains body 1, so none touches later than the mesh itself; every
/// method works with every proxy.
#[test]
fn proxies_never_touch_later_than_the_mesh() {
    let scenario = Scenario::load("builtin:lab").unwrap();
    let bodies = scenario.build([None, None]).unwrap();
    let mesh_toi = |method| {
        let q = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).unwrap();
        q.time_of_impact(&default_settings(&scenario, &bodies, method))
            .unwrap()
            .toi
            .unwrap()
    };
    let mesh = mesh_toi(ToiMethod::Ca);
    let mut checked = 0;
    for proxy in ProxyKind::ALL {
        let q = Query::new(&bodies[0], &bodies[1], proxy).unwrap();
        let ca = q
            .time_of_impact(&default_settings(&scenario, &bodies, ToiMethod::Ca))
            .unwrap();
        assert!(
            ca.toi.unwrap() <= mesh + 1e-9,
            "{proxy:?}: {:?} after {mesh}",
            ca.toi
        );
        for method in [ToiMethod::FixedStep, ToiMethod::Sdf] {
            let hit = q
                .time_of_impact(&default_settings(&scenario, &bodies, method))
                .unwrap();
            assert!(hit.toi.is_some(), "{proxy:?} {method:?}");
            assert!(hit.iterations == hit.trace.len() && hit.iterations > 0);
        }
        checked += 1;
    }
    assert_eq!(checked, 4);
}

/// The ledger on the lab's scenario at the contact: with e = 1 energy and both
/// momenta are kept to 1e-12; with e = 0 the normal speed at the contact is 0.
#[test]
fn the_response_at_the_labs_contact_keeps_the_ledger() {
    let scenario = Scenario::load("builtin:lab").unwrap();
    let bodies = scenario.build([None, None]).unwrap();
    let q = Query::new(&bodies[0], &bodies[1], ProxyKind::Mesh).unwrap();
    let hit = q
        .time_of_impact(&default_settings(&scenario, &bodies, ToiMethod::Ca))
        .unwrap();
    let t = hit.toi.unwrap();
    let a = BodyState::of(&bodies[0], t).unwrap();
    let b = BodyState::of(&bodies[1], t).unwrap();
    let (p, n) = (hit.contact_point.unwrap(), hit.contact_normal.unwrap());
    let elastic = respond(&a, &b, p, n, 1.0, 1e-3);
    assert!(elastic.impulse > 0.0);
    let (x, y) = (elastic.ledger_before, elastic.ledger_after);
    assert!((x.energy - y.energy).abs() <= 1e-12 * x.energy);
    let scale = a.momentum().length() + b.momentum().length();
    assert!((x.momentum - y.momentum).length() <= 1e-12 * scale);
    let l_scale = a.angular_momentum().length() + b.angular_momentum().length();
    assert!((x.angular_momentum - y.angular_momentum).length() <= 1e-12 * l_scale);
    let plastic = respond(&a, &b, p, n, 0.0, 1e-3);
    assert!(plastic.normal_speed_after.abs() <= 1e-12 * plastic.normal_speed_before.abs());
}

/// Every bad key, value and file gets a message with its line.
#[test]
fn bad_scenarios_name_the_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = "motion = \"rigid\"\n[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:torus\"\n";
    let cases: [(&str, &str, usize); 10] = [
        (
            "motion = \"rigid\"\ncolour = 3\n[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:cube\"\n",
            "colour",
            2,
        ),
        (
            "motion = \"wobbly\"\n[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:cube\"\n",
            "\"free\"",
            1,
        ),
        (
            "restitution = 1.5\n[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:cube\"\n",
            "restitution",
            1,
        ),
        (
            "horizon = -1\n[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:cube\"\n",
            "horizon",
            1,
        ),
        ("[[body]]\nmesh = \"builtin:cube\"\n", "exactly two", 3),
        (
            "[[body]]\nmesh = \"builtin:cube\"\nscale = 0\n[[body]]\nmesh = \"builtin:cube\"\n",
            "scale",
            3,
        ),
        (
            "[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:cube\"\nvelocity = [1, 2]\n",
            "velocity",
            5,
        ),
        (
            "[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nscale = 2\n",
            "mesh",
            3,
        ),
        (
            "[[body]]\nmesh = \"builtin:cube\"\ndensity = \"heavy\"\n[[body]]\nmesh = \"builtin:cube\"\n",
            "density",
            3,
        ),
        ("tolerance = 0.1\n[[body]\nmesh = \"builtin:cube\"\n", "", 2),
    ];
    // Every vector key takes exactly three numbers: a fourth is not dropped, one or
    // two are not padded.
    let mut cases = cases.to_vec();
    let lengths: Vec<(String, &str)> = ["position", "velocity", "angular_velocity", "orientation_deg"]
        .iter()
        .flat_map(|key| {
            ["[-3, 0, 0, 7]", "[1]", "[1, 2]", "[]"].map(|v| {
                (
                    format!(
                        "[[body]]\nmesh = \"builtin:cube\"\n[[body]]\nmesh = \"builtin:cube\"\n{key} = {v}\n"
                    ),
                    *key,
                )
            })
        })
        .collect();
    for (text, key) in &lengths {
        let e = Scenario::parse(text, "s.toml", dir.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("exactly three"), "{e}");
        cases.push((text.as_str(), key, 5));
    }
    for (text, needle, line) in cases {
        let e = Scenario::parse(text, "s.toml", dir.path())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("s.toml:{line}:")), "{e}");
        assert!(e.contains(needle), "{e}");
    }
    Scenario::parse(good, "s.toml", dir.path()).unwrap();
    // A mesh path is relative to the scenario file; a missing one says which body.
    let path = dir.path().join("s.toml");
    std::fs::write(&path, good.replace("builtin:torus", "missing.obj")).unwrap();
    let s = Scenario::load(&path.to_string_lossy()).unwrap();
    let e = s.build([None, None]).unwrap_err().to_string();
    assert!(e.contains("body 2") && e.contains("missing.obj"), "{e}");
    let e = Scenario::load("builtin:nothing").unwrap_err().to_string();
    assert!(e.contains("builtin:lab"), "{e}");
    let e = Scenario::load(&dir.path().join("none.toml").to_string_lossy())
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.toml"), "{e}");
    // A folder, a binary file and a huge file are refused before parsing.
    let e = Scenario::load(&dir.path().to_string_lossy())
        .unwrap_err()
        .to_string();
    assert!(e.contains("folder"), "{e}");
    let binary = dir.path().join("binary.toml");
    std::fs::write(&binary, b"motion = \"rigid\"\n\0\0\0").unwrap();
    let e = Scenario::load(&binary.to_string_lossy())
        .unwrap_err()
        .to_string();
    assert!(e.contains("binary.toml") && e.contains("line 2"), "{e}");
    let huge = dir.path().join("huge.toml");
    std::fs::write(&huge, "# a comment line that repeats\n".repeat(40_000)).unwrap();
    let e = Scenario::load(&huge.to_string_lossy())
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 MiB"), "{e}");
}

/// A body that starts inside the other (their surfaces apart) is in contact at t = 0,
/// for every proxy and every method: the sphere proxy, which has no vertices to test,
/// reported 1.87 s on the bunny before. On two outer bodies.
#[test]
fn a_start_inside_is_a_contact_at_zero_for_every_proxy_and_method() {
    for outer in ["builtin:icosphere:3", "builtin:torus"] {
        // Small, inside the outer body's material (the torus's tube is at radius 1).
        // (`body` turns every body by the same Euler angles about its origin.)
        let at = if outer.contains("torus") {
            euler_xyz(DVec3::new(0.3, 0.2, -0.1)) * DVec3::X
        } else {
            DVec3::ZERO
        };
        let small = body(
            "builtin:icosphere:2",
            0.05,
            MotionModel::Rigid,
            at,
            DVec3::new(0.3, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        );
        let big = body(
            outer,
            1.0,
            MotionModel::Rigid,
            DVec3::ZERO,
            DVec3::ZERO,
            DVec3::ZERO,
        );
        for proxy in ProxyKind::ALL {
            let q = Query::new(&small, &big, proxy).unwrap();
            for method in ToiMethod::ALL {
                let impact = q.time_of_impact(&settings(method, 5.0, 1e-4)).unwrap();
                assert_eq!(
                    impact.toi,
                    Some(0.0),
                    "{outer}: {proxy:?} with {method:?} starting inside"
                );
            }
        }
    }
}

/// An inside-out body 2 (its faces reversed) is refused, naming body 2, by the two
/// methods that test points inside it (`sdf` reported contact at 0 with the bodies 5
/// apart, `fixed-step` 2.14 for a contact at 2.5); `ca`, which needs only distances,
/// still finds the contact.
#[test]
fn an_inside_out_body_2_is_refused_by_the_methods_that_need_its_inside() {
    let cube = load_mesh("builtin:cube").unwrap();
    let reversed: Vec<[u32; 3]> = cube.faces().iter().map(|f| [f[0], f[2], f[1]]).collect();
    let inside_out = geolab::mesh::TriMesh::new(cube.positions().to_vec(), reversed).unwrap();
    let a = body(
        "builtin:cube",
        1.0,
        MotionModel::Rigid,
        DVec3::new(-3.5, 0.0, 0.0),
        DVec3::X,
        DVec3::ZERO,
    );
    let b = Body::new(
        Arc::new(inside_out),
        "inside-out cube".into(),
        1.0,
        BodyMotion {
            position: DVec3::new(3.5, 0.0, 0.0),
            velocity: -DVec3::X,
            ..a.motion.clone()
        },
    );
    assert!(b.solid_problem.is_some());
    let q = Query::new(&a, &b, ProxyKind::Mesh).unwrap();
    for method in [ToiMethod::Sdf, ToiMethod::FixedStep] {
        let e = q
            .time_of_impact(&settings(method, 6.0, 1e-3))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("body 2 (inside-out cube)") && e.contains(method.id()),
            "{e}"
        );
    }
    // The same contact as with the cube the right way out (its distances are the same).
    let outward = Body::new(Arc::new(cube), "cube".into(), 1.0, b.motion.clone());
    let toi = |q: &Query| {
        q.time_of_impact(&settings(ToiMethod::Ca, 6.0, 1e-3))
            .unwrap()
            .toi
            .unwrap()
    };
    let right = toi(&Query::new(&a, &outward, ProxyKind::Mesh).unwrap());
    assert!(
        right > 2.0 && (toi(&q) - right).abs() < 1e-12,
        "{} against {right}",
        toi(&q)
    );
}
