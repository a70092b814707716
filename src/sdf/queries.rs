//! Query point sets: a plane of samples through the mesh, a 3D grid, or points from a
//! CSV file with an `x,y,z` header.

use std::path::Path;

use crate::math::{Aabb, DVec3, UnitRandom};
use crate::mesh::TriMesh;

/// A bad query set, naming the file and line where there is one.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A malformed row or header.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Bad parameters.
    #[error("{0}")]
    Invalid(String),
    /// More queries than the memory budget holds ([`crate::check_memory`]).
    #[error(transparent)]
    Memory(#[from] crate::MemoryError),
}

/// Bytes a query costs at its peak, from its generation through the engine (the point,
/// its sample, the sign's and the parallel collection's copies, the CSV row being
/// written): 1.65 GB measured for 12.25M plane queries, 0.18 GB for 1M (with a
/// 20 MB base).
pub const QUERY_BYTES: u64 = 140;

/// Refuses `n` queries beyond the memory budget, before they are generated; `shrink`
/// says how to ask for fewer (`use a lower --resolution`).
pub fn check_query_memory(n: usize, shrink: &str) -> Result<(), crate::MemoryError> {
    crate::check_memory(
        || format!("{n} query points"),
        crate::bytes_for(n, QUERY_BYTES, 0),
        shrink,
    )
}

/// `n` deterministic points, uniform in `bounds` grown by 10 % of its diagonal on every
/// side (the query set of the speed targets).
pub fn box_queries(bounds: &Aabb, n: usize, seed: u64) -> Vec<DVec3> {
    let b = grown(bounds, 0.1);
    let mut random = UnitRandom::new(seed);
    (0..n)
        .map(|_| {
            let t = DVec3::new(random.next_f64(), random.next_f64(), random.next_f64());
            b.min + (b.max - b.min) * t
        })
        .collect()
}

/// `n` deterministic points near the surface: each a uniform point of a random face
/// (faces drawn uniformly, not by area) moved along the face normal by a uniform offset
/// within ±`band` × the bounding-box diagonal (the `--near` query set of the speed
/// targets; degenerate faces give points on the face).
pub fn near_surface_queries(mesh: &TriMesh, n: usize, band: f64, seed: u64) -> Vec<DVec3> {
    let diag = mesh.bounding_box().diagonal();
    let mut random = UnitRandom::new(seed);
    (0..n)
        .map(|_| {
            let f = ((random.next_f64() * mesh.face_count() as f64) as usize)
                .min(mesh.face_count() - 1);
            let [a, b, c] = mesh.triangle(f);
            let (mut u, mut v) = (random.next_f64(), random.next_f64());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let p = a + (b - a) * u + (c - a) * v;
            let normal = (b - a).cross(c - a).normalize_or_zero();
            p + normal * ((2.0 * random.next_f64() - 1.0) * band * diag)
        })
        .collect()
}

/// The box `bounds` grown by `margin` times its diagonal on every side.
fn grown(bounds: &Aabb, margin: f64) -> Aabb {
    let pad = DVec3::splat(bounds.diagonal() * margin);
    Aabb {
        min: bounds.min - pad,
        max: bounds.max + pad,
    }
}

/// A `resolution × resolution` plane of points at `axis = offset` (axis 0, 1, 2 for x,
/// y, z) covering the mesh's box grown by `margin` × diagonal. Returns the points
/// (row-major: the second in-plane axis is the slow one), the corner and the two
/// extents.
pub fn plane_queries(
    bounds: &Aabb,
    axis: usize,
    offset: f64,
    resolution: usize,
    margin: f64,
) -> Result<(Vec<DVec3>, DVec3, DVec3, DVec3), QueryError> {
    if axis > 2 {
        return Err(QueryError::Invalid(format!(
            "the plane axis must be x, y or z, got {axis}"
        )));
    }
    if !(2..=4096).contains(&resolution) {
        return Err(QueryError::Invalid(format!(
            "the plane resolution must be from 2 to 4096, got {resolution}"
        )));
    }
    if !(margin.is_finite() && (0.0..=10.0).contains(&margin) && offset.is_finite()) {
        return Err(QueryError::Invalid(format!(
            "margin must be from 0 to 10 and the offset finite (got margin {margin}, offset {offset})"
        )));
    }
    check_query_memory(resolution * resolution, "use a lower resolution")?;
    let b = grown(bounds, margin);
    let (u_axis, v_axis) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut origin = b.min;
    origin[axis] = offset;
    let mut u = DVec3::ZERO;
    u[u_axis] = b.max[u_axis] - b.min[u_axis];
    let mut v = DVec3::ZERO;
    v[v_axis] = b.max[v_axis] - b.min[v_axis];
    let step = 1.0 / (resolution - 1) as f64;
    let points = (0..resolution)
        .flat_map(|j| {
            (0..resolution).map(move |i| origin + u * (i as f64 * step) + v * (j as f64 * step))
        })
        .collect();
    Ok((points, origin, u, v))
}

