//! Lesson B3: the time of impact of two moving rigid bodies, by the lab's two methods
//! and by conservative advancement, through four proxies.

use crate::physics::{ProxyKind, ToiMethod};

use super::collision_run::{build_bodies, impact_metrics, scenario_params, scene, search};
use super::{Inputs, Lesson, LessonError, Outcome, ParamKind, ParamSpec, Params, Progress, Table};

/// Lesson B3.
#[derive(Debug, Default)]
pub struct CollisionDetection;

const PROXIES: [&str; 4] = ["sphere", "aabb", "obb", "mesh"];
const METHODS: [&str; 3] = ["fixed-step", "sdf", "ca"];

/// The lab's table as metrics: `toi_<proxy>_<method>` (static names, in the table's
/// order: proxy by proxy, method by method).
const TABLE_METRICS: [&str; 12] = [
    "toi_sphere_fixed_step",
    "toi_sphere_sdf",
    "toi_sphere_ca",
    "toi_aabb_fixed_step",
    "toi_aabb_sdf",
    "toi_aabb_ca",
    "toi_obb_fixed_step",
    "toi_obb_sdf",
    "toi_obb_ca",
    "toi_mesh_fixed_step",
    "toi_mesh_sdf",
    "toi_mesh_ca",
];

const PARAMS: &[ParamSpec] = &{
    let [a, b, c, d] = scenario_params();
    [
        a,
        b,
        c,
        d,
        ParamSpec {
            id: "proxy",
            label: "proxy for body 1",
            unit: "",
            kind: ParamKind::Choice {
                options: &PROXIES,
                default: "mesh",
            },
            help: "sphere (centroid, farthest vertex), aabb (recomputed from the moving vertices, as the lab did), obb (fixed along the principal axes), or the mesh itself",
            display_only: false,
        },
        ParamSpec {
            id: "method",
            label: "time-of-impact method",
            unit: "",
            kind: ParamKind::Choice {
                options: &METHODS,
                default: "ca",
            },
            help: "fixed-step (the lab's, a vertex-inside test every dt), sdf (the lab's step |min SDF| / (8|U1 − U2|), then bisection), ca (conservative advancement with the exact distance)",
            display_only: false,
        },
        ParamSpec {
            id: "table",
            label: "every proxy × method",
            unit: "",
            kind: ParamKind::Bool { default: false },
            help: "also run all twelve combinations: the lab's comparison table (metrics toi_PROXY_METHOD, samples.csv)",
            display_only: false,
        },
    ]
};

impl Lesson for CollisionDetection {
    fn id(&self) -> &'static str {
        "b3"
    }
    fn title(&self) -> &'static str {
        "Collision detection: time of impact"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/b3_collision_detection.md")
    }
    fn estimated_secs(&self, _input: &Inputs, params: &Params) -> Option<f64> {
        // The table runs the lab's fixed step with the mesh proxy: seconds.
        params.flag("table").then_some(10.0)
    }
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let mut outcome = Outcome::default();
        let proxy = params.choice_as("proxy", ProxyKind::from_id)?;
        let method = params.choice_as("method", ToiMethod::from_id)?;
        let table = params.flag("table");
        progress.report(0.0, "building the bodies");
        let bodies = build_bodies(input, params, &mut outcome)?;
        outcome.timing("bodies", bodies.build_secs);
        progress.check()?;
        progress.report(0.2, "time of impact");
        let found = search(&bodies, proxy, method, progress)?;
        impact_metrics(&mut outcome, &found);
        if table {
            let mut rows = Vec::new();
            for (p, proxy_id) in PROXIES.iter().enumerate() {
                for (m, method_id) in METHODS.iter().enumerate() {
                    progress.check()?;
                    progress.report(0.3 + 0.7 * (p * 3 + m) as f64 / 12.0, "the lab's table");
                    let (Some(px), Some(mx)) =
                        (ProxyKind::from_id(proxy_id), ToiMethod::from_id(method_id))
                    else {
                        continue;
                    };
                    let name = TABLE_METRICS[p * 3 + m];
                    match search(&bodies, px, mx, progress) {
                        Ok(s) => {
                            outcome.optional_metric(name, s.impact.toi, "s");
                            rows.push(vec![
                                p as f64,
                                m as f64,
                                s.impact.toi.unwrap_or(f64::NAN),
                                s.search_secs,
                                s.impact.iterations as f64,
                            ]);
                        }
                        Err(LessonError::Cancelled) => return Err(LessonError::Cancelled),
                        Err(e) => outcome.notes.push(format!("{proxy_id} × {method_id}: {e}")),
                    }
                }
            }
            outcome.notes.push(
                "samples.csv holds the table: proxy (0 sphere, 1 aabb, 2 obb, 3 mesh), method (0 fixed-step, 1 sdf, 2 ca), toi, compute_secs, iterations".into(),
            );
            outcome.samples = Some(Table {
                columns: vec!["proxy", "method", "toi", "compute_secs", "iterations"],
                rows,
            });
        }
        scene(&mut outcome, &bodies, &found, None);
        Ok(outcome)
    }
}
