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

use super::text::{Lines, NotText};
use super::trimesh::MAX_INPUT_COORDINATE;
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

/// Reads an OBJ file (see the module docs for what is kept and how), streaming: a file
/// that is not text (a NUL byte, a line over a megabyte: `/dev/zero`, a binary file) is
/// refused at its first bad line, never read into memory.
pub fn read_obj(path: &Path) -> Result<TriMesh, MeshError> {
    let io_error = |source| MeshError::Io {
        path: path.to_owned(),
        source,
    };
    let file = crate::open_file(path).map_err(io_error)?;
    let mut lines = Lines::new(file);
    let mut parser = ObjParser::new(path);
    // A file's size says nothing of a FIFO's or a device's: the budget is checked as
    // the mesh grows, each time it has 2^20 more vertices and faces (one `f` line of a
    // megabyte fans into half a million triangles).
    let mut next_check = 1 << 20;
    loop {
        match lines.next_line() {
            Ok(Some((line_no, raw))) => {
                parser.line(line_no, raw)?;
                let grown = parser.positions.len() + parser.faces.len();
                if grown >= next_check {
                    parser.check_memory(line_no)?;
                    next_check = grown + (1 << 20);
                }
            }
            Ok(None) => break,
            Err(e) => {
                return Err(match NotText::of(&e) {
                    Some(not_text) => MeshError::Parse {
                        path: path.to_owned(),
                        line: not_text.line,
                        message: not_text.reason.clone(),
                    },
                    None => io_error(e),
                });
            }
        }
    }
    parser.finish()
}

/// Parses OBJ text; `path` is only used in error messages.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<TriMesh, MeshError> {
    let mut lines = Lines::new(bytes);
    let mut parser = ObjParser::new(path);
    // The budget as in `read_obj`: a file the web page was handed may be any size.
    let mut next_check = 1 << 20;
    while let Some((line_no, raw)) = lines.next_line().map_err(|e| MeshError::Parse {
        path: path.to_owned(),
        line: NotText::of(&e).map_or(0, |n| n.line),
        message: NotText::of(&e).map_or_else(|| e.to_string(), |n| n.reason.clone()),
    })? {
        parser.line(line_no, raw)?;
        let grown = parser.positions.len() + parser.faces.len();
        if grown >= next_check {
            parser.check_memory(line_no)?;
            next_check = grown + (1 << 20);
        }
    }
    parser.finish()
}

/// Bytes a face costs once read: its indices and line, the mesh, and the health
/// report's edge maps (130 MB measured for `info` on a 466,720-face mesh).
pub const MESH_BYTES_PER_FACE: u64 = 300;

/// Bytes a vertex costs once read, beside its faces (a vertex with no face: a point
/// cloud).
pub const MESH_BYTES_PER_VERTEX: u64 = 60;

/// The state of a parse, one line at a time.
struct ObjParser<'a> {
    path: &'a Path,
    positions: Vec<DVec3>,
    /// Triangles with 1-based-resolved indices, and the line each came from, checked
    /// against the final vertex count (a face may name a vertex defined further down).
    faces: Vec<[u32; 3]>,
    face_lines: Vec<u32>,
    polygon: Vec<i64>,
}

impl<'a> ObjParser<'a> {
    fn new(path: &'a Path) -> Self {
        Self {
            path,
            positions: Vec::new(),
            faces: Vec::new(),
            face_lines: Vec::new(),
            polygon: Vec::new(),
        }
    }

    /// Refuses a mesh grown past the memory budget by `line` ([`MESH_BYTES_PER_FACE`]
    /// and [`MESH_BYTES_PER_VERTEX`]).
    fn check_memory(&self, line: usize) -> Result<(), MeshError> {
        let bytes = crate::bytes_for(self.faces.len(), MESH_BYTES_PER_FACE, 0).saturating_add(
            crate::bytes_for(self.positions.len(), MESH_BYTES_PER_VERTEX, 0),
        );
        crate::check_memory(
            || {
                format!(
                    "the mesh read so far ({} vertices, {} faces)",
                    self.positions.len(),
                    self.faces.len()
                )
            },
            bytes,
            "use a smaller mesh (is the file endless, a pipe or a device?)",
        )
        .map_err(|e| self.error(line, e.to_string()))
    }

    fn error(&self, line: usize, message: String) -> MeshError {
        MeshError::Parse {
            path: self.path.to_owned(),
            line,
            message,
        }
    }

