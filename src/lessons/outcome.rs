//! What a lesson run produces: a scene of plain data to draw, named metrics, series to
//! plot, timings, and per-sample rows to export.

use std::sync::Arc;

use crate::math::{Aabb, DMat4, DQuat, DVec3};
use crate::mesh::TriMesh;

/// Everything a run of a lesson produced.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// What to draw.
    pub scene: Scene,
    /// Named numbers, in a stable order.
    pub metrics: Vec<Metric>,
    /// Metrics that form tables (a proxy × method grid of times of impact, a timing
    /// table): drawn as tables in place of their rows.
    pub grids: Vec<MetricGrid>,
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
    /// The lesson's own state (opaque here: what its probe needs, such as a BVH).
    pub state: Option<super::LessonState>,
    /// Whether the run re-drew from its previous run's results ([`super::Inputs::reuse`]):
    /// its timings are that run's, and its wall-clock time says nothing of a whole run.
    pub reused: bool,
}

impl Outcome {
    /// Adds a real-valued metric; a non-finite `value` is recorded as absent (shown
    /// as "—", null in JSON, an empty CSV cell), never as NaN.
    pub fn metric(&mut self, name: &'static str, value: f64, unit: &'static str) {
        if !value.is_finite() {
            self.notes.push(format!(
                "{name} could not be computed here (it came out {value}); it is left empty"
            ));
        }
        self.metrics.push(Metric {
            name,
            value: value.is_finite().then_some(value),
            unit,
            kind: MetricKind::Real,
        });
    }

    /// Adds a real-valued metric that may be absent by design (a time of impact when
    /// there is no contact): None is recorded as absent with no note, as the lesson
    /// says why in its own note.
    pub fn optional_metric(&mut self, name: &'static str, value: Option<f64>, unit: &'static str) {
        match value {
            Some(v) => self.metric(name, v, unit),
            None => self.metrics.push(Metric {
                name,
                value: None,
                unit,
                kind: MetricKind::Real,
            }),
        }
    }

    /// Adds a count (an integer in JSON and CSV, digit-grouped in the GUI).
    pub fn count(&mut self, name: &'static str, value: usize, unit: &'static str) {
        self.metrics.push(Metric {
            name,
            value: Some(value as f64),
            unit,
            kind: MetricKind::Count,
        });
    }

    /// Adds a timing in seconds.
    pub fn timing(&mut self, name: &'static str, secs: f64) {
        self.timings.push(Timing { name, secs });
    }

    /// The value of metric `name` (None when there is no such metric, or it is absent).
    pub fn metric_value(&self, name: &str) -> Option<f64> {
        self.metrics
            .iter()
            .find(|m| m.name == name)
            .and_then(|m| m.value)
    }

    /// The series `name`.
    pub fn series_named(&self, name: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.name == name)
    }

    /// Notes every series, sample table and vertex scalar that holds an infinite
    /// number (an overflow the lesson did not foresee). NaN is the lessons' mark for
    /// "absent here" (a cell not computed, a gap in a curve) and is not noted. The
    /// exports write both as an empty cell and leave such a scalar out of `mesh.ply`,
    /// so a file never holds `inf` or `NaN`; this note says where the gaps came from.
    /// Every front-end runs a lesson through [`super::run_experiment`], which calls
    /// this.
    pub fn note_non_finite(&mut self) {
        let mut gaps = Vec::new();
        for s in &self.series {
            let n = s
                .points
                .iter()
                .flatten()
                .filter(|v| v.is_infinite())
                .count()
                + (s.companions.iter())
                    .flat_map(|(_, y)| y)
                    .filter(|v| v.is_infinite())
                    .count();
            if n > 0 {
                gaps.push(format!("{n} in series {}", s.name));
            }
        }
        if let Some(t) = &self.samples {
            let n = t.rows.iter().flatten().filter(|v| v.is_infinite()).count();
            if n > 0 {
                gaps.push(format!("{n} in samples"));
            }
        }
        for m in &self.scene.meshes {
            if let Some(s) = &m.scalars {
                let n = s.values.iter().filter(|v| v.is_infinite()).count();
                if n > 0 {
                    gaps.push(format!("{n} in vertex values {}", s.id));
                }
            }
        }
        if !gaps.is_empty() {
            self.notes.push(format!(
                "some numbers could not be computed here (they came out infinite: an overflow of f64, from coordinates or parameters at the edge of their range): {}; the exported files leave them empty",
                gaps.join(", ")
            ));
        }
    }
}

