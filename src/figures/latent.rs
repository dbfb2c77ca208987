//! Fig. 1: a stream's latent space — the two most relevant latent dimensions, the GP's
//! predictive variance as a grey background (darker: more certain), the training points, and
//! the inducing points as red crosses.

use super::density::{self, DENSE, PointIndex};
use super::plot::{Axes, CATEGORY, CROSS, INK, PAPER, cross, font, legend, mix};
use crate::gplvm::{GplvmModel, Params, Posterior};
use egui::{
    Align2, Color32, ColorImage, Painter, Pos2, Rect, TextureHandle, TextureOptions, pos2, vec2,
};
use faer::{Mat, MatRef};
use std::sync::{Arc, Mutex, OnceLock};

/// A latent window: the ranges of the two dimensions shown.
pub type Window = ((f64, f64), (f64, f64));

/// Everything the latent figure draws, computed from a model.
#[derive(Clone, Debug)]
pub struct LatentView {
    pub title: String,
    /// The two latent dimensions shown (most relevant first).
    pub dims: [usize; 2],
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// Latent means of the training rows in the two dimensions.
    pub points: Vec<[f64; 2]>,
    /// Category of each point and the category names, when coloured by a discrete stream.
    pub colour_by: Option<(Vec<u32>, Vec<String>)>,
    /// Inducing points in the two dimensions.
    pub inducing: Vec<[f64; 2]>,
    /// log Σ_d predictive variance on a grid × grid lattice over (`x`, `y`), row 0 at the top;
    /// `grid` 0 for a view without background (a model still training).
    pub grid: usize,
    pub log_variance: Vec<f64>,
    /// The background uploaded once (painting every frame must not re-upload it).
    texture: Uploaded,
    /// The rows as shaded bins for the window last painted (many rows, [`density`]).
    binned: Binned,
    /// The rows bucketed for picking, made on the first pick.
    index: OnceLock<PointIndex>,
}

/// How the rows of a window are drawn.
enum Drawn {
    /// Shaded bins.
    Bins(TextureHandle),
    /// A dot per row: these rows (`None`: every row).
    Dots(Option<Arc<[u32]>>),
}

/// The shaded bins of the window last painted: a texture rebinned only when the window or the
/// plot's size changes.
#[derive(Default)]
struct Binned(Mutex<BinnedState>);

#[derive(Default)]
struct BinnedState {
    /// The window and plot size binned (as bits, compared exactly).
    made_for: Option<[u64; 6]>,
    /// The rows inside that window when at most [`DENSE`] (drawn as dots), else `None`.
    rows: Option<Arc<[u32]>>,
    texture: Option<TextureHandle>,
}

impl Clone for Binned {
    /// A copy bins again on its first paint.
    fn clone(&self) -> Self {
        Binned::default()
    }
}

impl std::fmt::Debug for Binned {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("binned")
    }
}

/// A texture made on first paint.
#[derive(Clone, Default)]
struct Uploaded(OnceLock<TextureHandle>);

impl std::fmt::Debug for Uploaded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.get().is_some() {
            "uploaded"
        } else {
            "not uploaded"
        })
    }
}

/// The two most relevant latent dimensions (largest σ_f²/ℓ², i.e. shortest lengthscales).
fn shown_dims(p: &Params) -> [usize; 2] {
    let mut order: Vec<usize> = (0..p.q()).collect();
    order.sort_by(|&a, &b| p.lengthscales[a].total_cmp(&p.lengthscales[b]));
    [order[0], *order.get(1).unwrap_or(&order[0])]
}

/// The rows' range in the shown dimensions, padded 7.5 % (GPy's `plot_latent`); inducing
/// points only when there are no rows. An inducing point beyond the rows is drawn at the
/// frame's edge (it stands for no row; framing on it would shrink the data).
fn default_window(points: &[[f64; 2]], inducing: &[[f64; 2]]) -> Window {
    let framed = if points.is_empty() { inducing } else { points };
    let range = |d: usize| {
        let all = framed.iter().map(|v| v[d]);
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let pad = 0.075 * (hi - lo).max(1e-9);
        (lo - pad, hi + pad)
    };
    (range(0), range(1))
}

