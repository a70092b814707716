//! CPU-side geometry for the GPU: a [`Scene`] of f64 plain data turned into f32
//! vertex and index arrays with colours from the colour map. Built only when the
//! scene or the colour settings change.

use crate::lessons::{Scene, VertexScalars};
use crate::math::{Aabb, DVec3};
use crate::mesh::{Topology, TriMesh};
use crate::report::colormap::{self, Colormap};

/// One vertex as the shader reads it (40 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    /// Position (body frame).
    pub position: [f32; 3],
    /// Unit normal (body frame).
    pub normal: [f32; 3],
    /// sRGB colour and alpha.
    pub color: [f32; 4],
}

impl GpuVertex {
    /// All zeros.
    pub const ZERO: Self = Self {
        position: [0.0; 3],
        normal: [0.0; 3],
        color: [0.0; 4],
    };
}

/// One drawable.
#[derive(Debug, Clone)]
pub struct GeometryObject {
    /// Vertices.
    pub vertices: Vec<GpuVertex>,
    /// Triangle indices (3 per face); empty for lines.
    pub triangles: Vec<u32>,
    /// Edge indices (2 per edge) for the wireframe.
    pub edges: Vec<u32>,
    /// Whether `vertices` are pairs of line end points.
    pub is_lines: bool,
    /// Drawn filled whatever the solid / wireframe / points toggles say (planes of
    /// samples: their colours are the data).
    pub always_filled: bool,
    /// Index into `Scene::meshes` whose pose this object follows.
    pub scene_mesh: Option<usize>,
    /// Lines drawn over everything else (arrows at a contact).
    pub on_top: bool,
    /// The times `[from, to]` (seconds on the timeline) between which it is drawn;
    /// None: always.
    pub shown_between: Option<[f64; 2]>,
    /// Placement when no animation moves it.
    pub world_from_body: glam::Mat4,
}

impl Default for GeometryObject {
    fn default() -> Self {
        Self {
            vertices: Vec::new(),
            triangles: Vec::new(),
            edges: Vec::new(),
            is_lines: false,
            always_filled: false,
            scene_mesh: None,
            on_top: false,
            shown_between: None,
            world_from_body: glam::Mat4::IDENTITY,
        }
    }
}

/// Everything to upload, and what the colour bar shows.
#[derive(Debug, Clone, Default)]
pub struct SceneGeometry {
    /// Drawables in order.
    pub objects: Vec<GeometryObject>,
    /// Which object is the axes (toggled with `A`).
    pub axes_object: Option<usize>,
    /// Bounds of the scene (for fit-to-view).
    pub bounds: Option<Aabb>,
    /// The colour bar: name, range, map.
    pub colorbar: Option<(String, (f64, f64), Colormap)>,
    /// A point and the unit normal of the first plane of samples (where the lesson's
    /// mesh can be cut open).
    pub cut_plane: Option<([f32; 3], [f32; 3])>,
    /// What the arrows and lines are, in their colours (the view's legend), each with
    /// the index of its object and its time window.
    pub legend: Vec<LegendEntry>,
}

/// One line of the view's legend: a set of arrows or lines, named, in its colour.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// The set's name.
    pub name: String,
    /// Its colour (sRGB).
    pub color: [f32; 3],
    /// When it is drawn (None: always).
    pub shown_between: Option<[f64; 2]>,
}

/// Display settings that change the geometry (not just the camera).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometrySettings {
    /// Multiplier on each arrow set's own scale.
    pub arrow_scale: f64,
    /// Colour of meshes without scalars (sRGB).
    pub base_color: [f32; 3],
}

impl Default for GeometrySettings {
    fn default() -> Self {
        Self {
            arrow_scale: 1.0,
            base_color: [0.78, 0.74, 0.68],
        }
    }
}