/// A named number with its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Metric {
    /// Identifier (`volume_ratio`): CSV column and JSON key.
    pub name: &'static str,
    /// The value; None when it could not be computed (finite whenever present).
    pub value: Option<f64>,
    /// Unit, or "" for a pure number.
    pub unit: &'static str,
    /// Whether it counts things (a whole number) or measures a real quantity.
    pub kind: MetricKind,
}

/// What kind of number a [`Metric`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MetricKind {
    /// A whole number of things (`queries`, `inside_vertices`).
    Count,
    /// A real quantity (`volume_ratio`).
    Real,
}

impl Metric {
    /// The value for a person, through the one formatter ([`super::format`]): "—"
    /// when absent; a count with digit grouping (`14,400`); a real with 4 significant
    /// digits (`0.1623`, `5.036`, `1.234e-7`).
    pub fn display(&self) -> String {
        match (self.value, self.kind) {
            (None, _) => "—".to_owned(),
            (Some(v), MetricKind::Count) => super::format::count(v),
            (Some(v), MetricKind::Real) => super::format::number(v),
        }
    }

    /// [`Metric::display`] with the unit (`23.00 ms`, `0.1623 units`, `14,400
    /// vertices`); durations take an SI prefix.
    pub fn display_with_unit(&self) -> String {
        match (self.value, self.kind) {
            (Some(v), MetricKind::Real) => super::format::quantity(v, self.unit),
            // An absent value has no unit to show ("—", not "— s").
            (None, _) => self.display(),
            _ if self.unit.is_empty() => self.display(),
            _ => format!("{} {}", self.display(), self.unit),
        }
    }
}

/// A table whose cells are metrics of the outcome: rows × columns, each cell the name
/// of a metric (or None for a cell the run has no value for). The metrics stay metrics
/// (JSON, CSV, figures); the GUI draws them as this table, each with its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricGrid {
    /// What the table shows (`time of impact (s), proxy × method`).
    pub title: String,
    /// The header of the row labels' column (`proxy`).
    pub corner: String,
    /// The column headers.
    pub columns: Vec<String>,
    /// Each row: its label and one metric name per column.
    pub rows: Vec<(String, Vec<Option<&'static str>>)>,
}

impl MetricGrid {
    /// Every metric the grid names.
    pub fn metric_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.rows
            .iter()
            .flat_map(|(_, cells)| cells.iter().flatten().copied())
    }
}

/// A named duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Phase name (`smoothing`).
    pub name: &'static str,
    /// Wall-clock seconds.
    pub secs: f64,
}

/// x/y data for a plot, with how the lesson wants it drawn.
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
    /// A line through the points, or the points alone.
    pub style: SeriesStyle,
    /// Vertical lines to mark on the x axis (`k_PB`).
    pub markers: Vec<Marker>,
    /// Whether the y axis should be logarithmic.
    pub log_y: bool,
    /// More curves on the same axes, each a label and one y per point of `points`
    /// (the loss terms beside the total): drawn in the same style, exported as more
    /// columns.
    pub companions: Vec<(&'static str, Vec<f64>)>,
    /// The y axis's label when it differs from the first curve's name (`y_label`),
    /// as on a plot of several curves (`seconds`).
    pub axis_label: Option<&'static str>,
}

impl Series {
    /// A series drawn as a line, with no markers and a linear y axis.
    pub fn line(
        name: &'static str,
        x_label: &'static str,
        y_label: &'static str,
        points: Vec<[f64; 2]>,
    ) -> Self {
        Self {
            name,
            x_label,
            y_label,
            points,
            style: SeriesStyle::Line,
            markers: Vec::new(),
            log_y: false,
            companions: Vec::new(),
            axis_label: None,
        }
    }

