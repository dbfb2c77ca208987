//! The 3D pass of the affordance figure: an object's mesh (lit, depth-tested) inside a
//! translucent sphere coloured by grasp-direction likelihood, rendered by wgpu with the WGSL
//! shaders in `shaders/` into an offscreen colour + depth texture from a fixed camera.

use super::headless::{RenderError, read_texture};
use crate::grasp::mesh::Mesh;
use eframe::egui_wgpu::wgpu;
use image::RgbaImage;
use wgpu::util::DeviceExt;

const COLOUR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Opacity of the likelihood sphere.
pub const SPHERE_OPACITY: f32 = 0.55;
/// Concentration of the kernel interpolating the likelihood between lattice directions.
const KAPPA: f32 = 12.0;

/// The two pipelines (mesh, sphere) and their uniform layout.
pub struct Renderer3d {
    mesh: wgpu::RenderPipeline,
    sphere: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

/// One cell: a mesh, the sphere's centre and radius, and the likelihood per direction.
pub struct Cell<'a> {
    /// Where the camera looks from.
    pub orbit: Orbit,
    pub mesh: &'a Mesh,
    pub centre: [f32; 3],
    pub radius: f32,
    pub directions: &'a [[f64; 3]],
    /// Likelihood per direction, already normalised to [0, 1] (across tasks).
    pub heat: &'a [f64],
}

/// An orbit camera around a cell's centre: azimuth and elevation (radians) of the eye and its
/// distance in sphere radii. The default is the figure's view (from the front right, above).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

impl Default for Orbit {
    fn default() -> Self {
        let d = normalise([1.0, -1.5, 0.9]);
        Orbit {
            yaw: d[1].atan2(d[0]),
            pitch: d[2].asin(),
            distance: 3.4,
        }
    }
}

impl Orbit {
    /// Unit vector from the centre to the eye.
    pub fn direction(&self) -> [f32; 3] {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        [cp * cy, cp * sy, sp]
    }

    /// Turns by a drag of (`dx`, `dy`) radians; the elevation stays short of the poles.
    pub fn rotate(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx;
        self.pitch = (self.pitch + dy).clamp(-1.45, 1.45);
    }

    /// Moves in (`factor` < 1) or out, between 1.6 and 8 radii.
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(1.6, 8.0);
    }
}

/// Heat colour map (dark: unlikely; yellow-white: likely), like matplotlib's "inferno".
pub fn heat_colour(t: f32) -> [f32; 3] {
    let stops = [
        [0.00, 0.00, 0.02],
        [0.34, 0.06, 0.43],
        [0.73, 0.22, 0.33],
        [0.98, 0.55, 0.04],
        [0.99, 1.00, 0.64],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f32;
    std::array::from_fn(|c| stops[i][c] + (stops[i + 1][c] - stops[i][c]) * f)
}

/// The mesh pass (`fs_mesh`, opaque, writes depth) or the sphere pass (`fs_sphere`, blended).
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    module: &wgpu::ShaderModule,
    fragment: &str,
    blend: bool,
) -> wgpu::RenderPipeline {
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("affordance"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("affordance"),
        layout: Some(&pl),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 24,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOUR,
                blend: blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(!blend),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        multiview_mask: None,
        cache: None,
    })
}

impl Renderer3d {
    pub fn new(device: &wgpu::Device) -> Renderer3d {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("affordance"),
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
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("affordance"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/cell.wgsl").into()),
        });
        Renderer3d {
            mesh: pipeline(device, &layout, &module, "fs_mesh", false),
            sphere: pipeline(device, &layout, &module, "fs_sphere", true),
            layout,
        }
    }

    /// Renders one cell into a `size × size` image.
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        cell: &Cell<'_>,
        size: u32,
    ) -> Result<RgbaImage, RenderError> {
        let extent = wgpu::Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: 1,
        };
        let target = |format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("affordance"),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let colour = target(
            COLOUR,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = target(DEPTH, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let eye = {
            let d = cell.orbit.direction();
            let dist = cell.radius * cell.orbit.distance;
            [
                cell.centre[0] + d[0] * dist,
                cell.centre[1] + d[1] * dist,
                cell.centre[2] + d[2] * dist,
            ]
        };
        let view_proj = mul(
            perspective(
                0.6,
                1.0,
                cell.radius * 0.5f32.min(cell.orbit.distance - 1.2),
                cell.radius * (cell.orbit.distance + 4.6),
            ),
            look_at(eye, cell.centre, [0.0, 0.0, 1.0]),
        );
        let uniforms = |colour: [f32; 4]| {
            let mut u: Vec<f32> = view_proj.iter().flatten().copied().collect();
            u.extend(normalise([0.3, -0.8, 1.0]));
            u.push(0.0);
            u.extend(colour);
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("affordance"),
                contents: bytemuck::cast_slice(&u),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("affordance"),
                layout: &self.layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                }],
            })
        };
        let grey = srgb_to_linear([0.78, 0.78, 0.80]);
        let mesh_bind = uniforms([grey[0], grey[1], grey[2], 1.0]);
        let sphere_bind = uniforms([0.0, 0.0, 0.0, SPHERE_OPACITY]);
        let mesh_vertices = mesh_vertices(cell.mesh);
        let sphere_vertices = sphere_vertices(cell);
        let buffer = |data: &[f32]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("affordance"),
                contents: bytemuck::cast_slice(data),
                usage: wgpu::BufferUsages::VERTEX,
            })
        };
        let (mesh_buffer, sphere_buffer) = (buffer(&mesh_vertices), buffer(&sphere_vertices));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("affordance"),
        });
        {
            let colour_view = colour.create_view(&Default::default());
            let depth_view = depth.create_view(&Default::default());
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("affordance"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &colour_view,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                        store: wgpu::StoreOp::Store,
                    },
                    depth_slice: None,
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&self.mesh);
            pass.set_bind_group(0, &mesh_bind, &[]);
            pass.set_vertex_buffer(0, mesh_buffer.slice(..));
            pass.draw(0..(mesh_vertices.len() / 6) as u32, 0..1);
            pass.set_pipeline(&self.sphere);
            pass.set_bind_group(0, &sphere_bind, &[]);
            pass.set_vertex_buffer(0, sphere_buffer.slice(..));
            pass.draw(0..(sphere_vertices.len() / 6) as u32, 0..1);
        }
        queue.submit(std::iter::once(encoder.finish()));
        read_texture(device, queue, &colour)
    }
}