impl LatentView {
    /// The view of `model` (GPy's `plot_latent`: the dimensions of largest σ_f²/ℓ², a grid over
    /// the means' range padded 7.5 %, the other dimensions at 0).
    pub fn new(model: &GplvmModel, title: &str, grid: usize) -> Result<LatentView, String> {
        let post = model.posterior().map_err(|e| e.to_string())?;
        Ok(Self::with_posterior(model, &post, title, grid))
    }

    /// As [`Self::new`] with the posterior already built.
    pub fn with_posterior(
        model: &GplvmModel,
        post: &Posterior,
        title: &str,
        grid: usize,
    ) -> LatentView {
        Self::in_window(model, post, title, grid, None)
    }

    /// As [`Self::with_posterior`], the background computed over `window` (default: the data's
    /// range) — the explorer recomputes it for a zoomed-in window.
    pub fn in_window(
        model: &GplvmModel,
        post: &Posterior,
        title: &str,
        grid: usize,
        window: Option<Window>,
    ) -> LatentView {
        let mut view = Self::live(&model.params, title);
        let (x, y) = window.unwrap_or((view.x, view.y));
        let q = model.params.q();
        let dims = view.dims;
        let mut at = Mat::<f64>::zeros(grid * grid, q);
        for r in 0..grid {
            for c in 0..grid {
                let i = r * grid + c;
                at[(i, dims[0])] = x.0 + (c as f64 + 0.5) / grid as f64 * (x.1 - x.0);
                if q > 1 {
                    at[(i, dims[1])] = y.1 - (r as f64 + 0.5) / grid as f64 * (y.1 - y.0);
                }
            }
        }
        let pred = post.predict(at.as_ref(), false);
        let d = model.y.ncols() as f64;
        view.log_variance = pred
            .variance
            .iter()
            .map(|v| (d * v.max(1e-300)).ln())
            .collect();
        view.grid = grid;
        view.x = x;
        view.y = y;
        view
    }