fn f32x3(p: DVec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// Area-weighted vertex normals (a unit vector, or zero for an isolated vertex).
fn vertex_normals(mesh: &TriMesh) -> Vec<DVec3> {
    let mut normals = vec![DVec3::ZERO; mesh.vertex_count()];
    for (f, &[a, b, c]) in mesh.faces().iter().enumerate() {
        let [p0, p1, p2] = mesh.triangle(f);
        let n = (p1 - p0).cross(p2 - p0);
        for v in [a, b, c] {
            normals[v as usize] += n;
        }
    }
    normals.iter().map(|n| n.normalize_or_zero()).collect()
}

fn scalar_colors(scalars: &VertexScalars) -> (Vec<[f32; 3]>, (f64, f64), Colormap) {
    let map = if scalars.is_signed {
        Colormap::Diverging
    } else {
        Colormap::Viridis
    };
    let range = colormap::value_range(&scalars.values, scalars.is_signed);
    let colors = scalars
        .values
        .iter()
        .map(|&v| colormap::color(map, v, range))
        .collect();
    (colors, range, map)
}

fn mesh_object(
    mesh: &TriMesh,
    colors: &dyn Fn(usize) -> [f32; 3],
    scene_mesh: Option<usize>,
) -> GeometryObject {
    let normals = vertex_normals(mesh);
    let vertices = mesh
        .positions()
        .iter()
        .zip(&normals)
        .enumerate()
        .map(|(i, (p, n))| {
            let [r, g, b] = colors(i);
            GpuVertex {
                position: f32x3(*p),
                normal: f32x3(*n),
                color: [r, g, b, 1.0],
            }
        })
        .collect();
    let edges = Topology::new(mesh)
        .edges
        .iter()
        .flatten()
        .copied()
        .collect();
    GeometryObject {
        vertices,
        triangles: mesh.faces().iter().flatten().copied().collect(),
        edges,
        scene_mesh,
        ..GeometryObject::default()
    }
}

/// The default colours of a vector field's arrows: dark at the tail, bright at the head.
const FIELD_TAIL: [f32; 3] = [0.45, 0.18, 0.02];
const FIELD_HEAD: [f32; 3] = [1.0, 0.62, 0.1];

/// One set of arrows as lines (a shaft and a two-barbed head each), with its legend
/// line.
fn arrow_object(set: &crate::lessons::Arrows, arrow_scale: f64) -> (GeometryObject, LegendEntry) {
    let scale = set.scale * arrow_scale;
    let head = set.color.unwrap_or(FIELD_HEAD);
    // A set with its own colour is drawn in it whole; a field fades towards its tail.
    let tail = set.color.unwrap_or(FIELD_TAIL);
    let (tail, bright) = (
        [tail[0], tail[1], tail[2], 1.0],
        [head[0], head[1], head[2], 1.0],
    );
    let mut object = GeometryObject {
        is_lines: true,
        on_top: set.on_top,
        shown_between: set.shown_between,
        ..Default::default()
    };
    let mut line = |a: DVec3, b: DVec3, ca: [f32; 4], cb: [f32; 4]| {
        for (p, color) in [(a, ca), (b, cb)] {
            object.vertices.push(GpuVertex {
                position: f32x3(p),
                normal: [0.0; 3],
                color,
            });
        }
    };
    for (o, v) in set.origins.iter().zip(&set.vectors) {
        let shaft = *v * scale;
        let tip = *o + shaft;
        line(*o, tip, tail, bright);
        // A head: two short barbs at 25 % of the length, in a plane through the shaft.
        let length = shaft.length();
        if length > 0.0 {
            let side = shaft.any_orthonormal_vector() * (0.12 * length);
            let back = tip - shaft * 0.25;
            line(tip, back + side, bright, bright);
            line(tip, back - side, bright, bright);
        }
    }
    let entry = LegendEntry {
        name: set.name.clone(),
        color: head,
        shown_between: set.shown_between,
    };
    (object, entry)
}

/// Turns a scene into GPU arrays.
pub fn build_geometry(scene: &Scene, settings: &GeometrySettings) -> SceneGeometry {
    let mut out = SceneGeometry::default();
    let mut bounds = Aabb::EMPTY;
    for (index, m) in scene.meshes.iter().enumerate() {
        for p in m.mesh.positions() {
            bounds = bounds.including(m.world_from_body.transform_point3(*p));
        }
        let object = match &m.scalars {
            Some(s) if s.values.len() == m.mesh.vertex_count() => {
                let (colors, range, map) = scalar_colors(s);
                if out.colorbar.is_none() {
                    out.colorbar = Some((s.name.clone(), range, map));
                }
                mesh_object(&m.mesh, &|i| colors[i], Some(index))
            }
            _ => {
                let color = m.color.unwrap_or(settings.base_color);
                mesh_object(&m.mesh, &|_| color, Some(index))
            }
        };
        out.objects.push(GeometryObject {
            world_from_body: m.world_from_body.as_mat4(),
            ..object
        });
    }
    for plane in &scene.planes {
        let [nu, nv] = plane.resolution;
        if nu < 2 || nv < 2 || plane.values.len() != nu * nv {
            continue;
        }
        let map = if plane.is_signed {
            Colormap::Diverging
        } else {
            Colormap::Viridis
        };
        let range = colormap::value_range(&plane.values, plane.is_signed);
        if out.colorbar.is_none() {
            out.colorbar = Some((plane.name.clone(), range, map));
        }
        let normal = f32x3(plane.u.cross(plane.v).normalize_or_zero());
        if out.cut_plane.is_none() && normal != [0.0; 3] {
            out.cut_plane = Some((f32x3(plane.origin), normal));
        }
        let mut object = GeometryObject {
            always_filled: true,
            ..Default::default()
        };
        for j in 0..nv {
            for i in 0..nu {
                let p = plane.origin
                    + plane.u * (i as f64 / (nu - 1) as f64)
                    + plane.v * (j as f64 / (nv - 1) as f64);
                bounds = bounds.including(p);
                let [r, g, b] = colormap::color(map, plane.values[j * nu + i], range);
                object.vertices.push(GpuVertex {
                    position: f32x3(p),
                    normal,
                    color: [r, g, b, 1.0],
                });
            }
        }
        for j in 0..nv - 1 {
            for i in 0..nu - 1 {
                let a = (j * nu + i) as u32;
                let (b, c, d) = (a + 1, a + 1 + nu as u32, a + nu as u32);
                object.triangles.extend([a, b, c, a, c, d]);
            }
        }
        out.objects.push(object);
    }
    let diagonal = bounds.diagonal().max(1e-9);
    for set in &scene.arrows {
        let (object, entry) = arrow_object(set, settings.arrow_scale);
        out.legend.push(entry);
        if !object.vertices.is_empty() {
            out.objects.push(object);
        }
    }
    let mut lines = GeometryObject {
        is_lines: true,
        ..Default::default()
    };
    for set in &scene.lines {
        let [r, g, b] = set.color;
        out.legend.push(LegendEntry {
            name: set.name.clone(),
            color: set.color,
            shown_between: None,
        });
        for [a, c] in &set.segments {
            for p in [a, c] {
                lines.vertices.push(GpuVertex {
                    position: f32x3(*p),
                    normal: [0.0; 3],
                    color: [r, g, b, 1.0],
                });
            }
        }
    }
    if !lines.vertices.is_empty() {
        out.objects.push(lines);
    }
    let length = 0.5 * diagonal;
    let mut axes = GeometryObject {
        is_lines: true,
        ..Default::default()
    };
    for (axis, color) in [
        (DVec3::X, [0.9, 0.2, 0.2, 1.0]),
        (DVec3::Y, [0.2, 0.75, 0.25, 1.0]),
        (DVec3::Z, [0.25, 0.4, 0.95, 1.0]),
    ] {
        for p in [DVec3::ZERO, axis * length] {
            axes.vertices.push(GpuVertex {
                position: f32x3(p),
                normal: [0.0; 3],
                color,
            });
        }
    }
    out.axes_object = Some(out.objects.len());
    out.objects.push(axes);
    out.bounds = (!bounds.is_empty()).then_some(bounds);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lessons::{SamplePlane, SceneMesh};
    use crate::mesh::procedural;
    use std::sync::Arc;

    #[test]
    fn meshes_planes_and_axes_become_objects() {
        let cube = Arc::new(procedural::cube());
        let scene = Scene {
            meshes: vec![SceneMesh {
                name: "cube".into(),
                mesh: Arc::clone(&cube),
                scalars: Some(VertexScalars {
                    id: "x",
                    name: "x".into(),
                    values: cube.positions().iter().map(|p| p.x).collect(),
                    is_signed: true,
                }),
                color: None,
                world_from_body: crate::math::DMat4::IDENTITY,
            }],
            planes: vec![SamplePlane {
                name: "sdf".into(),
                origin: DVec3::splat(-2.0),
                u: DVec3::X * 4.0,
                v: DVec3::Z * 4.0,
                resolution: [3, 4],
                values: (0..12).map(f64::from).collect(),
                is_signed: false,
            }],
            ..Default::default()
        };
        let g = build_geometry(&scene, &GeometrySettings::default());
        assert_eq!(g.objects.len(), 3);
        assert_eq!(g.objects[0].world_from_body, glam::Mat4::IDENTITY);
        assert_eq!(g.objects[0].vertices.len(), 26);
        assert_eq!(g.objects[0].triangles.len(), 48 * 3);
        assert_eq!(g.objects[1].triangles.len(), 2 * 3 * 6);
        assert_eq!(g.axes_object, Some(2));
        let (name, range, map) = g.colorbar.unwrap();
        assert_eq!(
            (name.as_str(), range, map),
            ("x", (-1.0, 1.0), Colormap::Diverging)
        );
        // The vertex at x = −1 is red, the one at x = +1 blue.
        let v = &g.objects[0].vertices;
        let i = cube.positions().iter().position(|p| p.x == -1.0).unwrap();
        assert!(v[i].color[0] > v[i].color[2]);
    }
}