/// Flat-shaded triangles: position and face normal per vertex.
fn mesh_vertices(mesh: &Mesh) -> Vec<f32> {
    let mut out = Vec::with_capacity(mesh.triangles.len() * 18);
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for v in [a, b, c] {
            out.extend([
                v.x as f32, v.y as f32, v.z as f32, n.x as f32, n.y as f32, n.z as f32,
            ]);
        }
    }
    out
}

/// A UV sphere (48 × 24) with each vertex coloured by the interpolated likelihood of its
/// direction.
fn sphere_vertices(cell: &Cell<'_>) -> Vec<f32> {
    let (slices, stacks) = (48, 24);
    let point = |i: usize, j: usize| {
        let theta = std::f32::consts::PI * j as f32 / stacks as f32;
        let phi = std::f32::consts::TAU * i as f32 / slices as f32;
        [
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        ]
    };
    let heat = |d: [f32; 3]| {
        let (mut num, mut den) = (0.0f32, 0.0f32);
        for (dir, h) in cell.directions.iter().zip(cell.heat) {
            let w = (KAPPA
                * (d[0] * dir[0] as f32 + d[1] * dir[1] as f32 + d[2] * dir[2] as f32 - 1.0))
                .exp();
            num += w * *h as f32;
            den += w;
        }
        srgb_to_linear(heat_colour(if den > 0.0 { num / den } else { 0.0 }))
    };
    let mut out = Vec::new();
    for j in 0..stacks {
        for i in 0..slices {
            let quad = [
                point(i, j),
                point(i + 1, j),
                point(i + 1, j + 1),
                point(i, j + 1),
            ];
            for k in [0, 1, 2, 0, 2, 3] {
                let d = quad[k];
                let c = heat(d);
                out.extend([
                    cell.centre[0] + cell.radius * d[0],
                    cell.centre[1] + cell.radius * d[1],
                    cell.centre[2] + cell.radius * d[2],
                ]);
                out.extend(c);
            }
        }
    }
    out
}

/// The render target is sRGB: shaders work in linear light.
fn srgb_to_linear(c: [f32; 3]) -> [f32; 3] {
    c.map(|v| {
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    })
}

type M4 = [[f32; 4]; 4];

fn normalise(v: [f32; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Column-major view matrix (right-handed, camera looking down −z).
fn look_at(eye: [f32; 3], at: [f32; 3], up: [f32; 3]) -> M4 {
    let f = normalise([at[0] - eye[0], at[1] - eye[1], at[2] - eye[2]]);
    let s = normalise(cross(f, up));
    let u = cross(s, f);
    [
        [s[0], u[0], -f[0], 0.0],
        [s[1], u[1], -f[1], 0.0],
        [s[2], u[2], -f[2], 0.0],
        [-dot(s, eye), -dot(u, eye), dot(f, eye), 1.0],
    ]
}

/// Column-major perspective projection to wgpu's clip space (depth 0..1).
fn perspective(fov_y: f32, aspect: f32, near: f32, far: f32) -> M4 {
    let f = 1.0 / (fov_y / 2.0).tan();
    [
        [f / aspect, 0.0, 0.0, 0.0],
        [0.0, f, 0.0, 0.0],
        [0.0, 0.0, far / (near - far), -1.0],
        [0.0, 0.0, near * far / (near - far), 0.0],
    ]
}

fn mul(a: M4, b: M4) -> M4 {
    std::array::from_fn(|c| std::array::from_fn(|r| (0..4).map(|k| a[k][r] * b[c][k]).sum()))
}
