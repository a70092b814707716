//! The rotation of a torque-free rigid body: its angular momentum L is fixed in the
//! world, and its angular velocity is `ω(t) = R(t) I⁻¹ R(t)ᵀ L`, which moves both over
//! the body and in space (unlike the constant Ω of the `rigid` model, torque-free only
//! about a principal axis or for equal moments).
//!
//! In the principal frame (axes `P`, moments `I1 ≤ I2 ≤ I3`) the body-frame momentum
//! `m = Rᵀ L` follows Euler's equations `ṁ = m × ω`, `ω = I⁻¹ m`, and the orientation
//! `Q = R P` follows `Q̇ = Q [ω]×`. geolab integrates `(Q, m)` by the classical
//! fourth-order Runge–Kutta method (Q as a unit quaternion) at a fixed step that turns
//! the body by at most [`STEP_TURN`] rad, and after every step projects back onto the
//! invariants: the quaternion onto unit length, `m` onto the intersection of the sphere
//! `|m| = |L|` and the energy ellipsoid `m·I⁻¹m = 2E` (one Newton step of the projection
//! method, E. Hairer, C. Lubich, G. Wanner, *Geometric Numerical Integration*, 2nd ed.,
//! Springer 2006, § IV.4). So |L| and E are kept to rounding for all time, and the
//! poses' error is the method's: RK4's local error at 2.5 × 10⁻³ rad a step is about
//! (2.5 × 10⁻³)⁵ / 120 ≈ 10⁻¹⁵ rad, some 10⁻¹⁰ of the body's size after 1,000 rad
//! (measured against a world-frame integration at a tenth of the step in the tests).
//!
//! The steps are kept as a trajectory, extended as far as a query asks (any order of
//! queries gives the same nodes: they are one recurrence from t = 0). A pose at any
//! time is one partial step from the node before it, with the same local error as a
//! step. [`MAX_TURN`] rad of stored trajectory (400,000 nodes, 22 MB) bound the
//! memory; a search whose horizon turns the body further is refused before it starts
//! ([`FreeSpin::turn_within`]).

use std::sync::RwLock;

use crate::math::{DMat3, DQuat, DVec3};

/// The most the body turns in one integration step (rad).
pub const STEP_TURN: f64 = 2.5e-3;

/// The most rotation (rad, |ω| bound × time) a trajectory stores: 400,000 steps.
pub const MAX_TURN: f64 = 1000.0;

/// One node of the trajectory: orientation and principal-frame momentum.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// World from principal frame (`Q = R P`), unit.
    q: DQuat,
    /// Body momentum in the principal frame, `Pᵀ Rᵀ L`.
    m: DVec3,
}

/// A torque-free rotation from an initial orientation and angular velocity.
pub struct FreeSpin {
    /// The principal axes in the body frame (columns, det +1).
    axes: DMat3,
    /// The principal moments, ascending (any density: only their ratios matter).
    moments: DVec3,
    /// The angular momentum, world (with `moments`' units).
    momentum: DVec3,
    /// `2E = m·I⁻¹m`, twice the rotational energy (same units).
    twice_energy: f64,
    /// The bound on |ω| over all time.
    speed_bound: f64,
    /// The time step (s); infinite when the body does not turn.
    step: f64,
    /// The trajectory so far: node k at k·step.
    nodes: RwLock<Vec<Node>>,
}

impl std::fmt::Debug for FreeSpin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeSpin")
            .field("moments", &self.moments)
            .field("momentum", &self.momentum)
            .field("step", &self.step)
            .finish_non_exhaustive()
    }
}

impl PartialEq for FreeSpin {
    fn eq(&self, other: &Self) -> bool {
        let start = |s: &Self| s.nodes.read().map(|n| n.first().map(|n| (n.q, n.m))).ok();
        self.axes == other.axes
            && self.moments == other.moments
            && self.momentum == other.momentum
            && start(self) == start(other)
    }
}

