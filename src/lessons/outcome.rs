//! What a lesson run produces: a scene of plain data to draw, named metrics, series to
//! plot, timings, and per-sample rows to export.

use std::sync::Arc;

use crate::math::DVec3;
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
}

/// Per-vertex scalar data.
#[derive(Debug, Clone)]
pub struct VertexScalars {
    /// What the values are (`|δ|`).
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
