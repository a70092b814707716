//! The 3D viewport widget: an orbit camera driven by the mouse, the scene rendered by
//! wgpu through an egui_wgpu paint callback, and a colour bar drawn by egui on top.

pub mod buffers;
mod camera;
mod gpu;

use eframe::egui_wgpu;
use egui::{Color32, Rect, Sense, Vec2};
use glam::Mat4;

pub use buffers::{GeometrySettings, SceneGeometry, build_geometry};
pub use camera::OrbitCamera;
pub use gpu::{FrameParams, ViewportCallback, install};

use crate::lessons::{Animation, Scene};
use crate::math::{Aabb, DVec3};
use crate::report::colormap::{self, Colormap};

/// What to draw and how (the `W`, `S`, `A` toggles and friends).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct DisplayFlags {
    /// Filled, lit triangles.
    pub solid: bool,
    /// Edges on top.
    pub wireframe: bool,
    /// Vertices as points.
    pub points: bool,
    /// World axes at the origin (x red, y green, z blue).
    pub axes: bool,
    /// Cut the lesson's mesh at the first plane of samples, on the camera's side, so
    /// that the mesh does not hide the plane (`C`).
    pub cut: bool,
}

impl Default for DisplayFlags {
    fn default() -> Self {
        Self {
            solid: true,
            wireframe: false,
            points: false,
            axes: false,
            cut: true,
        }
    }
}

/// Viewport state: camera, display flags, the uploaded geometry and the timeline.
pub struct Viewport {
    /// The camera.
    pub camera: OrbitCamera,
    /// Display toggles.
    pub flags: DisplayFlags,
    /// Settings that need a re-upload when changed.
    pub settings: GeometrySettings,
    geometry: SceneGeometry,
    version: u64,
    uploaded_version: u64,
    /// The animation of the current scene, if it has one.
    pub animation: Option<Animation>,
    /// Timeline position, seconds.
    pub time_secs: f64,
    /// Whether the timeline plays.
    pub playing: bool,
    /// The screen rectangle of the last frame (for screenshots).
    pub rect: Option<Rect>,
    /// Pixels per point of the last frame.
    pub pixels_per_point: f32,
    /// Last frame's parameters (tests read the draw state from here).
    pub last_frame: Option<FrameParams>,
    /// Why the scene could not be uploaded (too large for the GPU's limits).
    pub upload_error: Option<String>,
    /// The world ray under the last click (origin, unit direction), until taken.
    clicked_ray: Option<(crate::math::DVec3, crate::math::DVec3)>,
    /// What the scene on screen draws over its whole timeline ([`Scene::framing_bounds`]).
    scene_bounds: Aabb,
    /// The box the camera was last framed on (None: never framed).
    framed: Option<Aabb>,
    /// Whether the user has moved the camera since it was last framed (a restored
    /// camera counts as moved).
    pub moved_by_user: bool,
}

/// Whether a scene of `new` extent needs the view framed anew after one of `framed`:
/// it reaches out of the framed box (grown by a quarter of its diagonal) or has shrunk
/// to under a third of it.
fn extent_changed(framed: &Aabb, new: &Aabb) -> bool {
    if new.is_empty() {
        return false;
    }
    let slack = DVec3::splat(0.25 * framed.diagonal());
    let outside =
        new.min.cmplt(framed.min - slack).any() || new.max.cmpgt(framed.max + slack).any();
    outside || new.diagonal() < framed.diagonal() / 3.0
}

/// Whether the change is past what a user's own camera should survive: a scene ten
/// times larger or smaller, or one that moved by more than its size (another scenario).
fn extent_changed_beyond_recognition(framed: &Aabb, new: &Aabb) -> bool {
    if new.is_empty() {
        return false;
    }
    let (a, b) = (framed.diagonal().max(1e-12), new.diagonal().max(1e-12));
    let moved = framed.center().distance(new.center());
    b > 10.0 * a || b < a / 10.0 || moved > a.max(b)
}

impl Default for Viewport {
    fn default() -> Self {
        Self {
            camera: OrbitCamera::default(),
            flags: DisplayFlags::default(),
            settings: GeometrySettings::default(),
            geometry: SceneGeometry::default(),
            version: 1,
            uploaded_version: 0,
            animation: None,
            time_secs: 0.0,
            playing: false,
            rect: None,
            pixels_per_point: 1.0,
            last_frame: None,
            upload_error: None,
            clicked_ray: None,
            scene_bounds: Aabb::EMPTY,
            framed: None,
            moved_by_user: false,
        }
    }
}

