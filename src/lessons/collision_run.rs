//! What lessons B3 and B4 share: the scenario from the parameters (the current mesh as
//! body 2 of the lab's scenario), one time-of-impact search, and the scene that shows
//! both bodies moving on the timeline up to the contact.

use crate::platform::Instant;
use std::sync::Arc;

use crate::math::{DMat4, DQuat, DVec3};
use crate::mesh::{TriMesh, load_mesh};
use crate::physics::{
    Body, BodyMotion, BuiltinScenario, Impact, MotionModel, Proxy, ProxyKind, Scenario,
    TimedImpact, ToiMethod, ToiSettings, default_settings, timed_time_of_impact,
};

use super::params::Choices;
use super::{
    Animation, Inputs, LessonError, LineSet, Outcome, ParamError, ParamKind, ParamSpec, Params,
    PoseKey, Progress, SceneMesh, Series, Track,
};

crate::id_enum! {
    /// The motion choices: the scenario's own, or either model.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub(super) enum MotionChoice {
        /// The scenario's own model (lab-euler for `lab`).
        Scenario = "scenario",
        /// Constant angular velocity about the centre of mass.
        Rigid = "rigid",
        /// Torque-free: the angular momentum is kept, the angular velocity turns.
        Free = "free",
        /// The lab's Euler angles about the body origin.
        LabEuler = "lab-euler",
    }
}

impl MotionChoice {
    /// The model that replaces the scenario's, if any.
    fn model(self) -> Option<MotionModel> {
        match self {
            Self::Scenario => None,
            Self::Rigid => Some(MotionModel::Rigid),
            Self::Free => Some(MotionModel::Free),
            Self::LabEuler => Some(MotionModel::LabEuler),
        }
    }
}

/// The scenario that B3 and B4 run, as their parameters give it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ScenarioSettings {
    /// The built-in scenario (used when `file` is empty).
    pub builtin: BuiltinScenario,
    /// A scenario file, or "" for the built-in one.
    pub file: String,
    /// Body 1's mesh in the lab scenario.
    pub body1: String,
    /// The motion model replacing the scenario's, if any.
    pub motion: Option<MotionModel>,
}

impl TryFrom<&Params> for ScenarioSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        let body1 = match params.text("body1")? {
            "" => "builtin:skittle",
            other => other,
        };
        Ok(Self {
            builtin: params.choice("scenario")?,
            file: params.text("scenario_file")?.to_owned(),
            body1: body1.to_owned(),
            motion: params.choice::<MotionChoice>("motion")?.model(),
        })
    }
}

/// The scenario parameters without effect with `params` (B3 and B4): a scenario file
/// replaces the built-in choice and body 1's mesh; a built-in scenario other than the
/// lab's brings its own bodies.
pub(super) fn inactive_scenario_params(params: &Params) -> Vec<(&'static str, &'static str)> {
    let file = params.text("scenario_file").unwrap_or_default();
    let builtin = params.choice_id("scenario").unwrap_or_default();
    if !file.trim().is_empty() {
        vec![
            ("scenario", "the scenario file replaces it"),
            ("body1", "the scenario file brings its bodies"),
        ]
    } else if builtin != "lab" {
        vec![("body1", "this scenario brings its own bodies")]
    } else {
        Vec::new()
    }
}

/// The parameters both lessons share.
pub(super) const fn scenario_params() -> [ParamSpec; 4] {
    [
        ParamSpec {
            id: "scenario",
            label: "scenario",
            unit: "",
            kind: ParamKind::Choice {
                options: Choices::of::<BuiltinScenario>(),
                default: "lab",
            },
            help: "lab: the lab's motion with the current mesh as body 2; tunnel: a fast sphere and a thin plate; edges: two cubes meeting edge on edge",
            display_only: false,
        },
        ParamSpec {
            id: "scenario_file",
            label: "scenario file",
            unit: "",
            kind: ParamKind::Text {
                default: "",
                hint: "a scenario .toml (empty: the built-in one)",
            },
            help: "a TOML scenario (see the README): its bodies, motion and settings replace the built-in scenario's; empty uses the built-in scenario chosen above",
            display_only: false,
        },
        ParamSpec {
            id: "body1",
            label: "body 1 mesh",
            unit: "",
            kind: ParamKind::Text {
                default: "builtin:skittle",
                hint: "builtin:NAME or an OBJ path",
            },
            help: "the small moving body of the lab's scenario (builtin:NAME or an OBJ path), scaled to 0.3 of body 2's bounding radius",
            display_only: false,
        },
        ParamSpec {
            id: "motion",
            label: "motion model",
            unit: "",
            kind: ParamKind::Choice {
                options: Choices::of::<MotionChoice>(),
                default: "scenario",
            },
            help: "rigid: turns about the centre of mass; lab-euler: the lab's Rx·Ry·Rz about the body origin; scenario: the scenario's own (lab-euler for lab)",
            display_only: false,
        },
    ]
}

