//! Plot furniture shared by the figures: a data-to-screen mapping, axes with ticks and labels,
//! titles, a colour bar, categorical colours.

use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Stroke, StrokeKind, pos2, vec2};

/// Ink for frames, ticks and text.
pub const INK: Color32 = Color32::from_rgb(30, 30, 30);
/// Inducing points: red crosses (Fig. 1).
pub const CROSS: Color32 = Color32::from_rgb(220, 0, 0);
/// Background of every figure.
pub const PAPER: Color32 = Color32::WHITE;

/// Distinguishable colours for categories (Tableau 10).
pub const CATEGORY: [Color32; 10] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
    Color32::from_rgb(127, 127, 127),
    Color32::from_rgb(188, 189, 34),
    Color32::from_rgb(23, 190, 207),
];

pub fn font(size: f32) -> FontId {
    FontId::proportional(size)
}

/// A plot area and the data ranges it shows.
#[derive(Clone, Copy, Debug)]
pub struct Axes {
    pub rect: Rect,
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Axes {
    /// The plot area inside `outer`, leaving room for a title, tick labels and axis labels
    /// (and `right` points on the right for a legend or colour bar).
    pub fn inside(outer: Rect, right: f32, x: (f64, f64), y: (f64, f64)) -> Axes {
        let rect = Rect::from_min_max(
            outer.min + vec2(70.0, 32.0),
            outer.max - vec2(14.0 + right, 58.0),
        );
        Axes { rect, x, y }
    }

    pub fn to_screen(&self, x: f64, y: f64) -> Pos2 {
        let fx = ((x - self.x.0) / (self.x.1 - self.x.0)) as f32;
        let fy = ((y - self.y.0) / (self.y.1 - self.y.0)) as f32;
        pos2(
            self.rect.left() + fx * self.rect.width(),
            self.rect.bottom() - fy * self.rect.height(),
        )
    }

    /// Frame, ticks with labels, axis labels and the title above.
    pub fn draw(&self, p: &Painter, title: &str, xlabel: &str, ylabel: &str) {
        p.rect_stroke(self.rect, 0.0, Stroke::new(1.0, INK), StrokeKind::Outside);
        for t in ticks(self.x.0, self.x.1) {
            let s = self.to_screen(t, self.y.0);
            p.line_segment([s, s + vec2(0.0, 4.0)], Stroke::new(1.0, INK));
            p.text(
                s + vec2(0.0, 6.0),
                Align2::CENTER_TOP,
                tick_label(t),
                font(11.0),
                INK,
            );
        }
        for t in ticks(self.y.0, self.y.1) {
            let s = self.to_screen(self.x.0, t);
            p.line_segment([s, s - vec2(4.0, 0.0)], Stroke::new(1.0, INK));
            p.text(
                s - vec2(6.0, 0.0),
                Align2::RIGHT_CENTER,
                tick_label(t),
                font(11.0),
                INK,
            );
        }
        p.text(
            pos2(self.rect.center().x, self.rect.bottom() + 24.0),
            Align2::CENTER_TOP,
            xlabel,
            font(13.0),
            INK,
        );
        let galley = p.layout_no_wrap(ylabel.to_string(), font(13.0), INK);
        let at = pos2(
            self.rect.left() - 62.0,
            self.rect.center().y + galley.size().x / 2.0,
        );
        p.add(
            egui::epaint::TextShape::new(at, galley, INK).with_angle(-std::f32::consts::FRAC_PI_2),
        );
        p.text(
            pos2(self.rect.center().x, self.rect.top() - 8.0),
            Align2::CENTER_BOTTOM,
            title,
            font(15.0),
            INK,
        );
    }
}

/// Round tick values within [lo, hi], at most about five (steps 1, 2, 2.5, 5 × 10^k).
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !lo.is_finite() || !hi.is_finite() || hi <= lo {
        return Vec::new();
    }
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * step {
        out.push(if t.abs() < 1e-12 * step { 0.0 } else { t });
        t += step;
    }
    out
}

fn tick_label(t: f64) -> String {
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// A red cross of half-size `r` at `at`.
pub fn cross(p: &Painter, at: Pos2, r: f32, colour: Color32) {
    let s = Stroke::new(2.0, colour);
    p.line_segment([at - vec2(r, r), at + vec2(r, r)], s);
    p.line_segment([at - vec2(r, -r), at + vec2(r, -r)], s);
}

/// A legend of coloured squares, top-down from `at`.
pub fn legend(p: &Painter, at: Pos2, entries: &[(String, Color32)]) {
    for (i, (name, c)) in entries.iter().enumerate() {
        let y = at.y + 18.0 * i as f32;
        p.rect_filled(
            Rect::from_min_size(pos2(at.x, y), vec2(11.0, 11.0)),
            2.0,
            *c,
        );
        p.text(
            pos2(at.x + 16.0, y + 5.5),
            Align2::LEFT_CENTER,
            name,
            font(12.0),
            INK,
        );
    }
}

/// Linear blend of two colours.
pub fn mix(a: Color32, b: Color32, t: f32) -> Color32 {
    let t = t.clamp(0.0, 1.0);
    let l = |x: u8, y: u8| (x as f32 + (y as f32 - x as f32) * t).round() as u8;
    Color32::from_rgb(l(a.r(), b.r()), l(a.g(), b.g()), l(a.b(), b.b()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = ticks(-2.3, 3.1);
        assert_eq!(t, vec![-2.0, 0.0, 2.0]);
        assert!(ticks(1.0, 1.0).is_empty());
        assert_eq!(tick_label(0.6000000000000001), "0.6");
        assert_eq!(tick_label(-0.0), "0");
    }
}
