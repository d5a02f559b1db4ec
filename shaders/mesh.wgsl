// The face mesh: lit surface (shaded or textured with the projected
// caricature) and hidden-line wireframe edges.

struct Globals {
    clip_from_world: mat4x4<f32>,
    // xyz: the camera position in world space (cm).
    eye_in_world: vec4<f32>,
    // xyz: direction towards the key light, in world space.
    light_dir_in_world: vec4<f32>,
    // x: mode (0 shaded, 1 textured, 2 wireframe fill), y: marker radius in
    // pixels, zw: target size in pixels.
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var caricature: texture_2d<f32>;
@group(0) @binding(2) var caricature_sampler: sampler;

struct VertexIn {
    @location(0) position_in_world: vec3<f32>,
    @location(1) normal_in_world: vec3<f32>,
    // Texture coordinates in [0, 1] (u right, v down); negative where the
    // vertex has no image behind it.
    @location(2) uv: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) position_in_world: vec3<f32>,
    @location(1) normal_in_world: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

@vertex
fn vs_surface(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = globals.clip_from_world * vec4<f32>(v.position_in_world, 1.0);
    out.position_in_world = v.position_in_world;
    out.normal_in_world = v.normal_in_world;
    out.uv = v.uv;
    return out;
}

const SKIN: vec3<f32> = vec3<f32>(0.62, 0.42, 0.33);
const WIRE_FILL: vec3<f32> = vec3<f32>(0.80, 0.82, 0.86);

@fragment
fn fs_surface(v: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let mode = globals.params.x;
    if (mode > 1.5) {
        return vec4<f32>(WIRE_FILL, 1.0);
    }
    var n = normalize(v.normal_in_world);
    if (!front) {
        n = -n;
    }
    let to_eye = normalize(globals.eye_in_world.xyz - v.position_in_world);
    let to_light = normalize(globals.light_dir_in_world.xyz);
    let diffuse = max(dot(n, to_light), 0.0);
    let fill = max(dot(n, to_eye), 0.0);
    let half_way = normalize(to_light + to_eye);
    let specular = pow(max(dot(n, half_way), 0.0), 32.0);

    var albedo = SKIN;
    // The texture is sampled in every invocation (uniform control flow) and
    // used only where the vertex saw the image.
    let texel = textureSample(caricature, caricature_sampler, clamp(v.uv, vec2<f32>(0.0), vec2<f32>(1.0)));
    if (mode > 0.5 && v.uv.x >= 0.0) {
        albedo = texel.rgb;
        let light = 0.55 + 0.35 * diffuse + 0.10 * fill;
        return vec4<f32>(albedo * light, 1.0);
    }
    let light = 0.12 + 0.68 * diffuse + 0.20 * fill;
    return vec4<f32>(albedo * light + vec3<f32>(0.12 * specular), 1.0);
}

@vertex
fn vs_edge(v: VertexIn) -> @builtin(position) vec4<f32> {
    return globals.clip_from_world * vec4<f32>(v.position_in_world, 1.0);
}

@fragment
fn fs_edge() -> @location(0) vec4<f32> {
    return vec4<f32>(0.02, 0.03, 0.08, 1.0);
}
