//! Fig. 2: rows objects, columns tasks; each cell the object's mesh inside a translucent sphere
//! coloured by the likelihood of grasp directions for that task, normalised across the four
//! tasks of the object (dark: unlikely), with p(task | object) under it.

use super::headless::RenderError;
use super::plot::{INK, PAPER, font};
use super::render3d::{Cell, Orbit, Renderer3d, SPHERE_OPACITY, heat_colour};
use crate::grasp::mesh::Mesh;
use crate::pipeline::evaluate::{Affordance, ObjectAffordance};
use eframe::egui_wgpu::wgpu;
use egui::{Align2, Color32, ColorImage, Painter, Rect, TextureHandle, TextureOptions, pos2, vec2};
use image::RgbaImage;

/// Rendered cells, ready to lay out.
pub struct AffordanceView {
    pub tasks: Vec<String>,
    /// Per row: the object's name, class, p(task | O) per task and one image per task.
    pub rows: Vec<(String, String, Vec<f64>, Vec<RgbaImage>)>,
    /// The cells uploaded once, row-major (the app paints the view every frame).
    textures: std::sync::OnceLock<Vec<TextureHandle>>,
}

impl AffordanceView {
    /// The cell of `row` and `task` on screen for a figure painted into `rect` (the app opens
    /// a clicked cell in the 3D view).
    pub fn cells(&self, rect: Rect) -> Vec<(usize, usize, Rect)> {
        let (grid, side) = layout(rect, self);
        let mut out = Vec::new();
        for r in 0..self.rows.len() {
            for c in 0..self.tasks.len() {
                let y = grid.top() + r as f32 * side;
                let cell =
                    Rect::from_min_size(pos2(grid.left() + c as f32 * side, y), vec2(side, side))
                        .shrink(2.0);
                out.push((r, c, cell));
            }
        }
        out
    }
}

/// The grid of cells inside `rect` and the side of one cell.
fn layout(rect: Rect, view: &AffordanceView) -> (Rect, f32) {
    let grid = Rect::from_min_max(rect.min + vec2(96.0, 56.0), rect.max - vec2(60.0, 8.0));
    let (cols, rows) = (view.tasks.len().max(1), view.rows.len().max(1));
    let side = (grid.width() / cols as f32).min(grid.height() / rows as f32);
    (grid, side)
}

/// Renders the cells of the chosen objects (`size` pixels square each).
pub fn render(
    renderer: &Renderer3d,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    affordance: &Affordance,
    objects: &[(String, Mesh)],
    size: u32,
) -> Result<AffordanceView, RenderError> {
    let mut rows = Vec::new();
    for (name, mesh) in objects {
        let Some(a) = affordance.objects.iter().find(|o| &o.object == name) else {
            continue;
        };
        let mut images = Vec::new();
        for task in 0..a.heat.len() {
            images.push(render_cell(
                renderer,
                device,
                queue,
                affordance,
                a,
                mesh,
                task,
                Orbit::default(),
                size,
            )?);
        }
        rows.push((a.object.clone(), a.class.clone(), a.mass.clone(), images));
    }
    Ok(AffordanceView {
        tasks: affordance.tasks.clone(),
        rows,
        textures: Default::default(),
    })
}

/// One cell: `object`'s mesh inside its sphere coloured for `task` (the object's heat
/// normalised across its tasks), seen from `orbit`.
#[allow(clippy::too_many_arguments)]
pub fn render_cell(
    renderer: &Renderer3d,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    affordance: &Affordance,
    object: &ObjectAffordance,
    mesh: &Mesh,
    task: usize,
    orbit: Orbit,
    size: u32,
) -> Result<RgbaImage, RenderError> {
    let top = object.heat_peak();
    let (lo, hi) = mesh.aabb();
    let radius = 0.5 * (hi - lo).length() as f32 * 1.12;
    let mid = mesh.box_centre();
    let scaled: Vec<f64> = object.heat[task].iter().map(|h| h / top).collect();
    let cell = Cell {
        orbit,
        mesh,
        centre: [mid.x as f32, mid.y as f32, mid.z as f32],
        radius,
        directions: &affordance.directions,
        heat: &scaled,
    };
    renderer.render(device, queue, &cell, size)
}

/// Lays the rendered cells out in `rect` with task headers, object names and masses.
pub fn paint(ctx: &egui::Context, p: &Painter, rect: Rect, view: &AffordanceView) {
    p.rect_filled(rect, 0.0, PAPER);
    let (grid, side) = layout(rect, view);
    let (cols, rows) = (view.tasks.len().max(1), view.rows.len().max(1));
    let textures = view.textures.get_or_init(|| {
        let mut out = Vec::new();
        for (name, _, _, images) in &view.rows {
            for (c, image) in images.iter().enumerate() {
                let pixels = ColorImage::from_rgba_unmultiplied(
                    [image.width() as usize, image.height() as usize],
                    image.as_raw(),
                );
                out.push(ctx.load_texture(
                    format!("affordance-{name}-{c}"),
                    pixels,
                    TextureOptions::LINEAR,
                ));
            }
        }
        out
    });
    p.text(
        pos2(rect.center().x, rect.top() + 6.0),
        Align2::CENTER_TOP,
        "grasp-direction likelihood per task (normalised across tasks per object)",
        font(15.0),
        INK,
    );
    for (c, t) in view.tasks.iter().enumerate() {
        let x = grid.left() + (c as f32 + 0.5) * side;
        p.text(
            pos2(x, grid.top() - 6.0),
            Align2::CENTER_BOTTOM,
            t,
            font(13.0),
            INK,
        );
    }
    for (r, (name, _class, mass, images)) in view.rows.iter().enumerate() {
        let y = grid.top() + r as f32 * side;
        p.text(
            pos2(grid.left() - 8.0, y + side / 2.0),
            Align2::RIGHT_CENTER,
            name,
            font(13.0),
            INK,
        );
        for c in 0..images.len() {
            let cell =
                Rect::from_min_size(pos2(grid.left() + c as f32 * side, y), vec2(side, side))
                    .shrink(2.0);
            p.image(
                textures[r * images.len() + c].id(),
                cell,
                Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                Color32::WHITE,
            );
            p.text(
                cell.center_bottom() - vec2(0.0, 2.0),
                Align2::CENTER_BOTTOM,
                format!("p = {:.3}", mass[c]),
                font(11.0),
                INK,
            );
        }
    }
    // Colour bar of the heat map.
    let bar = Rect::from_min_size(
        pos2(grid.left() + cols as f32 * side + 12.0, grid.top()),
        vec2(12.0, side * rows as f32 * 0.6),
    );
    for s in 0..40 {
        let t = s as f32 / 40.0;
        // About as the sphere shows it: its colour at the sphere's opacity over white.
        let c = heat_colour(t)
            .map(|v| ((SPHERE_OPACITY * v + 1.0 - SPHERE_OPACITY) * 255.0).round() as u8);
        let cell = Rect::from_min_max(
            pos2(bar.left(), bar.bottom() - (t + 0.025) * bar.height()),
            pos2(bar.right(), bar.bottom() - t * bar.height()),
        );
        p.rect_filled(cell, 0.0, Color32::from_rgb(c[0], c[1], c[2]));
    }
    p.text(
        bar.right_top() + vec2(2.0, 0.0),
        Align2::LEFT_TOP,
        "likely",
        font(10.0),
        INK,
    );
    p.text(
        bar.right_bottom() + vec2(2.0, 0.0),
        Align2::LEFT_BOTTOM,
        "unlikely",
        font(10.0),
        INK,
    );
}
