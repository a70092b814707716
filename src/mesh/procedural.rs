//! geolab's own meshes, addressable as `builtin:NAME` (and `builtin:icosphere:LEVEL`):
//! the app and the CLI work with no files. All are closed, outward (CCW) oriented and
//! deterministic.

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use crate::math::DVec3;

use super::{MeshError, TriMesh};

/// The built-in meshes: name and one-line description.
pub const BUILTINS: &[(&str, &str)] = &[
    (
        "icosphere",
        "unit sphere by icosahedron subdivision; `builtin:icosphere:L` for level L (0–8, default 3)",
    ),
    (
        "torus",
        "ring torus, major radius 1, minor radius 0.25, genus 1",
    ),
    ("cube", "the cube [-1, 1]³, 8 triangles per side (volume 8)"),
    (
        "brick",
        "a 3 × 2 × 1 box centred at the origin (x, y, z): three distinct principal moments, 5 : 10 : 13",
    ),
    (
        "skittle",
        "a ten-pin bowling pin by surface of revolution, metres, Y up, base at y = 0",
    ),
    (
        "bumpy",
        "a unit sphere with bumps and deterministic noise (2,562 vertices), for smoothing",
    ),
    (
        "plate",
        "a thin plate [-1, 1] × [-0.01, 0.01] × [-1, 1], for the tunnelling collision",
    ),
];

/// Highest icosphere level (655,362 vertices).
pub const MAX_ICOSPHERE_LEVEL: u32 = 8;

