//! How a rigid body moves: a named transform `world_from_body(t)` for each of two
//! motion models, and a bound on the speed of any of its points.
//!
//! Conventions: a body's frame holds its (scaled) mesh vertices; `position` is where
//! the body's origin is at t = 0; `R0 = Rx(α)·Ry(β)·Rz(γ)` from `orientation_deg`
//! (α, β, γ in degrees); `U` the velocity (units/s) and `Ω` the angular velocity
//! (rad/s), both in world axes for `rigid`.

use serde::{Deserialize, Serialize};

use crate::math::{DMat3, DVec3};

/// The two motion models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MotionModel {
    /// Physical rigid motion: the centre of mass c moves as `position + R0·c + U·t`,
    /// and the body turns about it with constant world angular velocity:
    /// `R(t) = exp([Ω]× t)·R0`.
    #[default]
    Rigid,
    /// The lab's model, kept to reproduce it: `R(t) = R0·Rx(Ωx t)·Ry(Ωy t)·Rz(Ωz t)`
    /// about the body's origin (its own axes, not the centre of mass), the origin at
    /// `position + U·t`.
    LabEuler,
}

impl MotionModel {
    /// The name used in scenario files and on the command line.
    pub fn id(self) -> &'static str {
        match self {
            Self::Rigid => "rigid",
            Self::LabEuler => "lab-euler",
        }
    }

    /// The model named `id`.
    pub fn from_id(id: &str) -> Option<Self> {
        [Self::Rigid, Self::LabEuler]
            .into_iter()
            .find(|m| m.id() == id)
    }
}

/// `Rx(x)·Ry(y)·Rz(z)`, angles in radians.
pub fn euler_xyz(angles: DVec3) -> DMat3 {
    DMat3::from_rotation_x(angles.x)
        * DMat3::from_rotation_y(angles.y)
        * DMat3::from_rotation_z(angles.z)
}

/// A rigid transform `p ↦ rotation·p + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation (orthonormal, det +1).
    pub rotation: DMat3,
    /// Translation.
    pub translation: DVec3,
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Self = Self {
        rotation: DMat3::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// Maps a point.
    #[inline]
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// `self ∘ other` (other first).
    pub fn then_after(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }
}

/// One body's motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMotion {
    /// The model.
    pub model: MotionModel,
    /// The body origin at t = 0 (world).
    pub position: DVec3,
    /// R0.
    pub orientation: DMat3,
    /// U (world).
    pub velocity: DVec3,
    /// Ω (rad/s; world axes for `rigid`, the body's successive Euler axes for
    /// `lab-euler`).
    pub angular_velocity: DVec3,
    /// The solid centre of mass in the body frame (the pivot of `rigid`).
    pub center_of_mass: DVec3,
    /// The time at which `position` and `orientation` hold (0, or the contact time
    /// for the motion after a collision response).
    pub start_time: f64,
}

impl BodyMotion {
    /// The body's pose at time `t` (seconds).
    pub fn world_from_body(&self, t: f64) -> Pose {
        let t = t - self.start_time;
        match self.model {
            MotionModel::Rigid => {
                let w = self.angular_velocity;
                let angle = w.length() * t;
                let turn = if angle != 0.0 {
                    DMat3::from_axis_angle(w.normalize(), angle)
                } else {
                    DMat3::IDENTITY
                };
                let rotation = turn * self.orientation;
                let center =
                    self.position + self.orientation * self.center_of_mass + self.velocity * t;
                Pose {
                    rotation,
                    translation: center - rotation * self.center_of_mass,
                }
            }
            MotionModel::LabEuler => Pose {
                rotation: self.orientation * euler_xyz(self.angular_velocity * t),
                translation: self.position + self.velocity * t,
            },
        }
    }

    /// The rigid motion that continues from `pose` at time `t0` with centre-of-mass
    /// velocity `velocity` and world angular velocity `angular_velocity` (the motion
    /// after a collision response).
    pub fn continued_from(
        &self,
        pose: &Pose,
        t0: f64,
        velocity: DVec3,
        angular_velocity: DVec3,
    ) -> Self {
        // position + R0·c = the world centre of mass at t0.
        let center = pose.apply(self.center_of_mass);
        Self {
            model: MotionModel::Rigid,
            position: center - pose.rotation * self.center_of_mass,
            orientation: pose.rotation,
            velocity,
            angular_velocity,
            center_of_mass: self.center_of_mass,
            start_time: t0,
        }
    }