impl Viewport {
    /// Whether the scene has a plane to cut the mesh at (the `C` toggle means something).
    pub fn can_cut(&self) -> bool {
        self.geometry.cut_plane.is_some()
    }

    /// The half-space to cut away, `n · x > w` with n towards the eye (None: no cut).
    fn cut_plane(&self) -> Option<[f32; 4]> {
        let (point, normal) = self.geometry.cut_plane?;
        if !self.flags.cut {
            return None;
        }
        let (point, normal) = (glam::Vec3::from(point), glam::Vec3::from(normal));
        let eye = self.camera.eye();
        let n = if (eye - point).dot(normal) >= 0.0 {
            normal
        } else {
            -normal
        };
        Some([n.x, n.y, n.z, n.dot(point)])
    }

    /// Shows a new scene. The one framing rule: the view is framed on the scene's
    /// whole extent over its timeline when `fit` asks for it (a new lesson, step or
    /// mesh), when the extent changed (see `extent_changed`) and the user has not moved
    /// the camera since it was framed, and when it changed beyond recognition whatever
    /// the user did.
    pub fn set_scene(&mut self, scene: &Scene, fit: bool) {
        self.geometry = build_geometry(scene, &self.settings);
        // Keep the timeline going across re-runs; start over for a new duration, and
        // for a new lesson, step or mesh (`fit`): each opens at its own first time.
        let same_timeline = match (&self.animation, &scene.animation) {
            (Some(a), Some(b)) => a.duration_secs == b.duration_secs,
            _ => false,
        };
        if !same_timeline || fit {
            self.time_secs = scene.animation.as_ref().map_or(0.0, |a| a.initial_secs);
            self.playing = false;
        }
        self.animation = scene.animation.clone();
        self.version += 1;
        self.scene_bounds = scene.framing_bounds();
        let frame = fit
            || match &self.framed {
                None => !self.moved_by_user,
                Some(framed) => {
                    let changed = extent_changed(framed, &self.scene_bounds);
                    (changed && !self.moved_by_user)
                        || extent_changed_beyond_recognition(framed, &self.scene_bounds)
                }
            };
        if frame {
            if let Some(d) = scene.view_from.and_then(|d| d.try_normalize()) {
                self.camera.yaw = d.x.atan2(d.z) as f32;
                self.camera.pitch = d.y.clamp(-0.99, 0.99).asin() as f32;
            }
            self.fit();
        }
    }

    /// Frames the whole scene over its timeline (`F`, a double click).
    pub fn fit(&mut self) {
        if self.scene_bounds.is_empty() {
            return;
        }
        self.camera.fit(&self.scene_bounds, self.aspect());
        self.framed = Some(self.scene_bounds);
        self.moved_by_user = false;
    }

    /// The width / height of the last frame (16 : 10 before the first).
    pub fn aspect(&self) -> f32 {
        self.rect.map_or(1.6, |r| r.width() / r.height().max(1.0))
    }

    /// What the scene on screen draws over its whole timeline.
    pub fn scene_bounds(&self) -> &Aabb {
        &self.scene_bounds
    }

    /// The uploaded geometry.
    pub fn geometry(&self) -> &SceneGeometry {
        &self.geometry
    }

    /// The world ray of the last click in the view, once.
    pub fn take_click(&mut self) -> Option<(crate::math::DVec3, crate::math::DVec3)> {
        self.clicked_ray.take()
    }

    /// Where a world point appears on screen in the last frame (None behind the eye).
    pub fn project(&self, p: crate::math::DVec3) -> Option<egui::Pos2> {
        let (frame, rect) = (self.last_frame.as_ref()?, self.rect?);
        let clip = frame.clip_from_world * p.as_vec3().extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        Some(egui::pos2(
            rect.left() + (ndc.x + 1.0) * 0.5 * rect.width(),
            rect.top() + (1.0 - ndc.y) * 0.5 * rect.height(),
        ))
    }

    /// Uploads the geometry if it changed (needs the app's wgpu state).
    pub fn upload(&mut self, render_state: &egui_wgpu::RenderState) {
        if self.uploaded_version == self.version {
            return;
        }
        let mut renderer = render_state.renderer.write();
        if let Some(res) = renderer
            .callback_resources
            .get_mut::<gpu::ViewportResources>()
        {
            self.upload_error = res
                .upload(&render_state.device, &self.geometry, self.version)
                .err();
            self.uploaded_version = self.version;
        }
    }

