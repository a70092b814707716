//! Triangle meshes: the validated [`TriMesh`], OBJ/PLY input and output, topology and
//! health checks, measures (volume, area) and the procedural `builtin:` meshes.
//!
//! Convention: faces are counter-clockwise seen from outside, so the signed volume of a
//! closed, outward-oriented mesh is positive.

mod error;
mod measure;
mod obj;
mod ply;
pub mod procedural;
mod source;
pub mod text;
mod topology;
mod trimesh;

pub use error::MeshError;
pub use measure::{
    area, area_of, centroid, centroid_of, face_area, mean_edge_length, signed_volume, vertex_mean,
    volume_of,
};
pub use obj::{parse_obj, read_obj, write_obj};
pub use ply::write_ply;
pub use source::{BUILTIN_PREFIX, load_mesh};
pub use topology::{HealthReport, Topology, component_roots, health_report};
pub use trimesh::{MAX_COORDINATE, MAX_INPUT_COORDINATE, TriMesh};
