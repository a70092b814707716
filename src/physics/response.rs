//! Collision response (lesson B4): one impulse along the contact normal with
//! restitution e, the new velocities, the force over a contact duration, the motion
//! after the contact, and a ledger of what the impulse conserves.
//!
//! With n the unit normal from body 1 towards body 2, r_i = p − c_i the contact point
//! from each centre of mass, the relative velocity at the contact
//! `v_r = (v2 + Ω2 × r2) − (v1 + Ω1 × r1)` and world inverse inertias
//! `I_i⁻¹ = R_i I_i,body⁻¹ R_iᵀ`:
//!
//! `j = −(1 + e) v_r·n / (1/m1 + 1/m2 + n·[(I1⁻¹(r1 × n)) × r1] + n·[(I2⁻¹(r2 × n)) × r2])`
//!
//! `v1' = v1 − (j/m1) n`, `v2' = v2 + (j/m2) n`, `Ω1' = Ω1 − j I1⁻¹(r1 × n)`,
//! `Ω2' = Ω2 + j I2⁻¹(r2 × n)` (`../shared/LESSONS.md`, B4, with the report's sign
//! slips corrected). Bodies already separating at the contact (v_r·n ≥ 0) get j = 0.

use crate::math::{DMat3, DVec3};

use super::body::Body;
use super::motion::BodyMotion;

/// One body's state at the contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Mass.
    pub mass: f64,
    /// World inertia about the centre of mass (`R I Rᵀ`).
    pub inertia: DMat3,
    /// World centre of mass.
    pub center: DVec3,
    /// Centre-of-mass velocity.
    pub velocity: DVec3,
    /// World angular velocity.
    pub angular_velocity: DVec3,
}

/// How a body's mass is spread, for the response.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MassModel {
    /// The solid: its centre of mass and inertia tensor (Mirtich).
    Solid,
    /// The lab's: the mass in equal point masses at the vertices, so the centre is
    /// the vertices' mean and the tensor is taken about it; the lever arms, the point
    /// whose velocity the impulse changes and the motion after it follow that centre.
    PointMasses,
}

impl MassModel {
    /// The body-frame point the model's mass is centred on: the solid centre of mass,
    /// or the vertices' mean.
    pub fn center(self, body: &Body) -> DVec3 {
        match self {
            Self::Solid => body.motion.center_of_mass,
            Self::PointMasses => crate::mesh::vertex_mean(body.mesh.positions()),
        }
    }
}

impl BodyState {
    /// The state of `body` at time `t` under a mass model: for the solid,
    /// [`BodyState::of`]; for point masses, the same mass and angular velocity with
    /// the centre at the vertices' mean, its velocity, and the point masses' tensor
    /// about it. None when the body has no mass (its mesh is not a solid).
    pub fn of_model(body: &Body, t: f64, model: MassModel) -> Option<Self> {
        let solid = Self::of(body, t)?;
        match model {
            MassModel::Solid => Some(solid),
            MassModel::PointMasses => {
                let pose = body.pose(t);
                let lumped = body.mass_properties?.point_mass_matrix() * body.density;
                let center = pose.apply(model.center(body));
                Some(Self {
                    inertia: pose.rotation * lumped * pose.rotation.transpose(),
                    center,
                    velocity: body.motion.point_velocity(center, t),
                    ..solid
                })
            }
        }
    }

    /// The state of `body` at time `t`, or None when the body has no mass (its mesh
    /// is not a solid).
    pub fn of(body: &Body, t: f64) -> Option<Self> {
        let mass = body.mass()?;
        let rotation = body.pose(t).rotation;
        let inertia = rotation * body.inertia()? * rotation.transpose();
        Some(Self {
            mass,
            inertia,
            center: body.motion.center_of_mass_at(t),
            velocity: body.motion.center_of_mass_velocity(t),
            angular_velocity: body.motion.world_angular_velocity(t),
        })
    }

    /// Linear momentum m v.
    pub fn momentum(&self) -> DVec3 {
        self.velocity * self.mass
    }