    /// Points and inducing points of parameters reached while training, without background
    /// (the explorer's moving latent space).
    pub fn live(p: &Params, title: &str) -> LatentView {
        let dims = shown_dims(p);
        // One latent dimension: the rows are spread over [−1, 1] on the vertical axis (a
        // low-discrepancy sequence by row, no meaning) so that they do not hide each other, the
        // inducing points at 0 and the background varying along the latent axis alone.
        let second = |m: MatRef<'_, f64>, i: usize, spread: f64| {
            if p.q() == 1 { spread } else { m[(i, dims[1])] }
        };
        let points: Vec<[f64; 2]> = (0..p.n())
            .map(|i| {
                let spread = 2.0 * (i as f64 * 0.618_033_988_749_895).fract() - 1.0;
                [p.x_mean[(i, dims[0])], second(p.x_mean.as_ref(), i, spread)]
            })
            .collect();
        let inducing: Vec<[f64; 2]> = (0..p.m())
            .map(|k| [p.z[(k, dims[0])], second(p.z.as_ref(), k, 0.0)])
            .collect();
        let (x, y) = default_window(&points, &inducing);
        LatentView {
            title: title.into(),
            dims,
            x,
            y,
            points,
            colour_by: None,
            inducing,
            grid: 0,
            log_variance: Vec::new(),
            texture: Uploaded::default(),
            binned: Binned::default(),
            index: OnceLock::new(),
        }
    }

    /// Where each inducing point is drawn: its place, clamped to the view's window (a point
    /// beyond the rows sits on the frame's edge).
    fn inducing_in_frame(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.inducing.iter().map(|u| {
            [
                u[0].clamp(self.x.0, self.x.1),
                u[1].clamp(self.y.0, self.y.1),
            ]
        })
    }

    /// Whether each inducing point lies outside the view's window.
    pub fn beyond(&self) -> Vec<bool> {
        let inside = |v: f64, (lo, hi): (f64, f64)| (lo..=hi).contains(&v);
        self.inducing
            .iter()
            .map(|u| !(inside(u[0], self.x) && inside(u[1], self.y)))
            .collect()
    }

    /// The data's window (what a reset zoom shows).
    pub fn data_window(&self) -> Window {
        default_window(&self.points, &self.inducing)
    }

    /// Colours the points by a discrete stream (one category per training row).
    pub fn coloured(mut self, categories: Vec<u32>, names: Vec<String>) -> Self {
        self.colour_by = Some((categories, names));
        self
    }

    /// The colour row `i` is drawn in: its category's, grey when its colouring stream is
    /// missing, ink when the view is not coloured.
    fn row_colour(&self, i: usize) -> Color32 {
        match &self.colour_by {
            Some((cats, _)) if cats[i] == crate::dataset::MISSING => mix(INK, PAPER, 0.6),
            Some((cats, _)) => CATEGORY[cats[i] as usize % CATEGORY.len()],
            None => INK,
        }
    }

    /// The training row drawn nearest screen position `at` within `radius` points, for a
    /// figure drawn through `axes` (the rows are indexed on the first call).
    pub fn nearest(&self, axes: &Axes, at: Pos2, radius: f32) -> Option<usize> {
        self.index
            .get_or_init(|| PointIndex::new(&self.points))
            .nearest(&self.points, axes, at, radius)
    }

    /// How the rows in `axes`' window are drawn: shaded bins when it holds more than
    /// [`DENSE`] of them, else dots for the rows inside it (binned again only when the window
    /// or the plot's size changed; a view of at most [`DENSE`] rows draws them all).
    fn rows_drawn(&self, ctx: &egui::Context, axes: &Axes) -> Drawn {
        if self.points.len() <= DENSE {
            return Drawn::Dots(None);
        }
        let key = [
            axes.x.0.to_bits(),
            axes.x.1.to_bits(),
            axes.y.0.to_bits(),
            axes.y.1.to_bits(),
            axes.rect.width().to_bits() as u64,
            axes.rect.height().to_bits() as u64,
        ];
        let mut state = self.binned.0.lock().unwrap_or_else(|e| e.into_inner());
        if state.made_for != Some(key) {
            let b = density::bin(&self.points, |i| self.row_colour(i), axes);
            state.made_for = Some(key);
            state.rows = b.rows.map(Arc::from);
            if state.rows.is_none() {
                match &mut state.texture {
                    Some(t) => t.set(b.image, TextureOptions::NEAREST),
                    None => {
                        state.texture = Some(ctx.load_texture(
                            format!("latent-density-{}", self.title),
                            b.image,
                            TextureOptions::NEAREST,
                        ))
                    }
                }
            }
        }
        match (&state.rows, &state.texture) {
            (Some(rows), _) => Drawn::Dots(Some(Arc::clone(rows))),
            (None, Some(t)) => Drawn::Bins(t.clone()),
            (None, None) => unreachable!("a dense window has its texture"),
        }
    }

    /// The grey-scale background: low variance dark, high light.
    fn background(&self) -> ColorImage {
        let (lo, hi) = self
            .log_variance
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let pixels = self
            .log_variance
            .iter()
            .map(|&v| Color32::from_gray(grey((v - lo) / (hi - lo).max(1e-12))))
            .collect();
        ColorImage::new([self.grid, self.grid], pixels)
    }
}

/// Grey level of a normalised variance: 60 (certain) to 250 (uncertain).
fn grey(t: f64) -> u8 {
    (60.0 + 190.0 * t.clamp(0.0, 1.0)).round() as u8
}

/// The plot area: room on the right for the colour bar (and the legend).
fn axes(rect: Rect, view: &LatentView, (x, y): Window) -> Axes {
    let legend_width = if view.colour_by.is_some() { 120.0 } else { 0.0 };
    Axes::inside(rect, 56.0 + legend_width, x, y)
}

/// The plot area of a figure painted into `rect` showing `window`, and the latent point under
/// a screen position (for zoom, pan and hover).
pub fn plot_area(rect: Rect, view: &LatentView, window: Window) -> Axes {
    axes(rect, view, window)
}

