// geolab viewport: lit meshes with per-vertex colours, lines and points, then a blit
// of the offscreen (MSAA-resolved) image into egui's pass.
// Colours are sRGB-encoded; lighting happens in linear space and is encoded back,
// because egui's framebuffer is not an sRGB format.

struct Uniforms {
    clip_from_world: mat4x4<f32>,
    world_from_body: mat4x4<f32>,
    // rgb: colour that replaces the vertex colour when a > 0 (wireframe); a: mix.
    override_color: vec4<f32>,
    // xyz: eye position (world); w: 1 to light, 0 to draw unlit (lines, points).
    eye: vec4<f32>,
    // xyz: normal, w: offset; fragments with dot(n, x) > w are cut away (all 0: none).
    clip_plane: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = u.world_from_body * vec4<f32>(v.position, 1.0);
    out.clip = u.clip_from_world * world;
    out.world = world.xyz;
    out.normal = (u.world_from_body * vec4<f32>(v.normal, 0.0)).xyz;
    out.color = mix(v.color, vec4<f32>(u.override_color.rgb, 1.0), u.override_color.a);
    return out;
}

fn to_linear(c: vec3<f32>) -> vec3<f32> {
    return pow(c, vec3<f32>(2.2));
}

fn to_srgb(c: vec3<f32>) -> vec3<f32> {
    return pow(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2));
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if (any(u.clip_plane.xyz != vec3<f32>(0.0)) && dot(u.clip_plane.xyz, in.world) > u.clip_plane.w) {
        discard;
    }
    if (u.eye.w < 0.5) {
        return in.color;
    }
    // Two-sided lighting: a back face is lit as if its normal pointed at the viewer.
    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let to_eye = normalize(u.eye.xyz - in.world);
    let key = normalize(to_eye + vec3<f32>(0.3, 0.6, 0.2));
    let diffuse = 0.65 * max(dot(n, key), 0.0) + 0.25 * max(dot(n, to_eye), 0.0);
    let half_vector = normalize(key + to_eye);
    let specular = 0.15 * pow(max(dot(n, half_vector), 0.0), 40.0);
    let base = to_linear(in.color.rgb);
    let lit = base * (0.18 + diffuse) + vec3<f32>(specular);
    return vec4<f32>(to_srgb(lit), in.color.a);
}

// ---- blit -------------------------------------------------------------------------

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var image_sampler: sampler;

struct BlitOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_blit(@builtin(vertex_index) i: u32) -> BlitOut {
    // One triangle that covers the viewport.
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    var out: BlitOut;
    out.clip = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@fragment
fn fs_blit(in: BlitOut) -> @location(0) vec4<f32> {
    return textureSample(image, image_sampler, in.uv);
}
