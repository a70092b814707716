//! Lesson B4: the collision response at the contact B3 finds — mass properties, the
//! impulse with restitution, the motion after it, and what it conserves.

use crate::math::{DMat3, DVec3};
use crate::physics::{Body, BodyState, MassModel, ProxyKind, ToiMethod, motions_after, respond};

use super::collision_run::{
    ScenarioSettings, build_bodies, contact_arrow_length, impact_metrics, near_contact,
    scenario_params, scene, search,
};
use super::{
    Choices, Inputs, Lesson, LessonError, Outcome, ParamError, ParamKind, ParamSpec, Params,
    Progress,
};

/// The colour of the impulse arrow: a magenta no body has.
const IMPULSE_COLOR: [f32; 3] = [0.95, 0.35, 0.85];

/// Lesson B4.
#[derive(Debug, Default)]
pub struct CollisionResponse;

crate::id_enum! {
    /// Which inertia tensor the response uses.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum InertiaModel {
        /// The exact inertia of the solid (surface integrals).
        Solid = "solid",
        /// The lab's: the mass spread equally over the vertices, centred on their
        /// mean (the tensor, the lever arms and the motion after the impulse).
        PointMasses = "point-masses",
    }
}

/// What a B4 run does, from its parameters (the only place B4 reads them).
#[derive(Debug, Clone, PartialEq)]
struct ResponseSettings {
    scenario: ScenarioSettings,
    restitution: f64,
    inertia: InertiaModel,
    /// How long the timeline runs on after the contact, as a fraction of the TOI.
    after: f64,
}

impl TryFrom<&Params> for ResponseSettings {
    type Error = ParamError;
    fn try_from(params: &Params) -> Result<Self, ParamError> {
        Ok(Self {
            scenario: ScenarioSettings::try_from(params)?,
            restitution: params.float("restitution")?,
            inertia: params.choice("inertia")?,
            after: params.float("after")?,
        })
    }
}

const PARAMS: &[ParamSpec] = &{
    let [a, b, c, d] = scenario_params();
    [
        a,
        b,
        c,
        d,
        ParamSpec {
            id: "restitution",
            label: "restitution e",
            unit: "",
            kind: ParamKind::Float {
                min: 0.0,
                max: 1.0,
                default: 1.0,
                log: false,
            },
            help: "1: elastic (energy kept), 0: plastic (the bodies stop approaching at the contact)",
            display_only: false,
        },
        ParamSpec {
            id: "inertia",
            label: "inertia model",
            unit: "",
            kind: ParamKind::Choice {
                options: Choices::of::<InertiaModel>(),
                default: "solid",
            },
            help: "solid: the exact inertia of the solid (surface integrals); point-masses: the lab's, the mass spread equally over the vertices",
            display_only: false,
        },
        ParamSpec {
            id: "after",
            label: "shown after the contact",
            unit: "× TOI",
            kind: ParamKind::Float {
                min: 0.0,
                max: 2.0,
                default: 0.5,
                log: false,
            },
            help: "how long the timeline runs on after the contact, as a fraction of the time of impact",
            display_only: false,
        },
    ]
};

