//! What a lesson run produces: a scene of plain data to draw, named metrics, series to
//! plot, timings, and per-sample rows to export.

use std::sync::Arc;

use crate::math::{DMat4, DQuat, DVec3};
use crate::mesh::TriMesh;

/// Everything a run of a lesson produced.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// What to draw.
    pub scene: Scene,
    /// Named numbers, in a stable order.
    pub metrics: Vec<Metric>,
    /// Named x/y data to plot.
    pub series: Vec<Series>,
    /// Named phases and their duration in seconds.
    pub timings: Vec<Timing>,
    /// One row per vertex or sample, for `samples.csv`.
    pub samples: Option<Table>,
    /// The mesh the lesson produced (e.g. the smoothed mesh), for `mesh.obj`.
    pub output_mesh: Option<Arc<TriMesh>>,
    /// Remarks for the user (e.g. a step skipped because the mesh is too large).
    pub notes: Vec<String>,
}

impl Outcome {
    /// Adds a metric.
    pub fn metric(&mut self, name: &'static str, value: f64, unit: &'static str) {
        self.metrics.push(Metric { name, value, unit });
    }

    /// Adds a timing in seconds.
    pub fn timing(&mut self, name: &'static str, secs: f64) {
        self.timings.push(Timing { name, secs });
    }

    /// The value of metric `name`.
    pub fn metric_value(&self, name: &str) -> Option<f64> {
        self.metrics
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.value)
    }

    /// The series `name`.
    pub fn series_named(&self, name: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.name == name)
    }
}

/// A named number with its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Metric {
    /// Identifier (`volume_ratio`): CSV column and JSON key.
    pub name: &'static str,
    /// The value.
    pub value: f64,
    /// Unit, or "" for a pure number.
    pub unit: &'static str,
}

/// A named duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Phase name (`smoothing`).
    pub name: &'static str,
    /// Wall-clock seconds.
    pub secs: f64,
}

/// x/y data for a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Identifier (`volume`): the file `series-volume.csv`.
    pub name: &'static str,
    /// Name of the x column.
    pub x_label: &'static str,
    /// Name of the y column.
    pub y_label: &'static str,
    /// The points.
    pub points: Vec<[f64; 2]>,
}

/// A table of numbers with named columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names.
    pub columns: Vec<&'static str>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<f64>>,
}

/// A scene of plain data: no GPU types.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// Meshes to draw.
    pub meshes: Vec<SceneMesh>,
    /// Vector fields to draw as arrows.
    pub arrows: Vec<Arrows>,
    /// Planes of samples coloured by value (signed distance in B1).
    pub planes: Vec<SamplePlane>,
    /// Line segments (contours), in world coordinates.
    pub lines: Vec<LineSet>,
    /// Motion of the meshes over time (B3/B4), if any.
    pub animation: Option<Animation>,
}

/// Line segments drawn in one colour.
#[derive(Debug, Clone)]
pub struct LineSet {
    /// Label.
    pub name: String,
    /// Segments as end-point pairs.
    pub segments: Vec<[DVec3; 2]>,
    /// sRGB colour.
    pub color: [f32; 3],
}

/// A rectangular grid of samples `origin + (i/(nu−1))·u + (j/(nv−1))·v`.
#[derive(Debug, Clone)]
pub struct SamplePlane {
    /// Label.
    pub name: String,
    /// Corner of the grid.
    pub origin: DVec3,
    /// Full extent along the first grid axis.
    pub u: DVec3,
    /// Full extent along the second grid axis.
    pub v: DVec3,
    /// Samples along u and v (each ≥ 2).
    pub resolution: [usize; 2],
    /// `nu · nv` values, `values[j · nu + i]`.
    pub values: Vec<f64>,
    /// Whether the values are signed (diverging colour map centred on 0).
    pub is_signed: bool,
}

