//! How a rigid body moves: a named transform `world_from_body(t)` for each of three
//! motion models, and bounds on the speed and acceleration of any of its points.
//!
//! Conventions: a body's frame holds its (scaled) mesh vertices; `position` is where
//! the body's origin is at t = 0; `R0 = Rx(α)·Ry(β)·Rz(γ)` from `orientation_deg`
//! (α, β, γ in degrees); `U` the velocity (units/s) and `Ω` the angular velocity
//! (rad/s), both in world axes for `rigid` and `free` (for `free`, Ω is the angular
//! velocity at the start).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::math::{DMat3, DVec3};

use super::free_spin::FreeSpin;

crate::id_enum! {
    /// The three motion models.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
    #[serde(rename_all = "kebab-case")]
    pub enum MotionModel {
        /// Constant angular velocity about the centre of mass: c moves as `position +
        /// R0·c + U·t`, and the body turns about it with constant world angular
        /// velocity, `R(t) = exp([Ω]× t)·R0`. Kinematics, not free motion: a free body
        /// keeps its angular momentum, and constant Ω is torque-free only about a
        /// principal axis or for equal principal moments.
        #[default]
        Rigid = "rigid",
        /// Torque-free motion: c moves as for `rigid`, and the body turns about it
        /// keeping its angular momentum `L = R0 I R0ᵀ Ω` fixed in the world, so that its
        /// angular velocity `ω(t) = R(t) I⁻¹ R(t)ᵀ L` starts at Ω and moves both over the
        /// body and in space
        /// ([`FreeSpin`]; I the body's inertia about its centre of mass). The motion
        /// after a collision response is always this one.
        Free = "free",
        /// The lab's model, kept to reproduce it: `R(t) = R0·Rx(Ωx t)·Ry(Ωy t)·Rz(Ωz t)`
        /// about the body's origin (its own axes, not the centre of mass), the origin at
        /// `position + U·t`.
        LabEuler = "lab-euler",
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
#[derive(Debug, Clone, PartialEq)]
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
    /// For `free`: the rotation, from the body's inertia ([`BodyMotion::with_inertia`],
    /// which [`super::Body::new`] calls). Until it is set a `free` motion turns as
    /// `rigid` does.
    pub spin: Option<Arc<FreeSpin>>,
}

impl BodyMotion {
    /// The motion with its free rotation worked out from the body-frame inertia
    /// `inertia` about `center_of_mass` (for `free`; other models are returned as
    /// they are). A tensor that is not positive definite leaves the body turning at
    /// constant Ω, as `rigid` does.
    pub fn with_inertia(mut self, inertia: DMat3) -> Self {
        if self.model == MotionModel::Free {
            self.spin = FreeSpin::new(inertia, self.orientation, self.angular_velocity)
                .ok()
                .map(Arc::new);
        }
        self
    }

    /// The free rotation, for `free` once it is worked out.
    fn free_spin(&self) -> Option<&FreeSpin> {
        match self.model {
            MotionModel::Free => self.spin.as_deref(),
            _ => None,
        }
    }

    /// Whether `seconds` after the start stay within what a `free` motion can
    /// integrate (always, for the other models): Err with what to do.
    pub fn check_span(&self, seconds: f64) -> Result<(), String> {
        self.free_spin().map_or(Ok(()), |s| s.turn_within(seconds))
    }

    /// The body's pose at time `t` (seconds).
    pub fn world_from_body(&self, t: f64) -> Pose {
        let t = t - self.start_time;
        match self.model {
            MotionModel::Rigid | MotionModel::Free => {
                let rotation = match self.free_spin() {
                    Some(spin) => spin.rotation_at(t),
                    None => {
                        let w = self.angular_velocity;
                        let angle = w.length() * t;
                        let turn = if angle != 0.0 {
                            DMat3::from_axis_angle(w.normalize(), angle)
                        } else {
                            DMat3::IDENTITY
                        };
                        turn * self.orientation
                    }
                };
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

    /// The free motion that continues from `pose` at time `t0` in which the
    /// body-frame point `center` moves at `velocity` and the body, of body-frame
    /// inertia `inertia` about `center`, starts turning at world angular velocity
    /// `angular_velocity` and keeps its angular momentum (the motion after a
    /// collision response; `center` is the centre of the mass model the response used,
    /// the solid centre of mass or the point masses' mean, and becomes the new
    /// motion's `center_of_mass`).
    pub fn continued_about(
        &self,
        pose: &Pose,
        t0: f64,
        center: DVec3,
        velocity: DVec3,
        angular_velocity: DVec3,
        inertia: DMat3,
    ) -> Self {
        Self {
            model: MotionModel::Free,
            position: pose.translation,
            orientation: pose.rotation,
            velocity,
            angular_velocity,
            center_of_mass: center,
            start_time: t0,
            spin: None,
        }
        .with_inertia(inertia)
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
    /// for `rigid` and `free`, the origin for `lab-euler`.
    pub fn pivot(&self) -> DVec3 {
        match self.model {
            MotionModel::Rigid | MotionModel::Free => self.center_of_mass,
            MotionModel::LabEuler => DVec3::ZERO,
        }
    }

    /// A bound on |angular velocity| over all time: |Ω| for `rigid`. For `lab-euler`
    /// the angular velocity is `ω = R0·(Ωx x̂ + Ωy Rx ŷ + Ωz Rx Ry ẑ)`: the first two
    /// terms are orthogonal, and so are the last two (`ŷ·Ry ẑ = 0`), while
    /// `x̂·Rx Ry ẑ = sin θy`; so `|ω|² = |Ω|² + 2 Ωx Ωz sin θy ≤ |Ω|² + 2|Ωx Ωz|`, which
    /// is reached when Ωy turns θy through ±90° (and is at most the lab's `(|Ωx| + |Ωy| + |Ωz|)²`, far under it when
    /// all three turn: 5 against 9 for Ω = (a, a, a)).
    /// For `free`, [`FreeSpin::speed_bound`]: `min(|L| / I1, √(2E / I1))`.
    pub fn angular_speed_bound(&self) -> f64 {
        if let Some(spin) = self.free_spin() {
            return spin.speed_bound();
        }
        let w = self.angular_velocity;
        match self.model {
            MotionModel::Rigid | MotionModel::Free => w.length(),
            MotionModel::LabEuler => (w.length_squared() + 2.0 * (w.x * w.z).abs()).sqrt(),
        }
    }

    /// Whether the body stays where it starts: no velocity and no angular velocity
    /// (its pose is the same at every time).
    pub fn is_at_rest(&self) -> bool {
        self.velocity == DVec3::ZERO && self.angular_rate_sum() == 0.0
    }

    /// The lab's simple bound on |angular velocity|: |Ω| for `rigid`, |Ωx| + |Ωy| + |Ωz|
    /// for `lab-euler` (for `free`, its |ω| bound). It sizes the default fixed step
    /// (the lab's own rule), which the texts' fixed-step figures are measured with.
    pub fn angular_rate_sum(&self) -> f64 {
        if let Some(spin) = self.free_spin() {
            return spin.speed_bound();
        }
        let w = self.angular_velocity;
        match self.model {
            MotionModel::Rigid | MotionModel::Free => w.length(),
            MotionModel::LabEuler => w.x.abs() + w.y.abs() + w.z.abs(),
        }
    }

    /// The body-frame unit axis about which the body turns, when it turns about one
    /// fixed axis through the pivot for all time: always for `rigid` (the body-frame
    /// axis is `R0ᵀ Ω̂`, as `R(t) = exp([Ω]× t)·R0` keeps Ω fixed), and for `lab-euler`
    /// when at most one component of Ω is not zero (then `R(t) = R0·Rk(Ωk t)` turns
    /// about the body's own axis k). None when the body does not turn, or when its
    /// axis moves (`lab-euler` with two or more components, and `free` once its
    /// rotation is worked out: its ω moves over the body, even where a spin about a
    /// principal axis keeps it to rounding).
    pub fn body_axis(&self) -> Option<DVec3> {
        let w = self.angular_velocity;
        if self.free_spin().is_some() {
            return None;
        }
        match self.model {
            MotionModel::Rigid | MotionModel::Free => {
                (self.orientation.transpose() * w).try_normalize()
            }
            MotionModel::LabEuler => {
                let turning = [w.x, w.y, w.z].iter().filter(|c| **c != 0.0).count();
                if turning == 1 {
                    w.try_normalize()
                } else {
                    None
                }
            }
        }
    }

    /// How far the body-frame point `p` is from what it turns about: from the fixed
    /// axis through the pivot when there is one ([`Self::body_axis`]), else from the
    /// pivot. Its speed is at most `|U| + angular_speed_bound()·reach(p)`, and its
    /// acceleration at most `acceleration_bound()·reach(p)`: a point turning about a
    /// fixed axis moves as fast as its distance from the axis allows.
    pub fn reach(&self, p: DVec3) -> f64 {
        let r = p - self.pivot();
        match self.body_axis() {
            Some(axis) => (r - axis * r.dot(axis)).length(),
            None => r.length(),
        }
    }

    /// A bound α on the acceleration of any body point over all time: |ẍ| ≤ α·|x − pivot|
    /// (the pivot moves at constant velocity in both models, so all the acceleration
    /// comes from the turning, `ω̇ × r + ω × (ω × r)`, at most `(|ω̇| + |ω|²)·|r|`).
    ///
    /// `rigid`: ω is constant, so α = |Ω|² (the centripetal term). `lab-euler`:
    /// differentiating the rotated axes of ω (see [`Self::angular_speed_bound`]) gives
    /// `ω̇ = R0·Rx·(Ωz Ωy c, −Ωz Ωx c, Ωx Ωy − Ωz Ωy s)` with `s = sin θy`,
    /// `c = cos θy`, so `|ω̇|² = Ωz²(Ωx² + Ωy²)(1 − s²) + Ωy²(Ωx − Ωz s)²`, a concave
    /// quadratic in s whose largest value on [−1, 1] is at an end or at its vertex
    /// `s = −Ωy²/(Ωx Ωz)`; α = max |ω|² + max |ω̇| (7a² for Ω = (a, a, a), against the
    /// 12a² of the lab's sums).
    ///
    /// `free`: [`FreeSpin::acceleration_bound`], `ω_max² + |L| ω_max / I1`.
    pub fn acceleration_bound(&self) -> f64 {
        if let Some(spin) = self.free_spin() {
            return spin.acceleration_bound();
        }
        let w = self.angular_velocity;
        match self.model {
            MotionModel::Rigid | MotionModel::Free => w.length_squared(),
            MotionModel::LabEuler => {
                let spin = w.length_squared() + 2.0 * (w.x * w.z).abs();
                let turn = |s: f64| {
                    w.z * w.z * (w.x * w.x + w.y * w.y) * (1.0 - s * s)
                        + w.y * w.y * (w.x - w.z * s).powi(2)
                };
                let mut most = turn(-1.0).max(turn(1.0));
                if w.x * w.z != 0.0 {
                    most = most.max(turn((-w.y * w.y / (w.x * w.z)).clamp(-1.0, 1.0)));
                }
                spin + most.max(0.0).sqrt()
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
        if let Some(spin) = self.free_spin() {
            return spin.angular_velocity_at(t);
        }
        match self.model {
            MotionModel::Rigid | MotionModel::Free => self.angular_velocity,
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
            spin: None,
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

    /// The motion after an impulse starts where the body is, and the point it is
    /// continued about (the mass model's centre) moves in a line at the given velocity
    /// while the body turns about it.
    #[test]
    fn a_motion_continued_about_a_point_starts_at_the_pose_and_carries_that_point() {
        for model in [MotionModel::Rigid, MotionModel::LabEuler] {
            let m = motion(model);
            let (t0, pose) = (1.7, m.world_from_body(1.7));
            let center = DVec3::new(0.3, -0.2, 0.5);
            let (v, w) = (DVec3::new(0.4, 0.1, -0.3), DVec3::new(0.2, -0.7, 0.5));
            // Equal moments: ω stays w (a free body with a spherical inertia).
            let after = m.continued_about(&pose, t0, center, v, w, DMat3::IDENTITY * 2.0);
            assert_eq!(after.model, MotionModel::Free);
            let start = after.world_from_body(t0);
            assert!((start.rotation - pose.rotation).abs_diff_eq(DMat3::ZERO, 1e-15));
            assert!(start.translation.distance(pose.translation) < 1e-15);
            let c0 = pose.apply(center);
            for dt in [0.5, 2.0] {
                let c = after.world_from_body(t0 + dt).apply(center);
                assert!(c.distance(c0 + v * dt) < 1e-13, "{model:?}");
            }
            assert!(after.point_velocity(c0, t0).distance(v) < 1e-15);
            assert!(after.world_angular_velocity(t0 + 1.0).distance(w) < 1e-14);
        }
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
    /// somewhere for `rigid`, 50 % for `lab-euler` (so the bound is not vacuous).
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
            // lab-euler's bound adds the largest |ω|² and |ω̇|, reached at different
            // times.
            let floor = if model == MotionModel::Rigid {
                0.6
            } else {
                0.5
            };
            assert!(
                tightest > floor,
                "{model:?}: at most {tightest} of the bound"
            );
        }
    }

    /// lab-euler's |ω| bound holds at every time and is reached (to 1e-3), and a
    /// body that turns about one fixed axis keeps each point's reach, while its
    /// speed stays within |U| + |ω|·reach.
    #[test]
    fn spin_bounds_hold_and_the_reach_about_a_fixed_axis_is_kept() {
        let m = motion(MotionModel::LabEuler);
        let bound = m.angular_speed_bound();
        let most = (0..4000)
            .map(|k| m.world_angular_velocity(0.01 * k as f64).length())
            .fold(0.0, f64::max);
        assert!(most <= bound * (1.0 + 1e-12), "{most} > {bound}");
        assert!(most > bound * (1.0 - 1e-3), "{most} far under {bound}");
        assert!(m.body_axis().is_none());
        let one_axis = BodyMotion {
            angular_velocity: DVec3::new(0.0, 0.7, 0.0),
            ..motion(MotionModel::LabEuler)
        };
        for m in [motion(MotionModel::Rigid), one_axis] {
            let axis = m.body_axis().unwrap_or_else(|| panic!("{m:?}: no axis"));
            let p = DVec3::new(0.9, -0.4, 0.6);
            let reach = m.reach(p);
            assert!(reach < (p - m.pivot()).length());
            for t in [0.0, 0.7, 2.9] {
                let pose = m.world_from_body(t);
                let pivot = pose.apply(m.pivot());
                let world_axis = pose.rotation * axis;
                let r = pose.apply(p) - pivot;
                let off_axis = (r - world_axis * r.dot(world_axis)).length();
                assert!((off_axis - reach).abs() < 1e-12, "{m:?} t = {t}");
                // The world axis is fixed.
                let axis_at_0 = m.world_from_body(0.0).rotation * axis;
                assert!(world_axis.cross(axis_at_0).length() < 1e-12);
                let v = m.point_velocity(pose.apply(p), t);
                assert!(
                    v.length() <= m.velocity.length() + m.angular_speed_bound() * reach + 1e-12
                );
            }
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