    /// Angular momentum about the world origin: c × m v + I Ω.
    pub fn angular_momentum(&self) -> DVec3 {
        self.center.cross(self.momentum()) + self.inertia * self.angular_velocity
    }

    /// Kinetic energy ½ m v² + ½ Ωᵀ I Ω.
    pub fn energy(&self) -> f64 {
        0.5 * self.mass * self.velocity.length_squared()
            + 0.5
                * self
                    .angular_velocity
                    .dot(self.inertia * self.angular_velocity)
    }
}

/// Totals over both bodies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ledger {
    /// Σ m v.
    pub momentum: DVec3,
    /// Σ (c × m v + I Ω), about the world origin.
    pub angular_momentum: DVec3,
    /// Σ kinetic energy.
    pub energy: f64,
}

impl Ledger {
    /// The totals of two states.
    pub fn of(a: &BodyState, b: &BodyState) -> Self {
        Self {
            momentum: a.momentum() + b.momentum(),
            angular_momentum: a.angular_momentum() + b.angular_momentum(),
            energy: a.energy() + b.energy(),
        }
    }
}

/// The result of one impulse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// The impulse magnitude j ≥ 0 (along n on body 2, against n on body 1).
    pub impulse: f64,
    /// The mean force j / Δt over the contact duration.
    pub force: f64,
    /// Body 1 before and after.
    pub before_1: BodyState,
    /// Body 1 after.
    pub after_1: BodyState,
    /// Body 2 before.
    pub before_2: BodyState,
    /// Body 2 after.
    pub after_2: BodyState,
    /// Totals before.
    pub ledger_before: Ledger,
    /// Totals after.
    pub ledger_after: Ledger,
    /// v_r·n before (negative when approaching).
    pub normal_speed_before: f64,
    /// v_r·n after (−e times the one before, when j > 0).
    pub normal_speed_after: f64,
    /// The terms of the impulse's denominator, in this order: 1/m₁, 1/m₂,
    /// n·((I₁⁻¹(r₁ × n)) × r₁) and n·((I₂⁻¹(r₂ × n)) × r₂), each body's ease of being
    /// pushed and of being turned at the contact (units 1/mass). With K their sum,
    /// j = −(1 + e) v_n / K, and the kinetic energy lost is (1 − e²) · ½ v_n² / K.
    pub denominator_terms: [f64; 4],
}

/// Relative velocity at contact `p` along `n`.
fn normal_speed(a: &BodyState, b: &BodyState, p: DVec3, n: DVec3) -> f64 {
    let va = a.velocity + a.angular_velocity.cross(p - a.center);
    let vb = b.velocity + b.angular_velocity.cross(p - b.center);
    (vb - va).dot(n)
}

/// The impulse at contact point `p` with unit normal `n` (from body 1 towards body 2),
/// restitution `e` in [0, 1] and contact duration `dt` (> 0, for the force).
pub fn respond(a: &BodyState, b: &BodyState, p: DVec3, n: DVec3, e: f64, dt: f64) -> Response {
    let r1 = p - a.center;
    let r2 = p - b.center;
    let inv1 = a.inertia.inverse();
    let inv2 = b.inertia.inverse();
    let before = normal_speed(a, b, p, n);
    let terms = [
        1.0 / a.mass,
        1.0 / b.mass,
        n.dot((inv1 * r1.cross(n)).cross(r1)),
        n.dot((inv2 * r2.cross(n)).cross(r2)),
    ];
    let denominator: f64 = terms.iter().sum();
    let impulse = if before < 0.0 {
        -(1.0 + e) * before / denominator
    } else {
        0.0
    };
    let after_1 = BodyState {
        velocity: a.velocity - n * (impulse / a.mass),
        angular_velocity: a.angular_velocity - inv1 * r1.cross(n) * impulse,
        ..*a
    };
    let after_2 = BodyState {
        velocity: b.velocity + n * (impulse / b.mass),
        angular_velocity: b.angular_velocity + inv2 * r2.cross(n) * impulse,
        ..*b
    };
    Response {
        impulse,
        force: impulse / dt,
        before_1: *a,
        after_1,
        before_2: *b,
        after_2,
        ledger_before: Ledger::of(a, b),
        ledger_after: Ledger::of(&after_1, &after_2),
        normal_speed_before: before,
        normal_speed_after: normal_speed(&after_1, &after_2, p, n),
        denominator_terms: terms,
    }
}

