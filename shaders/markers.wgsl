// The landmark vertices: one screen-aligned disc per instance, depth tested
// against the face, drawn slightly towards the camera so that it sits on top
// of the surface it marks.

struct Globals {
    clip_from_world: mat4x4<f32>,
    eye_in_world: vec4<f32>,
    light_dir_in_world: vec4<f32>,
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

struct MarkerOut {
    @builtin(position) clip: vec4<f32>,
    // The corner of the quad in [-1, 1]^2.
    @location(0) corner: vec2<f32>,
};

@vertex
fn vs_marker(@builtin(vertex_index) vertex: u32, @location(0) centre_in_world: vec3<f32>) -> MarkerOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex % 6u];
    let towards_eye = normalize(globals.eye_in_world.xyz - centre_in_world);
    let lifted = centre_in_world + towards_eye * 0.4;
    var clip = globals.clip_from_world * vec4<f32>(lifted, 1.0);
    let radius_px = globals.params.y;
    let size_px = max(globals.params.zw, vec2<f32>(1.0));
    clip = vec4<f32>(clip.xy + corner * radius_px * 2.0 / size_px * clip.w, clip.zw);
    var out: MarkerOut;
    out.clip = clip;
    out.corner = corner;
    return out;
}

@fragment
fn fs_marker(m: MarkerOut) -> @location(0) vec4<f32> {
    let r = length(m.corner);
    if (r > 1.0) {
        discard;
    }
    if (r > 0.7) {
        return vec4<f32>(0.02, 0.01, 0.01, 1.0);
    }
    return vec4<f32>(0.90, 0.02, 0.01, 1.0);
}