/// An `n × n × n` grid over the box grown by `margin` × diagonal (x fastest).
pub fn grid_queries(bounds: &Aabb, n: usize, margin: f64) -> Result<Vec<DVec3>, QueryError> {
    if !(2..=512).contains(&n) {
        return Err(QueryError::Invalid(format!(
            "the grid size must be from 2 to 512, got {n}"
        )));
    }
    if !(margin.is_finite() && (0.0..=10.0).contains(&margin)) {
        return Err(QueryError::Invalid(format!(
            "margin must be from 0 to 10, got {margin}"
        )));
    }
    check_query_memory(n * n * n, "use a smaller grid")?;
    let b = grown(bounds, margin);
    let d = (b.max - b.min) / (n - 1) as f64;
    Ok((0..n)
        .flat_map(|k| {
            (0..n).flat_map(move |j| {
                (0..n).map(move |i| b.min + d * DVec3::new(i as f64, j as f64, k as f64))
            })
        })
        .collect())
}

/// The largest query coordinate magnitude accepted from a file: squared distances stay
/// finite.
pub const MAX_COORDINATE: f64 = 1e150;

/// A value as an error message quotes it: at most 40 characters, then how long it is
/// (a 60 MB field is not echoed whole).
fn shown_value(text: &str) -> String {
    const SHOWN: usize = 40;
    match text.char_indices().nth(SHOWN) {
        None => text.to_owned(),
        Some((end, _)) => format!("{}… ({} bytes)", &text[..end], text.len()),
    }
}