    /// The same series with `label` on its y axis (the curves keep their names).
    #[must_use]
    pub fn with_axis_label(mut self, label: &'static str) -> Self {
        self.axis_label = Some(label);
        self
    }

    /// The same series with another curve `label` on its axes: `y[i]` is at the x of
    /// `points[i]` (missing or extra values are dropped).
    #[must_use]
    pub fn with_companion(mut self, label: &'static str, y: Vec<f64>) -> Self {
        self.companions.push((label, y));
        self
    }

    /// The same series drawn as separate points (a spectrum, a scatter).
    #[must_use]
    pub fn as_points(mut self) -> Self {
        self.style = SeriesStyle::Points;
        self
    }

    /// The same series with a vertical marker at `x`.
    #[must_use]
    pub fn with_marker(mut self, x: f64, label: impl Into<String>) -> Self {
        self.markers.push(Marker {
            x,
            label: label.into(),
        });
        self
    }

    /// The same series on a logarithmic y axis.
    #[must_use]
    pub fn with_log_y(mut self) -> Self {
        self.log_y = true;
        self
    }
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A polyline through the points in order.
    Line,
    /// Each point as a mark.
    Points,
}

/// A vertical line on a plot, with its label.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Where, on the x axis.
    pub x: f64,
    /// What it marks (`k_PB = 0.1`).
    pub label: String,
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
    /// The direction to look from (unit, from the scene towards the eye) when the view
    /// is framed anew, for a scene whose default view would hide what it shows (a
    /// contact behind a body); None keeps the current direction.
    pub view_from: Option<DVec3>,
}

impl Scene {
    /// The box that holds everything the scene draws over its whole timeline: each
    /// mesh at its own pose and at every key of its track (the corners of its box, so
    /// the box is conservative), the planes, the lines and the arrows' origins. The
    /// viewport frames this box: an animation's whole motion is in view, not one pose.
    pub fn framing_bounds(&self) -> Aabb {
        let mut bounds = Aabb::EMPTY;
        for (index, m) in self.meshes.iter().enumerate() {
            let local = m.mesh.bounding_box();
            if local.is_empty() {
                continue;
            }
            let corners = local.corners();
            let track = self
                .animation
                .iter()
                .flat_map(|a| &a.tracks)
                .find(|t| t.mesh == index);
            let poses: Vec<DMat4> = match track {
                Some(t) if !t.keys.is_empty() => t
                    .keys
                    .iter()
                    .map(|k| DMat4::from_rotation_translation(k.rotation, k.translation))
                    .collect(),
                _ => vec![m.world_from_body],
            };
            for pose in &poses {
                for c in corners {
                    bounds = bounds.including(pose.transform_point3(c));
                }
            }
        }
        for p in &self.planes {
            for c in [
                p.origin,
                p.origin + p.u,
                p.origin + p.v,
                p.origin + p.u + p.v,
            ] {
                bounds = bounds.including(c);
            }
        }
        for segment in self.lines.iter().flat_map(|l| &l.segments) {
            bounds = bounds.including(segment[0]).including(segment[1]);
        }
        for o in self.arrows.iter().flat_map(|a| &a.origins) {
            bounds = bounds.including(*o);
        }
        bounds
    }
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
    /// Where the timeline starts when first shown (the contact, for a collision).
    pub initial_secs: f64,
    /// Times worth a mark on the timeline (the time of impact), with labels.
    pub marks: Vec<(f64, String)>,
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
    /// A plain sRGB colour when there are no scalars (None: the default surface
    /// colour), to tell bodies apart.
    pub color: Option<[f32; 3]>,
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
#[derive(Debug, Clone, Default)]
pub struct Arrows {
    /// Label (the view's legend names the set by it).
    pub name: String,
    /// Start points.
    pub origins: Vec<DVec3>,
    /// Vectors.
    pub vectors: Vec<DVec3>,
    /// Suggested drawing scale.
    pub scale: f64,
    /// sRGB colour of the heads (None: the vector fields' orange, dark at the tail).
    pub color: Option<[f32; 3]>,
    /// For arrows of one moment of the animation (a contact at the time of impact):
    /// the times `[from, to]` in seconds between which they are drawn; None: always.
    pub shown_between: Option<[f64; 2]>,
    /// Drawn over the meshes instead of hidden by them: arrows at a contact lie along
    /// the normal, inside one body or the other.
    pub on_top: bool,
}

impl Arrows {
    /// A vector field: arrows `scale` times their vectors, always drawn, depth-tested.
    pub fn field(
        name: impl Into<String>,
        origins: Vec<DVec3>,
        vectors: Vec<DVec3>,
        scale: f64,
    ) -> Self {
        Self {
            name: name.into(),
            origins,
            vectors,
            scale,
            ..Self::default()
        }
    }