    /// The world velocity of the centre of mass at `t`.
    pub fn center_of_mass_velocity(&self, t: f64) -> DVec3 {
        self.point_velocity(self.center_of_mass_at(t), t)
    }

    /// The world centre of mass at `t`.
    pub fn center_of_mass_at(&self, t: f64) -> DVec3 {
        self.world_from_body(t).apply(self.center_of_mass)
    }

    /// The point about which the body turns, in the body frame: the centre of mass
    /// for `rigid`, the origin for `lab-euler`.
    pub fn pivot(&self) -> DVec3 {
        match self.model {
            MotionModel::Rigid => self.center_of_mass,
            MotionModel::LabEuler => DVec3::ZERO,
        }
    }

    /// A bound on |angular velocity| over all time: |Ω| for `rigid`; for `lab-euler`
    /// the angular velocity is `R0·(Ωx x̂ + Rx Ωy ŷ + Rx Ry Ωz ẑ)`, whose length is at
    /// most |Ωx| + |Ωy| + |Ωz|.
    pub fn angular_speed_bound(&self) -> f64 {
        match self.model {
            MotionModel::Rigid => self.angular_velocity.length(),
            MotionModel::LabEuler => {
                let w = self.angular_velocity;
                w.x.abs() + w.y.abs() + w.z.abs()
            }
        }
    }

    /// A bound α on the acceleration of any body point over all time: |ẍ| ≤ α·|x − pivot|
    /// (the pivot moves at constant velocity in both models, so all the acceleration
    /// comes from the turning, `ω̇ × r + ω × (ω × r)`).
    ///
    /// `rigid`: ω is constant, so α = |Ω|² (the centripetal term). `lab-euler`: with
    /// ω = R0·(Ωx x̂ + Rx Ωy ŷ + Rx Ry Ωz ẑ), differentiating the rotated axes gives
    /// ω̇ = R0·(Ωx x̂ × Rx Ωy ŷ + (Ωx x̂ + Rx Ωy ŷ) × Rx Ry Ωz ẑ), so
    /// |ω̇| ≤ |Ωx Ωy| + (|Ωx| + |Ωy|)|Ωz| and α = (|Ωx| + |Ωy| + |Ωz|)² + |ω̇|.
    pub fn acceleration_bound(&self) -> f64 {
        let w = self.angular_velocity.abs();
        match self.model {
            MotionModel::Rigid => self.angular_velocity.length_squared(),
            MotionModel::LabEuler => {
                let sum = w.x + w.y + w.z;
                sum * sum + w.x * w.y + (w.x + w.y) * w.z
            }
        }
    }

    /// The linear velocity of the pivot (constant in both models).
    pub fn pivot_velocity(&self) -> DVec3 {
        self.velocity
    }

    /// A bound on the speed of any point within `radius` of the pivot.
    pub fn speed_bound(&self, radius: f64) -> f64 {
        self.velocity.length() + self.angular_speed_bound() * radius
    }

    /// The world velocity of the body point that is at world `p` at time `t` (for
    /// `rigid`: U + Ω × (p − c(t))). For `lab-euler` the angular velocity at `t` is
    /// differentiated from the Euler product.
    pub fn point_velocity(&self, p: DVec3, t: f64) -> DVec3 {
        // (world_from_body and world_angular_velocity both shift by start_time.)
        let pivot = self.world_from_body(t).apply(self.pivot());
        self.velocity + self.world_angular_velocity(t).cross(p - pivot)
    }

