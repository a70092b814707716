//! Wavefront OBJ input and output.
//!
//! Vertex `i` of the result is the `i`-th `v` line of the file, and vertices no face uses
//! are kept. That is why geolab reads OBJ itself rather than through tobj: tobj (4.0)
//! renumbers vertices in order of first use by a face and drops unreferenced ones in
//! every mode (`single_index` true or false), and its errors carry no line number.
//! The tests check this reader against tobj on every shared mesh (same triangles, up to
//! that renumbering). Polygons are triangulated as fans (`a b c d` → `a b c`, `a c d`),
//! as tobj's `triangulate` does; `vt`/`vn` indices and every non-geometry statement
//! (groups, materials, smoothing groups, lines, points) are read past.

use std::io::Write;
use std::path::Path;

use crate::atomic::write_atomic;
use crate::math::DVec3;

use super::{MeshError, TriMesh};

/// OBJ statements that are valid but carry nothing geolab uses.
const IGNORED_STATEMENTS: &[&str] = &[
    "vt",
    "vn",
    "vp",
    "o",
    "g",
    "s",
    "usemtl",
    "mtllib",
    "l",
    "p",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "mg",
    "bevel",
    "c_interp",
    "d_interp",
    "lod",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "maplib",
    "usemap",
];

/// Reads an OBJ file (see the module docs for what is kept and how).
pub fn read_obj(path: &Path) -> Result<TriMesh, MeshError> {
    let bytes = std::fs::read(path).map_err(|source| MeshError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_obj(&bytes, path)
}

/// Parses OBJ text; `path` is only used in error messages.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<TriMesh, MeshError> {
    let parse_error = |line: usize, message: String| MeshError::Parse {
        path: path.to_owned(),
        line,
        message,
    };
    let mut positions: Vec<DVec3> = Vec::new();
    // Triangles with 1-based-resolved indices, and the line each came from, checked
    // against the final vertex count (a face may name a vertex defined further down).
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut face_lines: Vec<u32> = Vec::new();
    let mut polygon: Vec<i64> = Vec::new();

    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes); // UTF-8 byte-order mark
    for (line_index, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_index + 1;
        // Comments are cut off before decoding: exporters write them in any encoding.
        let code = raw.split(|&b| b == b'#').next().unwrap_or(&[]);
        let text = std::str::from_utf8(code).map_err(|_| MeshError::NotText {
            path: path.to_owned(),
            line: line_no,
        })?;
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        let mut tokens = text.split_ascii_whitespace();
        let keyword = tokens.next().unwrap_or("");
        match keyword {
            "v" => {
                let mut xyz = [0.0; 3];
                for (axis, slot) in xyz.iter_mut().enumerate() {
                    let token = tokens.next().ok_or_else(|| {
                        parse_error(
                            line_no,
                            format!("vertex has {axis} coordinate(s); a `v` line needs x y z"),
                        )
                    })?;
                    let value: f64 = token.parse().map_err(|_| {
                        parse_error(
                            line_no,
                            format!("vertex coordinate `{token}` is not a number"),
                        )
                    })?;
                    if !value.is_finite() {
                        return Err(parse_error(
                            line_no,
                            format!(
                                "vertex coordinate `{token}` is not finite; every coordinate must be a finite number"
                            ),
                        ));
                    }
                    *slot = value;
                }
                positions.push(DVec3::from_array(xyz));
            }
            "f" => {
                polygon.clear();
                for token in tokens {
                    let index_text = token.split('/').next().unwrap_or("");
                    let index: i64 = index_text.parse().map_err(|_| {
                        parse_error(line_no, format!("face index `{token}` is not an integer"))
                    })?;
                    let resolved = match index {
                        0 => {
                            return Err(parse_error(
                                line_no,
                                "face index 0: OBJ indices start at 1 (or count back from -1)"
                                    .into(),
                            ));
                        }
                        // Negative indices count back from the last vertex read so far.
                        i if i < 0 => positions.len() as i64 + i + 1,
                        i => i,
                    };
                    if resolved < 1 {
                        return Err(parse_error(
                            line_no,
                            format!(
                                "face index {index} points before the first vertex ({} vertices read so far)",
                                positions.len()
                            ),
                        ));
                    }
                    polygon.push(resolved);
                }
                if polygon.len() < 3 {
                    return Err(parse_error(
                        line_no,
                        format!(
                            "face has {} vertex index(es); a face needs at least 3",
                            polygon.len()
                        ),
                    ));
                }
                let line32 = u32::try_from(line_no).unwrap_or(u32::MAX);
                for k in 1..polygon.len() - 1 {
                    let tri = [polygon[0], polygon[k], polygon[k + 1]];
                    let mut out = [0u32; 3];
                    for (slot, &i) in out.iter_mut().zip(&tri) {
                        *slot = u32::try_from(i - 1).map_err(|_| {
                            parse_error(line_no, format!("face index {i} is too large"))
                        })?;
                    }
                    faces.push(out);
                    face_lines.push(line32);
                }
            }
            k if IGNORED_STATEMENTS.contains(&k) => {}
            other => {
                let shown: String = other.chars().take(24).collect();
                return Err(parse_error(
                    line_no,
                    format!(
                        "unknown statement `{shown}`: this does not look like an OBJ file (expected lines such as `v x y z` and `f i j k`)"
                    ),
                ));
            }
        }
    }

    let vertex_count = positions.len();
    for (face, line) in faces.iter().zip(&face_lines) {
        if let Some(&bad) = face.iter().find(|&&i| i as usize >= vertex_count) {
            return Err(parse_error(
                *line as usize,
                format!(
                    "face index {} is out of range: the file has {vertex_count} vertices",
                    u64::from(bad) + 1
                ),
            ));
        }
    }
    if faces.is_empty() {
        return Err(MeshError::NoFaces {
            path: path.to_owned(),
            vertices: vertex_count,
        });
    }
    TriMesh::new(positions, faces).map_err(|e| match e {
        MeshError::NoFaces { vertices, .. } => MeshError::NoFaces {
            path: path.to_owned(),
            vertices,
        },
        other => other,
    })
}

