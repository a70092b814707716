//! Spatial indices: a bounding volume hierarchy over triangles ([`Bvh`]) and a kd-tree
//! over vertices ([`VertexKdTree`], kiddo).

mod bvh;
mod kdtree;

pub use bvh::{Bvh, BvhNode, ClosestHit};
pub use kdtree::VertexKdTree;
