//! Spatial indices: a bounding volume hierarchy over triangles ([`Bvh`]) and a kd-tree
//! over vertices ([`VertexKdTree`], kiddo).

mod bvh;
mod kdtree;
mod wide;

pub use bvh::{Bvh, BvhNode, ClosestHit, QueryScratch};
pub use kdtree::VertexKdTree;
pub use wide::WideSlot;