impl FreeSpin {
    /// The free rotation of a body with body-frame inertia `inertia` (about its centre
    /// of mass; symmetric positive definite) that has world orientation `orientation`
    /// and world angular velocity `angular_velocity` at time 0. Err when the inertia is
    /// not positive definite.
    pub fn new(
        inertia: DMat3,
        orientation: DMat3,
        angular_velocity: DVec3,
    ) -> Result<Self, String> {
        let rows = inertia.transpose().to_cols_array_2d();
        let (moments, axes_rows) = super::mass::principal(rows);
        if !(moments[0] > 0.0 && moments.iter().all(|m| m.is_finite())) {
            return Err(format!(
                "the free motion needs a positive inertia; its principal moments are {moments:?}"
            ));
        }
        let mut axes = DMat3::from_cols(
            DVec3::from(axes_rows[0]),
            DVec3::from(axes_rows[1]),
            DVec3::from(axes_rows[2]),
        );
        if axes.determinant() < 0.0 {
            axes.z_axis = -axes.z_axis;
        }
        let moments = DVec3::from(moments);
        let q = DQuat::from_mat3(&(orientation * axes)).normalize();
        // ω in the principal frame, then m = I ω.
        let w = q.inverse() * angular_velocity;
        let m = w * moments;
        let momentum = q * m;
        let twice_energy = m.dot(m / moments);
        let speed_bound = (m.length() / moments.x).min((twice_energy / moments.x).sqrt());
        let step = if speed_bound > 0.0 {
            STEP_TURN / speed_bound
        } else {
            f64::INFINITY
        };
        Ok(Self {
            axes,
            moments,
            momentum,
            twice_energy,
            speed_bound,
            step,
            nodes: RwLock::new(vec![Node { q, m }]),
        })
    }

    /// The angular momentum L (world; inertia units × rad/s at the inertia's density).
    pub fn angular_momentum(&self) -> DVec3 {
        self.momentum
    }

    /// The rotational energy ½ ω·L (same units).
    pub fn energy(&self) -> f64 {
        0.5 * self.twice_energy
    }

    /// The principal moments, ascending, and the axes (body-frame columns).
    pub fn principal(&self) -> (DVec3, DMat3) {
        (self.moments, self.axes)
    }

    /// A bound on |ω| over all time: `min(|L| / I1, √(2E / I1))` (from `|L| = |Iω| ≥
    /// I1|ω|` and `2E = ω·Iω ≥ I1|ω|²`).
    pub fn speed_bound(&self) -> f64 {
        self.speed_bound
    }

    /// A bound α on `|ω̇| + |ω|²` over all time, so that a point at distance r from the
    /// centre of mass accelerates (relative to it) by at most α r: `ω̇ = R I⁻¹(m × ω)`
    /// in the world (the frame's own turning adds `ω × ω = 0`), so `|ω̇| ≤ |L| |ω| / I1`.
    pub fn acceleration_bound(&self) -> f64 {
        let w = self.speed_bound;
        w * w + self.momentum.length() * w / self.moments.x
    }

    /// Whether `seconds` of this motion stay within the stored trajectory's
    /// [`MAX_TURN`]: Err with what to do when not.
    pub fn turn_within(&self, seconds: f64) -> Result<(), String> {
        let turn = self.speed_bound * seconds.abs();
        if turn <= MAX_TURN {
            Ok(())
        } else {
            Err(format!(
                "the free motion turns up to {turn:.4} rad in {seconds} s (|ω| ≤ {:.4} rad/s); geolab integrates at most {MAX_TURN} rad: shorten the horizon or slow the spin",
                self.speed_bound
            ))
        }
    }

    /// The world-from-body rotation at `t` seconds after the start.
    pub fn rotation_at(&self, t: f64) -> DMat3 {
        DMat3::from_quat(self.state_at(t).q) * self.axes.transpose()
    }

    /// The world angular velocity at `t`.
    pub fn angular_velocity_at(&self, t: f64) -> DVec3 {
        let n = self.state_at(t);
        n.q * (n.m / self.moments)
    }

    /// The state at `t`: from the node at or before it, one partial step.
    fn state_at(&self, t: f64) -> Node {
        let first = self
            .nodes
            .read()
            .map(|n| n[0])
            .unwrap_or_else(|e| e.into_inner()[0]);
        if !self.step.is_finite() || t == 0.0 || !t.is_finite() {
            return first;
        }
        if t < 0.0 {
            return self.advance(first, t);
        }
        let k = (t / self.step).floor();
        let wanted = (k as usize).min(MAX_NODES - 1);
        self.extend_to(wanted);
        let nodes = self.nodes.read().unwrap_or_else(|e| e.into_inner());
        let k = wanted.min(nodes.len() - 1);
        let node = nodes[k];
        drop(nodes);
        self.advance(node, t - k as f64 * self.step)
    }

