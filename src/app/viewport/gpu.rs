//! The GPU side of the viewport: pipelines and buffers kept in egui-wgpu's callback
//! resources, an offscreen MSAA colour + depth target rendered in `prepare` (only when
//! the picture changed), and a depth-less blit into egui's pass in `paint` — which works
//! both in the app and under egui_kittest, whose pass has no depth attachment.

use eframe::egui_wgpu::{self, CallbackResources, CallbackTrait, ScreenDescriptor, wgpu};
use glam::Mat4;
use wgpu::util::DeviceExt;

use super::buffers::{GpuVertex, SceneGeometry};

/// Samples per pixel of the offscreen target.
pub const MSAA_SAMPLES: u32 = 4;

/// The samples per pixel on `adapter`: [`MSAA_SAMPLES`] on a GPU; 1 on a software
/// renderer (lavapipe on a machine without one), where multisampling quadruples the
/// work of every render on the very cores a lesson's run computes on.
pub fn samples_for(adapter: &wgpu::AdapterInfo) -> u32 {
    if adapter.device_type == wgpu::DeviceType::Cpu {
        1
    } else {
        MSAA_SAMPLES
    }
}
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The uniform block of `shader.wgsl` (176 bytes: two 4 × 4 matrices, three vec4).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    clip_from_world: [[f32; 4]; 4],
    world_from_body: [[f32; 4]; 4],
    override_color: [f32; 4],
    eye: [f32; 4],
    /// xyz: normal, w: offset; fragments with n · x > w are discarded (all 0: none).
    clip_plane: [f32; 4],
}

// The layout `shader.wgsl` expects.
const _: () = assert!(std::mem::size_of::<Uniforms>() == 176);

/// One drawable: triangles with their edges and points, or a set of lines.
struct GpuObject {
    vertices: wgpu::Buffer,
    vertex_count: u32,
    triangles: Option<(wgpu::Buffer, u32)>,
    edges: Option<(wgpu::Buffer, u32)>,
    is_lines: bool,
    on_top: bool,
    always_filled: bool,
    scene_mesh: Option<usize>,
    solid: (wgpu::Buffer, wgpu::BindGroup),
    wire: (wgpu::Buffer, wgpu::BindGroup),
}

struct Targets {
    size: [u32; 2],
    color: wgpu::TextureView,
    resolve: wgpu::TextureView,
    depth: wgpu::TextureView,
    blit: wgpu::BindGroup,
}

/// What one frame of the viewport shows: everything that changes the picture.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameParams {
    /// Target size in physical pixels.
    pub size: [u32; 2],
    /// Camera matrix.
    pub clip_from_world: Mat4,
    /// Eye position.
    pub eye: [f32; 3],
    /// `world_from_body` per object of the uploaded geometry.
    pub models: Vec<Mat4>,
    /// Whether each object is drawn at this frame's time (arrows of one moment).
    pub visible: Vec<bool>,
    /// Draw filled triangles.
    pub solid: bool,
    /// Draw the edges.
    pub wireframe: bool,
    /// Draw the vertices.
    pub points: bool,
    /// Draw the axes (an object flagged as axes in the geometry).
    pub axes: bool,
    /// Cut the first scene mesh's objects away where n · x > w (`[n, w]`).
    pub cut: Option<[f32; 4]>,
    /// Background colour (sRGB).
    pub background: [f32; 3],
    /// Version of the uploaded geometry.
    pub geometry_version: u64,
}

/// Pipelines, buffers and the offscreen target, stored in the callback resources.
pub struct ViewportResources {
    mesh_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    /// Lines over everything: no depth test, no depth write.
    overlay_pipeline: wgpu::RenderPipeline,
    point_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    uniform_layout: wgpu::BindGroupLayout,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    objects: Vec<GpuObject>,
    axes_object: Option<usize>,
    geometry_version: u64,
    targets: Option<Targets>,
    last_frame: Option<FrameParams>,
    /// Samples per pixel of the offscreen target ([`samples_for`]).
    samples: u32,
}

