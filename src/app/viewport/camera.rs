//! Orbit camera: rotates about a target, pans in the view plane, zooms by distance.
//! Right-handed, Y up; perspective with depth in [0, 1].

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use crate::math::Aabb;

/// An orbit camera (f32: it only feeds the renderer).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrbitCamera {
    /// The point looked at and orbited.
    pub target: [f32; 3],
    /// Distance from the target.
    pub distance: f32,
    /// Rotation about the world Y axis, radians.
    pub yaw: f32,
    /// Elevation above the XZ plane, radians, within ±89°.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: [0.0; 3],
            distance: 4.0,
            yaw: 0.6,
            pitch: 0.35,
            fov_y: 45f32.to_radians(),
        }
    }
}

const PITCH_LIMIT: f32 = 1.55;

impl OrbitCamera {
    /// Eye position in the world.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::from(self.target) + Vec3::new(cp * sy, sp, cp * cy) * self.distance
    }

    /// `clip_from_world` for an aspect ratio (width / height).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(1e-6);
        let far = self.distance * 100.0 + 1.0;
        // Right-handed, Y up, depth in [0, 1] (the wgpu / DirectX convention).
        let proj =
            glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far);
        let view =
            glam::camera::rh::view::look_at_mat4(self.eye(), Vec3::from(self.target), Vec3::Y);
        proj * view
    }

    /// Orbits by a drag of `(dx, dy)` radians.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx;
        self.pitch = (self.pitch + dy).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Pans by a drag, in fractions of the view height.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let eye = self.eye();
        let forward = (Vec3::from(self.target) - eye).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        let scale = 2.0 * self.distance * (self.fov_y * 0.5).tan();
        let target = Vec3::from(self.target) + (-right * dx + up * dy) * scale;
        self.target = target.to_array();
    }

    /// Zooms by a factor (< 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(1e-6, 1e9);
    }

    /// Looks at the whole box from the current direction, in a view of `aspect`
    /// (width / height): the camera backs off until each of the box's eight corners is
    /// inside the view, with a margin of 5 % (a long, thin box, such as a collision's
    /// whole motion, is framed by its own outline, not by its bounding sphere).
    pub fn fit(&mut self, bounds: &Aabb, aspect: f32) {
        if bounds.is_empty() {
            return;
        }
        let center = bounds.center();
        self.target = [center.x as f32, center.y as f32, center.z as f32];
        let tan_y = (self.fov_y * 0.5).tan();
        let tan_x = tan_y * aspect.max(1e-3);
        // The view's axes, from the direction the camera looks.
        self.distance = 1.0;
        let forward = (Vec3::from(self.target) - self.eye()).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        let mut distance = 1e-6f32;
        for corner in bounds.corners() {
            let corner = corner.as_vec3() - Vec3::from(self.target);
            // In view at eye distance d when |c·right| ≤ tan_x (d + c·forward), and the
            // same upwards: a corner ahead of the target (c·forward < 0) needs more.
            let needed_x = corner.dot(right).abs() / tan_x;
            let needed_y = corner.dot(up).abs() / tan_y;
            distance = distance.max(needed_x.max(needed_y) - corner.dot(forward));
        }
        // The near plane (1 % of the distance) stays in front of every corner.
        let radius = (bounds.diagonal() * 0.5) as f32;
        self.distance = (distance * 1.05).max(radius * 1.02).max(1e-6);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DVec3;

    #[test]
    fn fit_puts_the_box_in_view() {
        let mut c = OrbitCamera::default();
        let b = Aabb::from_points(&[DVec3::splat(-1.0), DVec3::splat(3.0)]);
        for aspect in [0.4, 1.0, 2.5] {
            c.fit(&b, aspect);
            assert_eq!(c.target, [1.0; 3]);
            let clip = c.clip_from_world(aspect);
            for k in 0..8 {
                let corner = Vec3::new(
                    if k & 1 == 0 { -1.0 } else { 3.0 },
                    if k & 2 == 0 { -1.0 } else { 3.0 },
                    if k & 4 == 0 { -1.0 } else { 3.0 },
                );
                let p = clip.project_point3(corner);
                assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0, "{aspect}: {p}");
                assert!((0.0..=1.0).contains(&p.z), "{p}");
            }
        }
    }

    #[test]
    fn a_long_thin_box_is_framed_by_its_outline() {
        let mut c = OrbitCamera {
            yaw: 0.0,
            pitch: 0.0,
            ..OrbitCamera::default()
        };
        // 20 long in x, seen from +z: the sphere would back off by its radius, 10.
        let b = Aabb::from_points(&[DVec3::new(-10.0, -1.0, -1.0), DVec3::new(10.0, 1.0, 1.0)]);
        c.fit(&b, 1.6);
        let clip = c.clip_from_world(1.6);
        let far_right = clip.project_point3(Vec3::new(10.0, 0.0, 1.0));
        assert!(far_right.x <= 1.0 && far_right.x > 0.9, "{far_right}");
    }

    #[test]
    fn pitch_is_clamped() {
        let mut c = OrbitCamera::default();
        c.orbit(0.0, 10.0);
        assert!(c.pitch <= PITCH_LIMIT);
    }
}
