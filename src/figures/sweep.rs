//! The M sweep as a grid of latent spaces ([`crate::pipeline::sweep`]): one cell per M, each
//! the stream's Fig. 1 (variance behind, inducing points as red crosses) titled with its M and
//! the numbers that tell the Ms apart — the explorer's *M sweep* view and
//! `latentbn render --sweep`.

use super::latent::{self, LatentView};

use super::{FigureError, latent_view_of};
use crate::dataset::Dataset;
use crate::pipeline::sweep::SweepPoint;
use egui::{Painter, Rect};

/// One cell: the latent view of a point's retrained stream and the numbers under it.
pub struct SweepCell {
    pub view: LatentView,
    pub caption: String,
}

/// The cells of each point's retrained stream `stream`.
pub fn cells(
    points: &[SweepPoint],
    stream: usize,
    data: Option<&Dataset>,
) -> Result<Vec<SweepCell>, FigureError> {
    points.iter().map(|p| cell_of(p, stream, data)).collect()
}

/// One point's cell.
pub fn cell_of(
    point: &SweepPoint,
    stream: usize,
    data: Option<&Dataset>,
) -> Result<SweepCell, FigureError> {
    let model = &point.model;
    let m = model.models[stream]
        .as_ref()
        .ok_or_else(|| FigureError::Missing("a discrete stream has no latent space".into()))?;
    let target = model.target().map(|t| model.streams[t].name.as_str());
    let title = format!("{}: {}", model.streams[stream].name, point.title());
    Ok(SweepCell {
        view: latent_view_of(model, data, &m.gplvm, &title)?,
        caption: point.caption(target),
    })
}

/// Height kept under each cell's figure for its caption, points.
pub const CAPTION: f32 = 34.0;

/// Paints one cell into `rect` (nothing outside it): the latent figure, its caption beneath,
/// wrapped to the cell's width.
pub fn paint_cell(ctx: &egui::Context, p: &Painter, rect: Rect, cell: &SweepCell) {
    let p = p.with_clip_rect(rect.intersect(p.clip_rect()));
    let (figure, below) = rect.split_top_bottom_at_y(rect.max.y - CAPTION);
    latent::paint(ctx, &p, figure, &cell.view);
    p.rect_filled(below, 0.0, super::plot::PAPER);
    let text = p.layout(
        cell.caption.clone(),
        egui::FontId::proportional(12.0),
        super::plot::INK,
        below.width() - 8.0,
    );
    let at = below.center() - text.size() / 2.0;
    p.galley(at, text, super::plot::INK);
}

/// Columns and rows of a grid of `n` cells about as wide as it is tall at `aspect` (width /
/// height of the whole).
pub fn layout(n: usize, aspect: f32) -> (usize, usize) {
    let n = n.max(1);
    let columns = ((n as f32 * aspect.max(0.1)).sqrt().round() as usize).clamp(1, n);
    (columns, n.div_ceil(columns))
}

/// The cell `i` of a `columns` × `rows` grid over `rect`.
pub fn cell(rect: Rect, columns: usize, rows: usize, i: usize) -> Rect {
    let (w, h) = (rect.width() / columns as f32, rect.height() / rows as f32);
    let (c, r) = ((i % columns) as f32, (i / columns) as f32);
    Rect::from_min_size(rect.min + egui::vec2(c * w, r * h), egui::vec2(w, h)).shrink(3.0)
}

/// Paints the grid into `rect`.
pub fn paint(ctx: &egui::Context, p: &Painter, rect: Rect, cells: &[SweepCell]) {
    p.rect_filled(rect, 0.0, super::plot::PAPER);
    let (columns, rows) = layout(cells.len(), rect.aspect_ratio());
    for (i, c) in cells.iter().enumerate() {
        paint_cell(ctx, p, cell(rect, columns, rows, i), c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_holds_every_cell_about_square() {
        assert_eq!(layout(6, 1.6), (3, 2));
        assert_eq!(layout(4, 1.0), (2, 2));
        assert_eq!(layout(1, 2.0), (1, 1));
        let rect = Rect::from_min_size(egui::pos2(0.0, 0.0), egui::vec2(300.0, 200.0));
        let last = cell(rect, 3, 2, 5);
        assert!(rect.contains_rect(last) && last.min.x > 200.0 && last.min.y > 100.0);
    }
}