    /// Extends the trajectory to node `k` (at most [`MAX_NODES`]).
    fn extend_to(&self, k: usize) {
        if self.nodes.read().map_or(0, |n| n.len()) > k {
            return;
        }
        let mut nodes = self.nodes.write().unwrap_or_else(|e| e.into_inner());
        while nodes.len() <= k.min(MAX_NODES - 1) {
            let last = nodes[nodes.len() - 1];
            nodes.push(self.step_once(last, self.step));
        }
    }

    /// `node` advanced by `dt` (either sign) in steps of at most `step`.
    fn advance(&self, node: Node, dt: f64) -> Node {
        if dt == 0.0 {
            return node;
        }
        let count = (dt.abs() / self.step).ceil().max(1.0);
        let h = dt / count;
        let mut n = node;
        for _ in 0..count as u64 {
            n = self.step_once(n, h);
        }
        n
    }

    /// One RK4 step of length `h`, projected onto the invariants.
    fn step_once(&self, n: Node, h: f64) -> Node {
        let d = self.moments;
        let f = |q: DQuat, m: DVec3| {
            let w = m / d;
            // q̇ = ½ q ⊗ (0, ω); ṁ = m × ω.
            let dq = q * DQuat::from_xyzw(w.x, w.y, w.z, 0.0);
            (dq * 0.5, m.cross(w))
        };
        let add = |q: DQuat, dq: DQuat, s: f64| q + dq * s;
        let (k1q, k1m) = f(n.q, n.m);
        let (k2q, k2m) = f(add(n.q, k1q, 0.5 * h), n.m + k1m * (0.5 * h));
        let (k3q, k3m) = f(add(n.q, k2q, 0.5 * h), n.m + k2m * (0.5 * h));
        let (k4q, k4m) = f(add(n.q, k3q, h), n.m + k3m * h);
        let q = n.q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
        let m = n.m + (k1m + k2m * 2.0 + k3m * 2.0 + k4m) * (h / 6.0);
        Node {
            q: q.normalize(),
            m: self.project(m),
        }
    }

    /// `m` moved onto `|m|² = |L|²`, `m·I⁻¹m = 2E`: one Gauss–Newton step along the
    /// two constraints' gradients (`2m`, `2I⁻¹m`); where they are parallel (a spin
    /// about a principal axis, or equal moments) only the length is restored.
    fn project(&self, m: DVec3) -> DVec3 {
        let l2 = self.momentum.length_squared();
        let g = [
            m.length_squared() - l2,
            m.dot(m / self.moments) - self.twice_energy,
        ];
        let (a, b) = (m * 2.0, (m / self.moments) * 2.0);
        let (aa, ab, bb) = (a.dot(a), a.dot(b), b.dot(b));
        let det = aa * bb - ab * ab;
        let projected = if det > 1e-12 * aa * bb {
            // δ = −Jᵀ (J Jᵀ)⁻¹ g.
            let y0 = (bb * g[0] - ab * g[1]) / det;
            let y1 = (aa * g[1] - ab * g[0]) / det;
            m - a * y0 - b * y1
        } else {
            m
        };
        let len = projected.length();
        if len > 0.0 && (len * len - l2).abs() > 1e-15 * l2 {
            projected * (l2.sqrt() / len)
        } else {
            projected
        }
    }
}

