//! Lesson B3: the time of impact of two moving rigid bodies, by the lab's two methods
//! and by conservative advancement, through four proxies.

use crate::physics::{ProxyKind, ToiMethod, default_settings, lab_table};

use super::collision_run::{
    ScenarioSettings, build_bodies, impact_metrics, scenario_params, scene, search,
};
use super::{
    Choices, Inputs, Lesson, LessonError, Outcome, ParamError, ParamKind, ParamSpec, Params,
    Progress, Table,
};

/// Lesson B3.
#[derive(Debug, Default)]
pub struct CollisionDetection;

/// What a B3 run does, from its parameters (the only place B3 reads them).
#[derive(Debug, Clone, PartialEq)]
struct CollisionSettings {
    scenario: ScenarioSettings,
    proxy: ProxyKind,
    method: ToiMethod,
    table: bool,
}

impl TryFrom<&Params> for CollisionSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            scenario: ScenarioSettings::try_from(params)?,
            proxy: params.choice("proxy")?,
            method: params.choice("method")?,
            table: params.flag("table")?,
        })
    }
}

/// The lab's table as metrics: `toi_<proxy>_<method>` (static names; the match is
/// exhaustive, so a new proxy or method cannot go without its name).
fn table_metric(proxy: ProxyKind, method: ToiMethod) -> &'static str {
    use ProxyKind as P;
    use ToiMethod as M;
    match (proxy, method) {
        (P::Sphere, M::FixedStep) => "toi_sphere_fixed_step",
        (P::Sphere, M::Sdf) => "toi_sphere_sdf",
        (P::Sphere, M::Ca) => "toi_sphere_ca",
        (P::Aabb, M::FixedStep) => "toi_aabb_fixed_step",
        (P::Aabb, M::Sdf) => "toi_aabb_sdf",
        (P::Aabb, M::Ca) => "toi_aabb_ca",
        (P::Obb, M::FixedStep) => "toi_obb_fixed_step",
        (P::Obb, M::Sdf) => "toi_obb_sdf",
        (P::Obb, M::Ca) => "toi_obb_ca",
        (P::Mesh, M::FixedStep) => "toi_mesh_fixed_step",
        (P::Mesh, M::Sdf) => "toi_mesh_sdf",
        (P::Mesh, M::Ca) => "toi_mesh_ca",
    }
}

/// Where a proxy or a method sits in the table's CSV (its index in `ALL`).
fn position<T: PartialEq>(all: &[T], x: &T) -> f64 {
    all.iter().position(|a| a == x).unwrap_or(0) as f64
}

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
                options: Choices::of::<ProxyKind>(),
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
                options: Choices::of::<ToiMethod>(),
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
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        CollisionSettings::try_from(params).map(drop)
    }
    fn inactive_params(&self, params: &Params) -> Vec<(&'static str, &'static str)> {
        super::collision_run::inactive_scenario_params(params)
    }
    fn estimated_secs(&self, _input: &Inputs, params: &Params) -> Option<f64> {
        // The table runs the lab's fixed step with the mesh proxy: seconds.
        let settings = CollisionSettings::try_from(params).ok()?;
        // Else one search: a few tenths of a second on the lab's scenario.
        Some(if settings.table { 10.0 } else { 0.3 })
    }
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = CollisionSettings::try_from(params)?;
        let mut outcome = Outcome::default();
        progress.report(0.0, "building the bodies");
        let bodies = build_bodies(input, &settings.scenario, &mut outcome)?;
        outcome.timing("bodies", bodies.build_secs);
        progress.check()?;
        progress.report(0.2, "time of impact");
        let found = search(&bodies, settings.proxy, settings.method, progress)?;
        impact_metrics(&mut outcome, &found);
        if settings.table {
            let base = default_settings(&bodies.scenario, &bodies.bodies, settings.method);
            let stop = |_: f64| progress.is_cancelled();
            let table = lab_table(&bodies.bodies, &base, &stop, |k| {
                progress.report(0.3 + 0.7 * k as f64 / 12.0, "the lab's table");
            })?;
            let mut rows = Vec::new();
            for cell in &table.cells {
                let name = table_metric(cell.proxy, cell.method);
                let Ok(t) = &cell.result else {
                    outcome.optional_metric(name, None, "s");
                    continue;
                };
                outcome.optional_metric(name, t.impact.toi, "s");
                rows.push(vec![
                    position(&ProxyKind::ALL, &cell.proxy),
                    position(&ToiMethod::ALL, &cell.method),
                    t.impact.toi.unwrap_or(f64::NAN),
                    t.search_secs,
                    t.impact.iterations as f64,
                ]);
            }
            outcome.grids.push(super::MetricGrid {
                title: "time of impact, proxy × method".into(),
                corner: "proxy".into(),
                columns: ToiMethod::ALL.iter().map(|m| m.id().to_owned()).collect(),
                rows: ProxyKind::ALL
                    .iter()
                    .map(|&p| {
                        let cells = ToiMethod::ALL
                            .iter()
                            .map(|&m| Some(table_metric(p, m)))
                            .collect();
                        (p.id().to_owned(), cells)
                    })
                    .collect(),
            });
            outcome.notes.extend(table.skipped());
            outcome.notes.push(
                "samples.csv holds the table: proxy (0 sphere, 1 aabb, 2 obb, 3 mesh), method (0 fixed-step, 1 sdf, 2 ca), toi, compute_secs, iterations".into(),
            );
            outcome.samples = Some(Table {
                columns: vec!["proxy", "method", "toi", "compute_secs", "iterations"],
                rows,
            });
        }
        scene(&mut outcome, &bodies, &found, None);
        outcome
            .scene
            .arrows
            .extend(super::collision_run::contact_normal_arrow(&bodies, &found));
        Ok(outcome)
    }
}