    /// Poses of the scene meshes at the current time, per geometry object.
    fn models(&self) -> Vec<Mat4> {
        self.geometry
            .objects
            .iter()
            .map(|o| {
                let pose = o.scene_mesh.and_then(|m| {
                    let animation = self.animation.as_ref()?;
                    let track = animation.tracks.iter().find(|t| t.mesh == m)?;
                    Some(track.pose_at(self.time_secs))
                });
                pose.map_or(o.world_from_body, |p| p.as_mat4())
            })
            .collect()
    }

    /// Whether each object is drawn at the current time: arrows of one moment (the
    /// contact) only within their window, and only when the timeline is there.
    fn visible(&self) -> Vec<bool> {
        self.geometry
            .objects
            .iter()
            .map(|o| self.shown_now(o.shown_between))
            .collect()
    }

    /// Whether something drawn between the times `window` is drawn now.
    pub fn shown_now(&self, window: Option<[f64; 2]>) -> bool {
        match (window, &self.animation) {
            (Some([from, to]), Some(_)) => (from..=to).contains(&self.time_secs),
            _ => true,
        }
    }

    /// Draws the viewport into the whole of `ui`'s available space and handles the
    /// mouse: left drag orbits, right or middle drag (or shift + left) pans, scroll
    /// zooms, double-click fits.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size().max(Vec2::splat(64.0));
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "3D viewport"));
        let delta = response.drag_delta();
        let shift = ui.input(|i| i.modifiers.shift);
        if response.dragged_by(egui::PointerButton::Primary) && !shift {
            self.camera.orbit(delta.x * 0.01, delta.y * 0.01);
            self.moved_by_user |= delta != Vec2::ZERO;
        } else if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (response.dragged_by(egui::PointerButton::Primary) && shift)
        {
            self.camera
                .pan(delta.x / rect.height(), delta.y / rect.height());
            self.moved_by_user |= delta != Vec2::ZERO;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom((-scroll * 0.002).exp());
                self.moved_by_user = true;
            }
        }
        if response.double_clicked() {
            self.fit();
        } else if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let clip = self
                .camera
                .clip_from_world(rect.width() / rect.height().max(1.0));
            let x = (pos.x - rect.left()) / rect.width() * 2.0 - 1.0;
            let y = 1.0 - (pos.y - rect.top()) / rect.height() * 2.0;
            let inverse = clip.inverse();
            let near = inverse
                .project_point3(glam::Vec3::new(x, y, 0.0))
                .as_dvec3();
            let far = inverse
                .project_point3(glam::Vec3::new(x, y, 1.0))
                .as_dvec3();
            let dir = (far - near).normalize_or_zero();
            if dir != crate::math::DVec3::ZERO {
                self.clicked_ray = Some((near, dir));
            }
        }
        if self.playing
            && let Some(animation) = &self.animation
        {
            // The timeline ends where the lesson's motion ends (a collision at its time
            // of impact): play stops there instead of running on.
            let dt = ui.input(|i| f64::from(i.stable_dt));
            self.time_secs += dt;
            if self.time_secs >= animation.duration_secs {
                self.time_secs = animation.duration_secs;
                self.playing = false;
            }
            ui.ctx().request_repaint();
        }
        let ppp = ui.ctx().pixels_per_point();
        let px = [
            ((rect.width() * ppp).round() as u32).max(1),
            ((rect.height() * ppp).round() as u32).max(1),
        ];
        let frame = FrameParams {
            size: px,
            clip_from_world: self
                .camera
                .clip_from_world(rect.width() / rect.height().max(1.0)),
            eye: self.camera.eye().to_array(),
            models: self.models(),
            visible: self.visible(),
            solid: self.flags.solid,
            wireframe: self.flags.wireframe,
            points: self.flags.points,
            axes: self.flags.axes,
            cut: self.cut_plane(),
            background: [0.11, 0.12, 0.14],
            geometry_version: self.version,
        };
        self.last_frame = Some(frame.clone());
        self.rect = Some(rect);
        self.pixels_per_point = ppp;
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(
            rect,
            ViewportCallback { frame },
        ));
        self.legend_ui(ui, rect);
        if let Some((name, range, map)) = &self.geometry.colorbar {
            colorbar_ui(ui, rect, name, *range, *map);
        }
        if let Some(e) = &self.upload_error {
            ui.painter_at(rect).text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                e,
                egui::FontId::proportional(14.0),
                Color32::from_rgb(230, 90, 80),
            );
        }
    }
}

