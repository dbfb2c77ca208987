//! Figures without a window: egui painted into an offscreen wgpu texture and read back, as the
//! app would show it. On a machine without a GPU wgpu takes a software adapter (lavapipe, from
//! Debian's `mesa-vulkan-drivers`); without any adapter the error says what to install.

use eframe::egui_wgpu::{self, RenderState, ScreenDescriptor, wgpu};
use egui::{Painter, Rect, pos2, vec2};
use image::RgbaImage;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// How long to wait for the GPU before giving up (software rasterisers can be slow).
const WAIT: Duration = Duration::from_secs(60);

/// Why a figure could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter ({0}); on Debian install a Vulkan driver: apt-get install mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter(String),
    #[error("rendering failed: {0}")]
    Gpu(String),
    #[error("{file}: cannot write: {source}")]
    Write {
        file: String,
        source: std::io::Error,
    },
}

/// An offscreen egui renderer.
pub struct Headless {
    state: RenderState,
    ctx: egui::Context,
}

/// wgpu setup preferring a CPU adapter (deterministic output) over a real GPU.
fn setup() -> egui_wgpu::WgpuSetup {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    // Vulkan (lavapipe without a GPU), Metal or DX12; the GL backend's EGL probing prints
    // warnings on machines without a display.
    setup.instance_descriptor.backends = wgpu::Backends::PRIMARY;
    setup.native_adapter_selector = Some(Arc::new(|adapters, _surface| {
        let rank = |a: &wgpu::Adapter| {
            let info = a.get_info();
            let device = match info.device_type {
                wgpu::DeviceType::Cpu => 0,
                wgpu::DeviceType::DiscreteGpu => 1,
                _ => 2,
            };
            let backend = match info.backend {
                wgpu::Backend::Vulkan => 0,
                wgpu::Backend::Metal => 1,
                wgpu::Backend::Dx12 => 2,
                _ => 3,
            };
            (device, backend)
        };
        adapters
            .iter()
            .min_by_key(|a| rank(a))
            .cloned()
            .ok_or_else(|| "no adapter found".to_owned())
    }));
    egui_wgpu::WgpuSetup::CreateNew(setup)
}

impl Headless {
    /// Opens a device (software preferred).
    pub fn new() -> Result<Self, RenderError> {
        let setup = setup();
        let instance = pollster::block_on(setup.new_instance());
        let config = egui_wgpu::WgpuConfiguration {
            wgpu_setup: setup,
            ..Default::default()
        };
        let state = pollster::block_on(RenderState::create(
            &config,
            &instance,
            None,
            egui_wgpu::RendererOptions::PREDICTABLE,
        ))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let ctx = egui::Context::default();
        ctx.set_visuals(egui::Visuals::light());
        Ok(Headless { state, ctx })
    }

    /// The wgpu device and queue (for 3D passes that feed a figure).
    pub fn device(&self) -> &wgpu::Device {
        &self.state.device
    }

    pub fn queue(&self) -> &wgpu::Queue {
        &self.state.queue
    }

    /// Name of the adapter in use.
    pub fn adapter(&self) -> String {
        let info = self.state.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }

    /// Paints one frame of `width × height` points with `draw` and returns its pixels.
    pub fn render(
        &mut self,
        width: u32,
        height: u32,
        mut draw: impl FnMut(&egui::Context, &Painter, Rect),
    ) -> Result<RgbaImage, RenderError> {
        let screen = Rect::from_min_size(pos2(0.0, 0.0), vec2(width as f32, height as f32));
        let raw = egui::RawInput {
            screen_rect: Some(screen),
            ..Default::default()
        };
        let mut output = self.ctx.run_pass(raw, |ctx| {
            let painter = ctx.layer_painter(egui::LayerId::background());
            draw(ctx, &painter, screen);
        });
        let ppp = output.pixels_per_point;
        let device = &self.state.device;
        let queue = &self.state.queue;
        let mut renderer = self.state.renderer.write();
        let mut textures = std::mem::take(&mut output.textures_delta);
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                renderer.update_texture(device, queue, id, delta);
            }
        }
        let descriptor = ScreenDescriptor {
            size_in_pixels: [
                (width as f32 * ppp).round() as u32,
                (height as f32 * ppp).round() as u32,
            ],
            pixels_per_point: ppp,
        };
        let primitives = self.ctx.tessellate(output.shapes, ppp);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("figure"),
        });
        let user = renderer.update_buffers(device, queue, &mut encoder, &primitives, &descriptor);
        let format = self.state.target_format;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("figure"),
            size: wgpu::Extent3d {
                width: descriptor.size_in_pixels[0],
                height: descriptor.size_in_pixels[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("figure"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                            store: wgpu::StoreOp::Store,
                        },
                        depth_slice: None,
                    })],
                    ..Default::default()
                })
                .forget_lifetime();
            renderer.render(&mut pass, &primitives, &descriptor);
        }
        queue.submit(user.into_iter().chain(std::iter::once(encoder.finish())));
        let image = read_texture(device, queue, &texture)?;
        for id in textures.free.drain() {
            renderer.free_texture(&id);
        }
        let bgra = matches!(
            format,
            wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
        );
        Ok(if bgra { swap_red_blue(image) } else { image })
    }
}

/// Copies a 4-byte-per-pixel texture into an image.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<RgbaImage, RenderError> {
    let (w, h) = (texture.width(), texture.height());
    let unpadded = 4 * w;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let padded = unpadded.div_ceil(align) * align;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (padded * h) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: None,
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    let index = queue.submit(std::iter::once(encoder.finish()));
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| drop(tx.send(r)));
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: Some(WAIT),
        })
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    rx.recv()
        .map_err(|e| RenderError::Gpu(e.to_string()))?
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    let pixels: Vec<u8> = data
        .chunks_exact(padded as usize)
        .flat_map(|row| &row[..unpadded as usize])
        .copied()
        .collect();
    RgbaImage::from_raw(w, h, pixels).ok_or_else(|| RenderError::Gpu("short read-back".into()))
}

fn swap_red_blue(mut image: RgbaImage) -> RgbaImage {
    for p in image.pixels_mut() {
        p.0.swap(0, 2);
    }
    image
}

/// Writes an image as PNG, atomically.
pub fn save_png(image: &RgbaImage, path: &Path) -> Result<(), RenderError> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    crate::fsutil::write_atomic(path, &bytes).map_err(|source| RenderError::Write {
        file: path.display().to_string(),
        source,
    })
}