/// Nodes a trajectory stores at most ([`MAX_TURN`] / [`STEP_TURN`]).
const MAX_NODES: usize = (MAX_TURN / STEP_TURN) as usize;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::euler_xyz;

    /// A body-frame inertia with principal moments `moments` along axes turned by
    /// `turn` (so the principal frame is not the body frame).
    fn inertia(moments: [f64; 3], turn: DVec3) -> DMat3 {
        let p = euler_xyz(turn);
        p * DMat3::from_diagonal(DVec3::from(moments)) * p.transpose()
    }

    /// How far apart two rotations are: ‖A − B‖_F / √2, the angle between them for
    /// small angles (2 sin(θ/2) in general), and linear in the difference (the angle
    /// from the trace, arccos((tr − 1)/2), loses half the digits near 0).
    fn angle_between(a: DMat3, b: DMat3) -> f64 {
        let d = a - b;
        (d.x_axis.length_squared() + d.y_axis.length_squared() + d.z_axis.length_squared()).sqrt()
            / std::f64::consts::SQRT_2
    }

    /// The symmetric top has a closed form: with I1 = I2 = A, I3 = C in the principal
    /// frame, `Q(t) = exp(t |L|/A [L̂]×) · Q0 · exp(t (1/C − 1/A) m3 [ê3]×)` (the world
    /// angular velocity is L/A + (1/C − 1/A) m3 Q ê3, which is Q I⁻¹ m).
    #[test]
    fn a_symmetric_top_follows_its_closed_form() {
        let (a, c) = (2.0, 5.0);
        let turn = DVec3::new(0.4, -0.3, 0.2);
        let spin = FreeSpin::new(
            inertia([a, a, c], turn),
            euler_xyz(DVec3::new(0.1, 0.5, -0.7)),
            DVec3::new(0.9, -1.4, 2.1),
        )
        .unwrap();
        let (_, axes) = spin.principal();
        let q0 = euler_xyz(DVec3::new(0.1, 0.5, -0.7)) * axes;
        let l = spin.angular_momentum();
        let m3 = (q0.transpose() * l).z;
        let mut worst: f64 = 0.0;
        for k in 0..=60 {
            let t = 0.5 * k as f64;
            let closed = DMat3::from_axis_angle(l.normalize(), t * l.length() / a)
                * q0
                * DMat3::from_rotation_z(t * (1.0 / c - 1.0 / a) * m3);
            worst = worst.max(angle_between(spin.rotation_at(t) * axes, closed));
        }
        // 30 s at |ω| ≈ 2.6 rad/s: about 80 rad turned.
        assert!(worst < 1e-10, "the closed form is {worst} rad away");
    }

    /// An asymmetric body against an independent integration: the world-frame matrix
    /// equation `Ṙ = [ω]× R`, `ω = R I⁻¹ Rᵀ L` (no principal frame, no quaternion, no
    /// projection) by RK4 at a tenth of the step. Energy and |L| of the trajectory
    /// stay within 1e-12 relative over the whole time, while its own L stays L.
    #[test]
    fn an_asymmetric_body_matches_a_world_frame_integration_and_keeps_its_invariants() {
        let body_inertia = inertia([1.0, 2.0, 3.0], DVec3::new(0.3, 0.2, -0.5));
        let r0 = euler_xyz(DVec3::new(-0.2, 0.4, 0.9));
        let w0 = DVec3::new(0.3, 1.7, 0.25);
        let spin = FreeSpin::new(body_inertia, r0, w0).unwrap();
        let l = spin.angular_momentum();
        let inv = body_inertia.inverse();
        let omega = |r: DMat3| r * inv * r.transpose() * l;
        let skew = |w: DVec3| {
            DMat3::from_cols(
                DVec3::new(0.0, w.z, -w.y),
                DVec3::new(-w.z, 0.0, w.x),
                DVec3::new(w.y, -w.x, 0.0),
            )
        };
        let rate = |r: DMat3| skew(omega(r)) * r;
        let h = 0.1 * spin.step;
        let (mut r, mut t) = (r0, 0.0);
        let mut worst: f64 = 0.0;
        let end = 20.0;
        let mut next_check = 0.0;
        while t < end {
            if t >= next_check {
                worst = worst.max(angle_between(spin.rotation_at(t), r));
                let w = spin.angular_velocity_at(t);
                let rt = spin.rotation_at(t);
                let momentum = rt * body_inertia * rt.transpose() * w;
                assert!((momentum - l).length() < 1e-12 * l.length(), "L at {t}");
                let e = 0.5 * w.dot(momentum);
                assert!(
                    (e - spin.energy()).abs() < 1e-12 * spin.energy(),
                    "E at {t}"
                );
                next_check += 0.37;
            }
            let k1 = rate(r);
            let k2 = rate(r + k1 * (0.5 * h));
            let k3 = rate(r + k2 * (0.5 * h));
            let k4 = rate(r + k3 * h);
            r += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            t += h;
        }
        // Spun near the middle axis (the hardest case: near the separatrix a small
        // error in the energy shifts the flips' timing), both turn about 40 rad and
        // agree to 9e-11 rad (measured; 1.7e-11 near the smallest axis).
        assert!(worst < 1e-9, "{worst} rad apart");
        // ω is not constant (the body is not spinning about a principal axis).
        let swing = spin.angular_velocity_at(0.0) - spin.angular_velocity_at(3.0);
        assert!(swing.length() > 0.1);
    }

    /// Queries in any order give the same poses (the nodes are one recurrence), and
    /// a pose between nodes is continuous with them.
    #[test]
    fn poses_do_not_depend_on_the_order_of_queries() {
        let make = || {
            FreeSpin::new(
                inertia([1.0, 2.5, 3.0], DVec3::ZERO),
                DMat3::IDENTITY,
                DVec3::new(0.05, 2.0, 0.03),
            )
            .unwrap()
        };
        let (a, b) = (make(), make());
        let times = [7.3, 0.2, 3.1, 9.9, 0.0001];
        let forward: Vec<DMat3> = times.iter().map(|&t| a.rotation_at(t)).collect();
        let backward: Vec<DMat3> = times.iter().rev().map(|&t| b.rotation_at(t)).collect();
        for (f, r) in forward.iter().zip(backward.iter().rev()) {
            assert_eq!(f, r);
        }
        let t = 40.0 * a.step;
        assert!(angle_between(a.rotation_at(t - 1e-12), a.rotation_at(t + 1e-12)) < 1e-10);
    }

    /// Spun close to its middle axis, a body with three distinct moments flips over
    /// (the intermediate-axis, or Dzhanibekov, effect): the middle axis's component
    /// along L goes from near +1 to near −1 and back, while a spin close to the
    /// largest or the smallest axis stays close to it.
    #[test]
    fn a_spin_near_the_middle_axis_flips_and_near_the_others_does_not() {
        let moments = [5.0, 10.0, 13.0];
        let along = |axis: usize, w0: DVec3| {
            let spin = FreeSpin::new(inertia(moments, DVec3::ZERO), DMat3::IDENTITY, w0).unwrap();
            let l = spin.angular_momentum().normalize();
            (0..2000)
                .map(|k| (spin.rotation_at(0.01 * k as f64).col(axis)).dot(l))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                    (lo.min(c), hi.max(c))
                })
        };
        let (lo, hi) = along(1, DVec3::new(0.02, 2.0, 0.02));
        assert!(lo < -0.99 && hi > 0.99, "middle axis: {lo}..{hi}");
        for (axis, w0) in [
            (0, DVec3::new(2.0, 0.02, 0.02)),
            (2, DVec3::new(0.02, 0.02, 2.0)),
        ] {
            let (lo, _) = along(axis, w0);
            assert!(lo > 0.99, "axis {axis}: down to {lo}");
        }
    }

    #[test]
    fn bounds_hold_and_a_long_horizon_is_refused() {
        let spin = FreeSpin::new(
            inertia([1.0, 2.0, 3.0], DVec3::new(0.1, 0.2, 0.3)),
            DMat3::IDENTITY,
            DVec3::new(1.0, -2.0, 0.5),
        )
        .unwrap();
        let (bound, alpha) = (spin.speed_bound(), spin.acceleration_bound());
        let h = 1e-4;
        for k in 1..300 {
            let t = 0.05 * k as f64;
            let w = spin.angular_velocity_at(t);
            assert!(w.length() <= bound * (1.0 + 1e-12));
            let dw =
                (spin.angular_velocity_at(t + h) - spin.angular_velocity_at(t - h)) / (2.0 * h);
            assert!(dw.length() + w.length_squared() <= alpha * (1.0 + 1e-6));
        }
        assert!(spin.turn_within(10.0).is_ok());
        let e = spin.turn_within(1e6).unwrap_err();
        assert!(e.contains("shorten the horizon"), "{e}");
        assert!(FreeSpin::new(DMat3::ZERO, DMat3::IDENTITY, DVec3::X).is_err());
    }
}
