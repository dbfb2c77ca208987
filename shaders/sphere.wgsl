// The translucent likelihood sphere around an object: per-vertex heat colours, alpha-blended
// over the already drawn (depth-tested) mesh.

struct Uniforms {
    view_proj: mat4x4<f32>,
    light: vec4<f32>,
    // a: the sphere's opacity.
    colour: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) heat: vec3<f32>,
};

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) heat: vec3<f32>,
};

@vertex
fn vs_main(v: VsIn) -> VsOut {
    var out: VsOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.heat = v.heat;
    return out;
}

@fragment
fn fs_main(i: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(i.heat, u.colour.a);
}