    /// The world angular velocity at `t`.
    pub fn world_angular_velocity(&self, t: f64) -> DVec3 {
        let t = t - self.start_time;
        match self.model {
            MotionModel::Rigid => self.angular_velocity,
            MotionModel::LabEuler => {
                let w = self.angular_velocity;
                let rx = DMat3::from_rotation_x(w.x * t);
                let ry = DMat3::from_rotation_y(w.y * t);
                self.orientation
                    * (DVec3::X * w.x + rx * (DVec3::Y * w.y) + rx * ry * (DVec3::Z * w.z))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(model: MotionModel) -> BodyMotion {
        BodyMotion {
            model,
            position: DVec3::new(1.0, 2.0, 3.0),
            orientation: euler_xyz(DVec3::new(0.3, -0.2, 0.5)),
            velocity: DVec3::new(0.5, -1.0, 0.25),
            angular_velocity: DVec3::new(0.7, 0.2, -0.4),
            center_of_mass: DVec3::new(0.2, 0.1, -0.3),
            start_time: 0.0,
        }
    }

    #[test]
    fn rigid_centre_of_mass_moves_in_a_line_and_turns_at_constant_rate() {
        let m = motion(MotionModel::Rigid);
        let c0 = m.center_of_mass_at(0.0);
        assert!(c0.distance(m.position + m.orientation * m.center_of_mass) < 1e-15);
        for t in [0.5, 1.0, 3.0] {
            assert!(m.center_of_mass_at(t).distance(c0 + m.velocity * t) < 1e-13);
        }
        // Rotation by |Ω| t about Ω: the relative rotation R(t)·R0ᵀ keeps Ω fixed.
        let r = m.world_from_body(2.0).rotation * m.orientation.transpose();
        assert!((r * m.angular_velocity).distance(m.angular_velocity) < 1e-13);
    }

    #[test]
    fn point_velocity_matches_finite_differences_in_both_models() {
        for model in [MotionModel::Rigid, MotionModel::LabEuler] {
            let m = motion(model);
            let body_point = DVec3::new(0.9, -0.4, 0.6);
            let (t, h) = (1.3, 1e-6);
            let at = |s: f64| m.world_from_body(s).apply(body_point);
            let fd = (at(t + h) - at(t - h)) / (2.0 * h);
            let v = m.point_velocity(at(t), t);
            assert!(v.distance(fd) < 1e-7, "{model:?}: {v} vs {fd}");
            // And the speed stays within the bound.
            let r = (body_point - m.pivot()).length();
            assert!(v.length() <= m.speed_bound(r) + 1e-12);
        }
    }

    /// The acceleration of body points, by second differences over many times and
    /// points, never exceeds `acceleration_bound() · |x − pivot|`, and reaches 60 % of it
    /// somewhere for `rigid`, 30 % for `lab-euler` (so the bound is not vacuous).
    #[test]
    fn point_acceleration_stays_within_the_bound_in_both_models() {
        for model in [MotionModel::Rigid, MotionModel::LabEuler] {
            let m = motion(model);
            let alpha = m.acceleration_bound();
            let h = 1e-4;
            let mut tightest: f64 = 0.0;
            for k in 0..200 {
                let t = 0.05 * k as f64;
                for p in [
                    DVec3::new(0.9, -0.4, 0.6),
                    DVec3::new(-1.5, 0.2, 0.1),
                    DVec3::new(0.0, 0.0, 2.0),
                ] {
                    let at = |s: f64| m.world_from_body(s).apply(p);
                    let acc = (at(t + h) - 2.0 * at(t) + at(t - h)) / (h * h);
                    let r = (p - m.pivot()).length();
                    assert!(
                        acc.length() <= alpha * r * (1.0 + 1e-5) + 1e-6,
                        "{model:?} t = {t}: |a| = {} > {}",
                        acc.length(),
                        alpha * r
                    );
                    tightest = tightest.max(acc.length() / (alpha * r));
                }
            }
            // |ω| ≤ |Ωx| + |Ωy| + |Ωz| is loose for lab-euler, whose axes are never
            // all aligned.
            let floor = if model == MotionModel::Rigid {
                0.6
            } else {
                0.3
            };
            assert!(
                tightest > floor,
                "{model:?}: at most {tightest} of the bound"
            );
        }
    }

    #[test]
    fn lab_euler_turns_about_the_origin_in_body_axes() {
        let m = motion(MotionModel::LabEuler);
        let t = 0.8;
        let pose = m.world_from_body(t);
        assert!(
            pose.apply(DVec3::ZERO)
                .distance(m.position + m.velocity * t)
                < 1e-15
        );
        let expected = m.orientation
            * DMat3::from_rotation_x(0.7 * t)
            * DMat3::from_rotation_y(0.2 * t)
            * DMat3::from_rotation_z(-0.4 * t);
        assert!(
            (pose.rotation - expected)
                .abs()
                .to_cols_array()
                .iter()
                .all(|x| *x < 1e-15)
        );
    }
}