impl Lesson for CollisionResponse {
    fn id(&self) -> &'static str {
        "b4"
    }
    fn title(&self) -> &'static str {
        "Collision response: impulse and conservation"
    }
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }
    fn markdown(&self) -> &'static str {
        include_str!("../../lessons/b4_collision_response.md")
    }
    fn check_settings(&self, params: &Params) -> Result<(), ParamError> {
        ResponseSettings::try_from(params).map(drop)
    }
    fn estimated_secs(&self, input: &Inputs, _params: &Params) -> Option<f64> {
        // The time-of-impact search of B3 (a few tenths of a second on the lab's
        // scenario) and both bodies' mass properties (linear in their faces).
        Some(0.3 + 2e-6 * input.mesh.face_count() as f64)
    }
    fn inactive_params(&self, params: &Params) -> Vec<(&'static str, &'static str)> {
        super::collision_run::inactive_scenario_params(params)
    }
    fn run(
        &self,
        input: &Inputs,
        params: &Params,
        progress: &Progress,
    ) -> Result<Outcome, LessonError> {
        let settings = ResponseSettings::try_from(params)?;
        let mut outcome = Outcome::default();
        let e = settings.restitution;
        let model = match settings.inertia {
            InertiaModel::PointMasses => MassModel::PointMasses,
            InertiaModel::Solid => MassModel::Solid,
        };
        let after = settings.after;
        progress.report(0.0, "building the bodies");
        let bodies = build_bodies(input, &settings.scenario, &mut outcome)?;
        outcome.timing("bodies", bodies.build_secs);
        progress.check()?;
        let found = search(&bodies, ProxyKind::Mesh, ToiMethod::Ca, progress)?;
        impact_metrics(&mut outcome, &found);
        let i = &found.impact;
        let (Some(t), Some(p), Some(n)) = (i.toi, i.contact_point, i.contact_normal) else {
            outcome.notes.push("no contact, so no response".into());
            scene(&mut outcome, &bodies, &found, None);
            return Ok(outcome);
        };
        let mut states = Vec::new();
        for (k, body) in bodies.bodies.iter().enumerate() {
            let no_mass = || LessonError::NoMass {
                body: k + 1,
                mesh: body.mesh_name.clone(),
                why: body
                    .solid_problem
                    .clone()
                    .unwrap_or_else(|| "it is not a solid".to_owned()),
            };
            // The point-mass model is the lab's throughout: its centre (the vertices'
            // mean) carries the tensor, the lever arms and the motion after.
            let state = BodyState::of_model(body, t, model).ok_or_else(no_mass)?;
            let mp = body.mass_properties.ok_or_else(no_mass)?;
            let solid = mp.inertia_matrix() * body.density;
            let lumped = mp.point_mass_matrix() * body.density;
            // The trace (the sum of the principal moments, 2∫r² dm) compares the two
            // models in one number that does not depend on the axes.
            let (name_solid, name_points) = if k == 0 {
                ("inertia_trace_solid_1", "inertia_trace_point_masses_1")
            } else {
                ("inertia_trace_solid_2", "inertia_trace_point_masses_2")
            };
            // How far the lab's centre (the vertices' mean) lies from the solid's,
            // absolutely and as a share of the body's reach from its centre of mass.
            if model == MassModel::PointMasses && k == 0 {
                let offset = model.center(body).distance(body.motion.center_of_mass);
                outcome.metric("center_offset_1", offset, "units");
                outcome.metric(
                    "center_offset_1_relative",
                    offset / body.radius_about_pivot.max(f64::MIN_POSITIVE),
                    "",
                );
            }
            let trace = |m: DMat3| m.x_axis.x + m.y_axis.y + m.z_axis.z;
            outcome.metric(name_solid, trace(solid), "mass·units²");
            outcome.metric(name_points, trace(lumped), "mass·units²");
            states.push(state);
        }
        spin_ledger(&mut outcome, &bodies.bodies[0], t);
        let (a, b) = (states[0], states[1]);
        let r = respond(&a, &b, p, n, e, bodies.scenario.contact_duration);
        outcome.metric("mass_1", a.mass, "mass");
        outcome.metric("mass_2", b.mass, "mass");
        outcome.metric("impulse", r.impulse, "mass·units/s");
        outcome.metric("force", r.force, "mass·units/s²");
        outcome.metric("normal_speed_before", r.normal_speed_before, "units/s");
        // K's four terms: each body's ease of being pushed (1/m) and of being turned
        // at the contact point; the energy e < 1 costs is (1 − e²) · ½ v_n² / K.
        let [push_1, push_2, turn_1, turn_2] = r.denominator_terms;
        outcome.metric("k_push_1", push_1, "1/mass");
        outcome.metric("k_push_2", push_2, "1/mass");
        outcome.metric("k_turn_1", turn_1, "1/mass");
        outcome.metric("k_turn_2", turn_2, "1/mass");
        let k: f64 = r.denominator_terms.iter().sum();
        outcome.metric(
            "energy_lost_predicted",
            (1.0 - e * e) * 0.5 * r.normal_speed_before.powi(2) / k.max(f64::MIN_POSITIVE),
            "mass·units²/s²",
        );
        outcome.metric("normal_speed_after", r.normal_speed_after, "units/s");
        outcome.metric("energy_before", r.ledger_before.energy, "mass·units²/s²");
        outcome.metric("energy_after", r.ledger_after.energy, "mass·units²/s²");
        let relative =
            |x: DVec3, y: DVec3, scale: f64| (x - y).length() / scale.max(f64::MIN_POSITIVE);
        let p_scale = a.momentum().length() + b.momentum().length();
        let l_scale = a.angular_momentum().length() + b.angular_momentum().length();
        outcome.metric(
            "energy_change_relative",
            (r.ledger_after.energy - r.ledger_before.energy)
                / r.ledger_before.energy.max(f64::MIN_POSITIVE),
            "",
        );
        outcome.metric(
            "momentum_change_relative",
            relative(r.ledger_after.momentum, r.ledger_before.momentum, p_scale),
            "",
        );
        outcome.metric(
            "angular_momentum_change_relative",
            relative(
                r.ledger_after.angular_momentum,
                r.ledger_before.angular_momentum,
                l_scale,
            ),
            "",
        );
        outcome.metric("speed_1_after", r.after_1.velocity.length(), "units/s");
        outcome.metric("spin_1_after", r.after_1.angular_velocity.length(), "rad/s");
        let motions = motions_after(&bodies.bodies[0], &bodies.bodies[1], t, &r, model);
        let end = t * (1.0 + after);
        scene(
            &mut outcome,
            &bodies,
            &found,
            (after > 0.0).then_some((end, [motions.0, motions.1])),
        );
        // The impulse on body 1, −j n, from the contact point (its length is fixed: the
        // metrics give its size), in place of B3's contact normal: the two lie on one
        // line, opposite ways, and would read as one double-headed arrow.
        if r.impulse > 0.0 {
            outcome.scene.arrows.push(super::Arrows::at_contact(
                format!(
                    "impulse on body 1, −j n (j = {}; on body 2 it is +j n)",
                    super::format::quantity(r.impulse, "mass·units/s")
                ),
                (p, -n * contact_arrow_length(&bodies)),
                IMPULSE_COLOR,
                near_contact(t, end),
            ));
        }
        if let Some(anim) = &mut outcome.scene.animation {
            anim.initial_secs = t;
        }
        Ok(outcome)
    }
}

