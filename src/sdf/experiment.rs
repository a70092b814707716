//! The SDF timing table: every distance method × sign method on one set of queries,
//! timed and compared with a reference field. One experiment behind b1's timing
//! table, b5's table against the network and `geolab bench sdf`.

use crate::platform::Instant;
use std::ops::ControlFlow;

use crate::math::DVec3;
use crate::mesh::TriMesh;

use super::{DistanceField, SdfMethod, Sign, signed_distance};

/// The field every row is compared with: exact distance over the BVH, signed by the
/// pseudonormal (exact on a closed, consistently oriented mesh).
pub const REFERENCE: (SdfMethod, Sign) = (SdfMethod::Bvh, Sign::Pseudonormal);

/// What the timing table times: each (distance, sign) combination, in the table's
/// order, `repeats` times (the median is reported).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TimingSettings {
    /// The combinations, in the table's order.
    pub combos: Vec<(SdfMethod, Sign)>,
    /// Timed runs of each combination (1 or more).
    pub repeats: usize,
}

impl TimingSettings {
    /// Each of `methods` with each of `signs` (methods outer), `repeats` times.
    pub fn every(methods: &[SdfMethod], signs: &[Sign], repeats: usize) -> Self {
        Self {
            combos: methods
                .iter()
                .flat_map(|&m| signs.iter().map(move |&s| (m, s)))
                .collect(),
            repeats,
        }
    }
}

/// Another field timed on the same queries (a trained network): its name in the
/// table and what building it cost (loading, for a model file).
#[derive(Clone, Copy)]
pub struct TimedField<'a> {
    /// The row's method column (`siren`); its sign column reads `network`.
    pub name: &'a str,
    /// The field.
    pub field: &'a dyn DistanceField,
    /// Seconds to build or load it (the row's `build_secs`).
    pub build_secs: f64,
}

/// One row of the table (seconds; distances in mesh units).
#[derive(Debug, Clone, PartialEq)]
pub struct TimingRow {
    /// The distance method's id, or the extra field's name.
    pub method: String,
    /// The sign method's id, or `network` for an extra field.
    pub sign: String,
    /// Queries answered per run.
    pub queries: usize,
    /// Timed runs.
    pub repeats: usize,
    /// Building the trees and sign data (of the last run), or loading the field.
    pub build_secs: f64,
    /// The median, smallest and largest query time (distance and sign, no build).
    pub median_secs: f64,
    /// The smallest query time.
    pub min_secs: f64,
    /// The largest query time.
    pub max_secs: f64,
    /// The largest |value − reference| (|value − |reference|| for unsigned rows).
    pub max_abs_diff: f64,
    /// `max_abs_diff` over the mesh's bounding-box diagonal.
    pub max_rel_diff: f64,
    /// Queries whose sign differs from the reference's (0 for unsigned rows).
    pub sign_differences: usize,
}

impl TimingRow {
    /// Queries per second of query time (the median run).
    pub fn queries_per_sec(&self) -> f64 {
        self.queries as f64 / self.median_secs.max(1e-12)
    }
}

/// The reference's signed distances on `queries` (see [`REFERENCE`]).
pub fn reference_distances(mesh: &TriMesh, queries: &[DVec3]) -> Vec<f64> {
    let (method, sign) = REFERENCE;
    signed_distance(mesh, queries, method, sign)
        .0
        .into_iter()
        .map(|s| s.sdf)
        .collect()
}