/// The latent coordinates of screen position `s` in `axes`.
pub fn to_latent(axes: &Axes, s: Pos2) -> [f64; 2] {
    let fx = ((s.x - axes.rect.left()) / axes.rect.width()) as f64;
    let fy = ((axes.rect.bottom() - s.y) / axes.rect.height()) as f64;
    [
        axes.x.0 + fx * (axes.x.1 - axes.x.0),
        axes.y.0 + fy * (axes.y.1 - axes.y.0),
    ]
}

/// Paints the figure into `rect`. The background texture is uploaded through `ctx` once.
pub fn paint(ctx: &egui::Context, p: &Painter, rect: Rect, view: &LatentView) {
    paint_window(ctx, p, rect, view, (view.x, view.y));
}

/// Paints the figure into `rect` showing `window` (zoomed or panned; the background covers
/// the window it was computed for).
pub fn paint_window(
    ctx: &egui::Context,
    p: &Painter,
    rect: Rect,
    view: &LatentView,
    window: Window,
) {
    p.rect_filled(rect, 0.0, PAPER);
    let axes = axes(rect, view, window);
    let inside = p.with_clip_rect(axes.rect.intersect(p.clip_rect()));
    if view.grid > 0 {
        let texture = view.texture.0.get_or_init(|| {
            ctx.load_texture(
                format!("latent-variance-{}", view.title),
                view.background(),
                TextureOptions::NEAREST,
            )
        });
        inside.image(
            texture.id(),
            Rect::from_two_pos(
                axes.to_screen(view.x.0, view.y.1),
                axes.to_screen(view.x.1, view.y.0),
            ),
            Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
            Color32::WHITE,
        );
    } else {
        inside.rect_filled(axes.rect, 0.0, Color32::from_gray(235));
    }
    let drawn = view.rows_drawn(ctx, &axes);
    let dense = matches!(drawn, Drawn::Bins(_));
    match drawn {
        Drawn::Bins(texture) => {
            inside.image(
                texture.id(),
                axes.rect,
                Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        Drawn::Dots(rows) => {
            let dot = |i: usize| {
                let v = view.points[i];
                inside.circle_filled(axes.to_screen(v[0], v[1]), 1.8, view.row_colour(i));
            };
            match rows {
                Some(rows) => rows.iter().for_each(|&i| dot(i as usize)),
                None => (0..view.points.len()).for_each(dot),
            }
        }
    }
    // Crosses beyond the frame sit on its edge, smaller and paler.
    let beyond = view.beyond();
    for (u, out) in view.inducing_in_frame().zip(&beyond) {
        let at = axes.to_screen(u[0], u[1]);
        if *out {
            cross(&inside, at, 3.5, mix(CROSS, PAPER, 0.45));
        } else {
            cross(&inside, at, 5.0, CROSS);
        }
    }
    let vertical = if view.dims[0] == view.dims[1] {
        "rows spread apart (one latent dimension)".to_string()
    } else {
        format!("latent dimension {}", view.dims[1] + 1)
    };
    axes.draw(
        p,
        &view.title,
        &format!("latent dimension {}", view.dims[0] + 1),
        &vertical,
    );
    let bar = Rect::from_min_size(
        pos2(axes.rect.right() + 14.0, axes.rect.top()),
        vec2(12.0, axes.rect.height()),
    );
    if view.grid > 0 {
        variance_bar(p, bar);
    }
    if let Some((_, names)) = &view.colour_by {
        let entries: Vec<(String, Color32)> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), CATEGORY[i % CATEGORY.len()]))
            .collect();
        legend(p, pos2(bar.right() + 34.0, axes.rect.top()), &entries);
    }
    let outside = beyond.iter().filter(|&&b| b).count();
    let note = format!(
        "{} points{} · {} inducing points (red crosses){}",
        view.points.len(),
        if dense {
            " (shaded by how many lie in each bin)"
        } else {
            ""
        },
        view.inducing.len(),
        if outside > 0 {
            format!("; {outside} beyond the rows, pale at the frame's edge")
        } else {
            String::new()
        }
    );
    p.text(
        pos2(axes.rect.center().x, axes.rect.bottom() + 42.0),
        Align2::CENTER_TOP,
        note,
        font(10.0),
        mix(INK, PAPER, 0.35),
    );
}

