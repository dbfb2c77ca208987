//! Table I as a figure: rows the true task, columns the predicted one, each cell its count and
//! row percentage, coloured by the row percentage.

use super::plot::{INK, PAPER, font, mix};
use crate::pipeline::evaluate::Classification;
use egui::{Align2, Color32, Painter, Rect, Stroke, StrokeKind, pos2, vec2};

/// One confusion matrix to draw.
#[derive(Clone, Debug)]
pub struct ConfusionView {
    pub title: String,
    pub classes: Vec<String>,
    pub counts: Vec<Vec<usize>>,
}

impl ConfusionView {
    /// Table I of a classification: the network's matrix and the `neighbours`-NN baseline's.
    pub fn table_one(c: &Classification, neighbours: usize) -> [ConfusionView; 2] {
        [
            ConfusionView {
                title: format!(
                    "network: argmax p({} | {}){}",
                    c.target,
                    c.evidence.join(", "),
                    if c.soft_headline() {
                        ", soft evidence"
                    } else {
                        ""
                    }
                ),
                classes: c.classes.clone(),
                counts: c.network.counts.clone(),
            },
            ConfusionView {
                title: format!("baseline: {neighbours}-NN on raw features"),
                classes: c.classes.clone(),
                counts: c.baseline.counts.clone(),
            },
        ]
    }

    /// The text of cell (i, j): the count and the row percentage.
    pub fn cell_text(&self, i: usize, j: usize) -> String {
        let n = self.counts[i].iter().sum::<usize>().max(1);
        format!(
            "{}\n{:.0} %",
            self.counts[i][j],
            100.0 * self.counts[i][j] as f64 / n as f64
        )
    }

    fn row_share(&self, i: usize, j: usize) -> f32 {
        let n = self.counts[i].iter().sum::<usize>().max(1);
        self.counts[i][j] as f32 / n as f32
    }

    /// The cell rectangles inside `rect` (row-major).
    pub fn cells(&self, rect: Rect) -> Vec<Rect> {
        let k = self.classes.len().max(1);
        let grid = grid_rect(rect);
        let (w, h) = (grid.width() / k as f32, grid.height() / k as f32);
        (0..k * k)
            .map(|t| {
                Rect::from_min_size(
                    grid.min + vec2((t % k) as f32 * w, (t / k) as f32 * h),
                    vec2(w, h),
                )
            })
            .collect()
    }
}

/// Colour of a cell with row share `t`: white to deep blue.
pub fn cell_colour(t: f32) -> Color32 {
    mix(
        Color32::from_rgb(247, 251, 255),
        Color32::from_rgb(8, 69, 148),
        t,
    )
}

fn grid_rect(rect: Rect) -> Rect {
    Rect::from_min_max(rect.min + vec2(104.0, 84.0), rect.max - vec2(16.0, 16.0))
}

/// Paints two matrices side by side (Table I).
pub fn paint_pair(p: &Painter, rect: Rect, views: &[ConfusionView; 2]) {
    let (l, r) = rect.split_left_right_at_fraction(0.5);
    paint(p, l, &views[0]);
    paint(p, r, &views[1]);
}

/// Paints the matrix into `rect`.
pub fn paint(p: &Painter, rect: Rect, view: &ConfusionView) {
    p.rect_filled(rect, 0.0, PAPER);
    let k = view.classes.len();
    let cells = view.cells(rect);
    let grid = grid_rect(rect);
    for i in 0..k {
        for j in 0..k {
            let cell = cells[i * k + j];
            let t = view.row_share(i, j);
            p.rect_filled(cell, 0.0, cell_colour(t));
            p.rect_stroke(
                cell,
                0.0,
                Stroke::new(1.0, Color32::WHITE),
                StrokeKind::Inside,
            );
            let text = if t > 0.5 { Color32::WHITE } else { INK };
            for (k, line) in view.cell_text(i, j).lines().enumerate() {
                let at = cell.center() + vec2(0.0, if k == 0 { -8.0 } else { 8.0 });
                p.text(at, Align2::CENTER_CENTER, line, font(13.0), text);
            }
        }
        let row = cells[i * k];
        p.text(
            row.left_center() - vec2(6.0, 0.0),
            Align2::RIGHT_CENTER,
            &view.classes[i],
            font(12.0),
            INK,
        );
        let col = cells[i];
        p.text(
            col.center_top() - vec2(0.0, 4.0),
            Align2::CENTER_BOTTOM,
            &view.classes[i],
            font(12.0),
            INK,
        );
    }
    p.text(
        pos2(grid.center().x, grid.top() - 24.0),
        Align2::CENTER_BOTTOM,
        "predicted",
        font(12.0),
        INK,
    );
    p.text(
        pos2(rect.left() + 8.0, grid.top() - 4.0),
        Align2::LEFT_BOTTOM,
        "true",
        font(12.0),
        INK,
    );
    // The title wraps within the figure (a long evidence list would run into its neighbour).
    let title = p.layout(view.title.clone(), font(15.0), INK, rect.width() - 16.0);
    let at = pos2(
        (grid.center().x - title.size().x / 2.0).clamp(
            rect.left() + 8.0,
            (rect.right() - 8.0 - title.size().x).max(rect.left()),
        ),
        rect.top() + 6.0,
    );
    p.galley(at, title, INK);
}