/// Times every combination of `settings` on `queries`, then each of `fields`, in that
/// order, each compared with the [`REFERENCE`] field. `on_row` sees each row as it is
/// finished with how many rows are done and in all; `Break` stops the table there
/// (`None` is returned). The caller checks the work first ([`super::brute_work`]):
/// this function runs what it is asked to. Uses rayon's current thread pool.
pub fn timing_table(
    mesh: &TriMesh,
    queries: &[DVec3],
    settings: &TimingSettings,
    fields: &[TimedField<'_>],
    on_row: &mut dyn FnMut(&TimingRow, usize, usize) -> ControlFlow<()>,
) -> Option<Vec<TimingRow>> {
    let reference = reference_distances(mesh, queries);
    let diagonal = mesh.bounding_box().diagonal();
    let repeats = settings.repeats.max(1);
    let total = settings.combos.len() + fields.len();
    let mut rows = Vec::with_capacity(total);
    for &(method, sign) in &settings.combos {
        let mut times = Vec::with_capacity(repeats);
        let mut build_secs = 0.0;
        let mut values = Vec::new();
        for _ in 0..repeats {
            let (samples, t) = signed_distance(mesh, queries, method, sign);
            times.push(t.distance_secs + t.sign_secs);
            build_secs = t.build_secs;
            values = samples.into_iter().map(|s| s.sdf).collect();
        }
        let row = row_of(
            (method.id(), sign.id()),
            build_secs,
            times,
            (&values, &reference, sign == Sign::None),
            diagonal,
        );
        rows.push(row);
        if on_row(&rows[rows.len() - 1], rows.len(), total).is_break() {
            return None;
        }
    }
    for extra in fields {
        let mut times = Vec::with_capacity(repeats);
        let mut values = Vec::new();
        for _ in 0..repeats {
            let start = Instant::now();
            values = extra.field.distances(queries);
            times.push(start.elapsed().as_secs_f64());
        }
        let row = row_of(
            (extra.name, "network"),
            extra.build_secs,
            times,
            (&values, &reference, false),
            diagonal,
        );
        rows.push(row);
        if on_row(&rows[rows.len() - 1], rows.len(), total).is_break() {
            return None;
        }
    }
    Some(rows)
}

/// A row from its timed runs and its values against the reference's.
fn row_of(
    (method, sign): (&str, &str),
    build_secs: f64,
    mut times: Vec<f64>,
    (values, reference, unsigned): (&[f64], &[f64], bool),
    diagonal: f64,
) -> TimingRow {
    times.sort_by(f64::total_cmp);
    let diff = values
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let b = if unsigned { b.abs() } else { *b };
            (a - b).abs()
        })
        // NaN is kept (a field that failed must not read as exact).
        .fold(0.0, |m: f64, d| {
            if d.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(d)
            }
        });
    let sign_differences = if unsigned {
        0
    } else {
        values
            .iter()
            .zip(reference)
            .filter(|(a, b)| (**a < 0.0) != (**b < 0.0))
            .count()
    };
    TimingRow {
        method: method.to_owned(),
        sign: sign.to_owned(),
        queries: values.len(),
        repeats: times.len(),
        build_secs,
        median_secs: times[times.len() / 2],
        min_secs: times[0],
        max_secs: times[times.len() - 1],
        max_abs_diff: diff,
        // A mesh of one point has no diagonal: no difference is 0 relative too.
        max_rel_diff: if diff == 0.0 {
            0.0
        } else {
            diff / diagonal.max(f64::MIN_POSITIVE)
        },
        sign_differences,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::box_queries;

    #[test]
    fn exact_methods_agree_with_the_reference_and_the_kdtree_does_not() {
        let mesh = crate::mesh::procedural::bumpy();
        let queries = box_queries(&mesh.bounding_box(), 500, 3);
        let settings = TimingSettings::every(
            &[SdfMethod::BruteForce, SdfMethod::NearestVertexKdTree],
            &[Sign::None, Sign::Pseudonormal],
            2,
        );
        let mut seen = Vec::new();
        let rows = timing_table(&mesh, &queries, &settings, &[], &mut |row, done, total| {
            seen.push((row.method.clone(), row.sign.clone(), done, total));
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(seen[3], ("kdtree".into(), "pseudonormal".into(), 4, 4));
        let [brute_none, brute_signed, kd_none, _] = &rows[..] else {
            unreachable!()
        };
        // Brute force is the BVH's answer to the last bit, signed or not.
        assert_eq!(brute_none.max_abs_diff, 0.0);
        assert_eq!(brute_signed.max_abs_diff, 0.0);
        assert_eq!(brute_signed.sign_differences, 0);
        assert_eq!(brute_none.repeats, 2);
        assert_eq!(brute_none.queries, 500);
        assert!(brute_none.min_secs <= brute_none.median_secs);
        assert!(brute_none.median_secs <= brute_none.max_secs);
        // The nearest vertex is farther than the surface.
        assert!(kd_none.max_abs_diff > 1e-3, "{kd_none:?}");
    }

    #[test]
    fn a_break_stops_the_table_and_a_failed_field_reads_nan() {
        struct Broken;
        impl DistanceField for Broken {
            fn name(&self) -> String {
                "broken".into()
            }
            fn distances(&self, queries: &[DVec3]) -> Vec<f64> {
                vec![f64::NAN; queries.len()]
            }
        }
        let mesh = crate::mesh::procedural::cube();
        let queries = box_queries(&mesh.bounding_box(), 50, 3);
        let settings = TimingSettings::every(
            &[SdfMethod::Bvh],
            &[Sign::Pseudonormal, Sign::FastWinding],
            1,
        );
        let stopped = timing_table(&mesh, &queries, &settings, &[], &mut |_, _, _| {
            ControlFlow::Break(())
        });
        assert!(stopped.is_none());
        let broken = TimedField {
            name: "broken",
            field: &Broken,
            build_secs: 0.5,
        };
        let rows = timing_table(&mesh, &queries, &settings, &[broken], &mut |_, _, _| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2].sign, "network");
        assert_eq!(rows[2].build_secs, 0.5);
        assert!(rows[2].max_abs_diff.is_nan());
    }
}