/// The two bodies built from the parameters, with the scenario.
pub(super) struct Bodies {
    pub scenario: Scenario,
    pub bodies: [Body; 2],
    /// How long building them took (trees, mass properties).
    pub build_secs: f64,
}

/// Builds the scenario of `settings` on `input` (body 2 of `lab` is the current mesh).
pub(super) fn build_bodies(
    input: &Inputs,
    settings: &ScenarioSettings,
    outcome: &mut Outcome,
) -> Result<Bodies, LessonError> {
    let file = settings.file.as_str();
    let body1 = settings.body1.as_str();
    let name = if file.is_empty() {
        settings.builtin.id().to_owned()
    } else {
        file.to_owned()
    };
    let mut scenario = if file.is_empty() {
        Scenario::builtin(&name)
    } else {
        Scenario::load(file)
    }?;
    if let Some(m) = settings.motion {
        scenario.motion = m;
    }
    let start = Instant::now();
    let meshes: [Option<(String, TriMesh)>; 2] = if file.is_empty() && name == "lab" {
        let one = load_mesh(body1)?;
        [
            Some((body1.to_owned(), one)),
            Some((input.mesh_name.clone(), (*input.mesh).clone())),
        ]
    } else {
        outcome.notes.push(format!(
            "the {name} scenario brings its own meshes ({} and {}); the current mesh and body 1 mesh are for the lab scenario only",
            scenario.bodies[0].mesh, scenario.bodies[1].mesh
        ));
        [None, None]
    };
    let bodies = scenario.build_loaded(meshes)?;
    for (k, b) in bodies.iter().enumerate() {
        if let Some(why) = &b.solid_problem {
            outcome.notes.push(format!(
                "body {} ({}) is not a solid: {why}; the mesh proxy and the mass need a closed, outward mesh",
                k + 1,
                b.mesh_name
            ));
        }
    }
    Ok(Bodies {
        scenario,
        bodies,
        build_secs: start.elapsed().as_secs_f64(),
    })
}

/// One search with its timings.
pub(super) struct Search {
    pub impact: Impact,
    pub settings: ToiSettings,
    pub proxy_secs: f64,
    pub search_secs: f64,
}

impl Search {
    /// `timed` as run with `settings`.
    pub fn new(timed: TimedImpact, settings: ToiSettings) -> Self {
        Self {
            impact: timed.impact,
            settings,
            proxy_secs: timed.build_secs,
            search_secs: timed.search_secs,
        }
    }
}

/// Runs `method` with `proxy` on the bodies; Cancel on `progress` stops it.
pub(super) fn search(
    b: &Bodies,
    proxy: ProxyKind,
    method: ToiMethod,
    progress: &Progress,
) -> Result<Search, LessonError> {
    let settings = default_settings(&b.scenario, &b.bodies, method);
    let label = format!("{} search, {} proxy", method.id(), proxy.id());
    // The share of the horizon reached is the search's progress (it stops at the
    // contact, before the horizon, when it finds one).
    let stop = |reached: f64| {
        progress.report(0.1 + 0.9 * reached, &label);
        progress.is_cancelled()
    };
    let timed = timed_time_of_impact(&b.bodies, proxy, &settings, &stop)?;
    Ok(Search::new(timed, settings))
}

