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

    /// Looks at the whole box from the current direction.
    pub fn fit(&mut self, bounds: &Aabb) {
        if bounds.is_empty() {
            return;
        }
        let center = bounds.center();
        self.target = [center.x as f32, center.y as f32, center.z as f32];
        let radius = (bounds.diagonal() * 0.5).max(1e-9) as f32;
        self.distance = radius / (self.fov_y * 0.5).sin() * 1.05;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DVec3;

    #[test]
    fn fit_puts_the_box_in_view() {
        let mut c = OrbitCamera::default();
        c.fit(&Aabb::from_points(&[DVec3::splat(-1.0), DVec3::splat(3.0)]));
        assert_eq!(c.target, [1.0; 3]);
        let clip = c.clip_from_world(1.0);
        for corner in [
            Vec3::splat(-1.0),
            Vec3::splat(3.0),
            Vec3::new(-1.0, 3.0, -1.0),
        ] {
            let p = clip.project_point3(corner);
            assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0, "{p}");
            assert!((0.0..=1.0).contains(&p.z), "{p}");
        }
    }

    #[test]
    fn pitch_is_clamped() {
        let mut c = OrbitCamera::default();
        c.orbit(0.0, 10.0);
        assert!(c.pitch <= PITCH_LIMIT);
    }
}
