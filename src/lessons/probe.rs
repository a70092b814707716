//! A click in the 3D view, and what a lesson answers: the app finds the plane sample
//! under the cursor ([`pick_plane_sample`], plain geometry over the scene) and hands it
//! to [`super::Lesson::probe`], which answers with labelled rows and overlay primitives
//! in scene types. The app draws any answer the same way and names no lesson.

use std::any::Any;
use std::sync::Arc;

use crate::math::DVec3;

use super::{Arrows, LineSet, Scene};

/// The sample of a scene plane that was clicked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbePoint {
    /// Index into [`Scene::planes`].
    pub plane: usize,
    /// Grid indices (i, j) of the sample.
    pub cell: [usize; 2],
    /// The sample's position (world).
    pub point: DVec3,
    /// The plane's value there.
    pub value: f64,
}

/// One labelled line of a probe's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeRow {
    /// What it is (`closest point`).
    pub label: String,
    /// Its value, formatted by the lesson (`(0.1, 0.2, 0.3)`).
    pub value: String,
}

/// A lesson's answer to a probe: rows to list and primitives to draw over the view.
#[derive(Debug, Clone, Default)]
pub struct Probe {
    /// Window title (`Probe: signed distance`).
    pub title: String,
    /// Labelled values, in order.
    pub rows: Vec<ProbeRow>,
    /// Points to mark (world).
    pub markers: Vec<DVec3>,
    /// Segments to draw (world).
    pub lines: Vec<LineSet>,
    /// Arrows to draw (world; `scale` applies).
    pub arrows: Vec<Arrows>,
}

impl Probe {
    /// The value of the row labelled `label`.
    pub fn value(&self, label: &str) -> Option<&str> {
        self.rows
            .iter()
            .find(|r| r.label == label)
            .map(|r| r.value.as_str())
    }

    /// Adds a row.
    pub fn row(&mut self, label: impl Into<String>, value: impl Into<String>) {
        self.rows.push(ProbeRow {
            label: label.into(),
            value: value.into(),
        });
    }
}

/// A lesson's own state, carried by an [`super::Outcome`] and opaque to everything
/// else: a lesson keeps what it built (a BVH, sign data) for its probe, so that a click
/// does not rebuild a tree.
#[derive(Clone)]
pub struct LessonState(Arc<dyn Any + Send + Sync>);

impl LessonState {
    /// Wraps a lesson's value.
    pub fn new<T: Any + Send + Sync>(value: T) -> Self {
        Self(Arc::new(value))
    }

    /// The value, if it is a `T`.
    pub fn get<T: Any>(&self) -> Option<&T> {
        self.0.downcast_ref()
    }
}

impl std::fmt::Debug for LessonState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LessonState(..)")
    }
}

/// The sample under a world ray `origin + t·dir` (t ≥ 0): of the planes it crosses
/// inside their extent, the nearest along the ray; the sample is the grid point
/// nearest to the crossing.
pub fn pick_plane_sample(scene: &Scene, origin: DVec3, dir: DVec3) -> Option<ProbePoint> {
    let mut best: Option<(f64, ProbePoint)> = None;
    for (index, plane) in scene.planes.iter().enumerate() {
        let normal = plane.u.cross(plane.v);
        let denom = dir.dot(normal);
        if denom.abs() < 1e-300 {
            continue;
        }
        let t = (plane.origin - origin).dot(normal) / denom;
        // Behind the eye (or NaN), or farther than a plane already hit.
        if t.is_nan() || t < 0.0 || best.as_ref().is_some_and(|(bt, _)| *bt <= t) {
            continue;
        }
        let hit = origin + dir * t - plane.origin;
        let (s, r) = (
            hit.dot(plane.u) / plane.u.length_squared(),
            hit.dot(plane.v) / plane.v.length_squared(),
        );
        let [nu, nv] = plane.resolution;
        if !(0.0..=1.0).contains(&s) || !(0.0..=1.0).contains(&r) || nu < 2 || nv < 2 {
            continue;
        }
        let i = (s * (nu - 1) as f64).round() as usize;
        let j = (r * (nv - 1) as f64).round() as usize;
        let Some(&value) = plane.values.get(j * nu + i) else {
            continue;
        };
        let point = plane.origin
            + plane.u * (i as f64 / (nu - 1) as f64)
            + plane.v * (j as f64 / (nv - 1) as f64);
        best = Some((
            t,
            ProbePoint {
                plane: index,
                cell: [i, j],
                point,
                value,
            },
        ));
    }
    best.map(|(_, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lessons::SamplePlane;

    fn plane(y: f64, first: f64) -> SamplePlane {
        SamplePlane {
            name: "sdf".into(),
            origin: DVec3::new(-2.0, y, -2.0),
            u: DVec3::new(4.0, 0.0, 0.0),
            v: DVec3::new(0.0, 0.0, 4.0),
            resolution: [5, 5],
            values: (0..25).map(|k| first + f64::from(k)).collect(),
            is_signed: true,
        }
    }

    #[test]
    fn the_nearest_plane_under_the_ray_is_picked() {
        let scene = Scene {
            planes: vec![plane(0.0, 0.0), plane(1.0, 100.0)],
            ..Default::default()
        };
        // Looking down from above: the plane at y = 1 is hit first.
        let p = pick_plane_sample(&scene, DVec3::new(0.1, 5.0, -0.1), -DVec3::Y).unwrap();
        assert_eq!((p.plane, p.cell, p.value), (1, [2, 2], 112.0));
        assert_eq!(p.point, DVec3::new(0.0, 1.0, 0.0));
        // From below, the plane at y = 0.
        let p = pick_plane_sample(&scene, DVec3::new(0.1, -5.0, -0.1), DVec3::Y).unwrap();
        assert_eq!((p.plane, p.value), (0, 12.0));
        // Beside both planes, or looking away: nothing.
        assert!(pick_plane_sample(&scene, DVec3::new(9.0, 5.0, 0.0), -DVec3::Y).is_none());
        assert!(pick_plane_sample(&scene, DVec3::new(0.0, 5.0, 0.0), DVec3::Y).is_none());
    }
}