/// Writes `mesh` as OBJ: one `v` line per vertex in the mesh's order, printed with
/// Rust's shortest round-trip formatting (reading it back gives the same f64 bits), and
/// one `f` line per triangle. The write is atomic.
pub fn write_obj(path: &Path, mesh: &TriMesh) -> Result<(), MeshError> {
    write_atomic(path, |w| write_obj_to(w, mesh)).map_err(|source| MeshError::Write {
        path: path.to_owned(),
        source,
    })
}

fn write_obj_to(w: &mut dyn Write, mesh: &TriMesh) -> std::io::Result<()> {
    writeln!(
        w,
        "# geolab: {} vertices, {} faces",
        mesh.vertex_count(),
        mesh.face_count()
    )?;
    for p in mesh.positions() {
        writeln!(w, "v {} {} {}", Coord(p.x), Coord(p.y), Coord(p.z))?;
    }
    for [a, b, c] in mesh.faces() {
        writeln!(w, "f {} {} {}", a + 1, b + 1, c + 1)?;
    }
    Ok(())
}

/// Shortest round-trip text of an f64: plain digits in the usual range, exponent
/// notation for very small or large magnitudes (so 1e-300 is not 300 zeros).
pub(crate) struct Coord(pub f64);

impl std::fmt::Display for Coord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1e-5..1e16).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<TriMesh, MeshError> {
        parse_obj(text.as_bytes(), Path::new("t.obj"))
    }

    fn error_text(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn keeps_file_order_and_unreferenced_vertices() {
        let m = parse("v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 4 3 2\n").unwrap();
        assert_eq!(m.vertex_count(), 4);
        assert_eq!(m.positions()[0], DVec3::splat(9.0));
        assert_eq!(m.faces(), &[[3, 2, 1]]);
    }

    #[test]
    fn triangulates_polygons_as_fans_and_reads_slashes_and_negatives() {
        let m = parse(
            "# quad\no a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3//1 4\ng b\nf -4 -3 -2\n",
        )
        .unwrap();
        assert_eq!(m.faces(), &[[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
    }

    #[test]
    fn errors_name_the_line_and_the_problem() {
        let e = error_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
        assert!(e.contains("t.obj:4") && e.contains("out of range"), "{e}");
        let e = error_text("v 0 0 0\nv 1 nan 0\n");
        assert!(e.contains("t.obj:2") && e.contains("not finite"), "{e}");
        let e = error_text("v 0 0 0\nv 1 1e999 0\n");
        assert!(e.contains("t.obj:2") && e.contains("not finite"), "{e}");
        let e = error_text("v 0 0\n");
        assert!(e.contains("t.obj:1") && e.contains("x y z"), "{e}");
        let e = error_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
        assert!(e.contains("t.obj:4") && e.contains("start at 1"), "{e}");
        let e = error_text("v 0 0 0\nf 1 1\n");
        assert!(e.contains("at least 3"), "{e}");
        let e = error_text("ply\nformat ascii 1.0\n");
        assert!(
            e.contains("t.obj:1") && e.contains("does not look like an OBJ"),
            "{e}"
        );
        let e = error_text("v 0 0 0\nv 1 0 0\n");
        assert!(e.contains("no faces"), "{e}");
        let err = parse_obj(b"v 0 0 0\n\xff\xfe\x00\n", Path::new("t.obj")).unwrap_err();
        assert!(matches!(err, MeshError::NotText { line: 2, .. }), "{err}");
    }

    #[test]
    fn latin1_comments_and_a_byte_order_mark_are_fine() {
        let m = parse_obj(
            b"\xEF\xBB\xBF# Cr\xe9\xe9 par Blender\nv 0 0 0 # coin\xe9\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            Path::new("t.obj"),
        )
        .unwrap();
        assert_eq!(m.vertex_count(), 3);
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let positions = vec![
            DVec3::new(0.1, 1.0 / 3.0, -2.5e-300),
            DVec3::new(std::f64::consts::PI, 1e21, -0.0),
            DVec3::new(123_456.789_012_345_68, 5e-324, 7.0),
        ];
        let m = TriMesh::new(positions, vec![[0, 1, 2]]).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.obj");
        write_obj(&p, &m).unwrap();
        let back = read_obj(&p).unwrap();
        for (a, b) in m.positions().iter().zip(back.positions()) {
            for k in 0..3 {
                assert_eq!(a[k].to_bits(), b[k].to_bits());
            }
        }
        assert_eq!(back.faces(), m.faces());
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = read_obj(Path::new("/no/such/file.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/no/such/file.obj"), "{e}");
    }
}
