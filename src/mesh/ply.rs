//! ASCII PLY output with per-vertex scalar properties (e.g. |δ|, signed distance), which
//! MeshLab, ParaView and Blender read as vertex attributes.

use std::io::Write;
use std::path::Path;

use crate::atomic::write_atomic;

use super::obj::Coord;
use super::{MeshError, TriMesh};

/// Writes `mesh` as ASCII PLY with one `double` vertex property per entry of `scalars`
/// (`(name, values)`, one value per vertex, #V). The write is atomic.
///
/// Property names must be non-empty ASCII letters, digits and `_`, and differ from
/// `x`, `y`, `z`.
pub fn write_ply(path: &Path, mesh: &TriMesh, scalars: &[(&str, &[f64])]) -> Result<(), MeshError> {
    let invalid = |message: String| MeshError::Write {
        path: path.to_owned(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, message),
    };
    for (name, values) in scalars {
        let valid_name = !name.is_empty()
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !["x", "y", "z"].contains(name);
        if !valid_name {
            return Err(invalid(format!(
                "PLY property name `{name}` must be letters, digits or `_` and not x/y/z"
            )));
        }
        if values.len() != mesh.vertex_count() {
            return Err(invalid(format!(
                "PLY property `{name}` has {} values for {} vertices",
                values.len(),
                mesh.vertex_count()
            )));
        }
    }
    write_atomic(path, |w| write_ply_to(w, mesh, scalars)).map_err(|source| MeshError::Write {
        path: path.to_owned(),
        source,
    })
}

fn write_ply_to(
    w: &mut dyn Write,
    mesh: &TriMesh,
    scalars: &[(&str, &[f64])],
) -> std::io::Result<()> {
    writeln!(w, "ply\nformat ascii 1.0\ncomment written by geolab")?;
    writeln!(w, "element vertex {}", mesh.vertex_count())?;
    writeln!(w, "property double x\nproperty double y\nproperty double z")?;
    for (name, _) in scalars {
        writeln!(w, "property double {name}")?;
    }
    writeln!(w, "element face {}", mesh.face_count())?;
    writeln!(w, "property list uchar int vertex_indices\nend_header")?;
    for (i, p) in mesh.positions().iter().enumerate() {
        write!(w, "{} {} {}", Coord(p.x), Coord(p.y), Coord(p.z))?;
        for (_, values) in scalars {
            write!(w, " {}", Coord(values[i]))?;
        }
        writeln!(w)?;
    }
    for [a, b, c] in mesh.faces() {
        writeln!(w, "3 {a} {b} {c}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DVec3;

    #[test]
    fn writes_header_scalars_and_faces() {
        let m = TriMesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]]).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.ply");
        write_ply(&p, &m, &[("delta_norm", &[0.5, 1.0, 2.0])]).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("element vertex 3\n"));
        assert!(text.contains("property double delta_norm\n"));
        assert!(text.contains("\n1 0 0 1\n"));
        assert!(text.ends_with("3 0 1 2\n"));
        assert!(write_ply(&p, &m, &[("bad name", &[0.0; 3])]).is_err());
        assert!(write_ply(&p, &m, &[("short", &[0.0; 2])]).is_err());
    }
}