/// Body 1's own rotation from t = 0 to the contact at `t`, before the impulse: how
/// much its angular momentum about its centre of mass (`momentum_drift_1`, relative)
/// and its rotational energy (`energy_drift_1`) changed under the scenario's motion,
/// what constant Ω from the same start would have done to the momentum
/// (`momentum_drift_rigid_1`: `R(t) I Rᵀ Ω` with `R(t) = exp([Ω]× t) R0`), and the
/// series `axis_along_momentum`: the component of the body's middle principal axis
/// along the direction of its momentum at t = 0, whose sign changes are the flips
/// (`flips_1`, the first at `first_flip_1`; only for a body whose three principal
/// moments differ by more than 1 %). Nothing for a body that does not turn.
fn spin_ledger(outcome: &mut Outcome, body: &Body, t: f64) {
    let (Some(start), Some(end), Some(inertia), Some(mp)) = (
        BodyState::of(body, 0.0),
        BodyState::of(body, t),
        body.inertia(),
        body.mass_properties,
    ) else {
        return;
    };
    let own = |s: &BodyState| s.inertia * s.angular_velocity;
    let energy = |s: &BodyState| 0.5 * s.angular_velocity.dot(own(s));
    let l0 = own(&start);
    if l0.length() == 0.0 {
        return;
    }
    let relative = |x: f64, scale: f64| x / scale.max(f64::MIN_POSITIVE);
    outcome.metric(
        "momentum_drift_1",
        relative((own(&end) - l0).length(), l0.length()),
        "",
    );
    outcome.metric(
        "energy_drift_1",
        relative((energy(&end) - energy(&start)).abs(), energy(&start)),
        "",
    );
    let omega = start.angular_velocity;
    let r0 = body.pose(0.0).rotation;
    let turned = DMat3::from_axis_angle(omega.normalize(), omega.length() * t) * r0;
    let rigid = turned * inertia * turned.transpose() * omega;
    outcome.metric(
        "momentum_drift_rigid_1",
        relative((rigid - l0).length(), l0.length()),
        "",
    );
    // The flips need three distinct moments (an axisymmetric body's middle axis is
    // any axis of its equal pair).
    let [i1, i2, i3] = mp.principal_moments;
    if i2 - i1 < 0.01 * i2 || i3 - i2 < 0.01 * i2 {
        return;
    }
    let middle = DVec3::from_array(mp.principal_axes[1]);
    let direction = l0.normalize();
    const SAMPLES: usize = 600;
    let points: Vec<[f64; 2]> = (0..=SAMPLES)
        .map(|k| {
            let s = t * k as f64 / SAMPLES as f64;
            [s, (body.pose(s).rotation * middle).dot(direction)]
        })
        .collect();
    // Each sign change's time, interpolated linearly between its two samples.
    let crossings: Vec<f64> = points
        .windows(2)
        .filter(|w| (w[0][1] > 0.0) != (w[1][1] > 0.0))
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            a[0] + (b[0] - a[0]) * a[1] / (a[1] - b[1])
        })
        .collect();
    outcome.count("flips_1", crossings.len(), "");
    if let Some(first) = crossings.first() {
        outcome.metric("first_flip_1", *first, "s");
    }
    outcome.series.push(super::Series::line(
        "axis_along_momentum",
        "t (s)",
        "body 1's middle axis · L(0)/|L(0)|",
        points,
    ));
}