impl Viewport {
    /// The legend in the view's top-left corner: each set of arrows and lines drawn now,
    /// named, behind a swatch of its colour.
    fn legend_ui(&self, ui: &egui::Ui, viewport: Rect) {
        let painter = ui.painter_at(viewport);
        let font = egui::FontId::proportional(12.0);
        let mut at = viewport.left_top() + egui::vec2(10.0, 10.0);
        for entry in &self.geometry.legend {
            if !self.shown_now(entry.shown_between) {
                continue;
            }
            let [r, g, b] = entry.color.map(|c| (c.clamp(0.0, 1.0) * 255.0) as u8);
            let galley =
                painter.layout_no_wrap(entry.name.clone(), font.clone(), Color32::LIGHT_GRAY);
            let row = Rect::from_min_size(at, egui::vec2(26.0 + galley.size().x, galley.size().y));
            painter.rect_filled(row.expand(3.0), 3.0, Color32::from_black_alpha(170));
            // A swatch with a light rim: a dark line's colour (a black contour) still
            // shows on the legend's dark ground.
            let swatch = Rect::from_center_size(
                egui::pos2(row.left() + 9.0, row.center().y),
                egui::vec2(18.0, 8.0),
            );
            painter.rect_filled(swatch, 2.0, Color32::from_rgb(r, g, b));
            painter.rect_stroke(
                swatch,
                2.0,
                egui::Stroke::new(1.0, Color32::from_gray(200)),
                egui::StrokeKind::Outside,
            );
            painter.galley(at + egui::vec2(26.0, 0.0), galley, Color32::LIGHT_GRAY);
            at.y += row.height() + 7.0;
        }
    }
}

/// A vertical colour bar in the viewport's top-right corner, with its range.
fn colorbar_ui(ui: &egui::Ui, viewport: Rect, name: &str, range: (f64, f64), map: Colormap) {
    let bar = Rect::from_min_size(
        viewport.right_top() + egui::vec2(-34.0, 28.0),
        egui::vec2(14.0, (viewport.height() * 0.4).max(60.0)),
    );
    let painter = ui.painter_at(viewport);
    let steps = 32;
    let mut mesh = egui::Mesh::default();
    for k in 0..=steps {
        let t = k as f64 / steps as f64;
        let value = range.1 + (range.0 - range.1) * t;
        let [r, g, b] = colormap::color(map, value, range);
        let color = Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8);
        let y = bar.top() + bar.height() * t as f32;
        mesh.colored_vertex(egui::pos2(bar.left(), y), color);
        mesh.colored_vertex(egui::pos2(bar.right(), y), color);
        if k > 0 {
            let i = 2 * k as u32;
            mesh.add_triangle(i - 2, i - 1, i);
            mesh.add_triangle(i - 1, i + 1, i);
        }
    }
    painter.add(egui::Shape::mesh(mesh));
    let text = |pos: egui::Pos2, s: String, align: egui::Align2| {
        painter.text(
            pos,
            align,
            s,
            egui::FontId::proportional(12.0),
            Color32::LIGHT_GRAY,
        );
    };
    text(
        bar.left_top() + egui::vec2(-4.0, 0.0),
        crate::lessons::format::number(range.1),
        egui::Align2::RIGHT_TOP,
    );
    text(
        bar.left_bottom() + egui::vec2(-4.0, 0.0),
        crate::lessons::format::number(range.0),
        egui::Align2::RIGHT_BOTTOM,
    );
    // Where 0 sits on a diverging bar (each side has its own scale).
    if map == Colormap::Diverging && range.0 < 0.0 && range.1 > 0.0 {
        let t = (range.1 / (range.1 - range.0)) as f32;
        let y = bar.top() + bar.height() * t;
        if y - bar.top() > 14.0 && bar.bottom() - y > 14.0 {
            text(
                egui::pos2(bar.left() - 4.0, y),
                "0".to_owned(),
                egui::Align2::RIGHT_CENTER,
            );
        }
    }
    text(
        bar.center_top() + egui::vec2(0.0, -4.0),
        name.to_owned(),
        egui::Align2::RIGHT_BOTTOM,
    );
}