impl ViewportResources {
    /// Builds the pipelines once; `target_format` is egui's framebuffer format,
    /// `samples` the offscreen target's samples per pixel.
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat, samples: u32) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("geolab viewport shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("geolab uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("geolab blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("geolab scene"),
            bind_group_layouts: &[Some(&uniform_layout)],
            immediate_size: 0,
        });
        let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("geolab blit"),
            bind_group_layouts: &[Some(&blit_layout)],
            immediate_size: 0,
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
        };
        let scene_pipeline =
            |topology: wgpu::PrimitiveTopology, bias: i32, label: &str, depth_test: bool| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(&scene_layout),
                    vertex: wgpu::VertexState {
                        module: &shader,
                        entry_point: Some("vs_main"),
                        compilation_options: Default::default(),
                        buffers: &[Some(vertex_layout.clone())],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology,
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(depth_test),
                        depth_compare: Some(if depth_test {
                            wgpu::CompareFunction::LessEqual
                        } else {
                            wgpu::CompareFunction::Always
                        }),
                        stencil: wgpu::StencilState::default(),
                        // Filled triangles are pushed back a little so edges drawn on top
                        // of them win the depth test.
                        bias: wgpu::DepthBiasState {
                            constant: bias,
                            slope_scale: if bias > 0 { 1.0 } else { 0.0 },
                            clamp: 0.0,
                        },
                    }),
                    multisample: wgpu::MultisampleState {
                        count: samples,
                        ..Default::default()
                    },
                    fragment: Some(wgpu::FragmentState {
                        module: &shader,
                        entry_point: Some("fs_main"),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: COLOR_FORMAT,
                            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        use wgpu::PrimitiveTopology as Topology;
        let mesh_pipeline = scene_pipeline(Topology::TriangleList, 2, "geolab mesh", true);
        let line_pipeline = scene_pipeline(Topology::LineList, 0, "geolab lines", true);
        let overlay_pipeline = scene_pipeline(Topology::LineList, 0, "geolab overlay", false);
        let point_pipeline = scene_pipeline(Topology::PointList, 0, "geolab points", true);
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("geolab blit"),
            layout: Some(&blit_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_blit"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("geolab blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            mesh_pipeline,
            line_pipeline,
            overlay_pipeline,
            point_pipeline,
            blit_pipeline,
            uniform_layout,
            blit_layout,
            sampler,
            objects: Vec::new(),
            axes_object: None,
            geometry_version: 0,
            targets: None,
            last_frame: None,
            samples,
        }
    }

    /// Replaces the scene's buffers (called only when the scene changes). A scene whose
    /// buffers exceed the device's limits is not uploaded (the view is cleared) and the
    /// reason returned, rather than tripping a wgpu validation panic.
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        geometry: &SceneGeometry,
        version: u64,
    ) -> Result<(), String> {
        let limit = device.limits().max_buffer_size;
        let largest = geometry
            .objects
            .iter()
            .map(|o| {
                (o.vertices.len() * std::mem::size_of::<GpuVertex>())
                    .max(o.triangles.len() * 4)
                    .max(o.edges.len() * 4) as u64
            })
            .max()
            .unwrap_or(0);
        if largest > limit {
            self.objects.clear();
            self.axes_object = None;
            self.geometry_version = version;
            self.last_frame = None;
            return Err(format!(
                "this scene needs a {largest}-byte GPU buffer; this device allows {limit}: the view is off, the numbers are still computed"
            ));
        }
        let uniform = |label: &str| {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: std::mem::size_of::<Uniforms>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &self.uniform_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                }],
            });
            (buffer, group)
        };
        let index_buffer = |indices: &[u32], label: &str| {
            (!indices.is_empty()).then(|| {
                (
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents: bytemuck::cast_slice(indices),
                        usage: wgpu::BufferUsages::INDEX,
                    }),
                    indices.len() as u32,
                )
            })
        };
        self.objects = geometry
            .objects
            .iter()
            .map(|o| GpuObject {
                vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("geolab vertices"),
                    // An empty buffer is not allowed: keep one zero vertex.
                    contents: if o.vertices.is_empty() {
                        bytemuck::bytes_of(&GpuVertex::ZERO)
                    } else {
                        bytemuck::cast_slice(&o.vertices)
                    },
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                vertex_count: o.vertices.len() as u32,
                triangles: index_buffer(&o.triangles, "geolab triangles"),
                edges: index_buffer(&o.edges, "geolab edges"),
                is_lines: o.is_lines,
                on_top: o.on_top,
                always_filled: o.always_filled,
                scene_mesh: o.scene_mesh,
                solid: uniform("geolab solid uniforms"),
                wire: uniform("geolab wire uniforms"),
            })
            .collect();
        self.axes_object = geometry.axes_object;
        self.geometry_version = version;
        self.last_frame = None;
        Ok(())
    }

    fn ensure_targets(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        let max = device.limits().max_texture_dimension_2d;
        let size = [size[0].clamp(1, max), size[1].clamp(1, max)];
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let texture = |samples: u32, format: wgpu::TextureFormat, usage: wgpu::TextureUsages| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("geolab offscreen"),
                    size: wgpu::Extent3d {
                        width: size[0],
                        height: size[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let color = texture(self.samples, COLOR_FORMAT, attachment);
        let resolve = texture(
            1,
            COLOR_FORMAT,
            attachment | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = texture(self.samples, DEPTH_FORMAT, attachment);
        let blit = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("geolab blit"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&resolve),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        self.targets = Some(Targets {
            size,
            color,
            resolve,
            depth,
            blit,
        });
        self.last_frame = None;
    }

    fn render(&self, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder, frame: &FrameParams) {
        let Some(targets) = &self.targets else { return };
        let write = |buffer: &wgpu::Buffer,
                     model: Mat4,
                     override_color: [f32; 4],
                     lit: bool,
                     clip_plane: [f32; 4]| {
            let u = Uniforms {
                clip_from_world: frame.clip_from_world.to_cols_array_2d(),
                world_from_body: model.to_cols_array_2d(),
                override_color,
                eye: [
                    frame.eye[0],
                    frame.eye[1],
                    frame.eye[2],
                    if lit { 1.0 } else { 0.0 },
                ],
                clip_plane,
            };
            queue.write_buffer(buffer, 0, bytemuck::bytes_of(&u));
        };
        for (i, o) in self.objects.iter().enumerate() {
            let model = frame.models.get(i).copied().unwrap_or(Mat4::IDENTITY);
            // Only the lesson's own mesh (scene mesh 0) is cut, not the planes and
            // the other views.
            let clip = match (frame.cut, o.scene_mesh) {
                (Some(plane), Some(0)) => plane,
                _ => [0.0; 4],
            };
            write(&o.solid.0, model, [0.0; 4], !o.is_lines, clip);
            write(&o.wire.0, model, [0.08, 0.08, 0.1, 1.0], false, clip);
        }
        let [r, g, b] = frame.background.map(|c| f64::from(c).powf(1.0));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("geolab viewport"),
            // Multisampled: drawn into `color`, resolved into `resolve`; else drawn
            // into `resolve` itself.
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: if self.samples > 1 {
                    &targets.color
                } else {
                    &targets.resolve
                },
                depth_slice: None,
                resolve_target: (self.samples > 1).then_some(&targets.resolve),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: if self.samples > 1 {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        for (i, o) in self.objects.iter().enumerate() {
            if Some(i) == self.axes_object && !frame.axes
                || !frame.visible.get(i).copied().unwrap_or(true)
            {
                continue;
            }
            pass.set_vertex_buffer(0, o.vertices.slice(..));
            if o.is_lines {
                pass.set_pipeline(if o.on_top {
                    &self.overlay_pipeline
                } else {
                    &self.line_pipeline
                });
                pass.set_bind_group(0, &o.solid.1, &[]);
                pass.draw(0..o.vertex_count, 0..1);
                continue;
            }
            if let (true, Some((buffer, count))) = (frame.solid || o.always_filled, &o.triangles) {
                pass.set_pipeline(&self.mesh_pipeline);
                pass.set_bind_group(0, &o.solid.1, &[]);
                pass.set_index_buffer(buffer.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*count, 0, 0..1);
            }
            if o.always_filled {
                continue;
            }
            if let (true, Some((buffer, count))) = (frame.wireframe, &o.edges) {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_bind_group(0, &o.wire.1, &[]);
                pass.set_index_buffer(buffer.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*count, 0, 0..1);
            }
            if frame.points || !frame.solid && !frame.wireframe {
                pass.set_pipeline(&self.point_pipeline);
                pass.set_bind_group(0, &o.solid.1, &[]);
                pass.draw(0..o.vertex_count, 0..1);
            }
        }
    }
}

/// The per-frame paint callback: renders offscreen when the picture changed, then
/// blits.
pub struct ViewportCallback {
    /// What to draw.
    pub frame: FrameParams,
}

impl CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<ViewportResources>() else {
            return Vec::new();
        };
        if res.geometry_version != self.frame.geometry_version {
            // The geometry for this frame is not uploaded yet: keep the old picture.
            return Vec::new();
        }
        res.ensure_targets(device, self.frame.size);
        if res.last_frame.as_ref() != Some(&self.frame) {
            res.render(queue, encoder, &self.frame);
            res.last_frame = Some(self.frame.clone());
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(res) = resources.get::<ViewportResources>() else {
            return;
        };
        let Some(targets) = &res.targets else { return };
        pass.set_pipeline(&res.blit_pipeline);
        pass.set_bind_group(0, &targets.blit, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// Installs the viewport's resources into a render state (once, at start-up).
pub fn install(render_state: &egui_wgpu::RenderState) {
    let samples = samples_for(&render_state.adapter.get_info());
    let resources =
        ViewportResources::new(&render_state.device, render_state.target_format, samples);
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(resources);
}