/// Rigid motion of scene meshes over time.
#[derive(Debug, Clone)]
pub struct Animation {
    /// Length of the timeline in seconds.
    pub duration_secs: f64,
    /// One track per moving mesh.
    pub tracks: Vec<Track>,
}

/// The keyed poses of one scene mesh.
#[derive(Debug, Clone)]
pub struct Track {
    /// Index into [`Scene::meshes`].
    pub mesh: usize,
    /// Keys sorted by time.
    pub keys: Vec<PoseKey>,
}

/// A pose at a time: `world_from_body = T(translation) · R(rotation)`.
#[derive(Debug, Clone, Copy)]
pub struct PoseKey {
    /// Time in seconds.
    pub time_secs: f64,
    /// Orientation.
    pub rotation: DQuat,
    /// Position of the body origin.
    pub translation: DVec3,
}

impl Track {
    /// The pose at time `t`: linear in translation, spherical in rotation between keys,
    /// held before the first and after the last.
    pub fn pose_at(&self, t: f64) -> DMat4 {
        let Some(first) = self.keys.first() else {
            return DMat4::IDENTITY;
        };
        let k = self.keys.partition_point(|k| k.time_secs <= t);
        let (a, b) = match k {
            0 => (first, first),
            k if k >= self.keys.len() => (&self.keys[k - 1], &self.keys[k - 1]),
            k => (&self.keys[k - 1], &self.keys[k]),
        };
        let span = b.time_secs - a.time_secs;
        let s = if span > 0.0 {
            ((t - a.time_secs) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        DMat4::from_rotation_translation(
            a.rotation.slerp(b.rotation, s),
            a.translation.lerp(b.translation, s),
        )
    }
}

/// A mesh with an optional per-vertex scalar for colouring.
#[derive(Debug, Clone)]
pub struct SceneMesh {
    /// Label.
    pub name: String,
    /// The mesh.
    pub mesh: Arc<TriMesh>,
    /// Per-vertex values (#V) to colour by.
    pub scalars: Option<VertexScalars>,
    /// Placement in the world (identity for a mesh that does not move).
    pub world_from_body: DMat4,
}

/// Per-vertex scalar data.
#[derive(Debug, Clone)]
pub struct VertexScalars {
    /// Identifier for files (`delta_norm`): letters, digits and `_`.
    pub id: &'static str,
    /// What the values are, for display (`|δ|`).
    pub name: String,
    /// One value per vertex (#V).
    pub values: Vec<f64>,
    /// Whether the data is signed and wants a diverging colour map centred on 0.
    pub is_signed: bool,
}

/// Arrows from `origins` along `vectors` (same length), drawn `scale` times longer.
#[derive(Debug, Clone)]
pub struct Arrows {
    /// Label.
    pub name: String,
    /// Start points.
    pub origins: Vec<DVec3>,
    /// Vectors.
    pub vectors: Vec<DVec3>,
    /// Suggested drawing scale.
    pub scale: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_interpolate_and_hold() {
        let track = Track {
            mesh: 0,
            keys: vec![
                PoseKey {
                    time_secs: 1.0,
                    rotation: DQuat::IDENTITY,
                    translation: DVec3::ZERO,
                },
                PoseKey {
                    time_secs: 3.0,
                    rotation: DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2),
                    translation: DVec3::new(2.0, 0.0, 0.0),
                },
            ],
        };
        let at = |t: f64| track.pose_at(t).transform_point3(DVec3::ZERO);
        assert_eq!(at(0.0), DVec3::ZERO);
        assert!((at(2.0) - DVec3::new(1.0, 0.0, 0.0)).length() < 1e-12);
        assert!((at(9.0) - DVec3::new(2.0, 0.0, 0.0)).length() < 1e-12);
        let half = track.pose_at(2.0).transform_vector3(DVec3::X);
        let expected = DQuat::from_rotation_y(std::f64::consts::FRAC_PI_4) * DVec3::X;
        assert!((half - expected).length() < 1e-12);
    }
}
