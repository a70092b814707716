//! Spatial indices: a bounding volume hierarchy over triangles ([`Bvh`], with walks
//! that take a caller's node test), a kd-tree over vertices ([`VertexKdTree`], kiddo),
//! and the Morton order that queries visit them in.

mod bvh;
mod kdtree;
mod morton;
mod node;
mod walk;
mod wide;

pub use bvh::{Bvh, ClosestHit, QueryScratch};
pub use kdtree::VertexKdTree;
pub use morton::morton_order;
pub use walk::{NodeValues, PairWalk, WideValues};
