//! Pure functions on triangles, segments and points, knowing no tree: the closest point
//! on a triangle with the feature it lies on (thin and degenerate cases included), a
//! ray–triangle crossing test, the solid angle of a triangle, and the exact
//! triangle–triangle distance. The trees of
//! [`crate::spatial`] walk to the triangles; these functions answer for one.

mod point_triangle;
mod ray_triangle;
mod solid_angle;
mod triangle_triangle;

pub use point_triangle::{
    ClosestPoint, Feature, closest_point_regular, closest_point_thin, closest_point_triangle,
    is_degenerate, is_thin,
};
pub use ray_triangle::ray_crosses_triangle;
pub use solid_angle::{half_solid_angle_parts, solid_angle};
pub use triangle_triangle::{TrianglePair, closest_points_segments, triangle_distance};
