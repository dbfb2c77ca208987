// Object meshes for the affordance figure: flat-shaded, two-sided Lambert with ambient light.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: direction toward the light (world frame).
    light: vec4<f32>,
    // rgb: base colour; a: unused.
    colour: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
};

@vertex
fn vs_main(v: VsIn) -> VsOut {
    var out: VsOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    return out;
}

@fragment
fn fs_main(i: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let d = abs(dot(n, normalize(u.light.xyz)));
    return vec4<f32>(u.colour.rgb * (0.35 + 0.65 * d), 1.0);
}
