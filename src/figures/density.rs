//! Many rows in a latent figure: shaded bins where the window holds more rows than dots can
//! show, and a grid index that finds the row under the pointer without visiting every row.
//!
//! A run of 10⁵–10⁶ rows drawn as one dot each costs a shape per row per frame (seconds of
//! tessellation at 10⁶) and hides its density: ten thousand rows on one pixel look like one.
//! Above [`DENSE`] rows inside the window, each [`BIN`]-point square of the plot is shaded by
//! how many rows it holds (log scale) in the mean colour of their categories; zoomed in below
//! that, the rows are dots again.

use super::plot::Axes;
use egui::{Color32, ColorImage, Pos2};

/// Above this many rows inside the window the rows are drawn as shaded bins.
pub const DENSE: usize = 20_000;
/// Side of a bin, in screen points.
pub const BIN: f32 = 2.0;

/// The rows inside `axes`' window, binned: the shaded image (row 0 at the top), how many
/// rows it holds and, when at most [`DENSE`], which (to draw as dots).
pub struct Binned {
    pub image: ColorImage,
    pub inside: usize,
    pub rows: Option<Vec<u32>>,
}

/// Bins `points` (latent coordinates) over `axes`' window into [`BIN`]-point squares; a bin's
/// colour is the mean of its rows' `colour`s, its opacity 0.35–1 by ln(1 + rows) against the
/// fullest bin's.
pub fn bin(points: &[[f64; 2]], colour: impl Fn(usize) -> Color32, axes: &Axes) -> Binned {
    let w = ((axes.rect.width() / BIN).ceil() as usize).max(1);
    let h = ((axes.rect.height() / BIN).ceil() as usize).max(1);
    let (sx, sy) = (
        w as f64 / (axes.x.1 - axes.x.0),
        h as f64 / (axes.y.1 - axes.y.0),
    );
    // Per bin: rows, and the sums of their colours' channels.
    let mut acc = vec![[0u32; 4]; w * h];
    let mut inside = 0;
    let mut rows = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let fx = (p[0] - axes.x.0) * sx;
        let fy = (axes.y.1 - p[1]) * sy;
        if !(fx >= 0.0 && fy >= 0.0 && fx < w as f64 && fy < h as f64) {
            continue;
        }
        let c = colour(i);
        let a = &mut acc[fy as usize * w + fx as usize];
        a[0] += 1;
        a[1] += c.r() as u32;
        a[2] += c.g() as u32;
        a[3] += c.b() as u32;
        inside += 1;
        if inside <= DENSE {
            rows.push(i as u32);
        }
    }
    let fullest = acc.iter().map(|a| a[0]).max().unwrap_or(0);
    let scale = 1.0 / (1.0 + fullest as f64).ln().max(f64::MIN_POSITIVE);
    let pixels = acc
        .iter()
        .map(|&[n, r, g, b]| {
            if n == 0 {
                return Color32::TRANSPARENT;
            }
            let alpha = 0.35 + 0.65 * (1.0 + n as f64).ln() * scale;
            let mean = |s: u32| (s / n) as u8;
            Color32::from_rgba_unmultiplied(
                mean(r),
                mean(g),
                mean(b),
                (255.0 * alpha).round() as u8,
            )
        })
        .collect();
    Binned {
        image: ColorImage::new([w, h], pixels),
        inside,
        rows: (inside <= DENSE).then_some(rows),
    }
}

/// The rows bucketed by a grid over their range, so that the row nearest a screen position
/// is found among the few in the cells around it.
#[derive(Clone, Debug)]
pub struct PointIndex {
    x: (f64, f64),
    y: (f64, f64),
    side: usize,
    /// Rows of cell `c` are `order[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    order: Vec<u32>,
}