    /// One arrow at a contact: drawn on top, in `color`, between the times `shown`.
    pub fn at_contact(
        name: impl Into<String>,
        (origin, vector): (DVec3, DVec3),
        color: [f32; 3],
        shown: [f64; 2],
    ) -> Self {
        Self {
            name: name.into(),
            origins: vec![origin],
            vectors: vec![vector],
            scale: 1.0,
            color: Some(color),
            shown_between: Some(shown),
            on_top: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_read_at_a_glance() {
        let m = |value, kind| Metric {
            name: "x",
            value,
            unit: "",
            kind,
        };
        let real = |v| m(Some(v), MetricKind::Real).display();
        assert_eq!(m(Some(14400.0), MetricKind::Count).display(), "14,400");
        assert_eq!(m(Some(52.0), MetricKind::Count).display(), "52");
        assert_eq!(m(Some(1234567.0), MetricKind::Count).display(), "1,234,567");
        assert_eq!(m(None, MetricKind::Real).display(), "—");
        assert_eq!(real(5.035883), "5.036");
        assert_eq!(real(0.16232), "0.1623");
        assert_eq!(real(-55.91), "-55.91");
        assert_eq!(real(1.0), "1.000");
        assert_eq!(real(0.0015), "0.001500");
        assert_eq!(real(9.99996), "10.00");
        assert_eq!(real(123456.7), "123,457");
        assert_eq!(real(1.5e6), "1,500,000");
        assert_eq!(real(2.5e-7), "2.500e-7");
        assert_eq!(real(0.0), "0");
        let timed = Metric {
            unit: "s",
            ..m(Some(0.0037), MetricKind::Real)
        };
        assert_eq!(timed.display_with_unit(), "3.700 ms");
        let counted = Metric {
            unit: "vertices",
            ..m(Some(2002.0), MetricKind::Count)
        };
        assert_eq!(counted.display_with_unit(), "2,002 vertices");
        let absent = Metric {
            unit: "s",
            ..m(None, MetricKind::Real)
        };
        assert_eq!(absent.display_with_unit(), "—");
        let mut o = Outcome::default();
        o.metric("nan", f64::NAN, "");
        o.count("n", 3, "");
        assert_eq!(o.metrics[0].value, None);
        assert!(
            o.notes[0].contains("nan could not be computed"),
            "{:?}",
            o.notes
        );
        assert_eq!(o.metric_value("nan"), None);
        assert_eq!(o.metric_value("n"), Some(3.0));
    }

    #[test]
    fn infinities_in_series_and_samples_are_noted_and_nan_gaps_are_not() {
        let mut o = Outcome::default();
        o.series.push(Series::line(
            "area",
            "iteration",
            "area",
            vec![[0.0, 1.0], [1.0, f64::NAN], [2.0, f64::INFINITY]],
        ));
        o.samples = Some(Table {
            columns: vec!["a"],
            rows: vec![vec![f64::NAN], vec![f64::NEG_INFINITY], vec![f64::INFINITY]],
        });
        o.note_non_finite();
        assert_eq!(o.notes.len(), 1, "{:?}", o.notes);
        assert!(o.notes[0].contains("1 in series area"), "{}", o.notes[0]);
        assert!(o.notes[0].contains("2 in samples"), "{}", o.notes[0]);
        let mut clean = Outcome {
            samples: Some(Table {
                columns: vec!["a"],
                rows: vec![vec![f64::NAN], vec![1.0]],
            }),
            ..Outcome::default()
        };
        clean.note_non_finite();
        assert!(clean.notes.is_empty(), "{:?}", clean.notes);
    }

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