    /// One line of the file (without its line end).
    fn line(&mut self, line_no: usize, raw: &[u8]) -> Result<(), MeshError> {
        // The UTF-8 byte-order mark of the first line.
        let raw = if line_no == 1 {
            raw.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(raw)
        } else {
            raw
        };
        // Comments are cut off before decoding: exporters write them in any encoding.
        let code = raw.split(|&b| b == b'#').next().unwrap_or(&[]);
        let text = std::str::from_utf8(code).map_err(|_| MeshError::NotText {
            path: self.path.to_owned(),
            line: line_no,
        })?;
        let text = text.trim();
        if text.is_empty() {
            return Ok(());
        }
        let mut tokens = text.split_ascii_whitespace();
        let keyword = tokens.next().unwrap_or("");
        match keyword {
            "v" => {
                let mut xyz = [0.0; 3];
                for (axis, slot) in xyz.iter_mut().enumerate() {
                    let token = tokens.next().ok_or_else(|| {
                        self.error(
                            line_no,
                            format!("vertex has {axis} coordinate(s); a `v` line needs x y z"),
                        )
                    })?;
                    let value: f64 = token.parse().map_err(|_| {
                        self.error(
                            line_no,
                            format!("vertex coordinate `{token}` is not a number"),
                        )
                    })?;
                    if !value.is_finite() {
                        return Err(self.error(
                            line_no,
                            format!(
                                "vertex coordinate `{token}` is not finite; every coordinate must be a finite number"
                            ),
                        ));
                    }
                    if value.abs() > MAX_INPUT_COORDINATE {
                        return Err(self.error(
                            line_no,
                            format!(
                                "vertex coordinate `{token}` is too large: coordinates must be within ±{MAX_INPUT_COORDINATE:e}, as geolab computes up to fifth powers of them (moments of inertia) and products of those; scale the mesh down"
                            ),
                        ));
                    }
                    *slot = value;
                }
                // After x y z: nothing, a weight w, or a colour r g b; all numbers.
                let rest: Vec<&str> = tokens.collect();
                if !matches!(rest.len(), 0 | 1 | 3)
                    || rest.iter().any(|t| t.parse::<f64>().is_err())
                {
                    let shown: String = rest.join(" ").chars().take(40).collect();
                    return Err(self.error(
                        line_no,
                        format!(
                            "a `v` line takes x y z, optionally a weight (x y z w) or a colour (x y z r g b); after the coordinates it has `{shown}`"
                        ),
                    ));
                }
                self.positions.push(DVec3::from_array(xyz));
            }
            "f" => {
                self.polygon.clear();
                for token in tokens {
                    let index_text = token.split('/').next().unwrap_or("");
                    let index: i64 = index_text.parse().map_err(|_| {
                        self.error(line_no, format!("face index `{token}` is not an integer"))
                    })?;
                    let resolved = match index {
                        0 => {
                            return Err(self.error(
                                line_no,
                                "face index 0: OBJ indices start at 1 (or count back from -1)"
                                    .into(),
                            ));
                        }
                        // Negative indices count back from the last vertex read so far.
                        i if i < 0 => self.positions.len() as i64 + i + 1,
                        i => i,
                    };
                    if resolved < 1 {
                        return Err(self.error(
                            line_no,
                            format!(
                                "face index {index} points before the first vertex ({} vertices read so far)",
                                self.positions.len()
                            ),
                        ));
                    }
                    self.polygon.push(resolved);
                }
                if self.polygon.len() < 3 {
                    return Err(self.error(
                        line_no,
                        format!(
                            "face has {} vertex index(es); a face needs at least 3",
                            self.polygon.len()
                        ),
                    ));
                }
                let line32 = u32::try_from(line_no).unwrap_or(u32::MAX);
                for k in 1..self.polygon.len() - 1 {
                    let tri = [self.polygon[0], self.polygon[k], self.polygon[k + 1]];
                    let mut out = [0u32; 3];
                    for (slot, &i) in out.iter_mut().zip(&tri) {
                        *slot = u32::try_from(i - 1).map_err(|_| {
                            self.error(line_no, format!("face index {i} is too large"))
                        })?;
                    }
                    self.faces.push(out);
                    self.face_lines.push(line32);
                }
            }
            k if IGNORED_STATEMENTS.contains(&k) => {}
            other => {
                let shown: String = other.chars().take(24).collect();
                return Err(self.error(
                    line_no,
                    format!(
                        "unknown statement `{shown}`: this does not look like an OBJ file (expected lines such as `v x y z` and `f i j k`)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The mesh, once every line was read.
    fn finish(self) -> Result<TriMesh, MeshError> {
        let vertex_count = self.positions.len();
        for (face, line) in self.faces.iter().zip(&self.face_lines) {
            if let Some(&bad) = face.iter().find(|&&i| i as usize >= vertex_count) {
                return Err(self.error(
                    *line as usize,
                    format!(
                        "face index {} is out of range: the file has {vertex_count} vertices",
                        u64::from(bad) + 1
                    ),
                ));
            }
        }
        let Self {
            path,
            positions,
            faces,
            ..
        } = self;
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
        assert!(
            err.to_string().contains("t.obj:2") && err.to_string().contains("NUL"),
            "{err}"
        );
        let err = parse_obj(b"v 0 0 0\n\xff\xfe\n", Path::new("t.obj")).unwrap_err();
        assert!(matches!(err, MeshError::NotText { line: 2, .. }), "{err}");
        // Vertex lines take 3, 4 (a weight) or 6 (a colour) numbers, nothing else.
        for bad in [
            "v 0 0 0 garbage",
            "v 0 0 0 1 0 0 v 5 5 5",
            "v 0 0 0 1 2",
            "v 1 2 3 4 5 6 7",
        ] {
            let e = error_text(&format!("v 1 1 1\n{bad}\nf 1 2 2\n"));
            assert!(e.contains("t.obj:2") && e.contains("colour"), "{bad}: {e}");
        }
        for good in ["v 0 0 0 1", "v 0 0 0 0.5 0.2 0.9"] {
            parse(&format!("{good}\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")).unwrap();
        }
    }

    #[test]
    fn lone_carriage_returns_end_lines() {
        let mesh = parse("v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r").unwrap();
        assert_eq!((mesh.vertex_count(), mesh.face_count()), (3, 1));
        let e = error_text("v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 9\r");
        assert!(e.contains("t.obj:4"), "{e}");
    }

    #[test]
    fn endless_or_binary_files_are_refused_at_once() {
        // /dev/zero is an endless run of NUL bytes: refused on its first line, after
        // reading one buffer, not after filling the memory.
        let zero = Path::new("/dev/zero");
        if zero.exists() {
            let e = read_obj(zero).unwrap_err().to_string();
            assert!(e.contains("/dev/zero:1") && e.contains("NUL"), "{e}");
        }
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
            DVec3::new(std::f64::consts::PI, 1e19, -0.0),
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