impl PointIndex {
    /// The index of `points`, about eight rows a cell (at most 1024 × 1024 cells).
    pub fn new(points: &[[f64; 2]]) -> PointIndex {
        let range = |d: usize| {
            points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p[d]), hi.max(p[d]))
                })
        };
        let (x, y) = (range(0), range(1));
        let side = ((points.len() as f64 / 8.0).sqrt().ceil() as usize).clamp(1, 1024);
        let mut index = PointIndex {
            x,
            y,
            side,
            starts: vec![0; side * side + 1],
            order: vec![0; points.len()],
        };
        let cells: Vec<usize> = points.iter().map(|p| index.cell(*p)).collect();
        for &c in &cells {
            index.starts[c + 1] += 1;
        }
        for c in 0..side * side {
            index.starts[c + 1] += index.starts[c];
        }
        let mut next = index.starts.clone();
        for (i, &c) in cells.iter().enumerate() {
            index.order[next[c] as usize] = i as u32;
            next[c] += 1;
        }
        index
    }

    /// The cell coordinate of `v` along a range, clamped to the grid.
    fn along(&self, v: f64, (lo, hi): (f64, f64)) -> usize {
        let f = (v - lo) / (hi - lo).max(f64::MIN_POSITIVE) * self.side as f64;
        (f.max(0.0) as usize).min(self.side - 1)
    }

    fn cell(&self, p: [f64; 2]) -> usize {
        self.along(p[1], self.y) * self.side + self.along(p[0], self.x)
    }

    /// The row of `points` (the rows this index was made of) nearest `at` on screen within
    /// `radius` points, drawn through `axes`.
    pub fn nearest(
        &self,
        points: &[[f64; 2]],
        axes: &Axes,
        at: Pos2,
        radius: f32,
    ) -> Option<usize> {
        let corner = |dx: f32, dy: f32| super::latent::to_latent(axes, at + egui::vec2(dx, dy));
        let (a, b) = (corner(-radius, radius), corner(radius, -radius));
        let (c0, c1) = (self.along(a[0], self.x), self.along(b[0], self.x));
        let (r0, r1) = (self.along(a[1], self.y), self.along(b[1], self.y));
        let mut best: Option<(usize, f32)> = None;
        for r in r0..=r1 {
            let row = r * self.side;
            let rows = self.starts[row + c0] as usize..self.starts[row + c1 + 1] as usize;
            for &i in &self.order[rows] {
                let p = points[i as usize];
                let d = axes.to_screen(p[0], p[1]).distance(at);
                if d <= radius && best.is_none_or(|(_, e)| d < e) {
                    best = Some((i as usize, d));
                }
            }
        }
        best.map(|(i, _)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::{Rect, pos2};

    fn axes() -> Axes {
        Axes {
            rect: Rect::from_min_max(pos2(0.0, 0.0), pos2(200.0, 100.0)),
            x: (0.0, 2.0),
            y: (0.0, 1.0),
        }
    }

    /// A low-discrepancy cloud over [−0.5, 2.5] × [−0.5, 1.5]: some rows outside the window.
    fn cloud(n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let (u, v) = (
                    (i as f64 * 0.618_033_988_749_895).fract(),
                    (i as f64 * 0.754_877_666_246_693).fract(),
                );
                [3.0 * u - 0.5, 2.0 * v - 0.5]
            })
            .collect()
    }

    #[test]
    fn bins_count_the_rows_inside_the_window_and_mix_their_colours() {
        let points = vec![[0.005, 0.995], [0.006, 0.994], [1.0, 0.5], [3.0, 0.5]];
        let colour = |i: usize| if i == 0 { Color32::RED } else { Color32::BLUE };
        let b = bin(&points, colour, &axes());
        assert_eq!(b.image.size, [100, 50]);
        assert_eq!(b.inside, 3, "the row at x = 3 is outside the window");
        assert_eq!(b.rows, Some(vec![0, 1, 2]));
        // Rows 0 and 1 share the top-left bin: half red, half blue, fully opaque (the fullest).
        let top_left = b.image.pixels[0].to_srgba_unmultiplied();
        assert_eq!(top_left, [127, 0, 127, 255]);
        // Row 2 alone, at the centre: blue, at the opacity of one row against two.
        let centre = b.image.pixels[25 * 100 + 50].to_srgba_unmultiplied();
        let alpha = 0.35 + 0.65 * 2f64.ln() / 3f64.ln();
        assert_eq!(centre[..3], [0, 0, 255]);
        assert!(
            (centre[3] as f64 - 255.0 * alpha).abs() <= 1.0,
            "{centre:?}"
        );
        let filled = b.image.pixels.iter().filter(|p| p.a() > 0).count();
        assert_eq!(filled, 2);
    }

    #[test]
    fn the_index_finds_the_row_a_scan_of_every_row_finds() {
        let points = cloud(5000);
        let index = PointIndex::new(&points);
        let axes = axes();
        for k in 0..300 {
            let at = pos2((k * 37 % 200) as f32 + 0.3, (k * 53 % 100) as f32 + 0.7);
            let scan = points
                .iter()
                .enumerate()
                .map(|(i, p)| (i, axes.to_screen(p[0], p[1]).distance(at)))
                .filter(|(_, d)| *d <= 6.0)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i);
            assert_eq!(index.nearest(&points, &axes, at, 6.0), scan, "at {at:?}");
        }
        // Far from every row: none.
        let one = [[0.0, 0.0]];
        let index = PointIndex::new(&one);
        assert_eq!(index.nearest(&one, &axes, pos2(150.0, 20.0), 6.0), None);
        assert_eq!(index.nearest(&one, &axes, pos2(1.0, 99.0), 6.0), Some(0));
    }
}