/// Points from a CSV file whose header has `x`, `y` and `z` columns (others ignored),
/// each coordinate finite and within ±[`MAX_COORDINATE`].
pub fn read_points_csv(path: &Path) -> Result<Vec<DVec3>, QueryError> {
    let name = path.display().to_string();
    let file = crate::open_file(path).map_err(|source| QueryError::Io {
        path: name.clone(),
        source,
    })?;
    // Streamed through the text guard: a binary or endless file is refused at its
    // first bad line instead of being read into memory.
    // No quoting: a points file is numbers, and a quoted field may span lines, which
    // the guard's line cap cannot bound (a file that opens a quote and streams short
    // lines grew one record until memory ran out). A quote is then a character, and
    // the number it is part of is refused.
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .quoting(false)
        .from_reader(crate::mesh::text::TextGuard::new(file));
    // A csv error: the guard's verdict with its line, or the parser's.
    let parse_error = |e: csv::Error, fallback_line: usize| {
        if let csv::ErrorKind::Io(io) = e.kind()
            && let Some(not_text) = crate::mesh::text::NotText::of(io)
        {
            return QueryError::Parse {
                path: name.clone(),
                line: not_text.line,
                message: not_text.reason.clone(),
            };
        }
        QueryError::Parse {
            path: name.clone(),
            line: e.position().map_or(fallback_line, |p| p.line() as usize),
            message: e.to_string(),
        }
    };
    let headers = reader.headers().map_err(|e| parse_error(e, 1))?.clone();
    let column = |c: &str| {
        headers
            .iter()
            .position(|h| h == c)
            .ok_or_else(|| QueryError::Parse {
                path: name.clone(),
                line: 1,
                message: format!("no `{c}` column: the header must name x, y and z"),
            })
    };
    let (xi, yi, zi) = (column("x")?, column("y")?, column("z")?);
    let mut points = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| parse_error(e, row + 2))?;
        let line = record.position().map_or(row + 2, |p| p.line() as usize);
        let mut xyz = [0.0; 3];
        for (slot, i) in xyz.iter_mut().zip([xi, yi, zi]) {
            let text = record.get(i).unwrap_or("");
            let value = text
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| QueryError::Parse {
                    path: name.clone(),
                    line,
                    message: format!("`{}` is not a finite number", shown_value(text)),
                })?;
            if value.abs() > MAX_COORDINATE {
                return Err(QueryError::Parse {
                    path: name.clone(),
                    line,
                    message: format!(
                        "`{}` is too large: coordinates must be within ±{MAX_COORDINATE:e} (squared distances would overflow)",
                        shown_value(text)
                    ),
                });
            }
            *slot = value;
        }
        // The file is capped in lines' length, not in their number: check the budget
        // as the points grow (every 2²⁰ of them).
        if points.len() % (1 << 20) == 0 && !points.is_empty() {
            check_query_memory(
                points.len(),
                &format!("query fewer points than {name} holds"),
            )?;
        }
        points.push(DVec3::from_array(xyz));
    }
    if points.is_empty() {
        return Err(QueryError::Parse {
            path: name,
            line: 1,
            message: "no points".into(),
        });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_surface_points_lie_within_the_band() {
        // On the cube of side 2 (diagonal 2√3), every point is within the band of a
        // face plane and inside the face's square.
        let cube = crate::mesh::procedural::cube();
        let band = 0.01;
        let reach = band * cube.bounding_box().diagonal();
        let q = near_surface_queries(&cube, 2000, band, 7);
        assert_eq!(q.len(), 2000);
        let mut off_surface = 0;
        for p in &q {
            let m = p.abs();
            // Distance to the cube's surface: |max coordinate − 1| for points near a face.
            let gap = (m.max_element() - 1.0).abs();
            assert!(
                gap <= reach * (1.0 + 1e-12),
                "{p} is {gap} off, band {reach}"
            );
            assert!(m.min_element() <= 1.0 + 1e-12, "{p}");
            off_surface += usize::from(gap > 0.1 * reach);
        }
        // Offsets are uniform in the band: about 90 % beyond a tenth of it.
        assert!(off_surface > 1600, "{off_surface}");
        assert_eq!(q, near_surface_queries(&cube, 2000, band, 7));
    }

    #[test]
    fn plane_and_grid_shapes() {
        let b = Aabb::from_points(&[DVec3::splat(-1.0), DVec3::ONE]);
        let (p, origin, u, v) = plane_queries(&b, 1, 0.0, 3, 0.0).unwrap();
        assert_eq!(p.len(), 9);
        assert_eq!(origin, DVec3::new(-1.0, 0.0, -1.0));
        assert_eq!(
            (u, v),
            (DVec3::new(0.0, 0.0, 2.0), DVec3::new(2.0, 0.0, 0.0))
        );
        assert!(p.iter().all(|q| q.y == 0.0));
        assert_eq!(grid_queries(&b, 4, 0.1).unwrap().len(), 64);
        assert!(plane_queries(&b, 3, 0.0, 3, 0.0).is_err());
        assert!(plane_queries(&b, 0, 0.0, 1, 0.0).is_err());
        assert!(grid_queries(&b, 1000, 0.0).is_err());
    }

    #[test]
    fn csv_points_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("q.csv");
        std::fs::write(&p, "id,x,y,z\n1,0,0,0\n2, 1.5 ,2,3\n").unwrap();
        assert_eq!(read_points_csv(&p).unwrap()[1], DVec3::new(1.5, 2.0, 3.0));
        std::fs::write(&p, "x,y\n1,2\n").unwrap();
        assert!(
            read_points_csv(&p)
                .unwrap_err()
                .to_string()
                .contains("no `z` column")
        );
        std::fs::write(&p, "x,y,z\n1,2,3\n1,2,-1e200\n").unwrap();
        let e = read_points_csv(&p).unwrap_err().to_string();
        assert!(e.contains("q.csv:3") && e.contains("too large"), "{e}");
        std::fs::write(&p, "x,y,z\n1,2,3\n1,nan,3\n").unwrap();
        assert!(
            read_points_csv(&p)
                .unwrap_err()
                .to_string()
                .contains("q.csv:3")
        );
    }
}
