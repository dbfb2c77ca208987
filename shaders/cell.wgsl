// One affordance cell (Fig. 2): the object's mesh, flat-shaded with two-sided Lambert and
// ambient light (`fs_mesh`), then the translucent likelihood sphere around it with per-vertex
// heat colours, alpha-blended over the depth-tested mesh (`fs_sphere`). Both passes share the
// vertex layout: a position and one vec3 of data — the face normal for the mesh, the heat
// colour for the sphere.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: direction toward the light (world frame).
    light: vec4<f32>,
    // Mesh: rgb the base colour. Sphere: a the opacity.
    colour: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) data: vec3<f32>,
};

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) data: vec3<f32>,
};

@vertex
fn vs_main(v: VsIn) -> VsOut {
    var out: VsOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.data = v.data;
    return out;
}

@fragment
fn fs_mesh(i: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(i.data);
    let d = abs(dot(n, normalize(u.light.xyz)));
    return vec4<f32>(u.colour.rgb * (0.35 + 0.65 * d), 1.0);
}

@fragment
fn fs_sphere(i: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(i.data, u.colour.a);
}