/// The metrics of a search.
pub(super) fn impact_metrics(outcome: &mut Outcome, s: &Search) {
    let i = &s.impact;
    outcome.optional_metric("toi", i.toi, "s");
    outcome.optional_metric("distance_at_toi", i.distance_at_toi, "units");
    outcome.count("iterations", i.iterations, "");
    outcome.metric("tolerance", s.settings.tolerance, "units");
    outcome.metric("horizon", s.settings.horizon, "s");
    if i.method == ToiMethod::FixedStep {
        outcome.metric("dt", s.settings.dt, "s");
    }
    if i.toi.is_none() {
        outcome.notes.push(if i.gave_up {
            format!(
                "{}: no contact found within {} iterations",
                i.method.id(),
                i.iterations
            )
        } else {
            format!(
                "{}: no contact within the horizon of {:.4} s",
                i.method.id(),
                s.settings.horizon
            )
        });
    }
    if !i.conservative {
        outcome.notes.push(format!(
            "{} is not conservative: it tests vertices only and its step ignores rotation, so it may report a time after the first contact (or none)",
            i.method.id()
        ));
    }
    outcome.timing("build", s.proxy_secs);
    outcome.timing("search", s.search_secs);
    // The exact distance is never negative: a log axis shows its approach. The lab's
    // least SDF goes negative past the contact: a linear axis shows it.
    let log = i.method == ToiMethod::Ca;
    let (t, d): (Vec<f64>, Vec<f64>) = i
        .trace
        .iter()
        .map(|r| {
            (
                r.t,
                if log {
                    r.distance.max(1e-12)
                } else {
                    r.distance
                },
            )
        })
        .unzip();
    // The mesh and the box step by per-pair bounds and measure only the pairs
    // they reach; the sphere and the recomputed box by the distance query.
    let label = match (i.method, i.proxy) {
        (ToiMethod::Ca, ProxyKind::Mesh | ProxyKind::Obb) => "closest pair measured",
        (ToiMethod::Ca, _) => "distance (exact near, ≤ 2× far)",
        _ => "least vertex SDF",
    };
    let points: Vec<[f64; 2]> = t.iter().zip(&d).map(|(t, d)| [*t, *d]).collect();
    let mut series = Series::line("distance", "t (s)", label, points);
    if let Some(toi) = i.toi {
        series = series.with_marker(toi, format!("TOI {toi:.4} s"));
    }
    outcome
        .series
        .push(if log { series.with_log_y() } else { series });
}

fn pose_key(t: f64, motion: &BodyMotion) -> PoseKey {
    let pose = motion.world_from_body(t);
    PoseKey {
        time_secs: t,
        rotation: DQuat::from_mat3(&pose.rotation),
        translation: pose.translation,
    }
}

/// Keys at `n` even steps over [from, to] and at both ends: the motion model poses
/// the body at every key, so that the timeline's interpolation between dense keys
/// follows a body that turns about its centre of mass.
pub(super) fn keys(motion: &BodyMotion, from: f64, to: f64, n: usize) -> Vec<PoseKey> {
    (0..=n)
        // The last key at `to` exactly (the TOI), not at a rounded sum.
        .map(|k| {
            if k == n {
                to
            } else {
                from + (to - from) * k as f64 / n as f64
            }
        })
        .map(|t| pose_key(t, motion))
        .collect()
}

/// The edges of `mesh` (each once) placed by `world`.
pub(super) fn edges(mesh: &TriMesh, world: impl Fn(DVec3) -> DVec3) -> Vec<[DVec3; 2]> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for f in mesh.faces() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if seen.insert((a.min(b), a.max(b))) {
                out.push([
                    world(mesh.positions()[a as usize]),
                    world(mesh.positions()[b as usize]),
                ]);
            }
        }
    }
    out
}