/// The colour bar of the variance background in `bar`.
fn variance_bar(p: &Painter, bar: Rect) {
    let steps = 40;
    for s in 0..steps {
        let t0 = s as f32 / steps as f32;
        let cell = Rect::from_min_max(
            pos2(
                bar.left(),
                bar.bottom() - (t0 + 1.0 / steps as f32) * bar.height(),
            ),
            pos2(bar.right(), bar.bottom() - t0 * bar.height()),
        );
        p.rect_filled(cell, 0.0, Color32::from_gray(grey(t0 as f64)));
    }
    p.text(
        bar.right_top() + vec2(2.0, 0.0),
        Align2::LEFT_TOP,
        "high",
        font(10.0),
        INK,
    );
    p.text(
        bar.right_bottom() + vec2(2.0, 0.0),
        Align2::LEFT_BOTTOM,
        "low",
        font(10.0),
        INK,
    );
    p.text(
        pos2(bar.center().x, bar.bottom() + 6.0),
        Align2::CENTER_TOP,
        "variance",
        font(10.0),
        INK,
    );
}

/// Where the inducing points land on screen for a figure painted into `rect` (for checks).
pub fn inducing_on_screen(rect: Rect, view: &LatentView) -> Vec<egui::Pos2> {
    let axes = axes(rect, view, (view.x, view.y));
    view.inducing_in_frame()
        .map(|u| axes.to_screen(u[0], u[1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A view of `n` rows spread evenly over [−1, 1]² (a low-discrepancy sequence).
    fn view(n: usize) -> LatentView {
        let points = (0..n)
            .map(|i| {
                let (u, v) = (
                    (i as f64 * 0.618_033_988_749_895).fract(),
                    (i as f64 * 0.754_877_666_246_693).fract(),
                );
                [2.0 * u - 1.0, 2.0 * v - 1.0]
            })
            .collect();
        LatentView {
            title: "t".into(),
            dims: [0, 1],
            x: (-1.0, 1.0),
            y: (-1.0, 1.0),
            points,
            colour_by: None,
            inducing: Vec::new(),
            grid: 0,
            log_variance: Vec::new(),
            texture: Uploaded::default(),
            binned: Binned::default(),
            index: OnceLock::new(),
        }
    }

    #[test]
    fn many_rows_are_shaded_bins_until_a_zoom_leaves_few_enough_for_dots() {
        let ctx = egui::Context::default();
        let rect = Rect::from_min_size(pos2(0.0, 0.0), vec2(800.0, 600.0));
        let v = view(3 * DENSE);
        let whole = axes(rect, &v, (v.x, v.y));
        assert!(matches!(v.rows_drawn(&ctx, &whole), Drawn::Bins(_)));
        // A quarter of the area holds about 3/4 DENSE rows: dots, exactly the rows inside.
        let window = ((-1.0, 0.0), (-1.0, 0.0));
        let zoomed = axes(rect, &v, window);
        let Drawn::Dots(Some(rows)) = v.rows_drawn(&ctx, &zoomed) else {
            panic!("a window of a quarter of the rows is drawn as dots");
        };
        let inside: Vec<u32> = (0..v.points.len() as u32)
            .filter(|&i| {
                let p = v.points[i as usize];
                p[0] >= -1.0 && p[0] < 0.0 && p[1] > -1.0 && p[1] <= 0.0
            })
            .collect();
        assert_eq!(&rows[..], &inside[..]);
        assert!(
            rows.len() > DENSE / 2 && rows.len() <= DENSE,
            "{}",
            rows.len()
        );
        // Back out: bins again, and a view of few rows draws every row.
        assert!(matches!(v.rows_drawn(&ctx, &whole), Drawn::Bins(_)));
        assert!(matches!(
            view(100).rows_drawn(&ctx, &whole),
            Drawn::Dots(None)
        ));
    }
}