/// Builds `builtin:` mesh `spec` (the text after the prefix): a name of [`BUILTINS`],
/// for `icosphere` optionally followed by `:LEVEL`.
pub fn builtin(spec: &str) -> Result<TriMesh, MeshError> {
    let (name, detail) = match spec.split_once(':') {
        Some((n, d)) => (n, Some(d)),
        None => (spec, None),
    };
    let names = || {
        BUILTINS
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let unknown = |message: String| MeshError::UnknownBuiltin {
        name: spec.to_owned(),
        message,
    };
    match (name, detail) {
        ("icosphere", None) => Ok(icosphere(3)),
        ("icosphere", Some(d)) => match d.parse::<u32>() {
            Ok(level) if level <= MAX_ICOSPHERE_LEVEL => Ok(icosphere(level)),
            _ => Err(unknown(format!(
                "the icosphere level must be a whole number from 0 to {MAX_ICOSPHERE_LEVEL}, got `{d}`"
            ))),
        },
        ("torus", None) => Ok(torus()),
        ("cube", None) => Ok(cube()),
        ("brick", None) => Ok(brick()),
        ("skittle", None) => Ok(skittle()),
        ("bumpy", None) => Ok(bumpy()),
        ("plate", None) => Ok(plate()),
        (n, Some(_)) if BUILTINS.iter().any(|(b, _)| *b == n) => Err(unknown(format!(
            "only `icosphere` takes a level; write `builtin:{n}`"
        ))),
        _ => Err(unknown(format!("the built-in meshes are {}", names()))),
    }
}

/// Wraps generated data known to be valid (finite positions, indices in range).
fn generated(positions: Vec<DVec3>, faces: Vec<[u32; 3]>) -> TriMesh {
    match TriMesh::new(positions, faces) {
        Ok(m) => m,
        Err(e) => unreachable!("a procedural mesh is valid by construction: {e}"),
    }
}

/// Unit sphere: the icosahedron subdivided `level` times (each triangle into four),
/// vertices projected onto the sphere. 10 · 4^level + 2 vertices.
pub fn icosphere(level: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut positions: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level.min(MAX_ICOSPHERE_LEVEL) {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<DVec3>| -> u32 {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let p = (positions[a as usize] + positions[b as usize]).normalize();
                positions.push(p);
                (positions.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    generated(positions, faces)
}

/// Ring torus around the Y axis: major radius 1, minor radius 0.25, 64 × 32 quads.
pub fn torus() -> TriMesh {
    let (major, minor) = (1.0, 0.25);
    let (nu, nv) = (64u32, 32u32);
    let mut positions = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = TAU * f64::from(i) / f64::from(nu);
        for j in 0..nv {
            let v = TAU * f64::from(j) / f64::from(nv);
            let r = major + minor * v.cos();
            positions.push(DVec3::new(r * u.cos(), minor * v.sin(), r * u.sin()));
        }
    }
    let index = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut faces = Vec::with_capacity((2 * nu * nv) as usize);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            faces.push([a, c, b]);
            faces.push([a, d, c]);
        }
    }
    generated(positions, faces)
}

/// A thin plate: [`cube`] with y scaled by 0.01 ([-1, 1] × [-0.01, 0.01] × [-1, 1]).
pub fn plate() -> TriMesh {
    let c = cube();
    let positions = c
        .positions()
        .iter()
        .map(|p| DVec3::new(p.x, p.y * 0.01, p.z))
        .collect();
    generated(positions, c.faces().to_vec())
}

/// [`cube`] stretched to 3 × 2 × 1 (half-sides 1.5, 1, 0.5): its principal moments
/// about x, y and z are m(b² + c²)/12, m(a² + c²)/12, m(a² + b²)/12 for sides a, b, c,
/// in the ratio 5 : 10 : 13, so y is the middle axis (the intermediate-axis flip).
pub fn brick() -> TriMesh {
    let box_ = cube();
    let half = DVec3::new(1.5, 1.0, 0.5);
    box_.with_positions(box_.positions().iter().map(|p| *p * half).collect())
        .unwrap_or(box_)
}

/// The cube [-1, 1]³, each side a 2 × 2 grid of quads (8 triangles per side, 26
/// vertices, volume 8).
pub fn cube() -> TriMesh {
    const N: i32 = 2;
    let mut index: HashMap<[i32; 3], u32> = HashMap::new();
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut vertex = |g: [i32; 3], positions: &mut Vec<DVec3>| -> u32 {
        *index.entry(g).or_insert_with(|| {
            positions.push(DVec3::new(
                f64::from(g[0]) * 2.0 / f64::from(N) - 1.0,
                f64::from(g[1]) * 2.0 / f64::from(N) - 1.0,
                f64::from(g[2]) * 2.0 / f64::from(N) - 1.0,
            ));
            (positions.len() - 1) as u32
        })
    };
    // For each axis and side: the two in-plane axes (u, v) such that u × v points out.
    for axis in 0..3 {
        for side in [0, N] {
            let (mut u, mut v) = ((axis + 1) % 3, (axis + 2) % 3);
            if side == 0 {
                std::mem::swap(&mut u, &mut v);
            }
            for i in 0..N {
                for j in 0..N {
                    let corner = |di: i32, dj: i32| {
                        let mut g = [0; 3];
                        g[axis] = side;
                        g[u] = i + di;
                        g[v] = j + dj;
                        g
                    };
                    let a = vertex(corner(0, 0), &mut positions);
                    let b = vertex(corner(1, 0), &mut positions);
                    let c = vertex(corner(1, 1), &mut positions);
                    let d = vertex(corner(0, 1), &mut positions);
                    faces.push([a, b, c]);
                    faces.push([a, c, d]);
                }
            }
        }
    }
    generated(positions, faces)
}

/// Monotone cubic (Fritsch–Carlson) interpolation through `knots` (x increasing), so
/// the profile never overshoots its control points.
fn monotone_cubic(knots: &[(f64, f64)], x: f64) -> f64 {
    let n = knots.len();
    let secant = |k: usize| (knots[k + 1].1 - knots[k].1) / (knots[k + 1].0 - knots[k].0);
    let tangent = |k: usize| -> f64 {
        if k == 0 {
            secant(0)
        } else if k == n - 1 {
            secant(n - 2)
        } else {
            let (s0, s1) = (secant(k - 1), secant(k));
            if s0 * s1 <= 0.0 {
                0.0
            } else {
                // Harmonic mean keeps the interpolant monotone between knots.
                2.0 * s0 * s1 / (s0 + s1)
            }
        }
    };
    let k = knots.windows(2).position(|w| x <= w[1].0).unwrap_or(n - 2);
    let ((x0, y0), (x1, y1)) = (knots[k], knots[k + 1]);
    let h = x1 - x0;
    let t = ((x - x0) / h).clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y0
        + (t3 - 2.0 * t2 + t) * h * tangent(k)
        + (-2.0 * t3 + 3.0 * t2) * y1
        + (t3 - t2) * h * tangent(k + 1)
}

/// A ten-pin bowling pin (metres, Y up, flat base at y = 0, height 0.381): a monotone
/// cubic profile through approximate regulation radii, an elliptic cap on the head,
/// revolved in 64 segments over 96 rings, closed by a base centre and a top pole.
pub fn skittle() -> TriMesh {
    const INCH: f64 = 0.0254;
    // (height, radius) in inches: base, belly (max) at 4.5, neck (min) at 10,
    // head (max) at 13.5, from the ten-pin specification's diameters.
    let knots: Vec<(f64, f64)> = [
        (0.0, 1.0155),
        (1.5, 1.75),
        (3.0, 2.25),
        (4.5, 2.383),
        (6.5, 2.12),
        (8.5, 1.3),
        (10.0, 0.8985),
        (11.75, 1.05),
        (13.5, 1.2735),
    ]
    .iter()
    .map(|&(h, r)| (h * INCH, r * INCH))
    .collect();
    let (head_y, head_r, top_y) = (13.5 * INCH, 1.2735 * INCH, 15.0 * INCH);
    let radius = |y: f64| -> f64 {
        if y <= head_y {
            monotone_cubic(&knots, y)
        } else {
            let s = ((y - head_y) / (top_y - head_y)).min(1.0);
            head_r * (1.0 - s * s).max(0.0).sqrt()
        }
    };
    let (segments, rings) = (64u32, 96u32);
    let mut positions = vec![DVec3::ZERO]; // base centre
    for ring in 0..rings {
        // Rings bunch up towards base and top (cosine spacing) so the cap stays round.
        let s = f64::from(ring) / f64::from(rings);
        let y = top_y * (0.5 - 0.5 * (s * PI).cos());
        let r = radius(y);
        for k in 0..segments {
            let a = TAU * f64::from(k) / f64::from(segments);
            positions.push(DVec3::new(r * a.cos(), y, -r * a.sin()));
        }
    }
    let top = positions.len() as u32;
    positions.push(DVec3::new(0.0, top_y, 0.0));
    let at = |ring: u32, k: u32| 1 + ring * segments + k % segments;
    let mut faces = Vec::new();
    for k in 0..segments {
        faces.push([0, at(0, k + 1), at(0, k)]);
        faces.push([top, at(rings - 1, k), at(rings - 1, k + 1)]);
    }
    for ring in 0..rings - 1 {
        for k in 0..segments {
            let (a, b, c, d) = (
                at(ring, k),
                at(ring, k + 1),
                at(ring + 1, k + 1),
                at(ring + 1, k),
            );
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    generated(positions, faces)
}

/// SplitMix64: a tiny deterministic hash for reproducible noise without a RNG crate.
fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A unit sphere (icosphere level 4, 2,562 vertices) with smooth bumps of amplitude
/// ~0.08 plus per-vertex radial noise of ±0.02: a noisy surface for the smoothing
/// lessons, the same on every run.
pub fn bumpy() -> TriMesh {
    let sphere = icosphere(4);
    let positions = sphere
        .positions()
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let bumps = 0.08 * (5.0 * p.x).sin() * (4.0 * p.y).sin() * (3.0 * p.z + 0.5).sin();
            let unit = (splitmix64(i as u64) >> 11) as f64 / (1u64 << 53) as f64;
            let noise = 0.02 * (2.0 * unit - 1.0);
            p * (1.0 + bumps + noise)
        })
        .collect();
    generated(positions, sphere.faces().to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{health_report, signed_volume};

    #[test]
    fn every_builtin_is_closed_oriented_and_outward() {
        for (name, _) in BUILTINS {
            let m = builtin(name).unwrap();
            let r = health_report(&m);
            assert!(r.is_closed, "{name} is not closed: {r:?}");
            assert!(r.is_oriented, "{name} is not oriented");
            assert_eq!(r.degenerate_faces, 0, "{name}");
            assert_eq!(r.unreferenced_vertices, 0, "{name}");
            assert_eq!(r.components, 1, "{name}");
            assert!(r.volume > 0.0, "{name} faces inwards");
            let genus = if *name == "torus" { 1 } else { 0 };
            assert_eq!(r.genus, Some(genus), "{name}");
        }
    }

    #[test]
    fn analytic_volumes() {
        let cube = cube();
        assert_eq!((cube.vertex_count(), cube.face_count()), (26, 48));
        assert!((signed_volume(&cube) - 8.0).abs() < 1e-12);
        // Torus volume 2π²Rr² = 1.2337; the 64 × 32 polygon approximation is a bit less.
        let v = signed_volume(&torus());
        let exact = 2.0 * PI * PI * 0.25 * 0.25;
        assert!(v < exact && v > 0.99 * exact, "{v} vs {exact}");
        let s = signed_volume(&icosphere(5));
        assert!((s - 4.0 * PI / 3.0).abs() < 0.003 * s, "{s}");
        // The ideal smooth pin is about 0.0021 m³.
        let pin = signed_volume(&skittle());
        assert!((pin - 0.0021).abs() < 0.0002, "{pin}");
    }

    #[test]
    fn builtin_names_and_levels() {
        assert_eq!(builtin("icosphere:0").unwrap().vertex_count(), 12);
        assert_eq!(builtin("icosphere:2").unwrap().vertex_count(), 162);
        assert!(builtin("icosphere:9").is_err());
        assert!(builtin("icosphere:x").is_err());
        assert!(
            builtin("torus:3")
                .unwrap_err()
                .to_string()
                .contains("only `icosphere`")
        );
        let e = builtin("teapot").unwrap_err().to_string();
        assert!(e.contains("teapot") && e.contains("skittle"), "{e}");
    }
}