/// The scene: both bodies on the timeline from 0 to `end` (their motions, then
/// `after` for body motions past the contact), body 1's proxy at `at`, ghosts of body
/// 1's box at each iterate of a search with at most 60 iterations.
pub(super) fn scene(
    outcome: &mut Outcome,
    b: &Bodies,
    s: &Search,
    after: Option<(f64, [BodyMotion; 2])>,
) {
    let i = &s.impact;
    let toi = i.toi.unwrap_or(s.settings.horizon);
    let end = after.as_ref().map_or(toi, |(t, _)| *t);
    let mut tracks = Vec::new();
    for (k, body) in b.bodies.iter().enumerate() {
        let mut track_keys = keys(&body.motion, 0.0, toi, 240);
        if let Some((t_end, motions)) = &after {
            track_keys.extend(keys(&motions[k], toi, *t_end, 120).into_iter().skip(1));
        }
        // Placed at the contact: the view frames the bodies there.
        let at = pose_key(toi, &body.motion);
        outcome.scene.meshes.push(SceneMesh {
            name: format!("body {} ({})", k + 1, body.mesh_name),
            mesh: Arc::clone(&body.mesh),
            scalars: None,
            // Body 1 in a warm orange, body 2 in the default surface colour.
            color: (k == 0).then_some([0.93, 0.55, 0.25]),
            world_from_body: DMat4::from_rotation_translation(at.rotation, at.translation),
        });
        tracks.push(Track {
            mesh: k,
            keys: track_keys,
        });
    }
    let mut marks = Vec::new();
    if let Some(t) = i.toi {
        marks.push((t, format!("TOI {t:.4} s")));
    }
    outcome.scene.animation = Some(Animation {
        duration_secs: end.max(1e-6),
        initial_secs: toi,
        tracks,
        marks,
    });
    // Body 1's proxy at the contact (or at the horizon).
    // (The proxy alone: a whole query would also build both bodies' sign data.)
    if i.proxy != ProxyKind::Mesh
        && let Ok(proxy) = Proxy::new(i.proxy, &b.bodies[0])
        && let Ok(mesh) = proxy.world_mesh(&b.bodies[0], toi)
    {
        outcome.scene.lines.push(LineSet {
            name: format!("proxy ({}) at t = {toi:.4} s", i.proxy.id()),
            segments: edges(&mesh, |p| p),
            color: [0.95, 0.75, 0.2],
        });
    }
    // Ghosts: body 1's box at each iterate (a few dozen at most, or the view tangles).
    if i.trace.len() <= 60 && i.trace.len() > 1 {
        let bounds = b.bodies[0].mesh.bounding_box();
        let corners = crate::physics::BoxShape::from_aabb(&bounds);
        let box_mesh = corners.mesh();
        if let Ok(box_mesh) = box_mesh {
            // Iterates closer than half a box to the last one drawn are left out: near
            // the contact the steps shrink and their boxes would pile up on the body.
            let spacing = 0.5 * bounds.diagonal();
            let mut segments = Vec::new();
            let mut drawn = 0;
            let mut last: Option<DVec3> = None;
            let end = b.bodies[0].pose(toi).apply(bounds.center());
            for row in &i.trace[..i.trace.len() - 1] {
                let p = b.bodies[0].pose(row.t);
                let c = p.apply(bounds.center());
                if last.is_some_and(|l| l.distance(c) < spacing) || c.distance(end) < spacing {
                    continue;
                }
                last = Some(c);
                drawn += 1;
                segments.extend(edges(&box_mesh, |x| p.apply(x)));
            }
            outcome.scene.lines.push(LineSet {
                name: format!(
                    "body 1's box at {drawn} of the {} iterates (those half a box apart)",
                    i.trace.len() - 1
                ),
                segments,
                color: [0.55, 0.6, 0.7],
            });
        }
    }
    if let Some(n) = i.contact_normal {
        // Look across the normal, so that the bodies stand side by side at the contact
        // instead of one hiding the other: the default view direction with its
        // component along n removed.
        let default = DVec3::new(
            0.6_f64.sin() * 0.35_f64.cos(),
            0.35_f64.sin(),
            0.6_f64.cos() * 0.35_f64.cos(),
        );
        outcome.scene.view_from = (default - n * default.dot(n)).try_normalize();
    }
}

/// B3's arrow at the contact: the normal n (body 1 → body 2) ending at the contact
/// point, over the bodies (it lies inside body 1), only around the time of impact (at
/// other times the bodies are elsewhere). None without a contact. (B4 draws the impulse
/// there instead: the two lie on one line, opposite ways.)
pub(super) fn contact_normal_arrow(b: &Bodies, s: &Search) -> Option<super::Arrows> {
    let i = &s.impact;
    let (p, n, toi) = (i.contact_point?, i.contact_normal?, i.toi?);
    let length = contact_arrow_length(b);
    Some(super::Arrows::at_contact(
        "contact normal n (body 1 → body 2), ending at the contact point",
        (p - n * length, n * length),
        CONTACT_NORMAL_COLOR,
        near_contact(toi, toi),
    ))
}

/// The colour of the contact normal: a cyan no body has.
pub(super) const CONTACT_NORMAL_COLOR: [f32; 3] = [0.25, 0.85, 0.95];

/// The length of an arrow at the contact: 40 % of the smaller body's box diagonal, so
/// that it reads at the bodies' scale (the slider of the view lengthens it).
pub(super) fn contact_arrow_length(b: &Bodies) -> f64 {
    0.4 * b.bodies[0].diagonal().min(b.bodies[1].diagonal())
}

/// The times around the time of impact `toi` at which arrows at the contact are drawn:
/// 4 % of the timeline (ending at `end`) on either side.
pub(super) fn near_contact(toi: f64, end: f64) -> [f64; 2] {
    let half = 0.04 * end.max(toi).max(1e-9);
    [toi - half, toi + half]
}