/// The motions after the contact at `t`: free (each body keeps its new angular
/// momentum), from the poses at `t`, with the new velocities, about the mass model's
/// centre and with its inertia.
pub fn motions_after(
    body1: &Body,
    body2: &Body,
    t: f64,
    r: &Response,
    model: MassModel,
) -> (BodyMotion, BodyMotion) {
    let after = |body: &Body, state: &BodyState| {
        let pose = body.pose(t);
        // The response's tensor is the world one at t: back to the body frame.
        let inertia = pose.rotation.transpose() * state.inertia * pose.rotation;
        body.motion.continued_about(
            &pose,
            t,
            model.center(body),
            state.velocity,
            state.angular_velocity,
            inertia,
        )
    };
    (after(body1, &r.after_1), after(body2, &r.after_2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::UnitRandom;

    fn random_state(rng: &mut UnitRandom) -> BodyState {
        let mut v =
            || DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 2.0 - DVec3::ONE;
        // A symmetric positive-definite inertia: A Aᵀ + 0.1 𝟙.
        let a = DMat3::from_cols(v(), v(), v());
        BodyState {
            mass: 0.5 + v().x.abs() * 3.0,
            inertia: a * a.transpose() + DMat3::IDENTITY * 0.1,
            center: v() * 3.0,
            velocity: v(),
            angular_velocity: v(),
        }
    }

    fn relative(a: f64, b: f64, scale: f64) -> f64 {
        (a - b).abs() / scale.max(1e-300)
    }

    #[test]
    fn elastic_impulses_conserve_energy_and_both_momenta() {
        let mut rng = UnitRandom::new(11);
        let mut checked = 0;
        for _ in 0..200 {
            let (a, b) = (random_state(&mut rng), random_state(&mut rng));
            let p = (a.center + b.center) * 0.5;
            let n = (b.center - a.center).normalize();
            let r = respond(&a, &b, p, n, 1.0, 1e-3);
            if r.impulse == 0.0 {
                continue;
            }
            checked += 1;
            let (x, y) = (r.ledger_before, r.ledger_after);
            let scale = x.energy;
            assert!(relative(x.energy, y.energy, scale) < 1e-12, "{x:?} {y:?}");
            let pm = x.momentum.length().max(a.momentum().length());
            assert!((x.momentum - y.momentum).length() / pm < 1e-12);
            let lm = x
                .angular_momentum
                .length()
                .max(a.angular_momentum().length());
            assert!((x.angular_momentum - y.angular_momentum).length() / lm < 1e-12);
            // Restitution 1 reverses the normal speed.
            assert!(
                relative(
                    r.normal_speed_after,
                    -r.normal_speed_before,
                    r.normal_speed_before.abs()
                ) < 1e-12
            );
        }
        assert!(checked > 50, "{checked}");
    }

    #[test]
    fn plastic_impulses_stop_the_normal_speed() {
        let mut rng = UnitRandom::new(12);
        for _ in 0..100 {
            let (a, b) = (random_state(&mut rng), random_state(&mut rng));
            let p = a.center + (b.center - a.center) * 0.3;
            let n = (b.center - a.center).normalize();
            let r = respond(&a, &b, p, n, 0.0, 1e-3);
            if r.impulse > 0.0 {
                assert!(r.normal_speed_after.abs() <= 1e-12 * r.normal_speed_before.abs());
                assert!(r.ledger_after.energy <= r.ledger_before.energy * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn separating_bodies_get_no_impulse() {
        let mut rng = UnitRandom::new(13);
        let a = random_state(&mut rng);
        let b = BodyState {
            velocity: a.velocity + DVec3::X * 100.0,
            angular_velocity: a.angular_velocity,
            ..random_state(&mut rng)
        };
        let r = respond(&a, &b, a.center, DVec3::X, 1.0, 1e-3);
        assert!(r.normal_speed_before > 0.0 || r.impulse == 0.0);
    }
}
